# The trainer (spec/METHOD.md): configuration, rewards, environments (no libtorch), the
# auxiliary tasks, PPO and the training loop (libtorch), and onav-train.
find_package(yaml-cpp REQUIRED)

onav_library(onav_trainer_core SOURCES config.cpp rewards.cpp vector_env.cpp
  DEPS onav_common onav_policy
  PRIVATE_DEPS yaml-cpp nlohmann_json::nlohmann_json onav_task_core onav_task_dataset onav_task_eval onav_sim_io)
# TensorBoard's event files: Debian's protobuf for the records, ISA-L's CRC-32C (libisal-dev:
# Debian 12 packages no other CRC-32C library for C++) for the framing; scripts/setup installs both
find_package(Protobuf REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(ISAL REQUIRED IMPORTED_TARGET libisal)
set(_events_gen ${PROJECT_BINARY_DIR}/trainer/events.pb.cc ${PROJECT_BINARY_DIR}/trainer/events.pb.h)
add_custom_command(OUTPUT ${_events_gen}
  COMMAND ${Protobuf_PROTOC_EXECUTABLE} -I${PROJECT_SOURCE_DIR} --cpp_out=${PROJECT_BINARY_DIR}
          ${CMAKE_CURRENT_SOURCE_DIR}/events.proto
  DEPENDS events.proto VERBATIM)
# generated code: without our warnings
add_library(onav_trainer_events_gen STATIC ${_events_gen})
target_compile_options(onav_trainer_events_gen PRIVATE -w)
target_include_directories(onav_trainer_events_gen SYSTEM PUBLIC ${PROJECT_BINARY_DIR})
target_link_libraries(onav_trainer_events_gen PUBLIC protobuf::libprotobuf)
onav_library(onav_trainer_events SOURCES events.cpp DEPS onav_common
  PRIVATE_DEPS onav_trainer_events_gen PkgConfig::ISAL)

onav_library(onav_trainer SOURCES auxiliary.cpp average.cpp distributed.cpp ppo.cpp trainer.cpp evaluation.cpp segmenter.cpp
  DEPS onav_trainer_core onav_policy torch
  PRIVATE_DEPS nlohmann_json::nlohmann_json onav_trainer_events onav_service_run onav_task_core onav_task_dataset
               onav_task_eval onav_sim_render onav_sim_io)
onav_torch_pch(onav_trainer)
# c10d's Gloo process group is compiled into Debian's libtorch; its header needs these, and
# Gloo's own headers (libgloo-dev)
if(TARGET onav_trainer)
  set_source_files_properties(distributed.cpp PROPERTIES COMPILE_DEFINITIONS "USE_C10D_GLOO;USE_DISTRIBUTED"
                                                         SKIP_PRECOMPILE_HEADERS ON)
endif()
onav_executable(onav-train SOURCES main/onav_train.cpp DEPS onav_trainer onav_trainer_core CLI11::CLI11)
