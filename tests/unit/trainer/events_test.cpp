// trainer/events.cpp: the TFRecord framing (lengths and masked CRC-32C) and the Event / Summary
// protos TensorBoard reads, checked record by record from the bytes of a written file.
#include "trainer/events.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "common/check.h"
#include "trainer/events.pb.h"

namespace onav::trainer {
namespace {

namespace fs = std::filesystem;

uint64_t le(const std::string& b, size_t at, int bytes) {
  uint64_t v = 0;
  for (int i = 0; i < bytes; ++i) v |= static_cast<uint64_t>(static_cast<unsigned char>(b[at + i])) << (8 * i);
  return v;
}

std::string bytes_of(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(EventsTest, Crc32cIsCastagnoli) {
  // the standard check value, and the empty string
  EXPECT_EQ(crc32c("123456789", 9), 0xE3069283u);
  EXPECT_EQ(crc32c("", 0), 0u);
  // 32 zero bytes (RFC 3720, B.4)
  const std::string zeros(32, '\0');
  EXPECT_EQ(crc32c(zeros.data(), zeros.size()), 0x8A9136AAu);
  const uint32_t c = 0xE3069283u;
  EXPECT_EQ(masked_crc32c("123456789", 9), ((c >> 15) | (c << 17)) + 0xA282EAD8u);
}

TEST(EventsTest, RecordsReadBackWithTheirCrcsAndProtos) {
  const fs::path dir = fs::temp_directory_path() / ("onav-events-test-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::path path;
  {
    EventWriter w(dir);
    path = w.path();
    w.scalar("loss/loss_value", 512, 0.25, 1700000000.5);
    w.scalar("train/frames_per_s", 512, 61.5, 1700000000.5);
    w.scalar("eval/eval_spl", 1024, 0.125, 1700000001.0);
  }
  EXPECT_NE(path.filename().string().find("events.out.tfevents."), std::string::npos) << path;

  // the framing, by hand: u64 length, masked CRC of the length, data, masked CRC of the data
  const std::string b = bytes_of(path);
  std::vector<events::Event> records;
  size_t at = 0;
  while (at < b.size()) {
    ASSERT_GE(b.size() - at, 12u);
    const uint64_t length = le(b, at, 8);
    EXPECT_EQ(le(b, at + 8, 4), masked_crc32c(b.data() + at, 8)) << "length CRC of record " << records.size();
    ASSERT_GE(b.size() - at - 12, length + 4);
    EXPECT_EQ(le(b, at + 12 + length, 4), masked_crc32c(b.data() + at + 12, length)) << "data CRC of record " << records.size();
    events::Event e;
    ASSERT_TRUE(e.ParseFromArray(b.data() + at + 12, static_cast<int>(length)));
    records.push_back(e);
    at += 12 + length + 4;
  }
  EXPECT_EQ(at, b.size());
  ASSERT_EQ(records.size(), 4u);
  EXPECT_EQ(records[0].file_version(), "brain.Event:2");
  EXPECT_FALSE(records[0].has_summary());
  EXPECT_EQ(records[1].step(), 512);
  EXPECT_EQ(records[1].wall_time(), 1700000000.5);
  ASSERT_EQ(records[1].summary().value_size(), 1);
  EXPECT_EQ(records[1].summary().value(0).tag(), "loss/loss_value");
  EXPECT_EQ(records[1].summary().value(0).simple_value(), 0.25f);
  EXPECT_EQ(records[3].step(), 1024);
  EXPECT_EQ(records[3].summary().value(0).tag(), "eval/eval_spl");

  // the library's reader agrees
  const std::vector<EventRecord> read = read_events(path);
  ASSERT_EQ(read.size(), 4u);
  EXPECT_EQ(read[0].file_version, "brain.Event:2");
  ASSERT_EQ(read[2].values.size(), 1u);
  EXPECT_EQ(read[2].values[0].first, "train/frames_per_s");
  EXPECT_EQ(read[2].values[0].second, 61.5f);

  // a flipped byte in a record's data is named by its record and offset
  std::string bad = b;
  const size_t second = 12 + le(b, 0, 8) + 4;
  bad[second + 12 + 3] ^= 0x40;
  const fs::path corrupt = dir / "corrupt.tfevents";
  std::ofstream(corrupt, std::ios::binary) << bad;
  try {
    read_events(corrupt);
    ADD_FAILURE() << "a corrupt record was read";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("record 1 at byte " + std::to_string(second) + ": bad data CRC"),
              std::string::npos)
        << e.what();
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace onav::trainer
