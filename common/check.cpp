#include "common/check.h"

#include <cstdio>
#include <cstdlib>

namespace onav {

void check_failed(const char* file, int line, const char* condition, const std::string& message) {
  std::fprintf(stderr, "onav: internal check failed at %s:%d: %s%s%s\n", file, line, condition,
               message.empty() ? "" : ": ", message.c_str());
  std::fflush(stderr);
  std::abort();
}

}  // namespace onav
