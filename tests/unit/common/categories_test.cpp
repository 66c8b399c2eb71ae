#include "common/categories.h"

#include <gtest/gtest.h>

namespace onav {
namespace {

TEST(Categories, GoalTableMatchesTheChallenge) {
  // spec/CHALLENGE.md, "The 21 goal categories"
  const std::pair<const char*, int> table[] = {
      {"chair", 3},   {"table", 5},    {"picture", 6},          {"cabinet", 7},
      {"cushion", 8}, {"sofa", 10},    {"bed", 11},             {"chest_of_drawers", 13},
      {"plant", 14},  {"sink", 15},    {"toilet", 18},          {"stool", 19},
      {"towel", 20},  {"tv_monitor", 22}, {"shower", 23},       {"bathtub", 25},
      {"counter", 26}, {"fireplace", 27}, {"gym_equipment", 33}, {"seating", 34},
      {"clothes", 38}};
  for (int t = 0; t < kNumGoalCategories; ++t) {
    EXPECT_EQ(goal_category_name(t), table[t].first);
    EXPECT_EQ(goal_category_mpcat40(t), table[t].second);
    EXPECT_EQ(mpcat40_name(table[t].second), table[t].first);
    EXPECT_EQ(goal_category_of_mpcat40(table[t].second), t);
    EXPECT_EQ(goal_category_from_name(table[t].first), t);
  }
}

TEST(Categories, NonGoalsAndOutOfRange) {
  EXPECT_EQ(goal_category_of_mpcat40(mpcat40::kWall), -1);
  EXPECT_EQ(goal_category_from_name("wall"), std::nullopt);
  EXPECT_EQ(mpcat40_from_name("wall"), 1);
  EXPECT_EQ(mpcat40_from_name("no such thing"), std::nullopt);
  EXPECT_EQ(mpcat40_name(-1), "");
  EXPECT_EQ(mpcat40_name(42), "");
  EXPECT_EQ(mpcat40_name(41), "unlabeled");
  EXPECT_EQ(goal_category_name(21), "");
  EXPECT_EQ(goal_category_mpcat40(-1), -1);
}

}  // namespace
}  // namespace onav
