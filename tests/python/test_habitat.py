"""A Habitat Challenge submission on onav, unmodified: agent.py through submission.sh, locally
(habitat.Challenge starts an onav-server of its own) and remotely (habitat's gRPC protocol to
onav-habitat-bridge, which relays to an onav-server over DDS); untrusted pickles refused
without running; a participant killed mid-episode; a torch policy."""
import os
import pathlib
import pickle
import shutil
import subprocess
import sys

import grpc
import numpy as np
import pytest

import evaluation_pb2
import evaluation_pb2_grpc
from conftest import BIN, BUILD, SUBMISSION, LoggedProcess, free_port, journal, wait_for

BRIDGE = BUILD / "python" / "onav_habitat_bridge.py"


@pytest.fixture
def submission(split, tmp_path):
    """The submission folder as a team ships it (agent.py, submission.sh, the track's config),
    its data where the config looks (habitat-challenge-data/), `python` on PATH."""
    folder = tmp_path / "submission"
    shutil.copytree(SUBMISSION, folder)
    data = folder / "habitat-challenge-data"
    (data / "objectgoal_mp3d").mkdir(parents=True)
    (data / "data").mkdir()
    (data / "objectgoal_mp3d" / "val").symlink_to(split / "objectnav" / "val")
    (data / "data" / "scene_datasets").symlink_to(split / "scenes")
    shims = tmp_path / "bin"
    shims.mkdir()
    (shims / "python").symlink_to(sys.executable)
    env = dict(os.environ)
    env["PATH"] = f"{shims}:{BIN}:{env['PATH']}"
    env["PYTHONPATH"] = str(BUILD / "python")
    env["CHALLENGE_CONFIG_FILE"] = str(folder / "challenge_objectnav.local.rgbd.yaml")
    env["ONAV_HABITAT_REMOTE_SLEEP"] = "0"  # habitat's client sleeps 60 s first
    return folder, env


def run_submission(folder, env, evaluation, **extra):
    env = dict(env, AGENT_EVALUATION_TYPE=evaluation, **extra)
    return subprocess.run(["bash", "submission.sh"], cwd=folder, env=env, capture_output=True, text=True, timeout=300)


def metric_lines(output):
    """habitat's `metric: value` lines (after the logger's time)."""
    import re

    found = {}
    for line in output.splitlines():
        m = re.fullmatch(r"\S+ \S+ (distance_to_goal|success|spl|softspl): (\S+)", line)
        if m:
            found[m.group(1)] = float(m.group(2))
    return found


def test_local_evaluation_plays_the_configs_split(submission, tmp_path):
    folder, env = submission
    run_dir = tmp_path / "local-run"
    done = run_submission(folder, env, "local", ONAV_RUN_DIR=str(run_dir))
    assert done.returncode == 0, done.stderr
    metrics = metric_lines(done.stderr)
    assert set(metrics) == {"distance_to_goal", "success", "spl", "softspl"}, done.stderr
    records = journal(run_dir)
    assert len(records) == 4 and len({r["episode_id"] for r in records}) == 4
    assert all(not r["failed"] for r in records)
    assert abs(metrics["spl"] - np.mean([r["metrics"]["spl"] for r in records])) < 1e-6


def test_local_evaluation_joins_the_server_onav_domain_names(submission, server_factory):
    folder, env = submission
    server = server_factory("gt")
    done = run_submission(folder, env, "local", ONAV_DOMAIN=str(server.domain), ONAV_AGENT_NAME="team-local")
    assert done.returncode == 0, done.stderr
    assert f"joining the onav-server on DDS domain {server.domain}" in done.stderr
    assert server.wait(60) == 0, server.output()
    records = journal(server.run_dir)
    assert len(records) == 4 and {r["agent"] for r in records} == {"team-local"}


