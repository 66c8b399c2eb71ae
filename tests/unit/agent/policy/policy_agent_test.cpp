// agent/policy/policy_agent.cpp: the preprocessing on its own (resizes, gps, SGE), and the
// agent on freshly written checkpoints: the 480x640 path equals the 240x320 one on a frame
// that resizes exactly, the input it feeds the network, belief reset and replay per episode,
// heads, semantics from the server or a segmenter, and every refusal.
#include "agent/policy/policy_agent.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <random>

#include "agent/policy/checkpoint_net.h"
#include "agent/policy/threads.h"
#include "common/categories.h"
#include "common/check.h"

namespace onav::policy {
namespace {

namespace fs = std::filesystem;

// ---- the preprocessing --------------------------------------------------------------------

TEST(Resize, NearestTakesTheTopLeftOfEachFootprint) {
  // 4x4 ids 0..15 -> 2x2: pixels (0,0), (0,2), (2,0), (2,2)
  std::vector<int32_t> src(16);
  for (int i = 0; i < 16; ++i) src[static_cast<size_t>(i)] = i;
  EXPECT_EQ(resize_nearest(src, 4, 4, 1, 2, 2), (std::vector<int32_t>{0, 2, 8, 10}));
  // 3 channels stay together; 3 -> 2 columns takes columns 0 and 1 (floor(x * 3 / 2))
  const std::vector<uint8_t> rgb = {1, 2, 3, 4, 5, 6, 7, 8, 9};  // one row of 3 pixels
  EXPECT_EQ(resize_nearest(rgb, 3, 1, 3, 2, 1), (std::vector<uint8_t>{1, 2, 3, 4, 5, 6}));
}

TEST(Resize, AreaAveragesTheFootprint) {
  // 2x shrink: the mean of each 2x2 block
  const std::vector<float> src = {0, 1, 2, 3,  //
                                  4, 5, 6, 7,  //
                                  8, 9, 10, 11, 12, 13, 14, 15};
  const std::vector<float> out = resize_area(src, 4, 4, 2, 2);
  ASSERT_EQ(out.size(), 4u);
  EXPECT_FLOAT_EQ(out[0], (0 + 1 + 4 + 5) / 4.0f);
  EXPECT_FLOAT_EQ(out[3], (10 + 11 + 14 + 15) / 4.0f);
  // 3 -> 2: pixel 0 covers source [0, 1.5): 2/3 of pixel 0 and 1/3 of pixel 1
  const std::vector<float> row = resize_area({3, 6, 9}, 3, 1, 2, 1);
  EXPECT_FLOAT_EQ(row[0], 3 * (2.0f / 3) + 6 * (1.0f / 3));
  EXPECT_FLOAT_EQ(row[1], 6 * (1.0f / 3) + 9 * (2.0f / 3));
  // a constant frame stays constant at any ratio
  for (const float v : resize_area(std::vector<float>(480 * 640, 0.25f), 640, 480, 320, 240)) ASSERT_FLOAT_EQ(v, 0.25f);
  for (const float v : resize_area(std::vector<float>(7 * 5, 0.5f), 7, 5, 3, 2)) ASSERT_FLOAT_EQ(v, 0.5f);
}

TEST(Preprocessing, TwoDimensionalGpsBecomesTheThreeDimensionalReadingWithHeightZeroed) {
  client::Observation o;
  o.gps = {1.5f, -2.0f, 0};  // 1.5 m forward, 2 m to the left
  o.gps_size = 2;
  EXPECT_EQ(network_gps(o), (std::array<float, 3>{-2.0f, 0.0f, -1.5f}));
  o.gps = {0.5f, 0.1f, -3.0f};
  o.gps_size = 3;
  EXPECT_EQ(network_gps(o), (std::array<float, 3>{0.5f, 0.1f, -3.0f}));
}

TEST(Preprocessing, SgeIsTheFractionOfThePixelsOfTheGoalsCategory) {
  // goal 0 is chair (mpcat40 3); goal 13 is tv_monitor (mpcat40 22)
  const std::vector<int32_t> frame = {3, 3, 0, 22, 1, 3, 2, 0};
  EXPECT_FLOAT_EQ(semantic_goal_fraction(frame, 0), 3.0f / 8);
  EXPECT_FLOAT_EQ(semantic_goal_fraction(frame, 13), 1.0f / 8);
  EXPECT_FLOAT_EQ(semantic_goal_fraction(frame, 1), 0.0f);
  EXPECT_FLOAT_EQ(semantic_goal_fraction({}, 0), 0.0f);
}

TEST(Heads, NamesParseAndOthersAreRefused) {
  EXPECT_EQ(head_from_name("act"), Head::kAct);
  EXPECT_EQ(head_from_name("tether"), Head::kTether);
  EXPECT_EQ(head_from_name("auto"), Head::kAuto);
  try {
    head_from_name("second");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("act, tether, auto"), std::string::npos) << e.what();
  }
}

// ---- the agent --------------------------------------------------------------------------

class PolicyAgentTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    configure_cpu_threads(1);
    dir_ = new fs::path(fs::temp_directory_path() / ("onav-policy-agent-test-" + std::to_string(::getpid())));
    fs::create_directories(*dir_);
    PolicyOptions six, tethered, four;
    tethered.tethered = true;
    four.num_actions = 4;
    write_initial_checkpoint(path("six.ckpt"), six, 11);
    write_initial_checkpoint(path("tethered.ckpt"), tethered, 12);
    write_initial_checkpoint(path("four.ckpt"), four, 13);
    SegmenterOptions seg;
    seg.backbone_depth = 18;
    write_initial_segmenter(path("rednet18.ckpt"), seg, 14);
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
  }
  static std::string path(const std::string& name) { return (*dir_ / name).string(); }

  static client::SessionInfo session(client::Mode mode, int width, int height, int actions = 6) {
    client::SessionInfo s;
    s.session = "s" + std::to_string(width);
    s.mode = mode;
    s.num_actions = actions;
    s.width = width;
    s.height = height;
    s.semantics = mode != client::Mode::kChallenge;
    s.gps_size = 2;
    s.max_steps = 500;
    return s;
  }
  static client::EpisodeInfo episode(const std::string& id) {
    client::EpisodeInfo e;
    e.episode_id = id;
    e.scene_id = "house_0.glb";
    e.object_category = "chair";
    return e;
  }
  // a random 240x320 frame; `scale` 2 gives the 480x640 frame that resizes back to it exactly
  // (every pixel a 2x2 block)
  // a frame's buffers and the observation that views them
  struct Frame {
    std::vector<uint8_t> rgb;
    std::vector<float> depth;
    std::vector<int32_t> semantic;
    client::Observation header;
    client::Observation view() const {
      client::Observation o = header;
      o.rgb = rgb;
      o.depth = depth;
      o.semantic = semantic;
      return o;
    }
  };
  static Frame frame(uint32_t seed, int scale = 1, int step = 0) {
    std::mt19937 rng(seed);
    const int w = 320, h = 240;
    std::vector<uint8_t> rgb(static_cast<size_t>(w * h * 3));
    std::vector<float> depth(static_cast<size_t>(w * h));
    std::vector<int32_t> sem(static_cast<size_t>(w * h));
    for (auto& v : rgb) v = static_cast<uint8_t>(rng() % 256);
    for (auto& v : depth) v = static_cast<float>(rng() % 1000) / 1000.0f;
    for (size_t i = 0; i < sem.size(); ++i) sem[i] = static_cast<int32_t>(rng() % 4 == 0 ? 3 : rng() % 42);
    Frame f;
    client::Observation& o = f.header;
    o.width = w * scale;
    o.height = h * scale;
    f.rgb.resize(static_cast<size_t>(o.width * o.height * 3));
    f.depth.resize(static_cast<size_t>(o.width * o.height));
    f.semantic.resize(f.depth.size());
    for (int y = 0; y < o.height; ++y) {
      for (int x = 0; x < o.width; ++x) {
        const size_t s = static_cast<size_t>((y / scale) * w + x / scale), d = static_cast<size_t>(y * o.width + x);
        for (int c = 0; c < 3; ++c) f.rgb[3 * d + static_cast<size_t>(c)] = rgb[3 * s + static_cast<size_t>(c)];
        f.depth[d] = depth[s];
        f.semantic[d] = sem[s];
      }
    }
    o.gps = {0.25f * static_cast<float>(step), -0.1f, 0};
    o.compass = 0.1f * static_cast<float>(step);
    o.objectgoal = 0;
    o.step = step;
    return f;
  }
  static PolicyAgentOptions options(const std::string& checkpoint) {
    PolicyAgentOptions o;
    o.checkpoint = path(checkpoint);
    o.seed = 5;
    return o;
  }

  // plays `steps` steps of one episode; the distributions, flattened
  static std::vector<float> play(PolicyAgent& agent, const client::SessionInfo& s, const std::string& id, int steps,
                                 int scale, std::vector<int>* actions = nullptr) {
    std::vector<float> probs;
    agent.begin(s);
    agent.reset(s, episode(id), frame(1, scale).view());
    for (int t = 0; t < steps; ++t) {
      const int a = static_cast<int>(agent.act(frame(static_cast<uint32_t>(1 + t), scale, t).view()));
      if (actions) actions->push_back(a);
      probs.insert(probs.end(), agent.last_probabilities().begin(), agent.last_probabilities().end());
    }
    return probs;
  }

  static fs::path* dir_;
};

