// The transport (idl/dds.h, idl/rpc.h) over real Cyclone DDS on loopback: participants in this
// process, and a child process (this binary re-executed) where a client must die.
// Each test process uses a domain and a service name of its own (from its pid), so parallel
// test runs do not hear each other.
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "common/check.h"
#include "idl/dds.h"
#include "idl/messages.h"
#include "idl/rpc.h"
#include "tests/support/allocation_counter.h"

namespace onav {
namespace {

using Clock = std::chrono::steady_clock;

double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

uint32_t test_domain() { return 1 + static_cast<uint32_t>(::getpid()) % 200; }

// unique per test process and test
rpc::Options test_options(const std::string& name) {
  rpc::Options o;
  o.service = "t" + std::to_string(::getpid()) + "_" + name;
  return o;
}

// A server thread: answers each request with what `answer` fills in.
class ServerThread {
 public:
  using Answer = std::function<void(const rpc::Incoming&, objectnav_Reply*)>;
  ServerThread(const rpc::Options& options, Answer answer)
      : server_(test_domain(), options), answer_(std::move(answer)), thread_([this] { run(); }) {}
  ~ServerThread() {
    stop_ = true;
    thread_.join();
  }
  rpc::RpcServer& server() { return server_; }
  std::vector<rpc::Incoming> seen() {
    std::lock_guard<std::mutex> lock(mutex_);
    return seen_;
  }
  std::vector<rpc::LostClient> lost() {
    std::lock_guard<std::mutex> lock(mutex_);
    return lost_;
  }

 private:
  void run() {
    rpc::Incoming in;
    while (!stop_) {
      if (server_.next(&in, 0.02)) {
        {
          std::lock_guard<std::mutex> lock(mutex_);
          seen_.push_back(in);
        }
        objectnav_Reply reply = msg::make_reply(objectnav_STATUS_OK);
        answer_(in, &reply);
        server_.reply(in, &reply);
      }
      for (rpc::LostClient& l : server_.take_lost()) {
        std::lock_guard<std::mutex> lock(mutex_);
        lost_.push_back(l);
      }
    }
  }

