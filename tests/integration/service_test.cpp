// The evaluation service end to end: real onav-server and onav-agent processes over real DDS
// on loopback (a domain of each test process's own), on a small generated split. Agents,
// servers killed with SIGKILL mid-run, two agents, two servers on one run directory, every
// kind of bad request sent as raw DDS samples, deadlines, start errors.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <fstream>
#include <map>
#include <memory>
#include <set>

#include "agent/client/env_client.h"
#include "common/check.h"
#include "idl/dds.h"
#include "idl/rpc.h"
#include "server/service/journal.h"
#include "server/service/results.h"
#include "server/task/dataset.h"
#include "tests/integration/process.h"
#include "tests/integration/test_split.h"
#include "tests/support/allocation_counter.h"

namespace onav {
namespace {

namespace fs = std::filesystem;
using service::EpisodeRecord;
using testing::Process;

class ServiceTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    testing::use_repo_dds_config(ONAV_DDS_CONFIG);
    split_ = new testing::TestSplit(testing::cached_split(ONAV_TEST_CACHE_DIR));
    const task::Dataset dataset = task::read_dataset(split_->split());
    keys_ = new std::set<std::string>;
    for (const task::Episode& e : dataset.episodes) keys_->insert(service::episode_key(e.scene_id, e.episode_id));
  }
  static void TearDownTestSuite() {
    delete split_;
    delete keys_;
  }
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("onav-service-test-" + std::to_string(::getpid()) + "-" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    run_ = dir_ / "run";
    domain_ = testing::test_domain();
  }
  void TearDown() override {
    // the logs of every process, when something failed
    if (HasFailure()) testing::print_logs(dir_);
    processes_.clear();
    if (!HasFailure()) fs::remove_all(dir_);
  }

  Process* start(const std::string& binary, const std::vector<std::string>& args, const std::string& log) {
    processes_.push_back(std::make_unique<Process>(binary, args, dir_ / (log + ".log")));
    return processes_.back().get();
  }
  Process* server(const std::string& log = "server", std::vector<std::string> extra = {}, uint32_t domain = 0) {
    std::vector<std::string> args = {"--split",  split_->split().string(),
                                     "--scenes", split_->scenes().string(),
                                     "--out",    run_.string(),
                                     "--domain", std::to_string(domain ? domain : domain_)};
    for (const auto& [option, value] : {std::pair{"--mode", "challenge"}, std::pair{"--progress-interval", "1"}}) {
      if (std::find(extra.begin(), extra.end(), option) == extra.end()) args.insert(args.end(), {option, value});
    }
    args.insert(args.end(), extra.begin(), extra.end());
    return start(ONAV_SERVER_BIN, args, log);
  }
  Process* agent(const std::string& name, std::vector<std::string> extra = {}, uint32_t domain = 0) {
    std::vector<std::string> args = {"play", "--baseline", "random", "--name", name,
                                     "--domain", std::to_string(domain ? domain : domain_), "--quiet"};
    // defaults that `extra` may override: short episodes (~10 steps), a fixed seed
    for (const auto& [option, value] : {std::pair{"--stop-probability", "0.1"}, std::pair{"--seed", "7"}}) {
      if (std::find(extra.begin(), extra.end(), option) == extra.end()) args.insert(args.end(), {option, value});
    }
    args.insert(args.end(), extra.begin(), extra.end());
    return start(ONAV_AGENT_BIN, args, name);
  }

