#include "idl/messages.h"

#include <cstring>
#include <limits>

#include <dds/dds.h>

#include "common/check.h"

namespace onav::msg {
namespace {

template <class Seq, class T>
void point(Seq* seq, std::span<const T> data, const char* what) {
  if (data.size() > std::numeric_limits<uint32_t>::max()) {
    throw Error(std::string(what) + ": " + std::to_string(data.size()) +
                " elements do not fit a DDS sequence (at most 2^32 - 1)");
  }
  seq->_maximum = static_cast<uint32_t>(data.size());
  seq->_length = static_cast<uint32_t>(data.size());
  // Cyclone only reads a view's buffer when it serialises the sample (_release = false: never
  // freed or written)
  seq->_buffer = const_cast<T*>(data.data());
  seq->_release = false;
}

}  // namespace

void view(dds_sequence_octet* seq, std::span<const uint8_t> data) { point(seq, data, "octet sequence"); }
void view(dds_sequence_float* seq, std::span<const float> data) { point(seq, data, "float sequence"); }
void view(dds_sequence_long* seq, std::span<const int32_t> data) { point(seq, data, "long sequence"); }

std::string call_name(int32_t call) {
  switch (call) {
    case objectnav_CALL_HELLO: return "hello";
    case objectnav_CALL_NUM_EPISODES: return "num_episodes";
    case objectnav_CALL_RESET: return "reset";
    case objectnav_CALL_EPISODE_OVER: return "episode_over";
    case objectnav_CALL_ACT_ON_ENVIRONMENT: return "act_on_environment";
    case objectnav_CALL_GET_METRICS: return "get_metrics";
    case objectnav_CALL_GOODBYE: return "goodbye";
    default: return "call " + std::to_string(call);
  }
}

std::string status_name(int32_t status) {
  switch (status) {
    case objectnav_STATUS_OK: return "OK";
    case objectnav_STATUS_ERROR: return "ERROR";
    case objectnav_STATUS_BAD_REQUEST: return "BAD_REQUEST";
    case objectnav_STATUS_UNKNOWN_SESSION: return "UNKNOWN_SESSION";
    case objectnav_STATUS_VERSION_MISMATCH: return "VERSION_MISMATCH";
    case objectnav_STATUS_SERVER_FULL: return "SERVER_FULL";
    case objectnav_STATUS_NO_MORE_EPISODES: return "NO_MORE_EPISODES";
    default: return "status " + std::to_string(status);
  }
}

OwnedReply::OwnedReply() { std::memset(&msg_, 0, sizeof msg_); }

OwnedReply::~OwnedReply() { dds_sample_free(&msg_, &objectnav_Reply_desc, DDS_FREE_CONTENTS); }

OwnedReply::OwnedReply(OwnedReply&& other) noexcept : msg_(other.msg_) {
  std::memset(&other.msg_, 0, sizeof other.msg_);
}

OwnedReply& OwnedReply::operator=(OwnedReply&& other) noexcept {
  if (this != &other) {
    dds_sample_free(&msg_, &objectnav_Reply_desc, DDS_FREE_CONTENTS);
    msg_ = other.msg_;
    std::memset(&other.msg_, 0, sizeof other.msg_);
  }
  return *this;
}

objectnav_Request make_request(int32_t call) {
  objectnav_Request r;
  std::memset(&r, 0, sizeof r);
  r.call = call;
  return r;
}

objectnav_Reply make_reply(int32_t status) {
  objectnav_Reply r;
  std::memset(&r, 0, sizeof r);
  r.status = status;
  return r;
}

}  // namespace onav::msg
