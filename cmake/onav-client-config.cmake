# find_package(onav-client) -> the imported target onav::client: onav's client library
# (agent/client/env_client.h, docs/PROTOCOL.md), installed by `cmake --install` (component
# agent) and in the onav-agent image. Link it and write your agent's step loop:
#   find_package(onav-client REQUIRED)
#   target_link_libraries(my-agent PRIVATE onav::client)
include(CMakeFindDependencyMacro)
find_dependency(CycloneDDS)
find_dependency(OpenSSL)  # libcrypto: the client checks its DDS Security identity (idl/security.h)
find_dependency(Threads)

# this file is in LIBDIR/cmake/onav-client; the archives in LIBDIR/onav
get_filename_component(_onav_lib "${CMAKE_CURRENT_LIST_DIR}/../../onav" ABSOLUTE)
get_filename_component(_onav_include "${CMAKE_CURRENT_LIST_DIR}/@ONAV_INCLUDE_FROM_CONFIG@" ABSOLUTE)
foreach(_onav_archive onav_client onav_idl onav_idl_generated onav_common)
  if(NOT EXISTS "${_onav_lib}/lib${_onav_archive}.a")
    message(FATAL_ERROR "onav-client: ${_onav_lib}/lib${_onav_archive}.a is missing (a partial install?)")
  endif()
endforeach()

if(NOT TARGET onav::client)
  add_library(onav::client INTERFACE IMPORTED)
  set_target_properties(onav::client PROPERTIES
    INTERFACE_INCLUDE_DIRECTORIES "${_onav_include}/onav"
    INTERFACE_COMPILE_FEATURES cxx_std_20
    INTERFACE_LINK_LIBRARIES
      "${_onav_lib}/libonav_client.a;${_onav_lib}/libonav_idl.a;${_onav_lib}/libonav_idl_generated.a;${_onav_lib}/libonav_common.a;CycloneDDS::ddsc;OpenSSL::Crypto;Threads::Threads")
endif()
unset(_onav_lib)
unset(_onav_include)
