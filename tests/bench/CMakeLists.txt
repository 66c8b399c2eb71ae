# The naive one-draw rendering baseline of the sim suite (renderer_test holds it to the
# Renderer's shading); benchmark code, kept out of the simulator.
onav_library(onav_bench_bare SOURCES bare_draw.cpp DEPS onav_sim_render PRIVATE_DEPS ${GLES_LIBRARY})

onav_executable(onav-bench SOURCES onav_bench.cpp bench_sim.cpp bench_task.cpp bench_dds.cpp
  DEPS onav_sim onav_task onav_idl onav_bench_bare CLI11::CLI11 nlohmann_json::nlohmann_json)

# The dds suite's gRPC comparison: built where libgrpc++-dev and protobuf-compiler-grpc are
# installed (scripts/setup installs them); without them onav-bench dds says so and skips it.
find_package(Protobuf QUIET)
find_package(gRPC CONFIG QUIET)
find_program(ONAV_GRPC_CPP_PLUGIN grpc_cpp_plugin)
if(TARGET onav-bench AND Protobuf_FOUND AND Protobuf_PROTOC_EXECUTABLE AND TARGET gRPC::grpc++
   AND ONAV_GRPC_CPP_PLUGIN)
  set(_proto ${CMAKE_CURRENT_SOURCE_DIR}/bench_dds_grpc.proto)
  set(_out ${PROJECT_BINARY_DIR}/tests/bench)
  set(_gen ${_out}/bench_dds_grpc.pb.cc ${_out}/bench_dds_grpc.pb.h
           ${_out}/bench_dds_grpc.grpc.pb.cc ${_out}/bench_dds_grpc.grpc.pb.h)
  add_custom_command(OUTPUT ${_gen}
    COMMAND ${Protobuf_PROTOC_EXECUTABLE} -I${PROJECT_SOURCE_DIR} --cpp_out=${PROJECT_BINARY_DIR}
            --grpc_out=${PROJECT_BINARY_DIR} --plugin=protoc-gen-grpc=${ONAV_GRPC_CPP_PLUGIN} ${_proto}
    DEPENDS ${_proto} VERBATIM)
  # generated code: without our warnings
  add_library(onav_bench_grpc_gen STATIC ${_gen})
  target_compile_options(onav_bench_grpc_gen PRIVATE -w)
  target_include_directories(onav_bench_grpc_gen PUBLIC ${PROJECT_BINARY_DIR})
  target_link_libraries(onav_bench_grpc_gen PUBLIC gRPC::grpc++ protobuf::libprotobuf)
  target_sources(onav-bench PRIVATE bench_dds_grpc.cpp)
  target_link_libraries(onav-bench PRIVATE onav_bench_grpc_gen)
  target_compile_definitions(onav-bench PRIVATE ONAV_BENCH_GRPC=1)
  message(STATUS "onav-bench dds: with the gRPC comparison")
else()
  message(STATUS "onav-bench dds: without the gRPC comparison (libgrpc++-dev protobuf-compiler-grpc missing)")
endif()

# The policy suite: libtorch (onav_policy) is linked into onav-bench only for it.
if(TARGET onav-bench AND TARGET onav_policy)
  target_sources(onav-bench PRIVATE bench_policy.cpp)
  target_link_libraries(onav-bench PRIVATE onav_policy torch)
  target_compile_definitions(onav-bench PRIVATE ONAV_BENCH_POLICY=1)
endif()

# The train suite: the whole training loop of the default configuration (onav_trainer).
if(TARGET onav-bench AND TARGET onav_trainer)
  target_sources(onav-bench PRIVATE bench_train.cpp)
  target_link_libraries(onav-bench PRIVATE onav_trainer onav_task_episodes onav_sim_render)
  target_compile_definitions(onav-bench PRIVATE ONAV_BENCH_TRAIN=1)
endif()

# The learn suite: one PPO update of the trainer's default configuration (onav_trainer).
if(TARGET onav-bench AND TARGET onav_trainer)
  target_sources(onav-bench PRIVATE bench_learn.cpp bench_curriculum.cpp)
  target_link_libraries(onav-bench PRIVATE onav_trainer)
  target_compile_definitions(onav-bench PRIVATE ONAV_BENCH_LEARN=1)
endif()

# The python suite (bench_python.py): where the Python module is built
if(TARGET onav-bench AND TARGET _onav)
  target_compile_definitions(onav-bench PRIVATE ONAV_BENCH_PYTHON="${ONAV_PYTHON}"
    ONAV_BENCH_PYTHON_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/bench_python.py"
    ONAV_BENCH_PYTHON_PATH="${CMAKE_BINARY_DIR}/python" ONAV_BENCH_BIN="${CMAKE_BINARY_DIR}/bin")
  add_dependencies(onav-bench onav_python)
endif()
