# The trainer (spec/METHOD.md): configuration, rewards, environments (no libtorch), the
# auxiliary tasks, PPO and the training loop (libtorch), and onav-train.
find_package(yaml-cpp REQUIRED)

onav_library(onav_trainer_core SOURCES config.cpp rewards.cpp vector_env.cpp
  DEPS onav_common onav_policy
  PRIVATE_DEPS yaml-cpp nlohmann_json::nlohmann_json onav_task_core onav_task_dataset onav_task_eval onav_sim_io)
onav_library(onav_trainer SOURCES auxiliary.cpp ppo.cpp trainer.cpp evaluation.cpp
  DEPS onav_trainer_core onav_policy torch
  PRIVATE_DEPS nlohmann_json::nlohmann_json onav_service_run onav_task_core onav_sim_render)
onav_torch_pch(onav_trainer)
onav_executable(onav-train SOURCES main/onav_train.cpp DEPS onav_trainer CLI11::CLI11)
