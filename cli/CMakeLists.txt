# The tools use only public headers: wvol/wvol.h and wvol/volume_io.h.
add_library(wvol_cli STATIC
  common.cpp progress.cpp phantom.cpp
  cmd_encode.cpp cmd_decode.cpp cmd_info.cpp cmd_phantom.cpp cmd_bench.cpp)
target_include_directories(wvol_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(wvol_cli PUBLIC wvol_codec wvol_formats CLI11::CLI11 nlohmann_json::nlohmann_json Threads::Threads)
target_compile_options(wvol_cli PRIVATE ${WVOL_WARNINGS})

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
