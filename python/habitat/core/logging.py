"""habitat's logger: INFO and up to stderr, each line after its time (habitat-lab's format)."""
import logging
import sys

logger = logging.getLogger("habitat")
if not logger.handlers:
    _handler = logging.StreamHandler(sys.stderr)
    _handler.setFormatter(logging.Formatter("%(asctime)-15s %(message)s"))
    logger.addHandler(_handler)
    logger.setLevel(logging.INFO)
    logger.propagate = False
