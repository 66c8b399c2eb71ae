// The request handler in process, with no DDS: the session logic, the protocol's call order,
// every kind of bad request (each gets its status, names the problem and changes nothing),
// lost and hung agents, restarts, and a seeded fuzz loop of malformed requests.
#include "server/service/handler.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <fstream>
#include <map>
#include <thread>
#include <random>

#include "common/check.h"
#include "tests/integration/test_split.h"

namespace onav::service {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

// A client as RpcClient numbers its requests: key, seq, the session from hello.
struct FakeClient {
  std::string key;
  uint64_t seq = 0;
  std::string session;
};

rpc::Incoming incoming(const FakeClient& c, int32_t call, uint64_t seq, int32_t action = 0) {
  rpc::Incoming in;
  in.client = c.key;
  in.request = msg::make_request(call);
  msg::set(in.request.client, c.key);
  in.request.seq = seq;
  in.request.protocol_version = msg::kProtocolVersion;
  msg::set(in.request.session, c.session);
  in.request.action = action;
  in.received = Clock::now();
  return in;
}

std::string error_of(const objectnav_Reply& r) { return std::string(msg::get(r.error)); }

// the episode a reset reply started: challenge mode names it by its opaque handle only, which
// only the server side can turn back into the episode's id
std::string episode_id_of(RequestHandler& h, const objectnav_Reply& r) {
  const std::string handle(msg::get(r.episode.handle));
  for (size_t i = 0; i < h.run().size(); ++i) {
    if (h.run().handle(i) == handle) return h.run().episode(i).episode_id;
  }
  return "";
}

class HandlerTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    split_ = new testing::TestSplit(testing::cached_split(ONAV_TEST_CACHE_DIR));
    renderer_ = new sim::Renderer({}, Log::silent());
  }
  static void TearDownTestSuite() {
    delete renderer_;
    delete split_;
  }
  void SetUp() override {
    run_ = fs::temp_directory_path() / ("onav-handler-test-" + std::to_string(::getpid()) + "-" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(run_);
  }
  void TearDown() override { fs::remove_all(run_); }

  ServiceOptions options(onav::Mode mode = onav::Mode::kChallenge) const {
    ServiceOptions o;
    o.split = split_->split();
    o.scenes = split_->scenes();
    o.run_dir = run_;
    o.mode = mode;
    o.server_id = "test-server";
    return o;
  }

  // one call as a well-behaved client makes it (the next seq)
  static objectnav_Reply send(RequestHandler* h, FakeClient* c, int32_t call, int32_t action = 0) {
    objectnav_Reply r = msg::make_reply(objectnav_STATUS_OK);
    h->handle(incoming(*c, call, ++c->seq, action), &r);
    return r;
  }
  static FakeClient hello(RequestHandler* h, const std::string& key, const std::string& agent = "test-agent") {
    FakeClient c{key};
    rpc::Incoming in = incoming(c, objectnav_CALL_HELLO, ++c.seq);
    msg::set(in.request.agent, agent);
    objectnav_Reply r = msg::make_reply(objectnav_STATUS_OK);
    h->handle(in, &r);
    EXPECT_EQ(r.status, objectnav_STATUS_OK) << error_of(r);
    c.session = std::string(msg::get(r.session));
    return c;
  }
  // plays an episode to its end with MOVE_FORWARD ... STOP after `steps` actions
  static objectnav_Reply play(RequestHandler* h, FakeClient* c, int steps) {
    objectnav_Reply r = send(h, c, objectnav_CALL_RESET);
    EXPECT_EQ(r.status, objectnav_STATUS_OK) << error_of(r);
    for (int i = 0; i + 1 < steps; ++i) {
      r = send(h, c, objectnav_CALL_ACT_ON_ENVIRONMENT, 1 + i % 3);
      EXPECT_EQ(r.status, objectnav_STATUS_OK) << error_of(r);
    }
    r = send(h, c, objectnav_CALL_ACT_ON_ENVIRONMENT, 0);
    EXPECT_EQ(r.status, objectnav_STATUS_OK) << error_of(r);
    EXPECT_TRUE(r.episode_over);
    EXPECT_TRUE(r.has_metrics);
    return r;
  }
  std::vector<std::string> journal_lines() const {
    std::ifstream in(run_ / "episodes.jsonl");
    std::vector<std::string> lines;
    for (std::string line; std::getline(in, line);) lines.push_back(line);
    return lines;
  }

  static testing::TestSplit* split_;
  static sim::Renderer* renderer_;
  fs::path run_;
};
testing::TestSplit* HandlerTest::split_ = nullptr;
sim::Renderer* HandlerTest::renderer_ = nullptr;