fs::path* PolicyAgentTest::dir_ = nullptr;

TEST_F(PolicyAgentTest, ChallengeFramesAreResizedToTheNetworksSize) {
  // a 480x640 frame of 2x2 blocks resizes exactly to its 240x320 original: the same input,
  // so the same distributions bit for bit
  PolicyAgent small(options("six.ckpt")), large(options("six.ckpt"));
  const std::vector<float> a = play(small, session(client::Mode::kGt, 320, 240), "1", 3, 1);
  const std::vector<float> b = play(large, session(client::Mode::kGt, 640, 480), "1", 3, 2);
  ASSERT_EQ(a.size(), 18u);
  EXPECT_EQ(a, b);
  EXPECT_EQ(large.last_semantic().size(), 240u * 320u);
}

TEST_F(PolicyAgentTest, FeedsTheNetworkTheInputTheMethodSays) {
  // the same step through the network by hand: rgb, depth, semantic = mpcat40 - 1, the goal,
  // 2-D gps as [right, 0, -forward], compass and SGE
  PolicyAgentOptions o = options("six.ckpt");
  o.greedy = true;
  PolicyAgent agent(o);
  const client::SessionInfo s = session(client::Mode::kGt, 320, 240);
  agent.begin(s);
  Frame f = frame(9, 1, 4);
  f.header.objectgoal = 0;
  agent.reset(s, episode("7"), f.view());
  const int action = static_cast<int>(agent.act(f.view()));

  PolicyNet net = load_policy(path("six.ckpt"));
  net->eval();
  PolicyInput in;
  in.rgb = torch::from_blob(f.rgb.data(), {1, 240, 320, 3}, torch::kUInt8).clone();
  in.depth = torch::from_blob(f.depth.data(), {1, 240, 320, 1}, torch::kFloat32).clone();
  in.semantic = torch::from_blob(f.semantic.data(), {1, 240, 320}, torch::kInt32).to(torch::kInt64) - 1;
  in.goal = torch::zeros({1}, torch::kInt64);
  in.gps = torch::tensor({f.header.gps[1], 0.0f, -f.header.gps[0]}).view({1, 3});
  in.compass = torch::full({1, 1}, f.header.compass);
  const double chairs = static_cast<double>(std::count(f.semantic.begin(), f.semantic.end(), 3));
  in.sge = torch::full({1, 1}, static_cast<float>(chairs / (240.0 * 320.0)));
  const ActResult r = net->act(in, net->initial_hidden(1), torch::zeros({1, 1}), true, 0, at::Generator());
  const torch::Tensor p = r.probabilities.reshape({-1});
  ASSERT_EQ(agent.last_probabilities().size(), 6u);
  for (int64_t i = 0; i < 6; ++i) EXPECT_EQ(agent.last_probabilities()[static_cast<size_t>(i)], p[i].item<float>()) << i;
  EXPECT_EQ(action, r.actions.item<int64_t>());
  EXPECT_FLOAT_EQ(agent.last_sge(), static_cast<float>(chairs / (240.0 * 320.0)));
  EXPECT_GT(agent.last_sge(), 0.2f);  // a quarter of the frame's pixels are chairs
}

