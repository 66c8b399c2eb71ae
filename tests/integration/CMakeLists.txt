# End-to-end tests: the built onav-server and onav-agent as real processes over real DDS on
# loopback, on a small split generated once per build of the test binary.
onav_test(service_test SOURCE service_test.cpp
  DEPS onav_client onav_service_run onav_idl onav_task_episodes onav_sim_render
  LABELS integration TIMEOUT 300)
if(TARGET service_test AND TARGET onav-server AND TARGET onav-agent)
  target_compile_definitions(service_test PRIVATE
    ONAV_SERVER_BIN="$<TARGET_FILE:onav-server>"
    ONAV_AGENT_BIN="$<TARGET_FILE:onav-agent>"
    ONAV_DDS_CONFIG="${PROJECT_SOURCE_DIR}/docker/dds/cyclonedds.xml"
    ONAV_TEST_CACHE_DIR="${CMAKE_CURRENT_BINARY_DIR}/service_test-data")
  add_dependencies(service_test onav-server onav-agent)
endif()

# The paper's agent against onav-server (only when libtorch is there to build it).
if(TARGET onav_policy)
  onav_test(policy_agent_integration_test SOURCE policy_agent_test.cpp
    DEPS onav_service_run onav_task_episodes onav_sim_render
    LABELS integration TIMEOUT 600)
endif()
if(TARGET policy_agent_integration_test AND TARGET onav-server AND TARGET onav-agent)
  target_compile_definitions(policy_agent_integration_test PRIVATE
    ONAV_SERVER_BIN="$<TARGET_FILE:onav-server>"
    ONAV_AGENT_BIN="$<TARGET_FILE:onav-agent>"
    ONAV_DDS_CONFIG="${PROJECT_SOURCE_DIR}/docker/dds/cyclonedds.xml"
    ONAV_TEST_CACHE_DIR="${CMAKE_CURRENT_BINARY_DIR}/policy_agent_test-data")
  add_dependencies(policy_agent_integration_test onav-server onav-agent)
endif()

# DD-PPO: two onav-train processes training one run over c10d's Gloo on loopback.
if(TARGET onav_trainer)
  onav_test(train_distributed_test SOURCE train_distributed_test.cpp
    DEPS onav_task_episodes onav_sim_render nlohmann_json::nlohmann_json
    LABELS integration TIMEOUT 600)
endif()
if(TARGET train_distributed_test AND TARGET onav-train)
  target_compile_definitions(train_distributed_test PRIVATE
    ONAV_TRAIN_BIN="$<TARGET_FILE:onav-train>"
    ONAV_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(train_distributed_test onav-train)
endif()

# the leaderboard's HTML page in headless Chromium (chromedriver over WebDriver): loads without
# console errors, shows every entry, sorts by a clicked column; saves a screenshot
add_test(NAME leaderboard_browser
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/leaderboard_browser.sh ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})
set_tests_properties(leaderboard_browser PROPERTIES TIMEOUT 120 LABELS browser)

# the client library as a team links it: the agent component installed, find_package(onav-client)
# in a project of its own, the agent it builds played against a real onav-server
add_test(NAME client_sdk
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/client_sdk.sh ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})
set_tests_properties(client_sdk PROPERTIES TIMEOUT 300)

# DDS Security against hostile participants: onav-security's identities, a secure onav-server and
# onav-agent, and a probe on Cyclone's C API that eavesdrops, impersonates and forges
add_executable(security_probe security_probe.cpp)
target_link_libraries(security_probe PRIVATE onav_idl_generated)
set_target_properties(security_probe PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
add_test(NAME security
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/security.sh ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})
set_tests_properties(security PROPERTIES TIMEOUT 300 LABELS integration)
