#include "idl/rpc.h"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstring>
#include <deque>
#include <map>
#include <mutex>
#include <random>
#include <sstream>
#include <thread>
#include <unordered_map>

#include "common/check.h"
#include "common/duration.h"
#include "idl/dds.h"

namespace onav::rpc {
namespace {

using Clock = std::chrono::steady_clock;

Clock::time_point after(Clock::time_point t, double seconds) {
  return t + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
}

std::string format_seconds(double s) {
  std::ostringstream out;
  out.precision(s < 10 ? 2 : 3);
  out << s;
  return out.str();
}

// keys become partition names: no wildcards ('*', '?'), nothing odd
bool valid_key(std::string_view key) {
  if (key.empty()) return false;
  return std::all_of(key.begin(), key.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '-' ||
           c == '_' || c == '.';
  });
}

void check_service(const std::string& service) {
  const bool ok = !service.empty() && std::all_of(service.begin(), service.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_';
  });
  if (!ok) throw Error("rpc service name '" + service + "': use [A-Za-z0-9_] only");
}

std::string host_name() {
  char buf[256] = {};
  if (::gethostname(buf, sizeof buf - 1) != 0) return "host";
  std::string name;
  for (const char* p = buf; *p != '\0' && name.size() < 24; ++p) {
    const char c = *p;
    if ((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '-') name += c;
  }
  return name.empty() ? "host" : name;
}

std::string random_hex(int digits) {
  std::random_device device;
  std::mt19937_64 rng((static_cast<uint64_t>(device()) << 32) ^ device() ^
                      static_cast<uint64_t>(Clock::now().time_since_epoch().count()));
  static const char* kHex = "0123456789abcdef";
  std::string s;
  uint64_t bits = rng();
  for (int i = 0; i < digits; ++i) {
    if (i == 16) bits = rng();
    s += kHex[bits & 15];
    bits >>= 4;
  }
  return s;
}

// the topic names; throws for a service name that cannot be part of one
std::string request_topic_name(const std::string& service) {
  check_service(service);
  return "onav_" + service + "_request";
}
std::string reply_topic_name(const std::string& service) {
  check_service(service);
  return "onav_" + service + "_reply";
}

// a client's requests: its instance is disposed only by a clean close (~RpcClient), so the
// server tells a close (DISPOSED) from a loss of liveliness (NO_WRITERS)
dds::Qos request_writer_qos(const Options& options) {
  dds::Qos q;
  q.history = dds::Qos::History::kKeepAll;
  q.liveliness_lease_s = options.liveliness_lease_s;
  q.autodispose = false;
  return q;
}

dds::Qos request_reader_qos() {
  dds::Qos q;
  q.history = dds::Qos::History::kKeepAll;
  return q;
}

// replies: one instance per client, a newer reply replaces an unread older one
dds::Qos reply_qos() {
  dds::Qos q;
  q.history = dds::Qos::History::kKeepLast;
  q.depth = 1;
  return q;
}

dds::Qos partition_qos(const std::string& partition) {
  dds::Qos q;
  q.partitions = {partition};
  return q;
}

}  // namespace

std::string reply_partition(const std::string& service, const std::string& client_key) {
  return "onav." + service + "." + client_key;
}

std::string request_partition(const std::string& service, const std::string& client_key) {
  return "onav." + service + ".request." + client_key;
}

std::string key_identity(const std::string& client_key) {
  return client_key.substr(0, client_key.find('.'));
}

std::string reason_name(LostClient::Reason reason) {
  switch (reason) {
    case LostClient::Reason::kLiveliness: return "liveliness lost";
    case LostClient::Reason::kClosed: return "closed";
    case LostClient::Reason::kUnmatched: return "reply reader gone";
    case LostClient::Reason::kIdle: return "idle";
  }
  return "?";
}

// ---------------------------------------------------------------------------------- server

