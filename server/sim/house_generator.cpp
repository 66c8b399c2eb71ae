#include "server/sim/house_generator.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <map>
#include <numeric>

#include "common/check.h"
#include "common/categories.h"
#include "server/sim/house_shapes.h"
#include "server/sim/shapes.h"

namespace onav::sim {

namespace {

using house::Group;
using house::Kind;
using house::Rng;
namespace m = onav::mpcat40;

constexpr float kWallThickness = 0.12f;  // metres
constexpr float kCeilingHeight = 2.6f;   // floor to ceiling
constexpr float kStoreyHeight = 2.8f;    // floor to the next floor (a 0.2 m slab)
constexpr float kDoorWidth = 0.95f;
constexpr float kDoorHeight = 2.1f;
constexpr float kWindowSill = 0.9f;
constexpr float kWindowTop = 2.05f;
constexpr int kStairSteps = 16;          // rise 0.175 m: under the navmesh's 0.2 m climb
constexpr float kStairTread = 0.28f;
constexpr float kStairWidth = 1.1f;
constexpr float kStairRun = kStairSteps * kStairTread;
constexpr float kLanding = 1.2f;         // kept free at the foot and the head of the stair
constexpr float kMinRoomSide = 2.6f;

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

struct Plan {
  Rect rect;
  std::string type;
};

// A floor plan whose doors cannot join every room: the generator draws another.
struct Unconnected {};

// One room while it is furnished: its footprint, what is kept free, what stands in it.
struct RoomState {
  Rect rect;
  std::string type;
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
      : rng_(seed * 0x9E3779B97F4A7C15ull + 0x5851F42D4C957F2Dull), options_(options) {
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
  std::vector<Plan> plans = {{footprint, ""}};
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
    const float lo = std::max(kMinRoomSide, 0.35f * len), hi = std::min(len - kMinRoomSide, 0.65f * len);
    const float at = std::round(rng_.uniform(lo, hi) * 10.0f) / 10.0f;
    Rect a = r, b = r;
    if (cut_x) {
      a.x1 = b.x0 = r.x0 + at;
      lines->push_back({false, r.x0 + at, r.z0, r.z1, false});
    } else {
      a.z1 = b.z0 = r.z0 + at;
      lines->push_back({true, r.z0 + at, r.x0, r.x1, false});
    }
    plans[static_cast<size_t>(best)].rect = a;
    plans.push_back({b, ""});
  }
  return plans;
}

void HouseBuilder::assign_types(std::vector<Plan>* plans, int storey, bool two_storeys) {
  // by area, largest first; narrow rooms become hallways
  std::vector<size_t> order(plans->size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    return (*plans)[a].rect.area() > (*plans)[b].rect.area();
  });
  std::vector<std::string> wanted;
  if (!two_storeys) {
    wanted = {"living_room", "kitchen", "bedroom", "bathroom", "dining_room", "bedroom", "office",
              "gym", "bathroom"};
  } else if (storey == 0) {
    wanted = {"living_room", "kitchen", "dining_room", "bathroom", "office", "gym", "bedroom"};
  } else {
    wanted = {"bedroom", "bathroom", "bedroom", "office", "gym", "bedroom", "bathroom"};
  }
  // the smallest rooms take the bathrooms
  std::vector<size_t> unassigned;
  for (size_t i : order) {
    if ((*plans)[i].type.empty()) unassigned.push_back(i);
  }
  size_t next = 0;
  std::vector<std::string> types(unassigned.size());
  for (size_t k = 0; k < unassigned.size(); ++k) types[k] = next < wanted.size() ? wanted[next++] : "bedroom";
  // move bathrooms to the smallest rooms, keeping the rest in area order
  // every storey of a house of more than two rooms has a bathroom, and every house has one
  if (std::find(types.begin(), types.end(), "bathroom") == types.end() && types.size() >= 2 &&
      (storey == 1 || !two_storeys || plans->size() > 3)) {
    types.back() = "bathroom";
  }
  std::vector<std::string> baths, rest;
  for (const std::string& t : types) (t == "bathroom" ? baths : rest).push_back(t);
  types = rest;
  types.insert(types.end(), baths.begin(), baths.end());
  for (size_t k = 0; k < unassigned.size(); ++k) {
    Plan& p = (*plans)[unassigned[k]];
    const float aspect = std::max(p.rect.w(), p.rect.d()) / std::min(p.rect.w(), p.rect.d());
    p.type = (aspect > 2.6f && types[k] != "bathroom" && types[k] != "living_room") ? "hallway" : types[k];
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
  const float t = kWallThickness / 2 + 0.015f, f = 0.05f;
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
  const float t = kWallThickness / 2 + 0.015f, f = 0.05f;
  auto bar = [&](float a, float b, float y0, float y1) {
    add_line_box(line, a, b, floor_y + y0, floor_y + y1, t, c, &mesh);
  };
  // jambs outside the opening, so the clear width stays the door's
  bar(o.lo - f, o.lo, 0, o.top + f);
  bar(o.hi, o.hi + f, 0, o.top + f);
  bar(o.lo, o.hi, o.top, o.top + f);
  add_instance(m::kDoor, "door_frame", std::move(mesh), level, -1);
}

void HouseBuilder::add_floor_and_ceiling(const RoomState& room, float floor_y) {
  static const std::map<std::string, std::vector<Color3>> kFloorColours = {
      {"bathroom", {Color3(200, 206, 210), Color3(226, 222, 214), Color3(150, 160, 170)}},
      {"kitchen", {Color3(190, 186, 178), Color3(150, 120, 90), Color3(210, 200, 180)}},
      {"bedroom", {Color3(160, 140, 120), Color3(120, 110, 130), Color3(176, 132, 92)}},
      {"gym", {Color3(70, 72, 76), Color3(90, 90, 96)}},
  };
  const auto it = kFloorColours.find(room.type);
  const std::vector<Color3> wood = {Color3(170, 124, 82), Color3(140, 100, 64), Color3(196, 160, 116)};
  const std::vector<Color3>& options = it != kFloorColours.end() ? it->second : wood;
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
    const float y0 = floor_y - (kStoreyHeight - kCeilingHeight), y1 = floor_y, e = 0.02f;
    add_box(Eigen::AlignedBox3f(Eigen::Vector3f(s.x0 - e, y0, s.z0), Eigen::Vector3f(s.x0, y1, s.z1)), floor_colour, &floor);
    add_box(Eigen::AlignedBox3f(Eigen::Vector3f(s.x1, y0, s.z0), Eigen::Vector3f(s.x1 + e, y1, s.z1)), floor_colour, &floor);
    add_box(Eigen::AlignedBox3f(Eigen::Vector3f(s.x0, y0, s.z1), Eigen::Vector3f(s.x1, y1, s.z1 + e)), floor_colour, &floor);
  }
  add_instance(m::kFloor, "floor", std::move(floor), room.storey, room.index);
  add_instance(m::kCeiling, "ceiling", std::move(ceiling), room.storey, room.index);

