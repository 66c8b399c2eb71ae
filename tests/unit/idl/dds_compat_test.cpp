// Protocol compatibility: this binary is built against v2/objectnav.idl (protocol version 2, a
// member appended to Request and Reply) and talks to a server of the real protocol (dds_test
// re-executed as a server child). The @appendable types must match across the versions, and
// the old server must refuse the new version with a clear reply, not ignore it.
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "idl/dds.h"
#include "idl/messages.h"  // resolves to the v2 types here

#ifndef ONAV_DDS_TEST_BIN
#error "ONAV_DDS_TEST_BIN: the path of dds_test"
#endif

namespace onav {
namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

static_assert(objectnav_PROTOCOL_VERSION == 2, "built against the v2 types");

TEST(ProtocolCompat, OldServerRefusesNewVersionClearly) {
  const uint32_t domain = 1 + static_cast<uint32_t>(::getpid()) % 200;
  std::string service = "t";  // (built up in steps: GCC 12 warns falsely on "t" + std::string)
  service += std::to_string(::getpid());
  service += "_compat";
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    ::close(fds[0]);
    const std::string spec = "server:" + std::to_string(domain) + ":" + service + ":" + std::to_string(fds[1]);
    ::setenv("ONAV_DDS_TEST_CHILD", spec.c_str(), 1);
    ::execl(ONAV_DDS_TEST_BIN, "dds_test", static_cast<char*>(nullptr));
    std::_Exit(6);
  }
  ::close(fds[1]);
  pollfd p{fds[0], POLLIN, 0};
  char c = 0;
  ASSERT_EQ(::poll(&p, 1, 20000), 1);
  ASSERT_EQ(::read(fds[0], &c, 1), 1);
  ::close(fds[0]);

  // a v2 client by hand: the transport's own layout (topics, partition, QoS)
  const std::string key = "compat-v2-client";
  dds::Participant participant(domain);
  dds::Topic req_topic(participant, "onav_" + service + "_request", objectnav_Request_desc);
  dds::Topic rep_topic(participant, "onav_" + service + "_reply", objectnav_Reply_desc);
  dds::Qos keep_all;
  keep_all.history = dds::Qos::History::kKeepAll;
  dds::Qos req_part;
  req_part.partitions = {"onav." + service + ".request." + key};
  dds::Publisher publisher(participant, req_part);
  dds::Writer writer(publisher, req_topic, keep_all);
  dds::Qos part;
  part.partitions = {"onav." + service + "." + key};
  dds::Subscriber subscriber(participant, part);
  dds::Reader reader(subscriber, rep_topic, dds::Qos{});
  const Clock::time_point t0 = Clock::now();
  while (writer.matched() == 0 && since(t0) < 10) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ASSERT_GT(writer.matched(), 0u) << "the v1 server's reader did not match a v2 writer";

  msg::OwnedReply reply;
  dds::SampleInfo info;
  auto call = [&](uint64_t seq, uint32_t version) {
    objectnav_Request r = msg::make_request(objectnav_CALL_HELLO);
    msg::set(r.client, key);
    r.seq = seq;
    r.protocol_version = version;
    msg::set(r.added_in_v2, "ignored by v1");
    writer.write(&r);
    const Clock::time_point t = Clock::now();
    while (since(t) < 10) {
      if (reader.take(&reply.get(), &info) && info.valid && reply->seq == seq) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    return false;
  };
  // version 2: refused, naming both versions
  ASSERT_TRUE(call(1, 2)) << "no reply from the v1 server";
  EXPECT_EQ(reply->status, objectnav_STATUS_VERSION_MISMATCH);
  EXPECT_EQ(reply->protocol_version, 1u);
  EXPECT_NE(std::string(msg::get(reply->error)).find("protocol version 2 requested"), std::string::npos)
      << msg::get(reply->error);
  EXPECT_NE(std::string(msg::get(reply->error)).find("speaks version 1"), std::string::npos);
  EXPECT_EQ(reply->added_in_v2, 0u);  // not in v1's reply: its default
  // the same types with version 1 (a v2 build speaking v1): served, the v1 reply read by v2
  ASSERT_TRUE(call(2, 1));
  EXPECT_EQ(reply->status, objectnav_STATUS_OK);
  EXPECT_EQ(reply->num_episodes, 3u);
  EXPECT_EQ(msg::get(reply->session), "session-of-" + key);

  ::kill(child, SIGKILL);
  ::waitpid(child, nullptr, 0);
}

}  // namespace
}  // namespace onav
