// TensorBoard event files (what `tensorboard --logdir RUN_DIR` opens): TFRecord framing, each
// record `uint64 length | uint32 masked_crc32c(length) | data | uint32 masked_crc32c(data)`
// (little-endian), the data a protobuf Event (trainer/events.proto: TensorFlow's field
// numbers); the first record carries the file version, every other one scalar.
// CRC-32C is ISA-L's (Debian's libisal-dev); protobuf is Debian's. No protobuf type here.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

namespace onav::trainer {

// CRC-32C (Castagnoli, reflected, initial and final xor 0xFFFFFFFF; "123456789" -> 0xE3069283)
// and TFRecord's mask of it: ((crc >> 15) | (crc << 17)) + 0xA282EAD8.
uint32_t crc32c(const void* data, size_t size);
uint32_t masked_crc32c(const void* data, size_t size);

class EventWriter {
 public:
  // Creates DIR/events.out.tfevents.<unix seconds>.<host>.<pid> (the name TensorBoard looks
  // for) and writes its file-version record. Throws onav::Error when it cannot.
  explicit EventWriter(const std::filesystem::path& dir);
  ~EventWriter();
  EventWriter(const EventWriter&) = delete;
  EventWriter& operator=(const EventWriter&) = delete;

  // One Event record holding one scalar, at `step` (frames) and `wall_time` (Unix seconds).
  void scalar(const std::string& tag, int64_t step, double value, double wall_time);
  // Writes what is buffered to the file. Throws onav::Error when it cannot.
  void flush();
  const std::filesystem::path& path() const { return path_; }

 private:
  void record(const std::string& data);
  std::filesystem::path path_;
  std::FILE* file_ = nullptr;
};

// One Event read back.
struct EventRecord {
  double wall_time = 0;
  int64_t step = 0;
  std::string file_version;                          // "" unless the file-version record
  std::vector<std::pair<std::string, float>> values;  // (tag, simple_value) of its summary
};

// Reads an event file record by record, checking both CRCs of each and parsing its Event.
// Throws onav::Error naming the file, the record and its offset on a bad length, CRC or proto.
std::vector<EventRecord> read_events(const std::filesystem::path& path);

// Unix seconds now (the wall_time of records).
double unix_seconds();

}  // namespace onav::trainer
