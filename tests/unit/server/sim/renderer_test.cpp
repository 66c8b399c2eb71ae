// Real EGL (Mesa llvmpipe here, an NVIDIA device where there is one), no mocks: scenes built
// from shapes.h with known geometry, checked pixel by pixel against the pinhole model.
#include "server/sim/renderer.h"

#include <malloc.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <numbers>
#include <set>

#include "common/check.h"
#include "common/categories.h"
#include "server/sim/house_generator.h"
#include "server/sim/shapes.h"
#include "tests/bench/bare_draw.h"

namespace onav::sim {
namespace {

constexpr float kPi = std::numbers::pi_v<float>;
constexpr InstanceId kFloorId = 10, kWallId = 20, kSideBoxId = 30, kBehindBoxId = 40;
constexpr float kWallZ = -3.0f;      // the wall's face towards the origin
constexpr float kWallLeftX = -0.5f;  // the wall's left edge

void add_instance(InstanceId id, int mpcat40, SceneData* data) {
  Instance inst;
  inst.id = id;
  inst.mpcat40 = mpcat40;
  inst.name = "instance_" + std::to_string(id);
  data->instances.push_back(inst);
  data->meshes.emplace_back();
}

// A 20 x 20 m floor at y = 0; a red wall box x in [-0.5, 3], y in [0, 2.5], z in [-3.2, -3];
// a green box left of the origin (x in [-3, -2.5]) and, optionally, a blue one behind it.
std::shared_ptr<const Scene> room_scene(bool closed, bool with_behind_box = false) {
  SceneData data;
  data.name = "renderer-test-room";
  data.closed_geometry = closed;
  add_instance(kFloorId, mpcat40::kFloor, &data);
  add_horizontal_quad(-10, -10, 10, 10, 0, true, Color3(150, 150, 150), &data.meshes.back());
  add_instance(kWallId, mpcat40::kWall, &data);
  add_box(Eigen::AlignedBox3f(Eigen::Vector3f(kWallLeftX, 0, -3.2f),
                              Eigen::Vector3f(3, 2.5f, kWallZ)),
          Color3(200, 40, 40), &data.meshes.back());
  add_instance(kSideBoxId, mpcat40::kCabinet, &data);
  add_box(Eigen::AlignedBox3f(Eigen::Vector3f(-3, 0, -0.5f), Eigen::Vector3f(-2.5f, 1, 0.5f)),
          Color3(40, 200, 40), &data.meshes.back());
  if (with_behind_box) {
    add_instance(kBehindBoxId, mpcat40::kChair, &data);
    add_box(Eigen::AlignedBox3f(Eigen::Vector3f(-0.5f, 0, 2.5f), Eigen::Vector3f(0.5f, 1, 3.5f)),
            Color3(40, 40, 200), &data.meshes.back());
  }
  return Scene::build(std::move(data));
}

// a camera at `position` turned `yaw` about +y and `pitch` about its x axis
Eigen::Isometry3f camera_at(const Eigen::Vector3f& position, float yaw = 0, float pitch = 0) {
  Eigen::Isometry3f pose = Eigen::Isometry3f::Identity();
  pose.translate(position);
  pose.rotate(Eigen::AngleAxisf(yaw, Eigen::Vector3f::UnitY()));
  pose.rotate(Eigen::AngleAxisf(pitch, Eigen::Vector3f::UnitX()));
  return pose;
}

CameraSpec camera_of(int width, int height, float hfov = kDefaultHfovRad) {
  CameraSpec c;
  c.width = width;
  c.height = height;
  c.hfov = hfov;
  return c;
}

size_t at(const Frame& f, int row, int col) {
  return static_cast<size_t>(row) * static_cast<size_t>(f.width) + static_cast<size_t>(col);
}

// one renderer for the whole suite: contexts are cheap, but not free on llvmpipe
Renderer& shared_renderer() {
  static Renderer renderer({}, Log::silent());
  return renderer;
}

// the benchmark's naive baseline (tests/bench/bare_draw.h), in its own context
bench::BareDraw& shared_bare_draw() {
  static bench::BareDraw bare({}, Log::silent());
  return bare;
}

TEST(Renderer, DescriptionNamesThePlatformAndIsLogged) {
  std::vector<std::string> messages;
  Log capture([&](LogLevel, const std::string& m) { messages.push_back(m); });
  Renderer renderer({}, capture);
  const std::string& d = renderer.description();
  EXPECT_TRUE(d.rfind("mesa-surfaceless: ", 0) == 0 || d.rfind("nvidia-device ", 0) == 0) << d;
  EXPECT_NE(d.find("OpenGL ES 3"), std::string::npos) << d;
  bool logged = false;
  for (const std::string& m : messages) logged = logged || m.find(d) != std::string::npos;
  EXPECT_TRUE(logged);
}

TEST(Renderer, MissingCudaDeviceIsAnErrorNamingTheIndex) {
  try {
    Renderer renderer({.cuda_device = 99}, Log::silent());
    FAIL() << "made a context on CUDA device 99: " << renderer.description();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("CUDA index 99"), std::string::npos) << e.what();
  }
  // force_surfaceless ignores the index (and fails only where Mesa is missing)
  try {
    Renderer surfaceless({.cuda_device = 99, .force_surfaceless = true}, Log::silent());
    EXPECT_EQ(surfaceless.description().rfind("mesa-surfaceless", 0), 0u)
        << surfaceless.description();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("surfaceless"), std::string::npos) << e.what();
  }
}