struct RpcServer::Impl {
  std::vector<intptr_t> triggered = std::vector<intptr_t>(16);  // RpcServer::next's, reused
  // one client: its reply writer (in its partition) and where its requests stand
  struct Client {
    std::string key;
    intptr_t token = 0;
    dds::Publisher publisher;
    dds::Writer writer;
    uint64_t owner = 0;         // the DDS writer (publication handle) whose first request
                                // made this client: the only one whose samples count for it
    uint64_t last_seq = 0;      // the newest seq handed on (or refused)
    uint64_t answered_seq = 0;  // the newest seq answered
    bool answer_unmatched = false;  // that answer was written before the reader matched
    bool matched = false;       // the client's reader has matched the writer
    Clock::time_point last_reply;
    bool idle_reported = false;
    Client(const dds::Participant& participant, const dds::Topic& topic, const std::string& partition)
        : publisher(participant, partition_qos(partition)), writer(publisher, topic, reply_qos()) {}
  };

  // a reply owed to a client whose reader has not matched yet (a refusal, a first reply),
  // written by process() once it has, or at match_timeout_s
  struct Deferred {
    std::string key;
    objectnav_Reply reply;
    Clock::time_point since;
  };

  Options options;
  std::string id;
  dds::Participant participant;
  dds::Topic request_topic;
  dds::Topic reply_topic;
  dds::Subscriber request_subscriber;  // every client's request partition
  dds::Reader requests;
  dds::ReadCondition request_ready;
  dds::WaitSet waitset;
  std::vector<std::string> writer_partitions;  // scratch of handle()'s identity check

  mutable std::mutex mutex;  // guards what follows
  std::map<std::string, std::shared_ptr<Client>, std::less<>> clients;  // by key (string_view lookups)
  std::unordered_map<intptr_t, std::string> token_keys;
  std::unordered_map<uint64_t, std::string> instance_keys;  // request instance -> client key
  std::vector<LostClient> lost;
  ServerStats stats;

  // next()'s own: the requests to hand on, in order (a vector drained from `ready_head`, so the
  // steady state allocates nothing: the client's key is not copied until next() assigns it
  // into the caller's Incoming, whose string keeps its capacity)
  struct Ready {
    std::shared_ptr<Client> client;
    bool retry = false;
    objectnav_Request request;
    Clock::time_point received;
  };
  std::vector<Ready> ready;
  size_t ready_head = 0;
  std::vector<Deferred> deferred;
  intptr_t next_token = 1;
  objectnav_Request sample;

  Impl(uint32_t domain, Options o)
      : options(std::move(o)),
        participant(domain, options.security ? &*options.security : nullptr),
        request_topic(participant, request_topic_name(options.service), objectnav_Request_desc),
        reply_topic(participant, reply_topic_name(options.service), objectnav_Reply_desc),
        request_subscriber(participant, partition_qos(request_partition(options.service, "*"))),
        requests(request_subscriber, request_topic, request_reader_qos()),
        request_ready(requests),
        waitset(participant) {
    waitset.attach(request_ready, 0);
    std::memset(&sample, 0, sizeof sample);
  }

  // forgets a client (caller holds the mutex); its writer is deleted with the last reference
  void lose(std::string key, LostClient::Reason reason) {
    auto it = clients.find(key);
    if (it == clients.end()) return;
    waitset.detach(it->second->writer);
    token_keys.erase(it->second->token);
    clients.erase(it);
    lost.push_back(LostClient{key, reason});
    ++stats.clients_lost;
    std::erase_if(deferred, [&](const Deferred& d) { return d.key == key; });
  }

  std::shared_ptr<Client> find_or_add(std::string_view key_view) {
    auto it = clients.find(key_view);
    if (it != clients.end()) return it->second;
    if (clients.size() >= options.max_clients) return nullptr;
    const std::string key(key_view);
    auto client = std::make_shared<Client>(participant, reply_topic, reply_partition(options.service, key));
    client->key = key;
    client->token = next_token++;
    waitset.attach(client->writer, client->token);
    token_keys[client->token] = key;
    clients[key] = client;
    return client;
  }

  // a refusal by the transport: a reply with the header of `request`, status and error
  void refuse(const objectnav_Request& request, int32_t status, const std::string& error) {
    Deferred d;
    d.key = std::string(msg::get(request.client));
    d.reply = msg::make_reply(status);
    msg::set(d.reply.client, d.key);
    d.reply.seq = request.seq;
    d.reply.call = request.call;
    msg::set(d.reply.session, msg::get(request.session));
    msg::set(d.reply.server, id);
    d.reply.protocol_version = msg::kProtocolVersion;
    msg::set(d.reply.error, error);
    d.since = Clock::now();
    deferred.push_back(d);
    ++stats.refused;
  }

