#include "agent/client/env_client.h"

#include <algorithm>
#include <chrono>
#include <thread>

#include "common/check.h"
#include "idl/rpc.h"

namespace onav::client {

struct EnvClient::Impl {
  ClientOptions options;
  std::unique_ptr<rpc::RpcClient> rpc;
  msg::OwnedReply reply;
  bool open = false;
  SessionInfo session;
  EpisodeInfo episode;
  Observation observation;
  Metrics metrics;
  bool has_metrics = false;

  // One call; throws for a refusal unless its status is `allowed`.
  const objectnav_Reply& call(int32_t what, int32_t action = 0, double timeout_s = -1,
                              int32_t allowed = objectnav_STATUS_OK, const std::string& refusal = "") {
    if (!rpc) throw Error(msg::call_name(what) + ": not connected (call connect first)");
    objectnav_Request request = msg::make_request(what);
    request.action = action;
    msg::set(request.refusal, refusal);
    msg::set(request.server, session.server);
    msg::set(request.session, session.session);
    rpc->call(&request, &reply, timeout_s < 0 ? options.call_timeout_s : timeout_s);
    const objectnav_Reply& r = reply.get();
    if (r.status != objectnav_STATUS_OK && r.status != allowed) {
      throw Error("server " + std::string(msg::get(r.server)) + ": " + msg::call_name(what) + ": " +
                  msg::status_name(r.status) + ": " + std::string(msg::get(r.error)));
    }
    return r;
  }

  // views of the reply's buffers: no copy (they are reused by the next call)
  void take_observation(const objectnav_Reply& r) {
    if (!r.has_observation) throw Error("server " + session.server + ": a reply with no observation");
    msg::from_wire(r.observation, &observation);
  }

  void take_metrics(const objectnav_Metrics& m) {
    msg::from_wire(m, &metrics);
    has_metrics = true;
  }
};

EnvClient::EnvClient(ClientOptions options) : impl_(std::make_unique<Impl>()) { impl_->options = options; }

EnvClient::~EnvClient() {
  if (!impl_->open) return;
  try {
    impl_->call(objectnav_CALL_GOODBYE, 0, 2.0);
  } catch (const Error&) {
    // leaving anyway: the server notices the closed client
  }
}

const SessionInfo& EnvClient::connect(uint32_t domain, const std::string& agent, double timeout_s) {
  Impl& m = *impl_;
  if (m.open) throw Error("connect: already connected to server " + m.session.server + " (goodbye first)");
  rpc::Options options;
  options.retry_interval_s = m.options.retry_interval_s;
  options.liveliness_lease_s = m.options.liveliness_lease_s;
  if (!m.options.security_dir.empty()) options.security = dds::load_security(m.options.security_dir);
  m.rpc = std::make_unique<rpc::RpcClient>(domain, options);
  m.session = SessionInfo{};
  m.has_metrics = false;

  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(std::max(0.0, timeout_s));
  const auto left = [&] {
    return std::max(0.0, std::chrono::duration<double>(deadline - std::chrono::steady_clock::now()).count());
  };
  objectnav_Request request = msg::make_request(objectnav_CALL_HELLO);
  msg::set(request.agent, agent);
  try {
    m.rpc->call(&request, &m.reply, timeout_s);
    while (m.options.wait_when_full && m.reply->status == objectnav_STATUS_SERVER_FULL && left() > 0.5) {
      std::this_thread::sleep_for(std::chrono::milliseconds(500));
      m.rpc->call(&request, &m.reply, left());
    }
    const objectnav_Reply& refused = m.reply.get();
    if (refused.status != objectnav_STATUS_OK) {
      throw Error("server " + std::string(msg::get(refused.server)) + ": hello: " + msg::status_name(refused.status) +
                  ": " + std::string(msg::get(refused.error)));
    }
  } catch (const Error&) {
    m.rpc.reset();  // no session: a later call says "not connected" instead of waiting for a server
    throw;
  }
  const objectnav_Reply& r = m.reply.get();
  SessionInfo& s = m.session;
  s.session = std::string(msg::get(r.session));
  s.server = std::string(msg::get(r.server));
  msg::from_wire(r.hello, &s);
  s.num_episodes = r.num_episodes;
  m.open = true;
  return s;
}

size_t EnvClient::num_episodes() { return impl_->call(objectnav_CALL_NUM_EPISODES).num_episodes; }

bool EnvClient::reset() {
  Impl& m = *impl_;
  const objectnav_Reply& r = m.call(objectnav_CALL_RESET, 0, -1, objectnav_STATUS_NO_MORE_EPISODES);
  if (r.status == objectnav_STATUS_NO_MORE_EPISODES) return false;
  m.has_metrics = false;
  msg::from_wire(r.episode, &m.episode);
  m.take_observation(r);
  return true;
}

bool EnvClient::step(Action action) {
  Impl& m = *impl_;
  const objectnav_Reply& r = m.call(objectnav_CALL_ACT_ON_ENVIRONMENT, static_cast<int32_t>(action));
  m.take_observation(r);
  if (r.has_metrics) m.take_metrics(r.metrics);
  return r.episode_over;
}

bool EnvClient::episode_over() { return impl_->call(objectnav_CALL_EPISODE_OVER).episode_over; }

void EnvClient::goodbye() { refuse(""); }

void EnvClient::refuse(const std::string& reason) {
  Impl& m = *impl_;
  if (!m.open) return;
  m.open = false;
  m.call(objectnav_CALL_GOODBYE, 0, -1, objectnav_STATUS_OK, reason);
  m.rpc.reset();  // a clean close: the server forgets this client now
}

bool EnvClient::connected() const { return impl_->open; }
const SessionInfo& EnvClient::session() const { return impl_->session; }
const EpisodeInfo& EnvClient::episode() const { return impl_->episode; }
const Observation& EnvClient::observation() const { return impl_->observation; }

const Metrics& EnvClient::metrics() {
  Impl& m = *impl_;
  if (!m.has_metrics) {
    const objectnav_Reply& r = m.call(objectnav_CALL_GET_METRICS);
    m.take_metrics(r.metrics);
  }
  return m.metrics;
}

uint64_t EnvClient::resent() const { return impl_->rpc ? impl_->rpc->stats().resent : 0; }

}  // namespace onav::client