  std::vector<EpisodeRecord> records() const {
    std::vector<EpisodeRecord> out;
    std::ifstream in(run_ / "episodes.jsonl");
    for (std::string line; std::getline(in, line);) out.push_back(service::record_from_json(line));
    return out;
  }
  size_t journal_lines() const {
    std::ifstream in(run_ / "episodes.jsonl");
    size_t n = 0;
    for (std::string line; std::getline(in, line);) ++n;
    return n;
  }
  // every episode of the split exactly once
  void expect_exactly_once(const std::vector<EpisodeRecord>& rs) const {
    std::map<std::string, int> seen;
    for (const EpisodeRecord& r : rs) ++seen[service::episode_key(r.scene_id, r.episode_id)];
    for (const auto& [key, n] : seen) EXPECT_EQ(n, 1) << key << " recorded " << n << " times";
    for (const std::string& key : *keys_) EXPECT_EQ(seen.count(key), 1u) << key << " never recorded";
    EXPECT_EQ(rs.size(), keys_->size());
  }
  std::string results() const {
    std::ifstream in(run_ / "results.json");
    return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  bool no_claims() const {
    return !fs::exists(run_ / "claims") || fs::is_empty(run_ / "claims") ||
           (std::distance(fs::directory_iterator(run_ / "claims"), fs::directory_iterator()) == 1 &&
            fs::exists(run_ / "claims" / ".takeover.lock"));
  }

  static testing::TestSplit* split_;
  static std::set<std::string>* keys_;
  fs::path dir_, run_;
  uint32_t domain_ = 0;
  std::vector<std::unique_ptr<Process>> processes_;
};
testing::TestSplit* ServiceTest::split_ = nullptr;
std::set<std::string>* ServiceTest::keys_ = nullptr;

TEST_F(ServiceTest, ARandomAgentCompletesTheSplit) {
  Process* s = server("server", {"--trace"});
  Process* a = agent("random-1");
  EXPECT_EQ(a->wait(120), 0) << a->output();
  EXPECT_EQ(s->wait(30), 0) << s->output();
  const std::vector<EpisodeRecord> rs = records();
  expect_exactly_once(rs);
  for (const EpisodeRecord& r : rs) {
    EXPECT_FALSE(r.failed) << r.episode_id << ": " << r.reason;
    EXPECT_EQ(r.agent, "random-1");
    // the trace of every episode, as long as the episode
    const service::TraceFile t =
        service::read_trace(run_ / "traces" / (service::episode_key(r.scene_id, r.episode_id) + ".jsonl"));
    EXPECT_EQ(static_cast<int>(t.steps.size()), r.metrics.steps);
  }
  const std::string res = results();
  EXPECT_NE(res.find("\"complete\": true"), std::string::npos) << res.substr(0, 300);
  EXPECT_NE(res.find("\"episodes\": 20"), std::string::npos);
  EXPECT_NE(res.find("\"agent\": \"random-1\""), std::string::npos);
  EXPECT_TRUE(no_claims());
  // the printed table
  Process* p = start(ONAV_SERVER_BIN, {"--print-results", run_.string()}, "print");
  EXPECT_EQ(p->wait(10), 0);
  EXPECT_NE(p->output().find("20 of 20 episodes"), std::string::npos) << p->output();
}

TEST_F(ServiceTest, AKilledAgentCostsItsEpisodeAndTheNextAgentFinishes) {
  Process* s = server();
  // forward never calls STOP: it is always in the middle of a 500-step episode
  Process* a = start(ONAV_AGENT_BIN,
                     {"play", "--baseline", "forward", "--name", "doomed", "--domain", std::to_string(domain_)}, "doomed");
  ASSERT_TRUE(testing::eventually(
      [&] { return s->output().find("opened: agent 'doomed'") != std::string::npos || a->wait(0) >= 0; }, 30));
  ASSERT_EQ(a->wait(0), -1) << a->output();
  std::this_thread::sleep_for(std::chrono::milliseconds(700));
  a->kill(SIGKILL);
  EXPECT_EQ(a->wait(5), 128 + SIGKILL);
  // the server notices (liveliness, ~2 s) and records the episode failed
  ASSERT_TRUE(testing::eventually([&] { return journal_lines() >= 1; }, 15)) << s->output();
  Process* b = agent("rescuer");
  EXPECT_EQ(b->wait(120), 0) << b->output();
  EXPECT_EQ(s->wait(30), 0) << s->output();
  const std::vector<EpisodeRecord> rs = records();
  expect_exactly_once(rs);
  int failed = 0;
  for (const EpisodeRecord& r : rs) {
    if (!r.failed) continue;
    ++failed;
    EXPECT_EQ(r.agent, "doomed");
    EXPECT_EQ(r.failure_mode, "agent_lost");
    EXPECT_EQ(r.reason, "agent lost: liveliness lost");
    EXPECT_GT(r.metrics.steps, 0);
  }
  EXPECT_EQ(failed, 1);
  EXPECT_TRUE(no_claims());
}

TEST_F(ServiceTest, AServerKilledMidRunResumesWithNothingLostOrDoubled) {
  Process* s1 = server("server-1");
  Process* a = agent("first", {"--stop-probability", "0.03", "--timeout", "5"});
  ASSERT_TRUE(testing::eventually([&] { return journal_lines() >= 5 || a->wait(0) >= 0; }, 60)) << s1->output();
  ASSERT_EQ(a->wait(0), -1) << a->output();
  s1->kill(SIGKILL);
  EXPECT_EQ(s1->wait(5), 128 + SIGKILL);
  const size_t before = journal_lines();
  EXPECT_LT(before, keys_->size());
  // the first agent's requests go to the dead server: it gives up
  a->kill(SIGKILL);
  a->wait(5);

  Process* s2 = server("server-2");
  Process* b = agent("second");
  EXPECT_EQ(b->wait(120), 0) << b->output();
  EXPECT_EQ(s2->wait(30), 0) << s2->output();
  const std::vector<EpisodeRecord> rs = records();
  expect_exactly_once(rs);
  size_t by_first = 0;
  for (const EpisodeRecord& r : rs) {
    EXPECT_FALSE(r.failed) << r.episode_id << ": " << r.reason;
    by_first += r.agent == "first" ? 1 : 0;
  }
  EXPECT_EQ(by_first, before);
  EXPECT_NE(s2->output().find(std::to_string(before) + "/20 episodes"), std::string::npos) << s2->output();
  EXPECT_TRUE(no_claims());
}

TEST_F(ServiceTest, TwoAgentsAtOnceShareTheSplit) {
  Process* s = server();
  Process* a = agent("alpha", {"--stop-probability", "0.05", "--seed", "1"});
  Process* b = agent("beta", {"--stop-probability", "0.05", "--seed", "2"});
  EXPECT_EQ(a->wait(120), 0) << a->output();
  EXPECT_EQ(b->wait(120), 0) << b->output();
  EXPECT_EQ(s->wait(30), 0) << s->output();
  const std::vector<EpisodeRecord> rs = records();
  expect_exactly_once(rs);
  std::map<std::string, int> per_agent;
  for (const EpisodeRecord& r : rs) ++per_agent[r.agent];
  EXPECT_GT(per_agent["alpha"], 0);
  EXPECT_GT(per_agent["beta"], 0);
  EXPECT_NE(results().find("\"agent\": \"alpha,beta\""), std::string::npos);
}

TEST_F(ServiceTest, TwoServersShareOneSplitAndOneRunDirectory) {
  // two "machines": each server with its agent on a domain of its own, one run directory
  const uint32_t other = 10 + (domain_ - 10 + 100) % 200;
  Process* s1 = server("server-1");
  Process* s2 = server("server-2", {}, other);
  Process* a = agent("agent-1", {"--stop-probability", "0.05"});
  Process* b = agent("agent-2", {"--stop-probability", "0.05"}, other);
  EXPECT_EQ(a->wait(120), 0) << a->output();
  EXPECT_EQ(b->wait(120), 0) << b->output();
  EXPECT_EQ(s1->wait(30), 0) << s1->output();
  EXPECT_EQ(s2->wait(30), 0) << s2->output();
  const std::vector<EpisodeRecord> rs = records();
  expect_exactly_once(rs);
  std::set<std::string> servers;
  for (const EpisodeRecord& r : rs) servers.insert(r.server);
  EXPECT_EQ(servers.size(), 2u);
  EXPECT_NE(results().find("\"complete\": true"), std::string::npos);
}

// A client that writes raw request samples (any seq, version, session) and reads the replies
// of its key, as a broken or hostile agent would.
class RawClient {
 public:
  RawClient(uint32_t domain, std::string key)
      : key_(std::move(key)),
        participant_(domain),
        request_topic_(participant_, "onav_objectnav_request", objectnav_Request_desc),
        reply_topic_(participant_, "onav_objectnav_reply", objectnav_Reply_desc),
        publisher_(participant_, partition_qos(rpc::request_partition("objectnav", key_))),
        writer_(publisher_, request_topic_, writer_qos()),
        subscriber_(participant_, partition_qos(rpc::reply_partition("objectnav", key_))),
        reader_(subscriber_, reply_topic_, dds::Qos{}) {}

