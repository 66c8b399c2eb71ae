// Small RAII wrappers over Cyclone DDS's C API (0.10): entities are owned handles, QoS is a
// plain struct, and every failing call throws onav::Error naming the call and Cyclone's reason
// ("dds_create_participant (domain 3): Error"). No Cyclone header is included here; handles are
// the int32_t that dds_entity_t is, and topic types are the generated descriptors
// (`objectnav_Request_desc`, ...).
//
// Configuration: Cyclone reads CYCLONEDDS_URI when a domain is first used in a process.
// ensure_config() points it at onav's default (loopback, docker/dds/cyclonedds.xml) when it is
// unset; every Participant calls it, so onav programs work on one host out of the box.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "idl/security.h"

struct dds_topic_descriptor;  // the generated types' descriptor (dds_topic_descriptor_t)

namespace onav::dds {

// ---- configuration

// The default configuration file: share/onav/cyclonedds.xml beside the executable's prefix
// (bin/../share/onav), then the install prefix's, then the source tree's; empty when none of
// them exists.
std::string default_config_path();

// Sets CYCLONEDDS_URI to file://default_config_path() when it is unset or empty (and a default
// exists); returns the value in force afterwards (empty: Cyclone's built-in defaults). The
// first call decides; later calls return the same value. Thread-safe.
std::string ensure_config();

// The kernel's cap on socket receive buffers (net.core.rmem_max, bytes); 0 when unreadable.
size_t socket_receive_buffer_max();

// Empty when this host's sockets can buffer a burst of `sample_bytes` twice over (Linux grants
// 2 x min(request, rmem_max); the shipped configuration requests 4 MiB); else a warning that
// names net.core.rmem_max, what it allows, and the fix. For a server or client to log at start.
std::string receive_buffer_warning(size_t sample_bytes);

// Throws onav::Error "`call`: <Cyclone's text for rc>" when rc < 0; returns rc otherwise. The
// literal form builds no string unless it throws (the step loop calls it on every wait and take).
int32_t check(int32_t rc, const char* call);
int32_t check(int32_t rc, const std::string& call);

// Cyclone's own log messages (a handshake DDS Security refused: "certificate revoked; subject:
// /CN=dave", a permission refused, a socket it could not open) go to `sink` instead of stderr,
// each distinct message at most once per `interval_s`: the first at once, repeats counted and
// passed on with the next one after the interval ("... (12 times in the last 10 s)"), since a
// refused peer retries its handshake every second. `error`: Cyclone's error or fatal category.
// Process-wide; `sink` is called from Cyclone's threads. An empty sink restores the default.
using CycloneLogSink = std::function<void(bool error, const std::string& message)>;
void route_cyclone_log(CycloneLogSink sink, double interval_s = 10);

// ---- QoS

struct Qos {
  enum class History { kKeepLast, kKeepAll };
  enum class Durability { kVolatile, kTransientLocal };
  bool reliable = true;
  History history = History::kKeepLast;
  int depth = 1;                          // kKeepLast only
  Durability durability = Durability::kVolatile;
  double liveliness_lease_s = 0;          // writers: AUTOMATIC liveliness with this lease;
                                          // 0: infinite (never lost by liveliness)
  double max_blocking_s = 0.1;            // reliable writers: how long write() may wait for
                                          // room in a full KEEP_ALL history
  bool autodispose = true;                // writers: dispose instances when unregistered
  std::vector<std::string> partitions;    // publishers and subscribers; empty: the default
};

// ---- entities

// An owned entity handle; deleting it deletes its children. Move-only.
class Entity {
 public:
  Entity() = default;
  explicit Entity(int32_t handle) : handle_(handle) {}
  ~Entity() { reset(); }
  Entity(Entity&& other) noexcept : handle_(other.handle_) { other.handle_ = 0; }
  Entity& operator=(Entity&& other) noexcept;
  Entity(const Entity&) = delete;
  Entity& operator=(const Entity&) = delete;

  int32_t handle() const { return handle_; }
  explicit operator bool() const { return handle_ > 0; }
  // Deletes the entity now (and its children); a no-op when empty.
  void reset();

