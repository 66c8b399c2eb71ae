# The evaluation service: the run directory (journal, claims, results, traces) and the DDS
# service (sessions, dispatch).
onav_library(onav_service_run SOURCES journal.cpp results.cpp
  DEPS onav_task_core onav_task_failure onav_task_dataset
  PRIVATE_DEPS onav_task_eval nlohmann_json::nlohmann_json)
