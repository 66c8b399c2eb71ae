// The build's version, from the header cmake/version.cmake writes at every build: alone in its
// file, so that a new commit recompiles this line and nothing else.
#include "onav_version.h"
#include "server/service/run.h"

namespace onav::service {

const char* version() { return ONAV_VERSION; }

}  // namespace onav::service