TEST_F(HandlerTest, HelloDescribesTheChallengeSession) {
  RequestHandler h(options(), renderer_, Log::silent());
  FakeClient c{"client-a"};
  objectnav_Reply r = send(&h, &c, objectnav_CALL_HELLO);
  ASSERT_EQ(r.status, objectnav_STATUS_OK) << error_of(r);
  EXPECT_FALSE(msg::get(r.session).empty());
  EXPECT_EQ(r.hello.protocol_version, msg::kProtocolVersion);
  EXPECT_EQ(r.hello.mode, objectnav_MODE_CHALLENGE);
  EXPECT_EQ(r.hello.num_actions, 6u);
  EXPECT_EQ(r.hello.width, 640u);
  EXPECT_EQ(r.hello.height, 480u);
  EXPECT_EQ(r.hello.gps_size, 2u);
  EXPECT_FALSE(r.hello.semantics);
  EXPECT_EQ(r.hello.max_steps, 500u);
  EXPECT_FLOAT_EQ(r.hello.success_distance, 0.1f);
  EXPECT_EQ(r.num_episodes, h.split_episodes());
  EXPECT_EQ(h.sessions(), 1u);
}

TEST_F(HandlerTest, ChallengeModeSendsNoSemanticsAndGtModeDoes) {
  for (const onav::Mode mode : {onav::Mode::kChallenge, onav::Mode::kGt}) {
    fs::remove_all(run_);
    RequestHandler h(options(mode), renderer_, Log::silent());
    FakeClient c = hello(&h, "client-a");
    objectnav_Reply r = send(&h, &c, objectnav_CALL_RESET);
    ASSERT_EQ(r.status, objectnav_STATUS_OK) << error_of(r);
    ASSERT_TRUE(r.has_observation);
    const objectnav_Observation& o = r.observation;
    EXPECT_EQ(o.rgb._length, 640u * 480u * 3u);
    EXPECT_EQ(o.depth._length, 640u * 480u);
    EXPECT_EQ(o.semantic._length, mode == onav::Mode::kGt ? 640u * 480u : 0u);
    EXPECT_EQ(o.gps_size, 2u);
    EXPECT_EQ(o.gps[2], 0.0f);
    EXPECT_EQ(o.step, 0u);
    EXPECT_GE(o.objectgoal, 0);
    EXPECT_LE(o.objectgoal, 20);
    EXPECT_FALSE(episode_id_of(h, r).empty());
    // nothing about the goal's position before the end: no metrics
    EXPECT_FALSE(r.has_metrics);
    r = send(&h, &c, objectnav_CALL_GET_METRICS);
    EXPECT_EQ(r.status, objectnav_STATUS_BAD_REQUEST);
    EXPECT_NE(error_of(r).find("in flight"), std::string::npos) << error_of(r);
  }
}

TEST_F(HandlerTest, ChallengeRepliesNameNoSceneEpisodeOrCategory) {
  const task::Dataset dataset = task::read_dataset(split_->split());
  // every string of a reply an agent reads
  auto strings = [](const objectnav_Reply& r) {
    return std::vector<std::string>{std::string(msg::get(r.error)), std::string(msg::get(r.session)),
                                    std::string(msg::get(r.episode.episode_id)),
                                    std::string(msg::get(r.episode.scene_id)),
                                    std::string(msg::get(r.episode.object_category)),
                                    std::string(msg::get(r.episode.handle))};
  };
  for (const onav::Mode mode : {onav::Mode::kChallenge, onav::Mode::kGt}) {
    ServiceOptions o = options(mode);
    o.run_dir = run_ / std::string(onav::mode_name(mode));
    RequestHandler h(o, renderer_, Log::silent());
    FakeClient c = hello(&h, "client-a");
    for (size_t i = 0; i < 2; ++i) {
      const task::Episode& e = dataset.episodes[i];
      const objectnav_Reply reset = send(&h, &c, objectnav_CALL_RESET);
      ASSERT_EQ(reset.status, objectnav_STATUS_OK) << error_of(reset);
      const objectnav_Reply step = send(&h, &c, objectnav_CALL_ACT_ON_ENVIRONMENT, 2);
      ASSERT_EQ(step.status, objectnav_STATUS_OK) << error_of(step);
      // the handle: 16 hex digits, the run's for this episode, in both modes
      const std::string handle(msg::get(reset.episode.handle));
      EXPECT_EQ(handle.size(), 16u);
      EXPECT_EQ(handle, h.run().handle(i));
      EXPECT_EQ(reset.episode.index, i);
      EXPECT_GE(reset.observation.objectgoal, 0);
      if (mode == onav::Mode::kChallenge) {
        // nothing an agent could look a map up by, in the reset or the step
        for (const objectnav_Reply* r : {&reset, &step}) {
          EXPECT_TRUE(msg::get(r->episode.episode_id).empty());
          EXPECT_TRUE(msg::get(r->episode.scene_id).empty());
          EXPECT_TRUE(msg::get(r->episode.object_category).empty());
          EXPECT_FALSE(r->has_metrics);
          const std::string scene = fs::path(e.scene_id).stem().string();
          for (const std::string& text : strings(*r)) {
            EXPECT_EQ(text.find(scene), std::string::npos) << text;
            EXPECT_EQ(text.find(e.object_category), std::string::npos) << text;
            if (e.episode_id.size() > 2) {
              EXPECT_EQ(text.find(e.episode_id), std::string::npos) << text;
            }
          }
        }
        // a refusal names the episode by its handle too
        const objectnav_Reply refused = send(&h, &c, objectnav_CALL_RESET);
        EXPECT_EQ(refused.status, objectnav_STATUS_BAD_REQUEST);
        EXPECT_NE(error_of(refused).find(handle), std::string::npos) << error_of(refused);
        EXPECT_EQ(error_of(refused).find(fs::path(e.scene_id).stem().string()), std::string::npos);
      } else {
        // gt mode stays informative
        EXPECT_EQ(msg::get(reset.episode.episode_id), e.episode_id);
        EXPECT_EQ(msg::get(reset.episode.scene_id), e.scene_id);
        EXPECT_EQ(msg::get(reset.episode.object_category), e.object_category);
      }
      send(&h, &c, objectnav_CALL_ACT_ON_ENVIRONMENT, 0);
    }
  }
}

