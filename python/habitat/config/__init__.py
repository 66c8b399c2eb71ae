"""habitat.Config and habitat.get_config: habitat-lab's configuration (a yacs CfgNode there),
as far as a challenge submission and onav's local evaluation read it."""
from habitat.config.default import Config, get_config

__all__ = ["Config", "get_config"]
