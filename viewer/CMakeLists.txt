# wvol view: the browser viewer's server (Boost.Beast) and its page. Uses the codec's,
# formats' and render's public headers only.
find_package(Boost 1.74 REQUIRED)
find_package(nlohmann_json REQUIRED)

# The page is one HTML document with its style and script inlined at build time, so the
# binary serves everything it needs and a single token-checked request loads it.
set(WVOL_PAGE_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/web/index.html
  ${CMAKE_CURRENT_SOURCE_DIR}/web/viewer.css
  ${CMAKE_CURRENT_SOURCE_DIR}/web/camera.js
  ${CMAKE_CURRENT_SOURCE_DIR}/web/frames.js
  ${CMAKE_CURRENT_SOURCE_DIR}/web/slices.js
  ${CMAKE_CURRENT_SOURCE_DIR}/web/tf_editor.js
  ${CMAKE_CURRENT_SOURCE_DIR}/web/main.js)
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/page.cpp
  COMMAND ${CMAKE_COMMAND} -DWEB_DIR=${CMAKE_CURRENT_SOURCE_DIR}/web -DOUT=${CMAKE_CURRENT_BINARY_DIR}/page.cpp
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_page.cmake
  DEPENDS ${WVOL_PAGE_SOURCES} ${CMAKE_CURRENT_SOURCE_DIR}/embed_page.cmake
  VERBATIM)

add_library(wvol_viewer
  src/http_server.cpp
  src/guard.cpp
  src/frame_request.cpp
  src/frame_service.cpp
  src/volume_facts.cpp
  src/routes.cpp
  src/viewer.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/page.cpp)
target_include_directories(wvol_viewer PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(wvol_viewer PUBLIC wvol_codec PRIVATE wvol_render wvol_formats Boost::headers
  nlohmann_json::nlohmann_json Threads::Threads)
target_compile_options(wvol_viewer PRIVATE ${WVOL_WARNINGS})
# Asio's blocking calls without Boost.System's library, and no deprecated Asio names.
target_compile_definitions(wvol_viewer PRIVATE BOOST_ASIO_NO_DEPRECATED BOOST_BEAST_USE_STD_STRING_VIEW)
# Sanitizer builds: the server is glue over the libraries (as the tools are, cli/): at -O0,
# still under ASan and UBSan, Beast's templates compile in a fraction of -O1's time.
if(WVOL_SANITIZE)
  target_compile_options(wvol_viewer PRIVATE -O0)
endif()
# Unity files of up to 8 sources: CI builds twice on 2 cores, and each file compiled the
# same headers' templates again (see cli/CMakeLists.txt).
set_target_properties(wvol_viewer PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 8)
# Its Impl holds types of its anonymous namespace, which GCC warns of once it is included
# into a unity file (-Wsubobject-linkage).
set_source_files_properties(src/http_server.cpp PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
