find_package(doctest REQUIRED)
find_package(nlohmann_json REQUIRED)
# What the tests link directly (the parts find their own).
find_package(ZLIB REQUIRED)
find_package(PNG REQUIRED)
find_package(OpenEXR CONFIG REQUIRED)

set(WVOL_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH "Real volumes for data tests")

add_executable(wvol_tests
  test_main.cpp
  test_codec.cpp
  test_corruption.cpp
  test_volume_io.cpp
  test_metaimage.cpp
  test_nifti.cpp
  test_dicom.cpp
  test_image_io.cpp
  test_data.cpp
  test_testvectors.cpp
  test_access.cpp
  test_stability.cpp
  test_quality.cpp
  test_peers.cpp
  test_transfer_function.cpp
  test_render.cpp
  test_render_kernels.cpp
  test_geometry.cpp
  test_lod.cpp
  test_scene.cpp
  test_slice.cpp
  test_model.cpp
  test_targets.cpp
  test_bounds.cpp
  test_stream.cpp
  test_volume_stream.cpp
  test_lazy.cpp
  test_nifti_stream.cpp
  test_dicom_stream.cpp
)
target_link_libraries(wvol_tests PRIVATE wvol_eval wvol_codec wvol_formats wvol_render doctest::doctest ZLIB::ZLIB PNG::PNG OpenEXR::OpenEXR zstd::libzstd_shared PkgConfig::XXHASH Threads::Threads)
# The renderer's internal headers (tf_table.h), for its unit tests.
target_include_directories(wvol_tests PRIVATE ${PROJECT_SOURCE_DIR}/render/src)
target_compile_definitions(wvol_tests PRIVATE
  WVOL_DATA_DIR="${WVOL_DATA_DIR}"
  WVOL_TESTVECTORS_DIR="${PROJECT_SOURCE_DIR}/formats/testvectors")

# The concurrent-reader and multi-threaded tests alone, for `make test-tsan`: they need
# neither the tools nor the other suites, so the ThreadSanitizer build stays small.
if(WVOL_TSAN)
  add_executable(wvol_tsan_tests test_main.cpp test_access.cpp test_codec.cpp test_render.cpp test_lazy.cpp)
  target_link_libraries(wvol_tsan_tests PRIVATE wvol_codec wvol_render doctest::doctest Threads::Threads)
  target_include_directories(wvol_tsan_tests PRIVATE ${PROJECT_SOURCE_DIR}/render/src)
  target_compile_definitions(wvol_tsan_tests PRIVATE
    WVOL_DATA_DIR="${WVOL_DATA_DIR}"
    WVOL_TESTVECTORS_DIR="${PROJECT_SOURCE_DIR}/formats/testvectors")
endif()

# Unit tests need nothing but the build. What may be missing has a suite and an entry of
# its own, which skips with a message (exit 77: ctest "skipped", never "passed"): "data"
# reads ../shared/data, "peers" needs zfp, "dicom" GDCM, "memory-limits" a build without
# sanitizers. A filter that matches no test case fails (tests/test_main.cpp).
add_test(NAME unit COMMAND wvol_tests --test-suite-exclude=data,corruption,peers,dicom,memory-limits,render-simd)
# The AVX2 sampling kernel against the scalar one: skipped where it cannot run (a CPU
# without AVX2, a build with WVOL_SIMD off).
add_test(NAME render_simd COMMAND wvol_tests --test-suite=render-simd)
# Single-byte damage and truncation of a reference .wvol (tests/test_corruption.cpp).
add_test(NAME corruption COMMAND wvol_tests --test-suite=corruption)
add_test(NAME data COMMAND wvol_tests --test-suite=data --test-case-exclude=*vhm_head*)
add_test(NAME data_vhm_head COMMAND wvol_tests --test-suite=data --test-case=*vhm_head*)
add_test(NAME peers COMMAND wvol_tests --test-suite=peers)
add_test(NAME dicom COMMAND wvol_tests --test-suite=dicom)
add_test(NAME memory_limits COMMAND wvol_tests --test-suite=memory-limits)
set_tests_properties(data data_vhm_head peers dicom memory_limits render_simd PROPERTIES SKIP_RETURN_CODE 77)
# The DICOM tests feed GDCM damaged streams, on which its codecs leak (fuzz/lsan-gdcm.supp).
set_tests_properties(unit dicom PROPERTIES
  ENVIRONMENT "LSAN_OPTIONS=suppressions=${PROJECT_SOURCE_DIR}/fuzz/lsan-gdcm.supp")
