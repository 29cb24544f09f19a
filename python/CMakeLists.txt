# The Python module `wvol` (pybind11): the compiled core _wvol and the package around it,
# assembled in the build tree as ${PROJECT_BINARY_DIR}/python/wvol, so that
# PYTHONPATH=build/python imports it. It uses only public headers (codec, formats, render, eval).
pybind11_add_module(_wvol MODULE NO_EXTRAS
  src/module.cpp src/errors.cpp src/key.cpp src/selection.cpp src/volume.cpp src/encode.cpp src/render.cpp)
target_link_libraries(_wvol PRIVATE wvol_codec wvol_formats wvol_render wvol_eval)
target_compile_options(_wvol PRIVATE ${WVOL_WARNINGS} -Wno-shadow)
set(WVOL_PYTHON_PACKAGE ${PROJECT_BINARY_DIR}/python/wvol)
set_target_properties(_wvol PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${WVOL_PYTHON_PACKAGE})
add_custom_command(OUTPUT ${WVOL_PYTHON_PACKAGE}/__init__.py
  COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/wvol/__init__.py ${WVOL_PYTHON_PACKAGE}/__init__.py
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/wvol/__init__.py VERBATIM)
add_custom_target(wvol_python_package ALL DEPENDS ${WVOL_PYTHON_PACKAGE}/__init__.py)
add_dependencies(_wvol wvol_python_package)

# `make install`: the package where Debian's /usr/bin/python3 finds it (its default
# scheme: /usr/local/lib/python3.X/dist-packages), or WVOL_PYTHON_SITE; the ParaView
# plugin beside the other shared files.
execute_process(COMMAND ${Python_EXECUTABLE} -c "import sysconfig; print(sysconfig.get_path('platlib'))"
  OUTPUT_VARIABLE WVOL_PYTHON_SITE_DEFAULT OUTPUT_STRIP_TRAILING_WHITESPACE)
set(WVOL_PYTHON_SITE ${WVOL_PYTHON_SITE_DEFAULT} CACHE PATH "Where `make install` puts the wvol Python package")
install(TARGETS _wvol LIBRARY DESTINATION ${WVOL_PYTHON_SITE}/wvol)
install(FILES wvol/__init__.py DESTINATION ${WVOL_PYTHON_SITE}/wvol)
install(FILES paraview/wvol_reader.py DESTINATION ${CMAKE_INSTALL_DATADIR}/wvol/paraview)

if(WVOL_BUILD_TESTS)
  # The tests import the package from the build tree and find the tools and the data by
  # these variables.
  set(WVOL_PYTHON_TEST_ENV
    "PYTHONPATH=${PROJECT_BINARY_DIR}/python"
    "WVOL_TOOL=$<TARGET_FILE:wvol>"
    "WVOL_DATA_DIR=${WVOL_DATA_DIR}"
    "WVOL_VHM_HEAD_WVOL=${PROJECT_BINARY_DIR}/python/vhm_head_keep7.wvol")
  # vhm_head at keep 7, encoded once for every test that reads a real file; without the
  # data it writes nothing, says so, and the tests that need it skip (77).
  add_test(NAME python_fixture_vhm_head
    COMMAND ${CMAKE_COMMAND} -DTOOL=$<TARGET_FILE:wvol> -DINPUT=${WVOL_DATA_DIR}/vhm_head.nhdr
            -DOUTPUT=${PROJECT_BINARY_DIR}/python/vhm_head_keep7.wvol -P ${CMAKE_CURRENT_SOURCE_DIR}/encode_fixture.cmake)
  set_tests_properties(python_fixture_vhm_head PROPERTIES FIXTURES_SETUP wvol_python_vhm_head)

  # pytest: the API on generated volumes (python_api), and on vhm_head (python_data, 77
  # without it). 77 too where pytest is not installed.
  foreach(part api data)
    add_test(NAME python_${part}
      COMMAND ${Python_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/tests/run.py ${part}
      WORKING_DIRECTORY ${PROJECT_BINARY_DIR}/python)
    set_tests_properties(python_${part} PROPERTIES ENVIRONMENT "${WVOL_PYTHON_TEST_ENV}" SKIP_RETURN_CODE 77
      FIXTURES_REQUIRED wvol_python_vhm_head LABELS python TIMEOUT 300)
  endforeach()
endif()

# --- paraview_reader: the ParaView plugin (paraview/wvol_reader.py) read headless in
# pvpython under xvfb-run; 77 without pvpython, xvfb-run or the vhm_head fixture.
if(WVOL_BUILD_TESTS)
  add_test(NAME paraview_reader
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/paraview/run_test.sh ${CMAKE_CURRENT_SOURCE_DIR}/paraview/test_reader.py)
  set_tests_properties(paraview_reader PROPERTIES ENVIRONMENT "${WVOL_PYTHON_TEST_ENV}" SKIP_RETURN_CODE 77
    FIXTURES_REQUIRED wvol_python_vhm_head LABELS "python;release-only" TIMEOUT 300)
endif()

# --- python_examples: every script of python/examples run on small generated inputs by
# examples/test_examples.py (77, a skip, where nibabel, pydicom or imageio is missing).
if(WVOL_BUILD_TESTS)
  add_test(NAME python_examples COMMAND ${Python_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/examples/test_examples.py)
  set_tests_properties(python_examples PROPERTIES ENVIRONMENT "${WVOL_PYTHON_TEST_ENV}" SKIP_RETURN_CODE 77
    LABELS python TIMEOUT 300)
endif()
