// The step loop allocates nothing after the first episode (STYLE.md, "Model apart from data"):
// 100 steps of an environment (step + observe, both modes) and 100 act_on_environment calls
// through the request handler, after a warm-up episode, make no C++ heap allocation.
#include <gtest/gtest.h>
#include <unistd.h>

#include <memory>
#include <vector>

#include "server/service/handler.h"
#include "server/service/run.h"
#include "server/sim/renderer.h"
#include "server/task/evaluation.h"
#include "tests/integration/test_split.h"
#include "tests/support/allocation_counter.h"

namespace onav::service {
namespace {

namespace fs = std::filesystem;

// the actions of the counted steps: forward moves and turns, never STOP (an episode's end
// writes the journal, which allocates by design)
Action action_at(int i) { return i % 4 == 3 ? Action::kTurnLeft : Action::kMoveForward; }

class StepAllocationTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    split_ = new testing::TestSplit(testing::cached_split(ONAV_TEST_CACHE_DIR, 4, 5));
    renderer_ = new sim::Renderer({}, Log::silent());
  }
  static void TearDownTestSuite() {
    delete renderer_;
    delete split_;
  }
  void SetUp() override {
    run_ = fs::temp_directory_path() / ("onav-step-alloc-test-" + std::to_string(::getpid()));
    fs::remove_all(run_);
  }
  void TearDown() override { fs::remove_all(run_); }
  static testing::TestSplit* split_;
  static sim::Renderer* renderer_;
  fs::path run_;
};
testing::TestSplit* StepAllocationTest::split_ = nullptr;
sim::Renderer* StepAllocationTest::renderer_ = nullptr;

TEST(AllocationWindow, CountsTheAllocationsOfItsThread) {
  testing::AllocationWindow window;
  auto p = std::make_unique<int>(1);
  std::vector<float> v(100);
  EXPECT_EQ(window.allocations(), 2);
}

TEST_F(StepAllocationTest, TheEnvironmentStepsAndObservesWithoutAllocating) {
  const task::Dataset dataset = task::read_dataset(split_->split());
  ASSERT_GE(dataset.episodes.size(), 2u);
  sim::SceneCache scenes;
  for (const Mode mode : {Mode::kChallenge, Mode::kTrain}) {
    task::Environment env(task::config_for(mode), renderer_);
    // the first episode: buffers, the scene's upload, the navmesh query
    const auto start = [&](size_t i) {
      const task::Episode& e = dataset.episodes[i];
      env.reset(scenes.get(task::scene_path(split_->scenes(), e)), task::resolve(dataset, e));
      env.observe();
    };
    start(0);
    for (int i = 0; i < 100 && !env.done(); ++i) {
      env.step(action_at(i));
      env.observe();
    }
    start(1);
    int steps = 0;
    {
      testing::AllocationWindow window;
      for (int i = 0; i < 100 && !env.done(); ++i, ++steps) {
        env.step(action_at(i));
        env.observe();
      }
      EXPECT_EQ(window.allocations(), 0) << mode_name(mode) << ": over " << steps << " steps";
    }
    EXPECT_EQ(steps, 100);
  }
}

TEST_F(StepAllocationTest, TheHandlerAnswersStepsWithoutAllocating) {
  ServiceOptions o;
  o.split = split_->split();
  o.scenes = split_->scenes();
  o.run_dir = run_;
  o.server_id = "test";
  RequestHandler handler(o, renderer_, Log::silent());
  rpc::Incoming in;
  in.client = "client-1";
  in.request = msg::make_request(objectnav_CALL_HELLO);
  msg::set(in.request.client, in.client);
  in.request.protocol_version = msg::kProtocolVersion;
  uint64_t seq = 0;
  objectnav_Reply reply = msg::make_reply(objectnav_STATUS_OK);
  const auto call = [&](int32_t what, Action action = Action::kStop) {
    in.request.call = what;
    in.request.seq = ++seq;
    in.request.action = static_cast<int32_t>(action);
    reply = msg::make_reply(objectnav_STATUS_OK);
    handler.handle(in, &reply);
    return reply.status;
  };
  ASSERT_EQ(call(objectnav_CALL_HELLO), objectnav_STATUS_OK);
  msg::set(in.request.session, std::string(msg::get(reply.session)));
  // a warm-up episode, ended by STOP
  ASSERT_EQ(call(objectnav_CALL_RESET), objectnav_STATUS_OK);
  for (int i = 0; i < 20; ++i) ASSERT_EQ(call(objectnav_CALL_ACT_ON_ENVIRONMENT, action_at(i)), objectnav_STATUS_OK);
  ASSERT_EQ(call(objectnav_CALL_ACT_ON_ENVIRONMENT, Action::kStop), objectnav_STATUS_OK);
  ASSERT_EQ(call(objectnav_CALL_RESET), objectnav_STATUS_OK);
  testing::AllocationWindow window;
  for (int i = 0; i < 100; ++i) {
    ASSERT_EQ(call(objectnav_CALL_ACT_ON_ENVIRONMENT, action_at(i)), objectnav_STATUS_OK);
    ASSERT_FALSE(reply.episode_over);
  }
  EXPECT_EQ(window.allocations(), 0) << "over 100 act_on_environment calls";
}

}  // namespace
}  // namespace onav::service
