# The Python module `wvol` (pybind11): the compiled core _wvol and the package around it,
# assembled in the build tree as ${PROJECT_BINARY_DIR}/python/wvol, so that
# PYTHONPATH=build/python imports it. It uses only public headers (codec, formats, render, eval).
pybind11_add_module(_wvol MODULE NO_EXTRAS
  src/module.cpp src/errors.cpp src/key.cpp src/selection.cpp src/volume.cpp src/encode.cpp src/render.cpp)
target_link_libraries(_wvol PRIVATE wvol_codec wvol_formats wvol_render wvol_eval)
target_compile_options(_wvol PRIVATE ${WVOL_WARNINGS} -Wno-shadow)
set(WVOL_PYTHON_PACKAGE ${PROJECT_BINARY_DIR}/python/wvol)
set_target_properties(_wvol PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${WVOL_PYTHON_PACKAGE})
add_custom_command(TARGET _wvol POST_BUILD
  COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/wvol/__init__.py
          ${WVOL_PYTHON_PACKAGE}/__init__.py VERBATIM)

# `make install`: the package where Debian's /usr/bin/python3 finds it (its default
# scheme: /usr/local/lib/python3.X/dist-packages), or WVOL_PYTHON_SITE; the ParaView
# plugin beside the other shared files.
execute_process(COMMAND ${Python_EXECUTABLE} -c "import sysconfig; print(sysconfig.get_path('platlib'))"
  OUTPUT_VARIABLE WVOL_PYTHON_SITE_DEFAULT OUTPUT_STRIP_TRAILING_WHITESPACE)
set(WVOL_PYTHON_SITE ${WVOL_PYTHON_SITE_DEFAULT} CACHE PATH "Where `make install` puts the wvol Python package")
install(TARGETS _wvol LIBRARY DESTINATION ${WVOL_PYTHON_SITE}/wvol)
install(FILES wvol/__init__.py DESTINATION ${WVOL_PYTHON_SITE}/wvol)
install(FILES paraview/wvol_reader.py DESTINATION ${CMAKE_INSTALL_DATADIR}/wvol/paraview)