TEST_F(HandlerTest, ServesEveryEpisodeOnceInSplitOrderAndWritesResults) {
  RequestHandler h(options(), renderer_, Log::silent());
  FakeClient c = hello(&h, "client-a", "walker");
  const task::Dataset dataset = task::read_dataset(split_->split());
  for (size_t i = 0; i < dataset.episodes.size(); ++i) {
    objectnav_Reply r = send(&h, &c, objectnav_CALL_NUM_EPISODES);
    EXPECT_EQ(r.num_episodes, dataset.episodes.size() - i);
    r = send(&h, &c, objectnav_CALL_RESET);
    ASSERT_EQ(r.status, objectnav_STATUS_OK) << error_of(r);
    EXPECT_EQ(episode_id_of(h, r), dataset.episodes[i].episode_id);
    EXPECT_EQ(r.episode.index, i);
    r = send(&h, &c, objectnav_CALL_EPISODE_OVER);
    EXPECT_FALSE(r.episode_over);
    r = send(&h, &c, objectnav_CALL_ACT_ON_ENVIRONMENT, 2);
    EXPECT_EQ(r.observation.step, 1u);
    r = send(&h, &c, objectnav_CALL_ACT_ON_ENVIRONMENT, 0);
    ASSERT_EQ(r.status, objectnav_STATUS_OK) << error_of(r);
    EXPECT_TRUE(r.episode_over);
    ASSERT_TRUE(r.has_metrics);
    EXPECT_EQ(r.metrics.steps, 2u);
    EXPECT_TRUE(r.metrics.called_stop);
    r = send(&h, &c, objectnav_CALL_GET_METRICS);
    ASSERT_EQ(r.status, objectnav_STATUS_OK) << error_of(r);
    EXPECT_EQ(r.metrics.steps, 2u);
    r = send(&h, &c, objectnav_CALL_EPISODE_OVER);
    EXPECT_TRUE(r.episode_over);
    EXPECT_EQ(h.complete(), i + 1 == dataset.episodes.size());
  }
  objectnav_Reply r = send(&h, &c, objectnav_CALL_RESET);
  EXPECT_EQ(r.status, objectnav_STATUS_NO_MORE_EPISODES);
  EXPECT_NE(error_of(r).find("recorded"), std::string::npos);
  EXPECT_EQ(send(&h, &c, objectnav_CALL_NUM_EPISODES).num_episodes, 0u);
  EXPECT_EQ(send(&h, &c, objectnav_CALL_GOODBYE).status, objectnav_STATUS_OK);
  EXPECT_EQ(h.sessions(), 0u);

  // the journal: every episode once, in order, by this agent
  const std::vector<EpisodeRecord> records = h.run().records();
  ASSERT_EQ(records.size(), dataset.episodes.size());
  for (size_t i = 0; i < records.size(); ++i) {
    EXPECT_EQ(records[i].episode_id, dataset.episodes[i].episode_id);
    EXPECT_EQ(records[i].agent, "walker");
    EXPECT_EQ(records[i].session, c.session);
    EXPECT_FALSE(records[i].failed);
    EXPECT_EQ(records[i].metrics.steps, 2);
    EXPECT_EQ(records[i].server, Journal::server_identity());
  }
  h.write_results();
  std::ifstream in(run_ / "results.json");
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("\"complete\": true"), std::string::npos) << text.substr(0, 400);
  EXPECT_NE(text.find(h.dataset_hash()), std::string::npos);
  EXPECT_NE(text.find("\"agent\": \"walker\""), std::string::npos);
}

