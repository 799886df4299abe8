"""An agent process written in Python: takes a seat in a multi-process peg
game over iceoryx2's own Python bindings, on the same services and payload
layout as `peg-agent` (docs/protocol.md), and asks a Python policy for
each move (docs/python.md, "Agents as processes").

    peg run --evader-cmd "python3 -m peg.agent mypolicy:act"
    peg ctl replace evader --cmd "python3 -m peg.agent mypolicy:act"

`mypolicy:act` names a function (module path, colon, attribute; the
module is looked for in the working folder first) that gets the
observation dict of `peg.parallel_env` (numpy arrays; `pausing` is always
0, a pausing agent is not asked; plus `tick`, the tick observed) and
returns an action 0..8, or `(action, delay_high)`. The supervisor appends `--game ID --role ROLE`
(and `--resume` on a restart).
"""

from __future__ import annotations

import argparse
import ctypes
import hashlib
import importlib
import os
import sys
import time

import numpy as np

from .env import MOVES, STAY, WINDOW, make_observation

PROTOCOL = 4
RADIUS = WINDOW // 2
BASE_DIR = "/dev/shm"
# Event ids.
WORLD_ATTACH = 1
SUPERVISOR_AGENT = 2
# ObsMsg kinds, MoveMsg kinds.
OBS_DECIDE, OBS_STOP, OBS_FINISH, OBS_NEXT = 1, 2, 3, 4
MOVE_HELLO, MOVE_MOVE = 1, 2
INTEL_NONE, INTEL_SENSED, INTEL_OCTANT = 0, 1, 2
STEP_EXTERNAL = 5


class ObsMsg(ctypes.Structure):
    """`peg/obs.v1` (ipc/protocol/src/shm.rs)."""

    _fields_ = [
        ("seq", ctypes.c_uint64),
        ("protocol", ctypes.c_uint32),
        ("kind", ctypes.c_uint32),
        ("tick", ctypes.c_uint32),
        ("x", ctypes.c_int32),
        ("y", ctypes.c_int32),
        ("has_destination", ctypes.c_uint8),
        ("intel", ctypes.c_uint8),
        ("octant", ctypes.c_uint8),
        ("_pad", ctypes.c_uint8),
        ("dest_x", ctypes.c_int32),
        ("dest_y", ctypes.c_int32),
        ("opp_x", ctypes.c_int32),
        ("opp_y", ctypes.c_int32),
        ("age", ctypes.c_uint32),
    ]

    @staticmethod
    def type_name() -> str:
        return "peg/obs.v1"


class MoveMsg(ctypes.Structure):
    """`peg/move.v2` (ipc/protocol/src/shm.rs)."""

    _fields_ = [
        ("seq", ctypes.c_uint64),
        ("decision_ns", ctypes.c_uint64),
        ("protocol", ctypes.c_uint32),
        ("kind", ctypes.c_uint32),
        ("tick", ctypes.c_uint32),
        ("pid", ctypes.c_uint32),
        ("has_target", ctypes.c_uint8),
        ("step_kind", ctypes.c_uint8),
        ("delay_high", ctypes.c_uint8),
        ("_pad", ctypes.c_uint8),
        ("target_x", ctypes.c_int32),
        ("target_y", ctypes.c_int32),
        ("violations", ctypes.c_uint32),
        ("version", ctypes.c_uint8 * 16),
        ("rng_pos_lo", ctypes.c_uint64),
        ("rng_pos_hi", ctypes.c_uint64),
        ("pending_reward", ctypes.c_double),
        ("update_value", ctypes.c_double),
        ("update_rho", ctypes.c_double),
        ("mark_x", ctypes.c_int32),
        ("mark_y", ctypes.c_int32),
        ("mark_dest_x", ctypes.c_int32),
        ("mark_dest_y", ctypes.c_int32),
        ("unwet_x", ctypes.c_int32),
        ("unwet_y", ctypes.c_int32),
        ("pending_state", ctypes.c_uint16),
        ("update_state", ctypes.c_uint16),
        ("pending_action", ctypes.c_uint8),
        ("update_action", ctypes.c_uint8),
        ("delta_flags", ctypes.c_uint8),
        ("_pad2", ctypes.c_uint8),
    ]

    @staticmethod
    def type_name() -> str:
        return "peg/move.v2"


class TerrainHeader(ctypes.Structure):
    """`peg/terrain-header.v1`: the user header of the terrain sample."""

    _fields_ = [
        ("protocol", ctypes.c_uint32),
        ("width", ctypes.c_uint32),
        ("height", ctypes.c_uint32),
        ("scenario_len", ctypes.c_uint32),
        ("digest", ctypes.c_uint8 * 64),
    ]

    @staticmethod
    def type_name() -> str:
        return "peg/terrain-header.v1"


