// Request/reply over Cyclone DDS, in the style of ROS 2's Cyclone layer (docs/PROTOCOL.md):
// one request topic and one reply topic per service, every sample headed by the client's key
// and a sequence number.
//
//   RpcClient (one per agent process)          RpcServer (onav-server)
//     call(request) --- onav_<service>_request -->  next(&incoming)
//         partition "onav.<service>.request.<key>"   ... the session logic ...
//     <-- onav_<service>_reply, partition ------  reply(incoming, &reply)
//         "onav.<service>.<client key>"
//
// - Replies reach only their client: each client reads replies in its own partition, and the
//   server writes them with a writer per client in that partition, so DDS matches the pair at
//   discovery and a 2 MB observation is sent to one reader, not filtered on arrival.
// - The first reply to a new client is written once that client's reader has matched the
//   client's reply writer (or after match_timeout_s), so it is not lost: a reply without an
//   observation is held and written by next(), so a client without a reader never blocks the
//   server's thread; one with an observation (a first request that is a reset) waits in
//   reply().
// - A client re-sends an unanswered request with the same seq (after 50 ms, doubling up to
//   retry_interval_s). The server hands each (client, seq) to its caller once: repeats that come
//   while it is being answered, or soon after, are dropped; one that comes retry_interval_s after
//   the answer (or after an answer written before the client's reader matched) means the reply
//   was lost and comes back flagged `retry`: answer it again with the same reply, do not act
//   again. Older seqs are dropped.
// - The transport itself refuses requests of another protocol version (STATUS_VERSION_MISMATCH)
//   and requests with seq 0 (STATUS_BAD_REQUEST); it drops samples without a valid client key
//   (they cannot be answered) and requests addressed to another server. It never throws on a
//   sample.
// - A client belongs to the DDS writer whose request made it: requests and disposes carrying
//   its key from any other writer are dropped (stats().impersonations), so a participant that
//   read a key off the topic cannot act, push the sequence numbers ahead or close the session.
//   A client takes replies only from the reply writer that answered its last CALL_HELLO.
// - A client writes its requests in a partition named by its key, and the server takes a new
//   key only from a writer in that key's partition (stats().identity_mismatches). With DDS
//   Security (Options::security) a participant's permissions allow it only the partitions of
//   its own identity, so a key is its authenticated identity's ("<name>.<pid>-<random>"): no
//   other participant can read its replies, write as it or forge a reply (docs/SECURITY.md).
// - A client is reported lost (take_lost()) when its request writer's liveliness lease expires
//   (crash, SIGKILL, a cut network: 1-1.5 x liveliness_lease_s later), when it closes (its writer
//   disposes its instance), when its reply reader unmatches, or, when idle_timeout_s is set,
//   after that long without a request since the last reply.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "idl/messages.h"
#include "idl/security.h"

namespace onav::rpc {

struct Options {
  std::string service = "objectnav";  // topics onav_<service>_request / onav_<service>_reply;
                                      // [A-Za-z0-9_] only
  double liveliness_lease_s = 2.0;    // client: AUTOMATIC liveliness of its request writer;
                                      // the server reports the client lost about this long
                                      // after it dies
  double retry_interval_s = 1.0;      // client: re-send an unanswered request at most this far
                                      // apart (first after 50 ms, doubling); server: a repeat of
                                      // an answered request this long after the answer means
                                      // the reply was lost (flagged `retry`)
  double match_timeout_s = 2.0;       // server: wait this long at most for a new client's
                                      // reader before its first reply (then write anyway)
  double idle_timeout_s = 0;          // server: report a client lost when it sent nothing this
                                      // long after its last reply; 0: never
  std::string server_id;              // server: its id in Reply.server (clients can address
                                      // it); empty: "<host>-<pid>-<n>"
  size_t max_clients = 1024;          // server: requests of further clients are dropped
  std::optional<dds::Security> security;  // DDS Security as this identity (dds::load_security);
                                      // none: plain DDS, keys are not authenticated
};

// A request as the server's caller sees it.
struct Incoming {
  std::string client;                 // the client's key (Request.client)
  bool retry = false;                 // a repeat of the last answered request: send the same
                                      // reply again, do not act on it again
  objectnav_Request request;          // as received; bounded strings NUL-terminated
  std::chrono::steady_clock::time_point received;
};

struct LostClient {
  enum class Reason {
    kLiveliness,  // its request writer's lease expired: crashed, killed, hung or cut off
    kClosed,      // it deleted its request writer (a clean exit)
    kUnmatched,   // its reply reader disappeared
    kIdle,        // no request for idle_timeout_s since the last reply (still connected)
  };
  std::string client;
  Reason reason = Reason::kLiveliness;
};
std::string reason_name(LostClient::Reason reason);  // "liveliness lost", "closed", ...

struct ServerStats {
  uint64_t requests = 0;           // handed to the caller (retries included)
  uint64_t retries = 0;            // of them, flagged `retry`
  uint64_t duplicates = 0;         // dropped: a repeat of a request being answered
  uint64_t stale = 0;              // dropped: older than the client's last request
  uint64_t malformed = 0;          // dropped: no client key
  uint64_t not_ours = 0;           // dropped: addressed to another server
  uint64_t refused = 0;            // answered by the transport (version, seq 0)
  uint64_t dropped_full = 0;       // dropped: max_clients reached
  uint64_t replies = 0;
  uint64_t unmatched_replies = 0;  // written before the client's reader matched (timed out)
  uint64_t clients_lost = 0;
  uint64_t impersonations = 0;     // dropped: a request or dispose with a client's key from
                                   // another DDS writer than the one that opened it
  uint64_t identity_mismatches = 0;  // dropped: a new key from a writer outside that key's
                                     // request partition (with DDS Security: another identity)
};

class RpcServer {
 public:
  // Joins `domain` (creates a participant; Cyclone's configuration as dds::ensure_config()).
  // Throws onav::Error naming the DDS call that failed.
  explicit RpcServer(uint32_t domain, Options options = {});
  ~RpcServer();
  RpcServer(const RpcServer&) = delete;
  RpcServer& operator=(const RpcServer&) = delete;

