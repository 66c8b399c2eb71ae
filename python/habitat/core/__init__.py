"""habitat.core: the agent, the benchmark and challenge, the observations."""
