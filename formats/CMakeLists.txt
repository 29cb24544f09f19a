# Volume-file readers and writers. Uses only the codec's public headers.
find_package(ZLIB REQUIRED)
find_package(PNG REQUIRED)
find_package(JPEG REQUIRED)
find_package(OpenEXR CONFIG REQUIRED)

include(${PROJECT_SOURCE_DIR}/cmake/wvol_niftiio.cmake)
if(NOT WVOL_NIFTIIO_FOUND)
  message(FATAL_ERROR "niftiio not found: install libnifti2-dev (scripts/install-deps.sh core)")
endif()

# DICOM series through GDCM (libgdcm-dev): optional, on when found.
find_package(GDCM CONFIG QUIET)
option(WVOL_WITH_GDCM "Read DICOM series through GDCM" ${GDCM_FOUND})
if(WVOL_WITH_GDCM AND NOT GDCM_FOUND)
  message(FATAL_ERROR "WVOL_WITH_GDCM: GDCM not found (install libgdcm-dev)")
endif()

add_library(wvol_formats
  io/src/file.cpp
  io/src/signals.cpp
  io/src/inflate.cpp
  io/src/voxel_data.cpp
  io/src/nrrd.cpp
  io/src/metaimage.cpp
  io/src/nifti.cpp
  io/src/nifti_header.cpp
  io/src/nifti_write.cpp
  io/src/dicom.cpp
  io/src/raw.cpp
  io/src/volume_stream.cpp
  io/src/png.cpp
  io/src/jpeg.cpp
  io/src/image.cpp
)
target_include_directories(wvol_formats PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/io/include>)
target_link_libraries(wvol_formats PUBLIC wvol_codec PRIVATE ZLIB::ZLIB PNG::PNG JPEG::JPEG OpenEXR::OpenEXR wvol_niftiio)
if(WVOL_WITH_GDCM)
  target_compile_definitions(wvol_formats PRIVATE WVOL_WITH_GDCM=1)
  target_include_directories(wvol_formats PRIVATE ${GDCM_INCLUDE_DIRS})
  target_link_libraries(wvol_formats PRIVATE gdcmMSFF)
  target_sources(wvol_formats PRIVATE
    io/src/dicom_structure.cpp
    io/src/dicom_slice.cpp
    io/src/dicom_arrange.cpp
    io/src/dicom_pixels.cpp
    io/src/dicom_gdcm.cpp
  )
endif()
target_compile_options(wvol_formats PRIVATE ${WVOL_WARNINGS})