TEST(Renderer, BadCameraIsAnError) {
  auto scene = room_scene(true);
  Frame f;
  EXPECT_THROW(shared_renderer().render(*scene, camera_at({0, 0.88f, 0}), camera_of(0, 10),
                                        kAllOutputs, &f),
               Error);
  EXPECT_THROW(shared_renderer().render(*scene, camera_at({0, 0.88f, 0}), camera_of(64, 48, 0),
                                        kAllOutputs, &f),
               Error);
}

// depth right to 1 cm at the centre and planar off-centre; ids; rgb; for culled and
// double-sided drawing alike (the latter shows the winding set up for the flipped y is right)
TEST(Renderer, DepthIdsAndColourFacingTheWall) {
  for (bool closed : {true, false}) {
    SCOPED_TRACE(closed ? "closed geometry" : "double-sided");
    auto scene = room_scene(closed);
    const CameraSpec cam = camera_of(640, 480);
    Frame f;
    shared_renderer().render(*scene, camera_at({0, 0.88f, 0}), cam, kAllOutputs, &f);
    ASSERT_EQ(f.width, 640);
    ASSERT_EQ(f.height, 480);
    ASSERT_EQ(f.depth.size(), 640u * 480u);
    ASSERT_EQ(f.ids.size(), 640u * 480u);
    ASSERT_EQ(f.rgb.size(), 640u * 480u * 3u);

    const size_t centre = at(f, 240, 320);
    EXPECT_NEAR(f.depth[centre], 3.0f, 0.01f);
    EXPECT_EQ(f.ids[centre], kWallId);
    // off-centre on the same flat wall: planar z, not the ray's length (3.28 m here)
    const size_t off = at(f, 180, 480);
    EXPECT_EQ(f.ids[off], kWallId);
    EXPECT_NEAR(f.depth[off], 3.0f, 0.01f);
    // unlit: the wall's vertex colour exactly, at the centre and off it (a lit wall would be
    // brighter where it faces the camera)
    for (const size_t pixel : {centre, off}) {
      const uint8_t* rgb = &f.rgb[pixel * 3];
      EXPECT_EQ(rgb[0], 200);
      EXPECT_EQ(rgb[1], 40);
      EXPECT_EQ(rgb[2], 40);
    }
    // the bottom row sees the floor, nearer than the wall
    const size_t bottom = at(f, 479, 320);
    EXPECT_EQ(f.ids[bottom], kFloorId);
    EXPECT_GT(f.depth[bottom], 0.5f);
    EXPECT_LT(f.depth[bottom], 3.0f);
  }
}

TEST(Renderer, EmptySpaceReadsZeroDepthAndNoInstance) {
  auto scene = room_scene(true);
  Frame f;
  // turned round (the wall behind) and looking 45 deg up: the floor is below the view
  shared_renderer().render(*scene, camera_at({0, 0.88f, 0}, kPi, kPi / 4), camera_of(320, 240),
                           kAllOutputs, &f);
  for (size_t i = 0; i < f.ids.size(); ++i) {
    ASSERT_EQ(f.depth[i], 0.0f) << i;
    ASSERT_EQ(f.ids[i], kNoInstance) << i;
    ASSERT_EQ(f.rgb[3 * i] + f.rgb[3 * i + 1] + f.rgb[3 * i + 2], 0) << i;
  }
}

