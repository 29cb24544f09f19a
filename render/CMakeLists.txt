# The renderer. Uses only the codec's public headers.
find_package(nlohmann_json REQUIRED)
pkg_check_modules(TINYXML2 REQUIRED IMPORTED_TARGET GLOBAL tinyxml2)

add_library(wvol_render
  src/transfer_function.cpp
  src/tf_parse.cpp
  src/tf_util.cpp
  src/vtk_curve.cpp
  src/tf_presets.cpp
  src/tf_paraview.cpp
  src/tf_slicer.cpp
  src/tf_table.cpp
  src/placement.cpp
  src/camera.cpp
  src/scene.cpp
  src/source.cpp
  src/minmax_octree.cpp
  src/opaque_quadtree.cpp
  src/frame.cpp
  src/page_buffer.cpp
  src/worker.cpp
  src/lod.cpp
  src/level_grid.cpp
  src/coarse_brick.cpp
  src/block_voxels.cpp
  src/brick.cpp
  src/block_list.cpp
  src/object_order.cpp
  src/march_avx2.cpp
  src/ray_order.cpp
  src/tile_pool.cpp
  src/renderer.cpp
  src/slice.cpp
  src/slice_geometry.cpp
  src/slice_exact.cpp
  src/slice_resample.cpp
  src/slice_cells.cpp
  src/slice_histogram.cpp
)
target_include_directories(wvol_render PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(wvol_render
  PUBLIC wvol_codec
  PRIVATE PkgConfig::TINYXML2 nlohmann_json::nlohmann_json)
# No contraction into fused multiply-adds: the scalar and AVX2 kernels, and the x86-64-v3
# and baseline clones of the tile loops, then round every operation alike.
target_compile_options(wvol_render PRIVATE ${WVOL_WARNINGS} -ffp-contract=off)
if(WVOL_SIMD AND CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  target_compile_definitions(wvol_render PRIVATE WVOL_SIMD_AVX2=1)
endif()

# The MPI tile pool (wvol/distributed.h), for the tools: apart, so that wvol_render needs
# no MPI; without WVOL_WITH_MPI it is the one-rank stand-in.
if(WVOL_BUILD_TOOLS)
  add_library(wvol_render_mpi src/distributed.cpp src/distributed_encode.cpp)
  target_link_libraries(wvol_render_mpi PUBLIC wvol_render PRIVATE wvol_formats)
  target_compile_options(wvol_render_mpi PRIVATE ${WVOL_WARNINGS})
  if(WVOL_WITH_MPI)
    target_link_libraries(wvol_render_mpi PRIVATE MPI::MPI_CXX)
    target_compile_definitions(wvol_render_mpi PRIVATE WVOL_WITH_MPI=1)
  endif()
endif()
# Unity files of up to 8 sources: CI builds twice on 2 cores, and each file compiled the
# same headers' templates again (see cli/CMakeLists.txt).
set_target_properties(wvol_render PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 8)
# Its Impl holds types of its anonymous namespace, which GCC warns of once it is included
# into a unity file (-Wsubobject-linkage).
set_source_files_properties(src/renderer.cpp PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
# Its functions are built for AVX2 by attribute: apart, so that nothing of its unity
# neighbours' inline code is.
set_source_files_properties(src/march_avx2.cpp PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