TEST_F(PolicyAgentTest, BeliefsResetAndEachEpisodeReplaysExactly) {
  PolicyAgent agent(options("six.ckpt"));
  const client::SessionInfo s = session(client::Mode::kGt, 320, 240);
  std::vector<int> first_actions, again_actions, other_actions;
  const std::vector<float> first = play(agent, s, "3", 8, 1, &first_actions);
  const std::vector<float> other = play(agent, s, "4", 8, 1, &other_actions);
  // episode 3 again, after another episode: the beliefs start from zero, the sampler from the
  // episode's seed
  const std::vector<float> again = play(agent, s, "3", 8, 1, &again_actions);
  EXPECT_EQ(first, again);
  EXPECT_EQ(first_actions, again_actions);
  // the same frames under another episode id: the same distributions, other samples
  EXPECT_EQ(first, other);
  // a fresh agent agrees
  PolicyAgent fresh(options("six.ckpt"));
  std::vector<int> fresh_actions;
  EXPECT_EQ(play(fresh, s, "3", 8, 1, &fresh_actions), first);
  EXPECT_EQ(fresh_actions, first_actions);
  // within an episode the beliefs carry over: the same frame twice gives two distributions
  agent.reset(s, episode("5"), frame(2).view());
  agent.act(frame(2).view());
  const std::vector<float> once = agent.last_probabilities();
  agent.act(frame(2).view());
  EXPECT_NE(agent.last_probabilities(), once);
  agent.reset(s, episode("5"), frame(2).view());
  agent.act(frame(2).view());
  EXPECT_EQ(agent.last_probabilities(), once);
}