  bool wait_for_server(double seconds) {
    // the server's reply writer for this key appears with its first reply
    return testing::eventually([&] { return writer_.matched() > 0; }, seconds);
  }
  objectnav_Request request(int32_t call, uint64_t seq) const {
    objectnav_Request r = msg::make_request(call);
    msg::set(r.client, key_);
    r.seq = seq;
    r.protocol_version = msg::kProtocolVersion;
    msg::set(r.session, session);
    return r;
  }
  void send(const objectnav_Request& r) const { writer_.write(&r); }
  // the reply to `seq` within `seconds`; false when none came
  bool receive(uint64_t seq, double seconds) {
    return testing::eventually(
        [&] {
          dds::SampleInfo info;
          while (reader_.take(&reply.get(), &info)) {
            if (info.valid && reply->seq == seq) return true;
          }
          return false;
        },
        seconds);
  }
  // send + receive, failing the test when no reply comes
  const objectnav_Reply& call(const objectnav_Request& r) {
    send(r);
    EXPECT_TRUE(receive(r.seq, 10)) << "no reply to " << msg::call_name(r.call) << " seq " << r.seq;
    return reply.get();
  }

  std::string session;
  msg::OwnedReply reply;

 private:
  static dds::Qos writer_qos() {
    dds::Qos q;
    q.history = dds::Qos::History::kKeepAll;
    q.liveliness_lease_s = 2;
    return q;
  }
  static dds::Qos partition_qos(const std::string& p) {
    dds::Qos q;
    q.partitions = {p};
    return q;
  }
  std::string key_;
  dds::Participant participant_;
  dds::Topic request_topic_, reply_topic_;
  dds::Publisher publisher_;  // in its key's request partition, as RpcClient writes
  dds::Writer writer_;
  dds::Subscriber subscriber_;
  dds::Reader reader_;
};

std::string error_of(const objectnav_Reply& r) { return std::string(msg::get(r.error)); }

TEST_F(ServiceTest, EveryKindOfBadRequestGetsItsStatusAndChangesNothing) {
  Process* s = server("server", {"--actions", "4"});
  RawClient c(domain_, "raw-" + std::to_string(::getpid()));
  ASSERT_TRUE(c.wait_for_server(30)) << s->output();
  const auto expect = [&](const objectnav_Reply& r, int32_t status, const std::string& words) {
    EXPECT_EQ(r.status, status) << msg::status_name(r.status) << ": " << error_of(r);
    EXPECT_NE(error_of(r).find(words), std::string::npos) << "'" << error_of(r) << "' lacks '" << words << "'";
    EXPECT_FALSE(r.has_observation);
  };

  // another protocol version; seq 0
  objectnav_Request rq = c.request(objectnav_CALL_HELLO, 1);
  rq.protocol_version = msg::kProtocolVersion + 1;
  expect(c.call(rq), objectnav_STATUS_VERSION_MISMATCH, "speaks version " + std::to_string(msg::kProtocolVersion));
  expect(c.call(c.request(objectnav_CALL_HELLO, 0)), objectnav_STATUS_BAD_REQUEST, "seq 0");

  // hello, then calls out of order and on unknown sessions
  const objectnav_Reply& hello = c.call(c.request(objectnav_CALL_HELLO, 2));
  ASSERT_EQ(hello.status, objectnav_STATUS_OK) << error_of(hello);
  EXPECT_EQ(hello.hello.num_actions, 4u);
  const std::string session(msg::get(hello.session));
  c.session = "not-a-session";
  expect(c.call(c.request(objectnav_CALL_RESET, 3)), objectnav_STATUS_UNKNOWN_SESSION, "never opened");
  c.session = session;
  expect(c.call(c.request(objectnav_CALL_ACT_ON_ENVIRONMENT, 4)), objectnav_STATUS_BAD_REQUEST, "before reset");
  const objectnav_Reply& reset = c.call(c.request(objectnav_CALL_RESET, 5));
  ASSERT_EQ(reset.status, objectnav_STATUS_OK) << error_of(reset);
  EXPECT_EQ(reset.observation.rgb._length, 640u * 480u * 3u);
  EXPECT_EQ(reset.observation.semantic._length, 0u);  // challenge mode
  expect(c.call(c.request(objectnav_CALL_RESET, 6)), objectnav_STATUS_BAD_REQUEST, "in flight");
  rq = c.request(objectnav_CALL_ACT_ON_ENVIRONMENT, 7);
  rq.action = 4;  // LOOK_UP: outside the 4-action space
  expect(c.call(rq), objectnav_STATUS_BAD_REQUEST, "outside the action space 0..3");
  expect(c.call(c.request(42, 8)), objectnav_STATUS_BAD_REQUEST, "unknown call 42");
  expect(c.call(c.request(objectnav_CALL_GET_METRICS, 9)), objectnav_STATUS_BAD_REQUEST, "in flight");

  // a step, then its retry after the retry interval: the same reply, not a second step
  rq = c.request(objectnav_CALL_ACT_ON_ENVIRONMENT, 10);
  rq.action = 2;
  const objectnav_Reply& step = c.call(rq);
  ASSERT_EQ(step.status, objectnav_STATUS_OK) << error_of(step);
  ASSERT_EQ(step.observation.step, 1u);
  const float compass = step.observation.compass;
  std::this_thread::sleep_for(std::chrono::milliseconds(1300));
  const objectnav_Reply& again = c.call(rq);
  EXPECT_EQ(again.status, objectnav_STATUS_OK);
  EXPECT_EQ(again.observation.step, 1u);
  EXPECT_EQ(again.observation.compass, compass);
  // an out-of-order (older) seq is dropped by the transport: no reply, no step
  c.send(c.request(objectnav_CALL_ACT_ON_ENVIRONMENT, 3));
  EXPECT_FALSE(c.receive(3, 1.5));
  rq = c.request(objectnav_CALL_ACT_ON_ENVIRONMENT, 11);
  rq.action = 2;
  const objectnav_Reply& next = c.call(rq);
  ASSERT_EQ(next.status, objectnav_STATUS_OK) << error_of(next);
  EXPECT_EQ(next.observation.step, 2u);  // one step more, not two

  // goodbye mid-episode: recorded failed; the session is gone
  EXPECT_EQ(c.call(c.request(objectnav_CALL_GOODBYE, 12)).status, objectnav_STATUS_OK);
  expect(c.call(c.request(objectnav_CALL_RESET, 13)), objectnav_STATUS_UNKNOWN_SESSION, "closed (goodbye)");

  s->kill(SIGTERM);
  EXPECT_EQ(s->wait(10), 128 + SIGTERM) << s->output();
  const std::vector<EpisodeRecord> rs = records();
  ASSERT_EQ(rs.size(), 1u);
  EXPECT_EQ(rs[0].failure_mode, "agent_left");
  EXPECT_EQ(rs[0].metrics.steps, 2);
  // a log line per refusal, and the counters
  const std::string log = s->output();
  EXPECT_NE(log.find("act_on_environment: BAD_REQUEST: action 4 is outside"), std::string::npos) << log;
  EXPECT_NE(log.find("5 bad, 2 unknown session"), std::string::npos) << log;
}

// What an agent receives in challenge mode, as it arrives off the wire (a raw DDS reader of its
// own partition, not the client library): no scene id, episode id or category name in any field
// of a reset or a step reply, the goal as its id only, an opaque handle, and no metrics before
// the episode is over. gt mode is informative and says so.
TEST_F(ServiceTest, NothingButObservationsReachesAChallengeAgentOnTheWire) {
  std::set<std::string> withheld;  // every scene id, episode id and category name of the split
  for (const task::Episode& e : task::read_dataset(split_->split()).episodes) {
    withheld.insert(e.scene_id);
    withheld.insert(fs::path(e.scene_id).stem().string());
    withheld.insert(e.episode_id);
    withheld.insert(e.object_category);
  }
  // every byte of the reply struct: its bounded strings are inline, so this covers each of them
  const auto leaks = [&](const objectnav_Reply& r) {
    const std::string bytes(reinterpret_cast<const char*>(&r), sizeof r);
    std::string found;
    for (const std::string& w : withheld)
      if (w.size() >= 3 && bytes.find(w) != std::string::npos) found += "'" + w + "' ";
    return found;
  };
  for (const char* mode : {"challenge", "gt"}) {
    SCOPED_TRACE(mode);
    fs::remove_all(run_);
    Process* s = server(std::string("server-") + mode, {"--mode", mode});
    RawClient c(domain_, std::string("leak-") + mode + "-" + std::to_string(::getpid()));
    ASSERT_TRUE(c.wait_for_server(30)) << s->output();
    const objectnav_Reply& hello = c.call(c.request(objectnav_CALL_HELLO, 1));
    ASSERT_EQ(hello.status, objectnav_STATUS_OK) << error_of(hello);
    c.session = std::string(msg::get(hello.session));
    const bool challenge = std::string(mode) == "challenge";
    const objectnav_Reply& reset = c.call(c.request(objectnav_CALL_RESET, 2));
    ASSERT_EQ(reset.status, objectnav_STATUS_OK) << error_of(reset);
    EXPECT_TRUE(reset.has_observation);
    EXPECT_FALSE(reset.has_metrics);
    EXPECT_FALSE(std::string(msg::get(reset.episode.handle)).empty());
    EXPECT_GE(reset.observation.objectgoal, 0);
    if (challenge) {
      EXPECT_EQ(leaks(reset), "");
      EXPECT_EQ(msg::get(reset.episode.scene_id), "");
      EXPECT_EQ(msg::get(reset.episode.episode_id), "");
      EXPECT_EQ(msg::get(reset.episode.object_category), "");
    } else {
      EXPECT_NE(leaks(reset), "") << "gt mode names its episode";
    }
    objectnav_Request act = c.request(objectnav_CALL_ACT_ON_ENVIRONMENT, 3);
    act.action = 1;  // MOVE_FORWARD
    const objectnav_Reply& step = c.call(act);
    ASSERT_EQ(step.status, objectnav_STATUS_OK) << error_of(step);
    EXPECT_FALSE(step.has_metrics);
    EXPECT_FALSE(step.episode_over);
    if (challenge) EXPECT_EQ(leaks(step), "");
    const objectnav_Reply& metrics = c.call(c.request(objectnav_CALL_GET_METRICS, 4));
    EXPECT_EQ(metrics.status, objectnav_STATUS_BAD_REQUEST);
    EXPECT_FALSE(metrics.has_metrics);
    EXPECT_NE(error_of(metrics).find("in flight"), std::string::npos) << error_of(metrics);
    if (challenge) EXPECT_EQ(leaks(metrics), "");
    s->kill(SIGTERM);
    EXPECT_EQ(s->wait(10), 128 + SIGTERM) << s->output();
  }
}

// Issue 13's lock-out: a burst of 100 hellos from distinct keys of one participant that then
// vanishes (a crashed or hostile peer) must not keep an honest agent out: their sessions close
// when the participant's liveliness goes, and the honest agent is served within 5 s of that.
// (A writer per key, each in its key's request partition: the server takes a key from no other.)
TEST_F(ServiceTest, ABurstOfVanishingHellosLocksNobodyOut) {
  Process* s = server();
  {
    dds::Participant raw(domain_);
    dds::Topic topic(raw, "onav_objectnav_request", objectnav_Request_desc);
    dds::Qos q;
    q.history = dds::Qos::History::kKeepAll;
    q.liveliness_lease_s = 1;
    q.autodispose = false;
    const auto key = [](int k) { return "burst-" + std::to_string(::getpid()) + "-" + std::to_string(k); };
    std::vector<std::unique_ptr<dds::Publisher>> publishers;
    std::vector<std::unique_ptr<dds::Writer>> writers;
    for (int k = 0; k < 100; ++k) {
      dds::Qos part;
      part.partitions = {rpc::request_partition("objectnav", key(k))};
      publishers.push_back(std::make_unique<dds::Publisher>(raw, part));
      writers.push_back(std::make_unique<dds::Writer>(*publishers.back(), topic, q));
    }
    for (const auto& writer : writers) {
      ASSERT_TRUE(testing::eventually([&] { return writer->matched() > 0; }, 30)) << s->output();
    }
    for (int k = 0; k < 100; ++k) {
      objectnav_Request r = msg::make_request(objectnav_CALL_HELLO);
      msg::set(r.client, key(k));
      r.seq = 1;
      r.protocol_version = msg::kProtocolVersion;
      writers[static_cast<size_t>(k)]->write(&r);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }  // the participant vanishes without a goodbye
  const auto t0 = std::chrono::steady_clock::now();
  Process* a = agent("honest", {"--max-episodes", "1"});
  EXPECT_EQ(a->wait(60), 0) << a->output() << s->output();
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_LT(seconds, 5 + 10.0) << "an episode of ~10 steps and the server's liveliness window";
  std::vector<EpisodeRecord> rs = records();
  ASSERT_EQ(rs.size(), 1u);
  EXPECT_EQ(rs[0].agent, "honest");
  s->kill(SIGTERM);
  s->wait(10);
}

TEST_F(ServiceTest, TheClientsStepLoopAllocatesNothingAfterTheFirstEpisode) {
  server("server");
  client::EnvClient env;
  env.connect(domain_, "counted", 30);
  // the first episode: the reply's buffers grow to the observation's size
  ASSERT_TRUE(env.reset());
  for (int i = 0; i < 10; ++i) env.step(i % 3 ? Action::kTurnLeft : Action::kMoveForward);
  ASSERT_TRUE(env.step(Action::kStop));
  ASSERT_TRUE(env.reset());
  size_t bytes = 0;
  {
    testing::AllocationWindow window;
    for (int i = 0; i < 100; ++i) {
      ASSERT_FALSE(env.step(i % 3 ? Action::kTurnLeft : Action::kMoveForward));
      bytes += env.observation().rgb.size();
    }
    EXPECT_EQ(window.allocations(), 0) << "over 100 steps";
  }
  EXPECT_EQ(bytes, 100u * 640 * 480 * 3) << "every step brought a whole frame";
  env.goodbye();
}

TEST_F(ServiceTest, AHungAgentFailsItsEpisodeAtTheDeadline) {
  Process* s = server("server", {"--step-deadline", "1"});
  client::EnvClient env;
  env.connect(domain_, "sleepy", 30);
  ASSERT_TRUE(env.reset());
  env.step(Action::kMoveForward);
  std::this_thread::sleep_for(std::chrono::milliseconds(1800));
  try {
    env.step(Action::kMoveForward);
    ADD_FAILURE() << "a step after the deadline was answered";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("UNKNOWN_SESSION"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("deadline"), std::string::npos) << e.what();
  }
  const std::vector<EpisodeRecord> rs = records();
  ASSERT_EQ(rs.size(), 1u);
  EXPECT_EQ(rs[0].failure_mode, "deadline");
  EXPECT_EQ(rs[0].agent, "sleepy");
  s->kill(SIGINT);
  EXPECT_EQ(s->wait(10), 128 + SIGINT);
}

TEST_F(ServiceTest, TheClientSeesTheModeAndTheLimits) {
  // gt mode sends semantics; a full server refuses a second agent
  Process* s = server("server", {"--max-sessions", "1", "--mode", "gt"});
  client::EnvClient a;
  const client::SessionInfo& info = a.connect(domain_, "one", 30);
  EXPECT_EQ(info.mode, client::Mode::kGt);
  EXPECT_TRUE(info.semantics);
  EXPECT_EQ(info.num_episodes, keys_->size());
  ASSERT_TRUE(a.reset());
  EXPECT_EQ(a.observation().semantic.size(), 640u * 480u);
  EXPECT_EQ(a.observation().rgb.size(), 640u * 480u * 3u);
  client::EnvClient b;
  try {
    b.connect(domain_, "two", 10);
    ADD_FAILURE() << "a second session beyond --max-sessions 1";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("SERVER_FULL"), std::string::npos) << e.what();
  }
  // the episode ends with its metrics
  bool done = false;
  for (int i = 0; i < 3 && !done; ++i) done = a.step(Action::kTurnLeft);
  EXPECT_FALSE(done);
  EXPECT_TRUE(a.step(Action::kStop));
  EXPECT_EQ(a.metrics().steps, 4);
  EXPECT_TRUE(a.metrics().called_stop);
  a.goodbye();
  s->kill(SIGTERM);
  EXPECT_EQ(s->wait(10), 128 + SIGTERM);
  EXPECT_EQ(records().size(), 1u);
}

TEST_F(ServiceTest, SigtermGivesBackTheEpisodesInFlight) {
  Process* s = server();
  Process* a = start(ONAV_AGENT_BIN,
                     {"play", "--baseline", "forward", "--domain", std::to_string(domain_), "--timeout", "3"}, "forward");
  ASSERT_TRUE(testing::eventually([&] { return fs::exists(run_ / "claims") && !no_claims(); }, 30)) << s->output();
  s->kill(SIGTERM);
  EXPECT_EQ(s->wait(10), 128 + SIGTERM) << s->output();
  EXPECT_TRUE(no_claims());
  EXPECT_NE(s->output().find("1 episode(s) in flight given back"), std::string::npos) << s->output();
  EXPECT_NE(a->wait(30), 0);  // its server is gone
  for (const EpisodeRecord& r : records()) EXPECT_FALSE(r.failed);
}

TEST_F(ServiceTest, NoServerMeansAClearErrorAndStartErrorsExitOne) {
  client::EnvClient env;
  try {
    env.connect(domain_, "alone", 1.0);
    ADD_FAILURE() << "connected to nobody";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no server answered on domain " + std::to_string(domain_)), std::string::npos)
        << e.what();
  }
  std::ofstream(dir_ / "corrupt.json.gz") << "not a dataset";
  Process* p = start(ONAV_SERVER_BIN,
                     {"--split", (dir_ / "corrupt.json.gz").string(), "--scenes", split_->scenes().string(), "--out",
                      run_.string(), "--domain", std::to_string(domain_)},
                     "corrupt");
  EXPECT_EQ(p->wait(30), 1);
  EXPECT_NE(p->output().find("onav-server: " + (dir_ / "corrupt.json.gz").string()), std::string::npos) << p->output();
  p = start(
      ONAV_SERVER_BIN,
      {"--split", (dir_ / "missing.json.gz").string(), "--scenes", split_->scenes().string(), "--out", run_.string()},
      "missing");
  EXPECT_EQ(p->wait(30), 1);
  EXPECT_NE(p->output().find("no such split file"), std::string::npos) << p->output();
}

}  // namespace
}  // namespace onav
