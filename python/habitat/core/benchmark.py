"""habitat.Benchmark: evaluate an agent on onav, in process with a server of its own (local) or
over habitat's remote protocol (remote), and return the mean of each metric over the episodes.

Local (`eval_remote=False`) plays the split the configuration's DATASET names (DATA_PATH with
{split} replaced by SPLIT, scenes under SCENES_DIR) against an onav-server started on a
private DDS domain, into a run directory of its own (ONAV_RUN_DIR, else a temporary one), in
gt mode when AGENT_0.SENSORS holds SEMANTIC_SENSOR and challenge mode otherwise; or, when
ONAV_DOMAIN is set, joins the server already serving that domain. Remote (`eval_remote=True`)
speaks habitat-lab 0.1.7's remote_evaluate protocol to EVALENV_ADDPORT (default
localhost:8085): gRPC, evaluation.Environment, pickles in Package.SerializedEntity, after
habitat's 60 s sleep (ONAV_HABITAT_REMOTE_SLEEP seconds instead, when set)."""
import os
import pickle
import shutil
import subprocess
import tempfile
import time
from collections import defaultdict

import numpy as np

from habitat.config import get_config
from habitat.core.logging import logger
from habitat.core.simulator import Observations

# what habitat's ObjectNav measures report, by their uuids
METRICS = ("distance_to_goal", "success", "spl", "softspl")


def _observations(client):
    """The client's latest observation as habitat's Observations. The images are copied: the
    client's views are overwritten by its next call, and an agent may keep or change them."""
    o = client.observation
    return Observations({k: np.array(v) for k, v in o.items()})


class _LocalServer:
    """An onav-server of this evaluation's own, on a private domain, or the one ONAV_DOMAIN names."""

    def __init__(self, config):
        self.process = None
        if os.environ.get("ONAV_DOMAIN"):
            self.domain = int(os.environ["ONAV_DOMAIN"])
            logger.info(f"joining the onav-server on DDS domain {self.domain} (ONAV_DOMAIN)")
            return
        dataset = config.DATASET
        split = dataset.DATA_PATH.format(split=dataset.SPLIT)
        for path, what in ((split, "DATASET.DATA_PATH"), (dataset.SCENES_DIR, "DATASET.SCENES_DIR")):
            if not os.path.exists(path):
                raise FileNotFoundError(f"{what}: {path} does not exist (relative paths are from {os.getcwd()})")
        server = os.environ.get("ONAV_SERVER_BIN") or shutil.which("onav-server")
        if not server:
            raise FileNotFoundError("onav-server is not on PATH (ONAV_SERVER_BIN names it)")
        sensors = config.SIMULATOR.AGENT_0.SENSORS
        mode = "gt" if "SEMANTIC_SENSOR" in sensors else "challenge"
        actions = len(config.TASK.POSSIBLE_ACTIONS)
        if actions not in (4, 6):
            raise ValueError(f"TASK.POSSIBLE_ACTIONS: onav plays 4 or 6 actions, not {actions}")
        self.domain = 101 + os.getpid() % 120
        self.run_dir = os.environ.get("ONAV_RUN_DIR") or tempfile.mkdtemp(prefix="onav-habitat-run.")
        os.makedirs(self.run_dir, exist_ok=True)
        self.log_path = os.path.join(tempfile.gettempdir(), f"onav-habitat-server.{os.getpid()}.log")
        command = [server, "--split", split, "--scenes", dataset.SCENES_DIR, "--mode", mode,
                   "--actions", str(actions), "--domain", str(self.domain), "--out", self.run_dir]
        logger.info(f"onav-server on DDS domain {self.domain}, {mode} mode, {split}, into {self.run_dir}")
        self.log = open(self.log_path, "wb")
        self.process = subprocess.Popen(command, stdout=self.log, stderr=subprocess.STDOUT)

    def check(self):
        if self.process is not None and self.process.poll() is not None:
            raise RuntimeError(f"onav-server exited {self.process.returncode}: {self.tail()}")

    def tail(self):
        with open(self.log_path, "rb") as f:
            return f.read()[-2000:].decode("utf-8", "replace")

    def finish(self, timeout=60):
        if self.process is None:
            return
        try:
            code = self.process.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.process.terminate()
            code = self.process.wait(timeout=30)
        self.log.close()
        if code != 0:
            raise RuntimeError(f"onav-server exited {code}: {self.tail()}")
        logger.info(f"the run directory: {self.run_dir}")


class Benchmark:
    def __init__(self, config_paths=None, eval_remote=False):
        self._config = get_config(config_paths)
        self._eval_remote = eval_remote

    def evaluate(self, agent, num_episodes=None):
        if self._eval_remote:
            return self.remote_evaluate(agent, num_episodes)
        return self.local_evaluate(agent, num_episodes)

    def local_evaluate(self, agent, num_episodes=None):
        import onav

        server = _LocalServer(self._config)
        client = onav.EnvClient()
        name = os.environ.get("ONAV_AGENT_NAME", "habitat-agent")
        try:
            client.connect(domain=server.domain, agent=name, timeout=float(os.environ.get("ONAV_CONNECT_TIMEOUT", 60)))
        except onav.Error:
            server.check()
            raise
        available = client.num_episodes()
        if num_episodes is None:
            num_episodes = available
        if num_episodes <= 0:
            raise ValueError("num_episodes should be greater than 0 (the server has none left)")
        aggregated = defaultdict(float)
        count = 0
        while count < num_episodes:
            agent.reset()
            if not client.reset():
                break
            observations = _observations(client)
            done = False
            while not done:
                action = agent.act(observations)
                done = client.step(action)  # ids, names, numpy values and {"action": ...}
                observations = _observations(client)
            metrics = client.metrics()
            for k in METRICS:
                aggregated[k] += metrics[k]
            count += 1
        client.goodbye()
        server.finish()
        return {k: v / max(count, 1) for k, v in aggregated.items()}

    def remote_evaluate(self, agent, num_episodes=None):
        import grpc

        import evaluation_pb2
        import evaluation_pb2_grpc

        time.sleep(float(os.environ.get("ONAV_HABITAT_REMOTE_SLEEP", 60)))

        def call(method, entity=None):
            request = evaluation_pb2.Package()
            if entity is not None:
                request.SerializedEntity = pickle.dumps(entity)
            return pickle.loads(method(request).SerializedEntity)

        address = os.environ.get("EVALENV_ADDPORT", "localhost:8085")
        channel = grpc.insecure_channel(address)
        stub = evaluation_pb2_grpc.EnvironmentStub(channel)
        if num_episodes is None:
            num_episodes = call(stub.num_episodes)["num_episodes"]
        aggregated = defaultdict(float)
        count = 0
        while count < num_episodes:
            agent.reset()
            result = call(stub.reset)
            action = None
            while not call(stub.episode_over)["episode_over"]:
                action = agent.act(result["observations"])
                result = call(stub.act_on_environment, action)
            metrics = call(stub.get_metrics, action)
            for k, v in metrics["metrics"].items():
                aggregated[k] += v
            count += 1
        stub.evalai_update_submission(evaluation_pb2.Package())
        return {k: v / max(count, 1) for k, v in aggregated.items()}
