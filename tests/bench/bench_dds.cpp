// The dds suite: the round trip of one step (a 64 B request, an observation back) between two
// processes on loopback, through onav's transport (idl/rpc.h) with the shipped configuration
// (docker/dds/cyclonedds.xml), against Cyclone's defaults for large samples, an equivalent
// unary gRPC service, and copying the observation twice in one process.
//
// The server side is this binary re-executed (ONAV_BENCH_DDS_CHILD=<role>), so that each
// measurement gets a fresh process with the configuration under test. Every child stops by
// itself after kChildLifetime even if the parent dies (and gets SIGKILL when it does).
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "common/check.h"
#include "idl/dds.h"
#include "idl/messages.h"
#include "idl/rpc.h"
#include "tests/bench/bench.h"

namespace onav::bench {
namespace {

constexpr const char* kSuite = "dds";
constexpr const char* kChildEnv = "ONAV_BENCH_DDS_CHILD";
constexpr const char* kSecurityEnv = "ONAV_BENCH_DDS_SECURITY";  // the child's identity directory
constexpr double kChildLifetime = 300;  // seconds

// Cyclone's own values of the large-sample settings of cyclonedds.xml; appended to the shipped
// file (later sources override earlier ones) they take one setting, or all, back out of it
constexpr const char* kDefaultSocketBuffer =
    "<CycloneDDS><Domain Id=\"any\"><Internal><SocketReceiveBufferSize min=\"default\" max=\"default\"/>"
    "</Internal></Domain></CycloneDDS>";
constexpr const char* kDefaultMessageSize =
    "<CycloneDDS><Domain Id=\"any\"><General><MaxMessageSize>14720B</MaxMessageSize>"
    "<FragmentSize>1344B</FragmentSize></General></Domain></CycloneDDS>";
// settings that are not in it, measured to show why: a stock kernel's socket buffer (its
// net.core.rmem_max of 208 KiB caps any request there), and a larger reassembly buffer
constexpr const char* kStockSocketBuffer =
    "<CycloneDDS><Domain Id=\"any\"><Internal><SocketReceiveBufferSize min=\"default\" max=\"208KiB\"/>"
    "</Internal></Domain></CycloneDDS>";
constexpr const char* kLargeReceiveBuffer =
    "<CycloneDDS><Domain Id=\"any\"><Sizing><ReceiveBufferSize>8MiB</ReceiveBufferSize></Sizing></Domain>"
    "</CycloneDDS>";

struct Size {
  int width, height;
  std::string name() const { return std::to_string(height) + "x" + std::to_string(width); }
  std::string suffix() const { return width == 640 && height == 480 ? std::string() : std::string("_").append(name()); }
  size_t bytes() const { return size_t(width) * height * (3 + sizeof(float)); }  // rgb + depth
};

struct Percentiles {
  double p50 = 0, p99 = 0, max = 0;
  size_t n = 0;
};

Percentiles percentiles(std::vector<double> v) {
  Percentiles p;
  if (v.empty()) return p;
  std::sort(v.begin(), v.end());
  p.n = v.size();
  p.p50 = v[v.size() / 2];
  p.p99 = v[std::min(v.size() - 1, size_t(std::ceil(0.99 * double(v.size()))) - 1)];
  p.max = v.back();
  return p;
}

// ---- the server side, in the child

int serve_dds(uint32_t domain, const std::string& service, Size size, int ready_fd) {
  rpc::Options options;
  options.service = service;
  if (const char* dir = std::getenv(kSecurityEnv); dir != nullptr && dir[0] != '\0') {
    options.security = dds::load_security(dir);
  }
  rpc::RpcServer server(domain, options);
  std::vector<uint8_t> rgb(size_t(size.width) * size.height * 3, 0);
  std::vector<float> depth(size_t(size.width) * size.height, 0.5f);
  if (::write(ready_fd, "0\n", 2) < 0) return 1;
  ::close(ready_fd);
  const Clock::time_point t0 = Clock::now();
  rpc::Incoming in;
  while (seconds_since(t0) < kChildLifetime) {
    if (!server.next(&in, 1.0)) continue;
    objectnav_Reply reply = msg::make_reply(objectnav_STATUS_OK);
    if (in.request.call == objectnav_CALL_HELLO) {
      msg::set(reply.session, "bench");
      reply.hello.width = uint32_t(size.width);
      reply.hello.height = uint32_t(size.height);
    } else {
      // a step: the observation, as views of this process's buffers
      rgb[0] = uint8_t(in.request.seq);
      reply.has_observation = true;
      reply.observation.width = uint32_t(size.width);
      reply.observation.height = uint32_t(size.height);
      msg::view(&reply.observation.rgb, rgb);
      msg::view(&reply.observation.depth, depth);
      reply.observation.gps_size = 2;
    }
    server.reply(in, &reply);
  }
  return 0;
}

int run_child(const std::string& role) {
  // "dds:<domain>:<service>:<width>:<height>:<fd>" or "grpc:<width>:<height>:<fd>"
  ::prctl(PR_SET_PDEATHSIG, SIGKILL);
  unsigned domain = 0;
  char service[64] = {};
  int width = 0, height = 0, fd = -1;
  if (std::sscanf(role.c_str(), "dds:%u:%63[^:]:%d:%d:%d", &domain, service, &width, &height, &fd) == 5) {
    return serve_dds(domain, service, Size{width, height}, fd);
  }
  if (std::sscanf(role.c_str(), "grpc:%d:%d:%d", &width, &height, &fd) == 3) {
#if ONAV_BENCH_GRPC
    std::thread([] {
      std::this_thread::sleep_for(std::chrono::duration<double>(kChildLifetime));
      std::_Exit(0);
    }).detach();
    return grpc_serve(width, height, fd);
#else
    return 1;
#endif
  }
  std::fprintf(stderr, "onav-bench dds: bad %s '%s'\n", kChildEnv, role.c_str());
  return 2;
}

// ---- the parent

// A server child: started with `role` (the ready pipe's fd appended) and `cyclonedds_uri`;
// killed when this goes out of scope.
class Child {
 public:
  Child(const std::string& role, const std::string& cyclonedds_uri, const std::string& security_dir = "") {
    int fds[2];
    if (::pipe(fds) != 0) throw Error("onav-bench dds: pipe failed");
    pid_ = ::fork();
    if (pid_ < 0) throw Error("onav-bench dds: fork failed");
    if (pid_ == 0) {
      ::close(fds[0]);
      ::setenv(kChildEnv, (role + ":" + std::to_string(fds[1])).c_str(), 1);
      if (!cyclonedds_uri.empty()) ::setenv("CYCLONEDDS_URI", cyclonedds_uri.c_str(), 1);
      if (!security_dir.empty()) ::setenv(kSecurityEnv, security_dir.c_str(), 1);
      ::execl("/proc/self/exe", "onav-bench", "dds", static_cast<char*>(nullptr));
      std::_Exit(127);
    }
    ::close(fds[1]);
    // its port (gRPC) or 0, once it serves
    std::string line;
    pollfd p{fds[0], POLLIN, 0};
    const Clock::time_point t0 = Clock::now();
    char c = 0;
    while (seconds_since(t0) < 20 && ::poll(&p, 1, 1000) >= 0) {
      if (!(p.revents & (POLLIN | POLLHUP))) continue;
      if (::read(fds[0], &c, 1) != 1 || c == '\n') break;
      line += c;
    }
    ::close(fds[0]);
    if (c != '\n') {
      stop();
      throw Error("onav-bench dds: the server child (" + role + ") did not start");
    }
    port_ = std::atoi(line.c_str());
  }
  ~Child() { stop(); }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;
  int port() const { return port_; }
  void stop() {
    if (pid_ <= 0) return;
    ::kill(pid_, SIGKILL);
    ::waitpid(pid_, nullptr, 0);
    pid_ = -1;
  }

