#include "idl/dds.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <mutex>
#include <sstream>

#include <dds/dds.h>

#include "common/check.h"

#ifndef ONAV_DDS_CONFIG_INSTALLED
#define ONAV_DDS_CONFIG_INSTALLED ""
#endif
#ifndef ONAV_DDS_CONFIG_SOURCE
#define ONAV_DDS_CONFIG_SOURCE ""
#endif

namespace onav::dds {
namespace {

dds_duration_t to_duration(double seconds) {
  if (!(seconds > 0) || std::isinf(seconds) || seconds > 9e9) return DDS_INFINITY;
  return static_cast<dds_duration_t>(seconds * 1e9);
}

// the QoS of `spec`, owned
struct QosPtr {
  dds_qos_t* q = dds_create_qos();
  ~QosPtr() { dds_delete_qos(q); }
};

void fill(const Qos& spec, bool writer, QosPtr* qos) {
  dds_qset_reliability(qos->q, spec.reliable ? DDS_RELIABILITY_RELIABLE : DDS_RELIABILITY_BEST_EFFORT,
                       to_duration(spec.max_blocking_s));
  dds_qset_history(qos->q,
                   spec.history == Qos::History::kKeepAll ? DDS_HISTORY_KEEP_ALL : DDS_HISTORY_KEEP_LAST,
                   spec.depth);
  dds_qset_durability(qos->q, spec.durability == Qos::Durability::kTransientLocal
                                  ? DDS_DURABILITY_TRANSIENT_LOCAL
                                  : DDS_DURABILITY_VOLATILE);
  if (writer) {
    dds_qset_liveliness(qos->q, DDS_LIVELINESS_AUTOMATIC, to_duration(spec.liveliness_lease_s));
    dds_qset_writer_data_lifecycle(qos->q, spec.autodispose);
  }
}

void fill_partitions(const Qos& spec, QosPtr* qos) {
  if (spec.partitions.empty()) return;
  std::vector<const char*> names;
  for (const std::string& p : spec.partitions) names.push_back(p.c_str());
  dds_qset_partition(qos->q, static_cast<uint32_t>(names.size()), names.data());
}

std::string exe_relative_config() {
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) return "";
  return (exe.parent_path().parent_path() / "share" / "onav" / "cyclonedds.xml").string();
}

int32_t create_participant(uint32_t domain, const Security* security) {
  const std::string config = ensure_config();
  QosPtr qos;
  if (security != nullptr) {
    for (const auto& [name, value] : security_properties(*security)) {
      dds_qset_prop(qos.q, name.c_str(), value.c_str());
    }
  }
  return check(dds_create_participant(domain, qos.q, nullptr),
               "dds_create_participant (domain " + std::to_string(domain) + ", CYCLONEDDS_URI=" +
                   (config.empty() ? "unset" : config) +
                   (security == nullptr ? std::string()
                                        : ", DDS Security as '" + security->name + "' from " + security->dir +
                                              "; Cyclone's log says why") +
                   ")");
}

int32_t create_group(const Entity& participant, const Qos& spec, bool publisher) {
  QosPtr qos;
  fill_partitions(spec, &qos);
  return publisher ? check(dds_create_publisher(participant.handle(), qos.q, nullptr), "dds_create_publisher")
                   : check(dds_create_subscriber(participant.handle(), qos.q, nullptr), "dds_create_subscriber");
}

int32_t create_endpoint(const Entity& parent, const Entity& topic, const Qos& spec, bool writer) {
  QosPtr qos;
  fill(spec, writer, &qos);
  const int32_t handle =
      writer ? check(dds_create_writer(parent.handle(), topic.handle(), qos.q, nullptr), "dds_create_writer")
             : check(dds_create_reader(parent.handle(), topic.handle(), qos.q, nullptr), "dds_create_reader");
  // the matched status feeds WaitSets that watch peers come and go
  const dds_return_t rc =
      dds_set_status_mask(handle, writer ? DDS_PUBLICATION_MATCHED_STATUS : DDS_SUBSCRIPTION_MATCHED_STATUS);
  if (rc < 0) {
    dds_delete(handle);
    check(rc, "dds_set_status_mask");
  }
  return handle;
}

}  // namespace

std::string default_config_path() {
  for (const std::string& path :
       {exe_relative_config(), std::string(ONAV_DDS_CONFIG_INSTALLED), std::string(ONAV_DDS_CONFIG_SOURCE)}) {
    std::error_code ec;
    if (!path.empty() && std::filesystem::is_regular_file(path, ec)) return path;
  }
  return "";
}

