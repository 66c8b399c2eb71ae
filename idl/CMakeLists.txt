# The protocol: objectnav.idl compiled by idlc (C types), Cyclone DDS wrappers and the RPC layer.
find_package(CycloneDDS REQUIRED)
find_package(OpenSSL REQUIRED)  # libcrypto: security.cpp checks identities before Cyclone does

# idlc_generate makes an INTERFACE library whose sources (objectnav.c/.h, in this build folder)
# would be compiled into every consumer; compile them once here instead, without our warnings
# (generated code), and include them as "idl/objectnav.h" from the build root.
idlc_generate(TARGET onav_idl_types FILES objectnav.idl)
get_target_property(_onav_idl_generated onav_idl_types INTERFACE_SOURCES)
add_library(onav_idl_generated STATIC ${_onav_idl_generated})
add_dependencies(onav_idl_generated onav_idl_types_generate)
target_compile_options(onav_idl_generated PRIVATE -w)
target_include_directories(onav_idl_generated PUBLIC ${PROJECT_BINARY_DIR} ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(onav_idl_generated PUBLIC CycloneDDS::ddsc)
set_target_properties(onav_idl_generated PROPERTIES ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

include(GNUInstallDirs)
onav_library(onav_idl SOURCES dds.cpp messages.cpp rpc.cpp security.cpp
  DEPS onav_idl_generated onav_common Threads::Threads PRIVATE_DEPS OpenSSL::Crypto)
target_compile_definitions(onav_idl PRIVATE
  ONAV_DDS_CONFIG_INSTALLED="${CMAKE_INSTALL_FULL_DATADIR}/onav/cyclonedds.xml"
  ONAV_DDS_CONFIG_SOURCE="${PROJECT_SOURCE_DIR}/docker/dds/cyclonedds.xml")

# the default configuration travels with the binaries (dds::default_config_path()):
# cmake/install.cmake installs it with each component
