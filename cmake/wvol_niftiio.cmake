# niftiio (libnifti2-dev) as the imported target wvol_niftiio, for the build and for
# find_package(wvol) alike. Debian 12's NIFTIConfig.cmake names files under /usr/lib
# instead of the multiarch directory, so find_package(NIFTI) fails there: the library and
# header are found directly. Sets WVOL_NIFTIIO_FOUND.
set(WVOL_NIFTIIO_FOUND TRUE)
if(NOT TARGET wvol_niftiio)
  find_path(WVOL_NIFTI_INCLUDE_DIR nifti2_io.h PATH_SUFFIXES nifti)
  find_library(WVOL_NIFTI2_LIBRARY nifti2)
  find_library(WVOL_ZNZ_LIBRARY znz)
  if(WVOL_NIFTI_INCLUDE_DIR AND WVOL_NIFTI2_LIBRARY AND WVOL_ZNZ_LIBRARY)
    add_library(wvol_niftiio INTERFACE IMPORTED)
    target_include_directories(wvol_niftiio INTERFACE ${WVOL_NIFTI_INCLUDE_DIR})
    target_link_libraries(wvol_niftiio INTERFACE ${WVOL_NIFTI2_LIBRARY} ${WVOL_ZNZ_LIBRARY} ZLIB::ZLIB m)
    target_compile_definitions(wvol_niftiio INTERFACE HAVE_ZLIB)
  else()
    set(WVOL_NIFTIIO_FOUND FALSE)
  endif()
endif()