class Bridge(LoggedProcess):
    def __init__(self, server, tmp_path, extra=()):
        port = free_port()
        self.address = f"127.0.0.1:{port}"
        super().__init__([sys.executable, str(BRIDGE), "--address", self.address, "--domain", str(server.domain), *extra],
                         tmp_path / f"bridge-{port}.log", env=dict(os.environ, PYTHONPATH=str(BUILD / "python")))
        channel = grpc.insecure_channel(self.address)
        grpc.channel_ready_future(channel).result(timeout=30)
        channel.close()


@pytest.fixture
def bridge_factory(tmp_path):
    bridges = []

    def make(server, extra=()):
        b = Bridge(server, tmp_path, extra)
        bridges.append(b)
        return b

    yield make
    for b in bridges:
        b.stop()


def test_remote_evaluation_through_the_bridge(submission, server_factory, bridge_factory):
    folder, env = submission
    server = server_factory("challenge")
    bridge = bridge_factory(server)
    done = run_submission(folder, env, "remote", EVALENV_ADDPORT=bridge.address)
    assert done.returncode == 0, done.stderr + bridge.output()
    assert set(metric_lines(done.stderr)) == {"distance_to_goal", "success", "spl", "softspl"}
    assert server.wait(60) == 0, server.output()
    records = journal(server.run_dir)
    assert len(records) == 4 and len({r["episode_id"] for r in records}) == 4
    assert all(not r["failed"] for r in records)
    assert bridge.process.wait(30) == 0, bridge.output()  # it ends with the submission


def call(channel, name, entity=None):
    """One call by its method path, as any gRPC client makes it."""
    method = channel.unary_unary(f"/evaluation.Environment/{name}",
                                 request_serializer=evaluation_pb2.Package.SerializeToString,
                                 response_deserializer=evaluation_pb2.Package.FromString)
    data = b"" if entity is None else (entity if isinstance(entity, bytes) else pickle.dumps(entity))
    return pickle.loads(method(evaluation_pb2.Package(SerializedEntity=data)).SerializedEntity)


def test_method_paths_and_observations_as_habitats_class(server_factory, bridge_factory):
    server = server_factory("challenge")
    bridge = bridge_factory(server)
    with grpc.insecure_channel(bridge.address) as channel:
        assert call(channel, "num_episodes") == {"num_episodes": 4}
        obs = call(channel, "reset")["observations"]
        import habitat
        assert type(obs) is habitat.core.simulator.Observations
        assert obs["rgb"].shape == (480, 640, 3) and obs["rgb"].dtype == np.uint8
        assert obs["depth"].shape == (480, 640, 1) and obs["depth"].dtype == np.float32
        assert obs["objectgoal"].dtype == np.int64 and obs["gps"].shape == (2,)
        assert call(channel, "episode_over") == {"episode_over": False}
        for action in (1, "TURN_LEFT", np.int64(3), np.str_("MOVE_FORWARD"), {"action": "TURN_RIGHT"},
                       {"action": np.int64(1), "action_args": None}):
            call(channel, "act_on_environment", action)
        call(channel, "act_on_environment", "STOP")
        assert call(channel, "episode_over") == {"episode_over": True}
        assert set(call(channel, "get_metrics", "STOP")["metrics"]) == {"distance_to_goal", "success", "spl", "softspl"}


class _Payload:
    """A class of the participant's own, whose unpickling would run a command."""

    def __init__(self, command):
        self.command = command

    def __reduce__(self):
        return (os.system, (self.command,))


class OwnAction:
    """A class of the participant's own: harmless here, but the bridge cannot know that."""