TEST_F(HandlerTest, EveryBadRequestGetsItsStatusAndChangesNothing) {
  ServiceOptions o = options();
  o.num_actions = 4;
  RequestHandler h(o, renderer_, Log::silent());
  FakeClient c = hello(&h, "client-a");

  const auto expect = [&](const objectnav_Reply& r, int32_t status, const std::string& words) {
    EXPECT_EQ(r.status, status) << msg::status_name(r.status) << ": " << error_of(r);
    EXPECT_NE(error_of(r).find(words), std::string::npos) << "'" << error_of(r) << "' lacks '" << words << "'";
    EXPECT_FALSE(r.has_observation);
    EXPECT_FALSE(r.has_metrics);
  };

  // wrong call order before an episode
  expect(send(&h, &c, objectnav_CALL_ACT_ON_ENVIRONMENT, 1), objectnav_STATUS_BAD_REQUEST, "before reset");
  expect(send(&h, &c, objectnav_CALL_GET_METRICS), objectnav_STATUS_BAD_REQUEST, "no episode has ended");

  objectnav_Reply r = send(&h, &c, objectnav_CALL_RESET);
  ASSERT_EQ(r.status, objectnav_STATUS_OK);
  // refusals name the episode as the agent knows it: by its handle
  const std::string episode(msg::get(r.episode.handle));
  r = send(&h, &c, objectnav_CALL_ACT_ON_ENVIRONMENT, 2);
  ASSERT_EQ(r.observation.step, 1u);
  const float compass = r.observation.compass;

  // unknown sessions: none, a made-up one, another client's
  FakeClient nobody{"client-b"};
  expect(send(&h, &nobody, objectnav_CALL_RESET), objectnav_STATUS_UNKNOWN_SESSION, "hello first");
  nobody.session = "no-such-session";
  expect(send(&h, &nobody, objectnav_CALL_ACT_ON_ENVIRONMENT, 1), objectnav_STATUS_UNKNOWN_SESSION, "never opened");
  FakeClient thief{"client-c", 0, c.session};
  expect(send(&h, &thief, objectnav_CALL_ACT_ON_ENVIRONMENT, 1), objectnav_STATUS_UNKNOWN_SESSION,
         "not open on server test-server for this client");

  // the wrong call at the wrong time, an action outside the space, an unknown call
  expect(send(&h, &c, objectnav_CALL_RESET), objectnav_STATUS_BAD_REQUEST, "is in flight");
  expect(send(&h, &c, objectnav_CALL_GET_METRICS), objectnav_STATUS_BAD_REQUEST, "in flight");
  expect(send(&h, &c, objectnav_CALL_ACT_ON_ENVIRONMENT, 4), objectnav_STATUS_BAD_REQUEST,
         "action 4 is outside the action space 0..3");
  expect(send(&h, &c, objectnav_CALL_ACT_ON_ENVIRONMENT, -1), objectnav_STATUS_BAD_REQUEST, "outside");
  expect(send(&h, &c, 42), objectnav_STATUS_BAD_REQUEST, "unknown call 42");

  // another protocol version
  rpc::Incoming old = incoming(c, objectnav_CALL_ACT_ON_ENVIRONMENT, ++c.seq, 1);
  old.request.protocol_version = msg::kProtocolVersion + 1;
  r = msg::make_reply(0);
  h.handle(old, &r);
  expect(r, objectnav_STATUS_VERSION_MISMATCH, "protocol version");

  // a replayed seq and an older one, not flagged as the transport's retry: refused
  r = msg::make_reply(0);
  h.handle(incoming(c, objectnav_CALL_ACT_ON_ENVIRONMENT, c.seq, 1), &r);
  expect(r, objectnav_STATUS_BAD_REQUEST, "is not after");
  r = msg::make_reply(0);
  h.handle(incoming(c, objectnav_CALL_ACT_ON_ENVIRONMENT, 2, 1), &r);
  expect(r, objectnav_STATUS_BAD_REQUEST, "out-of-order");
  r = msg::make_reply(0);
  h.handle(incoming(c, objectnav_CALL_ACT_ON_ENVIRONMENT, 0, 1), &r);
  expect(r, objectnav_STATUS_BAD_REQUEST, "seq 0");

  // nothing changed: the episode goes on from step 1 with the same heading
  r = send(&h, &c, objectnav_CALL_EPISODE_OVER);
  EXPECT_FALSE(r.episode_over);
  r = send(&h, &c, objectnav_CALL_ACT_ON_ENVIRONMENT, 1);
  ASSERT_EQ(r.status, objectnav_STATUS_OK) << error_of(r);
  EXPECT_EQ(r.observation.step, 2u);
  EXPECT_FLOAT_EQ(r.observation.compass, compass);
  EXPECT_TRUE(h.run().records().empty());
  EXPECT_EQ(h.in_flight(), 1u);
  EXPECT_EQ(h.counters().bad_request, 10u);
  EXPECT_EQ(h.counters().unknown_session, 3u);
  EXPECT_EQ(h.counters().version_mismatch, 1u);
  EXPECT_EQ(h.counters().errors, 0u);

  // after the end: act refused, get_metrics answered
  r = send(&h, &c, objectnav_CALL_ACT_ON_ENVIRONMENT, 0);
  ASSERT_TRUE(r.episode_over);
  expect(send(&h, &c, objectnav_CALL_ACT_ON_ENVIRONMENT, 1), objectnav_STATUS_BAD_REQUEST,
         "episode " + episode + " has ended");
  EXPECT_EQ(send(&h, &c, objectnav_CALL_GET_METRICS).metrics.steps, 3u);
  // a closed session is named as such
  EXPECT_EQ(send(&h, &c, objectnav_CALL_GOODBYE).status, objectnav_STATUS_OK);
  expect(send(&h, &c, objectnav_CALL_RESET), objectnav_STATUS_UNKNOWN_SESSION, "closed (goodbye)");
}

