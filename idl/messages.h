// Helpers over the messages that idlc generates from idl/objectnav.idl (objectnav_Request,
// objectnav_Reply: plain C structs; bounded strings are char arrays, payloads are sequences
// {_maximum, _length, _buffer, _release}).
//
// Ownership of sequences: a sequence with _release = true owns its buffer (Cyclone's allocator
// frees it with the sample); a view (_release = false) points at memory the caller owns and is
// never freed or written by Cyclone. Writing a reply whose sequences are views copies nothing
// before Cyclone serialises it.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <string_view>

#include "common/vocabulary.h"
#include "idl/objectnav.h"  // generated

namespace onav::msg {

inline constexpr uint32_t kProtocolVersion = objectnav_PROTOCOL_VERSION;

// Copies `value` into a bounded string field, cut to its bound (always NUL-terminated).
template <size_t N>
void set(char (&field)[N], std::string_view value) {
  const size_t n = value.size() < N - 1 ? value.size() : N - 1;
  value.copy(field, n);
  field[n] = '\0';
}

// The text of a bounded string field: up to its NUL, never past the array (a sample from the
// wire is always terminated, but this does not rely on it).
template <size_t N>
std::string_view get(const char (&field)[N]) {
  size_t n = 0;
  while (n < N && field[n] != '\0') ++n;
  return std::string_view(field, n);
}

// Points a sequence at the caller's data (a view: no copy, never freed by Cyclone). The data
// must outlive every use of the sample (a write reads it during the call only).
// Throws onav::Error when it has more than 2^32 - 1 elements.
void view(dds_sequence_octet* seq, std::span<const uint8_t> data);
void view(dds_sequence_float* seq, std::span<const float> data);
void view(dds_sequence_long* seq, std::span<const int32_t> data);

// The elements of a sequence.
inline std::span<const uint8_t> elements(const dds_sequence_octet& s) { return {s._buffer, s._length}; }
inline std::span<const float> elements(const dds_sequence_float& s) { return {s._buffer, s._length}; }
inline std::span<const int32_t> elements(const dds_sequence_long& s) { return {s._buffer, s._length}; }

// The vocabulary (common/vocabulary.h) to and from the wire, each in one place for both
// directions. to_wire of an observation points the wire's sequences at the observation's
// images (views: no copy; `semantic` only when `with_semantics`); from_wire of one gives views
// of the sample's buffers, valid as long as the sample. from_wire of hello fills the sensors and
// rules, not `session`, `server` or `num_episodes` (they travel outside HelloInfo).
int32_t to_wire(Mode mode);
Mode mode_from_wire(int32_t mode);  // an unknown value reads as challenge
void to_wire(const SessionInfo& session, objectnav_HelloInfo* out);
void from_wire(const objectnav_HelloInfo& hello, SessionInfo* out);
void to_wire(const EpisodeInfo& episode, objectnav_EpisodeInfo* out);
void from_wire(const objectnav_EpisodeInfo& episode, EpisodeInfo* out);
void to_wire(const Observation& observation, bool with_semantics, objectnav_Observation* out);
void from_wire(const objectnav_Observation& observation, Observation* out);
void to_wire(const Metrics& metrics, objectnav_Metrics* out);
void from_wire(const objectnav_Metrics& metrics, Metrics* out);

// "hello", "num_episodes", "reset", "episode_over", "act_on_environment", "get_metrics",
// "goodbye"; "call 17" for anything else.
std::string call_name(int32_t call);
// "OK", "ERROR", "BAD_REQUEST", ...; "status 17" for anything else.
std::string status_name(int32_t status);

// A reply that owns what its sequences hold: what RpcClient::call() fills. Its buffers are
// reused by the next call (grown when a larger observation arrives), so a step loop allocates
// nothing once the first observation has arrived. Move-only.
class OwnedReply {
 public:
  OwnedReply();
  ~OwnedReply();
  OwnedReply(OwnedReply&& other) noexcept;
  OwnedReply& operator=(OwnedReply&& other) noexcept;
  OwnedReply(const OwnedReply&) = delete;
  OwnedReply& operator=(const OwnedReply&) = delete;

  objectnav_Reply& get() { return msg_; }
  const objectnav_Reply& get() const { return msg_; }
  objectnav_Reply* operator->() { return &msg_; }
  const objectnav_Reply* operator->() const { return &msg_; }

 private:
  objectnav_Reply msg_;
};

// A request with every field zero or empty.
objectnav_Request make_request(int32_t call);
// A reply with every field zero or empty (sequences empty, no buffers): fill it, point its
// sequences at your buffers with view(), and pass it to RpcServer::reply().
objectnav_Reply make_reply(int32_t status);

}  // namespace onav::msg
