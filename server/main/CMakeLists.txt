onav_executable(onav-dataset SOURCES onav_dataset.cpp
  DEPS onav_sim onav_task_episodes onav_task_dataset CLI11::CLI11 nlohmann_json::nlohmann_json)
onav_executable(onav-eval SOURCES onav_eval.cpp
  DEPS onav_service_run onav_task_eval onav_baselines onav_sim CLI11::CLI11 nlohmann_json::nlohmann_json)
# onav-replay renders a trace as a video: OpenCV's videoio (FFmpeg), private to the tool
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio)
onav_executable(onav-replay SOURCES onav_replay.cpp
  DEPS onav_service_run onav_sim_render onav_sim_io onav_sim_viz CLI11::CLI11 ${OpenCV_LIBS})
if(TARGET onav-replay)
  target_include_directories(onav-replay SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
endif()
# onav-server: the evaluation service over DDS
onav_executable(onav-leaderboard SOURCES onav_leaderboard.cpp DEPS onav_service_run CLI11::CLI11)
onav_executable(onav-server SOURCES onav_server.cpp
  DEPS onav_service CLI11::CLI11 nlohmann_json::nlohmann_json)
# onav-security: the CA, identities and permissions of a secure evaluation (openssl's command)
onav_executable(onav-security SOURCES onav_security.cpp DEPS onav_idl CLI11::CLI11)