// the wall's left edge at the column the pinhole model predicts, for two HFOVs and two sizes,
// one renderer resizing its targets back and forth
TEST(Renderer, WallEdgeAtThePredictedColumn) {
  auto scene = room_scene(true);
  Frame f;
  for (float hfov : {kDefaultHfovRad, 60.0f * kPi / 180.0f}) {
    for (auto [w, h] : {std::pair{320, 240}, std::pair{640, 480}, std::pair{320, 240}}) {
      SCOPED_TRACE(std::to_string(w) + "x" + std::to_string(h) + " hfov " + std::to_string(hfov));
      shared_renderer().render(*scene, camera_at({0, 0.88f, 0}), camera_of(w, h, hfov),
                               kInstanceIds, &f);
      ASSERT_EQ(f.ids.size(), static_cast<size_t>(w * h));
      const float edge =
          (1 + kWallLeftX / (-kWallZ * std::tan(hfov / 2))) * static_cast<float>(w) / 2;
      int first = -1;
      for (int col = 0; col < w && first < 0; ++col) {
        if (f.ids[at(f, h / 2, col)] == kWallId) first = col;
      }
      ASSERT_GE(first, 0);
      EXPECT_NEAR(static_cast<float>(first) + 0.5f, edge, 1.0f);
      EXPECT_EQ(f.ids[at(f, h / 2, first - 2)], kNoInstance);
    }
  }
}

TEST(Renderer, LookingDownSeesTheFloor) {
  auto scene = room_scene(true);
  Frame f;
  const float pitch = -kPi / 3;
  shared_renderer().render(*scene, camera_pose(AgentPose{}, pitch), camera_of(320, 240),
                           kAllOutputs, &f);
  const size_t centre = at(f, 120, 160);
  EXPECT_EQ(f.ids[centre], kFloorId);
  // the centre ray meets the floor 0.88 / sin(60 deg) away, along the optical axis
  EXPECT_NEAR(f.depth[centre], kCameraHeight / std::sin(-pitch), 0.01f);
}

TEST(Renderer, CameraPoseOfTheBodySeesWhatItShould) {
  auto scene = room_scene(true);
  const CameraSpec cam = camera_of(640, 480);
  Frame f;
  AgentPose body;
  body.position = Eigen::Vector3f(0.5f, 0, 0);

  // facing the wall: its foot (y = 0, 3 m away) at the row 0.88 m below the horizon
  shared_renderer().render(*scene, camera_pose(body, 0), cam, kAllOutputs, &f);
  const float tan_half_v = std::tan(cam.hfov / 2) * 480.0f / 640.0f;
  const int foot = static_cast<int>(240 + kCameraHeight / 3.0f / tan_half_v * 240);
  EXPECT_EQ(f.ids[at(f, foot - 2, 320)], kWallId);
  EXPECT_EQ(f.ids[at(f, foot + 2, 320)], kFloorId);
  EXPECT_NEAR(f.depth[at(f, 240, 320)], 3.0f, 0.01f);

  // turned left by 90 deg: the green box's face at x = -2.5, 3 m away
  body.rotation = yaw_rotation(kPi / 2);
  shared_renderer().render(*scene, camera_pose(body, 0), cam, kAllOutputs, &f);
  EXPECT_EQ(f.ids[at(f, 240, 320)], kSideBoxId);
  EXPECT_NEAR(f.depth[at(f, 240, 320)], 3.0f, 0.01f);
  const uint8_t* rgb = &f.rgb[at(f, 240, 320) * 3];
  EXPECT_GT(rgb[1], rgb[0] + 30);
}

TEST(Renderer, OnlyRequestedOutputsAreFilled) {
  auto scene = room_scene(true);
  const CameraSpec cam = camera_of(320, 240);
  Frame f;
  shared_renderer().render(*scene, camera_at({0, 0.88f, 0}), cam, kDepth, &f);
  EXPECT_TRUE(f.rgb.empty());
  EXPECT_TRUE(f.ids.empty());
  ASSERT_EQ(f.depth.size(), 320u * 240u);
  EXPECT_NEAR(f.depth[at(f, 120, 160)], 3.0f, 0.01f);

  shared_renderer().render(*scene, camera_at({0, 0.88f, 0}), cam, kRgb | kInstanceIds, &f);
  EXPECT_TRUE(f.depth.empty());
  ASSERT_EQ(f.rgb.size(), 320u * 240u * 3u);
  ASSERT_EQ(f.ids.size(), 320u * 240u);
  EXPECT_EQ(f.ids[at(f, 120, 160)], kWallId);

  // the same outputs and size again: the buffers stay where they are
  const uint8_t* rgb = f.rgb.data();
  const InstanceId* ids = f.ids.data();
  shared_renderer().render(*scene, camera_at({0, 0.88f, 0.5f}), cam, kRgb | kInstanceIds, &f);
  EXPECT_EQ(f.rgb.data(), rgb);
  EXPECT_EQ(f.ids.data(), ids);
}