std::string ensure_config() {
  static std::once_flag once;
  static std::string in_force;
  std::call_once(once, [] {
    const char* uri = std::getenv("CYCLONEDDS_URI");
    if (uri != nullptr && uri[0] != '\0') {
      in_force = uri;
      return;
    }
    const std::string path = default_config_path();
    if (path.empty()) return;
    in_force = "file://" + path;
    ::setenv("CYCLONEDDS_URI", in_force.c_str(), 1);
  });
  return in_force;
}

namespace {

struct CycloneLog {
  struct Seen {
    std::chrono::steady_clock::time_point passed;  // when it was last passed on
    uint64_t repeats = 0;                          // since then
  };
  std::mutex mutex;
  CycloneLogSink sink;
  double interval_s = 10;
  std::map<std::string, Seen> seen;
};

CycloneLog& cyclone_log() {
  static CycloneLog* log = new CycloneLog;  // outlives Cyclone's threads at exit
  return *log;
}

void on_cyclone_log(void*, const dds_log_data_t* data) {
  if (data == nullptr || data->message == nullptr) return;
  // the message alone (data->hdrsize counts a header that only the default sink adds)
  std::string text(data->message, data->size);
  while (!text.empty() && (text.back() == '\n' || text.back() == ' ' || text.back() == '\r')) text.pop_back();
  if (text.empty()) return;
  CycloneLog& log = cyclone_log();
  std::lock_guard<std::mutex> lock(log.mutex);
  if (!log.sink) return;
  const auto now = std::chrono::steady_clock::now();
  if (log.seen.size() > 1000) log.seen.clear();  // bounded: distinct messages are few
  auto [it, fresh] = log.seen.try_emplace(text);
  CycloneLog::Seen& s = it->second;
  const bool error = (data->priority & (DDS_LC_ERROR | DDS_LC_FATAL)) != 0;
  if (fresh) {
    s.passed = now;
    log.sink(error, text);
    return;
  }
  ++s.repeats;
  const double since = std::chrono::duration<double>(now - s.passed).count();
  if (since < log.interval_s) return;
  std::ostringstream line;
  line.precision(since < 10 ? 2 : 3);
  line << text << " (" << s.repeats << (s.repeats == 1 ? " time" : " times") << " in the last " << since << " s)";
  s.passed = now;
  s.repeats = 0;
  log.sink(error, line.str());
}

}  // namespace

void route_cyclone_log(CycloneLogSink sink, double interval_s) {
  CycloneLog& log = cyclone_log();
  {
    std::lock_guard<std::mutex> lock(log.mutex);
    log.sink = std::move(sink);
    log.interval_s = interval_s;
    log.seen.clear();
  }
  dds_set_log_sink(log.sink ? on_cyclone_log : nullptr, nullptr);
}

size_t socket_receive_buffer_max() {
  std::FILE* f = std::fopen("/proc/sys/net/core/rmem_max", "r");
  if (f == nullptr) return 0;
  unsigned long long v = 0;
  const bool ok = std::fscanf(f, "%llu", &v) == 1;
  std::fclose(f);
  return ok ? static_cast<size_t>(v) : 0;
}

std::string receive_buffer_warning(size_t sample_bytes) {
  const size_t cap = socket_receive_buffer_max();
  if (cap == 0 || cap >= sample_bytes) return "";
  return "net.core.rmem_max is " + std::to_string(cap) + " B: the kernel grants Cyclone a socket receive buffer of " +
         std::to_string(2 * cap) + " B at most, under twice a " + std::to_string(sample_bytes) +
         " B observation; large replies may lose packets and stall ~200 ms. As root on the host (containers "
         "share it): sysctl -w net.core.rmem_max=4194304";
}

int32_t check(int32_t rc, const char* call) {
  if (rc < 0) throw Error(std::string(call) + ": " + dds_strretcode(rc));
  return rc;
}

int32_t check(int32_t rc, const std::string& call) { return check(rc, call.c_str()); }

Entity& Entity::operator=(Entity&& other) noexcept {
  if (this != &other) {
    reset();
    handle_ = other.handle_;
    other.handle_ = 0;
  }
  return *this;
}

void Entity::reset() {
  // deleting fails only for a handle already deleted with its parent: nothing to do then
  if (handle_ > 0) (void)dds_delete(handle_);
  handle_ = 0;
}

Domain::Domain(uint32_t id, const std::string& config)
    : Entity(check(dds_create_domain(id, config.c_str()),
                   "dds_create_domain (domain " + std::to_string(id) + ")")) {}