  rpc::RpcServer server_;
  Answer answer_;
  std::atomic<bool> stop_{false};
  std::mutex mutex_;
  std::vector<rpc::Incoming> seen_;
  std::vector<rpc::LostClient> lost_;
  std::thread thread_;  // last: starts after the rest exists
};

void answer_hello(const rpc::Incoming& in, objectnav_Reply* reply) {
  msg::set(reply->session, "session-of-" + in.client);
  reply->hello.num_actions = 6;
  reply->hello.width = 640;
  reply->hello.height = 480;
  reply->num_episodes = 3;
}

TEST(DdsConfig, DefaultConfigurationIsFoundAndHonoured) {
  const std::string path = dds::default_config_path();
  ASSERT_FALSE(path.empty());
  std::ifstream in(path);
  const std::string xml((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(xml.find("MaxAutoParticipantIndex"), std::string::npos);
  // a set CYCLONEDDS_URI wins, an unset one points at the default
  const char* before = std::getenv("CYCLONEDDS_URI");
  const std::string in_force = dds::ensure_config();
  if (before != nullptr && before[0] != '\0') {
    EXPECT_EQ(in_force, before);
  } else {
    EXPECT_EQ(in_force, "file://" + path);
    EXPECT_STREQ(std::getenv("CYCLONEDDS_URI"), in_force.c_str());
  }
}

TEST(DdsConfig, ReceiveBufferWarningNamesTheSysctl) {
  const size_t cap = dds::socket_receive_buffer_max();
  if (cap == 0) GTEST_SKIP() << "no /proc/sys/net/core/rmem_max";
  EXPECT_EQ(dds::receive_buffer_warning(cap), "");
  const std::string warning = dds::receive_buffer_warning(cap + 1);
  EXPECT_NE(warning.find("net.core.rmem_max is " + std::to_string(cap)), std::string::npos) << warning;
  EXPECT_NE(warning.find("sysctl -w net.core.rmem_max="), std::string::npos) << warning;
}

TEST(DdsWrappers, FailuresNameTheCall) {
  try {
    dds::check(-3, "dds_create_reader (x)");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("dds_create_reader (x): "), std::string::npos) << e.what();
  }
  EXPECT_THROW(rpc::RpcServer(test_domain(), [] {
                 rpc::Options o;
                 o.service = "bad name*";
                 return o;
               }()),
               Error);
}

TEST(Rpc, CallRoundTrip) {
  const rpc::Options options = test_options("roundtrip");
  ServerThread server(options, answer_hello);
  rpc::RpcClient client(test_domain(), options);
  objectnav_Request req = msg::make_request(objectnav_CALL_HELLO);
  msg::set(req.agent, "test-agent");
  msg::OwnedReply reply;
  const Clock::time_point t0 = Clock::now();
  client.call(&req, &reply, 10);
  const double first = since(t0);
  EXPECT_EQ(reply->status, objectnav_STATUS_OK);
  EXPECT_EQ(msg::get(reply->client), client.key());
  EXPECT_EQ(reply->seq, 1u);
  EXPECT_EQ(reply->call, objectnav_CALL_HELLO);
  EXPECT_EQ(reply->protocol_version, msg::kProtocolVersion);
  EXPECT_EQ(msg::get(reply->server), server.server().id());
  EXPECT_EQ(msg::get(reply->session), "session-of-" + client.key());
  EXPECT_EQ(reply->num_episodes, 3u);
  EXPECT_LT(first, 3.0) << "first call (discovery + match) took " << first << " s";
  // the server saw what the client sent, header set by the transport
  ASSERT_EQ(server.seen().size(), 1u);
  const rpc::Incoming in = server.seen()[0];
  EXPECT_EQ(in.client, client.key());
  EXPECT_FALSE(in.retry);
  EXPECT_EQ(msg::get(in.request.agent), "test-agent");
  EXPECT_EQ(in.request.seq, 1u);
  // later calls are quick and count up
  for (int i = 0; i < 20; ++i) {
    objectnav_Request step = msg::make_request(objectnav_CALL_ACT_ON_ENVIRONMENT);
    step.action = i % 4;
    client.call(&step, &reply, 5);
    EXPECT_EQ(reply->seq, static_cast<uint64_t>(i + 2));
    EXPECT_EQ(reply->call, objectnav_CALL_ACT_ON_ENVIRONMENT);
  }
  EXPECT_EQ(client.stats().foreign_replies, 0u);
  EXPECT_EQ(server.server().stats().unmatched_replies, 0u);
}

TEST(Rpc, LargeObservationArrivesIntact) {
  const rpc::Options options = test_options("large");
  constexpr int kW = 640, kH = 480;
  std::vector<uint8_t> rgb(size_t(kW) * kH * 3);
  std::vector<float> depth(size_t(kW) * kH);
  std::vector<int32_t> semantic(size_t(kW) * kH);
  ServerThread server(options, [&](const rpc::Incoming& in, objectnav_Reply* reply) {
    // the same buffers, filled per seq; the reply's sequences are views of them
    for (size_t i = 0; i < rgb.size(); ++i) rgb[i] = uint8_t(i * 7 + in.request.seq);
    for (size_t i = 0; i < depth.size(); ++i) depth[i] = float(i % 1000) * 0.001f + float(in.request.seq);
    for (size_t i = 0; i < semantic.size(); ++i) semantic[i] = int32_t(i % 41);
    reply->has_observation = true;
    reply->observation.width = kW;
    reply->observation.height = kH;
    msg::view(&reply->observation.rgb, rgb);
    msg::view(&reply->observation.depth, depth);
    msg::view(&reply->observation.semantic, semantic);
    reply->observation.gps[0] = 1.5f;
    reply->observation.gps_size = 2;
    reply->observation.compass = -0.25f;
    reply->observation.objectgoal = 7;
    reply->episode_over = true;
    reply->has_metrics = true;
    reply->metrics.spl = 0.75f;
    reply->metrics.steps = 42;
  });
  rpc::RpcClient client(test_domain(), options);
  msg::OwnedReply reply;
  for (int round = 0; round < 3; ++round) {
    objectnav_Request req = msg::make_request(objectnav_CALL_ACT_ON_ENVIRONMENT);
    client.call(&req, &reply, 10);
    const uint64_t seq = reply->seq;
    const objectnav_Observation& o = reply->observation;
    ASSERT_TRUE(reply->has_observation);
    ASSERT_EQ(o.width, uint32_t(kW));
    ASSERT_EQ(o.height, uint32_t(kH));
    ASSERT_EQ(o.rgb._length, rgb.size());
    ASSERT_EQ(o.depth._length, depth.size());
    ASSERT_EQ(o.semantic._length, semantic.size());
    size_t bad = 0;
    for (size_t i = 0; i < rgb.size(); ++i) bad += o.rgb._buffer[i] != uint8_t(i * 7 + seq);
    for (size_t i = 0; i < depth.size(); ++i) bad += o.depth._buffer[i] != float(i % 1000) * 0.001f + float(seq);
    for (size_t i = 0; i < semantic.size(); ++i) bad += o.semantic._buffer[i] != int32_t(i % 41);
    EXPECT_EQ(bad, 0u) << "round " << round;
    EXPECT_FLOAT_EQ(o.gps[0], 1.5f);
    EXPECT_EQ(o.gps_size, 2u);
    EXPECT_FLOAT_EQ(o.compass, -0.25f);
    EXPECT_EQ(o.objectgoal, 7);
    EXPECT_TRUE(reply->episode_over);
    EXPECT_TRUE(reply->has_metrics);
    EXPECT_FLOAT_EQ(reply->metrics.spl, 0.75f);
    EXPECT_EQ(reply->metrics.steps, 42u);
  }
  // 2,150,400 B of rgb + depth (semantics only where the mode allows them) plus 1.2 MB here
  EXPECT_EQ(rgb.size() + depth.size() * sizeof(float), 2150400u);
}

TEST(Rpc, RetriesOnTheSameSeqAreAnsweredOnce) {
  const rpc::Options options = test_options("retry");
  rpc::Options quick = options;
  quick.retry_interval_s = 0.05;  // the client re-sends quickly: the server below takes 0.5 s
  std::atomic<int> acted{0};
  ServerThread server(options, [&](const rpc::Incoming& in, objectnav_Reply* reply) {
    if (!in.retry) {
      ++acted;
      std::this_thread::sleep_for(std::chrono::milliseconds(500));
    }
    reply->num_episodes = 11;
  });
  rpc::RpcClient client(test_domain(), quick);
  objectnav_Request req = msg::make_request(objectnav_CALL_RESET);
  msg::OwnedReply reply;
  client.call(&req, &reply, 10);
  EXPECT_EQ(reply->num_episodes, 11u);
  EXPECT_EQ(reply->seq, 1u);
  EXPECT_GE(client.stats().resent, 2u);
  // the handler saw it once; the repeats that came while it worked were dropped
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  EXPECT_EQ(acted.load(), 1);
  EXPECT_EQ(server.seen().size(), 1u);
  EXPECT_GE(server.server().stats().duplicates, 1u);
  EXPECT_EQ(server.server().stats().replies, 1u);
  // the next call gets its own reply, not a late answer to a repeat of the first
  objectnav_Request next = msg::make_request(objectnav_CALL_EPISODE_OVER);
  client.call(&next, &reply, 10);
  EXPECT_EQ(reply->seq, 2u);
  EXPECT_EQ(reply->call, objectnav_CALL_EPISODE_OVER);
}

TEST(Rpc, RepeatOfAnAnsweredRequestIsFlaggedRetry) {
  rpc::Options options = test_options("repeat");
  options.retry_interval_s = 0.2;  // the server takes a repeat this long after its answer as a lost reply
  ServerThread server(options, answer_hello);
  // a client written by hand (its requests repeated as if it had missed the replies): one
  // writer, which owns its key, and a reader in its partition
  dds::Participant raw(test_domain());
  dds::Topic topic(raw, "onav_" + options.service + "_request", objectnav_Request_desc);
  dds::Topic rep_topic(raw, "onav_" + options.service + "_reply", objectnav_Reply_desc);
  dds::Qos qos;
  qos.history = dds::Qos::History::kKeepAll;
  const std::string key = "raw-repeat";
  dds::Qos req_part;
  req_part.partitions = {rpc::request_partition(options.service, key)};
  dds::Publisher pub(raw, req_part);
  dds::Writer writer(pub, topic, qos);
  dds::Qos part;
  part.partitions = {rpc::reply_partition(options.service, key)};
  dds::Subscriber sub(raw, part);
  dds::Reader reader(sub, rep_topic, qos);
  const Clock::time_point t0 = Clock::now();
  while (writer.matched() == 0 && since(t0) < 5) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // let the reader see the writer
  auto request = [&](uint64_t seq, int32_t call) {
    objectnav_Request r = msg::make_request(call);
    msg::set(r.client, key);
    r.seq = seq;
    r.protocol_version = msg::kProtocolVersion;
    return r;
  };
  msg::OwnedReply got;
  dds::SampleInfo info;
  auto replied = [&] {
    const Clock::time_point t = Clock::now();
    while (since(t) < 5) {
      if (reader.take(&got.get(), &info) && info.valid) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    return false;
  };
  const objectnav_Request req = request(1, objectnav_CALL_HELLO);
  writer.write(&req);
  ASSERT_TRUE(replied());
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // past retry_interval_s
  writer.write(&req);
  while (server.seen().size() < 2 && since(t0) < 5) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ASSERT_EQ(server.seen().size(), 2u);
  EXPECT_FALSE(server.seen()[0].retry);
  EXPECT_TRUE(server.seen()[1].retry);
  EXPECT_EQ(server.seen()[1].request.seq, 1u);
  ASSERT_TRUE(replied());
  // older seqs are dropped
  const objectnav_Request step = request(2, objectnav_CALL_NUM_EPISODES);
  writer.write(&step);
  ASSERT_TRUE(replied());
  writer.write(&req);  // seq 1 again: stale now
  const Clock::time_point t1 = Clock::now();
  while (server.server().stats().stale == 0 && since(t1) < 5) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  EXPECT_EQ(server.server().stats().stale, 1u);
  // a repeat right after its answer is taken as sent before the reply arrived: dropped
  const uint64_t duplicates = server.server().stats().duplicates;
  writer.write(&step);
  const Clock::time_point t2 = Clock::now();
  while (server.server().stats().duplicates == duplicates && since(t2) < 5) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  EXPECT_EQ(server.server().stats().duplicates, duplicates + 1);
  EXPECT_EQ(server.seen().size(), 3u);
}

TEST(Rpc, NoServerGivesAClearTimeout) {
  const rpc::Options options = test_options("noserver");
  rpc::RpcClient client(test_domain(), options);
  objectnav_Request req = msg::make_request(objectnav_CALL_HELLO);
  msg::OwnedReply reply;
  const Clock::time_point t0 = Clock::now();
  try {
    client.call(&req, &reply, 0.5);
    FAIL() << "no exception";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("no server answered on domain " + std::to_string(test_domain()) + " within 0.5 s"),
              std::string::npos)
        << what;
    EXPECT_NE(what.find("hello"), std::string::npos) << what;
  }
  const double took = since(t0);
  EXPECT_GE(took, 0.45);
  EXPECT_LT(took, 1.5);
}

TEST(Rpc, ServerThatNeverAnswersGivesAClearTimeout) {
  const rpc::Options options = test_options("silent");
  rpc::RpcServer server(test_domain(), options);  // never calls next()
  rpc::RpcClient client(test_domain(), options);
  ASSERT_TRUE(client.wait_for_server(5));
  objectnav_Request req = msg::make_request(objectnav_CALL_RESET);
  msg::OwnedReply reply;
  try {
    client.call(&req, &reply, 0.5);
    FAIL() << "no exception";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no server answered"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("1 server(s) matched"), std::string::npos) << e.what();
  }
}

TEST(Rpc, TwoClientsGetOnlyTheirOwnReplies) {
  const rpc::Options options = test_options("two");
  std::vector<uint8_t> payload(300000);
  ServerThread server(options, [&](const rpc::Incoming& in, objectnav_Reply* reply) {
    msg::set(reply->session, in.client);
    reply->num_episodes = uint32_t(in.request.action);
    msg::view(&reply->observation.rgb, payload);
  });
  rpc::RpcClient a(test_domain(), options), b(test_domain(), options);
  std::atomic<int> wrong{0};
  auto run = [&](rpc::RpcClient* c, int base) {
    msg::OwnedReply reply;
    for (int i = 0; i < 40; ++i) {
      objectnav_Request req = msg::make_request(objectnav_CALL_ACT_ON_ENVIRONMENT);
      req.action = base + i;
      c->call(&req, &reply, 10);
      if (msg::get(reply->session) != c->key() || reply->num_episodes != uint32_t(base + i)) ++wrong;
    }
  };
  std::thread ta(run, &a, 1000), tb(run, &b, 2000);
  ta.join();
  tb.join();
  EXPECT_EQ(wrong.load(), 0);
  // the partitions keep the other client's replies off the wire, not just out of the result
  EXPECT_EQ(a.stats().foreign_replies, 0u);
  EXPECT_EQ(b.stats().foreign_replies, 0u);
  EXPECT_EQ(server.server().clients(), 2u);
}

TEST(Rpc, ClosedClientIsReported) {
  const rpc::Options options = test_options("closed");
  ServerThread server(options, answer_hello);
  std::string key;
  {
    rpc::RpcClient client(test_domain(), options);
    key = client.key();
    objectnav_Request req = msg::make_request(objectnav_CALL_HELLO);
    msg::OwnedReply reply;
    client.call(&req, &reply, 10);
  }
  const Clock::time_point t0 = Clock::now();
  while (server.lost().empty() && since(t0) < 5) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  ASSERT_EQ(server.lost().size(), 1u);
  EXPECT_EQ(server.lost()[0].client, key);
  EXPECT_EQ(server.lost()[0].reason, rpc::LostClient::Reason::kClosed);
  EXPECT_LT(since(t0), 1.0);
  EXPECT_EQ(server.server().clients(), 0u);
}

// Child processes: this binary re-executed with ONAV_DDS_TEST_CHILD set, before main().
//  client:<domain>:<service>:<fd>  (KilledClientIsReportedLost) says hello, writes its key and
//                                  a newline to fd, and waits to be killed;
//  server:<domain>:<service>:<fd>  (dds_compat_test) serves hello with this build's protocol,
//                                  writes a newline to fd once it serves.
// Either gives up after 30 s.
[[maybe_unused]] const bool kChild = [] {
  const char* spec = std::getenv("ONAV_DDS_TEST_CHILD");
  if (spec == nullptr) return false;
  char role[16] = {};
  unsigned domain = 0;
  char service[128] = {};
  int fd = -1;
  if (std::sscanf(spec, "%15[^:]:%u:%127[^:]:%d", role, &domain, service, &fd) != 4) std::_Exit(3);
  try {
    rpc::Options options;
    options.service = service;
    if (std::strcmp(role, "client") == 0) {
      rpc::RpcClient client(domain, options);
      objectnav_Request req = msg::make_request(objectnav_CALL_HELLO);
      msg::OwnedReply reply;
      client.call(&req, &reply, 20);
      const std::string line = client.key() + "\n";
      if (::write(fd, line.data(), line.size()) < 0) std::_Exit(4);
      std::this_thread::sleep_for(std::chrono::seconds(30));
    } else if (std::strcmp(role, "server") == 0) {
      rpc::RpcServer server(domain, options);
      if (::write(fd, "\n", 1) < 0) std::_Exit(4);
      rpc::Incoming in;
      const Clock::time_point t0 = Clock::now();
      while (since(t0) < 30) {
        if (!server.next(&in, 0.1)) continue;
        objectnav_Reply reply = msg::make_reply(objectnav_STATUS_OK);
        answer_hello(in, &reply);
        server.reply(in, &reply);
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "child: %s\n", e.what());
    std::_Exit(5);
  }
  std::_Exit(0);
}();

TEST(Rpc, KilledClientIsReportedLost) {
  const rpc::Options options = test_options("killed");
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  const std::string spec =
      "client:" + std::to_string(test_domain()) + ":" + options.service + ":" + std::to_string(fds[1]);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    ::close(fds[0]);
    ::setenv("ONAV_DDS_TEST_CHILD", spec.c_str(), 1);
    ::execl("/proc/self/exe", "dds_test", static_cast<char*>(nullptr));
    std::_Exit(6);
  }
  ::close(fds[1]);
  ServerThread server(options, answer_hello);
  // the child's key, once its hello was answered
  std::string key;
  char c;
  while (::read(fds[0], &c, 1) == 1 && c != '\n') key += c;
  ::close(fds[0]);
  ASSERT_FALSE(key.empty()) << "the child did not get its hello answered";
  ASSERT_EQ(server.server().clients(), 1u);
  ::kill(child, SIGKILL);
  int status = 0;
  ::waitpid(child, &status, 0);
  const Clock::time_point t0 = Clock::now();
  while (server.lost().empty() && since(t0) < 8) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  const double took = since(t0);
  ASSERT_EQ(server.lost().size(), 1u) << "not reported within " << took << " s";
  EXPECT_EQ(server.lost()[0].client, key);
  EXPECT_EQ(server.lost()[0].reason, rpc::LostClient::Reason::kLiveliness);
  // the lease is 2 s (Cyclone notices its expiry about 1 s late)
  EXPECT_LT(took, 4.5);
  std::printf("killed client reported lost after %.2f s (%s)\n", took,
              rpc::reason_name(server.lost()[0].reason).c_str());
}

TEST(Rpc, IdleClientIsReported) {
  rpc::Options options = test_options("idle");
  options.idle_timeout_s = 0.3;
  ServerThread server(options, answer_hello);
  rpc::RpcClient client(test_domain(), options);
  objectnav_Request req = msg::make_request(objectnav_CALL_HELLO);
  msg::OwnedReply reply;
  client.call(&req, &reply, 10);
  const Clock::time_point t0 = Clock::now();
  while (server.lost().empty() && since(t0) < 3) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  ASSERT_EQ(server.lost().size(), 1u);
  EXPECT_EQ(server.lost()[0].reason, rpc::LostClient::Reason::kIdle);
  EXPECT_GE(since(t0), 0.2);
  // still a client: it may go on
  objectnav_Request more = msg::make_request(objectnav_CALL_NUM_EPISODES);
  client.call(&more, &reply, 5);
  EXPECT_EQ(reply->seq, 2u);
}

// Samples that a broken or hostile peer could write: none of them may crash the server; the
// transport answers what it can answer and drops what it cannot.
TEST(Rpc, MalformedRequestsAreRefusedOrDropped) {
  const rpc::Options options = test_options("malformed");
  ServerThread server(options, answer_hello);
  dds::Participant raw(test_domain());
  dds::Topic req_topic(raw, "onav_" + options.service + "_request", objectnav_Request_desc);
  dds::Topic rep_topic(raw, "onav_" + options.service + "_reply", objectnav_Reply_desc);
  dds::Qos keep_all;
  keep_all.history = dds::Qos::History::kKeepAll;
  const std::string key = "raw-peer";
  dds::Qos req_part;
  req_part.partitions = {rpc::request_partition(options.service, key)};
  dds::Publisher pub(raw, req_part);
  dds::Writer writer(pub, req_topic, keep_all);
  dds::Qos part;
  part.partitions = {rpc::reply_partition(options.service, key)};
  dds::Subscriber sub(raw, part);
  dds::Reader reader(sub, rep_topic, keep_all);
  const Clock::time_point t0 = Clock::now();
  while (writer.matched() == 0 && since(t0) < 5) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));

