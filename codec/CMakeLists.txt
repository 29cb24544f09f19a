# The codec depends on nothing else in this repository.
add_library(wvol_codec
  src/status.cpp
  src/types.cpp
  src/encode.cpp
  src/decode.cpp
)
target_include_directories(wvol_codec PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(wvol_codec PRIVATE zstd::libzstd_shared PkgConfig::XXHASH Threads::Threads)
# No FMA contraction: encoder and decoder must round every float operation alike.
target_compile_options(wvol_codec PRIVATE ${WVOL_WARNINGS} -ffp-contract=off)
set_target_properties(wvol_codec PROPERTIES POSITION_INDEPENDENT_CODE ON)
install(DIRECTORY include/wvol DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
if(WVOL_FUZZ_INSTRUMENT)
  # The encoder reads voxels, not syntax: there are no magic values or lengths for
  # libFuzzer's comparison tracing to solve, and tracing every loop test of its transforms
  # cost about half of roundtrip_fuzzer's time. Edge coverage stays.
  set_source_files_properties(src/encode.cpp PROPERTIES COMPILE_OPTIONS -fno-sanitize-coverage=trace-cmp)
endif()
