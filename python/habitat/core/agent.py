"""habitat.Agent: what a submission subclasses."""


class Agent:
    """An agent: reset() before each episode, act(observations) for each step, returning an
    action id, an action name, or {"action": id or name, "action_args": ...}."""

    def reset(self) -> None:
        raise NotImplementedError

    def act(self, observations):
        raise NotImplementedError
