#include "server/sim/house_shapes.h"

#include <algorithm>
#include <cmath>

#include "common/check.h"
#include "common/categories.h"
#include "common/random.h"
#include "server/sim/shapes.h"

namespace onav::sim::house {

uint64_t Rng::next() { return splitmix64(&state_); }

double Rng::unit() { return uniform01(next()); }

float Rng::uniform(float lo, float hi) {
  return lo + static_cast<float>(unit()) * (hi - lo);
}

int Rng::integer(int lo, int hi) {
  ONAV_CHECK(hi >= lo);
  return lo + static_cast<int>(next() % static_cast<uint64_t>(hi - lo + 1));
}

bool Rng::chance(double p) { return unit() < p; }

Color3 Rng::vary(const Color3& base, float amount) {
  const float common = uniform(1 - amount, 1 + amount);
  Color3 c;
  for (int i = 0; i < 3; ++i) {
    const float jitter = uniform(1 - amount / 3, 1 + amount / 3);
    c[i] = static_cast<uint8_t>(std::clamp(static_cast<float>(base[i]) * common * jitter, 0.f, 255.f));
  }
  return c;
}

namespace {

namespace m = onav::mpcat40;

const Color3 kWood(140, 98, 60), kLightWood(196, 158, 108), kDarkWood(92, 62, 40),
    kWhite(232, 232, 226), kPorcelain(246, 246, 244), kMetal(165, 168, 172), kBlack(32, 32, 34),
    kScreen(24, 34, 58), kFabricBlue(68, 92, 146), kFabricGrey(122, 122, 128),
    kFabricRed(158, 56, 48), kFabricGreen(84, 124, 82), kLeaf(58, 132, 52),
    kTerracotta(174, 92, 60), kStone(176, 168, 156), kGlass(170, 196, 210), kMirror(196, 214, 226),
    kRubber(44, 44, 48), kCream(236, 226, 200);

const Color3& pick(Rng* rng, std::initializer_list<const Color3*> colours) {
  const int i = rng->integer(0, static_cast<int>(colours.size()) - 1);
  return **(colours.begin() + i);
}

// an axis-aligned box in the local frame, from two corners
void box(Mesh* mesh, float x0, float y0, float z0, float x1, float y1, float z1,
         const Color3& color) {
  add_box(Eigen::AlignedBox3f(Eigen::Vector3f(std::min(x0, x1), std::min(y0, y1), std::min(z0, z1)),
                              Eigen::Vector3f(std::max(x0, x1), std::max(y0, y1), std::max(z0, z1))),
          color, mesh);
}

void cylinder(Mesh* mesh, float x, float y, float z, float r, float h, int segments,
              const Color3& color) {
  add_cylinder(Eigen::Vector3f(x, y, z), r, h, segments, color, mesh);
}

Item& add_item(Group* g, int category, const char* raw) {
  g->items.push_back(Item{category, raw, {}});
  return g->items.back();
}

// four legs under a rectangle [x0,x1] x [z0,z1], each `t` thick, up to `h`
void legs(Mesh* mesh, float x0, float z0, float x1, float z1, float t, float h, const Color3& c) {
  for (float x : {x0, x1 - t}) {
    for (float z : {z0, z1 - t}) box(mesh, x, 0, z, x + t, h, z + t, c);
  }
}

// a simple chair facing +z, centred on (cx, cz), turned by 180 deg when `flip`
void chair(Mesh* mesh, float cx, float cz, bool flip, const Color3& frame, const Color3& seat) {
  const float s = 0.22f, h = 0.45f, t = 0.04f;
  legs(mesh, cx - s, cz - s, cx + s, cz + s, t, h - 0.04f, frame);
  box(mesh, cx - s, h - 0.04f, cz - s, cx + s, h, cz + s, seat);
  const float bz = flip ? cz + s - t : cz - s;
  box(mesh, cx - s, h, bz, cx + s, h + 0.45f, bz + t, frame);
}

void pillow(Mesh* mesh, float cx, float y, float cz, float w, float h, float d, const Color3& c) {
  box(mesh, cx - w / 2, y, cz - d / 2, cx + w / 2, y + h, cz + d / 2, c);
}

Group bed(Rng* rng) {
  Group g;
  const bool dbl = rng->chance(0.6);
  const float w = dbl ? rng->uniform(1.4f, 1.8f) : rng->uniform(0.9f, 1.05f);
  const float l = rng->uniform(1.95f, 2.1f);
  const Color3 frame = rng->vary(pick(rng, {&kWood, &kLightWood, &kDarkWood, &kWhite}));
  const Color3 sheet = rng->vary(pick(rng, {&kWhite, &kCream, &kFabricBlue, &kFabricGrey}));
  Item& b = add_item(&g, m::kBed, "bed");
  box(&b.mesh, -w / 2, 0, -l / 2, w / 2, 0.3f, l / 2, frame);
  box(&b.mesh, -w / 2 + 0.03f, 0.3f, -l / 2 + 0.06f, w / 2 - 0.03f, 0.52f, l / 2 - 0.03f, sheet);
  box(&b.mesh, -w / 2, 0, -l / 2, w / 2, rng->uniform(0.9f, 1.2f), -l / 2 + 0.06f, frame);
  // a duvet over the foot of the bed
  const Color3 duvet = rng->vary(pick(rng, {&kFabricBlue, &kFabricRed, &kFabricGreen, &kCream}));
  box(&b.mesh, -w / 2 + 0.01f, 0.52f, -l / 2 + 0.7f, w / 2 - 0.01f, 0.58f, l / 2 - 0.01f, duvet);
  const int pillows = dbl ? 2 : 1;
  const Color3 pc = rng->vary(kWhite, 0.05f);
  for (int i = 0; i < pillows; ++i) {
    const float cx = pillows == 1 ? 0 : (i == 0 ? -w / 4 : w / 4);
    Item& p = add_item(&g, m::kCushion, "pillow");
    pillow(&p.mesh, cx, 0.52f, -l / 2 + 0.3f, std::min(0.6f, w / 2 - 0.1f), 0.14f, 0.38f, pc);
  }
  if (rng->chance(0.45)) {
    Item& c = add_item(&g, m::kClothes, "clothes");
    const Color3 cc = rng->vary(pick(rng, {&kFabricRed, &kFabricBlue, &kFabricGreen, &kBlack}), 0.2f);
    box(&c.mesh, -0.25f, 0.58f, 0.3f, 0.2f, 0.66f, 0.75f, cc);
    box(&c.mesh, -0.1f, 0.66f, 0.4f, 0.25f, 0.71f, 0.7f, rng->vary(cc, 0.3f));
  }
  g.half_x = w / 2;
  g.half_z = l / 2;
  return g;
}

Group chest_of_drawers(Rng* rng, bool nightstand) {
  Group g;
  const float w = nightstand ? rng->uniform(0.4f, 0.5f) : rng->uniform(0.8f, 1.2f);
  const float d = nightstand ? 0.4f : rng->uniform(0.45f, 0.5f);
  const float h = nightstand ? rng->uniform(0.5f, 0.6f) : rng->uniform(0.8f, 1.1f);
  const Color3 body = rng->vary(pick(rng, {&kWood, &kLightWood, &kDarkWood, &kWhite}));
  Item& c = add_item(&g, m::kChestOfDrawers, nightstand ? "nightstand" : "chest_of_drawers");
  box(&c.mesh, -w / 2, 0.05f, -d / 2, w / 2, h, d / 2, body);
  box(&c.mesh, -w / 2 + 0.03f, 0, -d / 2 + 0.03f, w / 2 - 0.03f, 0.05f, d / 2 - 0.03f, body);
  const int drawers = nightstand ? 2 : rng->integer(3, 4);
  const float dh = (h - 0.1f) / static_cast<float>(drawers);
  const Color3 front = rng->vary(body, 0.08f);
  for (int i = 0; i < drawers; ++i) {
    const float y0 = 0.08f + dh * static_cast<float>(i);
    box(&c.mesh, -w / 2 + 0.03f, y0, d / 2, w / 2 - 0.03f, y0 + dh - 0.03f, d / 2 + 0.015f, front);
    box(&c.mesh, -0.06f, y0 + dh / 2 - 0.03f, d / 2 + 0.015f, 0.06f, y0 + dh / 2, d / 2 + 0.035f,
        kMetal);
  }
  if (nightstand && rng->chance(0.7)) {
    Item& lamp = add_item(&g, m::kLighting, "table_lamp");
    cylinder(&lamp.mesh, 0, h, 0, 0.07f, 0.03f, 8, kMetal);
    cylinder(&lamp.mesh, 0, h + 0.03f, 0, 0.015f, 0.22f, 6, kMetal);
    cylinder(&lamp.mesh, 0, h + 0.2f, 0, 0.13f, 0.18f, 10, rng->vary(kCream, 0.05f));
  }
  g.half_x = w / 2;
  g.half_z = d / 2 + 0.04f;
  return g;
}

Group wardrobe(Rng* rng) {
  Group g;
  const float w = rng->uniform(1.0f, 1.6f), d = 0.6f, h = rng->uniform(1.9f, 2.2f);
  const Color3 body = rng->vary(pick(rng, {&kWood, &kLightWood, &kWhite, &kDarkWood}));
  Item& c = add_item(&g, m::kCabinet, "wardrobe");
  box(&c.mesh, -w / 2, 0, -d / 2, w / 2, h, d / 2, body);
  const Color3 door = rng->vary(body, 0.06f);
  box(&c.mesh, -w / 2 + 0.02f, 0.05f, d / 2, -0.01f, h - 0.03f, d / 2 + 0.02f, door);
  box(&c.mesh, 0.01f, 0.05f, d / 2, w / 2 - 0.02f, h - 0.03f, d / 2 + 0.02f, door);
  for (float x : {-0.06f, 0.04f}) box(&c.mesh, x, h * 0.45f, d / 2 + 0.02f, x + 0.02f, h * 0.6f, d / 2 + 0.05f, kMetal);
  g.half_x = w / 2;
  g.half_z = d / 2 + 0.05f;
  return g;
}

Group clothes_pile(Rng* rng) {
  Group g;
  Item& c = add_item(&g, m::kClothes, "clothes");
  const int n = rng->integer(2, 4);
  for (int i = 0; i < n; ++i) {
    const float x = rng->uniform(-0.15f, 0.15f), z = rng->uniform(-0.12f, 0.12f);
    const float y = 0.05f * static_cast<float>(i);
    const Color3 cc = rng->vary(pick(rng, {&kFabricRed, &kFabricBlue, &kFabricGreen, &kBlack, &kCream}), 0.2f);
    add_box(Eigen::Vector3f(x, y + 0.03f, z), Eigen::Vector3f(0.2f, 0.03f, 0.16f),
            rng->uniform(-0.6f, 0.6f), cc, &c.mesh);
  }
  g.half_x = 0.35f;
  g.half_z = 0.32f;
  g.against_wall = false;
  g.height = 0.25f;
  return g;
}

Group sofa(Rng* rng) {
  Group g;
  const float w = rng->uniform(1.8f, 2.4f), d = rng->uniform(0.85f, 0.95f);
  const Color3 fabric = rng->vary(pick(rng, {&kFabricBlue, &kFabricGrey, &kFabricRed, &kFabricGreen, &kCream}));
  Item& s = add_item(&g, m::kSofa, "sofa");
  const float arm = 0.18f;
  box(&s.mesh, -w / 2, 0.08f, -d / 2, w / 2, 0.42f, d / 2, fabric);                  // seat
  box(&s.mesh, -w / 2, 0.08f, -d / 2, w / 2, 0.85f, -d / 2 + 0.2f, rng->vary(fabric, 0.05f));  // back
  box(&s.mesh, -w / 2, 0.08f, -d / 2, -w / 2 + arm, 0.62f, d / 2, fabric);            // arms
  box(&s.mesh, w / 2 - arm, 0.08f, -d / 2, w / 2, 0.62f, d / 2, fabric);
  for (float x : {-w / 2 + 0.05f, w / 2 - 0.1f}) {
    for (float z : {-d / 2 + 0.05f, d / 2 - 0.1f}) box(&s.mesh, x, 0, z, x + 0.05f, 0.08f, z + 0.05f, kDarkWood);
  }
  const int cushions = rng->integer(2, 3);
  const Color3 cc = rng->vary(pick(rng, {&kCream, &kFabricRed, &kFabricGreen, &kWhite, &kFabricBlue}), 0.15f);
  const float span = w - 2 * arm;
  for (int i = 0; i < cushions; ++i) {
    const float cx = -span / 2 + span * (static_cast<float>(i) + 0.5f) / static_cast<float>(cushions);
    Item& c = add_item(&g, m::kCushion, "cushion");
    add_box(Eigen::Vector3f(cx, 0.62f, -d / 2 + 0.3f), Eigen::Vector3f(0.2f, 0.2f, 0.07f),
            rng->uniform(-0.15f, 0.15f), cc, &c.mesh);
  }
  g.half_x = w / 2;
  g.half_z = d / 2;
  return g;
}

Group armchair(Rng* rng) {
  Group g;
  const float w = rng->uniform(0.75f, 0.9f), d = rng->uniform(0.75f, 0.85f);
  const Color3 fabric = rng->vary(pick(rng, {&kFabricBlue, &kFabricGrey, &kFabricRed, &kFabricGreen, &kCream}));
  Item& s = add_item(&g, m::kChair, "armchair");
  box(&s.mesh, -w / 2, 0.1f, -d / 2, w / 2, 0.42f, d / 2, fabric);
  box(&s.mesh, -w / 2, 0.1f, -d / 2, w / 2, 0.95f, -d / 2 + 0.16f, fabric);
  box(&s.mesh, -w / 2, 0.1f, -d / 2, -w / 2 + 0.14f, 0.62f, d / 2, rng->vary(fabric, 0.05f));
  box(&s.mesh, w / 2 - 0.14f, 0.1f, -d / 2, w / 2, 0.62f, d / 2, rng->vary(fabric, 0.05f));
  legs(&s.mesh, -w / 2 + 0.04f, -d / 2 + 0.04f, w / 2 - 0.04f, d / 2 - 0.04f, 0.04f, 0.1f, kDarkWood);
  g.half_x = w / 2;
  g.half_z = d / 2;
  g.against_wall = rng->chance(0.5);
  return g;
}

Group coffee_table(Rng* rng) {
  Group g;
  const float w = rng->uniform(0.9f, 1.2f), d = rng->uniform(0.5f, 0.65f), h = rng->uniform(0.38f, 0.45f);
  const Color3 c = rng->vary(pick(rng, {&kWood, &kLightWood, &kDarkWood, &kBlack}));
  Item& t = add_item(&g, m::kTable, "coffee_table");
  box(&t.mesh, -w / 2, h - 0.04f, -d / 2, w / 2, h, d / 2, c);
  legs(&t.mesh, -w / 2 + 0.03f, -d / 2 + 0.03f, w / 2 - 0.03f, d / 2 - 0.03f, 0.05f, h - 0.04f, c);
  if (rng->chance(0.6)) {
    Item& o = add_item(&g, m::kObjects, "books");
    const Color3 b = rng->vary(pick(rng, {&kFabricRed, &kFabricBlue, &kFabricGreen}), 0.2f);
    box(&o.mesh, -0.15f, h, -0.1f, 0.1f, h + 0.06f, 0.1f, b);
  }
  g.half_x = w / 2;
  g.half_z = d / 2;
  g.against_wall = false;
  return g;
}

Group tv_cabinet(Rng* rng) {
  Group g;
  const float w = rng->uniform(1.3f, 1.8f), d = 0.45f, h = rng->uniform(0.45f, 0.6f);
  const Color3 body = rng->vary(pick(rng, {&kWood, &kLightWood, &kDarkWood, &kWhite, &kBlack}));
  Item& c = add_item(&g, m::kCabinet, "tv_stand");
  box(&c.mesh, -w / 2, 0.04f, -d / 2, w / 2, h, d / 2, body);
  box(&c.mesh, -w / 2 + 0.02f, 0.08f, d / 2, -0.01f, h - 0.04f, d / 2 + 0.015f, rng->vary(body, 0.06f));
  box(&c.mesh, 0.01f, 0.08f, d / 2, w / 2 - 0.02f, h - 0.04f, d / 2 + 0.015f, rng->vary(body, 0.06f));
  Item& tv = add_item(&g, m::kTvMonitor, "tv");
  const float tw = std::min(w - 0.1f, rng->uniform(0.95f, 1.35f)), th = tw * 0.58f;
  box(&tv.mesh, -0.15f, h, -0.12f, 0.15f, h + 0.02f, 0.05f, kBlack);
  box(&tv.mesh, -0.03f, h + 0.02f, -0.06f, 0.03f, h + 0.1f, -0.02f, kBlack);
  box(&tv.mesh, -tw / 2, h + 0.08f, -0.07f, tw / 2, h + 0.08f + th, -0.02f, kBlack);
  box(&tv.mesh, -tw / 2 + 0.02f, h + 0.1f, -0.02f, tw / 2 - 0.02f, h + 0.06f + th, -0.015f, kScreen);
  g.half_x = w / 2;
  g.half_z = d / 2 + 0.02f;
  return g;
}

Group fireplace(Rng* rng) {
  Group g;
  const float w = rng->uniform(1.4f, 1.8f), d = rng->uniform(0.4f, 0.5f), h = rng->uniform(1.05f, 1.2f);
  const Color3 stone = rng->vary(pick(rng, {&kStone, &kWhite, &kTerracotta}), 0.08f);
  Item& f = add_item(&g, m::kFireplace, "fireplace");
  const float ow = w * 0.55f, oh = h * 0.55f;
  box(&f.mesh, -w / 2, 0, -d / 2, -ow / 2, h, d / 2, stone);
  box(&f.mesh, ow / 2, 0, -d / 2, w / 2, h, d / 2, stone);
  box(&f.mesh, -ow / 2, oh, -d / 2, ow / 2, h, d / 2, stone);
  box(&f.mesh, -ow / 2, 0, -d / 2, ow / 2, oh, d / 2 - 0.25f, kBlack);      // firebox
  box(&f.mesh, -ow / 2, 0, d / 2 - 0.25f, ow / 2, 0.06f, d / 2 + 0.15f, rng->vary(kStone, 0.1f));  // hearth
  box(&f.mesh, -w / 2 - 0.05f, h, -d / 2, w / 2 + 0.05f, h + 0.06f, d / 2 + 0.05f, kDarkWood);      // mantel
  box(&f.mesh, -0.2f, 0.06f, d / 2 - 0.22f, 0.2f, 0.14f, d / 2 - 0.12f, Color3(120, 70, 40));      // logs
  g.half_x = w / 2 + 0.05f;
  g.half_z = d / 2 + 0.15f;
  return g;
}

Group bookshelf(Rng* rng) {
  Group g;
  const float w = rng->uniform(0.8f, 1.2f), d = 0.35f, h = rng->uniform(1.7f, 2.0f);
  const Color3 c = rng->vary(pick(rng, {&kWood, &kLightWood, &kWhite, &kDarkWood}));
  Item& s = add_item(&g, m::kShelving, "bookshelf");
  box(&s.mesh, -w / 2, 0, -d / 2, -w / 2 + 0.03f, h, d / 2, c);
  box(&s.mesh, w / 2 - 0.03f, 0, -d / 2, w / 2, h, d / 2, c);
  box(&s.mesh, -w / 2, 0, -d / 2, w / 2, h, -d / 2 + 0.02f, c);
  const int shelves = 5;
  for (int i = 0; i < shelves; ++i) {
    const float y = h * static_cast<float>(i) / static_cast<float>(shelves - 1);
    box(&s.mesh, -w / 2, std::min(y, h - 0.03f), -d / 2, w / 2, std::min(y, h - 0.03f) + 0.03f, d / 2, c);
    if (i == shelves - 1) break;
    // a run of books on the shelf
    float x = -w / 2 + 0.05f;
    while (x < w / 2 - 0.12f) {
      const float bw = rng->uniform(0.03f, 0.07f), bh = rng->uniform(0.18f, 0.3f);
      const Color3 b = rng->vary(pick(rng, {&kFabricRed, &kFabricBlue, &kFabricGreen, &kCream, &kBlack}), 0.2f);
      box(&s.mesh, x, y + 0.03f, -d / 2 + 0.04f, x + bw, y + 0.03f + bh, d / 2 - 0.05f, b);
      x += bw + rng->uniform(0.0f, 0.04f);
      if (rng->chance(0.15)) x += 0.12f;
    }
  }
  g.half_x = w / 2;
  g.half_z = d / 2;
  return g;
}

Group bench(Rng* rng) {
  Group g;
  const float w = rng->uniform(1.0f, 1.5f), d = rng->uniform(0.35f, 0.45f);
  const Color3 c = rng->vary(pick(rng, {&kWood, &kLightWood, &kDarkWood, &kFabricGrey}));
  Item& b = add_item(&g, m::kSeating, "bench");
  box(&b.mesh, -w / 2, 0.38f, -d / 2, w / 2, 0.46f, d / 2, c);
  for (float x : {-w / 2 + 0.04f, w / 2 - 0.1f}) box(&b.mesh, x, 0, -d / 2 + 0.03f, x + 0.06f, 0.38f, d / 2 - 0.03f, c);
  g.half_x = w / 2;
  g.half_z = d / 2;
  return g;
}

Group dining_set(Rng* rng) {
  Group g;
  const float w = rng->uniform(1.3f, 1.9f), d = rng->uniform(0.8f, 1.0f), h = 0.75f;
  const Color3 wood = rng->vary(pick(rng, {&kWood, &kLightWood, &kDarkWood, &kWhite}));
  Item& t = add_item(&g, m::kTable, "dining_table");
  box(&t.mesh, -w / 2, h - 0.04f, -d / 2, w / 2, h, d / 2, wood);
  legs(&t.mesh, -w / 2 + 0.04f, -d / 2 + 0.04f, w / 2 - 0.04f, d / 2 - 0.04f, 0.06f, h - 0.04f, wood);
  const Color3 seat = rng->vary(pick(rng, {&kFabricGrey, &kFabricRed, &kFabricBlue, &kCream}));
  const int per_side = w > 1.6f ? 3 : 2;
  for (int side = 0; side < 2; ++side) {
    for (int i = 0; i < per_side; ++i) {
      const float cx = -w / 2 + w * (static_cast<float>(i) + 0.5f) / static_cast<float>(per_side);
      const float cz = side == 0 ? -d / 2 - 0.1f : d / 2 + 0.1f;
      Item& c = add_item(&g, m::kChair, "dining_chair");
      // chairs face the table: the back is away from it
      chair(&c.mesh, cx, cz, side == 1, wood, seat);
    }
  }
  if (rng->chance(0.5)) {
    Item& p = add_item(&g, m::kPlant, "table_plant");
    cylinder(&p.mesh, 0, h, 0, 0.07f, 0.14f, 8, kTerracotta);
    add_box(Eigen::Vector3f(0, h + 0.22f, 0), Eigen::Vector3f(0.1f, 0.1f, 0.1f), 0.4f, kLeaf, &p.mesh);
  }
  g.half_x = w / 2 + 0.05f;
  g.half_z = d / 2 + 0.4f;
  g.against_wall = false;
  return g;
}

// base cabinets with a counter top, a sink and a hob; upper cabinets on the wall
Group kitchen_counter(Rng* rng, float length) {
  Group g;
  const float d = 0.6f, h = 0.9f;
  const Color3 body = rng->vary(pick(rng, {&kWhite, &kLightWood, &kWood, &kFabricGrey, &kFabricGreen}), 0.06f);
  const Color3 top = rng->vary(pick(rng, {&kStone, &kBlack, &kWhite, &kDarkWood}), 0.06f);
  Item& cab = add_item(&g, m::kCabinet, "kitchen_cabinet");
  box(&cab.mesh, -length / 2, 0.1f, -d / 2, length / 2, h - 0.04f, d / 2 - 0.02f, body);
  box(&cab.mesh, -length / 2 + 0.02f, 0, -d / 2, length / 2 - 0.02f, 0.1f, d / 2 - 0.08f, kBlack);
  const int doors = std::max(2, static_cast<int>(length / 0.6f));
  const float dw = length / static_cast<float>(doors);
  for (int i = 0; i < doors; ++i) {
    const float x0 = -length / 2 + dw * static_cast<float>(i);
    box(&cab.mesh, x0 + 0.01f, 0.12f, d / 2 - 0.02f, x0 + dw - 0.01f, h - 0.06f, d / 2, rng->vary(body, 0.03f));
    box(&cab.mesh, x0 + dw / 2 - 0.05f, h - 0.14f, d / 2, x0 + dw / 2 + 0.05f, h - 0.12f, d / 2 + 0.02f, kMetal);
  }
  Item& counter = add_item(&g, m::kCounter, "kitchen_counter");
  box(&counter.mesh, -length / 2, h - 0.04f, -d / 2, length / 2, h, d / 2 + 0.02f, top);
  // the sink in one half, the hob in the other
  const float sx = rng->uniform(-length / 4, -length / 8);
  Item& sink = add_item(&g, m::kSink, "kitchen_sink");
  box(&sink.mesh, sx - 0.3f, h, -0.2f, sx + 0.3f, h + 0.02f, 0.22f, kMetal);
  box(&sink.mesh, sx - 0.25f, h + 0.02f, -0.15f, sx + 0.25f, h + 0.021f, 0.17f, Color3(90, 92, 96));
  box(&sink.mesh, sx - 0.02f, h, -0.27f, sx + 0.02f, h + 0.3f, -0.23f, kMetal);
  box(&sink.mesh, sx - 0.02f, h + 0.26f, -0.27f, sx + 0.02f, h + 0.3f, -0.08f, kMetal);
  const float hx = rng->uniform(length / 8, length / 4);
  Item& hob = add_item(&g, m::kAppliances, "stove");
  box(&hob.mesh, hx - 0.3f, h, -0.25f, hx + 0.3f, h + 0.015f, 0.25f, kBlack);
  for (float bx : {-0.14f, 0.14f}) {
    for (float bz : {-0.12f, 0.12f}) cylinder(&hob.mesh, hx + bx, h + 0.015f, bz, 0.09f, 0.008f, 8, Color3(60, 60, 62));
  }
  box(&hob.mesh, hx - 0.3f, 0.15f, d / 2, hx + 0.3f, h - 0.1f, d / 2 + 0.01f, Color3(50, 50, 52));
  if (length > 1.6f && rng->chance(0.8)) {
    Item& upper = add_item(&g, m::kCabinet, "wall_cabinet");
    box(&upper.mesh, -length / 2, 1.45f, -d / 2, length / 2, 2.15f, -d / 2 + 0.35f, body);
    for (int i = 0; i < doors; ++i) {
      const float x0 = -length / 2 + dw * static_cast<float>(i);
      box(&upper.mesh, x0 + 0.01f, 1.47f, -d / 2 + 0.35f, x0 + dw - 0.01f, 2.13f, -d / 2 + 0.37f, rng->vary(body, 0.03f));
    }
  }
  g.half_x = length / 2;
  g.half_z = d / 2 + 0.02f;
  return g;
}

Group fridge(Rng* rng) {
  Group g;
  const float w = rng->uniform(0.6f, 0.8f), d = 0.7f, h = rng->uniform(1.7f, 1.9f);
  const Color3 c = rng->vary(pick(rng, {&kWhite, &kMetal, &kBlack}), 0.04f);
  Item& f = add_item(&g, m::kAppliances, "refrigerator");
  box(&f.mesh, -w / 2, 0, -d / 2, w / 2, h, d / 2, c);
  box(&f.mesh, -w / 2 + 0.01f, h * 0.62f, d / 2, w / 2 - 0.01f, h * 0.625f, d / 2 + 0.005f, kBlack);
  box(&f.mesh, w / 2 - 0.08f, h * 0.3f, d / 2, w / 2 - 0.06f, h * 0.55f, d / 2 + 0.04f, kMetal);
  box(&f.mesh, w / 2 - 0.08f, h * 0.68f, d / 2, w / 2 - 0.06f, h * 0.85f, d / 2 + 0.04f, kMetal);
  g.half_x = w / 2;
  g.half_z = d / 2 + 0.04f;
  return g;
}

Group kitchen_island(Rng* rng) {
  Group g;
  const float w = rng->uniform(1.2f, 1.8f), d = rng->uniform(0.7f, 0.9f), h = 0.9f;
  const Color3 body = rng->vary(pick(rng, {&kWhite, &kLightWood, &kWood, &kFabricGrey}), 0.06f);
  Item& cab = add_item(&g, m::kCabinet, "island_cabinet");
  box(&cab.mesh, -w / 2 + 0.05f, 0, -d / 2, w / 2 - 0.05f, h - 0.04f, d / 2 - 0.25f, body);
  Item& counter = add_item(&g, m::kCounter, "kitchen_island");
  box(&counter.mesh, -w / 2, h - 0.04f, -d / 2, w / 2, h, d / 2, rng->vary(kStone, 0.08f));
  const int stools = w > 1.5f ? 3 : 2;
  const Color3 sc = rng->vary(pick(rng, {&kBlack, &kWood, &kMetal, &kFabricRed}));
  for (int i = 0; i < stools; ++i) {
    const float cx = -w / 2 + w * (static_cast<float>(i) + 0.5f) / static_cast<float>(stools);
    Item& s = add_item(&g, m::kStool, "bar_stool");
    cylinder(&s.mesh, cx, 0, d / 2 + 0.25f, 0.17f, 0.03f, 8, sc);
    cylinder(&s.mesh, cx, 0.03f, d / 2 + 0.25f, 0.025f, 0.6f, 6, kMetal);
    cylinder(&s.mesh, cx, 0.63f, d / 2 + 0.25f, 0.18f, 0.05f, 10, sc);
  }
  g.half_x = w / 2;
  g.half_z = d / 2 + 0.45f;
  g.against_wall = false;
  return g;
}

Group toilet(Rng* rng) {
  Group g;
  const Color3 c = rng->vary(kPorcelain, 0.03f);
  Item& t = add_item(&g, m::kToilet, "toilet");
  box(&t.mesh, -0.2f, 0.4f, -0.35f, 0.2f, 0.78f, -0.17f, c);                // tank
  box(&t.mesh, -0.1f, 0, -0.2f, 0.1f, 0.3f, 0.05f, c);                      // pedestal
  cylinder(&t.mesh, 0, 0.25f, 0.02f, 0.19f, 0.14f, 12, c);                  // bowl
  cylinder(&t.mesh, 0, 0.39f, 0.02f, 0.2f, 0.025f, 12, rng->vary(kWhite, 0.04f));  // seat
  box(&t.mesh, -0.03f, 0.78f, -0.3f, 0.03f, 0.8f, -0.24f, kMetal);
  g.half_x = 0.22f;
  g.half_z = 0.38f;
  return g;
}

Group vanity(Rng* rng) {
  Group g;
  const float w = rng->uniform(0.7f, 1.2f), d = 0.5f, h = 0.85f;
  const Color3 body = rng->vary(pick(rng, {&kWhite, &kWood, &kLightWood, &kFabricGrey}), 0.06f);
  Item& cab = add_item(&g, m::kCabinet, "vanity_cabinet");
  box(&cab.mesh, -w / 2, 0.1f, -d / 2, w / 2, h - 0.04f, d / 2 - 0.02f, body);
  box(&cab.mesh, -w / 2 + 0.02f, 0.12f, d / 2 - 0.02f, w / 2 - 0.02f, h - 0.06f, d / 2, rng->vary(body, 0.04f));
  Item& counter = add_item(&g, m::kCounter, "bathroom_counter");
  box(&counter.mesh, -w / 2, h - 0.04f, -d / 2, w / 2, h, d / 2 + 0.02f, rng->vary(kStone, 0.1f));
  Item& sink = add_item(&g, m::kSink, "bathroom_sink");
  box(&sink.mesh, -0.22f, h, -0.15f, 0.22f, h + 0.12f, 0.18f, kPorcelain);
  box(&sink.mesh, -0.17f, h + 0.12f, -0.1f, 0.17f, h + 0.121f, 0.13f, Color3(200, 205, 210));
  box(&sink.mesh, -0.02f, h, -0.24f, 0.02f, h + 0.25f, -0.2f, kMetal);
  box(&sink.mesh, -0.02f, h + 0.21f, -0.24f, 0.02f, h + 0.25f, -0.1f, kMetal);
  Item& mirror = add_item(&g, m::kMirror, "mirror");
  box(&mirror.mesh, -std::min(0.4f, w / 2), 1.2f, -d / 2, std::min(0.4f, w / 2), 1.95f, -d / 2 + 0.025f, kMirror);
  g.half_x = w / 2;
  g.half_z = d / 2 + 0.02f;
  return g;
}

Group bathtub(Rng* rng) {
  Group g;
  const float l = rng->uniform(1.5f, 1.8f), w = rng->uniform(0.7f, 0.8f), h = rng->uniform(0.5f, 0.6f);
  const Color3 c = rng->vary(kPorcelain, 0.03f);
  Item& b = add_item(&g, m::kBathtub, "bathtub");
  const float t = 0.07f;
  box(&b.mesh, -l / 2, 0, -w / 2, l / 2, 0.12f, w / 2, c);                     // floor
  box(&b.mesh, -l / 2, 0, -w / 2, l / 2, h, -w / 2 + t, c);                    // long sides
  box(&b.mesh, -l / 2, 0, w / 2 - t, l / 2, h, w / 2, c);
  box(&b.mesh, -l / 2, 0, -w / 2, -l / 2 + t, h, w / 2, c);                    // ends
  box(&b.mesh, l / 2 - t, 0, -w / 2, l / 2, h, w / 2, c);
  box(&b.mesh, -l / 2 + t, 0.12f, -w / 2 + t, l / 2 - t, 0.121f, w / 2 - t, Color3(210, 220, 228));
  box(&b.mesh, l / 2 - 0.2f, h, -w / 2, l / 2 - 0.16f, h + 0.2f, -w / 2 + 0.04f, kMetal);  // tap
  g.half_x = l / 2;
  g.half_z = w / 2;
  return g;
}

Group shower(Rng* rng) {
  Group g;
  const float s = rng->uniform(0.8f, 1.0f);
  Item& sh = add_item(&g, m::kShower, "shower");
  box(&sh.mesh, -s / 2, 0, -s / 2, s / 2, 0.08f, s / 2, rng->vary(kPorcelain, 0.03f));  // tray
  box(&sh.mesh, -s / 2, 0.08f, -s / 2, -s / 2 + 0.02f, 2.0f, s / 2, kGlass);               // side panel
  box(&sh.mesh, -s / 2, 0.08f, s / 2 - 0.02f, -s / 2 + s * 0.45f, 2.0f, s / 2, kGlass);    // front panel
  box(&sh.mesh, -0.02f, 0.9f, -s / 2, 0.02f, 1.95f, -s / 2 + 0.04f, kMetal);               // riser
  cylinder(&sh.mesh, 0, 1.9f, -s / 2 + 0.15f, 0.1f, 0.03f, 10, kMetal);                    // head
  box(&sh.mesh, -0.02f, 1.92f, -s / 2, 0.02f, 1.95f, -s / 2 + 0.15f, kMetal);
  g.half_x = s / 2;
  g.half_z = s / 2;
  return g;
}

Group towel_rack(Rng* rng) {
  Group g;
  const float w = rng->uniform(0.4f, 0.6f), h = rng->uniform(0.6f, 0.8f);
  Item& rack = add_item(&g, m::kObjects, "towel_bar");
  box(&rack.mesh, -w / 2 - 0.05f, h - 0.02f, 0, w / 2 + 0.05f, h + 0.02f, 0.07f, kMetal);
  Item& towel = add_item(&g, m::kTowel, "towel");
  const Color3 c = rng->vary(pick(rng, {&kWhite, &kFabricBlue, &kFabricRed, &kCream, &kFabricGreen}), 0.1f);
  box(&towel.mesh, -w / 2, 0, 0.02f, w / 2, h + 0.02f, 0.06f, c);
  box(&towel.mesh, -w / 2, h * 0.3f, 0.06f, w / 2, h + 0.02f, 0.09f, rng->vary(c, 0.05f));
  g.half_x = w / 2 + 0.05f;
  g.half_z = 0.05f;
  g.wall_mounted = true;
  g.mount_height = rng->uniform(0.8f, 1.0f);
  g.height = h + 0.02f;
  return g;
}

Group desk(Rng* rng) {
  Group g;
  const float w = rng->uniform(1.1f, 1.6f), d = rng->uniform(0.6f, 0.75f), h = 0.75f;
  const Color3 c = rng->vary(pick(rng, {&kWood, &kLightWood, &kWhite, &kBlack}));
  Item& t = add_item(&g, m::kTable, "desk");
  box(&t.mesh, -w / 2, h - 0.04f, -d / 2, w / 2, h, d / 2, c);
  box(&t.mesh, -w / 2, 0, -d / 2, -w / 2 + 0.04f, h - 0.04f, d / 2, c);
  box(&t.mesh, w / 2 - 0.4f, 0, -d / 2, w / 2, h - 0.04f, d / 2 - 0.02f, c);   // drawer block
  Item& mon = add_item(&g, m::kTvMonitor, "monitor");
  const float mw = rng->uniform(0.5f, 0.7f);
  box(&mon.mesh, -0.12f, h, -d / 2 + 0.08f, 0.12f, h + 0.015f, -d / 2 + 0.25f, kBlack);
  box(&mon.mesh, -0.025f, h, -d / 2 + 0.1f, 0.025f, h + 0.15f, -d / 2 + 0.13f, kBlack);
  box(&mon.mesh, -mw / 2, h + 0.1f, -d / 2 + 0.13f, mw / 2, h + 0.1f + mw * 0.6f, -d / 2 + 0.16f, kBlack);
  box(&mon.mesh, -mw / 2 + 0.015f, h + 0.115f, -d / 2 + 0.16f, mw / 2 - 0.015f, h + 0.085f + mw * 0.6f, -d / 2 + 0.165f, kScreen);
  Item& ch = add_item(&g, m::kChair, "office_chair");
  const float cz = d / 2 + 0.3f;
  const Color3 seat = rng->vary(pick(rng, {&kBlack, &kFabricGrey, &kFabricBlue}));
  box(&ch.mesh, -0.3f, 0, cz - 0.03f, 0.3f, 0.05f, cz + 0.03f, kBlack);
  box(&ch.mesh, -0.03f, 0, cz - 0.3f, 0.03f, 0.05f, cz + 0.3f, kBlack);
  cylinder(&ch.mesh, 0, 0.05f, cz, 0.03f, 0.4f, 6, kMetal);
  box(&ch.mesh, -0.25f, 0.42f, cz - 0.24f, 0.25f, 0.5f, cz + 0.24f, seat);
  box(&ch.mesh, -0.23f, 0.55f, cz + 0.2f, 0.23f, 1.05f, cz + 0.26f, seat);
  box(&ch.mesh, -0.02f, 0.5f, cz + 0.22f, 0.02f, 0.56f, cz + 0.25f, kMetal);
  // the footprint is centred on the desk and chair together: shift both
  for (Item& it : g.items) {
    for (Eigen::Vector3f& p : it.mesh.positions) p.z() -= 0.3f;
  }
  g.half_x = w / 2;
  g.half_z = (d + 0.6f) / 2;
  return g;
}

Group treadmill(Rng* rng) {
  Group g;
  const float w = rng->uniform(0.7f, 0.85f), l = rng->uniform(1.6f, 1.9f);
  Item& t = add_item(&g, m::kGymEquipment, "treadmill");
  const Color3 frame = rng->vary(pick(rng, {&kBlack, &kMetal, &kFabricGrey}), 0.05f);
  box(&t.mesh, -w / 2, 0, -l / 2, w / 2, 0.18f, l / 2, frame);
  box(&t.mesh, -w / 2 + 0.08f, 0.18f, -l / 2 + 0.2f, w / 2 - 0.08f, 0.19f, l / 2 - 0.05f, kRubber);
  for (float x : {-w / 2, w / 2 - 0.05f}) box(&t.mesh, x, 0.18f, -l / 2 + 0.05f, x + 0.05f, 1.3f, -l / 2 + 0.12f, frame);
  box(&t.mesh, -w / 2, 1.2f, -l / 2 - 0.02f, w / 2, 1.35f, -l / 2 + 0.25f, frame);
  box(&t.mesh, -0.2f, 1.3f, -l / 2 + 0.05f, 0.2f, 1.42f, -l / 2 + 0.1f, kScreen);
  g.half_x = w / 2;
  g.half_z = l / 2 + 0.02f;
  return g;
}

Group weight_bench(Rng* rng) {
  Group g;
  Item& b = add_item(&g, m::kGymEquipment, "weight_bench");
  const Color3 pad = rng->vary(pick(rng, {&kBlack, &kFabricRed, &kFabricBlue}), 0.05f);
  box(&b.mesh, -0.15f, 0.38f, -0.6f, 0.15f, 0.46f, 0.6f, pad);
  box(&b.mesh, -0.04f, 0, -0.55f, 0.04f, 0.38f, -0.45f, kMetal);
  box(&b.mesh, -0.04f, 0, 0.45f, 0.04f, 0.38f, 0.55f, kMetal);
  box(&b.mesh, -0.3f, 0, -0.55f, 0.3f, 0.04f, -0.45f, kMetal);
  box(&b.mesh, -0.3f, 0, 0.45f, 0.3f, 0.04f, 0.55f, kMetal);
  for (float x : {-0.45f, 0.4f}) box(&b.mesh, x, 0, -0.65f, x + 0.05f, 1.2f, -0.6f, kMetal);
  box(&b.mesh, -0.8f, 1.05f, -0.64f, 0.8f, 1.08f, -0.61f, kMetal);   // the bar
  for (float x : {-0.75f, 0.62f}) box(&b.mesh, x, 0.85f, -0.72f, x + 0.1f, 1.28f, -0.53f, kBlack);  // plates
  g.half_x = 0.8f;
  g.half_z = 0.72f;
  g.against_wall = false;
  return g;
}

Group dumbbell_rack(Rng* rng) {
  Group g;
  const float w = rng->uniform(1.0f, 1.4f);
  Item& r = add_item(&g, m::kGymEquipment, "dumbbell_rack");
  for (float x : {-w / 2, w / 2 - 0.05f}) box(&r.mesh, x, 0, -0.2f, x + 0.05f, 0.8f, 0.2f, kBlack);
  box(&r.mesh, -w / 2, 0.4f, -0.2f, w / 2, 0.43f, 0.2f, kBlack);
  box(&r.mesh, -w / 2, 0.75f, -0.2f, w / 2, 0.78f, 0.2f, kBlack);
  for (float y : {0.43f, 0.78f}) {
    for (float x = -w / 2 + 0.12f; x < w / 2 - 0.12f; x += 0.18f) {
      box(&r.mesh, x, y, -0.15f, x + 0.1f, y + 0.09f, -0.05f, kMetal);
      box(&r.mesh, x, y, 0.05f, x + 0.1f, y + 0.09f, 0.15f, kMetal);
      box(&r.mesh, x + 0.035f, y + 0.03f, -0.05f, x + 0.065f, y + 0.06f, 0.05f, kMetal);
    }
  }
  g.half_x = w / 2;
  g.half_z = 0.2f;
  return g;
}

Group exercise_bike(Rng* rng) {
  Group g;
  Item& b = add_item(&g, m::kGymEquipment, "exercise_bike");
  const Color3 c = rng->vary(pick(rng, {&kBlack, &kMetal, &kFabricRed}), 0.05f);
  box(&b.mesh, -0.25f, 0, -0.5f, 0.25f, 0.06f, -0.42f, c);
  box(&b.mesh, -0.25f, 0, 0.42f, 0.25f, 0.06f, 0.5f, c);
  box(&b.mesh, -0.04f, 0.06f, -0.46f, 0.04f, 0.12f, 0.46f, c);
  box(&b.mesh, -0.05f, 0.12f, 0.2f, 0.05f, 0.5f, 0.5f, kBlack);          // flywheel housing
  box(&b.mesh, -0.03f, 0.12f, -0.3f, 0.03f, 0.85f, -0.24f, c);           // seat post
  box(&b.mesh, -0.13f, 0.85f, -0.4f, 0.13f, 0.92f, -0.18f, kBlack);      // seat
  box(&b.mesh, -0.03f, 0.5f, 0.3f, 0.03f, 1.05f, 0.36f, c);              // handle post
  box(&b.mesh, -0.25f, 1.05f, 0.28f, 0.25f, 1.09f, 0.38f, kBlack);       // handlebar
  g.half_x = 0.27f;
  g.half_z = 0.5f;
  g.against_wall = rng->chance(0.5);
  return g;
}

Group plant(Rng* rng) {
  Group g;
  Item& p = add_item(&g, m::kPlant, "potted_plant");
  const float r = rng->uniform(0.13f, 0.22f), ph = rng->uniform(0.25f, 0.4f);
  const float h = rng->uniform(0.7f, 1.5f);
  cylinder(&p.mesh, 0, 0, 0, r, ph, 10, rng->vary(pick(rng, {&kTerracotta, &kWhite, &kBlack, &kStone}), 0.05f));
  cylinder(&p.mesh, 0, ph, 0, 0.02f, h * 0.4f, 5, kDarkWood);
  const int clumps = rng->integer(3, 5);
  for (int i = 0; i < clumps; ++i) {
    const float t = static_cast<float>(i) / static_cast<float>(clumps);
    const float size = (0.18f + 0.14f * (1 - t)) * (h / 1.1f) + 0.05f;
    const float y = ph + (h - ph) * (0.3f + 0.55f * t);
    add_box(Eigen::Vector3f(rng->uniform(-0.05f, 0.05f), y, rng->uniform(-0.05f, 0.05f)),
            Eigen::Vector3f(size, size * 0.8f, size), rng->uniform(0.f, 1.57f),
            rng->vary(kLeaf, 0.18f), &p.mesh);
  }
  const float reach = std::max(r, 0.18f * (h / 1.1f) + 0.14f * (h / 1.1f) + 0.1f);
  g.half_x = g.half_z = reach;
  g.against_wall = false;
  return g;
}

Group floor_lamp(Rng* rng) {
  Group g;
  Item& l = add_item(&g, m::kLighting, "floor_lamp");
  const float h = rng->uniform(1.4f, 1.7f);
  cylinder(&l.mesh, 0, 0, 0, 0.16f, 0.03f, 10, kBlack);
  cylinder(&l.mesh, 0, 0.03f, 0, 0.015f, h - 0.3f, 6, kMetal);
  cylinder(&l.mesh, 0, h - 0.32f, 0, 0.2f, 0.32f, 10, rng->vary(kCream, 0.06f));
  g.half_x = g.half_z = 0.2f;
  g.against_wall = false;
  return g;
}

Group picture(Rng* rng) {
  Group g;
  const float w = rng->uniform(0.5f, 1.2f), h = rng->uniform(0.4f, 0.9f);
  Item& p = add_item(&g, m::kPicture, "picture");
  const Color3 frame = rng->vary(pick(rng, {&kBlack, &kDarkWood, &kLightWood, &kWhite}), 0.06f);
  box(&p.mesh, -w / 2, 0, 0, w / 2, h, 0.03f, frame);
  // a canvas of a few colour fields
  const float b = 0.04f;
  const int fields = rng->integer(2, 4);
  const float fw = (w - 2 * b) / static_cast<float>(fields);
  for (int i = 0; i < fields; ++i) {
    const Color3 c(static_cast<uint8_t>(rng->integer(30, 230)), static_cast<uint8_t>(rng->integer(30, 230)),
                   static_cast<uint8_t>(rng->integer(30, 230)));
    const float x0 = -w / 2 + b + fw * static_cast<float>(i);
    const float y1 = b + (h - 2 * b) * rng->uniform(0.5f, 1.0f);
    box(&p.mesh, x0, b, 0.03f, x0 + fw, y1, 0.035f, c);
    if (y1 < h - b - 0.01f) box(&p.mesh, x0, y1, 0.03f, x0 + fw, h - b, 0.035f, rng->vary(c, 0.4f));
  }
  g.half_x = w / 2;
  g.half_z = 0.02f;
  g.wall_mounted = true;
  g.mount_height = rng->uniform(1.15f, 1.5f);
  g.height = h;
  return g;
}

Group clothes_rack(Rng* rng) {
  Group g;
  Item& r = add_item(&g, m::kFurniture, "coat_rack");
  const float w = rng->uniform(0.8f, 1.2f);
  for (float x : {-w / 2, w / 2 - 0.04f}) {
    box(&r.mesh, x, 0, -0.25f, x + 0.04f, 0.04f, 0.25f, kMetal);
    box(&r.mesh, x, 0.04f, -0.02f, x + 0.04f, 1.65f, 0.02f, kMetal);
  }
  box(&r.mesh, -w / 2, 1.62f, -0.02f, w / 2, 1.66f, 0.02f, kMetal);
  const int n = rng->integer(2, 4);
  for (int i = 0; i < n; ++i) {
    const float cx = -w / 2 + 0.15f + (w - 0.3f) * static_cast<float>(i) / static_cast<float>(std::max(1, n - 1));
    Item& c = add_item(&g, m::kClothes, "clothes");
    const Color3 cc = rng->vary(pick(rng, {&kFabricRed, &kFabricBlue, &kFabricGreen, &kBlack, &kCream}), 0.2f);
    const float len = rng->uniform(0.6f, 1.0f);
    box(&c.mesh, cx - 0.06f, 1.6f - len, -0.22f, cx + 0.06f, 1.6f, 0.22f, cc);
  }
  g.half_x = w / 2;
  g.half_z = 0.25f;
  return g;
}

Group washing_machine(Rng* rng) {
  Group g;
  Item& w = add_item(&g, m::kAppliances, "washing_machine");
  const Color3 c = rng->vary(kWhite, 0.03f);
  box(&w.mesh, -0.3f, 0, -0.3f, 0.3f, 0.85f, 0.3f, c);
  box(&w.mesh, -0.18f, 0.25f, 0.3f, 0.18f, 0.6f, 0.32f, Color3(70, 80, 92));
  box(&w.mesh, -0.28f, 0.72f, 0.3f, 0.1f, 0.8f, 0.31f, kMetal);
  g.half_x = 0.3f;
  g.half_z = 0.32f;
  return g;
}

}  // namespace

Group make(Kind kind, Rng* rng) {
  Group g;
  switch (kind) {
    case Kind::kBed: g = bed(rng); break;
    case Kind::kChestOfDrawers: g = chest_of_drawers(rng, false); break;
    case Kind::kWardrobe: g = wardrobe(rng); break;
    case Kind::kNightstand: g = chest_of_drawers(rng, true); break;
    case Kind::kClothesPile: g = clothes_pile(rng); break;
    case Kind::kSofa: g = sofa(rng); break;
    case Kind::kArmchair: g = armchair(rng); break;
    case Kind::kCoffeeTable: g = coffee_table(rng); break;
    case Kind::kTvCabinet: g = tv_cabinet(rng); break;
    case Kind::kFireplace: g = fireplace(rng); break;
    case Kind::kBookshelf: g = bookshelf(rng); break;
    case Kind::kBench: g = bench(rng); break;
    case Kind::kDiningSet: g = dining_set(rng); break;
    case Kind::kKitchenCounter: g = kitchen_counter(rng, rng->uniform(1.8f, 3.2f)); break;
    case Kind::kFridge: g = fridge(rng); break;
    case Kind::kKitchenIsland: g = kitchen_island(rng); break;
    case Kind::kToilet: g = toilet(rng); break;
    case Kind::kVanity: g = vanity(rng); break;
    case Kind::kBathtub: g = bathtub(rng); break;
    case Kind::kShower: g = shower(rng); break;
    case Kind::kTowelRack: g = towel_rack(rng); break;
    case Kind::kDesk: g = desk(rng); break;
    case Kind::kTreadmill: g = treadmill(rng); break;
    case Kind::kWeightBench: g = weight_bench(rng); break;
    case Kind::kDumbbellRack: g = dumbbell_rack(rng); break;
    case Kind::kExerciseBike: g = exercise_bike(rng); break;
    case Kind::kPlant: g = plant(rng); break;
    case Kind::kFloorLamp: g = floor_lamp(rng); break;
    case Kind::kPicture: g = picture(rng); break;
    case Kind::kClothesRack: g = clothes_rack(rng); break;
    case Kind::kWashingMachine: g = washing_machine(rng); break;
  }
  // the height from the geometry, unless the maker set it; a floor group's footprint covers
  // all of its geometry (a plant's leaves, a chair pulled out), so nothing reaches past it
  for (const Item& it : g.items) {
    for (const Eigen::Vector3f& p : it.mesh.positions) {
      if (!g.wall_mounted) {
        g.half_x = std::max(g.half_x, std::abs(p.x()));
        g.half_z = std::max(g.half_z, std::abs(p.z()));
      }
    }
  }
  if (g.height == 0) {
    for (const Item& it : g.items) {
      for (const Eigen::Vector3f& p : it.mesh.positions) g.height = std::max(g.height, p.y());
    }
  }
  return g;
}

const char* kind_name(Kind kind) {
  switch (kind) {
    case Kind::kBed: return "bed";
    case Kind::kChestOfDrawers: return "chest_of_drawers";
    case Kind::kWardrobe: return "wardrobe";
    case Kind::kNightstand: return "nightstand";
    case Kind::kClothesPile: return "clothes_pile";
    case Kind::kSofa: return "sofa";
    case Kind::kArmchair: return "armchair";
    case Kind::kCoffeeTable: return "coffee_table";
    case Kind::kTvCabinet: return "tv_cabinet";
    case Kind::kFireplace: return "fireplace";
    case Kind::kBookshelf: return "bookshelf";
    case Kind::kBench: return "bench";
    case Kind::kDiningSet: return "dining_set";
    case Kind::kKitchenCounter: return "kitchen_counter";
    case Kind::kFridge: return "fridge";
    case Kind::kKitchenIsland: return "kitchen_island";
    case Kind::kToilet: return "toilet";
    case Kind::kVanity: return "vanity";
    case Kind::kBathtub: return "bathtub";
    case Kind::kShower: return "shower";
    case Kind::kTowelRack: return "towel_rack";
    case Kind::kDesk: return "desk";
    case Kind::kTreadmill: return "treadmill";
    case Kind::kWeightBench: return "weight_bench";
    case Kind::kDumbbellRack: return "dumbbell_rack";
    case Kind::kExerciseBike: return "exercise_bike";
    case Kind::kPlant: return "plant";
    case Kind::kFloorLamp: return "floor_lamp";
    case Kind::kPicture: return "picture";
    case Kind::kClothesRack: return "clothes_rack";
    case Kind::kWashingMachine: return "washing_machine";
  }
  return "?";
}

}  // namespace onav::sim::house