TEST_F(PolicyAgentTest, GreedyTakesTheArgmax) {
  PolicyAgentOptions o = options("six.ckpt");
  o.greedy = true;
  PolicyAgent agent(o);
  std::vector<int> actions;
  const std::vector<float> p = play(agent, session(client::Mode::kGt, 320, 240), "1", 5, 1, &actions);
  for (size_t t = 0; t < actions.size(); ++t) {
    const auto begin = p.begin() + static_cast<std::ptrdiff_t>(6 * t);
    EXPECT_EQ(actions[t], std::max_element(begin, begin + 6) - begin);
  }
}

// stop_threshold: STOP exactly when its probability reaches the threshold, else a sample of the
// other actions; the distributions are the network's either way
TEST_F(PolicyAgentTest, AStopThresholdStopsWhenStopIsLikelyEnoughAndOtherwiseNever) {
  const client::SessionInfo s = session(client::Mode::kGt, 320, 240);
  PolicyAgent sampled(options("six.ckpt"));
  std::vector<int> plain;
  const std::vector<float> p = play(sampled, s, "1", 40, 1, &plain);
  float lowest = 1, highest = 0;
  for (size_t t = 0; t < plain.size(); ++t) {
    lowest = std::min(lowest, p[6 * t]);
    highest = std::max(highest, p[6 * t]);
  }
  ASSERT_LT(lowest, highest);
  for (const float threshold : {lowest / 2, (lowest + highest) / 2, std::min(1.0f, highest * 2)}) {
    SCOPED_TRACE(threshold);
    PolicyAgentOptions o = options("six.ckpt");
    o.stop_threshold = threshold;
    PolicyAgent agent(o);
    std::vector<int> actions;
    EXPECT_EQ(play(agent, s, "1", 40, 1, &actions), p);
    int stops = 0;
    for (size_t t = 0; t < actions.size(); ++t) {
      EXPECT_EQ(actions[t] == 0, p[6 * t] >= threshold) << "step " << t << ", p(STOP) " << p[6 * t];
      stops += actions[t] == 0;
    }
    if (threshold < lowest) EXPECT_EQ(stops, 40);
    if (threshold > highest) EXPECT_EQ(stops, 0);
  }
  PolicyAgentOptions bad = options("six.ckpt");
  bad.stop_threshold = 1.5;
  EXPECT_THROW(PolicyAgent{bad}, Error);
  bad.stop_threshold = 0.5;
  bad.greedy = true;
  EXPECT_THROW(PolicyAgent{bad}, Error);
}