class Domain:
    """The game's iceoryx2 domain, as `peg_ipc::Domain` makes it: files
    prefixed `peg<hash>_`, root `/dev/shm/peg-<hash>/`, `<hash>` the first
    16 hex digits of SHA-256(game id); services named `peg/<game>/<what>`."""

    def __init__(self, iox, game: str):
        self.iox = iox
        self.game = game
        h = hashlib.sha256(game.encode()).hexdigest()[:16]
        self.config = iox.config.default()
        self.config.global_cfg.prefix = iox.FileName.new(f"peg{h}_")
        self.config.global_cfg.root_path = iox.Path.new(f"{BASE_DIR}/peg-{h}/")

    def service(self, what: str):
        return self.iox.ServiceName.new(f"peg/{self.game}/{what}")

    def node(self, name: str):
        iox = self.iox
        return (
            iox.NodeBuilder.new()
            .name(iox.NodeName.new(name))
            .config(self.config)
            .signal_handling_mode(iox.SignalHandlingMode.Disabled)
            .create(iox.ServiceType.Ipc)
        )


def load_policy(spec: str):
    """`module:function` → the function."""
    if ":" not in spec:
        raise SystemExit(f"peg.agent: policy `{spec}`: expected MODULE:FUNCTION")
    module, attr = spec.split(":", 1)
    sys.path.insert(0, os.getcwd())
    try:
        fn = getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError) as e:
        raise SystemExit(f"peg.agent: policy `{spec}`: {e}")
    if not callable(fn):
        raise SystemExit(f"peg.agent: policy `{spec}` is not callable")
    return fn


class Terrain:
    """The world's terrain sample, viewed in place (no copy)."""

    def __init__(self, sample):
        self.sample = sample  # keeps the shared memory mapped
        h = sample.user_header().contents
        if h.protocol != PROTOCOL:
            raise SystemExit(f"peg.agent: terrain protocol {h.protocol}, this agent speaks {PROTOCOL}")
        self.width, self.height = h.width, h.height
        n = h.width * h.height
        buf = sample.payload().as_memory_view()
        raw = np.frombuffer(buf, dtype=np.uint8)
        self.heights = raw[: 4 * n].view(np.float32).reshape(h.height, h.width)
        self.regions = raw[4 * n : 5 * n].reshape(h.height, h.width)
        self.obstacles = raw[5 * n : 6 * n].reshape(h.height, h.width)

    def window(self, x: int, y: int):
        """The 15 x 15 around (x, y), rows from the south; off the grid
        is no-go ground of height 0."""
        heights = np.zeros((WINDOW, WINDOW), dtype=np.float32)
        regions = np.full((WINDOW, WINDOW), 8, dtype=np.uint8)
        obstacles = np.zeros((WINDOW, WINDOW), dtype=np.uint8)
        x0, y0 = x - RADIUS, y - RADIUS
        xa, xb = max(x0, 0), min(x0 + WINDOW, self.width)
        ya, yb = max(y0, 0), min(y0 + WINDOW, self.height)
        if xa < xb and ya < yb:
            dst = (slice(ya - y0, yb - y0), slice(xa - x0, xb - x0))
            heights[dst] = self.heights[ya:yb, xa:xb]
            regions[dst] = self.regions[ya:yb, xa:xb]
            obstacles[dst] = self.obstacles[ya:yb, xa:xb]
        return heights, regions, obstacles


def observation(t: Terrain, m: ObsMsg) -> dict:
    """The observation dict of `peg.parallel_env` from an `ObsMsg`."""
    if m.intel == INTEL_SENSED:
        opponent = ("sensed", m.opp_x - m.x, m.opp_y - m.y)
    elif m.intel == INTEL_OCTANT:
        opponent = ("octant", int(m.octant), int(m.age))
    else:
        opponent = ("none",)
    destination = (m.dest_x - m.x, m.dest_y - m.y) if m.has_destination else None
    obs = make_observation(*t.window(m.x, m.y), destination, opponent, False)
    obs["tick"] = int(m.tick)
    return obs


