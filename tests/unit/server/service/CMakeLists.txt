onav_test(journal_test SOURCE journal_test.cpp DEPS onav_service_run)
onav_test(results_test SOURCE results_test.cpp DEPS onav_service_run nlohmann_json::nlohmann_json)
onav_test(leaderboard_test SOURCE leaderboard_test.cpp DEPS onav_service_run)
# the request handler in process (no DDS): session logic, bad requests, a fuzz loop
onav_test(handler_test SOURCE handler_test.cpp DEPS onav_service onav_task_episodes TIMEOUT 300)
if(TARGET handler_test)
  target_compile_definitions(handler_test PRIVATE ONAV_TEST_CACHE_DIR="${CMAKE_CURRENT_BINARY_DIR}/handler_test-data")
endif()
# one run of a split in process (service::Run, service::play) with the oracle and the baselines
onav_test(run_test SOURCE run_test.cpp DEPS onav_service onav_baselines onav_task_eval onav_task_episodes
  nlohmann_json::nlohmann_json TIMEOUT 300)
if(TARGET run_test)
  target_compile_definitions(run_test PRIVATE ONAV_TEST_CACHE_DIR="${CMAKE_CURRENT_BINARY_DIR}/run_test-data")
endif()
# the step loop allocates nothing after the first episode (environment and handler)
onav_test(step_alloc_test SOURCE step_alloc_test.cpp DEPS onav_service onav_task_eval onav_task_episodes TIMEOUT 300)
if(TARGET step_alloc_test)
  target_compile_definitions(step_alloc_test PRIVATE ONAV_TEST_CACHE_DIR="${CMAKE_CURRENT_BINARY_DIR}/step_alloc_test-data")
endif()
# the version names the commit at build time
onav_test(version_test SOURCE version_test.cpp DEPS onav_service_run)
if(TARGET version_test)
  target_compile_definitions(version_test PRIVATE ONAV_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                             ONAV_PROJECT_VERSION="${PROJECT_VERSION}")
endif()
