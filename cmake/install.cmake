# The installed package: find_package(wvol) gives wvol::codec, wvol::formats and
# wvol::render (cmake/wvolConfig.cmake.in), and pkg-config gives the codec (wvol-codec).
# Each part is its own export set, with the dependencies it needs found beside it, so a
# user of the codec alone needs only zstd and xxHash.
include(CMakePackageConfigHelpers)
set(WVOL_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/wvol)

# wvol_install_part(PART TARGET HEADER...): the library, its public headers and its
# export set wvol-PART-targets.cmake, with wvol-PART-dependencies.cmake beside it.
function(wvol_install_part part target)
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${part})
  target_include_directories(${target} INTERFACE $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  install(TARGETS ${target} EXPORT wvol-${part}-targets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  if(ARGN)
    install(FILES ${ARGN} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/wvol)
  endif()
  install(EXPORT wvol-${part}-targets NAMESPACE wvol:: DESTINATION ${WVOL_CMAKE_DIR})
  configure_file(${PROJECT_SOURCE_DIR}/cmake/wvol-${part}-dependencies.cmake
    ${PROJECT_BINARY_DIR}/package/wvol-${part}-dependencies.cmake @ONLY)
  install(FILES ${PROJECT_BINARY_DIR}/package/wvol-${part}-dependencies.cmake DESTINATION ${WVOL_CMAKE_DIR})
  set_property(GLOBAL APPEND PROPERTY WVOL_INSTALLED_PARTS ${part})
endfunction()

# The codec's headers are installed by codec/CMakeLists.txt, the whole of include/wvol.
wvol_install_part(codec wvol_codec)
if(TARGET wvol_formats)
  install(FILES ${PROJECT_SOURCE_DIR}/cmake/wvol_niftiio.cmake DESTINATION ${WVOL_CMAKE_DIR})
  wvol_install_part(formats wvol_formats
    ${PROJECT_SOURCE_DIR}/formats/io/include/wvol/volume_io.h ${PROJECT_SOURCE_DIR}/formats/io/include/wvol/image_io.h
    ${PROJECT_SOURCE_DIR}/formats/io/include/wvol/signals.h)
endif()
if(TARGET wvol_render)
  wvol_install_part(render wvol_render
    ${PROJECT_SOURCE_DIR}/render/include/wvol/render.h ${PROJECT_SOURCE_DIR}/render/include/wvol/scene.h
    ${PROJECT_SOURCE_DIR}/render/include/wvol/slice.h)
endif()

get_property(WVOL_INSTALLED_PARTS GLOBAL PROPERTY WVOL_INSTALLED_PARTS)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/wvolConfig.cmake.in
  ${PROJECT_BINARY_DIR}/package/wvolConfig.cmake INSTALL_DESTINATION ${WVOL_CMAKE_DIR})
# 0.x: a new minor version may break the API.
write_basic_package_version_file(${PROJECT_BINARY_DIR}/package/wvolConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/package/wvolConfig.cmake ${PROJECT_BINARY_DIR}/package/wvolConfigVersion.cmake
  DESTINATION ${WVOL_CMAKE_DIR})

# pkg-config, relocatable: the prefix is found from the .pc file's own place.
file(RELATIVE_PATH WVOL_PC_PREFIX_FROM_PCDIR ${CMAKE_INSTALL_FULL_LIBDIR}/pkgconfig ${CMAKE_INSTALL_PREFIX})
configure_file(${PROJECT_SOURCE_DIR}/cmake/wvol-codec.pc.in ${PROJECT_BINARY_DIR}/package/wvol-codec.pc @ONLY)
install(FILES ${PROJECT_BINARY_DIR}/package/wvol-codec.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
