#include "trainer/events.h"

#include <isa-l/crc.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <climits>
#include <cstring>
#include <fstream>
#include <sstream>

#include "common/check.h"
#include "trainer/events.pb.h"

namespace onav::trainer {

namespace fs = std::filesystem;

namespace {

void put_le(uint64_t v, int bytes, std::string* out) {
  for (int i = 0; i < bytes; ++i) out->push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
}

uint64_t get_le(const unsigned char* p, int bytes) {
  uint64_t v = 0;
  for (int i = 0; i < bytes; ++i) v |= static_cast<uint64_t>(p[i]) << (8 * i);
  return v;
}

std::string host_name() {
  char buf[256] = {};
  if (::gethostname(buf, sizeof buf - 1) != 0 || !buf[0]) return "localhost";
  return buf;
}

}  // namespace

uint32_t crc32c(const void* data, size_t size) {
  // ISA-L's iSCSI CRC is CRC-32C without the final inversion; it takes at most INT_MAX bytes a call
  const unsigned char* p = static_cast<const unsigned char*>(data);
  uint32_t crc = 0xFFFFFFFFu;
  while (size > 0) {
    const int n = static_cast<int>(std::min<size_t>(size, INT_MAX));
    crc = crc32_iscsi(const_cast<unsigned char*>(p), n, crc);
    p += n;
    size -= static_cast<size_t>(n);
  }
  return ~crc;
}

uint32_t masked_crc32c(const void* data, size_t size) {
  const uint32_t crc = crc32c(data, size);
  return ((crc >> 15) | (crc << 17)) + 0xA282EAD8u;
}

double unix_seconds() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

EventWriter::EventWriter(const fs::path& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  const double now = unix_seconds();
  path_ = dir / ("events.out.tfevents." + std::to_string(static_cast<int64_t>(now)) + "." + host_name() + "." +
                 std::to_string(::getpid()));
  file_ = std::fopen(path_.c_str(), "wb");
  if (!file_) throw Error(path_.string() + ": cannot write (" + std::strerror(errno) + ")");
  events::Event e;
  e.set_wall_time(now);
  e.set_step(0);
  e.set_file_version("brain.Event:2");
  record(e.SerializeAsString());
  flush();
}

EventWriter::~EventWriter() {
  if (file_) std::fclose(file_);
}

void EventWriter::scalar(const std::string& tag, int64_t step, double value, double wall_time) {
  events::Event e;
  e.set_wall_time(wall_time);
  e.set_step(step);
  events::SummaryValue* v = e.mutable_summary()->add_value();
  v->set_tag(tag);
  v->set_simple_value(static_cast<float>(value));
  record(e.SerializeAsString());
}

void EventWriter::record(const std::string& data) {
  // length, its masked CRC, the data, its masked CRC
  std::string frame;
  frame.reserve(data.size() + 16);
  put_le(data.size(), 8, &frame);
  put_le(masked_crc32c(frame.data(), 8), 4, &frame);
  frame += data;
  put_le(masked_crc32c(data.data(), data.size()), 4, &frame);
  if (std::fwrite(frame.data(), 1, frame.size(), file_) != frame.size())
    throw Error(path_.string() + ": cannot write (" + std::strerror(errno) + ")");
}

void EventWriter::flush() {
  if (std::fflush(file_) != 0) throw Error(path_.string() + ": cannot write (" + std::strerror(errno) + ")");
}

std::vector<EventRecord> read_events(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path.string() + ": cannot read");
  std::ostringstream s;
  s << in.rdbuf();
  const std::string bytes = s.str();
  const unsigned char* b = reinterpret_cast<const unsigned char*>(bytes.data());

  std::vector<EventRecord> out;
  size_t at = 0;
  while (at < bytes.size()) {
    const std::string where = path.string() + ": record " + std::to_string(out.size()) + " at byte " + std::to_string(at);
    if (bytes.size() - at < 12) throw Error(where + ": truncated header");
    const uint64_t length = get_le(b + at, 8);
    if (static_cast<uint32_t>(get_le(b + at + 8, 4)) != masked_crc32c(b + at, 8)) throw Error(where + ": bad length CRC");
    if (bytes.size() - at - 12 < length + 4) throw Error(where + ": truncated data (" + std::to_string(length) + " bytes)");
    const unsigned char* data = b + at + 12;
    if (static_cast<uint32_t>(get_le(data + length, 4)) != masked_crc32c(data, length)) throw Error(where + ": bad data CRC");
    events::Event e;
    if (!e.ParseFromArray(data, static_cast<int>(length))) throw Error(where + ": not an Event");
    EventRecord r;
    r.wall_time = e.wall_time();
    r.step = e.step();
    if (e.has_file_version()) r.file_version = e.file_version();
    if (e.has_summary())
      for (const events::SummaryValue& v : e.summary().value()) r.values.emplace_back(v.tag(), v.simple_value());
    out.push_back(std::move(r));
    at += 12 + length + 4;
  }
  return out;
}

}  // namespace onav::trainer