def answer(m: ObsMsg, action, decision_ns: int) -> MoveMsg:
    """The MOVE message for `action` (0..8, or `(action, delay_high)`)."""
    delay_high = False
    if isinstance(action, tuple):
        action, delay_high = action
    a = int(action)
    out = MoveMsg(protocol=PROTOCOL, kind=MOVE_MOVE, seq=m.seq, tick=m.tick, pid=os.getpid())
    out.step_kind = STEP_EXTERNAL
    out.decision_ns = decision_ns
    if 0 <= a < 8:
        dx, dy = MOVES[a]
        out.has_target = 1
        out.target_x, out.target_y = m.x + dx, m.y + dy
        out.delay_high = int(bool(delay_high))
    elif a != STAY:
        # Not a move: an answer the referee refuses and counts.
        out.has_target = 1
        out.target_x, out.target_y = m.x + 1000, m.y + 1000
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python3 -m peg.agent", description=__doc__.splitlines()[0])
    ap.add_argument("policy", help="MODULE:FUNCTION, the policy asked for each move")
    ap.add_argument("--game", required=True)
    ap.add_argument("--role", required=True, choices=("rover", "evader", "pursuer"))
    ap.add_argument("--resume", action="store_true", help="a restart: the supervisor's state is ignored")
    ap.add_argument("--attach-timeout-ms", type=int, default=10_000)
    args, _unknown = ap.parse_known_args(argv)
    policy = load_policy(args.policy)
    import iceoryx2 as iox  # imported late: --help works without it

    d = Domain(iox, args.game)
    node = d.node(args.role)
    started = time.perf_counter_ns()
    deadline = time.monotonic() + args.attach_timeout_ms / 1000

    terrain_svc = (
        node.service_builder(d.service("terrain"))
        # Words, as peg-world publishes them (ipc/protocol/src/shm.rs,
        # `TerrainWord`): the bytes are read through them below.
        .publish_subscribe(iox.Slice[ctypes.c_uint64])
        .user_header(TerrainHeader)
        .open()
    )
    terrain_sub = terrain_svc.subscriber_builder().create()
    terrain_ready = node.service_builder(d.service("terrain")).event().open_or_create().listener_builder().create()
    world = node.service_builder(d.service("world")).event().open_or_create().notifier_builder().create()
    def take_terrain(deadline, last=None):
        """The newest terrain sample whose digest is not `last` (a next
        game's: its NEXT may come before the world publishes it, and a
        sample of the last terrain may wait from a restarted world)."""
        sample = None
        while sample is None:
            world.notify_with_custom_event_id(iox.EventId.new(WORLD_ATTACH))
            terrain_ready.timed_wait(iox.Duration.from_millis(100))
            newer = terrain_sub.receive()
            while newer is not None:
                sample, newer = newer, terrain_sub.receive()
            if sample is not None and bytes(sample.user_header().contents.digest) == last:
                sample = None
            if sample is None and time.monotonic() > deadline:
                print(f"peg.agent: no terrain from the world of game `{args.game}`", file=sys.stderr)
                return None
        return Terrain(sample)

    terrain = take_terrain(deadline)
    if terrain is None:
        return 2
    role = args.role
    obs_svc = (
        node.service_builder(d.service(f"obs/{role}")).publish_subscribe(ObsMsg).open()
    )
    obs_sub = obs_svc.subscriber_builder().create()
    obs_ready = node.service_builder(d.service(f"obs/{role}")).event().open_or_create().listener_builder().create()
    moves = (
        node.service_builder(d.service(f"move/{role}")).publish_subscribe(MoveMsg).open()
    ).publisher_builder().create()
    supervisor = (
        node.service_builder(d.service("supervisor")).event().open_or_create().notifier_builder().create()
    )
    wake = iox.EventId.new(SUPERVISOR_AGENT)

    def say(m: MoveMsg):
        moves.send_copy(m)
        supervisor.notify_with_custom_event_id(wake)

    hello = MoveMsg(protocol=PROTOCOL, kind=MOVE_HELLO, pid=os.getpid())
    hello.decision_ns = time.perf_counter_ns() - started
    version = b"python"
    for i, b in enumerate(version):
        hello.version[i] = b
    say(hello)
    while True:
        latest = None
        while latest is None:
            s = obs_sub.receive()
            while s is not None:
                latest = ObsMsg.from_buffer_copy(s.payload().contents)
                s = obs_sub.receive()
            if latest is None:
                obs_ready.timed_wait(iox.Duration.from_millis(50))
        if latest.kind == OBS_STOP:
            return 0
        if latest.kind == OBS_FINISH:
            # The game is over; a learning agent would send its values
            # back now (Python agents do not learn): wait for the STOP.
            continue
        if latest.kind == OBS_NEXT:
            # A next game on this process (docs/processes.md, "Processes
            # that stay"): the world's new terrain when it changed, then
            # the hello again. The policy sees the same observations.
            t0 = time.perf_counter_ns()
            if latest.x != 0:
                last = bytes(terrain.sample.user_header().contents.digest)
                terrain = None  # the old sample is released first
                terrain = take_terrain(time.monotonic() + args.attach_timeout_ms / 1000, last)
                if terrain is None:
                    return 2
            hello.decision_ns = time.perf_counter_ns() - t0
            say(hello)
            continue
        t0 = time.perf_counter_ns()
        action = policy(observation(terrain, latest))
        say(answer(latest, action, time.perf_counter_ns() - t0))


if __name__ == "__main__":
    sys.exit(main())
