"""onav for Python: play an onav-server over DDS (the C++ client library, bound by pybind11).

    import onav
    env = onav.EnvClient()
    info = env.connect(domain=0, agent="my-agent")
    while env.reset():
        done = False
        while not done:
            obs = env.observation          # habitat's sensors as numpy arrays
            done = env.step("MOVE_FORWARD")  # an action id or name
        print(env.metrics())
    env.goodbye()

`env.observation`'s images view the client's reply buffers (no copy) and are read-only; the
next reset() or step() overwrites them, so copy (numpy.array(x)) what you keep. Errors are
onav.Error, with the C++ library's message.
"""
from ._onav import ACTIONS, EnvClient, Error, action_id

__all__ = ["ACTIONS", "EnvClient", "Error", "action_id"]
