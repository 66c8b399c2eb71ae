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
from ._onav import ACTIONS, EnvClient, Error

__all__ = ["ACTIONS", "EnvClient", "Error", "action_id"]


def action_id(action, num_actions=6):
    """An action as habitat's agents return it, as an id: an int or a name (numpy's too), or a
    dict {"action": ..., "action_args": ...}. Anything else raises onav.Error naming it."""
    if isinstance(action, dict):
        if "action" not in action:
            raise Error(f"action {action!r}: a dict action needs the key 'action'")
        action = action["action"]
    if isinstance(action, bool):
        raise Error(f"action {action!r} is neither an action id nor an action name")
    if isinstance(action, str):  # numpy.str_ is a str
        if action not in ACTIONS[:num_actions]:
            raise Error(f"action {action!r} is not one of {', '.join(ACTIONS[:num_actions])}")
        return ACTIONS.index(action)
    if hasattr(action, "__index__"):  # int, numpy integers
        i = action.__index__()
        if not 0 <= i < num_actions:
            raise Error(f"action {i} is outside the action space 0..{num_actions - 1}")
        return i
    raise Error(f"action {action!r} is neither an action id nor an action name")
