# The challenge: dataset I/O (its own library: it needs no simulator), episodes, sensors,
# actions, metrics, episode generation, failure analysis.
find_package(OpenSSL REQUIRED)

onav_library(onav_task_dataset SOURCES dataset.cpp
  DEPS onav_common Eigen3::Eigen
  PRIVATE_DEPS nlohmann_json::nlohmann_json ZLIB::ZLIB OpenSSL::Crypto)

# the environment: rules, sensors, actions, metrics
onav_library(onav_task_core SOURCES rules.cpp env.cpp
  DEPS onav_sim_core onav_sim_render PRIVATE_DEPS onav_sim_body)

# failure analysis from traces
onav_library(onav_task_failure SOURCES failure.cpp DEPS onav_task_core)

# episode generation: view points, starts, splits
onav_library(onav_task_episodes SOURCES episode_generator.cpp
  DEPS onav_task_dataset onav_sim_core onav_sim_render
  PRIVATE_DEPS onav_sim_procgen onav_sim_io)

# the shortest-path oracle and in-process evaluation
onav_library(onav_task_eval SOURCES oracle.cpp evaluation.cpp
  DEPS onav_task_core onav_task_dataset onav_task_failure PRIVATE_DEPS onav_sim_io)

add_library(onav_task INTERFACE)
target_link_libraries(onav_task INTERFACE onav_task_dataset onav_task_core onav_task_failure
  onav_task_episodes onav_task_eval)
