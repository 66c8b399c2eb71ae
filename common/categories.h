// The category spaces of ObjectNav: mpcat40 (the 42 Matterport categories that scene
// annotations map to, 0 = void .. 41 = unlabeled) and the 21 goal ("task") categories of the
// challenge, each of which is one mpcat40 category (spec/CHALLENGE.md).
#pragma once

#include <optional>
#include <string_view>

namespace onav {

inline constexpr int kNumMpcat40 = 42;
inline constexpr int kNumGoalCategories = 21;

// mpcat40 ids (the index in mpcat40.tsv). Only the ones code names directly are listed.
namespace mpcat40 {
inline constexpr int kVoid = 0, kWall = 1, kFloor = 2, kChair = 3, kDoor = 4, kTable = 5,
                     kPicture = 6, kCabinet = 7, kCushion = 8, kWindow = 9, kSofa = 10,
                     kBed = 11, kCurtain = 12, kChestOfDrawers = 13, kPlant = 14, kSink = 15,
                     kStairs = 16, kCeiling = 17, kToilet = 18, kStool = 19, kTowel = 20,
                     kMirror = 21, kTvMonitor = 22, kShower = 23, kColumn = 24, kBathtub = 25,
                     kCounter = 26, kFireplace = 27, kLighting = 28, kBeam = 29, kRailing = 30,
                     kShelving = 31, kBlinds = 32, kGymEquipment = 33, kSeating = 34,
                     kBoardPanel = 35, kFurniture = 36, kAppliances = 37, kClothes = 38,
                     kObjects = 39, kMisc = 40, kUnlabeled = 41;
}  // namespace mpcat40

// "chair" for 3; "" when `id` is outside 0..41.
std::string_view mpcat40_name(int id);
// The mpcat40 id of a name ("chest_of_drawers" -> 13); nullopt when unknown.
std::optional<int> mpcat40_from_name(std::string_view name);

// The goal category's name ("chair" for 0); "" when `task_id` is outside 0..20.
std::string_view goal_category_name(int task_id);
// The goal category's mpcat40 id (0 -> 3, 20 -> 38); -1 when outside 0..20.
int goal_category_mpcat40(int task_id);
// The goal category of an mpcat40 id, or -1 when that category is never a goal.
int goal_category_of_mpcat40(int mpcat40_id);
// The goal category of a name ("tv_monitor" -> 13); nullopt when it is not a goal category.
std::optional<int> goal_category_from_name(std::string_view name);

}  // namespace onav
