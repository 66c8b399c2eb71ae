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

int32_t to_wire(Mode mode) {
  switch (mode) {
    case Mode::kGt: return objectnav_MODE_GT;
    case Mode::kTrain: return objectnav_MODE_TRAIN;
    case Mode::kChallenge: break;
  }
  return objectnav_MODE_CHALLENGE;
}

Mode mode_from_wire(int32_t mode) {
  switch (mode) {
    case objectnav_MODE_GT: return Mode::kGt;
    case objectnav_MODE_TRAIN: return Mode::kTrain;
    default: return Mode::kChallenge;
  }
}

void to_wire(const SessionInfo& s, objectnav_HelloInfo* h) {
  h->protocol_version = kProtocolVersion;
  h->mode = to_wire(s.mode);
  h->num_actions = static_cast<uint32_t>(s.num_actions);
  h->width = static_cast<uint32_t>(s.width);
  h->height = static_cast<uint32_t>(s.height);
  h->hfov = s.hfov;
  h->min_depth = s.min_depth;
  h->max_depth = s.max_depth;
  h->gps_size = static_cast<uint32_t>(s.gps_size);
  h->semantics = s.semantics;
  h->max_steps = static_cast<uint32_t>(s.max_steps);
  h->success_distance = s.success_distance;
}

void from_wire(const objectnav_HelloInfo& h, SessionInfo* s) {
  s->protocol_version = h.protocol_version;
  s->mode = mode_from_wire(h.mode);
  s->num_actions = static_cast<int>(h.num_actions);
  s->width = static_cast<int>(h.width);
  s->height = static_cast<int>(h.height);
  s->hfov = h.hfov;
  s->min_depth = h.min_depth;
  s->max_depth = h.max_depth;
  s->gps_size = static_cast<int>(h.gps_size);
  s->semantics = h.semantics;
  s->max_steps = static_cast<int>(h.max_steps);
  s->success_distance = h.success_distance;
}

void to_wire(const EpisodeInfo& e, objectnav_EpisodeInfo* w) {
  set(w->episode_id, e.episode_id);
  set(w->scene_id, e.scene_id);
  set(w->object_category, e.object_category);
  set(w->handle, e.handle);
  w->index = static_cast<uint32_t>(e.index);
}

void from_wire(const objectnav_EpisodeInfo& w, EpisodeInfo* e) {
  e->episode_id.assign(get(w.episode_id));
  e->scene_id.assign(get(w.scene_id));
  e->object_category.assign(get(w.object_category));
  e->handle.assign(get(w.handle));
  e->index = static_cast<int>(w.index);
}

void to_wire(const Observation& o, bool with_semantics, objectnav_Observation* w) {
  w->width = static_cast<uint32_t>(o.width);
  w->height = static_cast<uint32_t>(o.height);
  view(&w->rgb, o.rgb);
  view(&w->depth, o.depth);
  if (with_semantics) view(&w->semantic, o.semantic);
  else view(&w->semantic, std::span<const int32_t>());
  for (int k = 0; k < 3; ++k) w->gps[k] = k < o.gps_size ? o.gps[static_cast<size_t>(k)] : 0.0f;
  w->gps_size = static_cast<uint32_t>(o.gps_size);
  w->compass = o.compass;
  w->objectgoal = o.objectgoal;
  w->step = static_cast<uint32_t>(o.step);
}

void from_wire(const objectnav_Observation& w, Observation* o) {
  o->width = static_cast<int>(w.width);
  o->height = static_cast<int>(w.height);
  o->rgb = elements(w.rgb);
  o->depth = elements(w.depth);
  o->semantic = elements(w.semantic);
  for (size_t k = 0; k < 3; ++k) o->gps[k] = w.gps[k];
  o->gps_size = static_cast<int>(w.gps_size);
  o->compass = w.compass;
  o->objectgoal = w.objectgoal;
  o->step = static_cast<int>(w.step);
}

void to_wire(const Metrics& m, objectnav_Metrics* w) {
  w->distance_to_goal = m.distance_to_goal;
  w->success = m.success;
  w->spl = m.spl;
  w->softspl = m.softspl;
  w->d0 = m.d0;
  w->steps = static_cast<uint32_t>(m.steps);
  w->path_length = m.path_length;
  w->collisions = static_cast<uint32_t>(m.collisions);
  w->coverage_voxels = static_cast<uint32_t>(m.coverage_voxels);
  w->coverage_cells = static_cast<uint32_t>(m.coverage_cells);
  w->called_stop = m.called_stop;
  w->max_sge = m.max_sge;
  w->anomalies = static_cast<uint32_t>(m.anomalies);
  w->body_intersections = static_cast<uint32_t>(m.body_intersections);
}

void from_wire(const objectnav_Metrics& w, Metrics* m) {
  m->distance_to_goal = w.distance_to_goal;
  m->success = w.success;
  m->spl = w.spl;
  m->softspl = w.softspl;
  m->d0 = w.d0;
  m->steps = static_cast<int>(w.steps);
  m->path_length = w.path_length;
  m->collisions = static_cast<int>(w.collisions);
  m->coverage_voxels = static_cast<int>(w.coverage_voxels);
  m->coverage_cells = static_cast<int>(w.coverage_cells);
  m->called_stop = w.called_stop;
  m->max_sge = w.max_sge;
  m->anomalies = static_cast<int>(w.anomalies);
  m->body_intersections = static_cast<int>(w.body_intersections);
}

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
