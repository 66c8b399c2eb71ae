"""onav's Python module against a real onav-server over DDS: habitat's dtypes and shapes, no
copy of the frames, actions by id, name and numpy value, onav.Error with the C++ message."""
import numpy as np
import pytest

import onav
from conftest import free_domain, journal


def connect(server, **kw):
    env = onav.EnvClient()
    info = env.connect(domain=server.domain, agent="pytest", timeout=60, **kw)
    return env, info


def test_observations_are_habitats_sensors_and_view_the_reply(server_factory):
    server = server_factory("challenge")
    env, info = connect(server)
    assert info["mode"] == "challenge" and info["num_actions"] == 6 and not info["semantics"]
    assert env.reset()
    o = env.observation
    h, w = info["height"], info["width"]
    assert (h, w) == (480, 640)
    assert o["rgb"].shape == (h, w, 3) and o["rgb"].dtype == np.uint8
    assert o["depth"].shape == (h, w, 1) and o["depth"].dtype == np.float32
    assert 0.0 <= float(o["depth"].min()) and float(o["depth"].max()) <= 1.0
    assert o["objectgoal"].shape == (1,) and o["objectgoal"].dtype == np.int64
    assert o["compass"].shape == (1,) and o["compass"].dtype == np.float32
    assert o["gps"].shape == (2,) and o["gps"].dtype == np.float32
    assert "semantic" not in o
    # a view of the client's reply buffer, read-only: no frame is copied
    assert o["rgb"].__array_interface__["data"][0] == env._rgb_address
    assert not o["rgb"].flags.writeable and not o["depth"].flags.writeable
    with pytest.raises(ValueError):
        o["rgb"][0, 0, 0] = 1
    kept = np.array(o["rgb"])
    env.step("TURN_LEFT")
    assert env.observation["rgb"].__array_interface__["data"][0] == env._rgb_address
    assert not np.array_equal(kept, env.observation["rgb"]), "a turn changes the view"
    env.goodbye()


def test_actions_by_id_name_and_numpy_value_and_bad_ones_named(server_factory):
    server = server_factory("challenge")
    env, _ = connect(server)
    assert env.reset()
    for action in (1, "TURN_LEFT", np.int64(3), np.random.choice(["MOVE_FORWARD"]), np.int32(4), "LOOK_DOWN"):
        assert env.step(action) is False
    for bad, text in (("FLY", "'FLY' is not an action name"), (7, "action 7 is outside"),
                      (2.5, "2.5 is neither an action id nor an action name"),
                      (True, "True is neither an action id nor an action name")):
        with pytest.raises(onav.Error, match=text):
            env.step(bad)
    assert env.step({"action": "MOVE_FORWARD", "action_args": None}) is False
    assert onav.action_id({"action": np.int64(2)}) == 2 and onav.action_id(np.str_("LOOK_UP")) == 4
    with pytest.raises(onav.Error, match="needs the key 'action'"):
        onav.action_id({"move": 1})
    with pytest.raises(onav.Error, match="outside this session's action space"):
        onav.action_id("LOOK_UP", 4)
    assert env.step("STOP") is True
    m = env.metrics()
    assert m["steps"] == 8 and m["called_stop"] is True
    assert set(m) >= {"distance_to_goal", "success", "spl", "softspl"}
    env.goodbye()


def test_gt_mode_sends_semantics(server_factory):
    server = server_factory("gt")
    env, info = connect(server)
    assert info["mode"] == "gt" and info["semantics"]
    assert env.reset()
    sem = env.observation["semantic"]
    assert sem.shape == (480, 640) and sem.dtype == np.int32
    assert 0 <= int(sem.min()) and int(sem.max()) < 42
    assert env.episode["episode_id"] != ""
    env.goodbye()


def test_a_whole_split_is_played_and_recorded_once(server_factory):
    server = server_factory("challenge")
    env, info = connect(server)
    n = env.num_episodes()
    assert n == 4
    played = 0
    while env.reset():
        done = False
        while not done:
            done = env.step(np.random.choice(onav.ACTIONS))
        played += 1
    env.goodbye()
    assert played == 4
    assert server.wait(60) == 0, server.output()
    ids = [r["episode_id"] for r in journal(server.run_dir)]
    assert len(ids) == 4 and len(set(ids)) == 4


def test_errors_carry_the_libraries_message():
    env = onav.EnvClient()
    with pytest.raises(onav.Error, match="no server answered on domain"):
        env.connect(domain=free_domain(), agent="nobody", timeout=1)
    with pytest.raises(onav.Error, match="not connected"):
        env.reset()
    with pytest.raises(onav.Error, match="no such checkpoint|no identity|security"):
        onav.EnvClient(security="/nonexistent/identity").connect(domain=free_domain(), timeout=1)
