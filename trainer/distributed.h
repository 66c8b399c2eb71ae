// DD-PPO's workers (spec/METHOD.md, "Distributed training"): N trainer processes, one per
// rank, joined by c10d's Gloo process group over TCP (a TCPStore at the master's address,
// rank 0 hosting it). Each runs its own environments and a copy of the policy; this is what
// they share: averaged gradients, the running statistics' batch moments, summed counts, a
// collective stop, and the straggler pre-emption's counter. With one worker every operation
// is the identity and nothing is opened. Includes libtorch: trainer sources only.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace onav::trainer {

class Workers {
 public:
  // world_size 1: alone. Otherwise joins the group at `master` ("host:port"; rank 0 listens
  // there) within `timeout_s`; collectives wait up to `timeout_s` for the slowest worker (an
  // evaluation on rank 0 included). Throws onav::Error naming the master when it cannot.
  Workers(int rank, int world_size, const std::string& master, double timeout_s = 7200);
  ~Workers();
  Workers(const Workers&) = delete;
  Workers& operator=(const Workers&) = delete;

  int rank() const { return rank_; }
  int size() const { return size_; }
  bool alone() const { return size_ == 1; }

  // Every tensor replaced by its mean over the workers (one flat all-reduce; float32 or float64).
  void average(const std::vector<torch::Tensor>& tensors);
  // Sums over the workers.
  int64_t sum(int64_t value);
  double sum(double value);
  // Whether any worker says true.
  bool any(bool value);
  // Rank 0's values into every worker's tensors (in place).
  void broadcast(const std::vector<torch::Tensor>& tensors);

  // Straggler pre-emption, per update: a worker says it has finished its rollout; how many
  // workers have so far (this one included once it has said so).
  void finished(int64_t update);
  int finished_count(int64_t update);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  int rank_ = 0, size_ = 1;
};

}  // namespace onav::trainer
