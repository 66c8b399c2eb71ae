"""onav-bench python: the Python side's cost, as ratios within one run (docs/BENCHMARKS.md).

Against one onav-server (challenge mode, 640x480, one generated house), alternating, one
500-step episode each of random non-STOP actions: the C++ client (onav-agent play --baseline
random, its own p50), onav's Python module (EnvClient.step, p50), and habitat's remote protocol
through onav-habitat-bridge (a gRPC act_on_environment with its pickles, p50). Also the frames
the binding copies per step (0: its images view the reply) and the habitat package's (it
copies rgb and depth for the agent). JSON lines on stdout, as every onav-bench suite."""
import argparse
import json
import os
import pickle
import random
import re
import socket
import subprocess
import sys
import tempfile
import time

import numpy as np


def emit(name, value, unit, note=""):
    line = {"suite": "python", "name": name, "value": value, "unit": unit}
    if note:
        line["note"] = note
    print(json.dumps(line), flush=True)


def p50(xs):
    return float(np.percentile(np.asarray(xs), 50))


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--bin", required=True)
    parser.add_argument("--bridge", required=True)
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    rounds = 1 if args.quick else 3
    import grpc

    import evaluation_pb2
    import evaluation_pb2_grpc
    import onav

    work = tempfile.mkdtemp(prefix="onav-bench-python.")
    split = os.path.join(work, "split")
    subprocess.run([os.path.join(args.bin, "onav-dataset"), "split", "--out", split, "--train-scenes", "0",
                    "--val-scenes", "1", "--test-scenes", "0", "--episodes-per-scene", str(3 * rounds + 1),
                    "--seed", str(args.seed)], check=True, capture_output=True)
    domain = 1 + os.getpid() % 200
    server = subprocess.Popen([os.path.join(args.bin, "onav-server"), "--split",
                               os.path.join(split, "objectnav/val/val.json.gz"), "--scenes",
                               os.path.join(split, "scenes"), "--mode", "challenge", "--domain", str(domain),
                               "--out", os.path.join(work, "run")], stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    bridge = subprocess.Popen([sys.executable, args.bridge, "--address", f"127.0.0.1:{port}", "--domain",
                               str(domain), "--serve-forever"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rng = random.Random(args.seed)
    moves = ["MOVE_FORWARD", "TURN_LEFT", "TURN_RIGHT", "LOOK_UP", "LOOK_DOWN"]
    cpp, py, via_bridge, copied, steps = [], [], [], 0, 0
    try:
        for _ in range(rounds):
            # the C++ client: onav-agent's own measurement of its step round trip
            out = subprocess.run([os.path.join(args.bin, "onav-agent"), "play", "--baseline", "random",
                                  "--stop-probability", "0", "--max-episodes", "1", "--domain", str(domain),
                                  "--quiet"], capture_output=True, text=True, check=True).stdout
            cpp.append(float(re.search(r"step round trip p50 ([0-9.]+) ms", out).group(1)))

            # the Python module
            env = onav.EnvClient()
            env.connect(domain=domain, agent="bench-python", timeout=60)
            env.reset()
            times = []
            done = False
            while not done:
                a = rng.choice(moves)
                t0 = time.perf_counter()
                done = env.step(a)
                times.append((time.perf_counter() - t0) * 1e3)
                o = env.observation
                steps += 1
                copied += int(o["rgb"].__array_interface__["data"][0] != env._rgb_address) + int(o["depth"].base is None)
            env.goodbye()
            py.append(p50(times))

            # habitat's remote protocol through the bridge
            with grpc.insecure_channel(f"127.0.0.1:{port}") as channel:
                grpc.channel_ready_future(channel).result(timeout=30)
                stub = evaluation_pb2_grpc.EnvironmentStub(channel)
                stub.reset(evaluation_pb2.Package())
                times = []
                done = False
                while not done:
                    request = evaluation_pb2.Package(SerializedEntity=pickle.dumps(rng.choice(moves)))
                    t0 = time.perf_counter()
                    pickle.loads(stub.act_on_environment(request).SerializedEntity)
                    times.append((time.perf_counter() - t0) * 1e3)
                    done = pickle.loads(stub.episode_over(evaluation_pb2.Package()).SerializedEntity)["episode_over"]
                via_bridge.append(p50(times))
                stub.evalai_update_submission(evaluation_pb2.Package())
    finally:
        bridge.kill()
        server.kill()
    emit("cpp_step_round_trip_p50_ms", float(np.median(cpp)), "ms", "onav-agent's C++ client, 640x480 challenge mode")
    emit("python_step_round_trip_p50_ms", float(np.median(py)), "ms", "onav.EnvClient.step, the same server")
    emit("python_over_cpp", float(np.median(py)) / float(np.median(cpp)), "ratio", "goal <= 1.1")
    emit("bridge_step_round_trip_p50_ms", float(np.median(via_bridge)), "ms",
         "act_on_environment over gRPC with its pickles, through onav-habitat-bridge")
    emit("bridge_over_dds", float(np.median(via_bridge)) / float(np.median(cpp)), "ratio", "against the C++ client")
    emit("binding_frames_copied_per_step", copied / max(steps, 1), "frames", "goal 0: rgb and depth view the reply")
    emit("habitat_package_frames_copied_per_step", 2, "frames", "habitat.Benchmark copies rgb and depth for the agent")


if __name__ == "__main__":
    main()
