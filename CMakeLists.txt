cmake_minimum_required(VERSION 3.25)
project(onav VERSION 0.1.0 LANGUAGES C CXX)

# Release by default: the renderer, the navmesh and the benchmarks are all hot loops.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(ONAV_WERROR "Treat warnings as errors" OFF)
set(ONAV_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Wno-missing-field-initializers)
if(ONAV_WERROR)
  list(APPEND ONAV_WARNINGS -Werror)
endif()

include(cmake/onav.cmake)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(ZLIB REQUIRED)
find_package(Threads REQUIRED)
# libtorch for agent/policy (onav_policy: onav-agent, the trainer and their tests only)
find_package(Torch REQUIRED)
find_package(OpenSSL REQUIRED)

enable_testing()
find_package(GTest REQUIRED)

add_subdirectory(common)
add_subdirectory(idl)
add_subdirectory(server)
add_subdirectory(agent)
add_subdirectory(trainer)
add_subdirectory(python)
add_subdirectory(tests)
include(cmake/install.cmake)