// a camera 1.2 m over a house's lowest floor at the middle of its bounds, turned `yaw`
Eigen::Isometry3f in_house(const Scene& scene, float yaw) {
  Eigen::Vector3f position = scene.bounds().center();
  position.y() = scene.bounds().min().y() + 1.2f;
  return camera_at(position, yaw);
}

// kCategories: each pixel's mpcat40 category, what Scene::mpcat40_of gives for the instance id
// the same view renders, void where nothing was hit; with ids it is refused by name
TEST(Renderer, CategoriesAreEachPixelsInstancesCategory) {
  const std::shared_ptr<const Scene> scene = Scene::build(generate_house(4));
  const CameraSpec cam = camera_of(320, 240);
  Frame ids, cats;
  std::set<int> seen;
  for (const float yaw : {0.0f, 1.6f, 3.1f, 4.7f}) {
    const Eigen::Isometry3f pose = in_house(*scene, yaw);
    shared_renderer().render(*scene, pose, cam, kInstanceIds, &ids);
    shared_renderer().render(*scene, pose, cam, kRgb | kCategories, &cats);
    ASSERT_EQ(cats.categories.size(), 320u * 240u);
    EXPECT_TRUE(cats.ids.empty());
    for (size_t i = 0; i < ids.ids.size(); ++i) {
      ASSERT_EQ(cats.categories[i], scene->mpcat40_of(ids.ids[i])) << "pixel " << i << ", yaw " << yaw;
      seen.insert(cats.categories[i]);
    }
  }
  EXPECT_GE(seen.size(), 4u) << "too few categories in view to show anything";
  // nothing hit: void
  auto room = room_scene(true);
  shared_renderer().render(*room, camera_at({0, 0.88f, 0}, kPi, kPi / 4), camera_of(160, 120), kCategories, &cats);
  for (const int32_t c : cats.categories) ASSERT_EQ(c, mpcat40::kVoid);
  EXPECT_THROW(shared_renderer().render(*room, camera_at({0, 0.88f, 0}), cam, kInstanceIds | kCategories, &cats), Error);
}

// CameraSpec::depth_min/max: the fragment shader normalises depth as the CPU does,
// (min(max(z, lo), hi) - lo) * (1 / (hi - lo)), bit for bit; 0 where nothing was hit
TEST(Renderer, NormalisedDepthIsTheSensorsFormulaBitForBit) {
  const std::shared_ptr<const Scene> scene = Scene::build(generate_house(4));
  CameraSpec metres = camera_of(320, 240);
  CameraSpec sensor = metres;
  sensor.depth_min = 0.5f;
  sensor.depth_max = 5.0f;
  const float scale = 1.0f / (sensor.depth_max - sensor.depth_min);
  Frame a, b;
  size_t clipped_low = 0, clipped_high = 0, inside = 0;
  for (const float yaw : {0.0f, 1.6f, 3.1f, 4.7f}) {
    const Eigen::Isometry3f pose = in_house(*scene, yaw);
    shared_renderer().render(*scene, pose, metres, kDepth, &a);
    shared_renderer().render(*scene, pose, sensor, kDepth, &b);
    ASSERT_EQ(a.depth.size(), b.depth.size());
    for (size_t i = 0; i < a.depth.size(); ++i) {
      const float z = a.depth[i];
      const float want = z > 0 ? (std::min(std::max(z, sensor.depth_min), sensor.depth_max) - sensor.depth_min) * scale : 0.0f;
      ASSERT_EQ(b.depth[i], want) << "pixel " << i << ": " << z << " m";
      clipped_low += z > 0 && z < sensor.depth_min;
      clipped_high += z > sensor.depth_max;
      inside += z >= sensor.depth_min && z <= sensor.depth_max;
    }
  }
  EXPECT_GT(inside, 1000u);
  EXPECT_GT(clipped_high + clipped_low, 0u) << "no pixel clipped: the clamp is not shown";
}

