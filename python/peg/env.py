"""PettingZoo's ParallelEnv over one peg game (docs/python.md).

The referee is peg's own (simultaneous moves, the slow-go pace, capture,
arrival, rejected moves); an agent's observation is exactly what the
referee lets it know: its 15 x 15 window, the offset to its destination,
the opponent's offset when sensed or the last octant report and its age,
and whether it is pausing this tick.
"""

from __future__ import annotations

import functools
from typing import Any, Dict, Optional

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from . import _peg

WINDOW = _peg.WINDOW
STAY = _peg.STAY
#: (dx, dy) of actions 0..7: E, NE, N, NW, W, SW, S, SE (y grows north).
MOVES = tuple(tuple(m) for m in _peg.MOVES)

_OPPONENT_KIND = {"none": 0, "sensed": 1, "octant": 2}
_NO_OCTANT = 8
_POLICIES = ("fuzzy", "greedy", "dstar")


def observation_space(width: int, height: int, max_ticks: int) -> spaces.Dict:
    """The space of one agent's observation on a `width` x `height` terrain."""
    reach = max(width, height)
    offset = spaces.Box(-reach, reach, shape=(2,), dtype=np.int32)
    return spaces.Dict(
        {
            "heights": spaces.Box(0.0, 1.0, shape=(WINDOW, WINDOW), dtype=np.float32),
            "regions": spaces.Box(0, 8, shape=(WINDOW, WINDOW), dtype=np.uint8),
            "obstacles": spaces.Box(0, 2, shape=(WINDOW, WINDOW), dtype=np.uint8),
            "destination": offset,
            "has_destination": spaces.Discrete(2),
            "opponent_kind": spaces.Discrete(3),
            "opponent_offset": offset,
            "octant": spaces.Discrete(_NO_OCTANT + 1),
            "octant_age": spaces.Box(0, max(max_ticks, 1), shape=(1,), dtype=np.int32),
            "pausing": spaces.Discrete(2),
        }
    )


def make_observation(heights, regions, obstacles, destination, opponent, pausing) -> Dict[str, Any]:
    """An observation of the space above from its parts: the three 15 x 15
    arrays, the destination offset (or None), the opponent as the native
    module gives it (`("none",)`, `("sensed", dx, dy)`, `("octant",
    octant, age)`) and whether the agent pauses. The envs and the agent
    process (`peg.agent`) both build theirs here."""
    kind, *rest = opponent
    offset = np.zeros(2, dtype=np.int32)
    octant, age = _NO_OCTANT, 0
    if kind == "sensed":
        offset[:] = rest
    elif kind == "octant":
        octant, age = rest
    return {
        "heights": heights,
        "regions": regions,
        "obstacles": obstacles,
        "destination": np.array(destination if destination is not None else (0, 0), dtype=np.int32),
        "has_destination": int(destination is not None),
        "opponent_kind": _OPPONENT_KIND[kind],
        "opponent_offset": offset,
        "octant": int(octant),
        "octant_age": np.array([age], dtype=np.int32),
        "pausing": int(pausing),
    }


def to_observation(raw: Dict[str, Any]) -> Dict[str, Any]:
    """The native observation dict as numpy arrays of the space above."""
    side = (WINDOW, WINDOW)
    return make_observation(
        np.frombuffer(raw["heights"], dtype="<f4").reshape(side).astype(np.float32),
        np.frombuffer(raw["regions"], dtype=np.uint8).reshape(side).copy(),
        np.frombuffer(raw["obstacles"], dtype=np.uint8).reshape(side).copy(),
        raw["destination"],
        raw["opponent"],
        raw["pausing"],
    )


def _terminal_reward(role: str, outcome: Optional[str]) -> float:
    """+1 / -1 for the side the outcome favours; 0 for a timeout."""
    if outcome == "reached":
        return 1.0 if role in ("rover", "evader") else -1.0
    if outcome == "captured":
        return 1.0 if role == "pursuer" else -1.0
    if outcome == "stuck":
        return -1.0
    return 0.0