  // whether the writer `publication` declared exactly the request partition of `key`
  bool writes_as(uint64_t publication, std::string_view key) {
    return requests.matched_writer_partitions(publication, &writer_partitions) && writer_partitions.size() == 1 &&
           writer_partitions[0] == request_partition(options.service, std::string(key));
  }

  // one taken sample (caller holds the mutex)
  void handle(const objectnav_Request& request, const dds::SampleInfo& info) {
    if (!info.valid) {
      // an instance state change only: the client's writer went away
      auto it = instance_keys.find(info.instance_handle);
      if (it != instance_keys.end() && info.instance_state != dds::InstanceState::kAlive) {
        const std::string key = it->second;
        // a dispose by another writer than the client's own (one that wrote with its key) is
        // an impersonation: the client stays
        const auto c = clients.find(key);
        if (info.instance_state == dds::InstanceState::kDisposed && c != clients.end() &&
            info.publication_handle != c->second->owner) {
          ++stats.impersonations;
          return;
        }
        instance_keys.erase(it);
        lose(key, info.instance_state == dds::InstanceState::kDisposed ? LostClient::Reason::kClosed
                                                                      : LostClient::Reason::kLiveliness);
      }
      return;
    }
    const std::string_view key = msg::get(request.client);
    if (!valid_key(key)) {
      ++stats.malformed;
      return;
    }
    const std::string_view to = msg::get(request.server);
    if (!to.empty() && to != id) {
      ++stats.not_ours;
      return;
    }
    const bool alive = info.instance_state == dds::InstanceState::kAlive;
    if (!alive && clients.find(key) == clients.end()) {
      ++stats.stale;  // from a client already gone (and reported): nobody to answer
      return;
    }
    // a session belongs to the writer that opened it: another writer using its key (an
    // eavesdropper that read it off the topic) can neither act, stale its seqs nor close it
    if (const auto c = clients.find(key); c != clients.end() && c->second->owner != info.publication_handle) {
      ++stats.impersonations;
      return;
    }
    // a new key only from a writer in its own request partition: with DDS Security the
    // partitions a writer may use are its authenticated identity's, so a participant cannot
    // open a session under another's key (without, any participant may use any partition)
    if (clients.find(key) == clients.end() && !writes_as(info.publication_handle, key)) {
      ++stats.identity_mismatches;
      return;
    }
    if (std::string& k = instance_keys[info.instance_handle]; k != key) k.assign(key);
    std::shared_ptr<Client> client = find_or_add(key);
    if (!client) {
      ++stats.dropped_full;
      return;
    }
    if (client->owner == 0) client->owner = info.publication_handle;
    client->idle_reported = false;
    const uint64_t seq = request.seq;
    if (seq != 0 && seq < client->last_seq) {
      ++stats.stale;
    } else if (seq != 0 && seq == client->last_seq) {
      // a repeat: while it is being answered, or queued while it was, it needs nothing (the
      // reliable reply reaches the matched reader); one that comes retry_interval_s after the
      // answer, or after an answer written before the reader matched, means the reply was lost
      const bool lost_reply =
          client->answered_seq == seq &&
          (client->answer_unmatched || seconds_between(client->last_reply, Clock::now()) > options.retry_interval_s);
      if (lost_reply) {
        client->answer_unmatched = false;
        client->last_reply = Clock::now();  // one flagged repeat per retry interval
        ready.push_back(Ready{client, true, request, Clock::now()});
        ++stats.retries;
        ++stats.requests;
      } else {
        ++stats.duplicates;
      }
    } else if (seq == 0) {
      refuse(request, objectnav_STATUS_BAD_REQUEST,
             "request seq 0: sequence numbers start at 1 (set by onav's RpcClient)");
    } else if (request.protocol_version != msg::kProtocolVersion) {
      client->last_seq = seq;
      refuse(request, objectnav_STATUS_VERSION_MISMATCH,
             "protocol version " + std::to_string(request.protocol_version) + " requested, server " + id +
                 " speaks version " + std::to_string(msg::kProtocolVersion) +
                 ": use an onav client of the same protocol version");
    } else {
      client->last_seq = seq;
      ready.push_back(Ready{client, false, request, Clock::now()});
      ++stats.requests;
    }
    // the last samples of a client that closed or died carry its instance's state
    if (!alive) {
      instance_keys.erase(info.instance_handle);
      lose(std::string(key), info.instance_state == dds::InstanceState::kDisposed ? LostClient::Reason::kClosed
                                                                    : LostClient::Reason::kLiveliness);
    }
  }

