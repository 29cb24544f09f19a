# The tools use only public headers: wvol/wvol.h and wvol/volume_io.h.
add_library(wvol_cli STATIC
  common.cpp progress.cpp phantom.cpp
  cmd_encode.cpp cmd_decode.cpp cmd_info.cpp cmd_phantom.cpp cmd_bench.cpp bench_access.cpp)
target_include_directories(wvol_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(wvol_cli PUBLIC wvol_codec wvol_formats CLI11::CLI11 nlohmann_json::nlohmann_json Threads::Threads)
target_compile_options(wvol_cli PRIVATE ${WVOL_WARNINGS})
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
