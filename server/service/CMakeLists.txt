# The evaluation service: one run of a split (scheduling and recording, whichever way the agent
# connects) over its run directory (journal, claims, results, traces), and the DDS service
# (sessions, dispatch).
execute_process(COMMAND git describe --always --dirty --tags
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} OUTPUT_VARIABLE _onav_git OUTPUT_STRIP_TRAILING_WHITESPACE
  ERROR_QUIET RESULT_VARIABLE _onav_git_rc)
set(ONAV_VERSION_STRING ${PROJECT_VERSION})
if(_onav_git_rc EQUAL 0 AND _onav_git)
  set(ONAV_VERSION_STRING "${PROJECT_VERSION}-g${_onav_git}")
endif()
onav_library(onav_service_run SOURCES journal.cpp leaderboard.cpp results.cpp run.cpp
  DEPS onav_task_core onav_task_failure onav_task_dataset onav_task_eval onav_sim_io
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
if(TARGET onav_service_run)
  target_compile_definitions(onav_service_run PRIVATE ONAV_VERSION="${ONAV_VERSION_STRING}")
endif()

# the DDS service: the request handler (sessions over task::Environment) and onav-server's loop
onav_library(onav_service SOURCES handler.cpp server.cpp
  DEPS onav_service_run onav_idl onav_task_core onav_task_dataset onav_sim_render onav_sim_io
  PRIVATE_DEPS onav_task_eval onav_task_failure)
