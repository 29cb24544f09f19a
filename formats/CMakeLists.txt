# Volume-file readers and writers. Uses only the codec's public headers.
add_library(wvol_formats
  io/src/file.cpp
  io/src/nrrd.cpp
  io/src/raw.cpp
  io/src/png.cpp
  io/src/image.cpp
)
target_include_directories(wvol_formats PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/io/include>)
target_link_libraries(wvol_formats PUBLIC wvol_codec PRIVATE ZLIB::ZLIB PNG::PNG OpenEXR::OpenEXR)
target_compile_options(wvol_formats PRIVATE ${WVOL_WARNINGS})
