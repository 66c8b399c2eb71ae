#include "server/service/run.h"

#include <chrono>

#include "common/check.h"
#include "common/hash.h"
#include "common/random.h"
#include "server/task/evaluation.h"
#include "server/task/failure.h"

namespace onav::service {

namespace fs = std::filesystem;

Run::Run(const RunOptions& options, const Log& log) : options_(options), log_(&log) {
  task::check(options_.config);

  // the split, checked whole: a bad episode stops the run before any episode is played
  if (!fs::exists(options_.split)) throw Error(options_.split.string() + ": no such split file");
  dataset_ = task::read_dataset(options_.split);
  if (dataset_.episodes.empty()) throw Error(options_.split.string() + ": the split has no episodes");
  const std::vector<std::string> problems = task::validate(dataset_);
  if (!problems.empty()) {
    std::string what = options_.split.string() + ": " + std::to_string(problems.size()) + " unusable episode(s): ";
    for (size_t i = 0; i < problems.size() && i < 5; ++i) what += (i ? "; " : "") + problems[i];
    if (problems.size() > 5) what += "; ...";
    throw Error(what);
  }
  if (!fs::is_directory(options_.scenes)) throw Error(options_.scenes.string() + ": no such scenes directory");
  const size_t n = options_.max_episodes >= 0
                       ? std::min(dataset_.episodes.size(), static_cast<size_t>(options_.max_episodes))
                       : dataset_.episodes.size();
  if (options_.shard_count < 1 || options_.shard_index >= options_.shard_count)
    throw Error("shard " + std::to_string(options_.shard_index) + "/" + std::to_string(options_.shard_count) +
                ": the index must be below the count, the count at least 1");
  first_episode_ = n * options_.shard_index / options_.shard_count;
  const size_t end = n * (options_.shard_index + 1) / options_.shard_count;
  dataset_episodes_ = n;
  std::set<std::string> checked_scenes;
  for (size_t i = first_episode_; i < end; ++i) {
    const task::Episode& e = dataset_.episodes[i];
    if (checked_scenes.insert(e.scene_id).second) (void)task::scene_path(options_.scenes, e);
    keys_.push_back(episode_key(e.scene_id, e.episode_id));
    if (!run_keys_.insert(keys_.back()).second) {
      throw Error(options_.split.string() + ": episode " + e.episode_id + " of " + e.scene_id + " appears twice");
    }
  }
  dataset_hash_ = task::dataset_hash(dataset_);

  journal_ = std::make_unique<Journal>(options_.run_dir, *log_, options_.repair_journal);
  server_identity_ = Journal::server_identity();
  advance_first_open();
}

Run::~Run() {
  for (const size_t index : std::set<size_t>(in_flight_)) {
    try {
      release(index);
    } catch (const Error& e) {
      log_->error(e.what());
    }
  }
}

std::optional<size_t> Run::start_next(task::Environment* env, const Player& player,
                                      std::vector<EpisodeRecord>* unplayable) {
  ONAV_CHECK(env != nullptr);
  // the next episode of the split, in order, that nobody has recorded or claimed
  advance_first_open();
  for (size_t i = first_open_; i < keys_.size(); ++i) {
    const std::string& key = keys_[i];
    if (in_flight_.count(i) > 0 || journal_->recorded(key) || !journal_->claim(key)) continue;
    in_flight_.insert(i);
    const task::Episode& episode = this->episode(i);
    try {
      const task::EpisodeSpec spec = task::resolve(dataset_, episode);
      env->reset(scenes_.get(task::scene_path(options_.scenes, episode)), spec);
    } catch (const Error& e) {
      // an episode that cannot be played is recorded as such, so that the run can complete
      EpisodeRecord r = record_unplayable(i, player, e.what());
      if (unplayable) unplayable->push_back(std::move(r));
      continue;
    }
    return i;
  }
  return std::nullopt;
}

EpisodeRecord Run::base_record(size_t index, const Player& player) const {
  const task::Episode& episode = this->episode(index);
  EpisodeRecord r;
  r.episode_id = episode.episode_id;
  r.scene_id = episode.scene_id;
  r.category = episode.object_category;
  r.agent = player.agent;
  r.session = player.session;
  r.server = server_identity_;
  return r;
}

EpisodeRecord Run::record(size_t index, const task::Environment& env, const Player& player,
                          const std::string& failure_mode, const std::string& reason, double wall_seconds) {
  ONAV_CHECK(in_flight_.count(index) > 0);
  EpisodeRecord r = base_record(index, player);
  r.metrics = env.metrics();
  r.failed = !failure_mode.empty();
  r.failure_mode =
      r.failed ? failure_mode : std::string(task::failure_mode_name(task::classify_failure(r.metrics, env.trace())));
  r.reason = reason;
  r.action_entropy = task::mean_action_entropy(env.trace());
  r.wall_seconds = wall_seconds;
  if (options_.trace) {
    try {
      write_trace(journal_->trace_path(keys_[index]), env.episode(), env.trace());
    } catch (const Error& e) {
      log_->error("episode " + r.episode_id + ": the trace was not written: " + e.what());
    }
  }
  append(r, index);
  return r;
}

EpisodeRecord Run::record_unplayable(size_t index, const Player& player, const std::string& error) {
  EpisodeRecord r = base_record(index, player);
  r.metrics.distance_to_goal = INFINITY;
  r.failure_mode = kUnplayable;
  r.failed = true;
  r.reason = "the episode cannot be played: " + error;
  log_->error("episode " + r.episode_id + " of " + r.scene_id + " cannot be played, recorded failed: " + error);
  append(r, index);
  return r;
}

void Run::append(const EpisodeRecord& record, size_t index) {
  // the episode is over for this run whatever the journal says
  in_flight_.erase(index);
  try {
    journal_->append(record);
  } catch (const Error&) {
    try {
      journal_->release(keys_[index]);
    } catch (const Error& e) {
      log_->error(e.what());
    }
    throw;
  }
}

void Run::release(size_t index) {
  if (in_flight_.erase(index) == 0) return;
  journal_->release(keys_[index]);
}

void Run::advance_first_open() {
  while (first_open_ < keys_.size() && journal_->recorded(keys_[first_open_])) ++first_open_;
}

bool Run::complete() {
  advance_first_open();
  return first_open_ == keys_.size();
}

size_t Run::available() {
  advance_first_open();
  size_t n = 0;
  for (size_t i = first_open_; i < keys_.size(); ++i) {
    const std::string& key = keys_[i];
    if (in_flight_.count(i) == 0 && !journal_->recorded(key) && !journal_->claimed(key)) ++n;
  }
  return n;
}

std::vector<EpisodeRecord> Run::records() {
  std::vector<EpisodeRecord> out;
  for (EpisodeRecord& r : journal_->records()) {
    if (run_keys_.count(episode_key(r.scene_id, r.episode_id)) > 0) out.push_back(std::move(r));
  }
  return out;
}

void Run::write_results() {
  const std::vector<EpisodeRecord> recs = records();
  std::set<std::string> agents;
  for (const EpisodeRecord& r : recs) agents.insert(r.agent);
  RunIdentity id;
  id.dataset_path = options_.split.string();
  id.dataset_hash = dataset_hash_;
  id.server_version = version();
  id.mode = std::string(mode_name(options_.config.mode));
  id.config = options_.config;
  id.entry = options_.entry;
  for (const std::string& a : agents) id.agent += (id.agent.empty() ? "" : ",") + a;
  id.split_episodes = keys_.size();
  if (options_.shard_count > 1) {
    id.shard = Shard{options_.shard_index, options_.shard_count, first_episode_, dataset_episodes_};
  }
  id.journal_skipped_lines = journal_->skipped_lines();
  service::write_results(journal_->run_dir() / "results.json", id, recs);
}

std::string Run::progress(double elapsed_seconds) {
  const Summary s = summarise(records());
  return progress_line(s.episodes, keys_.size(), s.success.mean, s.spl.mean, elapsed_seconds);
}

std::string Run::handle(size_t index) const {
  // splitmix64's finaliser spreads FNV's last bytes over the whole handle
  return hex64(splitmix64_mix(fnv1a64(dataset_hash_ + "/" + keys_.at(index))));
}

EpisodeInfo Run::episode_info(size_t index, int index_in_session) const {
  EpisodeInfo info;
  info.index = index_in_session;
  info.handle = handle(index);
  // challenge mode withholds every name an agent could look a map up by
  if (options_.config.mode != Mode::kChallenge) {
    const task::Episode& e = episode(index);
    info.episode_id = e.episode_id;
    info.scene_id = e.scene_id;
    info.object_category = e.object_category;
  }
  return info;
}

std::vector<EpisodeRecord> play(Run* run, Agent* agent, task::Environment* env, const EpisodeCallback& progress,
                                const std::atomic<bool>* stop) {
  ONAV_CHECK(run != nullptr && agent != nullptr && env != nullptr);
  using Clock = std::chrono::steady_clock;
  SessionInfo session = task::session_info(env->config());
  session.session = "in-process";
  session.server = run->server_identity();
  session.num_episodes = run->available();
  agent->begin(session);
  const Player player{agent->name(), session.session};

  std::vector<EpisodeRecord> made;
  const size_t total = run->size();
  size_t done = run->records().size();  // recorded before this call, by anyone
  int index_in_session = 0;
  for (;;) {
    if (stop && stop->load()) break;
    std::vector<EpisodeRecord> unplayable;
    const std::optional<size_t> index = run->start_next(env, player, &unplayable);
    for (EpisodeRecord& r : unplayable) {
      made.push_back(std::move(r));
      if (progress) progress(made.back(), ++done, total);
    }
    if (!index) break;

    const EpisodeInfo info = run->episode_info(*index, index_in_session++);
    const Clock::time_point start = Clock::now();
    agent->reset(session, info, env->observe());
    while (!env->done()) {
      const Action action = agent->act(env->observation());
      if (!valid_action(static_cast<int>(action), session.num_actions)) {
        throw Error("agent " + agent->name() + ": action " + std::to_string(static_cast<int>(action)) +
                    " is outside the action space " + action_space(session.num_actions));
      }
      env->step(action);
      env->observe();
    }
    made.push_back(run->record(*index, *env, player, "", "",
                               std::chrono::duration<double>(Clock::now() - start).count()));
    if (progress) progress(made.back(), ++done, total);
  }
  return made;
}

}  // namespace onav::service
