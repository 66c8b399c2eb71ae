# onav's Python side under pytest (Debian's python3-pytest, run by ONAV_PYTHON, never the
# python3 found first on PATH): the module against a real onav-server, the habitat package
# locally and through onav-habitat-bridge. One ctest per file, so ctest -j runs them side by side.
if(NOT TARGET _onav)
  return()
endif()
foreach(_file test_onav test_habitat)
  add_test(NAME python.${_file}
    COMMAND ${ONAV_PYTHON} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/${_file}.py)
  set_tests_properties(python.${_file} PROPERTIES LABELS python TIMEOUT 600
    ENVIRONMENT "ONAV_BUILD_DIR=${CMAKE_BINARY_DIR};PYTHONPATH=${CMAKE_BINARY_DIR}/python;OMP_WAIT_POLICY=passive;PYTHONDONTWRITEBYTECODE=1")
endforeach()
