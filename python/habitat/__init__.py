"""habitat, as far as a Habitat ObjectNav Challenge submission touches it, played on onav.

A challenge `agent.py` imports this package instead of habitat-lab and runs unchanged
(docs/HABITAT.md): `habitat.Agent`, `habitat.Config`, `habitat.get_config`, `habitat.Challenge`
(local: an onav-server on the config's DATASET; remote: habitat's gRPC protocol to
EVALENV_ADDPORT, as habitat-lab 0.1.7's Benchmark.remote_evaluate speaks it), and
`habitat.core.simulator.Observations`. This is onav's own code, written from habitat's
interface; nothing else of habitat-lab is here.
"""
from habitat.config import Config, get_config
from habitat.core.agent import Agent
from habitat.core.benchmark import Benchmark
from habitat.core.challenge import Challenge
from habitat.core.logging import logger
from habitat.core.simulator import Observations

__all__ = ["Agent", "Benchmark", "Challenge", "Config", "Observations", "get_config", "logger"]
__version__ = "0.1.7+onav"