  // takes what DDS has, notices lost clients, sends owed refusals
  void process(const std::vector<intptr_t>& triggered) {
    std::lock_guard<std::mutex> lock(mutex);
    // requests and instance state changes
    dds::SampleInfo info;
    while (requests.take(&sample, &info)) handle(sample, info);
    // reply writers whose readers came or went
    for (intptr_t token : triggered) {
      auto key = token_keys.find(token);
      if (key == token_keys.end()) continue;
      auto it = clients.find(key->second);
      if (it == clients.end()) continue;
      const dds::MatchStatus m = it->second->writer.take_match_status();
      if (m.current > 0) it->second->matched = true;
      if (m.current == 0 && m.total > 0) lose(key->second, LostClient::Reason::kUnmatched);
    }
    // refusals whose client is matched now, or that waited too long
    const Clock::time_point now = Clock::now();
    for (auto it = deferred.begin(); it != deferred.end();) {
      auto c = clients.find(it->key);
      const bool gone = c == clients.end();
      const bool matched = !gone && (c->second->matched || c->second->writer.matched() > 0);
      const bool expired = seconds_between(it->since, now) > options.match_timeout_s;
      if (!gone && (matched || expired)) {
        c->second->writer.write(&it->reply);
        c->second->answered_seq = std::max(c->second->answered_seq, it->reply.seq);
        c->second->answer_unmatched = !matched;
        c->second->last_reply = now;
        ++stats.replies;
        if (!matched) ++stats.unmatched_replies;
      }
      if (gone || matched || expired) {
        it = deferred.erase(it);
      } else {
        ++it;
      }
    }
    // clients that went quiet after their last reply
    if (options.idle_timeout_s > 0) {
      for (auto& [key, client] : clients) {
        if (!client->idle_reported && client->answered_seq == client->last_seq && client->answered_seq > 0 &&
            seconds_between(client->last_reply, now) > options.idle_timeout_s) {
          client->idle_reported = true;
          lost.push_back(LostClient{key, LostClient::Reason::kIdle});
        }
      }
    }
  }
};

RpcServer::RpcServer(uint32_t domain, Options options) : impl_(std::make_unique<Impl>(domain, std::move(options))) {
  static std::atomic<int> counter{0};
  impl_->id = impl_->options.server_id.empty()
                  ? host_name() + "-" + std::to_string(::getpid()) + "-" + std::to_string(counter++)
                  : impl_->options.server_id;
}

RpcServer::~RpcServer() = default;

bool RpcServer::next(Incoming* incoming, double timeout_s) {
  const Clock::time_point deadline = after(Clock::now(), std::max(0.0, timeout_s));
  // the waitset's answer, kept across calls (sized once)
  std::vector<intptr_t>& triggered = impl_->triggered;
  for (;;) {
    impl_->process(triggered);
    if (impl_->ready_head < impl_->ready.size()) {
      Impl::Ready& r = impl_->ready[impl_->ready_head++];
      incoming->client.assign(r.client->key);
      incoming->retry = r.retry;
      incoming->request = r.request;
      incoming->received = r.received;
      r.client.reset();
      if (impl_->ready_head == impl_->ready.size()) {
        impl_->ready.clear();  // keeps its capacity
        impl_->ready_head = 0;
      }
      return true;
    }
    const Clock::time_point now = Clock::now();
    if (now >= deadline) return false;
    // owed refusals and idle clients need a look even when DDS stays quiet
    double wait = seconds_between(now, deadline);
    {
      std::lock_guard<std::mutex> lock(impl_->mutex);
      if (!impl_->deferred.empty()) wait = std::min(wait, 0.05);
    }
    if (impl_->options.idle_timeout_s > 0) wait = std::min(wait, std::max(0.01, impl_->options.idle_timeout_s / 4));
    impl_->waitset.wait(wait, &triggered);
  }
}

std::vector<LostClient> RpcServer::take_lost() {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  std::vector<LostClient> out;
  out.swap(impl_->lost);
  return out;
}

