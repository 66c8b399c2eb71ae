// onav-bench dds, the gRPC half: a unary service that returns an observation of the given
// size per call, and a client that times the calls (tests/bench/bench_dds_grpc.proto).
// Built only where libgrpc++-dev and protobuf-compiler-grpc are installed.
#include <unistd.h>

#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include <grpcpp/grpcpp.h>

#include "tests/bench/bench.h"
#include "tests/bench/bench_dds_grpc.grpc.pb.h"

namespace onav::bench {
namespace {

class Env final : public onav::bench::BenchEnv::Service {
 public:
  Env(int width, int height) : width_(width), height_(height) {
    rgb_.assign(size_t(width) * height * 3, 0);
    depth_.assign(size_t(width) * height, 0.5f);
  }
  ::grpc::Status Step(::grpc::ServerContext*, const StepRequest* request, StepReply* reply) override {
    // what a real service does: the observation copied into the message, which gRPC
    // serialises
    rgb_[0] = uint8_t(request->seq());
    reply->set_seq(request->seq());
    reply->set_width(uint32_t(width_));
    reply->set_height(uint32_t(height_));
    reply->set_rgb(rgb_.data(), rgb_.size());
    reply->set_depth(reinterpret_cast<const char*>(depth_.data()), depth_.size() * sizeof(float));
    reply->add_gps(0.5f);
    reply->add_gps(-0.25f);
    reply->set_compass(0.1f);
    reply->set_objectgoal(3);
    return ::grpc::Status::OK;
  }

 private:
  int width_, height_;
  std::vector<uint8_t> rgb_;
  std::vector<float> depth_;
};

}  // namespace

int grpc_serve(int width, int height, int ready_fd) {
  Env env(width, height);
  ::grpc::ServerBuilder builder;
  int port = 0;
  builder.AddListeningPort("127.0.0.1:0", ::grpc::InsecureServerCredentials(), &port);
  builder.SetMaxReceiveMessageSize(64 << 20);
  builder.SetMaxSendMessageSize(64 << 20);
  builder.RegisterService(&env);
  std::unique_ptr<::grpc::Server> server = builder.BuildAndStart();
  if (!server || port == 0) {
    std::fprintf(stderr, "onav-bench dds: the gRPC server did not start\n");
    return 1;
  }
  const std::string line = std::to_string(port) + "\n";
  if (::write(ready_fd, line.data(), line.size()) < 0) return 1;
  ::close(ready_fd);
  server->Wait();  // until the parent ends this process
  return 0;
}

std::vector<double> grpc_round_trips(int port, int warmup, int rounds, size_t expect_bytes) {
  ::grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(64 << 20);
  args.SetMaxSendMessageSize(64 << 20);
  auto channel = ::grpc::CreateCustomChannel("127.0.0.1:" + std::to_string(port),
                                             ::grpc::InsecureChannelCredentials(), args);
  std::unique_ptr<BenchEnv::Stub> stub = BenchEnv::NewStub(channel);
  std::vector<double> rtt_ms;
  StepReply reply;
  for (int i = 0; i < warmup + rounds; ++i) {
    StepRequest request;
    request.set_seq(uint64_t(i + 1));
    request.set_action(1);
    ::grpc::ClientContext context;
    context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(20));
    const Clock::time_point t0 = Clock::now();
    const ::grpc::Status status = stub->Step(&context, request, &reply);
    const double ms = 1e3 * seconds_since(t0);
    if (!status.ok()) {
      std::fprintf(stderr, "onav-bench dds: gRPC call failed: %s\n", status.error_message().c_str());
      return {};
    }
    if (reply.rgb().size() + reply.depth().size() != expect_bytes || reply.seq() != uint64_t(i + 1)) {
      std::fprintf(stderr, "onav-bench dds: gRPC reply of %zu B, expected %zu\n",
                   reply.rgb().size() + reply.depth().size(), expect_bytes);
      return {};
    }
    if (i >= warmup) rtt_ms.push_back(ms);
  }
  return rtt_ms;
}

}  // namespace onav::bench
