#!/usr/bin/python3
"""onav-habitat-bridge: the organiser's side of habitat's remote protocol (docs/HABITAT.md).

Serves evaluation.Environment (gRPC, /evaluation.Environment/<name>: num_episodes, reset,
episode_over, act_on_environment, get_metrics, evalai_update_submission; pickles in
Package.SerializedEntity) on a TCP address, and plays each call on an onav-server over DDS,
one session per participant connection. A participant whose connection is replaced by a new
one (it died and came back) loses its session: the episode it was in is recorded failed, once,
and the new connection gets the next episode.

A participant's pickles are untrusted. Only what an action is unpickles: ints, strs, numpy
integer and str scalars, None, and dicts and tuples of those. A pickle that names anything
else (os.system, builtins.eval, a class of its own) is refused before any of it runs, logged
with the peer's address, and the episode is recorded failed with the reason.

Observations go out as habitat's class, habitat.core.simulator.Observations (a dict of numpy
arrays), which a participant unpickles into habitat-lab's Observations or onav's; with
--plain-observations as a plain dict, for a participant with neither package.

  onav-habitat-bridge [--address [::]:8085] [--domain N] [--name NAME] [--plain-observations]
                      [--connect-timeout S] [--serve-forever]

It exits 0 after the participant's evalai_update_submission (its run is over), unless
--serve-forever.
"""
import argparse
import io
import logging
import pickle
import sys
import threading
from concurrent import futures

import grpc
import numpy as np

import evaluation_pb2
import evaluation_pb2_grpc
import onav
from habitat.core.simulator import Observations

log = logging.getLogger("onav-habitat-bridge")

# what an action's pickle may name: numpy scalars (numpy.int64(1), numpy.str_("STOP")) are a
# dtype and the scalar's bytes; protocol 2 writes bytes through _codecs.encode
_ALLOWED_GLOBALS = {
    ("numpy.core.multiarray", "scalar"), ("numpy._core.multiarray", "scalar"),
    ("numpy", "dtype"), ("_codecs", "encode"),
}


class RefusedPickle(Exception):
    pass


class _ActionUnpickler(pickle.Unpickler):
    def find_class(self, module, name):
        if (module, name) in _ALLOWED_GLOBALS:
            return super().find_class(module, name)
        raise RefusedPickle(f"names {module}.{name}, which is not part of an action")

    def persistent_load(self, pid):
        raise RefusedPickle("holds a persistent id, which is not part of an action")


def _check_action_types(value, depth=0):
    if depth > 4:
        raise RefusedPickle("nests deeper than an action does")
    if value is None or isinstance(value, (int, str, np.integer, np.str_)):
        return
    if isinstance(value, tuple):
        for v in value:
            _check_action_types(v, depth + 1)
        return
    if isinstance(value, dict):
        for k, v in value.items():
            _check_action_types(k, depth + 1)
            _check_action_types(v, depth + 1)
        return
    raise RefusedPickle(f"holds a {type(value).__name__}, which is not part of an action")


def load_action(data):
    """The action in a participant's pickle, unpickled with nothing but an action's types.
    Raises RefusedPickle saying why; nothing in a refused pickle is called."""
    if not data:
        return None
    try:
        value = _ActionUnpickler(io.BytesIO(data)).load()
    except RefusedPickle:
        raise
    except Exception as e:  # a malformed pickle
        raise RefusedPickle(f"is not a pickle of an action ({type(e).__name__}: {e})") from None
    _check_action_types(value)
    return value


