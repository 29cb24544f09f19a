# The renderer. Uses only the codec's public headers.
pkg_check_modules(TINYXML2 REQUIRED IMPORTED_TARGET GLOBAL tinyxml2)

add_library(wvol_render
  src/transfer_function.cpp
  src/camera.cpp
  src/renderer.cpp
)
target_include_directories(wvol_render PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(wvol_render
  PUBLIC wvol_codec
  PRIVATE PkgConfig::TINYXML2 nlohmann_json::nlohmann_json)
target_compile_options(wvol_render PRIVATE ${WVOL_WARNINGS})
