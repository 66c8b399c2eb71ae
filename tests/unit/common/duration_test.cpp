#include "common/duration.h"

#include <gtest/gtest.h>

namespace onav {
namespace {

TEST(Duration, SecondsBetweenIsSigned) {
  using Clock = std::chrono::steady_clock;
  const Clock::time_point a = Clock::now();
  const Clock::time_point b = a + std::chrono::milliseconds(1500);
  EXPECT_DOUBLE_EQ(seconds_between(a, b), 1.5);
  EXPECT_DOUBLE_EQ(seconds_between(b, a), -1.5);
}

TEST(Duration, FormatDurationUsesTheTwoLargestUnits) {
  EXPECT_EQ(format_duration(0), "0s");
  EXPECT_EQ(format_duration(-5), "0s");
  EXPECT_EQ(format_duration(42.4), "42s");
  EXPECT_EQ(format_duration(59.6), "1m00s");
  EXPECT_EQ(format_duration(190), "3m10s");
  EXPECT_EQ(format_duration(7500), "2h05m");
  EXPECT_EQ(format_duration(97200 + 59), "1d03h");
}

}  // namespace
}  // namespace onav
