#include "server/service/handler.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <system_error>

#include "common/check.h"
#include "server/task/evaluation.h"
#include "server/task/failure.h"

#ifndef ONAV_VERSION
#define ONAV_VERSION "unknown"
#endif

namespace onav::service {

namespace fs = std::filesystem;

namespace {

constexpr size_t kClosedRemembered = 256;  // closed sessions named in UNKNOWN_SESSION replies

double seconds_between(RequestHandler::Clock::time_point a, RequestHandler::Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

std::string format_seconds(double s) {
  char buf[32];
  std::snprintf(buf, sizeof buf, s < 10 ? "%.2g" : "%.0f", s);
  return buf;
}

// names go into the journal's JSON and log lines: printable ASCII only
std::string printable(std::string_view text) {
  std::string out;
  for (char c : text) out += (c >= 0x20 && c < 0x7f) ? c : '?';
  return out;
}

std::string random_hex(int digits) {
  std::random_device device;
  std::mt19937_64 rng((static_cast<uint64_t>(device()) << 32) ^ device() ^
                      static_cast<uint64_t>(RequestHandler::Clock::now().time_since_epoch().count()));
  static const char* kHex = "0123456789abcdef";
  std::string s;
  const uint64_t bits = rng();
  for (int i = 0; i < digits && i < 16; ++i) s += kHex[(bits >> (4 * i)) & 15];
  return s;
}

std::string action_space(int num_actions) {
  std::string s = "0.." + std::to_string(num_actions - 1) + " (";
  for (int a = 0; a < num_actions; ++a) {
    if (a > 0) s += ", ";
    s += std::to_string(a) + " " + std::string(task::action_name(static_cast<task::Action>(a)));
  }
  return s + ")";
}

// A call refused: handle() turns it into an error reply. Thrown only inside the calls, before
// they change anything.
struct Refusal {
  int32_t status;
  std::string error;
};
[[noreturn]] void refuse(int32_t status, std::string error) { throw Refusal{status, std::move(error)}; }

}  // namespace

struct RequestHandler::Session {
  std::string id;
  std::string client;  // the transport's key: only it may use the session
  std::string agent;   // from hello, printable
  std::unique_ptr<task::Environment> env;
  bool in_flight = false;    // an episode is being played
  size_t index = 0;          // the split index of the current (or last) episode
  std::string key;           // its episode_key
  bool has_metrics = false;  // an episode ended: `metrics` are its
  task::EpisodeMetrics metrics;
  uint32_t episodes = 0;  // started in this session
  Clock::time_point episode_start;
  Clock::time_point last_reply;  // the step deadline runs from here
};

RequestHandler::RequestHandler(const ServiceOptions& options, sim::Renderer* renderer, const Log& log)
    : options_(options), renderer_(renderer), log_(&log) {
  ONAV_CHECK(renderer_ != nullptr);
  // the configuration of the mode
  if (options_.mode == task::Mode::kTrain) {
    throw Error("mode train is for the trainer, in process: serve challenge or gt");
  }
  config_ = task::config_for(options_.mode);
  config_.rules.num_actions = options_.num_actions;
  task::check(config_);
  if (!(options_.step_deadline_s > 0)) {
    throw Error("step deadline " + std::to_string(options_.step_deadline_s) + " s: must be positive");
  }
  if (options_.max_sessions < 1) throw Error("max sessions must be at least 1");

  // the split, checked whole: a bad episode stops the server before any agent connects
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
  std::set<std::string> checked_scenes;
  for (const task::Episode& e : dataset_.episodes) {
    if (checked_scenes.insert(e.scene_id).second) (void)task::scene_path(options_.scenes, e);
    keys_.push_back(episode_key(e.scene_id, e.episode_id));
    if (!split_keys_.insert(keys_.back()).second) {
      throw Error(options_.split.string() + ": episode " + e.episode_id + " of " + e.scene_id + " appears twice");
    }
  }
  dataset_hash_ = task::dataset_hash(dataset_);

  journal_ = std::make_unique<Journal>(options_.run_dir, *log_);
  server_identity_ = Journal::server_identity();
  session_prefix_ = random_hex(8);
  advance_first_open();
}

RequestHandler::~RequestHandler() {
  try {
    release_in_flight();
  } catch (const Error& e) {
    log_->error(e.what());
  }
}

// ---------------------------------------------------------------------------------- dispatch

void RequestHandler::handle(const rpc::Incoming& in, objectnav_Reply* reply) {
  ++counters_.requests;
  const objectnav_Request& rq = in.request;

  // a retry of the last answered seq: the same reply, nothing done again
  if (in.retry) {
    auto it = replies_.find(in.client);
    if (it != replies_.end() && it->second.seq == rq.seq) {
      *reply = it->second.reply;
      ++counters_.replayed;
      return;
    }
    fail(in, objectnav_STATUS_ERROR,
         "the reply to seq " + std::to_string(rq.seq) + " is no longer held by this server (" + options_.server_id +
             "): its session's state has moved on; call again with a new request",
         reply);
    return;
  }

  std::shared_ptr<Session> session;
  try {
    const auto last = replies_.find(in.client);
    if (rq.protocol_version != msg::kProtocolVersion) {
      // the transport refuses these first; checked again for callers without it
      fail(in, objectnav_STATUS_VERSION_MISMATCH,
           "protocol version " + std::to_string(rq.protocol_version) + " requested, this server speaks version " +
               std::to_string(msg::kProtocolVersion),
           reply);
    } else if (in.client.empty()) {
      fail(in, objectnav_STATUS_BAD_REQUEST, "the request names no client key (set by onav's RpcClient)", reply);
    } else if (rq.seq == 0 || (last != replies_.end() && rq.seq <= last->second.seq)) {
      fail(in, objectnav_STATUS_BAD_REQUEST,
           "seq " + std::to_string(rq.seq) + " is not after " +
               std::to_string(last != replies_.end() ? last->second.seq : 0) +
               ", the last this client was answered: a replayed or out-of-order request is not acted on",
           reply);
    } else if (rq.call < objectnav_CALL_HELLO || rq.call > objectnav_CALL_GOODBYE) {
      fail(in, objectnav_STATUS_BAD_REQUEST,
           "unknown call " + std::to_string(rq.call) + " (protocol version " + std::to_string(msg::kProtocolVersion) +
               " has calls 0..6: hello, num_episodes, reset, episode_over, act_on_environment, get_metrics, goodbye)",
           reply);
    } else if (rq.call == objectnav_CALL_HELLO) {
      session = hello(in, reply);
    } else {
      std::string why;
      session = find_session(in, &why);
      if (!session) {
        fail(in, objectnav_STATUS_UNKNOWN_SESSION, why, reply);
      } else {
        msg::set(reply->session, session->id);
        switch (rq.call) {
          case objectnav_CALL_NUM_EPISODES:
            num_episodes(session.get(), reply);
            break;
          case objectnav_CALL_RESET:
            reset(session.get(), reply);
            break;
          case objectnav_CALL_EPISODE_OVER:
            episode_over(session.get(), reply);
            break;
          case objectnav_CALL_ACT_ON_ENVIRONMENT:
            act(session.get(), rq, reply);
            break;
          case objectnav_CALL_GET_METRICS:
            get_metrics(session.get(), reply);
            break;
          case objectnav_CALL_GOODBYE:
            goodbye(session.get(), reply);
            break;
          default:
            ONAV_CHECK(false);
        }
      }
    }
  } catch (const Refusal& r) {
    fail(in, r.status, r.error, reply);
  } catch (const Error& e) {
    fail(in, objectnav_STATUS_ERROR, e.what(), reply);
  } catch (const std::exception& e) {
    fail(in, objectnav_STATUS_ERROR, std::string("internal error: ") + e.what(), reply);
  }
  if (reply->status == objectnav_STATUS_OK) ++counters_.ok;
  // any request of a session restarts its step deadline
  if (session) session->last_reply = Clock::now();

  // the reply of this seq, for a retry (an error reply too: a retry gets the same error)
  if (!in.client.empty() && rq.seq > 0) {
    CachedReply& cached = replies_[in.client];
    if (rq.seq > cached.seq) {
      cached.seq = rq.seq;
      cached.reply = *reply;
      cached.session = session;
    }
  }
}

void RequestHandler::fail(const rpc::Incoming& in, int32_t status, const std::string& error, objectnav_Reply* reply) {
  // nothing of a half-filled reply survives
  const std::string session(msg::get(in.request.session));
  *reply = msg::make_reply(status);
  msg::set(reply->session, session);
  msg::set(reply->error, error);
  switch (status) {
    case objectnav_STATUS_BAD_REQUEST:
      ++counters_.bad_request;
      break;
    case objectnav_STATUS_UNKNOWN_SESSION:
      ++counters_.unknown_session;
      break;
    case objectnav_STATUS_VERSION_MISMATCH:
      ++counters_.version_mismatch;
      break;
    case objectnav_STATUS_SERVER_FULL:
      ++counters_.server_full;
      break;
    case objectnav_STATUS_NO_MORE_EPISODES:
      ++counters_.no_more_episodes;
      break;
    default:
      ++counters_.errors;
      break;
  }
  const std::string line = "client " + printable(in.client) +
                           (session.empty() ? "" : " session " + printable(session)) + " seq " +
                           std::to_string(in.request.seq) + " " + msg::call_name(in.request.call) + ": " +
                           msg::status_name(status) + ": " + error;
  // running out of episodes is the normal end of an agent's loop
  if (status == objectnav_STATUS_NO_MORE_EPISODES)
    log_->info(line);
  else if (status == objectnav_STATUS_ERROR)
    log_->error(line);
  else
    log_->warning(line);
}

std::shared_ptr<RequestHandler::Session> RequestHandler::find_session(const rpc::Incoming& in, std::string* why) {
  const std::string id(msg::get(in.request.session));
  if (id.empty()) {
    *why = "the request names no session: call hello first and pass its session id";
    return nullptr;
  }
  auto it = sessions_.find(id);
  if (it != sessions_.end() && it->second->client == in.client) return it->second;
  *why = "session '" + printable(id) + "' is not open on server " + options_.server_id + " for this client";
  for (const auto& [closed_id, reason] : closed_) {
    if (closed_id == id) {
      *why += ": it was closed (" + reason + ")";
      return nullptr;
    }
  }
  *why += ": never opened here (a session belongs to the server and the client that said hello)";
  return nullptr;
}

// ---------------------------------------------------------------------------------- calls

std::shared_ptr<RequestHandler::Session> RequestHandler::hello(const rpc::Incoming& in, objectnav_Reply* reply) {
  if (sessions_.size() >= options_.max_sessions) {
    refuse(objectnav_STATUS_SERVER_FULL, "server " + options_.server_id + " holds its limit of " +
                                             std::to_string(options_.max_sessions) +
                                             " sessions (--max-sessions): try again later");
  }
  auto s = std::make_shared<Session>();
  s->id = session_prefix_ + "-" + std::to_string(next_session_++);
  s->client = in.client;
  s->agent = printable(msg::get(in.request.agent));
  if (s->agent.empty()) s->agent = "unnamed";
  s->env = std::make_unique<task::Environment>(config_, renderer_);
  s->last_reply = Clock::now();
  const size_t available = available_episodes();
  sessions_[s->id] = s;
  ++counters_.sessions_opened;

  reply->status = objectnav_STATUS_OK;
  msg::set(reply->session, s->id);
  objectnav_HelloInfo& h = reply->hello;
  h.protocol_version = msg::kProtocolVersion;
  h.mode = config_.mode == task::Mode::kGt ? objectnav_MODE_GT : objectnav_MODE_CHALLENGE;
  h.num_actions = static_cast<uint32_t>(config_.rules.num_actions);
  h.width = static_cast<uint32_t>(config_.sensors.width);
  h.height = static_cast<uint32_t>(config_.sensors.height);
  h.hfov = config_.sensors.hfov;
  h.min_depth = config_.sensors.min_depth;
  h.max_depth = config_.sensors.max_depth;
  h.gps_size = config_.sensors.gps_3d ? 3 : 2;
  h.semantics = sends_semantics();
  h.max_steps = static_cast<uint32_t>(config_.rules.max_steps);
  h.success_distance = config_.rules.success_distance;
  reply->num_episodes = static_cast<uint32_t>(available);
  log_->info("session " + s->id + " opened: agent '" + s->agent + "' (client " + printable(in.client) + "), " +
             std::to_string(sessions_.size()) + " open, " + std::to_string(available) + " episodes available");
  return s;
}

void RequestHandler::num_episodes(Session*, objectnav_Reply* reply) {
  reply->status = objectnav_STATUS_OK;
  reply->num_episodes = static_cast<uint32_t>(available_episodes());
}

void RequestHandler::reset(Session* s, objectnav_Reply* reply) {
  if (s->in_flight) {
    refuse(objectnav_STATUS_BAD_REQUEST, "reset while episode " + dataset_.episodes[s->index].episode_id +
                                             " is in flight (step " + std::to_string(s->env->metrics().steps) + " of " +
                                             std::to_string(config_.rules.max_steps) +
                                             "): act until it is done (goodbye ends it as failed)");
  }
  // the next episode of the split, in order, that nobody has recorded or claimed
  advance_first_open();
  for (size_t i = first_open_; i < keys_.size(); ++i) {
    const std::string& key = keys_[i];
    if (in_flight_.count(key) > 0 || journal_->recorded(key) || !journal_->claim(key)) continue;
    in_flight_.insert(key);
    const task::Episode& episode = dataset_.episodes[i];
    try {
      const task::EpisodeSpec spec = task::resolve(dataset_, episode);
      s->env->reset(scenes_.get(task::scene_path(options_.scenes, episode)), spec);
    } catch (const Error& e) {
      // an episode that cannot be played is recorded as such, so that the run can complete
      record_unplayable(i, *s, e.what());
      continue;
    }
    s->in_flight = true;
    s->index = i;
    s->key = key;
    s->has_metrics = false;
    s->episode_start = Clock::now();
    ++s->episodes;
    ++counters_.episodes_started;

    reply->status = objectnav_STATUS_OK;
    objectnav_EpisodeInfo& info = reply->episode;
    msg::set(info.episode_id, episode.episode_id);
    msg::set(info.scene_id, episode.scene_id);
    msg::set(info.object_category, episode.object_category);
    info.index = s->episodes - 1;
    fill_observation(*s, reply);
    reply->episode_over = false;
    log_->debug("session " + s->id + ": episode " + episode.episode_id + " of " + episode.scene_id + " (" +
                episode.object_category + ")");
    return;
  }
  const size_t recorded = split_records().size();
  refuse(objectnav_STATUS_NO_MORE_EPISODES,
         recorded == keys_.size()
             ? "no episodes left: all " + std::to_string(keys_.size()) + " of the split are recorded"
             : "no episodes left to serve: " + std::to_string(recorded) + " of " + std::to_string(keys_.size()) +
                   " recorded, the others are being run (by this or another server sharing the run directory)");
}

void RequestHandler::act(Session* s, const objectnav_Request& request, objectnav_Reply* reply) {
  if (!s->in_flight) {
    refuse(objectnav_STATUS_BAD_REQUEST,
           s->episodes == 0
               ? "act_on_environment before reset: call reset to start an episode"
               : "episode " + dataset_.episodes[s->index].episode_id + " has ended: call reset for the next episode");
  }
  if (request.action < 0 || request.action >= config_.rules.num_actions) {
    refuse(objectnav_STATUS_BAD_REQUEST, "action " + std::to_string(request.action) + " is outside the action space " +
                                             action_space(config_.rules.num_actions));
  }
  const task::StepResult step = s->env->step(static_cast<task::Action>(request.action));
  if (step.done) {
    // recorded before the reply, so that an acknowledged end is on disk
    try {
      record(s, "", "");
    } catch (const Error& e) {
      throw Error("episode " + dataset_.episodes[s->index].episode_id + " ended but could not be recorded (" +
                  e.what() + "): it will be run again");
    }
    reply->has_metrics = true;
    fill_metrics(s->metrics, reply);
  }
  reply->status = objectnav_STATUS_OK;
  fill_observation(*s, reply);
  reply->episode_over = step.done;
}

void RequestHandler::episode_over(Session* s, objectnav_Reply* reply) {
  reply->status = objectnav_STATUS_OK;
  reply->episode_over = !s->in_flight;
}

void RequestHandler::get_metrics(Session* s, objectnav_Reply* reply) {
  if (s->in_flight) {
    refuse(objectnav_STATUS_BAD_REQUEST,
           "episode " + dataset_.episodes[s->index].episode_id +
               " is in flight: its metrics come with the reply that ends it (they hold the distance to "
               "the goal, which an agent may not see before)");
  }
  if (!s->has_metrics) refuse(objectnav_STATUS_BAD_REQUEST, "no episode has ended in this session yet");
  reply->status = objectnav_STATUS_OK;
  reply->has_metrics = true;
  fill_metrics(s->metrics, reply);
}

void RequestHandler::goodbye(Session* s, objectnav_Reply* reply) {
  const std::string id = s->id;
  close(id, "agent_left", "agent left (goodbye) during the episode", "goodbye");
  reply->status = objectnav_STATUS_OK;
  reply->episode_over = true;
}

// ---------------------------------------------------------------------------------- sessions

void RequestHandler::record(Session* s, const std::string& failure_mode, const std::string& reason) {
  ONAV_CHECK(s->in_flight);
  const task::Episode& episode = dataset_.episodes[s->index];
  const task::Environment& env = *s->env;
  EpisodeRecord r;
  r.episode_id = episode.episode_id;
  r.scene_id = episode.scene_id;
  r.category = episode.object_category;
  r.agent = s->agent;
  r.session = s->id;
  r.server = server_identity_;
  r.metrics = env.metrics();
  r.failed = !failure_mode.empty();
  r.failure_mode =
      r.failed ? failure_mode : std::string(task::failure_mode_name(task::classify_failure(r.metrics, env.trace())));
  r.reason = reason;
  r.action_entropy = task::mean_action_entropy(env.trace());
  r.wall_seconds = seconds_between(s->episode_start, Clock::now());

  // the episode is over for the session whatever the journal says
  s->in_flight = false;
  in_flight_.erase(s->key);
  if (options_.trace) {
    try {
      write_trace(journal_->run_dir() / "traces" / (s->key + ".jsonl"), env.episode(), env.trace());
    } catch (const Error& e) {
      log_->error("episode " + r.episode_id + ": the trace was not written: " + e.what());
    }
  }
  try {
    journal_->append(r);
  } catch (const Error&) {
    try {
      journal_->release(s->key);
    } catch (const Error& e) {
      log_->error(e.what());
    }
    throw;
  }
  s->has_metrics = true;
  s->metrics = r.metrics;
  ++counters_.episodes_recorded;
  if (r.failed) ++counters_.episodes_failed;
  log_->debug("episode " + r.episode_id + " recorded: " + r.failure_mode + (r.failed ? " (" + reason + ")" : ""));
}

void RequestHandler::record_unplayable(size_t index, const Session& s, const std::string& error) {
  const task::Episode& episode = dataset_.episodes[index];
  const std::string& key = keys_[index];
  EpisodeRecord r;
  r.episode_id = episode.episode_id;
  r.scene_id = episode.scene_id;
  r.category = episode.object_category;
  r.agent = s.agent;
  r.session = s.id;
  r.server = server_identity_;
  r.metrics.distance_to_goal = INFINITY;
  r.failure_mode = "error";
  r.failed = true;
  r.reason = "the episode cannot be played: " + error;
  in_flight_.erase(key);
  log_->error("episode " + episode.episode_id + " of " + episode.scene_id +
              " cannot be played, recorded failed: " + error);
  try {
    journal_->append(r);
  } catch (const Error&) {
    journal_->release(key);
    throw;
  }
  ++counters_.episodes_recorded;
  ++counters_.episodes_failed;
}

void RequestHandler::close(const std::string& session_id, const std::string& failure_mode, const std::string& reason,
                           const std::string& why_closed) {
  auto it = sessions_.find(session_id);
  if (it == sessions_.end()) return;
  std::shared_ptr<Session> s = it->second;
  std::string episode;
  if (s->in_flight) {
    episode = ", episode " + dataset_.episodes[s->index].episode_id + " recorded failed at step " +
              std::to_string(s->env->metrics().steps);
    try {
      record(s.get(), failure_mode, reason);
    } catch (const Error& e) {
      log_->error("session " + session_id + ": " + e.what() + " (the episode will be run again)");
    }
  }
  sessions_.erase(it);
  closed_.emplace_back(session_id, why_closed);
  if (closed_.size() > kClosedRemembered) closed_.pop_front();
  log_->info("session " + session_id + " (agent '" + s->agent + "') closed: " + why_closed + episode);
}

void RequestHandler::client_lost(const std::string& client, const std::string& reason) {
  std::vector<std::string> ids;
  for (const auto& [id, s] : sessions_) {
    if (s->client == client) ids.push_back(id);
  }
  for (const std::string& id : ids) close(id, "agent_lost", reason, reason);
  replies_.erase(client);
}

int RequestHandler::check_deadlines(Clock::time_point now) {
  std::vector<std::string> late;
  for (const auto& [id, s] : sessions_) {
    if (s->in_flight && seconds_between(s->last_reply, now) > options_.step_deadline_s) late.push_back(id);
  }
  for (const std::string& id : late) {
    const std::string why = "deadline: no request for " + format_seconds(options_.step_deadline_s) +
                            " s (--step-deadline) after step " + std::to_string(sessions_.at(id)->env->metrics().steps);
    close(id, "deadline", why, why);
  }
  return static_cast<int>(late.size());
}

void RequestHandler::release_in_flight() {
  for (auto& [id, s] : sessions_) {
    if (!s->in_flight) continue;
    s->in_flight = false;
    in_flight_.erase(s->key);
    journal_->release(s->key);
    log_->info("session " + id + ": episode " + dataset_.episodes[s->index].episode_id +
               " given back unrecorded (it will be run again)");
  }
}

// ---------------------------------------------------------------------------------- the run

void RequestHandler::advance_first_open() {
  while (first_open_ < keys_.size() && journal_->recorded(keys_[first_open_])) ++first_open_;
}

bool RequestHandler::claimed_by_anyone(const std::string& key) const {
  // docs/FORMATS.md, "claims/<key>.claim"
  std::error_code ec;
  return fs::exists(journal_->run_dir() / "claims" / (key + ".claim"), ec);
}

bool RequestHandler::complete() {
  advance_first_open();
  return first_open_ == keys_.size();
}

size_t RequestHandler::available_episodes() {
  advance_first_open();
  size_t n = 0;
  for (size_t i = first_open_; i < keys_.size(); ++i) {
    const std::string& key = keys_[i];
    if (in_flight_.count(key) == 0 && !journal_->recorded(key) && !claimed_by_anyone(key)) ++n;
  }
  return n;
}

std::vector<EpisodeRecord> RequestHandler::split_records() {
  std::vector<EpisodeRecord> out;
  for (EpisodeRecord& r : journal_->records()) {
    if (split_keys_.count(episode_key(r.scene_id, r.episode_id)) > 0) out.push_back(std::move(r));
  }
  return out;
}

void RequestHandler::write_results() {
  const std::vector<EpisodeRecord> records = split_records();
  std::set<std::string> agents;
  for (const EpisodeRecord& r : records) agents.insert(r.agent);
  RunIdentity id;
  id.dataset_path = options_.split.string();
  id.dataset_hash = dataset_hash_;
  id.server_version = ONAV_VERSION;
  id.mode = std::string(task::mode_name(config_.mode));
  id.config = config_;
  for (const std::string& a : agents) id.agent += (id.agent.empty() ? "" : ",") + a;
  id.split_episodes = keys_.size();
  service::write_results(journal_->run_dir() / "results.json", id, records);
}

std::string RequestHandler::progress(double elapsed_seconds) {
  const std::vector<EpisodeRecord> records = split_records();
  double success = 0, spl = 0;
  for (const EpisodeRecord& r : records) {
    success += r.failed ? 0.0 : r.metrics.success;
    spl += r.failed ? 0.0 : r.metrics.spl;
  }
  const double n = std::max<double>(1.0, static_cast<double>(records.size()));
  return progress_line(records.size(), keys_.size(), success / n, spl / n, elapsed_seconds) + ", " +
         std::to_string(sessions_.size()) + " sessions, " + std::to_string(in_flight_.size()) + " in flight";
}

// ---------------------------------------------------------------------------------- replies

bool RequestHandler::sends_semantics() const {
  // challenge mode never sends ground truth, whatever the configuration says
  return config_.sensors.semantics && config_.mode != task::Mode::kChallenge;
}

void RequestHandler::fill_observation(const Session& s, objectnav_Reply* reply) const {
  const task::Observation& o = s.env->observation();
  objectnav_Observation& w = reply->observation;
  w.width = static_cast<uint32_t>(o.width);
  w.height = static_cast<uint32_t>(o.height);
  msg::view(&w.rgb, o.rgb);
  msg::view(&w.depth, o.depth);
  if (sends_semantics()) msg::view(&w.semantic, o.semantic);
  for (int k = 0; k < 3; ++k) w.gps[k] = k < o.gps_size ? o.gps[static_cast<size_t>(k)] : 0.0f;
  w.gps_size = static_cast<uint32_t>(o.gps_size);
  w.compass = o.compass;
  w.objectgoal = o.objectgoal;
  w.step = static_cast<uint32_t>(s.env->metrics().steps);
  reply->has_observation = true;
}

void RequestHandler::fill_metrics(const task::EpisodeMetrics& m, objectnav_Reply* reply) {
  objectnav_Metrics& w = reply->metrics;
  w.distance_to_goal = m.distance_to_goal;
  w.success = m.success;
  w.spl = m.spl;
  w.softspl = m.softspl;
  w.d0 = m.d0;
  w.steps = static_cast<uint32_t>(m.steps);
  w.path_length = m.path_length;
  w.collisions = static_cast<uint32_t>(m.collisions);
  w.coverage_voxels = static_cast<uint32_t>(m.coverage_voxels);
  w.coverage_cells = static_cast<uint32_t>(m.coverage_cells);
  w.called_stop = m.called_stop;
  w.max_sge = m.max_sge;
  w.anomalies = static_cast<uint32_t>(m.anomalies);
}

}  // namespace onav::service