  auto request = [&](const std::string& client, uint64_t seq, uint32_t version, int32_t call) {
    objectnav_Request r = msg::make_request(call);
    msg::set(r.client, client);
    r.seq = seq;
    r.protocol_version = version;
    return r;
  };
  // dropped: no key, a wildcard key, an odd key, addressed to another server
  const std::vector<objectnav_Request> dropped = {
      request("", 1, msg::kProtocolVersion, objectnav_CALL_HELLO),
      request("*", 1, msg::kProtocolVersion, objectnav_CALL_HELLO),
      request("a b", 1, msg::kProtocolVersion, objectnav_CALL_HELLO),
      [&] {
        objectnav_Request r = request(key, 4, msg::kProtocolVersion, objectnav_CALL_HELLO);
        msg::set(r.server, "some-other-server");
        return r;
      }(),
  };
  for (const objectnav_Request& r : dropped) writer.write(&r);
  const Clock::time_point t1 = Clock::now();
  while ((server.server().stats().malformed < 3 || server.server().stats().not_ours < 1) && since(t1) < 5) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  EXPECT_EQ(server.server().stats().malformed, 3u);
  EXPECT_EQ(server.server().stats().not_ours, 1u);

  // answered, one at a time (one request in flight per client, as RpcClient does)
  msg::OwnedReply got;
  dds::SampleInfo info;
  auto answer = [&](const objectnav_Request& r) {
    writer.write(&r);
    const Clock::time_point t = Clock::now();
    while (since(t) < 5) {
      if (reader.take(&got.get(), &info) && info.valid) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    return false;
  };
  // seq 0: refused by the transport
  ASSERT_TRUE(answer(request(key, 0, msg::kProtocolVersion, objectnav_CALL_HELLO)));
  EXPECT_EQ(got->seq, 0u);
  EXPECT_EQ(got->status, objectnav_STATUS_BAD_REQUEST);
  EXPECT_NE(std::string(msg::get(got->error)).find("seq 0"), std::string::npos) << msg::get(got->error);
  // another protocol version: refused by the transport, with both versions named
  ASSERT_TRUE(answer(request(key, 1, msg::kProtocolVersion + 1, objectnav_CALL_HELLO)));
  EXPECT_EQ(got->seq, 1u);
  EXPECT_EQ(got->status, objectnav_STATUS_VERSION_MISMATCH);
  EXPECT_EQ(got->protocol_version, msg::kProtocolVersion);
  EXPECT_NE(std::string(msg::get(got->error)).find("protocol version 2 requested"), std::string::npos)
      << msg::get(got->error);
  EXPECT_EQ(server.server().stats().refused, 2u);
  // an unknown call and an action out of range reach the caller as sent (its business)
  ASSERT_TRUE(answer(request(key, 2, msg::kProtocolVersion, 99)));
  EXPECT_EQ(got->seq, 2u);
  EXPECT_EQ(got->call, 99);
  objectnav_Request act = request(key, 3, msg::kProtocolVersion, objectnav_CALL_ACT_ON_ENVIRONMENT);
  act.action = -12345;
  ASSERT_TRUE(answer(act));
  EXPECT_EQ(got->seq, 3u);
  EXPECT_EQ(msg::get(got->client), key);
  ASSERT_EQ(server.seen().size(), 2u);
  EXPECT_EQ(server.seen()[0].request.call, 99);
  EXPECT_EQ(server.seen()[1].request.action, -12345);
  // and the server still serves
  rpc::RpcClient client(test_domain(), options);
  objectnav_Request hello = msg::make_request(objectnav_CALL_HELLO);
  msg::OwnedReply reply;
  client.call(&hello, &reply, 10);
  EXPECT_EQ(reply->status, objectnav_STATUS_OK);
}

// A hostile participant of its own (a second DDS participant writing the topics directly, not
// RpcClient) that has read an honest client's key off the request topic: whatever it writes
// with that key, the server hands nothing on, the honest client's seqs stay its own, and its
// session is not closed.
TEST(Rpc, AnotherWriterCannotActAsAClient) {
  const rpc::Options options = test_options("impostor");
  ServerThread server(options, answer_hello);
  rpc::RpcClient honest(test_domain(), options);
  objectnav_Request hello = msg::make_request(objectnav_CALL_HELLO);
  msg::OwnedReply reply;
  honest.call(&hello, &reply, 10);

  dds::Participant hostile(test_domain());
  dds::Topic topic(hostile, "onav_" + options.service + "_request", objectnav_Request_desc);
  dds::Qos keep_all;
  keep_all.history = dds::Qos::History::kKeepAll;
  keep_all.autodispose = false;
  // in the honest client's request partition (nothing stops a participant without DDS
  // Security from declaring it)
  dds::Qos part;
  part.partitions = {rpc::request_partition(options.service, honest.key())};
  dds::Publisher pub(hostile, part);
  dds::Writer writer(pub, topic, keep_all);
  const Clock::time_point t0 = Clock::now();
  while (writer.matched() == 0 && since(t0) < 5) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ASSERT_GT(writer.matched(), 0u);
  auto forged = [&](uint64_t seq, int32_t call) {
    objectnav_Request r = msg::make_request(call);
    msg::set(r.client, honest.key());
    msg::set(r.session, msg::get(reply->session));
    r.seq = seq;
    r.protocol_version = msg::kProtocolVersion;
    return r;
  };
  // the next seq with a STOP, a goodbye far ahead (would stale the honest client's), a dispose
  objectnav_Request stop = forged(honest.last_seq() + 1, objectnav_CALL_ACT_ON_ENVIRONMENT);
  stop.action = 0;
  writer.write(&stop);
  const objectnav_Request bye = forged(1000, objectnav_CALL_GOODBYE);
  writer.write(&bye);
  while (server.server().stats().impersonations < 2 && since(t0) < 5)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  EXPECT_EQ(server.server().stats().impersonations, 2u);
  writer.dispose(&bye);  // taken on its own: an instance state change from the hostile writer
  while (server.server().stats().impersonations < 3 && since(t0) < 5)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  EXPECT_EQ(server.server().stats().impersonations, 3u);

  // the honest client goes on with its own next seq, its session open
  objectnav_Request count = msg::make_request(objectnav_CALL_NUM_EPISODES);
  honest.call(&count, &reply, 10);
  EXPECT_EQ(reply->status, objectnav_STATUS_OK);
  EXPECT_EQ(reply->seq, 2u);
  const std::vector<rpc::Incoming> seen = server.seen();
  ASSERT_EQ(seen.size(), 2u);
  EXPECT_EQ(seen[0].request.call, objectnav_CALL_HELLO);
  EXPECT_EQ(seen[1].request.call, objectnav_CALL_NUM_EPISODES);
  EXPECT_TRUE(server.lost().empty());
  EXPECT_EQ(server.server().clients(), 1u);
}

// A key is taken only from a writer in that key's request partition: a participant writing in
// its own partition cannot open a session under another key (with DDS Security a partition is
// the authenticated identity's, docs/SECURITY.md), and one in the key's partition is served.
TEST(Rpc, ANewKeyIsTakenOnlyFromAWriterInItsPartition) {
  const rpc::Options options = test_options("identity");
  ServerThread server(options, answer_hello);
  dds::Participant raw(test_domain());
  dds::Topic topic(raw, "onav_" + options.service + "_request", objectnav_Request_desc);
  dds::Qos keep_all;
  keep_all.history = dds::Qos::History::kKeepAll;
  dds::Qos own;
  own.partitions = {rpc::request_partition(options.service, "mallory")};
  dds::Publisher pub(raw, own);
  dds::Writer writer(pub, topic, keep_all);
  const Clock::time_point t0 = Clock::now();
  while (writer.matched() == 0 && since(t0) < 5) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ASSERT_GT(writer.matched(), 0u);
  objectnav_Request r = msg::make_request(objectnav_CALL_HELLO);
  msg::set(r.client, "alice");
  r.seq = 1;
  r.protocol_version = msg::kProtocolVersion;
  writer.write(&r);
  while (server.server().stats().identity_mismatches < 1 && since(t0) < 5)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  EXPECT_EQ(server.server().stats().identity_mismatches, 1u);
  EXPECT_EQ(server.server().clients(), 0u);
  // its own key from the same writer is taken
  msg::set(r.client, "mallory");
  writer.write(&r);
  while (server.seen().empty() && since(t0) < 5) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ASSERT_EQ(server.seen().size(), 1u);
  EXPECT_EQ(server.seen()[0].client, "mallory");
  EXPECT_EQ(server.server().stats().identity_mismatches, 1u);
}

// A reply writer of the hostile participant in the honest client's partition: its reply to the
// honest client's pending request (right key, seq and server id, written before the server's)
// is not taken; the server's is.
TEST(Rpc, AForgedReplyIsNotTaken) {
  const rpc::Options options = test_options("forged");
  ServerThread server(options, [](const rpc::Incoming& in, objectnav_Reply* reply) {
    answer_hello(in, reply);
    if (in.request.call == objectnav_CALL_NUM_EPISODES)
      std::this_thread::sleep_for(std::chrono::milliseconds(400));  // the forger writes first
  });
  rpc::RpcClient honest(test_domain(), options);
  objectnav_Request hello = msg::make_request(objectnav_CALL_HELLO);
  msg::OwnedReply reply;
  honest.call(&hello, &reply, 10);
  const std::string server_id(msg::get(reply->server));

  dds::Participant hostile(test_domain());
  dds::Topic topic(hostile, "onav_" + options.service + "_reply", objectnav_Reply_desc);
  dds::Qos part;
  part.partitions = {rpc::reply_partition(options.service, honest.key())};
  dds::Publisher publisher(hostile, part);
  dds::Qos last;
  last.history = dds::Qos::History::kKeepLast;
  last.depth = 1;
  dds::Writer writer(publisher, topic, last);
  const Clock::time_point t0 = Clock::now();
  while (writer.matched() == 0 && since(t0) < 5) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ASSERT_GT(writer.matched(), 0u);

  std::thread forger([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(150));
    objectnav_Reply fake = msg::make_reply(objectnav_STATUS_NO_MORE_EPISODES);
    msg::set(fake.client, honest.key());
    msg::set(fake.server, server_id);
    fake.seq = 2;
    fake.call = objectnav_CALL_NUM_EPISODES;
    fake.protocol_version = msg::kProtocolVersion;
    fake.num_episodes = 99;
    writer.write(&fake);
  });
  objectnav_Request count = msg::make_request(objectnav_CALL_NUM_EPISODES);
  honest.call(&count, &reply, 10);
  forger.join();
  EXPECT_EQ(reply->status, objectnav_STATUS_OK);
  EXPECT_EQ(reply->num_episodes, 3u);
  EXPECT_GE(honest.stats().impostor_replies, 1u);
}

// Hellos from keys without a reply reader (a client that died at once, or a hostile one) cost
// the server nothing: their replies wait for a match off the server's thread, and an honest
// client is answered at once. (Before, each blocked the thread for match_timeout_s.)
TEST(Rpc, KeysWithoutAReaderDoNotBlockTheServer) {
  rpc::Options options = test_options("readerless");
  options.match_timeout_s = 3;
  ServerThread server(options, answer_hello);
  dds::Participant raw(test_domain());
  dds::Topic topic(raw, "onav_" + options.service + "_request", objectnav_Request_desc);
  dds::Qos qos;
  qos.history = dds::Qos::History::kKeepAll;
  // one writer per key, each in its key's request partition
  std::vector<std::unique_ptr<dds::Publisher>> pubs;
  std::vector<std::unique_ptr<dds::Writer>> writers;
  for (int k = 0; k < 3; ++k) {
    dds::Qos part;
    part.partitions = {rpc::request_partition(options.service, "readerless-" + std::to_string(k))};
    pubs.push_back(std::make_unique<dds::Publisher>(raw, part));
    writers.push_back(std::make_unique<dds::Writer>(*pubs.back(), topic, qos));
  }
  const Clock::time_point t0 = Clock::now();
  for (const auto& writer : writers) {
    while (writer->matched() == 0 && since(t0) < 5) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  for (int k = 0; k < 3; ++k) {
    objectnav_Request r = msg::make_request(objectnav_CALL_HELLO);
    msg::set(r.client, "readerless-" + std::to_string(k));
    r.seq = 1;
    r.protocol_version = msg::kProtocolVersion;
    writers[static_cast<size_t>(k)]->write(&r);
  }
  while (server.seen().size() < 3 && since(t0) < 5) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ASSERT_EQ(server.seen().size(), 3u);
  rpc::RpcClient honest(test_domain(), options);
  objectnav_Request hello = msg::make_request(objectnav_CALL_HELLO);
  msg::OwnedReply reply;
  const Clock::time_point t1 = Clock::now();
  honest.call(&hello, &reply, 10);
  EXPECT_LT(since(t1), 1.5) << "the honest hello waited behind the readerless ones";
  EXPECT_EQ(reply->status, objectnav_STATUS_OK);
  // the held replies are written at the deadline, counted as unmatched
  while (server.server().stats().unmatched_replies < 3 && since(t0) < 8)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_EQ(server.server().stats().unmatched_replies, 3u);
}

// The server's request path (next, reply) allocates nothing per request once a client is
// known: the key is not copied into a fresh string per request (it was, once per request).
TEST(Rpc, TheServersRequestLoopAllocatesNothing) {
  const rpc::Options options = test_options("alloc");
  rpc::RpcServer server(test_domain(), options);
  std::atomic<bool> done{false};
  std::thread client_thread([&] {
    rpc::RpcClient client(test_domain(), options);
    msg::OwnedReply reply;
    for (int i = 0; i < 60; ++i) {
      objectnav_Request r = msg::make_request(i == 0 ? objectnav_CALL_HELLO : objectnav_CALL_NUM_EPISODES);
      client.call(&r, &reply, 10);
    }
    done = true;
  });
  rpc::Incoming in;
  objectnav_Reply reply = msg::make_reply(objectnav_STATUS_OK);
  const auto serve = [&] {
    while (!server.next(&in, 0.05)) {
    }
    server.reply(in, &reply);
  };
  for (int i = 0; i < 10; ++i) serve();  // the client's first requests: its writer, its key
  long allocations = 0;
  {
    testing::AllocationWindow window;
    for (int i = 0; i < 50; ++i) serve();
    allocations = window.allocations();
  }
  client_thread.join();
  EXPECT_TRUE(done);
  EXPECT_EQ(allocations, 0) << "over 50 requests";
}

}  // namespace
}  // namespace onav