  // a ceiling light
  Mesh light;
  const float cx = (room.rect.x0 + room.rect.x1) / 2, cz = (room.rect.z0 + room.rect.z1) / 2;
  add_cylinder(Eigen::Vector3f(cx, floor_y + kCeilingHeight - 0.08f, cz), 0.22f, 0.08f, 10,
               Color3(250, 246, 226), &light);
  add_instance(m::kLighting, "ceiling_lamp", std::move(light), room.storey, room.index);
}

void HouseBuilder::build_storey(int storey, const std::vector<Plan>& plans,
                                const std::vector<WallLine>& interior) {
  const float floor_y = static_cast<float>(storey) * kStoreyHeight;
  const size_t first_room = rooms_.size();
  for (const Plan& p : plans) {
    RoomState r;
    r.rect = p.rect;
    r.type = p.type;
    r.storey = storey;
    r.index = static_cast<int>(data_.rooms.size());
    data_.rooms.push_back(Room{p.type, storey,
                               Eigen::AlignedBox3f(Eigen::Vector3f(p.rect.x0, floor_y, p.rect.z0),
                                                   Eigen::Vector3f(p.rect.x1, floor_y + kCeilingHeight, p.rect.z1))});
    rooms_.push_back(std::move(r));
  }
  std::vector<RoomState*> rooms;
  for (size_t i = first_room; i < rooms_.size(); ++i) rooms.push_back(&rooms_[i]);

  // the stair and its landings are kept free on both storeys
  if (two_storeys_) {
    for (RoomState* r : rooms) {
      if (!stair_.inside(r->rect)) continue;
      r->keepout.push_back(stair_);
      const float foot = stair_up_x_ ? stair_.x0 : stair_.x1;
      const float head = stair_up_x_ ? stair_.x1 : stair_.x0;
      const float end = storey == 0 ? foot : head;
      const float dir = (storey == 0) == stair_up_x_ ? -1.0f : 1.0f;  // away from the stair
      const Rect landing{std::min(end, end + dir * kLanding), stair_.z0, std::max(end, end + dir * kLanding), stair_.z1};
      r->keepout.push_back(landing);
      r->portals.emplace_back(end + dir * 0.6f, (stair_.z0 + stair_.z1) / 2);
      if (storey == 1) {
        // along the open side of the stairwell too: the railing stands there
        r->keepout.push_back(Rect{stair_.x0, stair_.z1, stair_.x1, stair_.z1 + 0.3f});
      }
    }
  }

  // doors: adjacency between rooms, a random spanning tree, a few extra loops; bathrooms are
  // joined last and by one door only
  struct Edge { size_t a, b; WallLine line; float lo, hi; };
  std::vector<Edge> edges;
  for (size_t a = 0; a < rooms.size(); ++a) {
    for (size_t b = a + 1; b < rooms.size(); ++b) {
      const Rect &ra = rooms[a]->rect, &rb = rooms[b]->rect;
      constexpr float eps = 1e-3f;
      for (int k = 0; k < 2; ++k) {
        const Rect& p = k ? rb : ra;
        const Rect& q = k ? ra : rb;
        if (std::abs(p.x1 - q.x0) < eps) {
          const float lo = std::max(p.z0, q.z0), hi = std::min(p.z1, q.z1);
          if (hi - lo > kDoorWidth + 0.7f) edges.push_back({a, b, {false, p.x1, lo, hi, false}, lo, hi});
        }
        if (std::abs(p.z1 - q.z0) < eps) {
          const float lo = std::max(p.x0, q.x0), hi = std::min(p.x1, q.x1);
          if (hi - lo > kDoorWidth + 0.7f) edges.push_back({a, b, {true, p.z1, lo, hi, false}, lo, hi});
        }
      }
    }
  }
  for (size_t i = edges.size(); i > 1; --i) std::swap(edges[i - 1], edges[static_cast<size_t>(rng_.integer(0, static_cast<int>(i) - 1))]);
  auto is_bath = [&](size_t r) { return rooms[r]->type == "bathroom"; };
  std::stable_sort(edges.begin(), edges.end(), [&](const Edge& x, const Edge& y) {
    return (is_bath(x.a) || is_bath(x.b)) < (is_bath(y.a) || is_bath(y.b));
  });
  std::vector<size_t> parent(rooms.size());
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](size_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  std::vector<int> doors_of(rooms.size(), 0);
  struct Door { WallLine line; Opening opening; size_t a, b; };
  std::vector<Door> doors;
  auto try_door = [&](const Edge& e) {
    // a position whose swing stays clear of the stair and of the other doors' swings
    for (int attempt = 0; attempt < 24; ++attempt) {
      const float lo = e.lo + 0.35f + kDoorWidth / 2, hi = e.hi - 0.35f - kDoorWidth / 2;
      if (hi < lo) return false;
      const float c = rng_.uniform(lo, hi);
      const Rect swing = e.line.along_x
                             ? Rect{c - kDoorWidth / 2 - 0.15f, e.line.c - 0.8f, c + kDoorWidth / 2 + 0.15f, e.line.c + 0.8f}
                             : Rect{e.line.c - 0.8f, c - kDoorWidth / 2 - 0.15f, e.line.c + 0.8f, c + kDoorWidth / 2 + 0.15f};
      bool clear = true;
      for (RoomState* r : {rooms[e.a], rooms[e.b]}) {
        for (const Rect& k : r->keepout) clear = clear && !k.overlaps(swing);
      }
      if (!clear) continue;
      Opening o{c - kDoorWidth / 2, c + kDoorWidth / 2, 0, kDoorHeight, true};
      doors.push_back({e.line, o, e.a, e.b});
      for (size_t ri : {e.a, e.b}) {
        RoomState* r = rooms[ri];
        r->keepout.push_back(swing);
        // the door's portal: 0.45 m inside this room
        const Eigen::Vector2f centre = e.line.along_x ? Eigen::Vector2f(c, e.line.c) : Eigen::Vector2f(e.line.c, c);
        const Eigen::Vector2f mid((r->rect.x0 + r->rect.x1) / 2, (r->rect.z0 + r->rect.z1) / 2);
        Eigen::Vector2f inward = e.line.along_x ? Eigen::Vector2f(0, mid.y() > e.line.c ? 1.f : -1.f)
                                                : Eigen::Vector2f(mid.x() > e.line.c ? 1.f : -1.f, 0);
        r->portals.push_back(centre + 0.45f * inward);
        const int side = e.line.along_x ? (inward.y() > 0 ? 0 : 1) : (inward.x() > 0 ? 2 : 3);
        r->wall_spans.push_back({side, o.lo - 0.1f, o.hi + 0.1f, 0, kDoorHeight + 0.1f});
        ++doors_of[ri];
      }
      return true;
    }
    return false;
  };
  for (const Edge& e : edges) {
    if (find(e.a) == find(e.b)) continue;
    if ((is_bath(e.a) && doors_of[e.a] > 0) || (is_bath(e.b) && doors_of[e.b] > 0)) continue;
    if (try_door(e)) parent[find(e.a)] = find(e.b);
  }
  // a bathroom only reachable through another bathroom, or rooms left apart: join them anyway
  for (const Edge& e : edges) {
    if (find(e.a) != find(e.b) && try_door(e)) parent[find(e.a)] = find(e.b);
  }
  for (const Edge& e : edges) {
    if (find(e.a) == find(e.b) && !is_bath(e.a) && !is_bath(e.b) && rng_.chance(0.25)) {
      bool exists = false;
      for (const Door& d : doors) exists = exists || (d.a == e.a && d.b == e.b);
      if (!exists) try_door(e);
    }
  }
  for (size_t r = 0; r < rooms.size(); ++r) {
    if (find(r) != find(0)) throw Unconnected{};
  }

  // walls: the exterior, then every interior line, each with its openings
  const Rect& f = footprint_;
  std::vector<WallLine> lines = {{true, f.z0, f.x0, f.x1, true}, {true, f.z1, f.x0, f.x1, true},
                                 {false, f.x0, f.z0, f.z1, true}, {false, f.x1, f.z0, f.z1, true}};
  lines.insert(lines.end(), interior.begin(), interior.end());
  const Color3 wall_base = rng_.vary(Color3(222, 216, 204), 0.06f);
  for (const WallLine& line : lines) {
    std::vector<Opening> openings;
    for (const Door& d : doors) {
      if (d.line.along_x == line.along_x && std::abs(d.line.c - line.c) < 1e-3f &&
          d.opening.lo >= line.lo - 1e-3f && d.opening.hi <= line.hi + 1e-3f) {
        openings.push_back(d.opening);
      }
    }
    for (const Opening& o : openings) add_door_frame(line, o, floor_y, storey);
    if (line.exterior) {
      // windows: per room along this side, away from corners, the stair and each other
      for (RoomState* r : rooms) {
        const bool on = line.along_x ? (std::abs(r->rect.z0 - line.c) < 1e-3f || std::abs(r->rect.z1 - line.c) < 1e-3f)
                                     : (std::abs(r->rect.x0 - line.c) < 1e-3f || std::abs(r->rect.x1 - line.c) < 1e-3f);
        if (!on) continue;
        const float lo = line.along_x ? r->rect.x0 : r->rect.z0, hi = line.along_x ? r->rect.x1 : r->rect.z1;
        if (hi - lo < 2.2f || !rng_.chance(r->type == "hallway" ? 0.4 : 0.8)) continue;
        const float w = rng_.uniform(0.8f, std::min(1.8f, hi - lo - 1.2f));
        const float c = rng_.uniform(lo + 0.6f + w / 2, hi - 0.6f - w / 2);
        const Opening o{c - w / 2, c + w / 2, kWindowSill, kWindowTop, false};
        const Rect span = line.along_x ? Rect{o.lo, line.c - 0.3f, o.hi, line.c + 0.3f}
                                       : Rect{line.c - 0.3f, o.lo, line.c + 0.3f, o.hi};
        if (two_storeys_ && span.overlaps(stair_, 0.2f)) continue;
        openings.push_back(o);
        add_window_frame(line, o, floor_y, storey, r->index);
        const int side = line.along_x ? (std::abs(r->rect.z0 - line.c) < 1e-3f ? 0 : 1)
                                      : (std::abs(r->rect.x0 - line.c) < 1e-3f ? 2 : 3);
        r->wall_spans.push_back({side, o.lo - 0.05f, o.hi + 0.05f, kWindowSill, kWindowTop});
        if ((r->type == "living_room" || r->type == "bedroom") && rng_.chance(0.6)) {
          // curtains either side of the window
          Mesh curtain;
          const Color3 cc = rng_.vary(Color3(180, 150, 120), 0.25f);
          const float in = side == 0 || side == 2 ? 1.0f : -1.0f;
          const float d0 = line.c + in * (kWallThickness / 2 + 0.02f), d1 = d0 + in * 0.06f;
          for (float a : {o.lo - 0.3f, o.hi + 0.05f}) {
            if (line.along_x) {
              add_box(Eigen::AlignedBox3f(Eigen::Vector3f(a, floor_y + 0.3f, std::min(d0, d1)),
                                          Eigen::Vector3f(a + 0.25f, floor_y + 2.3f, std::max(d0, d1))), cc, &curtain);
            } else {
              add_box(Eigen::AlignedBox3f(Eigen::Vector3f(std::min(d0, d1), floor_y + 0.3f, a),
                                          Eigen::Vector3f(std::max(d0, d1), floor_y + 2.3f, a + 0.25f)), cc, &curtain);
            }
          }
          add_instance(m::kCurtain, "curtain", std::move(curtain), storey, r->index);
          r->wall_spans.push_back({side, o.lo - 0.35f, o.hi + 0.35f, 0.3f, 2.3f});
        }
      }
    }
    add_wall_line(line, openings, floor_y, storey, rng_.vary(wall_base, 0.03f));
  }

  for (RoomState* r : rooms) {
    add_floor_and_ceiling(*r, floor_y);
    furnish(r, floor_y);
  }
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
  const float y0 = kStoreyHeight, h = 1.0f, t = 0.05f;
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
  const float w = std::round(rng_.uniform(options_.min_width, options_.max_width) * 10) / 10;
  const float d = std::round(rng_.uniform(options_.min_depth, options_.max_depth) * 10) / 10;
  footprint_ = {-w / 2, -d / 2, w / 2, d / 2};
  two_storeys_ = rng_.chance(options_.two_storey_probability) &&
                 w >= kStairRun + 2 * kLanding + 0.6f;
  const int rooms = std::clamp(static_cast<int>(w * d / 13.0f), options_.min_rooms, options_.max_rooms);

  std::vector<WallLine> interior;
  std::vector<Plan> ground;
  std::vector<Plan> upper;
  if (two_storeys_) {
    // a stair hall along the front of the house, the same on both storeys
    const float hall = std::round(rng_.uniform(2.3f, 2.8f) * 10) / 10;
    const Rect hall_rect{footprint_.x0, footprint_.z0, footprint_.x1, footprint_.z0 + hall};
    const Rect rest{footprint_.x0, footprint_.z0 + hall, footprint_.x1, footprint_.z1};
    interior.push_back({true, rest.z0, rest.x0, rest.x1, false});
    ground = split_floor_plan(rest, std::max(3, rooms - 1), &interior);
    ground.insert(ground.begin(), Plan{hall_rect, "hallway"});
    stair_up_x_ = rng_.chance(0.5);
    const float run_lo = hall_rect.x0 + kWallThickness / 2 + kLanding + 0.1f;
    const float run_hi = hall_rect.x1 - kWallThickness / 2 - kLanding - 0.1f - kStairRun;
    const float x0 = rng_.uniform(run_lo, std::max(run_lo, run_hi));
    stair_ = {x0, hall_rect.z0 + kWallThickness / 2, x0 + kStairRun, hall_rect.z0 + kWallThickness / 2 + kStairWidth};
    upper = ground;
    for (size_t i = 1; i < upper.size(); ++i) upper[i].type.clear();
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

const std::vector<Want>& wants_of(const std::string& type) {
  static const std::map<std::string, std::vector<Want>> kWants = {
      {"bedroom", {{Kind::kBed, 1.0}, {Kind::kNightstand, 0.8, 2}, {Kind::kChestOfDrawers, 0.75},
                   {Kind::kWardrobe, 0.6}, {Kind::kPicture, 0.9, 2}, {Kind::kPlant, 0.4},
                   {Kind::kClothesPile, 0.35}, {Kind::kArmchair, 0.3}, {Kind::kTvCabinet, 0.25},
                   {Kind::kClothesRack, 0.25}, {Kind::kFloorLamp, 0.3}, {Kind::kDesk, 0.15}}},
      {"bathroom", {{Kind::kToilet, 1.0}, {Kind::kVanity, 1.0}, {Kind::kShower, 0.6},
                    {Kind::kBathtub, 0.6}, {Kind::kTowelRack, 1.0, 2}, {Kind::kWashingMachine, 0.2},
                    {Kind::kPlant, 0.2}, {Kind::kPicture, 0.3}}},
      {"kitchen", {{Kind::kKitchenCounter, 1.0, 2}, {Kind::kFridge, 0.9}, {Kind::kKitchenIsland, 0.45},
                   {Kind::kDiningSet, 0.3}, {Kind::kPlant, 0.4}, {Kind::kPicture, 0.3},
                   {Kind::kWashingMachine, 0.2}}},
      {"living_room", {{Kind::kSofa, 1.0}, {Kind::kCoffeeTable, 0.9}, {Kind::kTvCabinet, 0.9},
                       {Kind::kArmchair, 0.6, 2}, {Kind::kFireplace, 0.5}, {Kind::kBookshelf, 0.5},
                       {Kind::kPlant, 0.7, 2}, {Kind::kPicture, 0.9, 3}, {Kind::kFloorLamp, 0.5},
                       {Kind::kBench, 0.25}, {Kind::kDiningSet, 0.25}}},
      {"dining_room", {{Kind::kDiningSet, 1.0}, {Kind::kChestOfDrawers, 0.35}, {Kind::kPicture, 0.8, 2},
                       {Kind::kPlant, 0.6}, {Kind::kBookshelf, 0.2}, {Kind::kFireplace, 0.15}}},
      {"office", {{Kind::kDesk, 1.0}, {Kind::kBookshelf, 0.8, 2}, {Kind::kArmchair, 0.4},
                  {Kind::kPlant, 0.5}, {Kind::kPicture, 0.6}, {Kind::kWardrobe, 0.25},
                  {Kind::kSofa, 0.2}, {Kind::kTvCabinet, 0.15}}},
      {"gym", {{Kind::kTreadmill, 0.8}, {Kind::kWeightBench, 0.8}, {Kind::kDumbbellRack, 0.7},
               {Kind::kExerciseBike, 0.6}, {Kind::kTowelRack, 0.5}, {Kind::kBench, 0.4},
               {Kind::kTvCabinet, 0.3}, {Kind::kPlant, 0.2}, {Kind::kPicture, 0.2}}},
      {"hallway", {{Kind::kPicture, 0.8, 2}, {Kind::kPlant, 0.6}, {Kind::kBench, 0.5},
                   {Kind::kChestOfDrawers, 0.4}, {Kind::kClothesRack, 0.4}, {Kind::kBookshelf, 0.2}}},
  };
  static const std::vector<Want> kNone;
  const auto it = kWants.find(type);
  return it == kWants.end() ? kNone : it->second;
}

void HouseBuilder::furnish(RoomState* room, float floor_y) {
  for (const Want& want : wants_of(room->type)) {
    for (int k = 0; k < want.count; ++k) {
      // later copies are less likely than the first
      if (!rng_.chance(want.probability * (k == 0 ? 1.0 : 0.6))) continue;
      place(room, want.kind, floor_y);
    }
  }
  if (room->type == "bathroom") {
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
  constexpr float cell = 0.1f, grow = 0.28f;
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
  constexpr size_t kMaxPocketCells = 30;
  for (size_t start = 0; start < blocked.size(); ++start) {
    if (blocked[start] || seen[start]) continue;
    if (flood(static_cast<int>(start)) > kMaxPocketCells) return false;
  }
  return true;
}

bool HouseBuilder::place(RoomState* room, Kind kind, float floor_y) {
  const Group g = house::make(kind, &rng_);
  const Rect inner = room->rect.inset(kWallThickness / 2 + 0.02f);
  for (int attempt = 0; attempt < 40; ++attempt) {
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
      if (inner.w() < 2 * hx + 0.6f || inner.d() < 2 * hz + 0.6f) continue;
      centre = {rng_.uniform(inner.x0 + hx + 0.3f, inner.x1 - hx - 0.3f),
                rng_.uniform(inner.z0 + hz + 0.3f, inner.z1 - hz - 0.3f)};
    }
    const float hx = quarter % 2 ? g.half_z : g.half_x, hz = quarter % 2 ? g.half_x : g.half_z;
    // the front of the object, where an agent would stand to see it
    const Eigen::Vector3f front3 = rotate_quarter(Eigen::Vector3f(0, 0, 1), quarter);
    const Eigen::Vector2f front(front3.x(), front3.z());
    // a hanging object's origin is on the wall's face; its footprint lies in front of it
    const Eigen::Vector2f fc = g.wall_mounted ? Eigen::Vector2f(centre + g.half_z * front) : centre;
    const Rect fp{fc.x() - hx, fc.y() - hz, fc.x() + hx, fc.y() + hz};
    if (!fp.inside(room->rect.inset(kWallThickness / 2))) continue;
    const float reach = (quarter % 2 ? hx : hz) + 0.5f;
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
      const Rect before = side == 0 ? Rect{fp.x0, fp.z0, fp.x1, fp.z0 + 0.8f}
                          : side == 1 ? Rect{fp.x0, fp.z1 - 0.8f, fp.x1, fp.z1}
                          : side == 2 ? Rect{fp.x0, fp.z0, fp.x0 + 0.8f, fp.z1}
                                      : Rect{fp.x1 - 0.8f, fp.z0, fp.x1, fp.z1};
      for (size_t k = 0; k < room->footprints.size(); ++k) {
        if (room->heights[k] > bottom - 0.3f && room->footprints[k].overlaps(before)) clear = false;
      }
      for (const Rect& k : room->keepout) clear = clear && !(k.overlaps(fp) && bottom < kDoorHeight + 0.1f && k.overlaps(before));
      if (!clear) continue;
      room->wall_spans.push_back({side, lo, hi, bottom, top});
      emit(g, Eigen::Vector3f(centre.x(), floor_y + g.mount_height, centre.y()), quarter, room->storey, room->index);
      return true;
    }

    bool clear = true;
    for (const Rect& k : room->keepout) clear = clear && !k.overlaps(fp);
    for (const Rect& o : room->footprints) clear = clear && !o.overlaps(fp, 0.08f);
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
      HouseBuilder builder(seed ^ (attempt * 0xD1B54A32D192ED03ull), options);
      SceneData data = builder.build();
      data.name = house_name(seed);
      return data;
    } catch (const Unconnected&) {
      ONAV_CHECK_MSG(attempt < 64, house_name(seed) + ": no connected floor plan in 64 draws");
    }
  }
}

std::string house_name(uint64_t seed) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "onav-house-%06llu", static_cast<unsigned long long>(seed));
  return buf;
}

}  // namespace onav::sim
