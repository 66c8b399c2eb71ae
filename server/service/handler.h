// The evaluation service's request handler: the protocol's rules (docs/SERVICE.md, "Calls and
// their order") and the sessions, each over its own task::Environment. Which episode comes
// next and how it is recorded is the run's (service::Run, run.h), shared with onav-eval. It turns one request into one reply and never
// throws on bad input: every problem is an error reply that names it, a log line and a
// counter, and changes nothing. The transport (rpc::RpcServer) and the loop around it are
// server/service/server.h; this class needs no DDS participant, so tests feed it requests
// directly.
//
// This header names the wire types (objectnav_Request / objectnav_Reply, through
// idl/rpc.h): the handler is the protocol's implementation, and nothing outside
// server/service includes it.
//
// Threading: one thread. All sessions share one sim::Renderer (one EGL context belongs to one
// thread); each has its own Environment (navmesh query, body, frame buffers).
#pragma once

#include <chrono>
#include <cstdint>
#include <deque>
#include <filesystem>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "common/log.h"
#include "idl/rpc.h"
#include "server/service/run.h"
#include "server/sim/renderer.h"
#include "server/task/env.h"
#include "server/task/rules.h"

namespace onav::service {

struct ServiceOptions {
  std::filesystem::path split;               // the episode file (.json.gz)
  std::filesystem::path scenes;              // the directory scene ids are relative to
  std::filesystem::path run_dir;             // journal, claims, traces, results.json
  onav::Mode mode = onav::Mode::kChallenge;  // challenge or gt (train is refused)
  int num_actions = 6;                       // 4 or 6
  bool trace = false;                        // write RUN_DIR/traces/<key>.jsonl per episode
  double step_deadline_s = 30;               // an episode in flight fails after this long without a
                                             // request from its session (since the last reply); a
                                             // session between episodes (a hello never followed by
                                             // a reset) closes after it
  size_t max_sessions = 64;                  // hello beyond this: STATUS_SERVER_FULL
  bool repair_journal = false;               // move the journal's lines that are not records aside
  size_t max_sessions_per_client = 2;        // sessions one client key may hold open at once:
                                             // a hello beyond it is refused (STATUS_SERVER_FULL)
  double log_window_s = 10;                  // per client key, at most 5 refusal lines in a window
                                             // of this long; the rest are counted and summarised
  size_t shard_index = 0, shard_count = 1;   // serve one shard of the split (RunOptions)
  double max_request_rate = 2000;            // requests a second per client key, in bursts of up
                                             // to a second of it; beyond, a request is dropped
                                             // unanswered and counted (its client re-sends it
                                             // after its retry interval); 0: no limit
  std::string server_id;                     // the transport's id (RpcServer::id()), for messages
  std::string entry;                         // the run's name on a leaderboard (RunOptions)
};

// What the handler did, for the log and the tests. Every error reply counts once, by status.
struct HandlerCounters {
  uint64_t requests = 0;  // handed to handle()
  uint64_t replayed = 0;  // retries answered with the cached reply
  uint64_t ok = 0;
  uint64_t bad_request = 0;  // order, action, seq, unknown call, malformed field
  uint64_t unknown_session = 0;
  uint64_t version_mismatch = 0;
  uint64_t server_full = 0;
  uint64_t no_more_episodes = 0;
  uint64_t errors = 0;  // STATUS_ERROR: the server failed (journal write, ...)
  uint64_t rate_limited = 0;  // dropped unanswered: their client was over max_request_rate
  uint64_t sessions_opened = 0;
  uint64_t episodes_started = 0;
  uint64_t episodes_recorded = 0;  // by this handler, failed ones included
  uint64_t episodes_failed = 0;    // agent lost / left / deadline / unplayable
  uint64_t refusals = 0;           // sessions closed by an agent that cannot play them
};

class RequestHandler {
 public:
  using Clock = std::chrono::steady_clock;

  // Reads the split and checks it whole (task::validate; every episode's scene file exists),
  // opens RUN_DIR's journal and hashes the dataset. Throws onav::Error naming the file and
  // the problem (a missing or corrupt split, an unusable episode, a missing scene, a bad
  // configuration). `renderer` must outlive the handler and be used from this thread only.
  RequestHandler(const ServiceOptions& options, sim::Renderer* renderer, const Log& log = Log::standard());
  // Releases the claims of the episodes in flight (they will be run again).
  ~RequestHandler();
  RequestHandler(const RequestHandler&) = delete;
  RequestHandler& operator=(const RequestHandler&) = delete;

  // Whether `request` may be handled: false (counted, logged as refusals are) when its client
  // key is over max_request_rate at `now` (a token bucket per key); the caller then drops it
  // without an answer. Call before handle() for every request taken from the transport.
  bool admit(const rpc::Incoming& request, Clock::time_point now);

  // Answers `request` into *reply (a reply from msg::make_reply(): this fills status, error,
  // session and the payload; the transport fills the header). The reply's sequences are views
  // of the session's buffers, valid until the next call on this handler. A retry
  // (request.retry) gets the cached reply to that seq, unchanged, and acts on nothing.
  // Never throws; an internal failure is STATUS_ERROR with its message.
  void handle(const rpc::Incoming& request, objectnav_Reply* reply);

