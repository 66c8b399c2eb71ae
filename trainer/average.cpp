#include "trainer/average.h"

#include <torch/torch.h>

#include <map>
#include <nlohmann/json.hpp>

#include "agent/policy/checkpoint_net.h"
#include "common/check.h"

namespace onav::trainer {

AveragedCheckpoint average_checkpoints(const std::vector<std::string>& checkpoints, const std::string& out) {
  if (checkpoints.size() < 2)
    throw Error("average: " + std::to_string(checkpoints.size()) + " checkpoint(s) given; averaging needs two or more");
  for (const std::string& c : checkpoints) {
    if (policy::is_segmenter_checkpoint(c)) throw Error(c + ": a segmenter checkpoint; only policies are averaged");
  }
  torch::NoGradGuard no_grad;
  // the sums in double, so that the mean of many float32 weights loses nothing to the order
  std::vector<policy::CheckpointInfo> infos(checkpoints.size());
  const policy::PolicyNet first = policy::load_policy(checkpoints[0], &infos[0]);
  const std::map<std::string, torch::Tensor> reference = policy::named_tensors(*first);
  std::map<std::string, torch::Tensor> sums;
  for (const auto& [name, t] : reference) {
    if (t.is_floating_point()) sums.emplace(name, t.to(torch::kFloat64));
  }
  size_t newest = 0;
  policy::PolicyNet newest_net = first;
  for (size_t i = 1; i < checkpoints.size(); ++i) {
    const policy::PolicyNet net = policy::load_policy(checkpoints[i], &infos[i]);
    const std::map<std::string, torch::Tensor> mine = policy::named_tensors(*net);
    for (const auto& [name, t] : reference) {
      const auto it = mine.find(name);
      if (it == mine.end())
        throw Error(checkpoints[i] + ": has no tensor '" + name + "' (another architecture than " + checkpoints[0] + "'s)");
      if (!it->second.sizes().equals(t.sizes()))
        throw Error(checkpoints[i] + ": tensor '" + name + "' is " + policy::shape_string(it->second.sizes()) + ", " +
                    checkpoints[0] + "'s " + policy::shape_string(t.sizes()) + " (another architecture)");
      if (t.is_floating_point()) sums.at(name) += it->second.to(torch::kFloat64);
    }
    if (mine.size() != reference.size())
      throw Error(checkpoints[i] + ": holds tensors that " + checkpoints[0] + " lacks (another architecture)");
    if (infos[i].frames > infos[newest].frames) newest = i, newest_net = net;
  }
  // the average goes into the newest's network: its integer buffers, configuration and frames
  const double n = static_cast<double>(checkpoints.size());
  for (auto& [name, t] : policy::named_tensors(*newest_net)) {
    const auto it = sums.find(name);
    if (it != sums.end()) t.copy_(it->second / n);
  }
  nlohmann::json from = nlohmann::json::array();
  for (size_t i = 0; i < checkpoints.size(); ++i) {
    from.push_back({{"path", checkpoints[i]}, {"frames", infos[i].frames}, {"weights_sha256", infos[i].weights_sha256}});
  }
  policy::save_checkpoint(out, newest_net, infos[newest].training, infos[newest].frames, nullptr,
                          [&](torch::serialize::OutputArchive* a) { a->write("averaged_from", c10::IValue(from.dump())); });
  AveragedCheckpoint r;
  r.checkpoints = checkpoints.size();
  r.frames = infos[newest].frames;
  r.weights_sha256 = policy::weights_sha256(*newest_net);
  return r;
}

}  // namespace onav::trainer
