# The evaluation library: the figures codecs are judged by, the peer codecs, the sweep,
# the stability suite, the phantoms, the charts and the benchmark engines. The tools in
# cli/ call it and the tests reuse it. It uses only public headers (codec, formats, render).
find_package(nlohmann_json REQUIRED)

add_library(wvol_eval STATIC
  src/format.cpp src/timing.cpp src/log.cpp src/files.cpp
  src/quality.cpp src/report.cpp src/slices.cpp src/peers.cpp
  src/sweep.cpp src/sweep_zfp.cpp src/sweep_output.cpp
  src/stability.cpp src/stability_suite.cpp src/phantom.cpp src/gnuplot.cpp
  src/bench_codec.cpp src/bench_access.cpp src/bench_render.cpp src/bench_lod.cpp src/bench_scene.cpp
  src/bench_mpi_model.cpp)
target_include_directories(wvol_eval PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(wvol_eval PUBLIC wvol_codec wvol_formats wvol_render nlohmann_json::nlohmann_json Threads::Threads)
target_link_libraries(wvol_eval PRIVATE zstd::libzstd_shared)
target_compile_options(wvol_eval PRIVATE ${WVOL_WARNINGS})
target_precompile_headers(wvol_eval PRIVATE <nlohmann/json.hpp>)
# Unity files of up to 8 sources: CI builds twice on 2 cores, and each file compiled the
# same headers' templates again (see cli/CMakeLists.txt).
set_target_properties(wvol_eval PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 8)

# The sweep carries bench/charts.gp inside the library, so an installed tool draws its
# charts without the source tree. The header is regenerated on every build (cheaply, and
# rewritten only when the script changed); while bench/charts.gp does not exist a
# placeholder from the build directory stands in.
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
add_dependencies(wvol_eval wvol_embed_charts)
target_include_directories(wvol_eval PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)

# zfp is a peer codec of the sweep, the stability suite and the access benchmark; without
# it their zfp rows and columns are skipped.
# (Found by hand: Debian's zfp-config.cmake demands OpenMP for C, a language we do not use.)
find_path(ZFP_INCLUDE_DIR zfp.h)
find_library(ZFP_LIBRARY zfp)
if(ZFP_INCLUDE_DIR AND ZFP_LIBRARY AND EXISTS "${ZFP_INCLUDE_DIR}/zfp/constarray3.hpp")
  target_include_directories(wvol_eval PRIVATE ${ZFP_INCLUDE_DIR})
  target_link_libraries(wvol_eval PRIVATE ${ZFP_LIBRARY})
  target_compile_definitions(wvol_eval PRIVATE WVOL_HAVE_ZFP=1)
else()
  message(STATUS "zfp not found: the sweep, the stability suite and `wvol bench access` skip zfp")
endif()