  // A client is gone (the transport's take_lost()): each of its sessions is closed, an episode
  // in flight recorded failed ("agent_lost") with `reason` ("agent lost: liveliness lost").
  void client_lost(const std::string& client, const std::string& reason);

  // Closes every session that got no request for step_deadline_s since its last reply: its
  // episode in flight recorded failed ("deadline"), or none between episodes. Returns how many.
  int check_deadlines(Clock::time_point now);

  // Gives back the claims of every episode in flight without recording anything (SIGTERM:
  // a restart runs them again). Their sessions stay open with no episode.
  void release_in_flight();

  // Whether every episode of the split is recorded (by any server sharing RUN_DIR).
  bool complete() { return run_->complete(); }
  // Episodes of the split not yet recorded nor claimed by anyone: num_episodes' answer.
  size_t available_episodes() { return run_->available(); }
  // Writes RUN_DIR/results.json from the journal's records of this split. Throws onav::Error.
  void write_results() { run_->write_results(); }
  // The run's progress line, with the sessions open and the episodes in flight.
  std::string progress(double elapsed_seconds);

  size_t sessions() const { return sessions_.size(); }
  size_t in_flight() const { return run_->in_flight(); }
  size_t split_episodes() const { return run_->size(); }
  const HandlerCounters& counters() const { return counters_; }
  const task::TaskConfig& config() const { return config_; }
  const std::string& dataset_hash() const { return run_->dataset_hash(); }
  Run& run() { return *run_; }
  // The latest refusal ("agent NAME: WHY", the goodbye's refusal), empty when none: with
  // --stop-on-refusal and no episode started, the server ends the run with it (server.cpp),
  // since an image that cannot play the server's mode would only be restarted to refuse again.
  const std::string& last_refusal() const { return last_refusal_; }

 private:
  struct Session;
  // the last reply to a client, for a retry of its seq; holds the session whose buffers the
  // reply's sequences view, so they stay valid (a session's buffers change only on its own
  // client's next request, which replaces this)
  struct CachedReply {
    uint64_t seq = 0;
    objectnav_Reply reply;
    std::shared_ptr<Session> session;
  };

  // the calls
  std::shared_ptr<Session> hello(const rpc::Incoming& in, objectnav_Reply* reply);
  void num_episodes(Session* s, objectnav_Reply* reply);
  void reset(Session* s, objectnav_Reply* reply);
  void act(Session* s, const objectnav_Request& request, objectnav_Reply* reply);
  void episode_over(Session* s, objectnav_Reply* reply);
  void get_metrics(Session* s, objectnav_Reply* reply);
  void goodbye(Session* s, const objectnav_Request& request, objectnav_Reply* reply);

  // the calls refuse by throwing a Refusal (handler.cpp) before they change anything
  // fails the reply: status, error text, a log line, a counter
  void fail(const rpc::Incoming& in, int32_t status, const std::string& error, objectnav_Reply* reply);
  // the session a request names, bound to the request's client; nullptr when none
  std::shared_ptr<Session> find_session(const rpc::Incoming& in, std::string* why);
  // records the episode in flight of `s` (its metrics and trace so far) through the run and
  // ends it; a normal end when failure_mode is empty. Throws onav::Error when the journal
  // cannot be written (the claim is then given back).
  void record(Session* s, const std::string& failure_mode, const std::string& reason);
  // closes a session, after recording its episode in flight as failed (failure_mode, reason);
  // `why_closed` is what later UNKNOWN_SESSION replies say
  void close(const std::string& session_id, const std::string& failure_mode, const std::string& reason,
             const std::string& why_closed);

  ServiceOptions options_;
  sim::Renderer* renderer_;
  const Log* log_;
  task::TaskConfig config_;
  SessionInfo session_info_;  // what hello announces (task::session_info)
  std::unique_ptr<Run> run_;
  std::map<std::string, std::shared_ptr<Session>> sessions_;  // by session id
  std::string last_refusal_;
  std::map<std::string, CachedReply> replies_;                // by client key: the last reply
  std::deque<std::pair<std::string, std::string>> closed_;    // recently closed: id, why
  uint64_t next_session_ = 1;
  std::string session_prefix_;  // random, per handler
  HandlerCounters counters_;
  // the refusal lines of one client key in the current window (a flood is summarised)
  struct Quiet {
    Clock::time_point since;
    int lines = 0;
    uint64_t suppressed = 0;
  };
  std::map<std::string, Quiet> quiet_;  // by client key
  // a client's refusal or drop, logged: 5 lines a log window per client, then counted
  void log_refusal(const std::string& client, const std::string& line);
  struct Bucket {
    double tokens = 0;
    Clock::time_point last;
  };
  std::map<std::string, Bucket> buckets_;  // by client key (admit)
  uint64_t admitted_since_sweep_ = 0;
};

}  // namespace onav::service