# Label release-only: the Release ctest (`make test`) runs it, `make test-sanitize` leaves it
# out (ctest -LE release-only). data_vhm_head is the codec's compression and PSNR guard on
# the one 512x512x245 volume; the code it runs is run under ASan and UBSan by unit,
# corruption and data (tooth16, headsq, cthead) and the fuzz replays. Under ASan it alone
# took 54 s and 72 s of CPU on 2 cores, and beside the rest at -j2 120 s: without it the
# sanitizer ctest went from 145 s to 40 s.
set_tests_properties(data_vhm_head PROPERTIES LABELS release-only)

add_test(NAME cli COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/cli_test.sh $<TARGET_FILE_DIR:wvol>
  ${PROJECT_SOURCE_DIR}/formats/testvectors)
# A decode under ulimit -v: a clean refusal or an exact output (skipped under sanitizers).
add_test(NAME cli_memory_limit COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/memory_limit_test.sh $<TARGET_FILE_DIR:wvol>)
# Every `wvol bench` command and the charts, on a small phantom (needs gnuplot and VTK).
add_test(NAME cli_bench COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/bench_test.sh $<TARGET_FILE_DIR:wvol> ${PROJECT_SOURCE_DIR})
# A 2 GiB generated volume encoded with --stream under ulimit -v 512 MiB (release-only: the
# sanitizers' shadow memory cannot start under such a limit, and it is a minute of CPU).
add_test(NAME cli_stream_memory COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/stream_memory_test.sh $<TARGET_FILE_DIR:wvol>)
set_tests_properties(cli_stream_memory PROPERTIES LABELS release-only TIMEOUT 600)
set_tests_properties(cli_memory_limit cli_bench cli_stream_memory PROPERTIES SKIP_RETURN_CODE 77)
# Scene-aware encoding: wvol-encode --scene, then wvol info showing the scene.
add_test(NAME cli_scene COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/scene_test.sh $<TARGET_FILE_DIR:wvol>)

# Interoperability: files written by wvol read by the ecosystem's own readers (VTK,
# nibabel, pydicom), and theirs read by wvol. Debian's /usr/bin/python3; each script exits
# 77 (skipped), saying why, when a module or ../shared/data is missing.
foreach(name vtk nifti dicom)
  add_test(NAME interop_${name} COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/interop/${name}.py
    $<TARGET_FILE_DIR:wvol> ${WVOL_DATA_DIR})
  set_tests_properties(interop_${name} PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)
endforeach()

# A second decoder written from formats/wvol.md alone (formats/independent/) reproduces every
# golden digest and refuses every must-fail file; 77 (skipped) when numpy, zstandard or xxhash
# is missing.
add_test(NAME interop_independent_decoder COMMAND /usr/bin/python3
  ${PROJECT_SOURCE_DIR}/formats/independent/run_testvectors.py ${PROJECT_SOURCE_DIR}/formats/testvectors)
set_tests_properties(interop_independent_decoder PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120)

# The browser viewer end to end (tests/e2e/): headless Chromium, driven over the DevTools
# pipe, orbits, zooms, pans and steps slices in `wvol view` on a 96^3 phantom; the displayed
# still must match `wvol render` of the page's own command (PSNR >= 40 dB). Latencies are
# printed, only loosely asserted (bench/viewer_latency.sh measures them against the targets).
# browser_harness checks the harness itself (PNG decoder, DevTools client, and the test
# against tests/e2e/mock_viewer.py, with faults it must catch). Debian's /usr/bin/python3
# (numpy); 77 (skipped) when chromium is missing or will not start headless.
add_test(NAME viewer_e2e COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/e2e/viewer_e2e.py
  $<TARGET_FILE:wvol>)
