# Helpers shared by every folder's CMakeLists.

# Fails the configuration on a listed source that does not exist, naming the file and the
# target: a rename must not quietly drop a component or a test. Absolute paths (generated
# files) are left to the build.
function(onav_require_sources target)
  foreach(_f IN LISTS ARGN)
    if(NOT IS_ABSOLUTE ${_f} AND NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${_f})
      message(FATAL_ERROR "${target}: listed source ${CMAKE_CURRENT_SOURCE_DIR}/${_f} does not exist")
    endif()
  endforeach()
endfunction()

# onav_library(NAME SOURCES a.cpp b.cpp DEPS x y [PRIVATE_DEPS z])
# One static library per component; includes are by full path from the repository root.
function(onav_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;PRIVATE_DEPS" ${ARGN})
  if(NOT ARG_SOURCES)
    message(FATAL_ERROR "${name}: no SOURCES listed")
  endif()
  onav_require_sources(${name} ${ARG_SOURCES})
  add_library(${name} STATIC ${ARG_SOURCES})
  set_target_properties(${name} PROPERTIES ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
  target_include_directories(${name} PUBLIC ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}/generated)
  target_compile_options(${name} PRIVATE ${ONAV_WARNINGS})
  target_link_libraries(${name} PUBLIC ${ARG_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
endfunction()

# onav_executable(NAME SOURCES ... DEPS ...)
function(onav_executable name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  if(NOT ARG_SOURCES)
    message(FATAL_ERROR "${name}: no SOURCES listed")
  endif()
  onav_require_sources(${name} ${ARG_SOURCES})
  add_executable(${name} ${ARG_SOURCES})
  target_compile_options(${name} PRIVATE ${ONAV_WARNINGS})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS})
endfunction()

# onav_test(NAME SOURCE file.cpp DEPS ... [LABELS ...] [TIMEOUT s])
# A GoogleTest executable registered with CTest as one test per TEST().
function(onav_test name)
  cmake_parse_arguments(ARG "" "SOURCE;TIMEOUT" "DEPS;LABELS" ${ARGN})
  if(NOT ARG_SOURCE)
    message(FATAL_ERROR "${name}: no SOURCE given")
  endif()
  onav_require_sources(${name} ${ARG_SOURCE})
  add_executable(${name} ${ARG_SOURCE})
  target_compile_options(${name} PRIVATE ${ONAV_WARNINGS})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gtest_main)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  # OMP_WAIT_POLICY=passive: libgomp's spinning workers (libtorch, OpenBLAS) would otherwise
  # starve the other test ctest -j runs beside this one
  set(_properties TIMEOUT ${ARG_TIMEOUT} ENVIRONMENT "OMP_WAIT_POLICY=passive")
  if(ARG_LABELS)
    list(APPEND _properties LABELS "${ARG_LABELS}")
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES ${_properties}
    WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
endfunction()
include(GoogleTest)

# onav_torch_pch(TARGET ...): executables whose files include libtorch reuse onav_policy's
# precompiled <torch/torch.h> (about half of a torch file's compile time). GCC takes a
# precompiled header only with the same flags: -fPIC (the library's) must win over the -fPIE
# CMake gives executables, so it is added last; torch's definitions and our warnings match.
function(onav_torch_pch)
  foreach(t IN LISTS ARGN)
    if(TARGET ${t} AND TARGET onav_policy)
      target_precompile_headers(${t} REUSE_FROM onav_policy)
      target_compile_options(${t} PRIVATE -fPIC -Winvalid-pch)
    endif()
  endforeach()
endfunction()
