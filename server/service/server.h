// onav-server's loop (docs/SERVICE.md): the RequestHandler over the DDS transport
// (rpc::RpcServer), lost clients and step deadlines, a progress line, results.json once every
// episode of the split is recorded, and a clean stop on SIGINT / SIGTERM.
//
// One thread serves every session with one sim::Renderer (one EGL context belongs to one
// thread): requests are answered in arrival order, a step at 480x640 takes a few ms of
// rendering, and there is no lock anywhere. A slow call (the first reset in a scene loads it)
// delays the other sessions by that long.
#pragma once

#include <cstdint>

#include "common/log.h"
#include "server/service/handler.h"

namespace onav::service {

struct ServerOptions {
  ServiceOptions service;
  uint32_t domain = 0;             // the DDS domain id
  bool serve_forever = false;      // keep serving once the split is complete
  bool stop_on_refusal = false;    // return 4 when an agent refuses its session before any
                                   // episode started (EnvClient::refuse): one image's evaluation
  double progress_interval_s = 5;  // a progress line on the log this often
  double linger_s = 10;            // once complete: wait this long at most for the open
                                   // sessions to say goodbye (their agents hear
                                   // STATUS_NO_MORE_EPISODES instead of a timeout)
  int cuda_device = -1;            // the renderer's (sim::RendererOptions)
  std::string security_dir;        // DDS Security as the server's identity (onav-security
                                   // init's DIR/server); empty: plain DDS
};

// Serves until every episode of the split is recorded and results.json is written (returns
// 0), or until SIGINT / SIGTERM (releases the claims of the episodes in flight, so that a
// restart runs them again, and returns 128 + the signal's number). Throws onav::Error at
// start (a missing or corrupt split, a missing scene, a run directory it cannot write, DDS).
int run_server(const ServerOptions& options, const Log& log = Log::standard());

}  // namespace onav::service