add_test(NAME browser_harness COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/e2e/harness_selftest.py
  $<TARGET_FILE:wvol>)
# Chromium and the server take both cores of a small machine while they run. Release only:
# under the sanitizers the server's code runs in the viewer and viewer_stress suites below
# (in-process, every refusal and 50 clients), and a browser waiting on an ASan server
# would only test the page's patience.
set_tests_properties(viewer_e2e browser_harness PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300
  LABELS "browser;release-only" PROCESSORS 2)

# Distributed rendering: 1, 2 and 4 ranks through mpiexec, images against the threaded render.
if(WVOL_WITH_MPI)
  add_test(NAME mpi COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/mpi_test.sh $<TARGET_FILE_DIR:wvol> ${MPIEXEC_EXECUTABLE})
  set_tests_properties(mpi PROPERTIES TIMEOUT 600)
endif()

# The installed package from outside: find_package(wvol) and pkg-config (tests/package/).
# Not in sanitizer builds: their instrumented libraries need the same flags in the consumer.
if(NOT WVOL_SANITIZE AND NOT WVOL_TSAN AND NOT WVOL_FUZZ_INSTRUMENT)
  add_test(NAME package COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/package_test.sh ${CMAKE_BINARY_DIR} ${PROJECT_SOURCE_DIR})
  set_tests_properties(package PROPERTIES TIMEOUT 300)
endif()

# Both tool names work after `cmake --install`, not only in the build tree.
add_test(NAME install COMMAND sh -c "rm -rf '${CMAKE_BINARY_DIR}/install-test' && \
'${CMAKE_COMMAND}' --install '${CMAKE_BINARY_DIR}' --prefix '${CMAKE_BINARY_DIR}/install-test' > /dev/null && \
'${CMAKE_BINARY_DIR}/install-test/bin/wvol-encode' --help > /dev/null && \
'${CMAKE_BINARY_DIR}/install-test/bin/wvol-decode' --help > /dev/null && \
'${CMAKE_BINARY_DIR}/install-test/bin/wvol' info --help > /dev/null")

# Regenerates formats/testvectors (`make testvectors`); never rewrites an existing golden.
add_executable(wvol_make_testvectors make_testvectors.cpp)
target_include_directories(wvol_make_testvectors PRIVATE ${PROJECT_SOURCE_DIR}/codec/src)
target_link_libraries(wvol_make_testvectors PRIVATE wvol_codec zstd::libzstd_shared PkgConfig::XXHASH Threads::Threads)
target_compile_options(wvol_make_testvectors PRIVATE ${WVOL_WARNINGS})

# wvol view's server: request checks, limits and routes (viewer), and 50 clients at once
# (viewer_stress: 60 s in the Release ctest, 15 s under the sanitizers).
add_executable(wvol_viewer_tests test_main.cpp test_viewer.cpp test_viewer_stress.cpp)
target_link_libraries(wvol_viewer_tests PRIVATE wvol_viewer wvol_codec wvol_render doctest::doctest
  nlohmann_json::nlohmann_json Threads::Threads)
target_include_directories(wvol_viewer_tests PRIVATE ${PROJECT_SOURCE_DIR}/viewer/src)
target_compile_definitions(wvol_viewer_tests PRIVATE WVOL_DATA_DIR="${WVOL_DATA_DIR}")
add_test(NAME viewer COMMAND wvol_viewer_tests --test-suite=viewer)
add_test(NAME viewer_stress COMMAND wvol_viewer_tests --test-suite=viewer-stress)
if(WVOL_SANITIZE)
  set_tests_properties(viewer_stress PROPERTIES ENVIRONMENT "WVOL_STRESS_SECONDS=15")
  target_compile_options(wvol_viewer_tests PRIVATE -O0)
endif()
