// The CPU threads the policy's libtorch uses. No libtorch type here.
#pragma once

namespace onav::policy {

// Sets libtorch's intra-op threads to `threads` and its inter-op threads to 1 (an agent runs
// one network step at a time). Call once, before the first network runs.
void configure_cpu_threads(int threads);

}  // namespace onav::policy
