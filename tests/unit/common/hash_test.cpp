#include "common/hash.h"

#include <gtest/gtest.h>

namespace onav {
namespace {

TEST(Hash, Fnv1a64MatchesTheReferenceValues) {
  EXPECT_EQ(fnv1a64(""), kFnv1a64Basis);
  EXPECT_EQ(fnv1a64("a"), 0xaf63dc4c8601ec8cull);
  EXPECT_EQ(fnv1a64("foobar"), 0x85944171f73967e8ull);
}

TEST(Hash, Fnv1a64Continues) {
  EXPECT_EQ(fnv1a64("bar", fnv1a64("foo")), fnv1a64("foobar"));
}

TEST(Hash, Fnv1a64HashesBytesNotCharacters) {
  const std::string high = "\xff\x80";
  EXPECT_EQ(fnv1a64(high), ((kFnv1a64Basis ^ 0xffu) * kFnv1a64Prime ^ 0x80u) * kFnv1a64Prime);
}

TEST(Hash, Hex64IsSixteenLowerCaseDigits) {
  EXPECT_EQ(hex64(0), "0000000000000000");
  EXPECT_EQ(hex64(0xDEADBEEFull), "00000000deadbeef");
  EXPECT_EQ(hex64(~0ull), "ffffffffffffffff");
}

}  // namespace
}  // namespace onav
