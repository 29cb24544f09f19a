# The tools: command glue over the evaluation library (eval/), the codec, formats and
# render libraries. They use only public headers.
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)

add_executable(wvol
  main_wvol.cpp app.cpp common.cpp decode_against.cpp encode_streaming.cpp progress.cpp
  cmd_encode.cpp cmd_decode.cpp cmd_info.cpp cmd_check.cpp cmd_phantom.cpp
  cmd_render.cpp render_args.cpp render_output.cpp
  cmd_report.cpp cmd_view.cpp
  cmd_bench.cpp cmd_bench_codec.cpp cmd_bench_access.cpp cmd_bench_render.cpp cmd_bench_lod.cpp
  cmd_bench_scene.cpp cmd_bench_mpi_model.cpp)
target_link_libraries(wvol PRIVATE wvol_eval wvol_codec wvol_formats wvol_render wvol_render_mpi wvol_viewer CLI11::CLI11
  nlohmann_json::nlohmann_json Threads::Threads)
target_compile_options(wvol PRIVATE ${WVOL_WARNINGS})
# Every command parses CLI11 and nlohmann/json, about 5 s of each file's compile: parse once.
# And compile them in a few unity files: each file also compiled the same CLI11 and json
# templates again (22 files, 175 s of gcc -O3; 4 unity files, 53 s).
target_precompile_headers(wvol PRIVATE <CLI/CLI.hpp> <nlohmann/json.hpp>)
set_target_properties(wvol PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 6)
# Sanitizer builds: the tools are glue over the libraries, which keep their -O1. At -O0,
# still under ASan and UBSan, the command files (CLI11 and json templates) took 72 s of
# clang in build-asan instead of 263 s, and the tests that run the tools 5 s more CPU.
if(WVOL_SANITIZE)
  target_compile_options(wvol PRIVATE -O0)
endif()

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
