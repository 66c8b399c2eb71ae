"""habitat's configuration tree: the defaults of habitat-lab 0.1.7 that an ObjectNav submission
and onav read (the rest of habitat's keys are accepted from a file as they come), merged with
YAML files by get_config, as habitat-lab's get_config does."""
import copy

import yaml

CONFIG_FILE_SEPARATOR = ","


class Config(dict):
    """A configuration node: a dict whose keys are also attributes (config.TASK.POSSIBLE_ACTIONS),
    frozen by get_config as yacs freezes habitat's (defrost() to change it)."""

    def __init__(self, init=None):
        super().__init__()
        object.__setattr__(self, "_frozen", False)
        for k, v in (init or {}).items():
            self[k] = Config(v) if isinstance(v, dict) and not isinstance(v, Config) else v

    def __getattr__(self, name):
        try:
            return self[name]
        except KeyError:
            raise AttributeError(f"the configuration has no key {name!r}") from None

    def __setattr__(self, name, value):
        if self._frozen:
            raise AttributeError(f"the configuration is frozen: cannot set {name!r} (defrost() first)")
        self[name] = Config(value) if isinstance(value, dict) and not isinstance(value, Config) else value

    def freeze(self):
        object.__setattr__(self, "_frozen", True)
        for v in self.values():
            if isinstance(v, Config):
                v.freeze()

    def defrost(self):
        object.__setattr__(self, "_frozen", False)
        for v in self.values():
            if isinstance(v, Config):
                v.defrost()

    def is_frozen(self):
        return self._frozen

    def clone(self):
        c = Config(copy.deepcopy(dict(self)))
        return c

    def merge_from_dict(self, other, where="the configuration"):
        for k, v in other.items():
            if isinstance(v, dict) and isinstance(self.get(k), Config):
                self[k].merge_from_dict(v, f"{where}: {k}")
            else:
                self[k] = Config(v) if isinstance(v, dict) else v

    def merge_from_file(self, path):
        with open(path, encoding="utf-8") as f:
            data = yaml.safe_load(f) or {}
        if not isinstance(data, dict):
            raise ValueError(f"{path}: a habitat configuration is a mapping of keys, not {type(data).__name__}")
        self.merge_from_dict(data, path)

    def merge_from_list(self, opts):
        if len(opts) % 2:
            raise ValueError(f"configuration options come in KEY VALUE pairs, got {len(opts)} items")
        for key, value in zip(opts[0::2], opts[1::2]):
            node = self
            *parents, leaf = key.split(".")
            for p in parents:
                node = node.setdefault(p, Config())
            node[leaf] = yaml.safe_load(value) if isinstance(value, str) else value


def _sensor(kind, **extra):
    s = {"TYPE": kind, "HEIGHT": 480, "WIDTH": 640, "HFOV": 90, "POSITION": [0, 1.25, 0], "ORIENTATION": [0.0, 0.0, 0.0]}
    s.update(extra)
    return s


_DEFAULTS = {
    "SEED": 100,
    "ENVIRONMENT": {"MAX_EPISODE_STEPS": 1000, "MAX_EPISODE_SECONDS": 10000000,
                    "ITERATOR_OPTIONS": {"CYCLE": True, "SHUFFLE": True, "GROUP_BY_SCENE": True,
                                         "NUM_EPISODE_SAMPLE": -1, "MAX_SCENE_REPEAT_EPISODES": -1,
                                         "MAX_SCENE_REPEAT_STEPS": 10000, "STEP_REPETITION_RANGE": 0.2}},
    "TASK": {"TYPE": "Nav-v0", "SUCCESS_DISTANCE": 0.2, "SENSORS": [], "MEASUREMENTS": [],
             "GOAL_SENSOR_UUID": "pointgoal",
             "POSSIBLE_ACTIONS": ["STOP", "MOVE_FORWARD", "TURN_LEFT", "TURN_RIGHT"]},
    "SIMULATOR": {"TYPE": "Sim-v0", "ACTION_SPACE_CONFIG": "v0", "FORWARD_STEP_SIZE": 0.25,
                  "SEED": 100, "TURN_ANGLE": 10, "TILT_ANGLE": 15, "DEFAULT_AGENT_ID": 0,
                  "RGB_SENSOR": _sensor("HabitatSimRGBSensor"),
                  "DEPTH_SENSOR": _sensor("HabitatSimDepthSensor", MIN_DEPTH=0.0, MAX_DEPTH=10.0, NORMALIZE_DEPTH=True),
                  "SEMANTIC_SENSOR": _sensor("HabitatSimSemanticSensor"),
                  "AGENT_0": {"HEIGHT": 1.5, "RADIUS": 0.1, "SENSORS": ["RGB_SENSOR"]},
                  "AGENTS": ["AGENT_0"],
                  "HABITAT_SIM_V0": {"GPU_DEVICE_ID": 0, "GPU_GPU": False, "ALLOW_SLIDING": True}},
    "DATASET": {"TYPE": "PointNav-v1", "SPLIT": "train", "SCENES_DIR": "data/scene_datasets",
                "CONTENT_SCENES": ["*"],
                "DATA_PATH": "data/datasets/pointnav/habitat-test-scenes/v1/{split}/{split}.json.gz"},
}


def get_config(config_paths=None, opts=None):
    """The defaults, overwritten by each YAML file of `config_paths` (a list, or one string of
    paths separated by commas) in order, then by `opts` (["KEY.SUB", value, ...]); frozen."""
    config = Config(copy.deepcopy(_DEFAULTS))
    if config_paths:
        if isinstance(config_paths, str):
            config_paths = config_paths.split(CONFIG_FILE_SEPARATOR)
        for path in config_paths:
            config.merge_from_file(path)
    if opts:
        config.merge_from_list(opts)
    config.freeze()
    return config
