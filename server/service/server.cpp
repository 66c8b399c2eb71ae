#include "server/service/server.h"

#include <signal.h>

#include <atomic>
#include <chrono>
#include <csignal>

#include "common/check.h"
#include "common/duration.h"
#include "idl/dds.h"
#include "idl/rpc.h"

namespace onav::service {

namespace {

using Clock = std::chrono::steady_clock;

volatile std::sig_atomic_t g_signal = 0;

void on_signal(int signo) { g_signal = signo; }

// SIGINT and SIGTERM set g_signal while it lives; the previous handlers come back after
class SignalScope {
 public:
  SignalScope() {
    g_signal = 0;
    struct sigaction sa = {};
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, &old_int_);
    sigaction(SIGTERM, &sa, &old_term_);
  }
  ~SignalScope() {
    sigaction(SIGINT, &old_int_, nullptr);
    sigaction(SIGTERM, &old_term_, nullptr);
  }
  SignalScope(const SignalScope&) = delete;
  SignalScope& operator=(const SignalScope&) = delete;

 private:
  struct sigaction old_int_ = {}, old_term_ = {};
};

std::string counters_line(const HandlerCounters& c, const rpc::ServerStats& t) {
  return std::to_string(c.requests) + " requests (" + std::to_string(c.ok) + " ok, " + std::to_string(c.bad_request) +
         " bad, " + std::to_string(c.unknown_session) + " unknown session, " +
         std::to_string(c.version_mismatch + t.refused) + " refused, " + std::to_string(c.server_full) + " full, " +
         std::to_string(c.errors) + " errors, " + std::to_string(c.replayed) + " replayed, " +
         std::to_string(c.rate_limited) + " over the rate), " +
         std::to_string(c.sessions_opened) + " sessions, " + std::to_string(c.episodes_recorded) +
         " episodes recorded (" + std::to_string(c.episodes_failed) +
         " failed); transport: " + std::to_string(t.duplicates) + " duplicates, " + std::to_string(t.stale) +
         " stale, " + std::to_string(t.malformed) + " malformed, " + std::to_string(t.impersonations) +
         " impersonations, " + std::to_string(t.identity_mismatches) + " identity mismatches, " +
         std::to_string(t.clients_lost) + " clients lost";
}

}  // namespace