 private:
  pid_t pid_ = -1;
  int port_ = 0;
};

struct DdsRun {
  std::vector<double> rtt_ms;  // pooled over clients
  double first_call_ms = 0;    // hello: discovery, matching, the first reply
  uint64_t resent = 0;         // requests the clients re-sent (retries)
};

// Round trips through RpcClient against a server child, both with `config` on a domain of
// their own; `clients` clients step at once, each from its own thread and participant. With
// `readerless` > 0, that many hellos from keys that have no reply reader (a client that died at
// once, or a hostile one: a raw writer on the request topic) are written spread over the first
// client's measured rounds. With `security_root` (onav-security init's directory, with an agent
// "bench"), both sides use DDS Security (the permissions name the service "objectnav").
DdsRun measure_dds(const std::string& config, Size size, int warmup, int rounds, int clients = 1,
                   int readerless = 0, const std::string& security_root = "") {
  static int counter = 0;
  const uint32_t domain = 100 + uint32_t(::getpid()) % 100 + uint32_t(counter++);
  const std::string service = security_root.empty() ? "bench" + std::to_string(::getpid()) : "objectnav";
  Child server("dds:" + std::to_string(domain) + ":" + service + ":" + std::to_string(size.width) + ":" +
                   std::to_string(size.height),
               config, security_root.empty() ? "" : security_root + "/server");
  dds::Domain dom(domain, config);
  rpc::Options options;
  options.service = service;
  if (!security_root.empty()) options.security = dds::load_security(security_root + "/agents/bench");
  DdsRun run;
  std::unique_ptr<dds::Participant> raw;
  std::unique_ptr<dds::Topic> raw_topic;
  // one writer per readerless key, in its key's request partition (as a client writes)
  std::vector<std::unique_ptr<dds::Publisher>> raw_publishers;
  std::vector<std::unique_ptr<dds::Writer>> raw_writers;
  if (readerless > 0) {
    raw = std::make_unique<dds::Participant>(domain);
    raw_topic = std::make_unique<dds::Topic>(*raw, "onav_" + service + "_request", objectnav_Request_desc);
    dds::Qos qos;
    qos.history = dds::Qos::History::kKeepAll;
    for (int k = 0; k < readerless; ++k) {
      dds::Qos part;
      part.partitions = {rpc::request_partition(service, "readerless-" + std::to_string(k))};
      raw_publishers.push_back(std::make_unique<dds::Publisher>(*raw, part));
      raw_writers.push_back(std::make_unique<dds::Writer>(*raw_publishers.back(), *raw_topic, qos));
    }
  }
  int readerless_sent = 0;
  std::vector<std::vector<double>> per_client(static_cast<size_t>(clients));
  std::vector<std::string> errors(static_cast<size_t>(clients));
  std::mutex mutex;
  auto step = [&](int k) {
    try {
      rpc::RpcClient client(domain, options);
      msg::OwnedReply reply;
      objectnav_Request hello = msg::make_request(objectnav_CALL_HELLO);
      const Clock::time_point t0 = Clock::now();
      client.call(&hello, &reply, 20);
      if (k == 0) run.first_call_ms = 1e3 * seconds_since(t0);
      for (int i = 0; i < warmup + rounds; ++i) {
        if (k == 0 && readerless > 0 && i >= warmup && readerless_sent < readerless &&
            (i - warmup) % std::max(1, rounds / readerless) == 0) {
          objectnav_Request r = msg::make_request(objectnav_CALL_HELLO);
          const int key_index = readerless_sent++;
          msg::set(r.client, "readerless-" + std::to_string(key_index));
          r.seq = 1;
          r.protocol_version = msg::kProtocolVersion;
          raw_writers[static_cast<size_t>(key_index)]->write(&r);
        }
        objectnav_Request req = msg::make_request(objectnav_CALL_ACT_ON_ENVIRONMENT);
        req.action = 1;
        const Clock::time_point t = Clock::now();
        client.call(&req, &reply, 20);
        const double ms = 1e3 * seconds_since(t);
        if (reply->observation.rgb._length + reply->observation.depth._length * sizeof(float) != size.bytes()) {
          throw Error("reply of the wrong size");
        }
        if (i >= warmup) per_client[size_t(k)].push_back(ms);
      }
      std::lock_guard<std::mutex> lock(mutex);
      run.resent += client.stats().resent;
    } catch (const std::exception& e) {
      errors[size_t(k)] = e.what();
    }
  };
  std::vector<std::thread> threads;
  for (int k = 1; k < clients; ++k) threads.emplace_back(step, k);
  step(0);
  for (std::thread& t : threads) t.join();
  for (const std::string& e : errors) {
    if (!e.empty()) throw Error("onav-bench dds: " + e);
  }
  for (const auto& v : per_client) run.rtt_ms.insert(run.rtt_ms.end(), v.begin(), v.end());
  return run;
}

// The same over `runs` fresh pairs of processes, pooled: whether the default configuration
// stalls changes from one pair to the next (where the scheduler puts the receiving thread), so
// one pair can miss it.
DdsRun measure_dds_runs(const std::string& config, Size size, int warmup, int rounds, int runs) {
  DdsRun pooled;
  for (int r = 0; r < runs; ++r) {
    DdsRun run = measure_dds(config, size, warmup, rounds / runs);
    if (r == 0) pooled.first_call_ms = run.first_call_ms;
    pooled.resent += run.resent;
    pooled.rtt_ms.insert(pooled.rtt_ms.end(), run.rtt_ms.begin(), run.rtt_ms.end());
  }
  return pooled;
}

// Copying the observation twice in one process (what a round trip does at the least: into
// the sample and out of it), milliseconds per pair of copies.
double memcpy_twice_ms(size_t bytes, int rounds) {
  std::vector<uint8_t> src(bytes, 1), a(bytes), b(bytes);
  std::vector<double> ms;
  for (int i = 0; i < rounds; ++i) {
    src[size_t(i) % bytes] = uint8_t(i);
    const Clock::time_point t0 = Clock::now();
    std::memcpy(a.data(), src.data(), bytes);
    std::memcpy(b.data(), a.data(), bytes);
    ms.push_back(1e3 * seconds_since(t0));
    if (b[size_t(i) % bytes] != uint8_t(i)) throw Error("memcpy baseline: copy check failed");
  }
  return percentiles(ms).p50;
}

// the share of round trips that stalled (over 50 ms: the ~200 ms repairs), percent
double stalled_pct(const std::vector<double>& rtt_ms) {
  if (rtt_ms.empty()) return 0;
  const auto n = std::count_if(rtt_ms.begin(), rtt_ms.end(), [](double ms) { return ms > 50; });
  return 100.0 * double(n) / double(rtt_ms.size());
}

// <what>_p50_ms<suffix> and <what>_p99_ms<suffix>; the 480x640 numbers have no suffix
void report(const std::string& what, const std::string& suffix, const Percentiles& p, const std::string& note,
            int64_t resent = -1) {
  emit(kSuite, what + "_p50_ms" + suffix, p.p50, "ms", note);
  emit(kSuite, what + "_p99_ms" + suffix, p.p99, "ms", note);
  std::fprintf(stderr, "onav-bench dds: %-44s p50 %8.3f ms  p99 %8.3f ms  max %8.3f ms  (%zu",
               (what + suffix).c_str(), p.p50, p.p99, p.max, p.n);
  if (resent >= 0) std::fprintf(stderr, ", %lld re-sent", static_cast<long long>(resent));
  std::fprintf(stderr, ")\n");
}

}  // namespace

int run_dds(const Options& options) {
  if (const char* role = std::getenv(kChildEnv)) return run_child(role);

  const std::string shipped = dds::default_config_path();
  if (shipped.empty()) throw Error("onav-bench dds: docker/dds/cyclonedds.xml not found");
  const std::string tuned = "file://" + shipped;
  const std::string defaults = tuned + "," + kDefaultSocketBuffer + "," + kDefaultMessageSize;
  std::fprintf(stderr, "onav-bench dds: shipped configuration %s (CYCLONEDDS_URI is not used here)\n",
               shipped.c_str());
  emit(kSuite, "net_core_rmem_max", double(dds::socket_receive_buffer_max()), "B", "the kernel's cap on SO_RCVBUF");
  const std::string warning = dds::receive_buffer_warning(Size{640, 480}.bytes());
  if (!warning.empty()) std::fprintf(stderr, "onav-bench dds: %s\n", warning.c_str());

  const int rounds = options.quick ? 450 : 3000;  // per measurement, over kRuns pairs of processes
  constexpr int kRuns = 3;
  constexpr int kDefaultRuns = 6;  // whether the defaults stall varies more from pair to pair
  const int grpc_rounds = options.quick ? 180 : 1200;
  const int warmup = options.quick ? 20 : 100;
  const Size full{640, 480}, small{320, 240};

  // copying the observation twice in one process
  const double memcpy_ms = memcpy_twice_ms(full.bytes(), options.quick ? 200 : 1000);
  emit(kSuite, "memcpy_twice_ms", memcpy_ms, "ms", full.name() + ", " + std::to_string(full.bytes()) + " B, twice");

  // the shipped configuration, both sizes
  Percentiles dds_full, dds_small;
  for (const Size& size : {full, small}) {
    const DdsRun run = measure_dds_runs(tuned, size, warmup, rounds, kRuns);
    const Percentiles p = percentiles(run.rtt_ms);
    report("step_rtt", size.suffix(), p, size.name() + ", " + std::to_string(size.bytes()) + " B reply, shipped configuration",
           int64_t(run.resent));
    emit(kSuite, "stalled_pct" + size.suffix(), stalled_pct(run.rtt_ms), "%", size.name() + ", round trips over 50 ms");
    (size.width == full.width ? dds_full : dds_small) = p;
    if (size.width == full.width) emit(kSuite, "first_call_ms", run.first_call_ms, "ms", "hello: discovery + match");
  }

  // Cyclone's defaults for the large-sample settings (the stall the configuration removes)
  for (const Size& size : options.quick ? std::vector<Size>{full} : std::vector<Size>{full, small}) {
    // (a third of the rounds in a full run: a stall costs 200 ms each)
    const int n = options.quick ? rounds : rounds / 3;
    const DdsRun run = measure_dds_runs(defaults, size, warmup, n, kDefaultRuns);
    report("default_step_rtt", size.suffix(), percentiles(run.rtt_ms),
           size.name() + ", Cyclone's defaults for the socket buffer and message sizes", int64_t(run.resent));
    emit(kSuite, "default_stalled_pct" + size.suffix(), stalled_pct(run.rtt_ms), "%",
         size.name() + ", round trips over 50 ms, " + std::to_string(kDefaultRuns) + " pairs of processes");
  }

  // gRPC, unary, same sizes
#if ONAV_BENCH_GRPC
  Percentiles grpc_full, grpc_small;
  for (const Size& size : {full, small}) {
    // over kRuns servers and connections too: gRPC's round trip changes more from one
    // connection to the next (HTTP/2 flow control settles differently) than DDS's
    std::vector<double> rtt;
    for (int r = 0; r < kRuns; ++r) {
      Child server("grpc:" + std::to_string(size.width) + ":" + std::to_string(size.height), "");
      const std::vector<double> one = grpc_round_trips(server.port(), warmup, grpc_rounds / kRuns, size.bytes());
      if (one.empty()) throw Error("onav-bench dds: the gRPC comparison failed");
      rtt.insert(rtt.end(), one.begin(), one.end());
    }
    const Percentiles p = percentiles(rtt);
    report("grpc_step_rtt", size.suffix(), p, size.name() + ", gRPC unary, loopback TCP");
    (size.width == full.width ? grpc_full : grpc_small) = p;
  }
  emit(kSuite, "dds_vs_grpc_p50", dds_full.p50 / grpc_full.p50, "ratio", full.name() + "; goal <= 0.2");
  emit(kSuite, "dds_vs_grpc_p50" + small.suffix(), dds_small.p50 / grpc_small.p50, "ratio", small.name());
#else
  std::fprintf(stderr,
               "onav-bench dds: gRPC comparison skipped: onav-bench was built without gRPC "
               "(install libgrpc++-dev protobuf-compiler-grpc and reconfigure)\n");
  (void)grpc_rounds;
#endif
  emit(kSuite, "rtt_vs_memcpy", dds_full.p50 / memcpy_ms, "ratio",
       "480x640 step_rtt_p50 over copying the observation twice");

  // DDS Security (authentication, access control, the observation encrypted with AES-GCM and
  // its submessage signed) against the same plain transport beside it: what encryption costs
  // per step. The identities are minted by onav-security beside this binary.
  {
    const std::string exe_dir = std::filesystem::read_symlink("/proc/self/exe").parent_path().string();
    const std::string root = std::filesystem::temp_directory_path().string() + "/onav-bench-security-" +
                             std::to_string(::getpid());
    const std::string tool = exe_dir + "/onav-security";
    const std::string mint = tool + " init " + root + " >/dev/null && " + tool + " add-agent " + root + " bench >/dev/null";
    if (!std::filesystem::exists(tool) || std::system(mint.c_str()) != 0) {
      std::fprintf(stderr, "onav-bench dds: secure comparison skipped: %s failed\n", mint.c_str());
    } else {
      const DdsRun plain = measure_dds(tuned, full, warmup, rounds);
      const DdsRun secure = measure_dds(tuned, full, warmup, rounds, 1, 0, root);
      std::filesystem::remove_all(root);
      const Percentiles p = percentiles(plain.rtt_ms), s = percentiles(secure.rtt_ms);
      report("secure_step_rtt", "", s, "480x640, DDS Security: authenticated, access-controlled, encrypted",
             int64_t(secure.resent));
      emit(kSuite, "secure_rtt_vs_plain", s.p50 / p.p50, "ratio",
           "480x640 step_rtt p50 with DDS Security over the plain transport's (" + std::to_string(p.p50) +
               " ms) beside it, one pair of processes each");
      emit(kSuite, "secure_first_call_ms", secure.first_call_ms, "ms", "hello: discovery, authentication handshake, match");
    }
  }

  // 8 hellos from keys without a reply reader during an honest agent's steps, against a quiet
  // run of the same length beside it (issue 13: the server thread never waits for a match)
  {
    const DdsRun quiet = measure_dds(tuned, full, warmup, rounds);
    const DdsRun noisy = measure_dds(tuned, full, warmup, rounds, 1, 8);
    const Percentiles q = percentiles(quiet.rtt_ms), n = percentiles(noisy.rtt_ms);
    report("readerless_step_rtt", "", n, "480x640, 8 hellos from readerless keys among the steps",
           int64_t(noisy.resent));
    emit(kSuite, "readerless_p99_vs_quiet", n.p99 / q.p99, "ratio",
         "480x640 step_rtt p99 with 8 readerless hellos over a quiet run's (" + std::to_string(q.p99) +
             " ms), one pair of processes each; goal <= 2");
  }

  if (!options.quick) {
    // each large-sample setting taken back out of the shipped configuration
    const std::vector<std::pair<std::string, std::string>> ablations = {
        {"without_socket_buffer", kDefaultSocketBuffer},
        {"without_message_size", kDefaultMessageSize},
        {"with_stock_socket_buffer", kStockSocketBuffer},
        {"with_receive_buffer_8MiB", kLargeReceiveBuffer},
    };
    for (const auto& [name, fragment] : ablations) {
      const DdsRun run = measure_dds_runs(tuned + "," + fragment, full, warmup, rounds / 3, kDefaultRuns);
      report("step_rtt", "_" + name, percentiles(run.rtt_ms), "480x640, shipped configuration with one setting changed",
             int64_t(run.resent));
    }
    // two clients at once (each its own partition): what one costs the other
    const DdsRun run = measure_dds(tuned, full, warmup, rounds / 2, 2);
    report("two_clients_step_rtt", "", percentiles(run.rtt_ms), "480x640, two clients stepping at once, pooled",
           int64_t(run.resent));
  }
  return 0;
}

}  // namespace onav::bench