 private:
  int32_t handle_ = 0;
};

// A domain with an explicit configuration (XML or file:// URIs, as CYCLONEDDS_URI takes),
// for programs that run several configurations side by side (the benchmark). Participants on
// `id` created while it lives use it. Throws when the domain already exists in this process.
class Domain : public Entity {
 public:
  Domain(uint32_t id, const std::string& config);
};

class Participant : public Entity {
 public:
  // Calls ensure_config() first. With `security` (idl/security.h), the participant
  // authenticates as that identity and its endpoints are subject to its permissions (a
  // reader or writer outside them fails to be created, naming the call).
  explicit Participant(uint32_t domain, const Security* security = nullptr);
  uint32_t domain() const { return domain_; }

 private:
  uint32_t domain_;
};

class Topic : public Entity {
 public:
  Topic(const Participant& participant, const std::string& name,
        const struct dds_topic_descriptor& type);
};

// Publishers and subscribers carry the partitions of `qos` (the rest is ignored).
class Publisher : public Entity {
 public:
  Publisher(const Participant& participant, const Qos& qos);
};
class Subscriber : public Entity {
 public:
  Subscriber(const Participant& participant, const Qos& qos);
};

// Counts of matched endpoints, as a DDS matched status (reading it through Writer/Reader
// resets the status's "changed" flag and so its condition).
struct MatchStatus {
  uint32_t current = 0;        // matched now
  int32_t current_change = 0;  // since the last read
  uint32_t total = 0;          // ever matched
};

class Writer : public Entity {
 public:
  // `parent`: a Participant or a Publisher. Enables the publication-matched status.
  Writer(const Entity& parent, const Topic& topic, const Qos& qos);
  // Writes one sample (the generated C struct). Sequences are read during the call only.
  void write(const void* sample) const;
  // Disposes the instance of `key_sample`'s key (readers see it NOT_ALIVE_DISPOSED).
  void dispose(const void* key_sample) const;
  // Resets the status flag (and so an attached WaitSet's trigger).
  MatchStatus take_match_status() const;
  // Number of matched readers now, leaving the status alone.
  uint32_t matched() const;
};

enum class InstanceState { kAlive, kDisposed, kNoWriters };

struct SampleInfo {
  bool valid = false;             // false: no data, only an instance state change
  InstanceState instance_state = InstanceState::kAlive;
  uint64_t instance_handle = 0;   // the key's instance in this reader
  uint64_t publication_handle = 0;  // the writer that wrote it
  int64_t source_time_ns = 0;     // the writer's clock
};

class Reader : public Entity {
 public:
  // `parent`: a Participant or a Subscriber. Enables the subscription-matched status.
  Reader(const Entity& parent, const Topic& topic, const Qos& qos);
  // Takes the oldest sample into *sample (a generated C struct: zero-initialised or from an
  // earlier take; its sequences are reused and grown with Cyclone's allocator, so free it
  // with dds_sample_free or an owning wrapper). Returns false when there is none.
  bool take(void* sample, SampleInfo* info) const;
  // Number of matched writers now, leaving the status alone.
  uint32_t matched() const;
  // The partitions of the matched writer `publication_handle` (a SampleInfo's) as it declared
  // them (with DDS Security: as its permissions allowed); false when no such writer matches.
  bool matched_writer_partitions(uint64_t publication_handle, std::vector<std::string>* partitions) const;
};

// Triggers while its reader holds any sample (of any state).
class ReadCondition : public Entity {
 public:
  explicit ReadCondition(const Reader& reader);
};

class WaitSet : public Entity {
 public:
  explicit WaitSet(const Participant& participant);
  // Attaches a condition, or an entity (its status condition: what its status mask enables).
  void attach(const Entity& entity, intptr_t token);
  void detach(const Entity& entity);
  // Waits up to `seconds` (negative: none) for an attached condition to trigger; fills
  // *triggered with their tokens (cleared first). Returns false on timeout.
  bool wait(double seconds, std::vector<intptr_t>* triggered) const;
};

}  // namespace onav::dds
