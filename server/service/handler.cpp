#include "server/service/handler.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <system_error>

#include "common/check.h"
#include "common/duration.h"

namespace onav::service {

namespace fs = std::filesystem;

namespace {

constexpr size_t kClosedRemembered = 256;  // closed sessions named in UNKNOWN_SESSION replies

// an episode as a reply to the agent names it: its id, in challenge mode its opaque handle
std::string agent_name_of(const Run& run, size_t index) {
  const EpisodeInfo info = run.episode_info(index, 0);
  return info.episode_id.empty() ? info.handle : info.episode_id;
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
  bool has_metrics = false;  // an episode ended: `metrics` are its
  onav::Metrics metrics;
  uint32_t episodes = 0;  // started in this session
  Clock::time_point episode_start;
  Clock::time_point last_reply;  // the step deadline runs from here
};

RequestHandler::RequestHandler(const ServiceOptions& options, sim::Renderer* renderer, const Log& log)
    : options_(options), renderer_(renderer), log_(&log) {
  ONAV_CHECK(renderer_ != nullptr);
  // the configuration of the mode
  if (options_.mode == onav::Mode::kTrain) {
    throw Error("mode train is for the trainer, in process: serve challenge or gt");
  }
  config_ = task::config_for(options_.mode);
  config_.rules.num_actions = options_.num_actions;
  task::check(config_);
  if (!(options_.step_deadline_s > 0)) {
    throw Error("step deadline " + std::to_string(options_.step_deadline_s) + " s: must be positive");
  }
  if (options_.max_sessions < 1) throw Error("max sessions must be at least 1");

  session_info_ = task::session_info(config_);
  session_info_.protocol_version = msg::kProtocolVersion;

  RunOptions run;
  run.split = options_.split;
  run.scenes = options_.scenes;
  run.run_dir = options_.run_dir;
  run.config = config_;
  run.trace = options_.trace;
  run.repair_journal = options_.repair_journal;
  run.entry = options_.entry;
  run.shard_index = options_.shard_index;
  run.shard_count = options_.shard_count;
  run_ = std::make_unique<Run>(run, *log_);
  session_prefix_ = random_hex(8);
}

RequestHandler::~RequestHandler() {
  try {
    release_in_flight();
  } catch (const Error& e) {
    log_->error(e.what());
  }
}

// ---------------------------------------------------------------------------------- dispatch

bool RequestHandler::admit(const rpc::Incoming& in, Clock::time_point now) {
  if (options_.max_request_rate <= 0) return true;
  const double burst = options_.max_request_rate;  // a second's worth
  // forget keys idle long enough to have refilled, now and then (keys come and go)
  if (++admitted_since_sweep_ >= 4096) {
    admitted_since_sweep_ = 0;
    for (auto it = buckets_.begin(); it != buckets_.end();) {
      it = seconds_between(it->second.last, now) > 2.0 ? buckets_.erase(it) : std::next(it);
    }
  }
  auto [it, fresh] = buckets_.try_emplace(in.client, Bucket{burst, now});
  Bucket& b = it->second;
  if (!fresh) {
    b.tokens = std::min(burst, b.tokens + std::max(0.0, seconds_between(b.last, now)) * options_.max_request_rate);
    b.last = now;
  }
  if (b.tokens >= 1) {
    b.tokens -= 1;
    return true;
  }
  ++counters_.rate_limited;
  log_refusal(in.client, "client " + printable(in.client) + " seq " + std::to_string(in.request.seq) + " " +
                             msg::call_name(in.request.call) + ": dropped unanswered: over " +
                             format_seconds(options_.max_request_rate) + " requests a second");
  return false;
}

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
            goodbye(session.get(), rq, reply);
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
  if (status == objectnav_STATUS_NO_MORE_EPISODES) {
    log_->info(line);
    return;
  }
  if (status == objectnav_STATUS_ERROR) {
    log_->error(line);  // the server's own failures are never summarised
    return;
  }
  log_refusal(in.client, line);
}

void RequestHandler::log_refusal(const std::string& client, const std::string& line) {
  // a client's refusals: 5 lines a window, then a count, summarised when the window ends
  constexpr int kLinesPerWindow = 5;
  const Clock::time_point now = Clock::now();
  Quiet& q = quiet_[client];
  if (q.lines == 0 || seconds_between(q.since, now) > options_.log_window_s) {
    if (q.suppressed > 0)
      log_->warning("client " + printable(client) + ": " + std::to_string(q.suppressed) +
                    " more refused requests not logged in the last " + format_seconds(options_.log_window_s) + " s");
    q = Quiet{now, 0, 0};
  }
  if (q.lines < kLinesPerWindow) {
    ++q.lines;
    log_->warning(line + (q.lines == kLinesPerWindow ? " (further refusals of this client are counted, not logged, for " +
                                                             format_seconds(options_.log_window_s) + " s)"
                                                       : ""));
  } else {
    ++q.suppressed;
  }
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
  size_t held = 0;
  for (const auto& [id, open] : sessions_) held += open->client == in.client;
  if (held >= options_.max_sessions_per_client) {
    refuse(objectnav_STATUS_SERVER_FULL, "client " + printable(in.client) + " already holds " + std::to_string(held) +
                                             " open sessions here, the limit a client: close one (goodbye) first");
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
  msg::to_wire(session_info_, &reply->hello);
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
    refuse(objectnav_STATUS_BAD_REQUEST, "reset while episode " + agent_name_of(*run_, s->index) +
                                             " is in flight (step " + std::to_string(s->env->metrics().steps) + " of " +
                                             std::to_string(config_.rules.max_steps) +
                                             "): act until it is done (goodbye ends it as failed)");
  }
  // the next episode of the split that nobody has recorded or claimed (the run's order)
  const std::optional<size_t> next = run_->start_next(s->env.get(), Player{s->agent, s->id});
  if (next) {
    const task::Episode& episode = run_->episode(*next);
    s->in_flight = true;
    s->index = *next;
    s->has_metrics = false;
    s->episode_start = Clock::now();
    ++s->episodes;
    ++counters_.episodes_started;

    reply->status = objectnav_STATUS_OK;
    msg::to_wire(run_->episode_info(*next, static_cast<int>(s->episodes - 1)), &reply->episode);
    msg::to_wire(s->env->observe(), session_info_.semantics, &reply->observation);
    reply->has_observation = true;
    reply->episode_over = false;
    log_->debug("session " + s->id + ": episode " + episode.episode_id + " of " + episode.scene_id + " (" +
                episode.object_category + ")");
    return;
  }
  const size_t recorded = run_->records().size();
  refuse(objectnav_STATUS_NO_MORE_EPISODES,
         recorded == run_->size()
             ? "no episodes left: all " + std::to_string(run_->size()) + " of the split are recorded"
             : "no episodes left to serve: " + std::to_string(recorded) + " of " + std::to_string(run_->size()) +
                   " recorded, the others are being run (by this or another server sharing the run directory)");
}

void RequestHandler::act(Session* s, const objectnav_Request& request, objectnav_Reply* reply) {
  if (!s->in_flight) {
    refuse(objectnav_STATUS_BAD_REQUEST,
           s->episodes == 0
               ? "act_on_environment before reset: call reset to start an episode"
               : "episode " + agent_name_of(*run_, s->index) + " has ended: call reset for the next episode");
  }
  if (request.action < 0 || request.action >= config_.rules.num_actions) {
    refuse(objectnav_STATUS_BAD_REQUEST, "action " + std::to_string(request.action) + " is outside the action space " +
                                             onav::action_space(config_.rules.num_actions));
  }
  const task::StepResult step = s->env->step(static_cast<Action>(request.action));
  if (step.done) {
    // recorded before the reply, so that an acknowledged end is on disk
    try {
      record(s, "", "");
    } catch (const Error& e) {
      throw Error("episode " + agent_name_of(*run_, s->index) + " ended but could not be recorded (" +
                  e.what() + "): it will be run again");
    }
    reply->has_metrics = true;
    msg::to_wire(s->metrics, &reply->metrics);
  }
  reply->status = objectnav_STATUS_OK;
  msg::to_wire(s->env->observe(), session_info_.semantics, &reply->observation);
  reply->has_observation = true;
  reply->episode_over = step.done;
}

void RequestHandler::episode_over(Session* s, objectnav_Reply* reply) {
  reply->status = objectnav_STATUS_OK;
  reply->episode_over = !s->in_flight;
}

void RequestHandler::get_metrics(Session* s, objectnav_Reply* reply) {
  if (s->in_flight) {
    refuse(objectnav_STATUS_BAD_REQUEST,
           "episode " + agent_name_of(*run_, s->index) +
               " is in flight: its metrics come with the reply that ends it (they hold the distance to "
               "the goal, which an agent may not see before)");
  }
  if (!s->has_metrics) refuse(objectnav_STATUS_BAD_REQUEST, "no episode has ended in this session yet");
  reply->status = objectnav_STATUS_OK;
  reply->has_metrics = true;
  msg::to_wire(s->metrics, &reply->metrics);
}

void RequestHandler::goodbye(Session* s, const objectnav_Request& request, objectnav_Reply* reply) {
  const std::string id = s->id;
  const std::string refusal(msg::get(request.refusal));
  if (!refusal.empty()) {
    ++counters_.refusals;
    last_refusal_ = "agent " + s->agent + ": " + printable(refusal);
    log_->warning(last_refusal_);
  }
  close(id, "agent_left",
        refusal.empty() ? "agent left (goodbye) during the episode" : "agent left: " + printable(refusal), "goodbye");
  reply->status = objectnav_STATUS_OK;
  reply->episode_over = true;
}

// ---------------------------------------------------------------------------------- sessions

void RequestHandler::record(Session* s, const std::string& failure_mode, const std::string& reason) {
  ONAV_CHECK(s->in_flight);
  // the episode is over for the session whatever the journal says
  s->in_flight = false;
  const EpisodeRecord r = run_->record(s->index, *s->env, Player{s->agent, s->id}, failure_mode, reason,
                                       seconds_between(s->episode_start, Clock::now()));
  s->has_metrics = true;
  s->metrics = r.metrics;
  ++counters_.episodes_recorded;
  if (r.failed) ++counters_.episodes_failed;
  log_->debug("episode " + r.episode_id + " recorded: " + r.failure_mode + (r.failed ? " (" + reason + ")" : ""));
}

void RequestHandler::close(const std::string& session_id, const std::string& failure_mode, const std::string& reason,
                           const std::string& why_closed) {
  auto it = sessions_.find(session_id);
  if (it == sessions_.end()) return;
  std::shared_ptr<Session> s = it->second;
  std::string episode;
  if (s->in_flight) {
    episode = ", episode " + run_->episode(s->index).episode_id + " recorded failed at step " +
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
  quiet_.erase(client);
}

int RequestHandler::check_deadlines(Clock::time_point now) {
  std::vector<std::string> late;
  for (const auto& [id, s] : sessions_) {
    if (seconds_between(s->last_reply, now) > options_.step_deadline_s) late.push_back(id);
  }
  for (const std::string& id : late) {
    const Session& s = *sessions_.at(id);
    const std::string why = "deadline: no request for " + format_seconds(options_.step_deadline_s) + " s (--step-deadline) " +
                            (s.in_flight ? "after step " + std::to_string(s.env->metrics().steps)
                                         : std::string("between episodes"));
    close(id, "deadline", why, why);
  }
  return static_cast<int>(late.size());
}

void RequestHandler::release_in_flight() {
  for (auto& [id, s] : sessions_) {
    if (!s->in_flight) continue;
    s->in_flight = false;
    run_->release(s->index);
    log_->info("session " + id + ": episode " + run_->episode(s->index).episode_id +
               " given back unrecorded (it will be run again)");
  }
}

// ---------------------------------------------------------------------------------- the run

std::string RequestHandler::progress(double elapsed_seconds) {
  return run_->progress(elapsed_seconds) + ", " + std::to_string(sessions_.size()) + " sessions, " +
         std::to_string(run_->in_flight()) + " in flight";
}

}  // namespace onav::service
