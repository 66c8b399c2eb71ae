onav_executable(onav-bench SOURCES onav_bench.cpp bench_sim.cpp bench_task.cpp
  DEPS onav_sim onav_task CLI11::CLI11 nlohmann_json::nlohmann_json)
