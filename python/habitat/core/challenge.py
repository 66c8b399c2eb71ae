"""habitat.Challenge: the benchmark of CHALLENGE_CONFIG_FILE, submitted to as the challenge did."""
import os

from habitat.core.benchmark import Benchmark
from habitat.core.logging import logger


class Challenge(Benchmark):
    def __init__(self, eval_remote=False):
        config_paths = os.environ.get("CHALLENGE_CONFIG_FILE")
        if not config_paths:
            raise RuntimeError(
                "habitat.Challenge: CHALLENGE_CONFIG_FILE is not set (the challenge's image sets it "
                "from TRACK_CONFIG_FILE; docs/HABITAT.md)")
        super().__init__(config_paths, eval_remote=eval_remote)

    def submit(self, agent):
        metrics = super().evaluate(agent)
        for k, v in metrics.items():
            logger.info("{}: {}".format(k, v))
        return metrics
