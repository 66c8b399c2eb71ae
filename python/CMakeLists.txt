# The Python side (docs/HABITAT.md): onav's module over the client library (pybind11), the
# habitat compatibility package, habitat's remote protocol (evaluation_pb2*, generated from
# evaluation.proto) and onav-habitat-bridge, all for Debian's python3: ONAV_PYTHON, not the
# python3 found first on PATH, which may be another one without Debian's packages. Laid out in
# build/python (PYTHONPATH=build/python), installed by `cmake --install --component python`.
set(ONAV_PYTHON /usr/bin/python3 CACHE FILEPATH "the Python interpreter onav's module is built for")
set(Python_EXECUTABLE ${ONAV_PYTHON})
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 2.10 CONFIG QUIET)
if(NOT pybind11_FOUND)
  message(STATUS "onav: no pybind11 (pybind11-dev): the Python module is not built")
  return()
endif()
set(ONAV_PYTHON_DIR ${CMAKE_BINARY_DIR}/python PARENT_SCOPE)
set(_out ${CMAKE_BINARY_DIR}/python)

pybind11_add_module(_onav MODULE onav_module.cpp)
target_compile_options(_onav PRIVATE ${ONAV_WARNINGS})
target_link_libraries(_onav PRIVATE onav_client)
set_target_properties(_onav PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${_out}/onav)

# the pure-Python packages, copied beside the module at every build (they are small)
file(GLOB_RECURSE _sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/onav/*.py
  ${CMAKE_CURRENT_SOURCE_DIR}/habitat/*.py ${CMAKE_CURRENT_SOURCE_DIR}/onav_habitat_bridge.py)
set(_copied)
foreach(_f ${_sources})
  file(RELATIVE_PATH _rel ${CMAKE_CURRENT_SOURCE_DIR} ${_f})
  add_custom_command(OUTPUT ${_out}/${_rel} COMMAND ${CMAKE_COMMAND} -E copy ${_f} ${_out}/${_rel}
    DEPENDS ${_f} COMMENT "python/${_rel}" VERBATIM)
  list(APPEND _copied ${_out}/${_rel})
endforeach()

# habitat's remote protocol: evaluation_pb2.py (protoc) and evaluation_pb2_grpc.py (gRPC's
# Python plugin), top-level modules, as habitat's remote_evaluate imports them
find_program(ONAV_GRPC_PYTHON_PLUGIN grpc_python_plugin REQUIRED)
find_program(ONAV_PROTOC protoc REQUIRED)
add_custom_command(OUTPUT ${_out}/evaluation_pb2.py ${_out}/evaluation_pb2_grpc.py
  COMMAND ${ONAV_PROTOC} -I${CMAKE_CURRENT_SOURCE_DIR} --python_out=${_out} --grpc_python_out=${_out}
    --plugin=protoc-gen-grpc_python=${ONAV_GRPC_PYTHON_PLUGIN} ${CMAKE_CURRENT_SOURCE_DIR}/evaluation.proto
  DEPENDS evaluation.proto COMMENT "python/evaluation.proto" VERBATIM)
add_custom_target(onav_python ALL DEPENDS ${_copied} ${_out}/evaluation_pb2.py ${_out}/evaluation_pb2_grpc.py _onav)

execute_process(COMMAND ${ONAV_PYTHON} -c "import sys; print(f'{sys.version_info[0]}.{sys.version_info[1]}')"
  OUTPUT_VARIABLE _version OUTPUT_STRIP_TRAILING_WHITESPACE)
set(ONAV_PYTHON_SITE lib/python${_version}/dist-packages CACHE STRING "where `--component python` installs, under the prefix")
install(TARGETS _onav LIBRARY DESTINATION ${ONAV_PYTHON_SITE}/onav COMPONENT python)
install(DIRECTORY onav habitat DESTINATION ${ONAV_PYTHON_SITE} COMPONENT python FILES_MATCHING PATTERN "*.py")
install(FILES ${_out}/evaluation_pb2.py ${_out}/evaluation_pb2_grpc.py DESTINATION ${ONAV_PYTHON_SITE} COMPONENT python)
install(PROGRAMS onav_habitat_bridge.py DESTINATION bin RENAME onav-habitat-bridge COMPONENT python)
