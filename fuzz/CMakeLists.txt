# Fuzz targets. Each is built twice where it can be:
# - TARGET_replay (any compiler): runs the target over fuzz/corpus/TARGET and
#   fuzz/crashes/TARGET; ctest runs these on every build;
# - TARGET (clang with libFuzzer, WVOL_BUILD_FUZZERS): the fuzzer itself, with ASan and
#   UBSan. `make fuzz` uses build-asan, clang with the libraries it links instrumented too.
set(WVOL_FUZZ_TARGETS decode_fuzzer access_fuzzer roundtrip_fuzzer model_fuzzer nrrd_fuzzer tf_fuzzer
  metaimage_fuzzer nifti_fuzzer)
if(WVOL_WITH_GDCM)
  list(APPEND WVOL_FUZZ_TARGETS dicom_fuzzer)
endif()
set(WVOL_FUZZ_LIBS_decode_fuzzer wvol_codec)
set(WVOL_FUZZ_LIBS_access_fuzzer wvol_codec)
set(WVOL_FUZZ_LIBS_roundtrip_fuzzer wvol_codec)
# The codec's internal record_model.h: the modelled stage without a file around it.
set(WVOL_FUZZ_LIBS_model_fuzzer wvol_codec)
set(WVOL_FUZZ_LIBS_nrrd_fuzzer wvol_formats)
set(WVOL_FUZZ_LIBS_tf_fuzzer wvol_render)
set(WVOL_FUZZ_LIBS_metaimage_fuzzer wvol_formats)
set(WVOL_FUZZ_LIBS_nifti_fuzzer wvol_formats)
set(WVOL_FUZZ_LIBS_dicom_fuzzer wvol_formats)
# Seeds read from elsewhere in the tree (not copied into fuzz/corpus).
set(WVOL_FUZZ_SEEDS_decode_fuzzer ${PROJECT_SOURCE_DIR}/formats/testvectors/v1.0
  ${PROJECT_SOURCE_DIR}/formats/testvectors/v2.0 ${PROJECT_SOURCE_DIR}/formats/testvectors/v1.1
  ${PROJECT_SOURCE_DIR}/formats/testvectors/v2.1 ${PROJECT_SOURCE_DIR}/formats/testvectors/v2.2
  ${PROJECT_SOURCE_DIR}/formats/testvectors/v2.9 ${PROJECT_SOURCE_DIR}/formats/testvectors/v3.0
  ${PROJECT_SOURCE_DIR}/formats/testvectors/v3.1 ${PROJECT_SOURCE_DIR}/formats/testvectors/v3.2
  ${PROJECT_SOURCE_DIR}/formats/testvectors/must-fail)

include(CheckCXXSourceCompiles)
set(CMAKE_REQUIRED_FLAGS "-fsanitize=fuzzer")
set(CMAKE_REQUIRED_LINK_OPTIONS "-fsanitize=fuzzer")
check_cxx_source_compiles("#include <cstdint>
#include <cstddef>
extern \"C\" int LLVMFuzzerTestOneInput(const uint8_t*, size_t) { return 0; }" WVOL_HAVE_LIBFUZZER)
unset(CMAKE_REQUIRED_FLAGS)
unset(CMAKE_REQUIRED_LINK_OPTIONS)
option(WVOL_BUILD_FUZZERS "Build the libFuzzer targets (needs clang)" ${WVOL_HAVE_LIBFUZZER})
if(WVOL_BUILD_FUZZERS AND NOT WVOL_HAVE_LIBFUZZER)
  message(FATAL_ERROR "WVOL_BUILD_FUZZERS: this compiler has no libFuzzer (use clang)")
endif()

foreach(t ${WVOL_FUZZ_TARGETS})
  add_executable(${t}_replay ${t}.cpp replay_main.cpp)
  target_link_libraries(${t}_replay PRIVATE ${WVOL_FUZZ_LIBS_${t}})
  target_include_directories(${t}_replay PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/codec/src)
  if(WVOL_BUILD_TESTS)
    # The replay fails on a missing path: name the crashes folder only where there is one.
    set(_crashes)
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/crashes/${t})
      set(_crashes ${CMAKE_CURRENT_SOURCE_DIR}/crashes/${t})
    endif()
    add_test(NAME fuzz_replay_${t}
      COMMAND ${t}_replay ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${t} ${_crashes} ${WVOL_FUZZ_SEEDS_${t}})
    # GDCM's codecs leak on damaged streams; LeakSanitizer (sanitizer builds) must not fail on them.
    set_tests_properties(fuzz_replay_${t} PROPERTIES
      ENVIRONMENT "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/lsan-gdcm.supp")
  endif()
  if(WVOL_BUILD_FUZZERS)
    add_executable(${t} ${t}.cpp)
    target_include_directories(${t} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/codec/src)
    target_compile_options(${t} PRIVATE -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined)
    target_link_options(${t} PRIVATE -fsanitize=fuzzer,address,undefined)
    if(t STREQUAL roundtrip_fuzzer)
      # Its input is bytes taken modulo sizes: nothing for comparison tracing to solve,
      # while tracing its per-voxel checks, and the codec's (codec/CMakeLists.txt), cost time.
      target_compile_options(${t} PRIVATE -fno-sanitize-coverage=trace-cmp)
      if(TARGET wvol_codec_untraced)
        set(WVOL_FUZZ_LIBS_${t} wvol_codec_untraced)
      endif()
    endif()
    target_link_libraries(${t} PRIVATE ${WVOL_FUZZ_LIBS_${t}})
  endif()
endforeach()
