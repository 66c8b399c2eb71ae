onav_executable(onav-dataset SOURCES onav_dataset.cpp
  DEPS onav_sim CLI11::CLI11 nlohmann_json::nlohmann_json)