def test_untrusted_pickles_are_refused_and_never_run(server_factory, bridge_factory, tmp_path):
    server = server_factory("challenge")
    bridge = bridge_factory(server)
    marker = tmp_path / "the-payload-ran"
    payloads = {
        "posix.system": pickle.dumps(_Payload(f"touch {marker}")),  # os.system, as pickle names it
        "builtins.eval": b"cbuiltins\neval\n(V__import__('os').system('touch " + str(marker).encode() + b"')\ntR.",
        "test_habitat.OwnAction": pickle.dumps(OwnAction()),
    }
    refused = 0
    for name, data in payloads.items():
        with grpc.insecure_channel(bridge.address) as channel:
            call(channel, "reset")
            with pytest.raises(grpc.RpcError) as e:
                call(channel, "act_on_environment", data)
            assert e.value.code() == grpc.StatusCode.INVALID_ARGUMENT
            assert "refused" in e.value.details()
            refused += 1
    assert not marker.exists(), "a refused pickle ran"
    wait_for(lambda: len(journal(server.run_dir)) >= refused, 30, "the refused episodes recorded")
    records = journal(server.run_dir)
    assert all(r["failed"] and "refused" in r["reason"] for r in records), records
    for name in payloads:
        assert sum(name in r["reason"] for r in records) == 1, (name, records)
    assert "posix.system" in bridge.output() and "ipv4:127.0.0.1:" in bridge.output()


KILLED = """
import os, pickle, signal, grpc, evaluation_pb2, evaluation_pb2_grpc
stub = evaluation_pb2_grpc.EnvironmentStub(grpc.insecure_channel(os.environ["EVALENV_ADDPORT"]))
P = lambda x: evaluation_pb2.Package(SerializedEntity=pickle.dumps(x))
stub.num_episodes(evaluation_pb2.Package())
stub.reset(evaluation_pb2.Package())
for _ in range(3):
    stub.act_on_environment(P("TURN_LEFT"))
os.kill(os.getpid(), signal.SIGKILL)
"""


def test_a_participant_killed_mid_episode_fails_that_episode_once(submission, server_factory, bridge_factory):
    folder, env = submission
    server = server_factory("challenge")
    bridge = bridge_factory(server)
    killed = subprocess.run([sys.executable, "-c", KILLED], env=dict(env, EVALENV_ADDPORT=bridge.address),
                            capture_output=True, text=True, timeout=120)
    assert killed.returncode == -9, killed.stderr
    done = run_submission(folder, env, "remote", EVALENV_ADDPORT=bridge.address)
    assert done.returncode == 0, done.stderr + bridge.output()
    assert server.wait(60) == 0, server.output()
    records = journal(server.run_dir)
    assert len(records) == 4 and len({r["episode_id"] for r in records}) == 4
    failed = [r for r in records if r["failed"]]
    assert len(failed) == 1 and failed[0]["metrics"]["steps"] == 3, failed
    assert "replaced" in bridge.output()


TORCH_AGENT = '''
import os
import numpy as np
import torch
import habitat


class TorchAgent(habitat.Agent):
    """A small convolutional policy over depth and the goal, in torch: argmax of its logits."""

    def __init__(self, config):
        torch.manual_seed(0)
        self.actions = config.TASK.POSSIBLE_ACTIONS
        self.net = torch.nn.Sequential(torch.nn.Conv2d(1, 4, 8, stride=8), torch.nn.ReLU(), torch.nn.Flatten(),
                                       torch.nn.LazyLinear(len(self.actions)))
        self.steps = 0

    def reset(self):
        self.steps = 0

    def act(self, observations):
        self.steps += 1
        if self.steps > 20:
            return "STOP"
        depth = torch.from_numpy(observations["depth"]).permute(2, 0, 1).unsqueeze(0)
        with torch.no_grad():
            logits = self.net(depth)
        return int(logits.argmax())


config = habitat.get_config(os.environ["CHALLENGE_CONFIG_FILE"])
habitat.Challenge(eval_remote=False).submit(TorchAgent(config))
'''


def test_a_torch_policy_plays(submission, tmp_path):
    pytest.importorskip("torch", reason="python3-torch (scripts/setup installs it)")
    folder, env = submission
    (folder / "agent.py").write_text(TORCH_AGENT)
    (folder / "submission.sh").write_text("#!/usr/bin/env bash\npython agent.py\n")
    run_dir = tmp_path / "torch-run"
    done = run_submission(folder, env, "local", ONAV_RUN_DIR=str(run_dir))
    assert done.returncode == 0, done.stderr
    records = journal(run_dir)
    assert len(records) == 4 and all(r["metrics"]["steps"] <= 21 for r in records)
