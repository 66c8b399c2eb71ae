# The agent side: the DDS client every agent links (it knows nothing of the server), the
# baseline agents, and onav-agent.
onav_library(onav_client SOURCES client/env_client.cpp DEPS onav_common PRIVATE_DEPS onav_idl)
onav_library(onav_baselines SOURCES baselines/baselines.cpp DEPS onav_client)
onav_executable(onav-agent SOURCES main/onav_agent.cpp DEPS onav_baselines onav_client CLI11::CLI11)
