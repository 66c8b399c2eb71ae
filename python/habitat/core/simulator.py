"""habitat.core.simulator.Observations: the sensors' readings of one step, by sensor name."""


class Observations(dict):
    """A dict of sensor name -> numpy array ("rgb" (480, 640, 3) uint8, "depth" (480, 640, 1)
    float32 in [0, 1] over MIN_DEPTH..MAX_DEPTH, "objectgoal" (1,) int64, "compass" (1,)
    float32, "gps" (2,) float32; "semantic" (480, 640) int32 mpcat40 ids in gt mode).

    habitat-lab builds it from its sensors; here it is built from the arrays. It pickles as
    habitat's own class does (the class by name, then its items), so a pickle of one unpickles
    into habitat-lab's Observations where habitat-lab is installed, and into this one here."""

    def __init__(self, sensors=None, *args, **kwargs):
        super().__init__(sensors or {}, *args, **kwargs)