TEST(Renderer, ClosedGeometryCullsBackFaces) {
  // from inside the wall box: culled, its faces are all back faces; double-sided, it is seen
  const Eigen::Isometry3f inside = camera_at({1.0f, 1.0f, -3.1f});
  Frame f;
  auto closed = room_scene(true);
  shared_renderer().render(*closed, inside, camera_of(160, 120), kInstanceIds, &f);
  EXPECT_NE(f.ids[at(f, 60, 80)], kWallId);
  auto open = room_scene(false);
  shared_renderer().render(*open, inside, camera_of(160, 120), kInstanceIds, &f);
  EXPECT_EQ(f.ids[at(f, 60, 80)], kWallId);
}

TEST(Renderer, BareBaselineAgreesWithRender) {
  for (bool closed : {true, false}) {
    auto scene = room_scene(closed);
    const CameraSpec cam = camera_of(320, 240);
    const Eigen::Isometry3f pose = camera_at({0.2f, 0.88f, 0}, 0.1f, -0.1f);
    Frame f;
    std::vector<uint8_t> rgba;
    shared_renderer().render(*scene, pose, cam, kRgb, &f);
    shared_bare_draw().render(*scene, pose, cam, &rgba);
    ASSERT_EQ(rgba.size(), 320u * 240u * 4u);
    for (auto [row, col] : {std::pair{120, 160}, std::pair{230, 160}}) {
      const size_t i = at(f, row, col);
      EXPECT_EQ(rgba[4 * i + 3], 255);
      for (int k = 0; k < 3; ++k) {
        EXPECT_NEAR(rgba[4 * i + static_cast<size_t>(k)], f.rgb[3 * i + static_cast<size_t>(k)], 6)
            << "row " << row << " channel " << k;
      }
    }
    // nothing left of the wall at the top left corner: transparent black, black in render
    EXPECT_EQ(rgba[3], 0);
    EXPECT_EQ(f.rgb[0] + f.rgb[1] + f.rgb[2], 0);
  }
}

TEST(Renderer, FrustumCullingDropsWhatIsOutOfView) {
  auto scene = room_scene(true, /*with_behind_box=*/true);
  const Eigen::Isometry3f pose = camera_at({0, 0.88f, 0});
  const CameraSpec cam = camera_of(320, 240);
  Frame culled, full;
  shared_renderer().render(*scene, pose, cam, kAllOutputs, &culled);
  // drawn: floor and wall; culled: the box behind and the one far to the left
  const RenderStats s = shared_renderer().last_stats();
  EXPECT_EQ(s.instances_drawn, 2);
  EXPECT_EQ(s.instances_culled, 2);
  EXPECT_EQ(s.triangles_drawn, 2u + 12u);

  Renderer no_culling({.frustum_culling = false}, Log::silent());
  no_culling.render(*scene, pose, cam, kAllOutputs, &full);
  EXPECT_EQ(no_culling.last_stats().instances_drawn, 4);
  EXPECT_EQ(no_culling.last_stats().instances_culled, 0);
  EXPECT_EQ(no_culling.last_stats().triangles_drawn, 2u + 3u * 12u);
  EXPECT_EQ(culled.ids, full.ids);
  EXPECT_EQ(culled.depth, full.depth);
  EXPECT_EQ(culled.rgb, full.rgb);
}

TEST(Renderer, TwoRenderersInOneThread) {
  auto scene = room_scene(true);
  const CameraSpec cam = camera_of(160, 120);
  Frame a, b;
  auto first = std::make_unique<Renderer>(RendererOptions{}, Log::silent());
  {
    Renderer second({}, Log::silent());
    for (int i = 0; i < 3; ++i) {
      first->render(*scene, camera_at({0, 0.88f, 0}), cam, kAllOutputs, &a);
      second.render(*scene, camera_at({0, 0.88f, 1.0f}), cam, kAllOutputs, &b);
      EXPECT_NEAR(a.depth[at(a, 60, 80)], 3.0f, 0.01f);
      EXPECT_NEAR(b.depth[at(b, 60, 80)], 4.0f, 0.01f);
      EXPECT_EQ(a.ids[at(a, 60, 80)], kWallId);
      EXPECT_EQ(b.ids[at(b, 60, 80)], kWallId);
    }
  }
  // the display outlives the second renderer's end
  first->render(*scene, camera_at({0, 0.88f, 0.5f}), cam, kAllOutputs, &a);
  EXPECT_NEAR(a.depth[at(a, 60, 80)], 3.5f, 0.01f);
  first.reset();
  Renderer third({}, Log::silent());
  third.render(*scene, camera_at({0, 0.88f, 0}), cam, kDepth, &a);
  EXPECT_NEAR(a.depth[at(a, 60, 80)], 3.0f, 0.01f);
}

