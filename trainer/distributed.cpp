#include "trainer/distributed.h"

#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>

#include <chrono>

#include "common/check.h"

namespace onav::trainer {

struct Workers::Impl {
  c10::intrusive_ptr<c10d::TCPStore> store;
  c10::intrusive_ptr<c10d::ProcessGroupGloo> group;
};

Workers::Workers(int rank, int world_size, const std::string& master, double timeout_s)
    : rank_(rank), size_(world_size) {
  if (world_size < 1) throw Error("--world-size " + std::to_string(world_size) + ": must be at least 1");
  if (rank < 0 || rank >= world_size)
    throw Error("--rank " + std::to_string(rank) + ": must be in 0.." + std::to_string(world_size - 1));
  if (world_size == 1) return;
  const size_t colon = master.rfind(':');
  int port = 0;
  try {
    port = colon == std::string::npos ? 0 : std::stoi(master.substr(colon + 1));
  } catch (const std::exception&) {
    port = 0;
  }
  if (colon == std::string::npos || colon == 0 || port <= 0 || port > 65535)
    throw Error("--master '" + master + "': must be HOST:PORT (rank 0 listens on PORT)");
  const std::string host = master.substr(0, colon);
  const auto timeout = std::chrono::milliseconds(static_cast<int64_t>(timeout_s * 1000));
  impl_ = std::make_unique<Impl>();
  try {
    c10d::TCPStoreOptions o;
    o.port = static_cast<uint16_t>(port);
    o.isServer = rank == 0;
    o.numWorkers = world_size;
    o.waitWorkers = true;
    o.timeout = timeout;
    impl_->store = c10::make_intrusive<c10d::TCPStore>(host, o);
    auto options = c10d::ProcessGroupGloo::Options::create();
    options->timeout = timeout;
    options->devices.push_back(c10d::ProcessGroupGloo::createDeviceForHostname(host));
    impl_->group = c10::make_intrusive<c10d::ProcessGroupGloo>(impl_->store, rank, world_size, options);
  } catch (const std::exception& e) {
    throw Error("worker " + std::to_string(rank) + " of " + std::to_string(world_size) + ": cannot join the group at " +
                master + ": " + e.what());
  }
}

Workers::~Workers() = default;

void Workers::average(const std::vector<torch::Tensor>& tensors) {
  if (alone() || tensors.empty()) return;
  std::vector<torch::Tensor> flat;
  for (const torch::Tensor& t : tensors) flat.push_back(t.reshape({-1}));
  std::vector<torch::Tensor> buffer = {torch::cat(flat)};
  impl_->group->allreduce(buffer)->wait();
  buffer[0].div_(static_cast<double>(size_));
  int64_t offset = 0;
  for (const torch::Tensor& t : tensors) {
    const int64_t n = t.numel();
    t.copy_(buffer[0].slice(0, offset, offset + n).view(t.sizes()));
    offset += n;
  }
}

int64_t Workers::sum(int64_t value) {
  if (alone()) return value;
  std::vector<torch::Tensor> t = {torch::tensor({value}, torch::kInt64)};
  impl_->group->allreduce(t)->wait();
  return t[0].item<int64_t>();
}

double Workers::sum(double value) {
  if (alone()) return value;
  std::vector<torch::Tensor> t = {torch::tensor({value}, torch::kFloat64)};
  impl_->group->allreduce(t)->wait();
  return t[0].item<double>();
}

bool Workers::any(bool value) { return sum(static_cast<int64_t>(value ? 1 : 0)) > 0; }

void Workers::broadcast(const std::vector<torch::Tensor>& tensors) {
  if (alone() || tensors.empty()) return;
  std::vector<torch::Tensor> flat;
  for (const torch::Tensor& t : tensors) flat.push_back(t.reshape({-1}).to(torch::kFloat64));
  std::vector<torch::Tensor> buffer = {torch::cat(flat)};
  impl_->group->broadcast(buffer)->wait();
  int64_t offset = 0;
  for (const torch::Tensor& t : tensors) {
    const int64_t n = t.numel();
    t.copy_(buffer[0].slice(0, offset, offset + n).view(t.sizes()).to(t.dtype()));
    offset += n;
  }
}

void Workers::finished(int64_t update) {
  if (alone()) return;
  impl_->store->add("rollout_done_" + std::to_string(update), 1);
}

int Workers::finished_count(int64_t update) {
  if (alone()) return 0;
  return static_cast<int>(impl_->store->add("rollout_done_" + std::to_string(update), 0));
}

}  // namespace onav::trainer
