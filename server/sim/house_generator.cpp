#include "server/sim/house_generator.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <optional>

#include "common/check.h"
#include "common/categories.h"
#include "server/sim/house_shapes.h"
#include "server/sim/shading.h"
#include "server/sim/shapes.h"

namespace onav::sim {

namespace {

using house::Group;
using house::Kind;
using house::Rng;
namespace m = onav::mpcat40;

// Every length is in metres, every chance a probability per draw.

// the seed's stream: house k draws from splitmix64 at k * kSeedStride + kSeedOffset; a plan
// drawn again (Unconnected) xors the seed with attempt * kRedrawStride
constexpr uint64_t kSeedStride = 0x9E3779B97F4A7C15ull;
constexpr uint64_t kSeedOffset = 0x5851F42D4C957F2Dull;
constexpr uint64_t kRedrawStride = 0xD1B54A32D192ED03ull;
constexpr uint64_t kMaxRedraws = 64;

// the shell
constexpr float kWallThickness = 0.12f;
constexpr float kCeilingHeight = 2.6f;   // floor to ceiling
constexpr float kStoreyHeight = 2.8f;    // floor to the next floor (a 0.2 m slab)
constexpr float kDoorWidth = 0.95f;
constexpr float kDoorHeight = 2.1f;
constexpr float kWindowSill = 0.9f;
constexpr float kWindowTop = 2.05f;
constexpr float kFrameWidth = 0.05f;     // door and window frame bars
constexpr float kFrameProud = 0.015f;    // how far a frame stands out of its wall's faces

// the stair
constexpr int kStairSteps = 16;          // rise 0.175 m: under the navmesh's 0.2 m climb
constexpr float kStairTread = 0.28f;
constexpr float kStairWidth = 1.1f;
constexpr float kStairRun = kStairSteps * kStairTread;
constexpr float kLanding = 1.2f;         // kept free at the foot and the head of the stair
constexpr float kStairEndClearance = 0.1f;  // between a landing and the hall's end wall
constexpr float kStairPortal = 0.6f;     // the stair's portal: this far beyond its end
constexpr float kStairwellLip = 0.02f;   // thickness of the stairwell's sides
constexpr float kRailingHeight = 1.0f;
constexpr float kRailingThickness = 0.05f;
constexpr float kRailingKeepout = 0.3f;  // kept free along the railing upstairs
// a second storey needs a footprint this much wider than the stair and its two landings
constexpr float kTwoStoreyMargin = 0.6f;
constexpr float kHallMinDepth = 2.3f, kHallMaxDepth = 2.8f;  // the stair hall along the front

// the floor plan
constexpr float kMinRoomSide = 2.6f;
constexpr float kAreaPerRoom = 13.0f;    // m^2 of footprint per room (before the room limits)
constexpr float kSplitLo = 0.35f, kSplitHi = 0.65f;  // where a cut may fall along a side
constexpr float kPlanSteps = 10.0f;      // footprint, hall and cuts round to 1 / kPlanSteps m
constexpr float kHallwayAspect = 2.6f;   // a room this many times longer than wide is a hallway

// doors
constexpr float kDoorEdgeMargin = 0.35f;  // from a door to either end of the wall it is in
constexpr float kDoorSwingSide = 0.15f;   // a door's swing: its width and this either side,
constexpr float kDoorSwingDepth = 0.8f;   // this deep on both sides of its wall
constexpr int kDoorAttempts = 24;         // positions tried along one shared wall
constexpr float kDoorPortalDepth = 0.45f; // a door's portal: this far inside each room
constexpr float kDoorSpanMargin = 0.1f;   // wall kept free of hanging objects around a door
constexpr double kLoopDoorChance = 0.25;  // a second door between rooms already joined
constexpr float kAdjacencyTolerance = 1e-3f;  // walls this close are one wall

// windows
constexpr float kMinWindowSide = 2.2f;    // a room's side this long or longer may have one
constexpr double kWindowChance = 0.8;
constexpr double kHallwayWindowChance = 0.4;
constexpr float kMinWindowWidth = 0.8f, kMaxWindowWidth = 1.8f;
constexpr float kWindowCornerMargin = 0.6f;  // between a window and its room's corners
constexpr float kWindowStairReach = 0.3f;    // a window's span either side of its wall ...
constexpr float kWindowStairMargin = 0.2f;   // ... stays this far from the stair
constexpr float kWindowSpanMargin = 0.05f;   // wall kept free of hanging objects around it
constexpr double kCurtainChance = 0.6;       // in living rooms and bedrooms
constexpr float kCurtainWidth = 0.25f, kCurtainDepth = 0.06f, kCurtainGap = 0.02f;
constexpr float kCurtainBottom = 0.3f, kCurtainTop = 2.3f;
constexpr float kCurtainReach = 0.3f;        // a curtain's outer edge beyond its window
constexpr float kCurtainSideGap = 0.05f;     // between a window and its curtains
constexpr float kCurtainSpan = 0.35f;        // wall kept free of hanging objects either side

// furniture
constexpr double kRepeatChanceFactor = 0.6;  // a second or later copy is this much less likely
constexpr int kPlaceAttempts = 40;           // positions tried for one group
constexpr float kWallGap = 0.02f;            // between a group and the wall behind it
constexpr float kFreeStandingMargin = 0.3f;  // between a free-standing group and the walls
constexpr float kApproachDistance = 0.5f;    // where an agent stands, in front of a group
constexpr float kFootprintGap = 0.08f;       // between two groups on the floor
constexpr float kHangingClearance = 0.8f;    // kept free in front of a hanging object,
constexpr float kHangingHeadroom = 0.3f;     // by things taller than its bottom less this
// the reachability grid of a room: cells, the agent's radius and a margin, pockets allowed
constexpr float kGridCell = 0.1f;
constexpr float kGridGrow = 0.28f;
constexpr size_t kMaxPocketCells = 30;       // 0.3 m^2

// the ceiling lamp
constexpr float kLampRadius = 0.22f, kLampHeight = 0.08f;
constexpr int kLampSides = 10;

// The types of room, as the scene names them (Room::type).
enum class RoomType { kLivingRoom, kKitchen, kDiningRoom, kBedroom, kBathroom, kOffice, kGym, kHallway };

const char* room_type_name(RoomType t) {
  switch (t) {
    case RoomType::kLivingRoom: return "living_room";
    case RoomType::kKitchen: return "kitchen";
    case RoomType::kDiningRoom: return "dining_room";
    case RoomType::kBedroom: return "bedroom";
    case RoomType::kBathroom: return "bathroom";
    case RoomType::kOffice: return "office";
    case RoomType::kGym: return "gym";
    case RoomType::kHallway: return "hallway";
  }
  ONAV_CHECK(false);
  return "";
}

// An axis-aligned rectangle of the floor plan (x, z), metres.
struct Rect {
  float x0 = 0, z0 = 0, x1 = 0, z1 = 0;
  float w() const { return x1 - x0; }
  float d() const { return z1 - z0; }
  float area() const { return w() * d(); }
  bool overlaps(const Rect& o, float margin = 0) const {
    return x0 < o.x1 + margin && o.x0 < x1 + margin && z0 < o.z1 + margin && o.z0 < z1 + margin;
  }
  bool inside(const Rect& o) const {
    return x0 >= o.x0 && x1 <= o.x1 && z0 >= o.z0 && z1 <= o.z1;
  }
  Rect inset(float t) const { return {x0 + t, z0 + t, x1 - t, z1 - t}; }
};

// A wall's centre line: along x at z = c (along_x) or along z at x = c, from lo to hi.
struct WallLine {
  bool along_x = true;
  float c = 0, lo = 0, hi = 0;
  bool exterior = false;
};

// A hole in a wall line: [lo, hi] along the line, [bottom, top] above the floor.
struct Opening {
  float lo = 0, hi = 0, bottom = 0, top = 0;
  bool door = false;
};

// One room of a storey's floor plan; its type once assign_types has given it one.
struct Plan {
  Rect rect;
  std::optional<RoomType> type;
};

// A floor plan whose doors cannot join every room: the generator draws another.
struct Unconnected {};

// One room while it is furnished: its footprint, what is kept free, what stands in it.
struct RoomState {
  Rect rect;
  RoomType type = RoomType::kBedroom;
  int storey = 0;
  int index = 0;                        // index into SceneData::rooms
  std::vector<Rect> keepout;            // door swings, stair landings, the stairwell
  std::vector<Eigen::Vector2f> portals; // points that must stay connected (doors, stairs)
  std::vector<Rect> footprints;         // what stands on the floor
  std::vector<float> heights;           // of each footprint
  std::vector<Eigen::Vector2f> approach;// a point in front of each footprint
  struct WallSpan { int side; float lo, hi, bottom, top; };
  std::vector<WallSpan> wall_spans;     // openings and wall-mounted objects, per side
};

// A wall two rooms of a storey share, long enough for a door: the rooms (indices into the
// storey's rooms), the wall's line and the stretch [lo, hi] of it that they share.
struct Edge {
  size_t a, b;
  WallLine line;
  float lo, hi;
};

// A door between two rooms of a storey: its wall's line and its opening.
struct Door {
  WallLine line;
  Opening opening;
  size_t a, b;
};

// room sides: 0 = z0 (front faces +z), 1 = z1 (faces -z), 2 = x0 (faces +x), 3 = x1 (faces -x)
int yaw_quarter_of_side(int side) {
  switch (side) {
    case 0: return 0;
    case 1: return 2;
    case 2: return 1;
    default: return 3;
  }
}

// a box on a wall line: [a, b] along it, [y0, y1] in height, `half` either side of it
void add_line_box(const WallLine& line, float a, float b, float y0, float y1, float half,
                  const Color3& color, Mesh* mesh) {
  if (line.along_x) {
    add_box(Eigen::AlignedBox3f(Eigen::Vector3f(a, y0, line.c - half), Eigen::Vector3f(b, y1, line.c + half)), color, mesh);
  } else {
    add_box(Eigen::AlignedBox3f(Eigen::Vector3f(line.c - half, y0, a), Eigen::Vector3f(line.c + half, y1, b)), color, mesh);
  }
}

// exact rotation by k quarter turns about +y (local +z -> (sin, 0, cos))
Eigen::Vector3f rotate_quarter(const Eigen::Vector3f& v, int k) {
  switch (((k % 4) + 4) % 4) {
    case 0: return v;
    case 1: return {v.z(), v.y(), -v.x()};
    case 2: return {-v.x(), v.y(), -v.z()};
    default: return {-v.z(), v.y(), v.x()};
  }
}

class HouseBuilder {
 public:
  HouseBuilder(uint64_t seed, const HouseOptions& options)
      : rng_(seed * kSeedStride + kSeedOffset), options_(options) {
    data_.name = house_name(seed);
    data_.closed_geometry = true;
  }