TEST(Renderer, ForgetAndReupload) {
  auto scene = room_scene(true);
  Renderer renderer({}, Log::silent());
  renderer.upload(*scene);
  Frame f;
  renderer.render(*scene, camera_at({0, 0.88f, 0}), camera_of(160, 120), kDepth, &f);
  EXPECT_NEAR(f.depth[at(f, 60, 80)], 3.0f, 0.01f);
  renderer.forget(*scene);
  renderer.render(*scene, camera_at({0, 0.88f, 0}), camera_of(160, 120), kDepth, &f);
  EXPECT_NEAR(f.depth[at(f, 60, 80)], 3.0f, 0.01f);
}

// the process's resident memory (/proc/self/statm), bytes, after glibc has returned its free
// heap to the system (else memory freed earlier hides what is live)
size_t resident_bytes() {
  ::malloc_trim(0);
  std::ifstream statm("/proc/self/statm");
  size_t pages = 0, resident = 0;
  statm >> pages >> resident;
  return resident * static_cast<size_t>(::sysconf(_SC_PAGESIZE));
}

TEST(Renderer, EvictsTheScenesRenderedLeastRecentlyBeyondItsBytes) {
  const auto a = room_scene(true), b = room_scene(false), c = room_scene(true, true);
  Renderer probe({}, Log::silent());
  probe.upload(*a);
  const size_t room_bytes = probe.uploaded_bytes();
  ASSERT_GT(room_bytes, 0u);
  probe.upload(*b);
  EXPECT_EQ(probe.uploaded_bytes(), 2 * room_bytes) << "the same geometry, double-sided or not";

  // room for two rooms: c, larger than a room, evicts b (a was rendered after it), then a
  RendererOptions options;
  options.max_scene_bytes = 2 * room_bytes;
  Renderer r(options, Log::silent());
  Frame f;
  r.render(*a, camera_at({0, 0.88f, 0}), camera_of(64, 48), kDepth, &f);
  r.render(*b, camera_at({0, 0.88f, 0}), camera_of(64, 48), kDepth, &f);
  r.render(*a, camera_at({0, 0.88f, 0}), camera_of(64, 48), kDepth, &f);
  EXPECT_EQ(r.uploaded_scenes(), 2u);
  r.render(*c, camera_at({0, 0.88f, 0}), camera_of(64, 48), kDepth, &f);
  EXPECT_EQ(r.uploaded_scenes(), 1u);
  EXPECT_GT(r.uploaded_bytes(), room_bytes);
  // an evicted scene renders as before (uploaded again)
  r.render(*b, camera_at({0, 0.88f, 0}), camera_of(160, 120), kDepth, &f);
  EXPECT_NEAR(f.depth[at(f, 60, 80)], 3.0f, 0.01f);

  // a bound below one scene keeps the scene rendered last
  RendererOptions tiny;
  tiny.max_scene_bytes = 1;
  Renderer t(tiny, Log::silent());
  t.upload(*a);
  t.upload(*b);
  EXPECT_EQ(t.uploaded_scenes(), 1u);
  EXPECT_EQ(t.uploaded_bytes(), room_bytes);
}