Participant::Participant(uint32_t domain, const Security* security)
    : Entity(create_participant(domain, security)), domain_(domain) {}

Topic::Topic(const Participant& participant, const std::string& name,
             const struct dds_topic_descriptor& type)
    : Entity(check(dds_create_topic(participant.handle(), &type, name.c_str(), nullptr, nullptr),
                   "dds_create_topic (" + name + ")")) {}

Publisher::Publisher(const Participant& participant, const Qos& spec)
    : Entity(create_group(participant, spec, true)) {}

Subscriber::Subscriber(const Participant& participant, const Qos& spec)
    : Entity(create_group(participant, spec, false)) {}

Writer::Writer(const Entity& parent, const Topic& topic, const Qos& spec)
    : Entity(create_endpoint(parent, topic, spec, true)) {}

void Writer::write(const void* sample) const { check(dds_write(handle(), sample), "dds_write"); }

void Writer::dispose(const void* key_sample) const { check(dds_dispose(handle(), key_sample), "dds_dispose"); }

MatchStatus Writer::take_match_status() const {
  dds_publication_matched_status_t s;
  check(dds_get_publication_matched_status(handle(), &s), "dds_get_publication_matched_status");
  return MatchStatus{s.current_count, s.current_count_change, s.total_count};
}

uint32_t Writer::matched() const {
  return static_cast<uint32_t>(
      check(dds_get_matched_subscriptions(handle(), nullptr, 0), "dds_get_matched_subscriptions"));
}

Reader::Reader(const Entity& parent, const Topic& topic, const Qos& spec)
    : Entity(create_endpoint(parent, topic, spec, false)) {}

bool Reader::take(void* sample, SampleInfo* info) const {
  void* buffers[1] = {sample};
  dds_sample_info_t si;
  const int32_t n = check(dds_take(handle(), buffers, &si, 1, 1), "dds_take");
  if (n == 0) return false;
  info->valid = si.valid_data;
  info->instance_state = si.instance_state == DDS_IST_ALIVE        ? InstanceState::kAlive
                         : si.instance_state == DDS_IST_NOT_ALIVE_DISPOSED ? InstanceState::kDisposed
                                                                           : InstanceState::kNoWriters;
  info->instance_handle = si.instance_handle;
  info->publication_handle = si.publication_handle;
  info->source_time_ns = si.source_timestamp;
  return true;
}

uint32_t Reader::matched() const {
  return static_cast<uint32_t>(
      check(dds_get_matched_publications(handle(), nullptr, 0), "dds_get_matched_publications"));
}

bool Reader::matched_writer_partitions(uint64_t publication_handle, std::vector<std::string>* partitions) const {
  partitions->clear();
  dds_builtintopic_endpoint_t* ep = dds_get_matched_publication_data(handle(), publication_handle);
  if (ep == nullptr) return false;
  uint32_t n = 0;
  char** names = nullptr;
  if (ep->qos != nullptr && dds_qget_partition(ep->qos, &n, &names)) {
    for (uint32_t i = 0; i < n; ++i) {
      partitions->emplace_back(names[i]);
      dds_free(names[i]);
    }
    dds_free(names);
  }
  dds_builtintopic_free_endpoint(ep);
  return true;
}

ReadCondition::ReadCondition(const Reader& reader)
    : Entity(check(dds_create_readcondition(reader.handle(), DDS_ANY_STATE), "dds_create_readcondition")) {}

WaitSet::WaitSet(const Participant& participant)
    : Entity(check(dds_create_waitset(participant.handle()), "dds_create_waitset")) {}

void WaitSet::attach(const Entity& entity, intptr_t token) {
  check(dds_waitset_attach(handle(), entity.handle(), token), "dds_waitset_attach");
}

void WaitSet::detach(const Entity& entity) {
  check(dds_waitset_detach(handle(), entity.handle()), "dds_waitset_detach");
}

bool WaitSet::wait(double seconds, std::vector<intptr_t>* triggered) const {
  triggered->clear();
  dds_attach_t xs[16];
  const dds_duration_t timeout = seconds < 0 ? DDS_INFINITY : static_cast<dds_duration_t>(seconds * 1e9);
  const int32_t n = check(dds_waitset_wait(handle(), xs, 16, timeout), "dds_waitset_wait");
  for (int32_t i = 0; i < n && i < 16; ++i) triggered->push_back(xs[i]);
  return n > 0;
}

}  // namespace onav::dds