int run_server(const ServerOptions& options, const Log& log) {
  const Clock::time_point start = Clock::now();
  SignalScope signals;

  // the split and the run directory first: their errors are the user's most likely ones;
  // one identity ("<host>:<pid>") in replies, claims and records
  sim::RendererOptions render_options;
  render_options.cuda_device = options.cuda_device;
  sim::Renderer renderer(render_options, log);
  ServiceOptions service = options.service;
  service.server_id = Journal::server_identity();
  RequestHandler handler(service, &renderer, log);
  const std::string config = dds::ensure_config();
  rpc::Options transport;
  transport.server_id = service.server_id;
  // Cyclone's own warnings (with security: each refused handshake, retried every second) on
  // the server's log, summarised
  struct CycloneLogScope {  // declared before the RpcServer: outlives its participant
    explicit CycloneLogScope(const Log& log) {
      dds::route_cyclone_log([&log](bool error, const std::string& message) {
        log.write(error ? LogLevel::kError : LogLevel::kWarning, "DDS: " + message);
      });
    }
    ~CycloneLogScope() { dds::route_cyclone_log(nullptr); }
    CycloneLogScope(const CycloneLogScope&) = delete;
    CycloneLogScope& operator=(const CycloneLogScope&) = delete;
  } cyclone_log(log);
  if (!options.security_dir.empty()) {
    transport.security = dds::load_security(options.security_dir);
    log.info("DDS Security as '" + transport.security->name + "' from " + transport.security->dir +
             ", its certificate valid until " + dds::format_utc(transport.security->not_after) +
             (transport.security->crl.empty() ? ", no revocation list" : ", revocation list " + transport.security->crl));
  }
  rpc::RpcServer server(options.domain, transport);
  log.info("onav-server " + std::string(version()) + " (" + server.id() +
           "): " + std::to_string(handler.split_episodes()) + " episodes of " + service.split.string() + ", mode " +
           std::string(onav::mode_name(handler.config().mode)) + ", " +
           std::to_string(handler.config().rules.num_actions) + " actions, run directory " +
           handler.run().run_dir().string() + ", DDS domain " + std::to_string(options.domain) +
           (config.empty() ? " (Cyclone's defaults)" : " (" + config + ")"));

  bool complete = false;
  Clock::time_point completed_at;
  Clock::time_point next_progress = start;
  Clock::time_point next_complete_check = start;
  std::string last_progress;
  rpc::Incoming incoming;
  while (g_signal == 0) {
    // one request; `seen` is how far the handler has caught up with what arrived
    Clock::time_point seen;
    if (server.next(&incoming, 0.05)) {
      seen = incoming.received;
      // a client over its request rate is dropped unanswered (it re-sends after its interval)
      if (handler.admit(incoming, seen)) {
        // with DDS Security a key begins with its authenticated identity's name (the
        // permissions allow no other partition): that name, not the one claimed, is the
        // session's agent in the results, so no team plays under another's name
        if (transport.security && incoming.request.call == objectnav_CALL_HELLO) {
          msg::set(incoming.request.agent, rpc::key_identity(incoming.client));
        }
        objectnav_Reply reply = msg::make_reply(objectnav_STATUS_OK);
        handler.handle(incoming, &reply);
        try {
          server.reply(incoming, &reply);
        } catch (const Error& e) {
          log.error("reply to client " + incoming.client + " not sent: " + e.what());
        }
      }
    } else {
      seen = Clock::now();  // nothing is waiting
    }
    const Clock::time_point now = Clock::now();

    // agents that died or stopped answering
    for (const rpc::LostClient& lost : server.take_lost()) {
      handler.client_lost(lost.client, "agent lost: " + rpc::reason_name(lost.reason));
    }
    // a session's silence is measured up to when the newest handled request was taken from
    // DDS, not to now: a request that waited behind a slow call (a scene loading) does not
    // count as silence (the resolution is about one batch of queued requests)
    handler.check_deadlines(seen);

    // the end of the run
    if (!complete && now >= next_complete_check) {
      next_complete_check = now + std::chrono::milliseconds(250);
      if (handler.complete()) {
        complete = true;
        completed_at = now;
        handler.write_results();
        log.info(handler.progress(seconds_between(start, now)));
        log.info("every episode is recorded: wrote " + (handler.run().run_dir() / "results.json").string());
      }
    }
    // --stop-on-refusal (an evaluation of one agent image, docker/entrypoint-server): an agent
    // that cannot play this run (its mode, its action space) before any episode began ends it
    // here with the reason, rather than waiting for restarts of it that would refuse too
    if (options.stop_on_refusal && !handler.last_refusal().empty() && handler.counters().episodes_started == 0 &&
        handler.sessions() == 0) {
      log.error(handler.last_refusal() + "; no episode was played: the server stops (exit 4)");
      log.info(counters_line(handler.counters(), server.stats()));
      return 4;
    }
    if (complete && !options.serve_forever &&
        (handler.sessions() == 0 || seconds_between(completed_at, now) > options.linger_s)) {
      break;
    }
    if (now >= next_progress) {
      next_progress =
          now + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(options.progress_interval_s));
      // only when something moved
      const std::string line = handler.progress(seconds_between(start, now));
      const std::string state = std::to_string(handler.counters().requests) + "/" + std::to_string(handler.sessions());
      if (!complete && state != last_progress) log.info(line);
      last_progress = state;
    }
  }

  log.info(counters_line(handler.counters(), server.stats()));
  if (g_signal != 0) {
    const int signo = g_signal;
    const size_t in_flight = handler.in_flight();
    handler.release_in_flight();
    log.info(std::string("stopped by ") + (signo == SIGINT ? "SIGINT" : "SIGTERM") + ": " + std::to_string(in_flight) +
             " episode(s) in flight given back, the journal is intact; " +
             handler.progress(seconds_between(start, Clock::now())));
    return 128 + signo;
  }
  return 0;
}

}  // namespace onav::service
