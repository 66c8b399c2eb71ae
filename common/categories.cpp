#include "common/categories.h"

#include <array>

namespace onav {

namespace {

constexpr std::array<std::string_view, kNumMpcat40> kMpcat40Names = {
    "void",     "wall",          "floor",     "chair",          "door",
    "table",    "picture",       "cabinet",   "cushion",        "window",
    "sofa",     "bed",           "curtain",   "chest_of_drawers", "plant",
    "sink",     "stairs",        "ceiling",   "toilet",         "stool",
    "towel",    "mirror",        "tv_monitor", "shower",        "column",
    "bathtub",  "counter",       "fireplace", "lighting",       "beam",
    "railing",  "shelving",      "blinds",    "gym_equipment",  "seating",
    "board_panel", "furniture",  "appliances", "clothes",       "objects",
    "misc",     "unlabeled"};

// task id -> mpcat40 id (spec/CHALLENGE.md, "The 21 goal categories").
constexpr std::array<int, kNumGoalCategories> kGoalMpcat40 = {
    3, 5, 6, 7, 8, 10, 11, 13, 14, 15, 18, 19, 20, 22, 23, 25, 26, 27, 33, 34, 38};

}  // namespace

std::string_view mpcat40_name(int id) {
  if (id < 0 || id >= kNumMpcat40) return {};
  return kMpcat40Names[static_cast<size_t>(id)];
}

std::optional<int> mpcat40_from_name(std::string_view name) {
  for (int i = 0; i < kNumMpcat40; ++i) {
    if (kMpcat40Names[static_cast<size_t>(i)] == name) return i;
  }
  return std::nullopt;
}

std::string_view goal_category_name(int task_id) {
  return mpcat40_name(goal_category_mpcat40(task_id));
}

int goal_category_mpcat40(int task_id) {
  if (task_id < 0 || task_id >= kNumGoalCategories) return -1;
  return kGoalMpcat40[static_cast<size_t>(task_id)];
}

int goal_category_of_mpcat40(int mpcat40_id) {
  for (int t = 0; t < kNumGoalCategories; ++t) {
    if (kGoalMpcat40[static_cast<size_t>(t)] == mpcat40_id) return t;
  }
  return -1;
}

std::optional<int> goal_category_from_name(std::string_view name) {
  const std::optional<int> m = mpcat40_from_name(name);
  if (!m) return std::nullopt;
  const int t = goal_category_of_mpcat40(*m);
  if (t < 0) return std::nullopt;
  return t;
}

}  // namespace onav
