onav_executable(onav-dataset SOURCES onav_dataset.cpp
  DEPS onav_sim onav_task_episodes onav_task_dataset CLI11::CLI11 nlohmann_json::nlohmann_json)
onav_executable(onav-eval SOURCES onav_eval.cpp
  DEPS onav_task_eval onav_sim CLI11::CLI11 nlohmann_json::nlohmann_json)