  SceneData build();

 private:
  // layout
  std::vector<Plan> split_floor_plan(const Rect& footprint, int rooms, std::vector<WallLine>* lines);
  void assign_types(std::vector<Plan>* plans, int storey, bool two_storeys);
  void build_storey(int storey, const std::vector<Plan>& plans, const std::vector<WallLine>& lines);
  void build_stairs();

  // the parts of a storey, in the order they draw
  std::vector<RoomState*> add_rooms(int storey, const std::vector<Plan>& plans);
  void keep_stair_free(int storey, const std::vector<RoomState*>& rooms);
  std::vector<Door> place_doors(const std::vector<RoomState*>& rooms);
  bool try_door(const Edge& e, const std::vector<RoomState*>& rooms, std::vector<Door>* doors,
                std::vector<int>* doors_of);
  void add_walls(int storey, const std::vector<RoomState*>& rooms, const std::vector<Door>& doors,
                 const std::vector<WallLine>& interior);
  void add_windows(const WallLine& line, int storey, const std::vector<RoomState*>& rooms,
                   std::vector<Opening>* openings);
  void add_curtains(const WallLine& line, const Opening& o, int side, int storey, RoomState* room);

  // geometry
  int add_instance(int category, const std::string& raw, Mesh mesh, int level, int room);
  void add_wall_line(const WallLine& line, std::vector<Opening> openings, float floor_y, int level,
                     const Color3& color);
  void add_floor_and_ceiling(const RoomState& room, float floor_y);
  void add_window_frame(const WallLine& line, const Opening& o, float floor_y, int level, int room);
  void add_door_frame(const WallLine& line, const Opening& o, float floor_y, int level);

  // furniture
  void furnish(RoomState* room, float floor_y);
  bool place(RoomState* room, Kind kind, float floor_y);
  bool connected(const RoomState& room, const Rect& candidate, const Eigen::Vector2f& approach) const;
  void emit(const Group& g, const Eigen::Vector3f& origin, int quarter, int level, int room);

