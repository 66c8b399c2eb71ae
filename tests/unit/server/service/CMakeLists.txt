onav_test(journal_test SOURCE journal_test.cpp DEPS onav_service_run)
onav_test(results_test SOURCE results_test.cpp DEPS onav_service_run nlohmann_json::nlohmann_json)
