# The tools use only public headers: wvol/wvol.h and wvol/volume_io.h.
add_library(wvol_cli STATIC
  common.cpp progress.cpp phantom.cpp stability.cpp quality.cpp
  cmd_encode.cpp cmd_decode.cpp cmd_info.cpp cmd_phantom.cpp cmd_bench.cpp bench_access.cpp
  cmd_report.cpp peers.cpp report_stability.cpp cmd_render.cpp bench_render.cpp
  gnuplot.cpp bench_mpi_model.cpp bench_lod.cpp)
target_include_directories(wvol_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(wvol_cli PUBLIC wvol_codec wvol_formats wvol_render wvol_render_mpi CLI11::CLI11 nlohmann_json::nlohmann_json Threads::Threads)
target_link_libraries(wvol_cli PRIVATE zstd::libzstd_shared)
target_compile_options(wvol_cli PRIVATE ${WVOL_WARNINGS})
# Every command parses CLI11 and nlohmann/json, about 5 s of each file's compile: parse once.
target_precompile_headers(wvol_cli PRIVATE <CLI/CLI.hpp> <nlohmann/json.hpp>)

# `wvol report --sweep` carries bench/charts.gp inside the binary, so an installed tool
# draws its charts without the source tree. The header is regenerated on every build
# (cheaply, and rewritten only when the script changed); while bench/charts.gp does not
# exist a placeholder from the build directory stands in.
set(WVOL_CHARTS_PLACEHOLDER ${CMAKE_CURRENT_BINARY_DIR}/charts-placeholder.gp)
file(WRITE ${WVOL_CHARTS_PLACEHOLDER}
  "# Placeholder: bench/charts.gp did not exist when wvol was built.\n"
  "print sprintf('charts.gp placeholder: no charts drawn for %s from %s', dataset, csv)\n")
set(WVOL_CHARTS_HEADER ${CMAKE_CURRENT_BINARY_DIR}/generated/charts_gp.h)
add_custom_target(wvol_embed_charts
  COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR}/bench/charts.gp -DFALLBACK=${WVOL_CHARTS_PLACEHOLDER}
          -DOUT=${WVOL_CHARTS_HEADER} -DNAME=wvol_charts_gp -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_file.cmake
  BYPRODUCTS ${WVOL_CHARTS_HEADER}
  COMMENT "" VERBATIM)
add_dependencies(wvol_cli wvol_embed_charts)
target_include_directories(wvol_cli PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
# zfp is the peer codec of the access benchmark; without it that column is skipped.
# (Found by hand: Debian's zfp-config.cmake demands OpenMP for C, a language we do not use.)
find_path(ZFP_INCLUDE_DIR zfp.h)
find_library(ZFP_LIBRARY zfp)
if(ZFP_INCLUDE_DIR AND ZFP_LIBRARY AND EXISTS "${ZFP_INCLUDE_DIR}/zfp/constarray3.hpp")
  target_include_directories(wvol_cli PRIVATE ${ZFP_INCLUDE_DIR})
  target_link_libraries(wvol_cli PRIVATE ${ZFP_LIBRARY})
  target_compile_definitions(wvol_cli PRIVATE WVOL_HAVE_ZFP=1)
else()
  message(STATUS "zfp not found: `wvol bench access` will skip the zfp column")
endif()

add_executable(wvol main_wvol.cpp)
target_link_libraries(wvol PRIVATE wvol_cli)

# wvol-encode and wvol-decode are the same program under other names.
foreach(alias wvol-encode wvol-decode)
  add_custom_command(TARGET wvol POST_BUILD
    COMMAND ${CMAKE_COMMAND} -E create_symlink wvol ${alias}
    WORKING_DIRECTORY $<TARGET_FILE_DIR:wvol> VERBATIM)
endforeach()
install(TARGETS wvol RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
foreach(alias wvol-encode wvol-decode)
  # The prefix is read at install time, so `cmake --install --prefix` is honoured.
  install(CODE "execute_process(COMMAND \${CMAKE_COMMAND} -E create_symlink wvol
    \"\$ENV{DESTDIR}\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_BINDIR}/${alias}\")")
endforeach()
