// What an agent receives from onav-server: the session, the episode, each observation and an
// ended episode's metrics are the shared vocabulary's plain types (common/vocabulary.h), named
// here in the client's namespace as well. docs/PROTOCOL.md has the wire form.
#pragma once

#include "common/vocabulary.h"

namespace onav::client {

using onav::EpisodeInfo;
using onav::Metrics;
using onav::Mode;
using onav::Observation;
using onav::SessionInfo;

}  // namespace onav::client