  Rng rng_;
  HouseOptions options_;
  SceneData data_;
  Rect footprint_;
  bool two_storeys_ = false;
  Rect stair_;               // the stair's footprint (and the stairwell above it)
  bool stair_up_x_ = true;   // the stair climbs towards +x (else -x)
  std::vector<RoomState> rooms_;
};

std::vector<Plan> HouseBuilder::split_floor_plan(const Rect& footprint, int rooms,
                                                 std::vector<WallLine>* lines) {
  std::vector<Plan> plans = {{footprint, std::nullopt}};
  // split the largest splittable rectangle across its longer side until there are enough
  while (static_cast<int>(plans.size()) < rooms) {
    int best = -1;
    for (size_t i = 0; i < plans.size(); ++i) {
      const Rect& r = plans[i].rect;
      if (std::max(r.w(), r.d()) < 2 * kMinRoomSide) continue;
      if (best < 0 || r.area() > plans[static_cast<size_t>(best)].rect.area()) best = static_cast<int>(i);
    }
    if (best < 0) break;
    const Rect r = plans[static_cast<size_t>(best)].rect;
    const bool cut_x = r.w() >= r.d();  // cut with a line of constant x
    const float len = cut_x ? r.w() : r.d();
    const float lo = std::max(kMinRoomSide, kSplitLo * len), hi = std::min(len - kMinRoomSide, kSplitHi * len);
    const float at = std::round(rng_.uniform(lo, hi) * kPlanSteps) / kPlanSteps;
    Rect a = r, b = r;
    if (cut_x) {
      a.x1 = b.x0 = r.x0 + at;
      lines->push_back({false, r.x0 + at, r.z0, r.z1, false});
    } else {
      a.z1 = b.z0 = r.z0 + at;
      lines->push_back({true, r.z0 + at, r.x0, r.x1, false});
    }
    plans[static_cast<size_t>(best)].rect = a;
    plans.push_back({b, std::nullopt});
  }
  return plans;
}

void HouseBuilder::assign_types(std::vector<Plan>* plans, int storey, bool two_storeys) {
  using enum RoomType;
  // by area, largest first; narrow rooms become hallways
  std::vector<size_t> order(plans->size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    return (*plans)[a].rect.area() > (*plans)[b].rect.area();
  });
  std::vector<RoomType> wanted;
  if (!two_storeys) {
    wanted = {kLivingRoom, kKitchen, kBedroom, kBathroom, kDiningRoom, kBedroom, kOffice, kGym, kBathroom};
  } else if (storey == 0) {
    wanted = {kLivingRoom, kKitchen, kDiningRoom, kBathroom, kOffice, kGym, kBedroom};
  } else {
    wanted = {kBedroom, kBathroom, kBedroom, kOffice, kGym, kBedroom, kBathroom};
  }
  // the smallest rooms take the bathrooms
  std::vector<size_t> unassigned;
  for (size_t i : order) {
    if (!(*plans)[i].type) unassigned.push_back(i);
  }
  size_t next = 0;
  std::vector<RoomType> types(unassigned.size());
  for (size_t k = 0; k < unassigned.size(); ++k) types[k] = next < wanted.size() ? wanted[next++] : kBedroom;
  // move bathrooms to the smallest rooms, keeping the rest in area order
  // every storey of a house of more than two rooms has a bathroom, and every house has one
  if (std::find(types.begin(), types.end(), kBathroom) == types.end() && types.size() >= 2 &&
      (storey == 1 || !two_storeys || plans->size() > 3)) {
    types.back() = kBathroom;
  }
  std::vector<RoomType> baths, rest;
  for (const RoomType t : types) (t == kBathroom ? baths : rest).push_back(t);
  types = rest;
  types.insert(types.end(), baths.begin(), baths.end());
  for (size_t k = 0; k < unassigned.size(); ++k) {
    Plan& p = (*plans)[unassigned[k]];
    const float aspect = std::max(p.rect.w(), p.rect.d()) / std::min(p.rect.w(), p.rect.d());
    p.type = (aspect > kHallwayAspect && types[k] != kBathroom && types[k] != kLivingRoom) ? kHallway : types[k];
  }
}

int HouseBuilder::add_instance(int category, const std::string& raw, Mesh mesh, int level, int room) {
  Instance inst;
  inst.id = static_cast<InstanceId>(data_.instances.size());
  inst.mpcat40 = category;
  inst.name = std::string(mpcat40_name(category)) + "_" + std::to_string(inst.id);
  inst.raw_category = raw;
  inst.level = level;
  inst.room = room;
  data_.instances.push_back(std::move(inst));
  data_.meshes.push_back(std::move(mesh));
  return static_cast<int>(data_.instances.size()) - 1;
}

void HouseBuilder::add_wall_line(const WallLine& line, std::vector<Opening> openings, float floor_y,
                                 int level, const Color3& color) {
  std::sort(openings.begin(), openings.end(), [](const Opening& a, const Opening& b) { return a.lo < b.lo; });
  Mesh mesh;
  const float t = kWallThickness / 2;
  // a piece of the wall over [a, b] along the line and [y0, y1] above the floor
  auto piece = [&](float a, float b, float y0, float y1) {
    if (b - a < 1e-3f || y1 - y0 < 1e-3f) return;
    add_line_box(line, a, b, floor_y + y0, floor_y + y1, t, color, &mesh);
  };
  // exterior walls reach past the corners to close them
  float at = line.exterior ? line.lo - t : line.lo;
  const float end = line.exterior ? line.hi + t : line.hi;
  for (const Opening& o : openings) {
    piece(at, o.lo, 0, kCeilingHeight);
    piece(o.lo, o.hi, 0, o.bottom);
    piece(o.lo, o.hi, o.top, kCeilingHeight);
    at = o.hi;
  }
  piece(at, end, 0, kCeilingHeight);
  add_instance(m::kWall, "wall", std::move(mesh), level, -1);
}

void HouseBuilder::add_window_frame(const WallLine& line, const Opening& o, float floor_y, int level,
                                    int room) {
  Mesh mesh;
  const Color3 c = rng_.vary(Color3(240, 240, 236), 0.03f);
  const float t = kWallThickness / 2 + kFrameProud, f = kFrameWidth;
  auto bar = [&](float a, float b, float y0, float y1) {
    add_line_box(line, a, b, floor_y + y0, floor_y + y1, t, c, &mesh);
  };
  bar(o.lo, o.lo + f, o.bottom, o.top);
  bar(o.hi - f, o.hi, o.bottom, o.top);
  bar(o.lo, o.hi, o.bottom, o.bottom + f);
  bar(o.lo, o.hi, o.top - f, o.top);
  const float mid = (o.lo + o.hi) / 2;
  bar(mid - f / 2, mid + f / 2, o.bottom, o.top);
  add_instance(m::kWindow, "window", std::move(mesh), level, room);
}

void HouseBuilder::add_door_frame(const WallLine& line, const Opening& o, float floor_y, int level) {
  Mesh mesh;
  const Color3 c = rng_.vary(Color3(228, 222, 210), 0.04f);
  const float t = kWallThickness / 2 + kFrameProud, f = kFrameWidth;
  auto bar = [&](float a, float b, float y0, float y1) {
    add_line_box(line, a, b, floor_y + y0, floor_y + y1, t, c, &mesh);
  };
  // jambs outside the opening, so the clear width stays the door's
  bar(o.lo - f, o.lo, 0, o.top + f);
  bar(o.hi, o.hi + f, 0, o.top + f);
  bar(o.lo, o.hi, o.top, o.top + f);
  add_instance(m::kDoor, "door_frame", std::move(mesh), level, -1);
}

// the floor colours a room's floor is drawn from
const std::vector<Color3>& floor_colours(RoomType type) {
  static const std::vector<Color3> kBathroom = {Color3(200, 206, 210), Color3(226, 222, 214), Color3(150, 160, 170)};
  static const std::vector<Color3> kKitchen = {Color3(190, 186, 178), Color3(150, 120, 90), Color3(210, 200, 180)};
  static const std::vector<Color3> kBedroom = {Color3(160, 140, 120), Color3(120, 110, 130), Color3(176, 132, 92)};
  static const std::vector<Color3> kGym = {Color3(70, 72, 76), Color3(90, 90, 96)};
  static const std::vector<Color3> kWood = {Color3(170, 124, 82), Color3(140, 100, 64), Color3(196, 160, 116)};
  switch (type) {
    case RoomType::kBathroom: return kBathroom;
    case RoomType::kKitchen: return kKitchen;
    case RoomType::kBedroom: return kBedroom;
    case RoomType::kGym: return kGym;
    default: return kWood;
  }
}

void HouseBuilder::add_floor_and_ceiling(const RoomState& room, float floor_y) {
  const std::vector<Color3>& options = floor_colours(room.type);
  const Color3 floor_colour = rng_.vary(options[static_cast<size_t>(rng_.integer(0, static_cast<int>(options.size()) - 1))], 0.05f);
  const Color3 ceiling_colour = rng_.vary(Color3(236, 236, 232), 0.02f);

  // the stairwell is cut out of the upper floor and out of the ceiling under it
  const bool hole = two_storeys_ && stair_.inside(room.rect);
  const std::vector<Rect> whole = {room.rect};
  std::vector<Rect> cut = whole;
  if (hole) {
    const Rect r = room.rect, s = stair_;
    cut = {{r.x0, r.z0, s.x0, r.z1}, {s.x1, r.z0, r.x1, r.z1}, {s.x0, r.z0, s.x1, s.z0}, {s.x0, s.z1, s.x1, r.z1}};
  }
  Mesh floor, ceiling;
  for (const Rect& p : hole && room.storey == 1 ? cut : whole) {
    if (p.w() > 1e-3f && p.d() > 1e-3f) add_horizontal_quad(p.x0, p.z0, p.x1, p.z1, floor_y, true, floor_colour, &floor);
  }
  for (const Rect& p : hole && room.storey == 0 ? cut : whole) {
    if (p.w() > 1e-3f && p.d() > 1e-3f) {
      add_horizontal_quad(p.x0, p.z0, p.x1, p.z1, floor_y + kCeilingHeight, false, ceiling_colour, &ceiling);
    }
  }
  if (hole && room.storey == 1) {
    // the stairwell's sides, between the ceiling below and this floor
    const Rect s = stair_;
    const float y0 = floor_y - (kStoreyHeight - kCeilingHeight), y1 = floor_y, e = kStairwellLip;
    add_box(Eigen::AlignedBox3f(Eigen::Vector3f(s.x0 - e, y0, s.z0), Eigen::Vector3f(s.x0, y1, s.z1)), floor_colour, &floor);
    add_box(Eigen::AlignedBox3f(Eigen::Vector3f(s.x1, y0, s.z0), Eigen::Vector3f(s.x1 + e, y1, s.z1)), floor_colour, &floor);
    add_box(Eigen::AlignedBox3f(Eigen::Vector3f(s.x0, y0, s.z1), Eigen::Vector3f(s.x1, y1, s.z1 + e)), floor_colour, &floor);
  }
  add_instance(m::kFloor, "floor", std::move(floor), room.storey, room.index);
  add_instance(m::kCeiling, "ceiling", std::move(ceiling), room.storey, room.index);

  // a ceiling light
  Mesh light;
  const float cx = (room.rect.x0 + room.rect.x1) / 2, cz = (room.rect.z0 + room.rect.z1) / 2;
  add_cylinder(Eigen::Vector3f(cx, floor_y + kCeilingHeight - kLampHeight, cz), kLampRadius, kLampHeight,
               kLampSides, Color3(250, 246, 226), &light);
  add_instance(m::kLighting, "ceiling_lamp", std::move(light), room.storey, room.index);
}

void HouseBuilder::build_storey(int storey, const std::vector<Plan>& plans,
                                const std::vector<WallLine>& interior) {
  const float floor_y = static_cast<float>(storey) * kStoreyHeight;
  const std::vector<RoomState*> rooms = add_rooms(storey, plans);
  keep_stair_free(storey, rooms);
  const std::vector<Door> doors = place_doors(rooms);
  add_walls(storey, rooms, doors, interior);
  for (RoomState* r : rooms) {
    add_floor_and_ceiling(*r, floor_y);
    furnish(r, floor_y);
  }
}

std::vector<RoomState*> HouseBuilder::add_rooms(int storey, const std::vector<Plan>& plans) {
  const float floor_y = static_cast<float>(storey) * kStoreyHeight;
  const size_t first_room = rooms_.size();
  for (const Plan& p : plans) {
    ONAV_CHECK(p.type.has_value());
    RoomState r;
    r.rect = p.rect;
    r.type = *p.type;
    r.storey = storey;
    r.index = static_cast<int>(data_.rooms.size());
    data_.rooms.push_back(Room{room_type_name(*p.type), storey,
                               Eigen::AlignedBox3f(Eigen::Vector3f(p.rect.x0, floor_y, p.rect.z0),
                                                   Eigen::Vector3f(p.rect.x1, floor_y + kCeilingHeight, p.rect.z1))});
    rooms_.push_back(std::move(r));
  }
  // pointers once every room is in: rooms_ does not grow again until the next storey
  std::vector<RoomState*> rooms;
  for (size_t i = first_room; i < rooms_.size(); ++i) rooms.push_back(&rooms_[i]);
  return rooms;
}

void HouseBuilder::keep_stair_free(int storey, const std::vector<RoomState*>& rooms) {
  // the stair and its landings are kept free on both storeys
  if (!two_storeys_) return;
  for (RoomState* r : rooms) {
    if (!stair_.inside(r->rect)) continue;
    r->keepout.push_back(stair_);
    const float foot = stair_up_x_ ? stair_.x0 : stair_.x1;
    const float head = stair_up_x_ ? stair_.x1 : stair_.x0;
    const float end = storey == 0 ? foot : head;
    const float dir = (storey == 0) == stair_up_x_ ? -1.0f : 1.0f;  // away from the stair
    const Rect landing{std::min(end, end + dir * kLanding), stair_.z0, std::max(end, end + dir * kLanding), stair_.z1};
    r->keepout.push_back(landing);
    r->portals.emplace_back(end + dir * kStairPortal, (stair_.z0 + stair_.z1) / 2);
    if (storey == 1) {
      // along the open side of the stairwell too: the railing stands there
      r->keepout.push_back(Rect{stair_.x0, stair_.z1, stair_.x1, stair_.z1 + kRailingKeepout});
    }
  }
}

std::vector<Door> HouseBuilder::place_doors(const std::vector<RoomState*>& rooms) {
  // doors: adjacency between rooms, a random spanning tree, a few extra loops; bathrooms are
  // joined last and by one door only
  std::vector<Edge> edges;
  const float min_shared = kDoorWidth + 2 * kDoorEdgeMargin;
  for (size_t a = 0; a < rooms.size(); ++a) {
    for (size_t b = a + 1; b < rooms.size(); ++b) {
      const Rect &ra = rooms[a]->rect, &rb = rooms[b]->rect;
      for (int k = 0; k < 2; ++k) {
        const Rect& p = k ? rb : ra;
        const Rect& q = k ? ra : rb;
        if (std::abs(p.x1 - q.x0) < kAdjacencyTolerance) {
          const float lo = std::max(p.z0, q.z0), hi = std::min(p.z1, q.z1);
          if (hi - lo > min_shared) edges.push_back({a, b, {false, p.x1, lo, hi, false}, lo, hi});
        }
        if (std::abs(p.z1 - q.z0) < kAdjacencyTolerance) {
          const float lo = std::max(p.x0, q.x0), hi = std::min(p.x1, q.x1);
          if (hi - lo > min_shared) edges.push_back({a, b, {true, p.z1, lo, hi, false}, lo, hi});
        }
      }
    }
  }
  for (size_t i = edges.size(); i > 1; --i) std::swap(edges[i - 1], edges[static_cast<size_t>(rng_.integer(0, static_cast<int>(i) - 1))]);
  auto is_bath = [&](size_t r) { return rooms[r]->type == RoomType::kBathroom; };
  std::stable_sort(edges.begin(), edges.end(), [&](const Edge& x, const Edge& y) {
    return (is_bath(x.a) || is_bath(x.b)) < (is_bath(y.a) || is_bath(y.b));
  });

  // the spanning tree over a union-find of the rooms
  std::vector<size_t> parent(rooms.size());
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](size_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  std::vector<int> doors_of(rooms.size(), 0);
  std::vector<Door> doors;
  for (const Edge& e : edges) {
    if (find(e.a) == find(e.b)) continue;
    if ((is_bath(e.a) && doors_of[e.a] > 0) || (is_bath(e.b) && doors_of[e.b] > 0)) continue;
    if (try_door(e, rooms, &doors, &doors_of)) parent[find(e.a)] = find(e.b);
  }
  // a bathroom only reachable through another bathroom, or rooms left apart: join them anyway
  for (const Edge& e : edges) {
    if (find(e.a) != find(e.b) && try_door(e, rooms, &doors, &doors_of)) parent[find(e.a)] = find(e.b);
  }
  // loops between rooms already joined
  for (const Edge& e : edges) {
    if (find(e.a) == find(e.b) && !is_bath(e.a) && !is_bath(e.b) && rng_.chance(kLoopDoorChance)) {
      bool exists = false;
      for (const Door& d : doors) exists = exists || (d.a == e.a && d.b == e.b);
      if (!exists) try_door(e, rooms, &doors, &doors_of);
    }
  }
  for (size_t r = 0; r < rooms.size(); ++r) {
    if (find(r) != find(0)) throw Unconnected{};
  }
  return doors;
}

bool HouseBuilder::try_door(const Edge& e, const std::vector<RoomState*>& rooms,
                            std::vector<Door>* doors, std::vector<int>* doors_of) {
  // a position whose swing stays clear of the stair and of the other doors' swings
  for (int attempt = 0; attempt < kDoorAttempts; ++attempt) {
    const float lo = e.lo + kDoorEdgeMargin + kDoorWidth / 2, hi = e.hi - kDoorEdgeMargin - kDoorWidth / 2;
    if (hi < lo) return false;
    const float c = rng_.uniform(lo, hi);
    const Rect swing = e.line.along_x
                           ? Rect{c - kDoorWidth / 2 - kDoorSwingSide, e.line.c - kDoorSwingDepth,
                                  c + kDoorWidth / 2 + kDoorSwingSide, e.line.c + kDoorSwingDepth}
                           : Rect{e.line.c - kDoorSwingDepth, c - kDoorWidth / 2 - kDoorSwingSide,
                                  e.line.c + kDoorSwingDepth, c + kDoorWidth / 2 + kDoorSwingSide};
    bool clear = true;
    for (RoomState* r : {rooms[e.a], rooms[e.b]}) {
      for (const Rect& k : r->keepout) clear = clear && !k.overlaps(swing);
    }
    if (!clear) continue;
    Opening o{c - kDoorWidth / 2, c + kDoorWidth / 2, 0, kDoorHeight, true};
    doors->push_back({e.line, o, e.a, e.b});
    for (size_t ri : {e.a, e.b}) {
      RoomState* r = rooms[ri];
      r->keepout.push_back(swing);
      // the door's portal, inside this room
      const Eigen::Vector2f centre = e.line.along_x ? Eigen::Vector2f(c, e.line.c) : Eigen::Vector2f(e.line.c, c);
      const Eigen::Vector2f mid((r->rect.x0 + r->rect.x1) / 2, (r->rect.z0 + r->rect.z1) / 2);
      Eigen::Vector2f inward = e.line.along_x ? Eigen::Vector2f(0, mid.y() > e.line.c ? 1.f : -1.f)
                                              : Eigen::Vector2f(mid.x() > e.line.c ? 1.f : -1.f, 0);
      r->portals.push_back(centre + kDoorPortalDepth * inward);
      const int side = e.line.along_x ? (inward.y() > 0 ? 0 : 1) : (inward.x() > 0 ? 2 : 3);
      r->wall_spans.push_back({side, o.lo - kDoorSpanMargin, o.hi + kDoorSpanMargin, 0, kDoorHeight + kDoorSpanMargin});
      ++(*doors_of)[ri];
    }
    return true;
  }
  return false;
}

void HouseBuilder::add_walls(int storey, const std::vector<RoomState*>& rooms,
                             const std::vector<Door>& doors, const std::vector<WallLine>& interior) {
  const float floor_y = static_cast<float>(storey) * kStoreyHeight;
  // walls: the exterior, then every interior line, each with its openings
  const Rect& f = footprint_;
  std::vector<WallLine> lines = {{true, f.z0, f.x0, f.x1, true}, {true, f.z1, f.x0, f.x1, true},
                                 {false, f.x0, f.z0, f.z1, true}, {false, f.x1, f.z0, f.z1, true}};
  lines.insert(lines.end(), interior.begin(), interior.end());
  const Color3 wall_base = rng_.vary(Color3(222, 216, 204), 0.06f);
  for (const WallLine& line : lines) {
    std::vector<Opening> openings;
    for (const Door& d : doors) {
      if (d.line.along_x == line.along_x && std::abs(d.line.c - line.c) < kAdjacencyTolerance &&
          d.opening.lo >= line.lo - kAdjacencyTolerance && d.opening.hi <= line.hi + kAdjacencyTolerance) {
        openings.push_back(d.opening);
      }
    }
    for (const Opening& o : openings) add_door_frame(line, o, floor_y, storey);
    if (line.exterior) add_windows(line, storey, rooms, &openings);
    add_wall_line(line, openings, floor_y, storey, rng_.vary(wall_base, 0.03f));
  }
}

void HouseBuilder::add_windows(const WallLine& line, int storey, const std::vector<RoomState*>& rooms,
                               std::vector<Opening>* openings) {
  const float floor_y = static_cast<float>(storey) * kStoreyHeight;
  // per room along this side, away from corners, the stair and each other
  for (RoomState* r : rooms) {
    const bool on = line.along_x ? (std::abs(r->rect.z0 - line.c) < kAdjacencyTolerance || std::abs(r->rect.z1 - line.c) < kAdjacencyTolerance)
                                 : (std::abs(r->rect.x0 - line.c) < kAdjacencyTolerance || std::abs(r->rect.x1 - line.c) < kAdjacencyTolerance);
    if (!on) continue;
    const float lo = line.along_x ? r->rect.x0 : r->rect.z0, hi = line.along_x ? r->rect.x1 : r->rect.z1;
    if (hi - lo < kMinWindowSide || !rng_.chance(r->type == RoomType::kHallway ? kHallwayWindowChance : kWindowChance)) continue;
    const float w = rng_.uniform(kMinWindowWidth, std::min(kMaxWindowWidth, hi - lo - 2 * kWindowCornerMargin));
    const float c = rng_.uniform(lo + kWindowCornerMargin + w / 2, hi - kWindowCornerMargin - w / 2);
    const Opening o{c - w / 2, c + w / 2, kWindowSill, kWindowTop, false};
    const Rect span = line.along_x ? Rect{o.lo, line.c - kWindowStairReach, o.hi, line.c + kWindowStairReach}
                                   : Rect{line.c - kWindowStairReach, o.lo, line.c + kWindowStairReach, o.hi};
    if (two_storeys_ && span.overlaps(stair_, kWindowStairMargin)) continue;
    openings->push_back(o);
    add_window_frame(line, o, floor_y, storey, r->index);
    const int side = line.along_x ? (std::abs(r->rect.z0 - line.c) < kAdjacencyTolerance ? 0 : 1)
                                  : (std::abs(r->rect.x0 - line.c) < kAdjacencyTolerance ? 2 : 3);
    r->wall_spans.push_back({side, o.lo - kWindowSpanMargin, o.hi + kWindowSpanMargin, kWindowSill, kWindowTop});
    if ((r->type == RoomType::kLivingRoom || r->type == RoomType::kBedroom) && rng_.chance(kCurtainChance)) {
      add_curtains(line, o, side, storey, r);
    }
  }
}

void HouseBuilder::add_curtains(const WallLine& line, const Opening& o, int side, int storey, RoomState* room) {
  // one either side of the window, hanging in front of the wall
  const float floor_y = static_cast<float>(storey) * kStoreyHeight;
  Mesh curtain;
  const Color3 cc = rng_.vary(Color3(180, 150, 120), 0.25f);
  const float in = side == 0 || side == 2 ? 1.0f : -1.0f;
  const float d0 = line.c + in * (kWallThickness / 2 + kCurtainGap), d1 = d0 + in * kCurtainDepth;
  for (float a : {o.lo - kCurtainReach, o.hi + kCurtainSideGap}) {
    if (line.along_x) {
      add_box(Eigen::AlignedBox3f(Eigen::Vector3f(a, floor_y + kCurtainBottom, std::min(d0, d1)),
                                  Eigen::Vector3f(a + kCurtainWidth, floor_y + kCurtainTop, std::max(d0, d1))), cc, &curtain);
    } else {
      add_box(Eigen::AlignedBox3f(Eigen::Vector3f(std::min(d0, d1), floor_y + kCurtainBottom, a),
                                  Eigen::Vector3f(std::max(d0, d1), floor_y + kCurtainTop, a + kCurtainWidth)), cc, &curtain);
    }
  }
  add_instance(m::kCurtain, "curtain", std::move(curtain), storey, room->index);
  room->wall_spans.push_back({side, o.lo - kCurtainSpan, o.hi + kCurtainSpan, kCurtainBottom, kCurtainTop});
}

void HouseBuilder::build_stairs() {
  Mesh stairs;
  const Color3 c = rng_.vary(Color3(150, 110, 74), 0.08f);
  const float rise = kStoreyHeight / kStairSteps;
  for (int i = 0; i < kStairSteps; ++i) {
    const float top = rise * static_cast<float>(i + 1);
    const float a = stair_up_x_ ? stair_.x0 + kStairTread * static_cast<float>(i)
                                : stair_.x1 - kStairTread * static_cast<float>(i + 1);
    add_box(Eigen::AlignedBox3f(Eigen::Vector3f(a, 0, stair_.z0), Eigen::Vector3f(a + kStairTread, top, stair_.z1)), c, &stairs);
  }
  int room = -1;
  for (const RoomState& r : rooms_) {
    if (r.storey == 0 && stair_.inside(r.rect)) room = r.index;
  }
  add_instance(m::kStairs, "stairs", std::move(stairs), 0, room);

  // the railing around the stairwell upstairs: along its open side and its low end
  Mesh railing;
  const Color3 rc = rng_.vary(Color3(70, 60, 52), 0.08f);
  const float y0 = kStoreyHeight, h = kRailingHeight, t = kRailingThickness;
  const float low_end = stair_up_x_ ? stair_.x0 : stair_.x1;
  add_box(Eigen::AlignedBox3f(Eigen::Vector3f(stair_.x0, y0, stair_.z1), Eigen::Vector3f(stair_.x1, y0 + h, stair_.z1 + t)), rc, &railing);
  add_box(Eigen::AlignedBox3f(Eigen::Vector3f(low_end - (stair_up_x_ ? t : 0), y0, stair_.z0),
                              Eigen::Vector3f(low_end + (stair_up_x_ ? 0 : t), y0 + h, stair_.z1 + t)), rc, &railing);
  int upper = -1;
  for (const RoomState& r : rooms_) {
    if (r.storey == 1 && stair_.inside(r.rect)) upper = r.index;
  }
  add_instance(m::kRailing, "railing", std::move(railing), 1, upper);
}

SceneData HouseBuilder::build() {
  const float w = std::round(rng_.uniform(options_.min_width, options_.max_width) * kPlanSteps) / kPlanSteps;
  const float d = std::round(rng_.uniform(options_.min_depth, options_.max_depth) * kPlanSteps) / kPlanSteps;
  footprint_ = {-w / 2, -d / 2, w / 2, d / 2};
  two_storeys_ = rng_.chance(options_.two_storey_probability) &&
                 w >= kStairRun + 2 * kLanding + kTwoStoreyMargin;
  const int rooms = std::clamp(static_cast<int>(w * d / kAreaPerRoom), options_.min_rooms, options_.max_rooms);

  std::vector<WallLine> interior;
  std::vector<Plan> ground;
  std::vector<Plan> upper;
  if (two_storeys_) {
    // a stair hall along the front of the house, the same on both storeys
    const float hall = std::round(rng_.uniform(kHallMinDepth, kHallMaxDepth) * kPlanSteps) / kPlanSteps;
    const Rect hall_rect{footprint_.x0, footprint_.z0, footprint_.x1, footprint_.z0 + hall};
    const Rect rest{footprint_.x0, footprint_.z0 + hall, footprint_.x1, footprint_.z1};
    interior.push_back({true, rest.z0, rest.x0, rest.x1, false});
    ground = split_floor_plan(rest, std::max(3, rooms - 1), &interior);
    ground.insert(ground.begin(), Plan{hall_rect, RoomType::kHallway});
    stair_up_x_ = rng_.chance(0.5);
    const float run_lo = hall_rect.x0 + kWallThickness / 2 + kLanding + kStairEndClearance;
    const float run_hi = hall_rect.x1 - kWallThickness / 2 - kLanding - kStairEndClearance - kStairRun;
    const float x0 = rng_.uniform(run_lo, std::max(run_lo, run_hi));
    stair_ = {x0, hall_rect.z0 + kWallThickness / 2, x0 + kStairRun, hall_rect.z0 + kWallThickness / 2 + kStairWidth};
    upper = ground;
    for (size_t i = 1; i < upper.size(); ++i) upper[i].type.reset();
  } else {
    ground = split_floor_plan(footprint_, rooms, &interior);
  }
  assign_types(&ground, 0, two_storeys_);
  data_.levels.push_back(Level{0, kCeilingHeight,
                               Eigen::AlignedBox3f(Eigen::Vector3f(footprint_.x0, 0, footprint_.z0),
                                                   Eigen::Vector3f(footprint_.x1, kCeilingHeight, footprint_.z1))});
  if (two_storeys_) {
    assign_types(&upper, 1, true);
    data_.levels.push_back(Level{kStoreyHeight, kStoreyHeight + kCeilingHeight,
                                 Eigen::AlignedBox3f(Eigen::Vector3f(footprint_.x0, kStoreyHeight, footprint_.z0),
                                                     Eigen::Vector3f(footprint_.x1, kStoreyHeight + kCeilingHeight, footprint_.z1))});
  }
  build_storey(0, ground, interior);
  if (two_storeys_) {
    build_storey(1, upper, interior);
    build_stairs();
  }
  return std::move(data_);
}

// ---- furniture ----

struct Want {
  Kind kind;
  double probability;
  int count = 1;
};

// what a room of a type is furnished with, in the order it is placed
const std::vector<Want>& wants_of(RoomType type) {
  static const std::vector<Want> kBedroom = {
      {Kind::kBed, 1.0}, {Kind::kNightstand, 0.8, 2}, {Kind::kChestOfDrawers, 0.75},
      {Kind::kWardrobe, 0.6}, {Kind::kPicture, 0.9, 2}, {Kind::kPlant, 0.4},
      {Kind::kClothesPile, 0.35}, {Kind::kArmchair, 0.3}, {Kind::kTvCabinet, 0.25},
      {Kind::kClothesRack, 0.25}, {Kind::kFloorLamp, 0.3}, {Kind::kDesk, 0.15}};
  static const std::vector<Want> kBathroom = {
      {Kind::kToilet, 1.0}, {Kind::kVanity, 1.0}, {Kind::kShower, 0.6},
      {Kind::kBathtub, 0.6}, {Kind::kTowelRack, 1.0, 2}, {Kind::kWashingMachine, 0.2},
      {Kind::kPlant, 0.2}, {Kind::kPicture, 0.3}};
  static const std::vector<Want> kKitchen = {
      {Kind::kKitchenCounter, 1.0, 2}, {Kind::kFridge, 0.9}, {Kind::kKitchenIsland, 0.45},
      {Kind::kDiningSet, 0.3}, {Kind::kPlant, 0.4}, {Kind::kPicture, 0.3},
      {Kind::kWashingMachine, 0.2}};
  static const std::vector<Want> kLivingRoom = {
      {Kind::kSofa, 1.0}, {Kind::kCoffeeTable, 0.9}, {Kind::kTvCabinet, 0.9},
      {Kind::kArmchair, 0.6, 2}, {Kind::kFireplace, 0.5}, {Kind::kBookshelf, 0.5},
      {Kind::kPlant, 0.7, 2}, {Kind::kPicture, 0.9, 3}, {Kind::kFloorLamp, 0.5},
      {Kind::kBench, 0.25}, {Kind::kDiningSet, 0.25}};
  static const std::vector<Want> kDiningRoom = {
      {Kind::kDiningSet, 1.0}, {Kind::kChestOfDrawers, 0.35}, {Kind::kPicture, 0.8, 2},
      {Kind::kPlant, 0.6}, {Kind::kBookshelf, 0.2}, {Kind::kFireplace, 0.15}};
  static const std::vector<Want> kOffice = {
      {Kind::kDesk, 1.0}, {Kind::kBookshelf, 0.8, 2}, {Kind::kArmchair, 0.4},
      {Kind::kPlant, 0.5}, {Kind::kPicture, 0.6}, {Kind::kWardrobe, 0.25},
      {Kind::kSofa, 0.2}, {Kind::kTvCabinet, 0.15}};
  static const std::vector<Want> kGym = {
      {Kind::kTreadmill, 0.8}, {Kind::kWeightBench, 0.8}, {Kind::kDumbbellRack, 0.7},
      {Kind::kExerciseBike, 0.6}, {Kind::kTowelRack, 0.5}, {Kind::kBench, 0.4},
      {Kind::kTvCabinet, 0.3}, {Kind::kPlant, 0.2}, {Kind::kPicture, 0.2}};
  static const std::vector<Want> kHallway = {
      {Kind::kPicture, 0.8, 2}, {Kind::kPlant, 0.6}, {Kind::kBench, 0.5},
      {Kind::kChestOfDrawers, 0.4}, {Kind::kClothesRack, 0.4}, {Kind::kBookshelf, 0.2}};
  switch (type) {
    case RoomType::kLivingRoom: return kLivingRoom;
    case RoomType::kKitchen: return kKitchen;
    case RoomType::kDiningRoom: return kDiningRoom;
    case RoomType::kBedroom: return kBedroom;
    case RoomType::kBathroom: return kBathroom;
    case RoomType::kOffice: return kOffice;
    case RoomType::kGym: return kGym;
    case RoomType::kHallway: return kHallway;
  }
  ONAV_CHECK(false);
  return kHallway;
}

void HouseBuilder::furnish(RoomState* room, float floor_y) {
  for (const Want& want : wants_of(room->type)) {
    for (int k = 0; k < want.count; ++k) {
      // later copies are less likely than the first
      if (!rng_.chance(want.probability * (k == 0 ? 1.0 : kRepeatChanceFactor))) continue;
      place(room, want.kind, floor_y);
    }
  }
  if (room->type == RoomType::kBathroom) {
    // a bathroom has somewhere to wash: a shower if neither came out
    bool wash = false;
    for (const Instance& inst : data_.instances) {
      wash = wash || (inst.room == room->index && (inst.mpcat40 == m::kShower || inst.mpcat40 == m::kBathtub));
    }
    if (!wash) place(room, Kind::kShower, floor_y);
  }
}

bool HouseBuilder::connected(const RoomState& room, const Rect& candidate,
                             const Eigen::Vector2f& approach) const {
  // a grid of the room's floor; blocked where a footprint, grown by the agent's radius and a
  // margin, covers a cell; every portal and every object's approach must stay in one component
  constexpr float cell = kGridCell, grow = kGridGrow;
  const Rect inner = room.rect.inset(kWallThickness / 2 + grow);
  const int nx = std::max(1, static_cast<int>(inner.w() / cell)), nz = std::max(1, static_cast<int>(inner.d() / cell));
  std::vector<uint8_t> blocked(static_cast<size_t>(nx * nz), 0);
  auto mark = [&](const Rect& r) {
    const Rect g{r.x0 - grow, r.z0 - grow, r.x1 + grow, r.z1 + grow};
    for (int j = 0; j < nz; ++j) {
      for (int i = 0; i < nx; ++i) {
        const float x = inner.x0 + (static_cast<float>(i) + 0.5f) * cell, z = inner.z0 + (static_cast<float>(j) + 0.5f) * cell;
        if (x > g.x0 && x < g.x1 && z > g.z0 && z < g.z1) blocked[static_cast<size_t>(j * nx + i)] = 1;
      }
    }
  };
  for (const Rect& r : room.footprints) mark(r);
  mark(candidate);
  if (two_storeys_ && stair_.inside(room.rect)) mark(stair_);
  auto cell_of = [&](const Eigen::Vector2f& p) {
    const int i = std::clamp(static_cast<int>((p.x() - inner.x0) / cell), 0, nx - 1);
    const int j = std::clamp(static_cast<int>((p.y() - inner.z0) / cell), 0, nz - 1);
    return j * nx + i;
  };
  std::vector<Eigen::Vector2f> targets = room.portals;
  targets.insert(targets.end(), room.approach.begin(), room.approach.end());
  targets.push_back(approach);
  if (targets.empty()) return true;
  // marks the free cells 4-connected to `start` (free and unseen) as seen; returns how many
  std::vector<uint8_t> seen(blocked.size(), 0);
  auto flood = [&](int start) {
    std::vector<int> queue = {start};
    seen[static_cast<size_t>(start)] = 1;
    for (size_t q = 0; q < queue.size(); ++q) {
      const int c = queue[q], i = c % nx, j = c / nx;
      const std::array<std::pair<int, int>, 4> next = {{{i + 1, j}, {i - 1, j}, {i, j + 1}, {i, j - 1}}};
      for (const auto& [a, b] : next) {
        if (a < 0 || b < 0 || a >= nx || b >= nz) continue;
        const int n = b * nx + a;
        if (blocked[static_cast<size_t>(n)] || seen[static_cast<size_t>(n)]) continue;
        seen[static_cast<size_t>(n)] = 1;
        queue.push_back(n);
      }
    }
    return queue.size();
  };
  const int first = cell_of(targets[0]);
  if (blocked[static_cast<size_t>(first)]) return false;
  flood(first);
  for (const Eigen::Vector2f& t : targets) {
    if (!seen[static_cast<size_t>(cell_of(t))]) return false;
  }
  // no pocket of free floor cut off either (a corner behind a plant): any unreached free
  // component larger than 0.3 m^2 refuses the candidate
  for (size_t start = 0; start < blocked.size(); ++start) {
    if (blocked[start] || seen[start]) continue;
    if (flood(static_cast<int>(start)) > kMaxPocketCells) return false;
  }
  return true;
}

bool HouseBuilder::place(RoomState* room, Kind kind, float floor_y) {
  const Group g = house::make(kind, &rng_);
  const Rect inner = room->rect.inset(kWallThickness / 2 + kWallGap);
  for (int attempt = 0; attempt < kPlaceAttempts; ++attempt) {
    int quarter = 0;
    Eigen::Vector2f centre;
    int side = -1;
    if (g.against_wall || g.wall_mounted) {
      side = rng_.integer(0, 3);
      quarter = yaw_quarter_of_side(side);
      const bool along_x = side < 2;
      const float span_lo = (along_x ? inner.x0 : inner.z0) + g.half_x;
      const float span_hi = (along_x ? inner.x1 : inner.z1) - g.half_x;
      if (span_hi < span_lo) continue;
      const float s = rng_.uniform(span_lo, span_hi);
      const float off = g.wall_mounted ? 0.0f : g.half_z;
      switch (side) {
        case 0: centre = {s, inner.z0 + off}; break;
        case 1: centre = {s, inner.z1 - off}; break;
        case 2: centre = {inner.x0 + off, s}; break;
        default: centre = {inner.x1 - off, s}; break;
      }
    } else {
      quarter = rng_.integer(0, 3);
      const float hx = quarter % 2 ? g.half_z : g.half_x, hz = quarter % 2 ? g.half_x : g.half_z;
      if (inner.w() < 2 * hx + 2 * kFreeStandingMargin || inner.d() < 2 * hz + 2 * kFreeStandingMargin) continue;
      centre = {rng_.uniform(inner.x0 + hx + kFreeStandingMargin, inner.x1 - hx - kFreeStandingMargin),
                rng_.uniform(inner.z0 + hz + kFreeStandingMargin, inner.z1 - hz - kFreeStandingMargin)};
    }
    const float hx = quarter % 2 ? g.half_z : g.half_x, hz = quarter % 2 ? g.half_x : g.half_z;
    // the front of the object, where an agent would stand to see it
    const Eigen::Vector3f front3 = rotate_quarter(Eigen::Vector3f(0, 0, 1), quarter);
    const Eigen::Vector2f front(front3.x(), front3.z());
    // a hanging object's origin is on the wall's face; its footprint lies in front of it
    const Eigen::Vector2f fc = g.wall_mounted ? Eigen::Vector2f(centre + g.half_z * front) : centre;
    const Rect fp{fc.x() - hx, fc.y() - hz, fc.x() + hx, fc.y() + hz};
    if (!fp.inside(room->rect.inset(kWallThickness / 2))) continue;
    const float reach = (quarter % 2 ? hx : hz) + kApproachDistance;
    const Eigen::Vector2f approach = centre + reach * front;

    if (g.wall_mounted) {
      // not over an opening or another hanging object, not behind something tall
      const bool along_x = side < 2;
      const float lo = along_x ? fp.x0 : fp.z0, hi = along_x ? fp.x1 : fp.z1;
      const float bottom = g.mount_height, top = g.mount_height + g.height;
      bool clear = true;
      for (const RoomState::WallSpan& s : room->wall_spans) {
        if (s.side == side && lo < s.hi && s.lo < hi && bottom < s.top && s.bottom < top) clear = false;
      }
      const float c = kHangingClearance;
      const Rect before = side == 0 ? Rect{fp.x0, fp.z0, fp.x1, fp.z0 + c}
                          : side == 1 ? Rect{fp.x0, fp.z1 - c, fp.x1, fp.z1}
                          : side == 2 ? Rect{fp.x0, fp.z0, fp.x0 + c, fp.z1}
                                      : Rect{fp.x1 - c, fp.z0, fp.x1, fp.z1};
      for (size_t k = 0; k < room->footprints.size(); ++k) {
        if (room->heights[k] > bottom - kHangingHeadroom && room->footprints[k].overlaps(before)) clear = false;
      }
      for (const Rect& k : room->keepout) {
        clear = clear && !(k.overlaps(fp) && bottom < kDoorHeight + kDoorSpanMargin && k.overlaps(before));
      }
      if (!clear) continue;
      room->wall_spans.push_back({side, lo, hi, bottom, top});
      emit(g, Eigen::Vector3f(centre.x(), floor_y + g.mount_height, centre.y()), quarter, room->storey, room->index);
      return true;
    }

    bool clear = true;
    for (const Rect& k : room->keepout) clear = clear && !k.overlaps(fp);
    for (const Rect& o : room->footprints) clear = clear && !o.overlaps(fp, kFootprintGap);
    if (!clear) continue;
    if (side >= 0) {
      // tall things stay out of windows and hanging objects on their wall
      const bool along_x = side < 2;
      const float lo = along_x ? fp.x0 : fp.z0, hi = along_x ? fp.x1 : fp.z1;
      for (const RoomState::WallSpan& s : room->wall_spans) {
        if (s.side == side && lo < s.hi && s.lo < hi && g.height > s.bottom) clear = false;
      }
      if (!clear) continue;
    }
    if (!connected(*room, fp, approach)) continue;
    room->footprints.push_back(fp);
    room->heights.push_back(g.height);
    room->approach.push_back(approach);
    if (side >= 0) {
      const bool along_x = side < 2;
      room->wall_spans.push_back({side, along_x ? fp.x0 : fp.z0, along_x ? fp.x1 : fp.z1, 0, g.height});
    }
    emit(g, Eigen::Vector3f(centre.x(), floor_y, centre.y()), quarter, room->storey, room->index);
    return true;
  }
  return false;
}

void HouseBuilder::emit(const Group& g, const Eigen::Vector3f& origin, int quarter, int level, int room) {
  for (const house::Item& item : g.items) {
    Mesh mesh = item.mesh;
    for (Eigen::Vector3f& p : mesh.positions) p = origin + rotate_quarter(p, quarter);
    for (Eigen::Vector3f& n : mesh.normals) n = rotate_quarter(n, quarter);
    add_instance(item.mpcat40, item.raw_category, std::move(mesh), level, room);
  }
}

}  // namespace

SceneData generate_house(uint64_t seed, const HouseOptions& options) {
  // a plan whose rooms cannot all be joined is drawn again from a stream derived from the seed
  for (uint64_t attempt = 0;; ++attempt) {
    try {
      HouseBuilder builder(seed ^ (attempt * kRedrawStride), options);
      SceneData data = builder.build();
      data.name = house_name(seed);
      bake_shading(&data);  // drawn unlit, like every scene: the colours hold the lighting
      return data;
    } catch (const Unconnected&) {
      ONAV_CHECK_MSG(attempt < kMaxRedraws,
                     house_name(seed) + ": no connected floor plan in " + std::to_string(kMaxRedraws) + " draws");
    }
  }
}

std::string house_name(uint64_t seed) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "onav-house-%06llu", static_cast<unsigned long long>(seed));
  return buf;
}

}  // namespace onav::sim
