# The evaluation service: one run of a split (scheduling and recording, whichever way the agent
# connects) over its run directory (journal, claims, results, traces), and the DDS service
# (sessions, dispatch).
# the version each binary reports (results.json's server_version, onav-server --version): the
# commit at build time, not at configure time (cmake/version.cmake writes the header)
set(_onav_version_h ${PROJECT_BINARY_DIR}/generated/onav_version.h)
add_custom_target(onav_version
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DBASE=${PROJECT_VERSION} -DOUT=${_onav_version_h}
          -P ${PROJECT_SOURCE_DIR}/cmake/version.cmake
  BYPRODUCTS ${_onav_version_h}
  COMMENT "onav version"
  VERBATIM)
onav_library(onav_service_run SOURCES journal.cpp leaderboard.cpp results.cpp run.cpp version.cpp
  DEPS onav_task_core onav_task_failure onav_task_dataset onav_task_eval onav_sim_io
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
if(TARGET onav_service_run)
  add_dependencies(onav_service_run onav_version)
endif()

# the DDS service: the request handler (sessions over task::Environment) and onav-server's loop
onav_library(onav_service SOURCES handler.cpp server.cpp
  DEPS onav_service_run onav_idl onav_task_core onav_task_dataset onav_sim_render onav_sim_io
  PRIVATE_DEPS onav_task_eval onav_task_failure)
