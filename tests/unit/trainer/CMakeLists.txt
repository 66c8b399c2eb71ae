# The trainer's tests: configuration and rewards (plain C++), PPO and the auxiliary losses
# against hand-computed numbers, and a short real run (resume exactness, onav-agent's loader).
if(TARGET onav_trainer)
  onav_test(trainer_config_test SOURCE config_test.cpp DEPS onav_trainer_core)
  target_compile_definitions(trainer_config_test PRIVATE ONAV_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  onav_test(trainer_rewards_test SOURCE rewards_test.cpp DEPS onav_trainer_core)
  onav_test(trainer_events_test SOURCE events_test.cpp DEPS onav_trainer_events onav_trainer_events_gen)
  onav_test(trainer_ppo_test SOURCE ppo_test.cpp DEPS onav_trainer torch)
  onav_test(trainer_auxiliary_test SOURCE auxiliary_test.cpp DEPS onav_trainer torch)
  onav_test(trainer_run_test SOURCE run_test.cpp DEPS onav_trainer onav_task onav_sim onav_service_run torch TIMEOUT 600)
  target_compile_definitions(trainer_run_test PRIVATE ONAV_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  onav_test(trainer_segmenter_test SOURCE segmenter_test.cpp DEPS onav_trainer onav_task onav_sim torch TIMEOUT 300)
  onav_torch_pch(trainer_ppo_test trainer_auxiliary_test trainer_run_test trainer_segmenter_test)
endif()
