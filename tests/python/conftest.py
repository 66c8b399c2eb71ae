"""Fixtures of onav's Python tests (ctest runs each file with pytest, Debian's python3): the
build's binaries and Python packages (ONAV_BUILD_DIR), a generated split, an onav-server
process, a free DDS domain and TCP port."""
import itertools
import os
import pathlib
import socket
import subprocess
import time

import pytest

BUILD = pathlib.Path(os.environ["ONAV_BUILD_DIR"]).resolve()
BIN = BUILD / "bin"
SUBMISSION = pathlib.Path(__file__).resolve().parent / "submission"
_domains = itertools.count(0)


def free_domain():
    """A DDS domain of this process's own (pid-based, as the C++ tests pick theirs)."""
    return 1 + (os.getpid() * 7 + next(_domains)) % 220


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="session")
def split(tmp_path_factory):
    """One generated val house with 4 episodes: scenes/ and objectnav/val/val.json.gz."""
    out = tmp_path_factory.mktemp("split")
    subprocess.run([str(BIN / "onav-dataset"), "split", "--out", str(out), "--train-scenes", "0", "--val-scenes", "1",
                    "--test-scenes", "0", "--episodes-per-scene", "4", "--seed", "5"],
                   check=True, capture_output=True)
    return out


class LoggedProcess:
    """A process of the test, its stdout and stderr in `log_path`; killed by stop()."""

    def __init__(self, command, log_path, env=None):
        self.log_path = pathlib.Path(log_path)
        self.log = open(self.log_path, "wb")
        self.process = subprocess.Popen(command, stdout=self.log, stderr=subprocess.STDOUT, env=env)

    def output(self):
        return self.log_path.read_text(errors="replace")

    def wait(self, timeout):
        return self.process.wait(timeout=timeout)

    def stop(self):
        if self.process.poll() is None:
            self.process.kill()
        self.process.wait()
        self.log.close()


class Server(LoggedProcess):
    def __init__(self, split, run_dir, domain, mode="challenge", extra=()):
        self.run_dir = pathlib.Path(run_dir)
        super().__init__(
            [str(BIN / "onav-server"), "--split", str(split / "objectnav/val/val.json.gz"), "--scenes",
             str(split / "scenes"), "--mode", mode, "--domain", str(domain), "--out", str(run_dir), *extra],
            self.run_dir.parent / (self.run_dir.name + ".server.log"))


@pytest.fixture
def server_factory(split, tmp_path):
    servers = []

    def make(mode="challenge", extra=(), name="run"):
        domain = free_domain()
        s = Server(split, tmp_path / name, domain, mode, extra)
        s.domain = domain
        servers.append(s)
        return s

    yield make
    for s in servers:
        s.stop()


def journal(run_dir):
    """The run directory's records, as dicts."""
    import json

    path = pathlib.Path(run_dir) / "episodes.jsonl"
    return [json.loads(line) for line in path.read_text().splitlines()] if path.exists() else []


def wait_for(predicate, timeout, what):
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"{what}: not within {timeout} s")
        time.sleep(0.1)
