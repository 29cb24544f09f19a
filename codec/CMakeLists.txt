# The codec depends on nothing else in this repository.
set(WVOL_ENCODER_SOURCES src/encode.cpp src/encode_lossy.cpp src/encode_targets.cpp src/threshold.cpp src/scene_encode.cpp
  src/write_record.cpp src/write_file.cpp src/encode_stream.cpp src/record_model.cpp src/record_syntax.cpp src/error_stats.cpp)
set(WVOL_DECODER_SOURCES src/open.cpp src/read_header.cpp src/read_tables.cpp src/expand_record.cpp
  src/read_chunks.cpp src/chunk_cache.cpp src/open_lazy.cpp src/access.cpp)
set(WVOL_CODEC_SOURCES src/status.cpp src/types.cpp ${WVOL_ENCODER_SOURCES} ${WVOL_DECODER_SOURCES})
function(wvol_codec_library name)
  add_library(${name} ${WVOL_CODEC_SOURCES})
  target_include_directories(${name} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(${name} PRIVATE zstd::libzstd_shared PkgConfig::XXHASH Threads::Threads)
  # No FMA contraction: encoder and decoder must round every float operation alike.
  target_compile_options(${name} PRIVATE ${WVOL_WARNINGS} -ffp-contract=off)
  set_target_properties(${name} PROPERTIES POSITION_INDEPENDENT_CODE ON)
endfunction()
wvol_codec_library(wvol_codec)
install(DIRECTORY include/wvol DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
if(WVOL_FUZZ_INSTRUMENT)
  # The encoder reads voxels, not syntax: there are no magic values or lengths for
  # libFuzzer's comparison tracing to solve, and tracing every loop test of its transforms
  # cost about half of roundtrip_fuzzer's time. Edge coverage stays.
  set_source_files_properties(${WVOL_ENCODER_SOURCES} PROPERTIES COMPILE_OPTIONS -fno-sanitize-coverage=trace-cmp)
  # roundtrip_fuzzer's decoder reads only what the encoder just wrote, so it too has nothing
  # for comparison tracing to solve (decode_fuzzer and access_fuzzer keep the tracing):
  # a copy of the codec without it runs that target 1.3x faster.
  wvol_codec_library(wvol_codec_untraced)
  target_compile_options(wvol_codec_untraced PRIVATE -fno-sanitize-coverage=trace-cmp)
endif()