TEST_F(HandlerTest, ARetryGetsTheSameReplyAndActsOnce) {
  RequestHandler h(options(), renderer_, Log::silent());
  FakeClient c = hello(&h, "client-a");
  ASSERT_EQ(send(&h, &c, objectnav_CALL_RESET).status, objectnav_STATUS_OK);
  const objectnav_Reply first = send(&h, &c, objectnav_CALL_ACT_ON_ENVIRONMENT, 1);
  ASSERT_EQ(first.observation.step, 1u);
  const std::vector<uint8_t> rgb(first.observation.rgb._buffer,
                                 first.observation.rgb._buffer + first.observation.rgb._length);

  rpc::Incoming again = incoming(c, objectnav_CALL_ACT_ON_ENVIRONMENT, c.seq, 1);
  again.retry = true;
  objectnav_Reply r = msg::make_reply(0);
  h.handle(again, &r);
  EXPECT_EQ(r.status, objectnav_STATUS_OK);
  EXPECT_EQ(r.observation.step, 1u);
  EXPECT_EQ(r.observation.compass, first.observation.compass);
  ASSERT_EQ(r.observation.rgb._length, rgb.size());
  EXPECT_TRUE(std::equal(rgb.begin(), rgb.end(), r.observation.rgb._buffer));
  EXPECT_EQ(h.counters().replayed, 1u);
  // the next request acts once more: step 2
  EXPECT_EQ(send(&h, &c, objectnav_CALL_ACT_ON_ENVIRONMENT, 1).observation.step, 2u);

  // a retry of the final step replays its metrics and records nothing twice
  const objectnav_Reply end = send(&h, &c, objectnav_CALL_ACT_ON_ENVIRONMENT, 0);
  ASSERT_TRUE(end.has_metrics);
  again = incoming(c, objectnav_CALL_ACT_ON_ENVIRONMENT, c.seq, 0);
  again.retry = true;
  r = msg::make_reply(0);
  h.handle(again, &r);
  EXPECT_TRUE(r.has_metrics);
  EXPECT_EQ(r.metrics.steps, 3u);
  EXPECT_EQ(h.run().records().size(), 1u);
  // a retry of a seq the handler no longer holds is an error, not an action
  again = incoming(c, objectnav_CALL_ACT_ON_ENVIRONMENT, c.seq - 1, 1);
  again.retry = true;
  r = msg::make_reply(0);
  h.handle(again, &r);
  EXPECT_EQ(r.status, objectnav_STATUS_ERROR);
  EXPECT_NE(error_of(r).find("no longer held"), std::string::npos);
}

TEST_F(HandlerTest, RefusesSessionsBeyondItsLimit) {
  ServiceOptions o = options();
  o.max_sessions = 2;
  RequestHandler h(o, renderer_, Log::silent());
  FakeClient a = hello(&h, "a");
  hello(&h, "b");
  FakeClient c{"c"};
  objectnav_Reply r = send(&h, &c, objectnav_CALL_HELLO);
  EXPECT_EQ(r.status, objectnav_STATUS_SERVER_FULL);
  EXPECT_NE(error_of(r).find("limit of 2 sessions"), std::string::npos) << error_of(r);
  // a goodbye makes room
  EXPECT_EQ(send(&h, &a, objectnav_CALL_GOODBYE).status, objectnav_STATUS_OK);
  EXPECT_EQ(send(&h, &c, objectnav_CALL_HELLO).status, objectnav_STATUS_OK);
}

TEST_F(HandlerTest, AFloodOfBadRequestsIsSummarisedNotLoggedLineByLine) {
  std::vector<std::string> warnings;
  const Log log([&](LogLevel level, const std::string& m) {
    if (level == LogLevel::kWarning) warnings.push_back(m);
  });
  ServiceOptions o = options();
  o.log_window_s = 0.2;
  RequestHandler h(o, renderer_, log);
  FakeClient c = hello(&h, "flood");
  for (int i = 0; i < 50; ++i) EXPECT_EQ(send(&h, &c, objectnav_CALL_ACT_ON_ENVIRONMENT, 1).status, objectnav_STATUS_BAD_REQUEST);
  EXPECT_EQ(h.counters().bad_request, 50u);  // every one counted
  ASSERT_EQ(warnings.size(), 5u);            // five logged
  EXPECT_NE(warnings[4].find("further refusals of this client are counted"), std::string::npos) << warnings[4];
  // the next window opens with the count of what was not logged
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  send(&h, &c, objectnav_CALL_ACT_ON_ENVIRONMENT, 1);
  ASSERT_EQ(warnings.size(), 7u);
  EXPECT_NE(warnings[5].find("client flood: 45 more refused requests not logged"), std::string::npos) << warnings[5];
  // another client's refusals are its own
  FakeClient d = hello(&h, "other");
  send(&h, &d, objectnav_CALL_ACT_ON_ENVIRONMENT, 1);
  EXPECT_EQ(warnings.size(), 8u);
}

