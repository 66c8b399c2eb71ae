onav_executable(onav-bench SOURCES onav_bench.cpp bench_sim.cpp
  DEPS onav_sim CLI11::CLI11 nlohmann_json::nlohmann_json)
