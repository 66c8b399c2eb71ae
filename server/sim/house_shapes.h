// The furniture catalogue of procedural houses (internal to the generator): each maker builds
// one group of objects in the group's local frame (x right, y up from the floor, +z the front
// that faces the room; the footprint centred on the origin) with sizes and colours drawn from
// the generator's random stream.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "server/sim/scene.h"

namespace onav::sim::house {

// The generator's random stream: common/random.h's splitmix64 and uniform01 (the same draws on
// every platform, unlike the std distributions), with the draws the makers need.
class Rng {
 public:
  explicit Rng(uint64_t seed) : state_(seed) {}
  uint64_t next();
  double unit();                                   // [0, 1)
  float uniform(float lo, float hi);               // [lo, hi)
  int integer(int lo, int hi);                     // [lo, hi], inclusive
  bool chance(double p);
  // A colour near `base`: each channel scaled by a common factor in [1 - amount, 1 + amount]
  // plus a per-channel jitter of a third of that.
  Color3 vary(const Color3& base, float amount = 0.12f);

 private:
  uint64_t state_;
};

// One object of a group, in the group's local frame.
struct Item {
  int mpcat40 = 0;
  std::string raw_category;   // "armchair", "dining_table", ...
  Mesh mesh;                  // local frame, metres
};

// Objects placed as one unit (a sofa with its cushions, a dining table with its chairs).
struct Group {
  std::vector<Item> items;
  float half_x = 0, half_z = 0;  // footprint on the floor, local frame (0 for wall-mounted)
  float height = 0;              // tallest point, metres
  bool against_wall = true;      // the back (-z side) goes against a wall
  bool wall_mounted = false;     // hangs on a wall at `mount_height` (pictures, towels)
  float mount_height = 0;        // metres above the floor of the group's bottom
};

// The makers. Each one draws its own sizes and colours from `rng`.
enum class Kind {
  kBed, kChestOfDrawers, kWardrobe, kNightstand, kClothesPile,
  kSofa, kArmchair, kCoffeeTable, kTvCabinet, kFireplace, kBookshelf, kBench,
  kDiningSet, kKitchenCounter, kFridge, kKitchenIsland,
  kToilet, kVanity, kBathtub, kShower, kTowelRack,
  kDesk, kTreadmill, kWeightBench, kDumbbellRack, kExerciseBike,
  kPlant, kFloorLamp, kPicture, kClothesRack, kWashingMachine,
};

Group make(Kind kind, Rng* rng);

// A printable name of a kind (for logs and tests).
const char* kind_name(Kind kind);

}  // namespace onav::sim::house
