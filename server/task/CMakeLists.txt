# The challenge: dataset I/O (its own library: it needs no simulator), episodes, sensors,
# actions, metrics, episode generation, failure analysis.
find_package(OpenSSL REQUIRED)

onav_library(onav_task_dataset SOURCES dataset.cpp
  DEPS onav_common Eigen3::Eigen
  PRIVATE_DEPS nlohmann_json::nlohmann_json ZLIB::ZLIB OpenSSL::Crypto)