// A client key over max_request_rate is dropped unanswered (counted, the log summarised), by a
// token bucket a second deep: a burst within it passes, the key refills with time, and another
// key is not touched.
TEST_F(HandlerTest, AClientOverItsRequestRateIsDroppedAndOthersAreNot) {
  std::vector<std::string> warnings;
  const Log log([&](LogLevel level, const std::string& m) {
    if (level == LogLevel::kWarning) warnings.push_back(m);
  });
  ServiceOptions o = options();
  o.max_request_rate = 100;  // a burst of 100, then 100 a second
  RequestHandler h(o, renderer_, log);
  const FakeClient flood{"flood", 0, ""}, honest{"honest", 0, ""};
  const Clock::time_point t0 = Clock::now();
  int admitted = 0;
  for (int i = 0; i < 300; ++i) admitted += h.admit(incoming(flood, objectnav_CALL_NUM_EPISODES, i + 1), t0);
  EXPECT_EQ(admitted, 100);
  EXPECT_EQ(h.counters().rate_limited, 200u);
  EXPECT_TRUE(h.admit(incoming(honest, objectnav_CALL_NUM_EPISODES, 1), t0)) << "another key has its own bucket";
  // 0.5 s later, half a second's worth again
  admitted = 0;
  for (int i = 0; i < 100; ++i)
    admitted += h.admit(incoming(flood, objectnav_CALL_NUM_EPISODES, 400 + i), t0 + std::chrono::milliseconds(500));
  EXPECT_EQ(admitted, 50);
  ASSERT_EQ(warnings.size(), 5u) << "the drops are logged as refusals are: 5 a window, then counted";
  EXPECT_NE(warnings[0].find("dropped unanswered: over 100 requests a second"), std::string::npos) << warnings[0];
  // no limit
  o.max_request_rate = 0;
  RequestHandler unlimited(o, renderer_, Log::silent());
  for (int i = 0; i < 5000; ++i) ASSERT_TRUE(unlimited.admit(incoming(flood, objectnav_CALL_NUM_EPISODES, i + 1), t0));
}

TEST_F(HandlerTest, AClientHoldsAtMostItsShareOfSessions) {
  ServiceOptions o = options();
  o.max_sessions_per_client = 2;
  RequestHandler h(o, renderer_, Log::silent());
  FakeClient c{"greedy"};  // one client key, its seqs in order
  objectnav_Reply r = send(&h, &c, objectnav_CALL_HELLO);
  ASSERT_EQ(r.status, objectnav_STATUS_OK);
  const std::string first(msg::get(r.session));
  ASSERT_EQ(send(&h, &c, objectnav_CALL_HELLO).status, objectnav_STATUS_OK);
  r = send(&h, &c, objectnav_CALL_HELLO);
  EXPECT_EQ(r.status, objectnav_STATUS_SERVER_FULL);
  EXPECT_NE(error_of(r).find("already holds 2 open sessions"), std::string::npos) << error_of(r);
  // another client is served; a goodbye makes room for the first
  hello(&h, "other");
  c.session = first;
  EXPECT_EQ(send(&h, &c, objectnav_CALL_GOODBYE).status, objectnav_STATUS_OK);
  EXPECT_EQ(send(&h, &c, objectnav_CALL_HELLO).status, objectnav_STATUS_OK);
}

