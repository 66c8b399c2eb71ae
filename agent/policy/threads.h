// The process-wide CPU settings the policy's libtorch runs best under. No libtorch type here.
#pragma once

namespace onav::policy {

// The environment variable libgomp (libtorch's and OpenBLAS's OpenMP) reads once, when it is
// loaded, and its value for onav: "passive" makes idle worker threads sleep instead of spinning.
// It must be in the environment when the process starts (setenv in main() is too late); with
// more than one thread and the default (active) waiting, a step on 2 shared cores takes 10-20
// times as long.
inline constexpr const char* kOmpWaitPolicyVariable = "OMP_WAIT_POLICY";
inline constexpr const char* kOmpWaitPolicyValue = "passive";

// True when the environment says OMP_WAIT_POLICY=passive (in any case).
bool openmp_waits_passively();

// Call once, before the first network runs:
// - libtorch's intra-op threads = `threads` (OpenMP; OpenBLAS's OpenMP build follows it) and
//   inter-op threads = 1 (an agent runs one network step at a time);
// - libtorch's CPU tensors of 1 MiB and more come from a cache of freed blocks by exact size
//   (at most 1 GiB kept), and glibc malloc serves smaller blocks from its heap and keeps up to
//   256 MiB of freed heap mapped (M_MMAP_THRESHOLD 32 MiB, M_TRIM_THRESHOLD 256 MiB). By
//   default every large activation is mapped afresh, and on the project's machine those page
//   faults cost more than the arithmetic (a policy step 24 ms instead of 8, RedNet-18 on a
//   480x640 frame 1.2 s instead of 0.5). The price: the memory of the largest step stays with
//   the process (fine for an agent, whose shapes repeat every step; not for a trainer whose
//   batch sizes vary).
// With threads > 1 and !openmp_waits_passively(), the caller should re-execute itself with
// OMP_WAIT_POLICY=passive in the environment (or use one thread).
void configure_cpu_threads(int threads);

}  // namespace onav::policy
