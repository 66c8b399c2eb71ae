#include "agent/policy/threads.h"

#include <torch/torch.h>

#include "common/check.h"

namespace onav::policy {

void configure_cpu_threads(int threads) {
  ONAV_CHECK(threads >= 1);
  torch::set_num_threads(threads);
  // inter-op threads can be set once per process, and only before any inter-op work
  static const bool interop = [] {
    torch::set_num_interop_threads(1);
    return true;
  }();
  (void)interop;
}

}  // namespace onav::policy