class PegParallelEnv(ParallelEnv):
    """A peg game as a PettingZoo ParallelEnv.

    `agents` are the seats played from Python: in mode `pe` the evader and
    the pursuer, less those `opponents` gives to peg's own agents
    (`{"pursuer": "fuzzy"}`, or `greedy`, `dstar`); in mode `single` the
    rover. Actions are `Discrete(9)`: 0..7 the moves E, NE, N, NW, W, SW, S,
    SE, 8 stay (no move: a single game then ends `stuck`, as the referee
    rules for any agent). A pausing agent's action is ignored.

    Rewards: +1 / -1 at the end for the side the outcome favours (timeout
    0, and a truncation), `step_reward` every tick and `violation_reward`
    for each separation radius (the referee's count) the agent's move
    entered.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10, "name": "peg_v0", "is_parallelizable": True}

    def __init__(
        self,
        scenario: Optional[str] = None,
        preset: Optional[str] = "default",
        seed: Optional[int] = None,
        mode: str = "pe",
        opponents: Optional[Dict[str, str]] = None,
        max_ticks: Optional[int] = None,
        render_mode: Optional[str] = None,
        step_reward: float = 0.0,
        violation_reward: float = 0.0,
    ):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode: {render_mode!r} is not one of None, 'rgb_array'")
        if mode not in ("pe", "single"):
            raise ValueError(f"mode: {mode!r} is not one of 'pe', 'single'")
        opponents = dict(opponents or {})
        for role, policy in opponents.items():
            if policy not in _POLICIES:
                raise ValueError(
                    f"opponents[{role!r}]: {policy!r} is not one of {', '.join(_POLICIES)}"
                )
        if scenario is not None:
            preset = None
        probe = _peg.Game(scenario=scenario, preset=preset, mode=mode, max_ticks=max_ticks)
        playing = probe.agents()
        for role in opponents:
            if role not in playing:
                raise ValueError(
                    f"opponents: {role!r} does not play in mode {mode!r} (agents: {', '.join(playing)})"
                )
        self._python = [r for r in playing if r not in opponents]
        if not self._python:
            raise ValueError("opponents: every seat is given to peg's agents; leave one to Python")
        self._game = _peg.Game(
            scenario=scenario,
            preset=preset,
            mode=mode,
            seed=seed,
            max_ticks=max_ticks,
            python=self._python,
            policies=opponents,
        )
        self._seed = seed
        self._game.reset(seed)
        width, height = self._game.size()
        self._max_ticks = int(max_ticks) if max_ticks is not None else 10_000
        self._space = observation_space(width, height, self._max_ticks)
        self.possible_agents = list(self._python)
        self.agents = list(self._python)
        self.render_mode = render_mode
        self.step_reward = float(step_reward)
        self.violation_reward = float(violation_reward)
        self._fresh = True
        #: Nanoseconds the last step spent in Rust (referee and peg's agents).
        self.last_native_ns = 0

    @functools.lru_cache(maxsize=None)
    def observation_space(self, agent: str) -> spaces.Dict:
        return self._space

    @functools.lru_cache(maxsize=None)
    def action_space(self, agent: str) -> spaces.Discrete:
        return spaces.Discrete(9)

    def _observations(self):
        return {a: to_observation(self._game.observe(a)) for a in self.agents}

    def reset(self, seed: Optional[int] = None, options: Optional[dict] = None):
        """A new game: with `seed` that game's seed, else the next seed."""
        if seed is not None:
            self._seed = int(seed)
        elif not self._fresh:
            self._seed = None if self._seed is None else self._seed + 1
        if not (self._fresh and seed is None):
            self._game.reset(self._seed)
        self._fresh = False
        self.agents = list(self.possible_agents)
        return self._observations(), {a: {} for a in self.agents}

    def step(self, actions: Dict[str, Any]):
        if not self.agents:
            raise RuntimeError("step() after the game ended: call reset()")
        unknown = set(actions) - set(self.agents)
        if unknown:
            raise ValueError(f"actions for agents not in play: {sorted(unknown)}")
        given = {}
        for a in self.agents:
            if a not in actions:
                raise ValueError(f"no action for {a!r}")
            given[a] = int(actions[a])
        # The game ignores the actions of pausing agents.
        rec = self._game.step(given)
        self.last_native_ns = rec["native_ns"]
        outcome = rec["outcome"]
        rewards, terms, truncs, infos = {}, {}, {}, {}
        for a in self.agents:
            part = rec["agents"][a]
            r = self.step_reward + self.violation_reward * part["reference_violations"]
            if outcome is not None:
                r += _terminal_reward(a, outcome)
            rewards[a] = r
            terms[a] = outcome is not None and outcome != "timeout"
            truncs[a] = outcome == "timeout"
            infos[a] = {"action": part["action"], "tick": rec["tick"], "outcome": outcome}
        observations = self._observations()
        if outcome is not None:
            self.agents = []
        return observations, rewards, terms, truncs, infos

    def render(self):
        if self.render_mode is None:
            return None
        rgb, w, h = self._game.render()
        return np.frombuffer(rgb, dtype=np.uint8).reshape(h, w, 3).copy()

    def close(self):
        pass

    @property
    def trajectory_hash(self) -> str:
        """The game's `trajectory_hash` so far, as `peg run` reports it."""
        return self._game.trajectory_hash()


def parallel_env(**kwargs) -> PegParallelEnv:
    """`PegParallelEnv(**kwargs)`, PettingZoo's usual constructor name."""
    return PegParallelEnv(**kwargs)
