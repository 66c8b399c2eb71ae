// The Agent interface and the episode seed are the shared ones (common/agent.h): the same
// interface plays over DDS (onav-agent) and in process (service::play). Named here in the
// agent side's namespace as well.
#pragma once

#include "agent/client/observation.h"
#include "common/agent.h"

namespace onav::agent {

using onav::Agent;
using onav::episode_seed;

}  // namespace onav::agent