TEST_F(HandlerTest, AnAgentThatLeavesDiesOrHangsCostsItsEpisodeOnly) {
  ServiceOptions o = options();
  o.step_deadline_s = 30;
  RequestHandler h(o, renderer_, Log::silent());
  FakeClient left = hello(&h, "left"), lost = hello(&h, "lost"), hung = hello(&h, "hung"), idle = hello(&h, "idle");
  std::map<std::string, std::string> episode_of;
  for (FakeClient* c : {&left, &lost, &hung}) {
    objectnav_Reply r = send(&h, c, objectnav_CALL_RESET);
    ASSERT_EQ(r.status, objectnav_STATUS_OK);
    episode_of[c->key] = episode_id_of(h, r);
    send(&h, c, objectnav_CALL_ACT_ON_ENVIRONMENT, 1);
  }
  EXPECT_EQ(h.in_flight(), 3u);
  // no two sessions run the same episode
  EXPECT_NE(episode_of["left"], episode_of["lost"]);
  EXPECT_NE(episode_of["lost"], episode_of["hung"]);

  EXPECT_EQ(send(&h, &left, objectnav_CALL_GOODBYE).status, objectnav_STATUS_OK);
  h.client_lost("lost", "agent lost: liveliness lost");
  EXPECT_EQ(h.check_deadlines(Clock::now()), 0);
  send(&h, &idle, objectnav_CALL_NUM_EPISODES);
  // the hung one fails its episode; the idle one (between episodes) closes, losing nothing
  EXPECT_EQ(h.check_deadlines(Clock::now() + std::chrono::seconds(31)), 2);
  EXPECT_EQ(h.in_flight(), 0u);
  EXPECT_EQ(h.sessions(), 0u);
  {
    objectnav_Reply r = send(&h, &idle, objectnav_CALL_RESET);
    EXPECT_EQ(r.status, objectnav_STATUS_UNKNOWN_SESSION);
    EXPECT_NE(error_of(r).find("between episodes"), std::string::npos) << error_of(r);
  }

  std::map<std::string, EpisodeRecord> by_episode;
  for (const EpisodeRecord& r : h.run().records()) by_episode[r.episode_id] = r;
  ASSERT_EQ(by_episode.size(), 3u);
  const EpisodeRecord& l = by_episode[episode_of["left"]];
  EXPECT_TRUE(l.failed);
  EXPECT_EQ(l.failure_mode, "agent_left");
  EXPECT_EQ(l.metrics.steps, 1);
  const EpisodeRecord& d = by_episode[episode_of["lost"]];
  EXPECT_EQ(d.failure_mode, "agent_lost");
  EXPECT_EQ(d.reason, "agent lost: liveliness lost");
  const EpisodeRecord& g = by_episode[episode_of["hung"]];
  EXPECT_EQ(g.failure_mode, "deadline");
  EXPECT_NE(g.reason.find("no request for 30 s"), std::string::npos) << g.reason;

  // the hung agent hears why its session is gone
  objectnav_Reply r = send(&h, &hung, objectnav_CALL_ACT_ON_ENVIRONMENT, 1);
  EXPECT_EQ(r.status, objectnav_STATUS_UNKNOWN_SESSION);
  EXPECT_NE(error_of(r).find("deadline"), std::string::npos) << error_of(r);
  EXPECT_EQ(h.counters().episodes_failed, 3u);
}

TEST_F(HandlerTest, ARestartResumesAndReleasedEpisodesRunAgain) {
  const task::Dataset dataset = task::read_dataset(split_->split());
  std::string released;
  {
    RequestHandler h(options(), renderer_, Log::silent());
    FakeClient c = hello(&h, "a");
    for (int i = 0; i < 3; ++i) play(&h, &c, 2);
    objectnav_Reply r = send(&h, &c, objectnav_CALL_RESET);
    released = episode_id_of(h, r);
    EXPECT_EQ(released, dataset.episodes[3].episode_id);
    EXPECT_TRUE(fs::exists(run_ / "claims" / (episode_key(dataset.episodes[3].scene_id, released) + ".claim")));
    h.release_in_flight();  // SIGTERM
    EXPECT_FALSE(fs::exists(run_ / "claims" / (episode_key(dataset.episodes[3].scene_id, released) + ".claim")));
  }
  EXPECT_EQ(journal_lines().size(), 3u);
  RequestHandler h(options(), renderer_, Log::silent());
  FakeClient c = hello(&h, "b");
  EXPECT_EQ(send(&h, &c, objectnav_CALL_NUM_EPISODES).num_episodes, dataset.episodes.size() - 3);
  objectnav_Reply r = send(&h, &c, objectnav_CALL_RESET);
  EXPECT_EQ(episode_id_of(h, r), released);
}

TEST_F(HandlerTest, TwoHandlersOnOneRunDirectoryNeverShareAnEpisode) {
  RequestHandler a(options(), renderer_, Log::silent());
  RequestHandler b(options(), renderer_, Log::silent());
  FakeClient ca = hello(&a, "a"), cb = hello(&b, "b");
  std::set<std::string> seen;
  for (;;) {
    bool any = false;
    for (auto [h, c] : {std::pair{&a, &ca}, std::pair{&b, &cb}}) {
      objectnav_Reply r = send(h, c, objectnav_CALL_RESET);
      if (r.status == objectnav_STATUS_NO_MORE_EPISODES) continue;
      ASSERT_EQ(r.status, objectnav_STATUS_OK) << error_of(r);
      EXPECT_TRUE(seen.insert(episode_id_of(*h, r)).second);
      send(h, c, objectnav_CALL_ACT_ON_ENVIRONMENT, 0);
      any = true;
    }
    if (!any) break;
  }
  EXPECT_EQ(seen.size(), a.split_episodes());
  EXPECT_TRUE(a.complete());
  EXPECT_TRUE(b.complete());
  EXPECT_EQ(a.run().journal().duplicate_records(), 0);
}

TEST_F(HandlerTest, StartErrorsNameTheProblem) {
  const auto message = [&](const ServiceOptions& o) -> std::string {
    try {
      RequestHandler h(o, renderer_, Log::silent());
    } catch (const Error& e) {
      return e.what();
    }
    return "no error";
  };
  ServiceOptions o = options();
  o.split = run_ / "missing.json.gz";
  EXPECT_NE(message(o).find("no such split file"), std::string::npos) << message(o);
  fs::create_directories(run_);
  o.split = run_ / "corrupt.json.gz";
  std::ofstream(o.split) << "this is not gzip";
  EXPECT_NE(message(o).find("corrupt.json.gz"), std::string::npos) << message(o);
  o = options();
  o.scenes = run_ / "no-scenes";
  EXPECT_NE(message(o).find("no-scenes"), std::string::npos) << message(o);
  o = options(onav::Mode::kTrain);
  EXPECT_NE(message(o).find("train"), std::string::npos) << message(o);
  o = options();
  o.num_actions = 5;
  EXPECT_NE(message(o).find("num_actions"), std::string::npos) << message(o);
}