TEST(Renderer, TwentyScenesThroughUploadsOfFourKeepResidentMemoryFlat) {
  constexpr int kScenes = 20, kHeld = 4;
  std::vector<std::shared_ptr<const Scene>> scenes;
  for (int seed = 0; seed < kScenes; ++seed) scenes.push_back(Scene::build(generate_house(static_cast<uint64_t>(seed))));

  // the bound: the buffers of the first four scenes
  size_t bound = 0;
  {
    Renderer probe({}, Log::silent());
    for (int i = 0; i < kHeld; ++i) probe.upload(*scenes[static_cast<size_t>(i)]);
    bound = probe.uploaded_bytes();
  }
  const size_t per_scene = bound / kHeld;

  // five cycles of four scenes, each rendered once
  RendererOptions options;
  options.max_scene_bytes = bound;
  Renderer r(options, Log::silent());
  Frame f;
  size_t after_first = 0, most_held = 0;
  for (int cycle = 0; cycle < kScenes / kHeld; ++cycle) {
    for (int i = 0; i < kHeld; ++i) {
      const Scene& scene = *scenes[static_cast<size_t>(cycle * kHeld + i)];
      r.render(scene, camera_at(scene.bounds().center()), camera_of(160, 120), kAllOutputs, &f);
      most_held = std::max(most_held, r.uploaded_scenes());
    }
    if (cycle == 0) after_first = resident_bytes();
  }
  const size_t after_last = resident_bytes();
  std::printf("uploaded bytes %zu per scene, bound %zu; resident after the first cycle %.1f MB, "
              "after the last %.1f MB; at most %zu scenes uploaded\n",
              per_scene, bound, after_first / 1e6, after_last / 1e6, most_held);
  EXPECT_LE(r.uploaded_bytes(), bound + 2 * per_scene);
  EXPECT_LE(most_held, static_cast<size_t>(2 * kHeld));
  // without eviction the last cycle would hold 16 more scenes' buffers than the first
  EXPECT_LE(after_last, after_first + per_scene) << "resident memory grew";
}

// Frames per second for the report (no assertion): a scene of a few thousand triangles, all
// three outputs, and the bare baseline. Run with --gtest_also_run_disabled_tests.
TEST(Renderer, DISABLED_Throughput) {
  SceneData data;
  data.name = "renderer-bench";
  data.closed_geometry = true;
  add_instance(1, mpcat40::kFloor, &data);
  add_horizontal_quad(-10, -10, 10, 10, 0, true, Color3(150, 150, 150), &data.meshes.back());
  // a 14 x 14 grid of furniture: boxes and 16-sided cylinders (~4.3 k triangles)
  InstanceId id = 2;
  for (int i = 0; i < 14; ++i) {
    for (int j = 0; j < 14; ++j) {
      add_instance(id++, mpcat40::kChair, &data);
      const Eigen::Vector3f base(-6.5f + static_cast<float>(i), 0, -6.5f + static_cast<float>(j));
      Mesh* m = &data.meshes.back();
      if ((i + j) % 2) {
        add_box(base + Eigen::Vector3f(0, 0.4f, 0), Eigen::Vector3f(0.3f, 0.4f, 0.3f), 0.3f,
                Color3(180, 120, 60), m);
      } else {
        add_cylinder(base, 0.25f, 0.8f, 16, Color3(60, 120, 180), m);
      }
    }
  }
  auto scene = Scene::build(std::move(data));
  Renderer& r = shared_renderer();
  std::printf("%s, scene of %zu triangles\n", r.description().c_str(), scene->triangle_count());
  for (auto [w, h] : {std::pair{320, 240}, std::pair{640, 480}}) {
    const CameraSpec cam = camera_of(w, h);
    Frame f;
    std::vector<uint8_t> rgba;
    auto pose = [](int k) {
      return camera_pose(AgentPose{Eigen::Vector3f(0.5f, 0, 0.5f), yaw_rotation(0.1f * k)}, 0);
    };
    constexpr int kFrames = 200;
    auto time = [&](auto&& draw) {
      for (int k = 0; k < 10; ++k) draw(k);
      const auto t0 = std::chrono::steady_clock::now();
      for (int k = 0; k < kFrames; ++k) draw(k);
      const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      return kFrames / s;
    };
    size_t triangles = 0;
    const double all = time([&](int k) {
      r.render(*scene, pose(k), cam, kAllOutputs, &f);
      triangles += r.last_stats().triangles_drawn;
    });
    const double rgb_only = time([&](int k) { r.render(*scene, pose(k), cam, kRgb, &f); });
    const double bare = time([&](int k) { shared_bare_draw().render(*scene, pose(k), cam, &rgba); });
    std::printf("%dx%d: render all outputs %.0f fps (%.0f triangles drawn per frame), rgb only "
                "%.0f fps, bare %.0f fps\n",
                h, w, all, static_cast<double>(triangles) / (kFrames + 10), rgb_only, bare);
  }
}

}  // namespace
}  // namespace onav::sim