void RpcServer::reply(const Incoming& request, objectnav_Reply* reply) {
  std::shared_ptr<Impl::Client> client;
  bool matched = false;
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    auto it = impl_->clients.find(request.client);
    if (it == impl_->clients.end()) return;  // lost meanwhile: nobody to answer
    client = it->second;
    matched = client->matched;
  }
  // the header
  msg::set(reply->client, request.client);
  reply->seq = request.request.seq;
  reply->call = request.request.call;
  reply->protocol_version = msg::kProtocolVersion;
  msg::set(reply->server, impl_->id);
  // the first reply to a client must wait until its reader has matched (or it would be lost).
  // One without an observation (a hello's, a refusal's: the usual first) is held and written
  // by next() on match or at match_timeout_s, so a key without a reader never blocks the
  // server's thread; one with an observation views the caller's buffers and waits here.
  if (!matched && !(reply->has_observation && (reply->observation.rgb._length > 0 ||
                                               reply->observation.depth._length > 0 ||
                                               reply->observation.semantic._length > 0))) {
    Impl::Deferred d;
    d.key = request.client;
    d.reply = *reply;
    d.reply.observation.rgb = {};
    d.reply.observation.depth = {};
    d.reply.observation.semantic = {};
    d.since = Clock::now();
    std::lock_guard<std::mutex> lock(impl_->mutex);
    impl_->deferred.push_back(d);
    return;
  }
  if (!matched) {
    const Clock::time_point deadline = after(Clock::now(), impl_->options.match_timeout_s);
    while (!(matched = client->writer.matched() > 0) && Clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::microseconds(500));
    }
  }
  client->writer.write(reply);
  std::lock_guard<std::mutex> lock(impl_->mutex);
  if (matched) client->matched = true;
  client->answered_seq = std::max(client->answered_seq, request.request.seq);
  client->answer_unmatched = !matched;
  client->last_reply = Clock::now();
  ++impl_->stats.replies;
  if (!matched) ++impl_->stats.unmatched_replies;
}

const std::string& RpcServer::id() const { return impl_->id; }
uint32_t RpcServer::domain() const { return impl_->participant.domain(); }

size_t RpcServer::clients() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->clients.size();
}

ServerStats RpcServer::stats() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->stats;
}

// ---------------------------------------------------------------------------------- client

struct RpcClient::Impl {
  Options options;
  std::string key;
  dds::Participant participant;
  dds::Topic request_topic;
  dds::Topic reply_topic;
  dds::Publisher publisher;  // in its request partition
  dds::Writer requests;
  dds::Subscriber subscriber;
  dds::Reader replies;
  dds::ReadCondition reply_ready;
  dds::WaitSet on_reply;
  dds::WaitSet on_match;
  std::vector<intptr_t> triggered;  // the waitsets' answer, sized once: a call allocates nothing
  uint64_t seq = 0;
  uint64_t server_writer = 0;  // the reply writer that answered the last hello (0: none yet)
  ClientStats stats;

  Impl(uint32_t domain, Options o, std::string k)
      : options(std::move(o)),
        key(std::move(k)),
        participant(domain, options.security ? &*options.security : nullptr),
        request_topic(participant, request_topic_name(options.service), objectnav_Request_desc),
        reply_topic(participant, reply_topic_name(options.service), objectnav_Reply_desc),
        publisher(participant, partition_qos(request_partition(options.service, key))),
        requests(publisher, request_topic, request_writer_qos(options)),
        subscriber(participant, partition_qos(reply_partition(options.service, key))),
        replies(subscriber, reply_topic, reply_qos()),
        reply_ready(replies),
        on_reply(participant),
        on_match(participant) {
    on_reply.attach(reply_ready, 1);
    on_match.attach(requests, 2);
    triggered.reserve(16);
  }

  // a clean close: dispose this client's request instance (the server reports kClosed), then
  // delete the request writer before the reply reader
  ~Impl() {
    try {
      objectnav_Request r = msg::make_request(0);
      msg::set(r.client, key);
      requests.dispose(&r);
    } catch (const Error&) {
      // closing anyway; the server notices by liveliness instead
    }
    requests.reset();
  }

