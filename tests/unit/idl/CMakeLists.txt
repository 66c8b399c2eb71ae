# Real Cyclone DDS on loopback (a domain and service name per test process).
onav_test(dds_test SOURCE dds_test.cpp DEPS onav_idl LABELS dds TIMEOUT 120)
# identity directories minted by the real onav-security (openssl)
onav_test(security_test SOURCE security_test.cpp DEPS onav_idl LABELS dds TIMEOUT 120)
if(TARGET security_test AND TARGET onav-security)
  target_compile_definitions(security_test PRIVATE ONAV_SECURITY_BIN="$<TARGET_FILE:onav-security>")
  add_dependencies(security_test onav-security)
endif()

# Compatibility across protocol versions: a client built against v2/objectnav.idl (same C
# names, so its own copy of the wrappers and no onav_idl) against dds_test as a v1 server.
if(TARGET dds_test)
  find_package(CycloneDDS REQUIRED)
  idlc_generate(TARGET onav_idl_v2_types FILES v2/objectnav.idl)
  get_target_property(_v2_generated onav_idl_v2_types INTERFACE_SOURCES)
  add_library(onav_idl_v2 STATIC ${_v2_generated} ${PROJECT_SOURCE_DIR}/idl/dds.cpp
              ${PROJECT_SOURCE_DIR}/idl/messages.cpp ${PROJECT_SOURCE_DIR}/idl/security.cpp)
  add_dependencies(onav_idl_v2 onav_idl_v2_types_generate)
  set_source_files_properties(${_v2_generated} PROPERTIES COMPILE_OPTIONS -w)
  # "idl/objectnav.h" is the v2 header here (build/tests/unit/idl/objectnav.h)
  target_include_directories(onav_idl_v2 BEFORE PUBLIC ${CMAKE_CURRENT_BINARY_DIR}/..)
  target_include_directories(onav_idl_v2 PUBLIC ${PROJECT_SOURCE_DIR})
  find_package(OpenSSL REQUIRED)
  target_link_libraries(onav_idl_v2 PUBLIC CycloneDDS::ddsc onav_common PRIVATE OpenSSL::Crypto)
  target_compile_definitions(onav_idl_v2 PRIVATE
    ONAV_DDS_CONFIG_SOURCE="${PROJECT_SOURCE_DIR}/docker/dds/cyclonedds.xml")
  onav_test(dds_compat_test SOURCE dds_compat_test.cpp DEPS onav_idl_v2 LABELS dds TIMEOUT 60)
  target_compile_definitions(dds_compat_test PRIVATE ONAV_DDS_TEST_BIN="$<TARGET_FILE:dds_test>")
  add_dependencies(dds_compat_test dds_test)
endif()
