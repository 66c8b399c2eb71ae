# The agent side: the DDS client every agent links (it knows nothing of the server), the
# baseline agents, and onav-agent.
onav_library(onav_client SOURCES client/env_client.cpp DEPS onav_common PRIVATE_DEPS onav_idl)
onav_library(onav_baselines SOURCES baselines/baselines.cpp DEPS onav_common)

# The paper's policy network and its checkpoints (libtorch; only onav-agent and the trainer
# link it, and only agent/policy's .cpp files and tests include torch).
onav_library(onav_policy SOURCES policy/policy.cpp policy/policy_net.cpp policy/checkpoint.cpp
  policy/rednet.cpp policy/segmenter.cpp policy/policy_agent.cpp policy/threads.cpp
  DEPS onav_common PRIVATE_DEPS torch nlohmann_json::nlohmann_json OpenSSL::Crypto)
if(TARGET onav_policy)
  target_precompile_headers(onav_policy PRIVATE <torch/torch.h>)
endif()
onav_executable(onav-agent SOURCES main/onav_agent.cpp DEPS onav_baselines onav_client onav_policy CLI11::CLI11)