  // Waits up to `timeout_s` for the next request to hand to the caller and fills *incoming;
  // false on timeout. Meanwhile it notices lost clients (take_lost()) and answers what the
  // transport refuses. Call it from one thread.
  bool next(Incoming* incoming, double timeout_s);

  // The clients lost since the last call, each once; their state is forgotten (a later
  // request with the same key starts afresh). Any thread.
  std::vector<LostClient> take_lost();

  // Answers `request`: sets the reply's client, seq, call, server and protocol_version and
  // writes (a first reply: see above). The reply's
  // sequences may be views of the caller's buffers (msg::view): they are read during this
  // call only. Any thread. Throws onav::Error when Cyclone fails to write; a client that is
  // gone by now is not an error (the reply is dropped).
  void reply(const Incoming& request, objectnav_Reply* reply);

  const std::string& id() const;
  uint32_t domain() const;
  size_t clients() const;  // known now
  ServerStats stats() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

struct ClientStats {
  uint64_t calls = 0;
  uint64_t resent = 0;           // requests re-sent (retries on the same seq)
  uint64_t stale_replies = 0;    // replies to an earlier seq (answers to retries), dropped
  uint64_t foreign_replies = 0;  // replies with another client's key, dropped (0 with the
                                 // per-client partitions)
  uint64_t impostor_replies = 0; // replies from another writer than the one that answered the
                                 // last hello, dropped
};

class RpcClient {
 public:
  // Joins `domain` with a fresh key "<host>-<pid>-<random>" (with security:
  // "<identity name>.<pid>-<random>"). Throws onav::Error naming the DDS call that failed.
  explicit RpcClient(uint32_t domain, Options options = {});
  ~RpcClient();
  RpcClient(const RpcClient&) = delete;
  RpcClient& operator=(const RpcClient&) = delete;

  // Sends `request` (its client, seq and protocol_version are set here: seq is the previous
  // call's + 1) and waits up to `timeout_s` for its reply into *reply, re-sending it every
  // retry_interval_s with the same seq. Replies to other seqs are dropped. Throws onav::Error
  // "no server answered on domain N within T s (...)" when none came; the seq is then used up
  // (the next call takes the next one).
  void call(objectnav_Request* request, msg::OwnedReply* reply, double timeout_s);

  // Waits up to `timeout_s` until a server's request reader has matched; returns whether.
  bool wait_for_server(double timeout_s);

  const std::string& key() const;
  uint32_t domain() const;
  uint64_t last_seq() const;
  ClientStats stats() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The partition of a client's replies: "onav.<service>.<key>".
std::string reply_partition(const std::string& service, const std::string& client_key);
// The partition of a client's requests: "onav.<service>.request.<key>".
std::string request_partition(const std::string& service, const std::string& client_key);
// The identity name a secure client's key begins with ("alice" of "alice.123-9f0e1d2c"): with
// DDS Security, the authenticated identity of the writer the server took the key from.
std::string key_identity(const std::string& client_key);

}  // namespace onav::rpc
