// Procedural houses, deterministic from a seed (DESIGN.md, "Scenes"): a rectangular footprint
// split into rooms (living room, kitchen, dining room, bedrooms, bathrooms, office, gym,
// hallway), walls with thickness, doorways that connect every room, windows in outer walls,
// floors and ceilings, and at some seeds a second storey reached by a straight stair.
// Furniture of all 21 goal categories and the common non-goal ones is placed with room-type
// priors (toilets in bathrooms, beds in bedrooms, ...), kept out of doorways and the stair's
// landings, so that every room stays reachable. Low-poly: boxes and few-sided cylinders.
#pragma once

#include <cstdint>
#include <string>

#include "server/sim/scene.h"

namespace onav::sim {

struct HouseOptions {
  float two_storey_probability = 0.35f;  // chance of a second storey (needs a long room)
  int min_rooms = 5;                     // per storey, before the footprint limits it
  int max_rooms = 9;
  float min_width = 9.0f, max_width = 15.0f;  // footprint along x, metres
  float min_depth = 7.0f, max_depth = 12.0f;  // footprint along z, metres
};

// The house of a seed: the same seed and options give the same data, bit for bit, on every
// machine (onav's own random draws, no std distributions).
SceneData generate_house(uint64_t seed, const HouseOptions& options = {});

// The scene name of a seed's house: "onav-house-000042".
std::string house_name(uint64_t seed);

}  // namespace onav::sim