// A seeded fuzz loop over the request handler: random calls, sessions, seqs, actions,
// versions, retry flags and garbage strings. It must answer every one with a known status,
// an error text for every refusal, never crash, and keep the journal exactly-once.
TEST_F(HandlerTest, FuzzedRequestsNeverBreakIt) {
  ServiceOptions o = options();
  o.max_sessions = 4;
  RequestHandler h(o, renderer_, Log::silent());
  std::mt19937_64 rng(20261212);
  const auto pick = [&](int n) { return static_cast<int>(rng() % static_cast<uint64_t>(n)); };
  const auto garbage = [&](size_t max) {
    std::string s(static_cast<size_t>(pick(static_cast<int>(max) + 1)), '\0');
    for (char& ch : s) ch = static_cast<char>(pick(256));
    return s;
  };
  std::vector<FakeClient> clients;
  for (int i = 0; i < 5; ++i) clients.push_back(FakeClient{"fuzz-" + std::to_string(i)});
  std::vector<std::string> sessions;
  const int kRequests = 3000;
  for (int n = 0; n < kRequests; ++n) {
    FakeClient& c = clients[static_cast<size_t>(pick(static_cast<int>(clients.size())))];
    // mostly plausible calls, so that episodes do get played and ended
    const int32_t call = pick(10) < 8 ? pick(7) : pick(40) - 20;
    uint64_t seq = c.seq + 1;
    switch (pick(12)) {
      case 0:
        seq = c.seq;
        break;
      case 1:
        seq = 0;
        break;
      case 2:
        seq = c.seq > 2 ? c.seq - 2 : 1;
        break;
      case 3:
        seq = c.seq + 1 + static_cast<uint64_t>(pick(1000));
        break;
      default:
        break;
    }
    rpc::Incoming in = incoming(c, call, seq, pick(10) < 7 ? pick(6) : pick(2000) - 1000);
    in.retry = pick(20) == 0;
    switch (pick(8)) {
      case 0:
        msg::set(in.request.session, garbage(64));
        break;
      case 1:
        msg::set(in.request.session, "");
        break;
      case 2:
        if (!sessions.empty())
          msg::set(in.request.session, sessions[static_cast<size_t>(pick(static_cast<int>(sessions.size())))]);
        break;
      default:
        break;
    }
    if (pick(30) == 0) in.request.protocol_version = static_cast<uint32_t>(rng());
    if (pick(10) == 0) msg::set(in.request.agent, garbage(128));
    if (pick(50) == 0) in.client = garbage(64);
    objectnav_Reply r = msg::make_reply(objectnav_STATUS_OK);
    h.handle(in, &r);
    ASSERT_GE(r.status, objectnav_STATUS_OK);
    ASSERT_LE(r.status, objectnav_STATUS_NO_MORE_EPISODES);
    if (r.status != objectnav_STATUS_OK) {
      ASSERT_FALSE(msg::get(r.error).empty()) << "request " << n;
    }
    // the only server error a client can provoke: a retry of a reply no longer held
    if (r.status == objectnav_STATUS_ERROR) {
      ASSERT_TRUE(in.retry) << "request " << n << ": " << error_of(r);
      ASSERT_NE(error_of(r).find("no longer held"), std::string::npos) << error_of(r);
    }
    if (seq > c.seq) c.seq = seq;
    if (call == objectnav_CALL_HELLO && r.status == objectnav_STATUS_OK) {
      c.session = std::string(msg::get(r.session));
      sessions.push_back(c.session);
    }
    if (pick(200) == 0) h.client_lost(c.key, "agent lost: fuzz");
    if (pick(500) == 0) h.check_deadlines(Clock::now() + std::chrono::seconds(60));
  }
  EXPECT_GT(h.counters().ok, 100u);
  EXPECT_GT(h.counters().episodes_recorded, 0u);
  // exactly once: every record a distinct episode, as many as the handler wrote
  const std::vector<EpisodeRecord> records = h.run().records();
  std::set<std::string> keys;
  for (const EpisodeRecord& r : records) keys.insert(episode_key(r.scene_id, r.episode_id));
  EXPECT_EQ(keys.size(), records.size());
  EXPECT_EQ(records.size(), h.counters().episodes_recorded);
  EXPECT_EQ(h.run().journal().duplicate_records(), 0);
  std::printf("fuzz: %d requests, %llu ok, %llu bad, %llu unknown session, %llu episodes recorded\n", kRequests,
              static_cast<unsigned long long>(h.counters().ok),
              static_cast<unsigned long long>(h.counters().bad_request),
              static_cast<unsigned long long>(h.counters().unknown_session),
              static_cast<unsigned long long>(h.counters().episodes_recorded));
}

}  // namespace
}  // namespace onav::service