  bool wait_for_server(Clock::time_point deadline) {
    for (;;) {
      (void)requests.take_match_status();  // clears the trigger
      if (requests.matched() > 0) return true;
      const Clock::time_point now = Clock::now();
      if (now >= deadline) return false;
      on_match.wait(seconds_between(now, deadline), &triggered);
    }
  }
};

RpcClient::RpcClient(uint32_t domain, Options options) {
  // with security the key starts with the identity's name: its permissions allow it the
  // partitions "onav.objectnav.<name>.*" and "onav.objectnav.request.<name>.*" only
  const std::string key = options.security
                              ? options.security->name + "." + std::to_string(::getpid()) + "-" + random_hex(8)
                              : host_name() + "-" + std::to_string(::getpid()) + "-" + random_hex(12);
  impl_ = std::make_unique<Impl>(domain, std::move(options), key);
}

RpcClient::~RpcClient() = default;

bool RpcClient::wait_for_server(double timeout_s) {
  return impl_->wait_for_server(after(Clock::now(), std::max(0.0, timeout_s)));
}

void RpcClient::call(objectnav_Request* request, msg::OwnedReply* reply, double timeout_s) {
  Impl& m = *impl_;
  const Clock::time_point t0 = Clock::now();
  const Clock::time_point deadline = after(t0, std::max(0.0, timeout_s));
  msg::set(request->client, m.key);
  request->seq = ++m.seq;
  request->protocol_version = msg::kProtocolVersion;
  ++m.stats.calls;

  const auto no_answer = [&](const std::string& why) {
    return Error("no server answered on domain " + std::to_string(m.participant.domain()) + " within " +
                 format_seconds(timeout_s) + " s (" + msg::call_name(request->call) + ", seq " +
                 std::to_string(request->seq) + ", service '" + m.options.service + "'; " + why + ")");
  };
  if (!m.wait_for_server(deadline)) {
    throw no_answer(
        "no server's request reader matched: is onav-server running on this domain, with the same "
        "CYCLONEDDS_URI" +
        (dds::ensure_config().empty() ? std::string() : " (" + dds::ensure_config() + ")") + "?" +
        (m.options.security ? " With DDS Security as '" + m.options.security->name +
                                  "': a secure server refuses an identity its CA did not sign or has revoked, "
                                  "and a server without --security is not seen at all; its log names a refused "
                                  "participant"
                            : std::string()));
  }
  m.requests.write(request);
  // re-send with backoff: 50 ms, 100 ms, ... up to retry_interval_s
  double backoff = std::min(0.05, m.options.retry_interval_s);
  Clock::time_point resend = after(Clock::now(), backoff);
  const std::string_view server = msg::get(request->server);
  // replies count from the writer that answered the session's hello only; a hello binds anew
  // (a restarted server answers with another writer)
  const bool hello = request->call == objectnav_CALL_HELLO;
  dds::SampleInfo info;
  for (;;) {
    while (m.replies.take(&reply->get(), &info)) {
      if (!info.valid) continue;
      if (msg::get(reply->get().client) != m.key) {
        ++m.stats.foreign_replies;
      } else if (!hello && m.server_writer != 0 && info.publication_handle != m.server_writer) {
        ++m.stats.impostor_replies;
      } else if (reply->get().seq != request->seq ||
                 (!server.empty() && msg::get(reply->get().server) != server)) {
        ++m.stats.stale_replies;
      } else {
        if (hello) m.server_writer = info.publication_handle;
        return;
      }
    }
    Clock::time_point now = Clock::now();
    if (now >= deadline) {
      throw no_answer(std::to_string(m.requests.matched()) + " server(s) matched, " +
                      std::to_string(m.stats.resent) + " request(s) re-sent so far by this client");
    }
    if (now >= resend) {
      if (m.requests.matched() > 0) {
        m.requests.write(request);
        ++m.stats.resent;
      }
      backoff = std::min(backoff * 2, m.options.retry_interval_s);
      resend = after(now, backoff);
    }
    m.on_reply.wait(seconds_between(now, std::min(deadline, resend)), &m.triggered);
  }
}

const std::string& RpcClient::key() const { return impl_->key; }
uint32_t RpcClient::domain() const { return impl_->participant.domain(); }
uint64_t RpcClient::last_seq() const { return impl_->seq; }
ClientStats RpcClient::stats() const { return impl_->stats; }

}  // namespace onav::rpc
