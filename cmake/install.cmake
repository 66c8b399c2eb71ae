# What `cmake --install` puts where, in four components (docker/*.Dockerfile install one each):
#   server   onav-server, onav-dataset, onav-eval, onav-replay, onav-leaderboard, onav-security
#   agent    onav-agent, and the client library a team links its own C++ agent with:
#            static libraries in lib/onav, headers in include/onav (included as
#            "agent/client/env_client.h"), find_package(onav-client) -> onav::client
#   trainer  onav-train, onav-dataset (to make its split) and the configurations
#   python   the onav module, the habitat package, evaluation_pb2*, onav-habitat-bridge
#            (python/CMakeLists.txt; for Debian's python3's dist-packages under the prefix)
# Each component also carries Cyclone's configurations (share/onav), whose installed path is
# compiled into the binaries (idl/CMakeLists.txt).
include(GNUInstallDirs)

install(TARGETS onav-server onav-dataset onav-eval onav-replay onav-leaderboard onav-security
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT server)
install(TARGETS onav-agent RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT agent)
install(TARGETS onav-train onav-dataset RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT trainer)

foreach(_component server agent trainer python)
  install(FILES ${PROJECT_SOURCE_DIR}/docker/dds/cyclonedds.xml
                ${PROJECT_SOURCE_DIR}/docker/dds/cyclonedds-multihost.xml
                ${PROJECT_SOURCE_DIR}/docker/dds/cyclonedds-container.xml
          DESTINATION ${CMAKE_INSTALL_DATADIR}/onav COMPONENT ${_component})
endforeach()

# the client library: onav_client needs onav_common and, privately, onav_idl and its generated
# types (a static library's private dependencies still have to be linked)
install(TARGETS onav_client onav_idl onav_idl_generated onav_common
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}/onav COMPONENT agent)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/common/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/onav/common
        COMPONENT agent FILES_MATCHING PATTERN "*.h")
install(FILES ${PROJECT_SOURCE_DIR}/agent/client/env_client.h ${PROJECT_SOURCE_DIR}/agent/client/observation.h
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/onav/agent/client COMPONENT agent)
file(RELATIVE_PATH ONAV_INCLUDE_FROM_CONFIG "/prefix/${CMAKE_INSTALL_LIBDIR}/cmake/onav-client"
     "/prefix/${CMAKE_INSTALL_INCLUDEDIR}")
configure_file(${PROJECT_SOURCE_DIR}/cmake/onav-client-config.cmake
               ${PROJECT_BINARY_DIR}/onav-client-config.cmake @ONLY)
install(FILES ${PROJECT_BINARY_DIR}/onav-client-config.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/onav-client COMPONENT agent)

# the trainer's configurations (extends: paths are relative to each file)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/trainer/configs/ DESTINATION ${CMAKE_INSTALL_DATADIR}/onav/configs
        COMPONENT trainer FILES_MATCHING PATTERN "*.yaml")