// a checkpoint's recorded rule (onav-train export --stop-threshold) is the default; an explicit
// threshold, 0 (the paper's sampling) or greedy overrides it
TEST_F(PolicyAgentTest, TheCheckpointsRecordedStopRuleIsTheDefault) {
  const float threshold = 0.15f;
  save_checkpoint(path("ruled.ckpt"), load_policy(path("six.ckpt")), "{}", 0, nullptr, {},
                  PlayRule{threshold, "a test"});
  const client::SessionInfo s = session(client::Mode::kGt, 320, 240);
  PolicyAgentOptions given = options("six.ckpt");
  given.stop_threshold = threshold;
  PolicyAgent explicit_rule(given);
  std::vector<int> want;
  const std::vector<float> p = play(explicit_rule, s, "1", 30, 1, &want);

  PolicyAgentOptions recorded = options("ruled.ckpt");
  recorded.stop_threshold = -1;  // onav-agent play without --stop-threshold
  PolicyAgent by_checkpoint(recorded);
  std::vector<int> got;
  EXPECT_EQ(play(by_checkpoint, s, "1", 30, 1, &got), p);
  EXPECT_EQ(got, want);
  EXPECT_NE(by_checkpoint.describe().find("STOP at p >= 0.15 only (the checkpoint's rule)"), std::string::npos)
      << by_checkpoint.describe();

  PolicyAgentOptions sampled = options("ruled.ckpt");
  sampled.stop_threshold = 0;
  PolicyAgent paper(sampled);
  PolicyAgent plain(options("six.ckpt"));
  std::vector<int> a, b;
  play(paper, s, "1", 30, 1, &a);
  play(plain, s, "1", 30, 1, &b);
  EXPECT_EQ(a, b);
  EXPECT_EQ(paper.describe().find("STOP at"), std::string::npos) << paper.describe();

  PolicyAgentOptions greedy = options("ruled.ckpt");
  greedy.stop_threshold = -1;
  greedy.greedy = true;
  EXPECT_EQ(PolicyAgent(greedy).describe().find("STOP at"), std::string::npos);
}

TEST_F(PolicyAgentTest, AutoActsWithTheTetheredHeadWhenThereIsOne) {
  EXPECT_EQ(PolicyAgent(options("six.ckpt")).head(), 0);
  EXPECT_EQ(PolicyAgent(options("tethered.ckpt")).head(), 1);
  PolicyAgentOptions act = options("tethered.ckpt");
  act.head = Head::kAct;
  EXPECT_EQ(PolicyAgent(act).head(), 0);
  PolicyAgentOptions tether = options("six.ckpt");
  tether.head = Head::kTether;
  try {
    PolicyAgent a(tether);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("--head tether: " + path("six.ckpt") + " has one actor-critic head"),
              std::string::npos)
        << e.what();
  }
  // the tethered head starts identical to the acting one: both heads give one distribution
  PolicyAgent t(options("tethered.ckpt")), a(act);
  const client::SessionInfo s = session(client::Mode::kGt, 320, 240);
  EXPECT_EQ(play(t, s, "1", 2, 1), play(a, s, "1", 2, 1));
}