class Bridge(evaluation_pb2_grpc.EnvironmentServicer):
    def __init__(self, args, finished):
        self.args = args
        self.finished = finished
        self.lock = threading.Lock()
        self.peer = None
        self.client = None
        self.done = True  # no episode in flight for the current peer

    # ---- the session of the calling participant
    def _session(self, context):
        peer = context.peer()
        if self.peer != peer or self.client is None or not self.client.connected:
            if self.client is not None and self.client.connected:
                log.warning("%s replaced %s: its session closes (an episode in flight is recorded failed)",
                            peer, self.peer)
                self.client.goodbye()
            self.client = onav.EnvClient()
            info = self.client.connect(domain=self.args.domain, agent=self.args.name,
                                       timeout=self.args.connect_timeout)
            log.info("%s: session %s on server %s, %s mode, %d actions", peer, info["session"], info["server"],
                     info["mode"], info["num_actions"])
            self.peer = peer
            self.done = True
        return self.client

    def _refuse(self, context, why):
        message = f"a pickle from {context.peer()} {why}: refused, the episode is recorded failed"
        log.error(message)
        if self.client is not None and self.client.connected:
            self.client.refuse(message)
        self.client = None
        self.peer = None
        context.abort(grpc.StatusCode.INVALID_ARGUMENT, message)

    def _action(self, request, context):
        try:
            return load_action(request.SerializedEntity)
        except RefusedPickle as e:
            self._refuse(context, str(e))

    def _observations(self, client):
        o = client.observation  # views of the reply: pickling copies them into the message
        obs = dict(o) if self.args.plain_observations else Observations(o)
        return evaluation_pb2.Package(SerializedEntity=pickle.dumps({"observations": obs}, protocol=4))

    @staticmethod
    def _reply(entity):
        return evaluation_pb2.Package(SerializedEntity=pickle.dumps(entity, protocol=4))

    def _guard(self, context, f):
        try:
            with self.lock:
                return f()
        except onav.Error as e:
            log.error("%s: %s", context.peer(), e)
            context.abort(grpc.StatusCode.UNAVAILABLE, str(e))

    # ---- evaluation.Environment
    def num_episodes(self, request, context):
        return self._guard(context, lambda: self._reply({"num_episodes": self._session(context).num_episodes()}))

    def reset(self, request, context):
        def run():
            client = self._session(context)
            if not client.reset():
                context.abort(grpc.StatusCode.OUT_OF_RANGE, "no episode is left")
            self.done = False
            return self._observations(client)
        return self._guard(context, run)

    def episode_over(self, request, context):
        return self._guard(context, lambda: (self._session(context), self._reply({"episode_over": self.done}))[1])

    def act_on_environment(self, request, context):
        def run():
            client = self._session(context)
            action = self._action(request, context)
            try:
                action_id = onav.action_id(action, client.session["num_actions"])
            except onav.Error as e:
                self._refuse(context, f"holds no action of this session: {e}")
            self.done = client.step(action_id)
            return self._observations(client)
        return self._guard(context, run)

    def get_metrics(self, request, context):
        def run():
            client = self._session(context)
            self._action(request, context)  # the last action, as habitat sends it: checked, unused
            m = client.metrics()
            return self._reply({"metrics": {k: m[k] for k in ("distance_to_goal", "success", "spl", "softspl")}})
        return self._guard(context, run)

    def evalai_update_submission(self, request, context):
        def run():
            log.info("%s: the submission is over", context.peer())
            if self.client is not None and self.client.connected:
                self.client.goodbye()
            self.client = None
            self.peer = None
            if not self.args.serve_forever:
                self.finished.set()
            return self._reply({})
        return self._guard(context, run)


def main(argv=None):
    parser = argparse.ArgumentParser(prog="onav-habitat-bridge", description=__doc__.split("\n\n")[0])
    parser.add_argument("--address", default="[::]:8085", help="host:port to serve gRPC on ([::]:8085)")
    parser.add_argument("--domain", type=int, default=0, help="the onav-server's DDS domain (0)")
    parser.add_argument("--name", default="habitat-agent", help="the agent's name in the results")
    parser.add_argument("--plain-observations", action="store_true",
                        help="send observations as plain dicts, not habitat.core.simulator.Observations")
    parser.add_argument("--connect-timeout", type=float, default=120, help="seconds to wait for the onav-server")
    parser.add_argument("--serve-forever", action="store_true", help="do not exit after evalai_update_submission")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="[onav-habitat-bridge %(asctime)s] %(message)s", stream=sys.stderr)
    finished = threading.Event()
    server = grpc.server(futures.ThreadPoolExecutor(max_workers=4),
                         options=[("grpc.max_send_message_length", 64 << 20),
                                  ("grpc.max_receive_message_length", 1 << 20)])
    evaluation_pb2_grpc.add_EnvironmentServicer_to_server(Bridge(args, finished), server)
    if server.add_insecure_port(args.address) == 0:
        log.error("cannot listen on %s", args.address)
        return 1
    server.start()
    log.info("serving evaluation.Environment on %s for the onav-server on DDS domain %d", args.address, args.domain)
    try:
        finished.wait()
    except KeyboardInterrupt:
        pass
    server.stop(grace=2).wait()
    return 0


if __name__ == "__main__":
    sys.exit(main())