TEST_F(PolicyAgentTest, RefusesASessionItCannotPlayBeforeAnyEpisode) {
  auto message = [](auto f) {
    try {
      f();
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  PolicyAgent six(options("six.ckpt"));
  EXPECT_NE(message([&] { six.begin(session(client::Mode::kGt, 320, 240, 4)); })
                .find("the policy has 6 actions but the server's session uses 4"),
            std::string::npos);
  EXPECT_NE(message([&] { six.begin(session(client::Mode::kChallenge, 640, 480)); }).find("needs --segmenter FILE"),
            std::string::npos);
  PolicyAgentOptions gt = options("four.ckpt");
  gt.semantics = Semantics::kGroundTruth;
  PolicyAgent four(gt);
  EXPECT_NE(message([&] { four.begin(session(client::Mode::kChallenge, 640, 480, 4)); })
                .find("--gt-semantics: the server's session sends no semantics"),
            std::string::npos);
  EXPECT_EQ(message([&] { four.begin(session(client::Mode::kGt, 640, 480, 4)); }), "no error");
  // files
  EXPECT_NE(message([&] { PolicyAgent a(options("missing.ckpt")); }).find("no such checkpoint file"), std::string::npos);
  EXPECT_NE(message([&] { PolicyAgent a(options("rednet18.ckpt")); }).find("is a segmenter checkpoint, not a policy"),
            std::string::npos);
  PolicyAgentOptions swapped = options("six.ckpt");
  swapped.semantics = Semantics::kSegmenter;
  swapped.segmenter = path("four.ckpt");
  EXPECT_NE(message([&] { PolicyAgent a(swapped); }).find("is a policy checkpoint, not a segmenter"), std::string::npos);
  // a frame that is not what the session said
  six.begin(session(client::Mode::kGt, 320, 240));
  Frame bad = frame(1);
  bad.depth.pop_back();
  EXPECT_NE(message([&] { six.act(bad.view()); }).find("observation: 320x240"), std::string::npos);
  Frame goal = frame(1);
  goal.header.objectgoal = 21;
  EXPECT_NE(message([&] { six.act(goal.view()); }).find("objectgoal 21 is not a goal category"), std::string::npos);
}

TEST_F(PolicyAgentTest, ASegmenterGivesTheSemanticsInChallengeMode) {
  PolicyAgentOptions o = options("six.ckpt");
  o.semantics = Semantics::kSegmenter;
  o.segmenter = path("rednet18.ckpt");
  PolicyAgent agent(o);
  EXPECT_NE(agent.describe().find("segmenter " + path("rednet18.ckpt") + " (ResNet-18, base 64, 640x480)"), std::string::npos);
  // the challenge's 480x640 (multiples of 32) and a 240x320 frame (padded for RedNet)
  for (const int scale : {2, 1}) {
    client::SessionInfo s = session(client::Mode::kChallenge, 320 * scale, 240 * scale);
    Frame f = frame(3, scale);
    f.semantic.clear();  // challenge mode sends none
    agent.begin(s);
    agent.reset(s, episode("1"), f.view());
    const int a = static_cast<int>(agent.act(f.view()));
    EXPECT_GE(a, 0);
    EXPECT_LT(a, 6);
    // only void and the goal categories' mpcat40 ids
    ASSERT_EQ(agent.last_semantic().size(), 240u * 320u);
    for (const int32_t id : agent.last_semantic())
      ASSERT_TRUE(id == mpcat40::kVoid || goal_category_of_mpcat40(id) >= 0) << id;
    EXPECT_FLOAT_EQ(agent.last_sge(), semantic_goal_fraction(agent.last_semantic(), 0));
  }
}

}  // namespace
}  // namespace onav::policy
