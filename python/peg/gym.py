"""Gymnasium environments: one agent played from Python against nature
(`peg/Rover-v0`) or against one of peg's agents (`peg/PursuitEvasion-v0`).
docs/python.md."""

from __future__ import annotations

from typing import Optional

import gymnasium

from .env import PegParallelEnv


class PegEnv(gymnasium.Env):
    """One seat of a peg game as a Gymnasium environment.

    `agent` is the seat played from Python (`evader` or `pursuer` in mode
    `pe`, `rover` in mode `single`); in `pe` the other seat plays
    `opponent` (`fuzzy`, `greedy` or `dstar`). Observations, actions and
    rewards are those of `PegParallelEnv`.
    """

    metadata = PegParallelEnv.metadata

    def __init__(
        self,
        agent: str = "evader",
        opponent: str = "fuzzy",
        mode: str = "pe",
        render_mode: Optional[str] = None,
        **kwargs,
    ):
        opponents = {}
        if mode == "pe":
            if agent not in ("evader", "pursuer"):
                raise ValueError(f"agent: {agent!r} is not one of 'evader', 'pursuer'")
            opponents = {"pursuer" if agent == "evader" else "evader": opponent}
        self._env = PegParallelEnv(mode=mode, opponents=opponents, render_mode=render_mode, **kwargs)
        if self._env.possible_agents != [agent]:
            raise ValueError(f"agent: {agent!r} does not play in mode {mode!r}")
        self._agent = agent
        self.observation_space = self._env.observation_space(agent)
        self.action_space = self._env.action_space(agent)
        self.render_mode = render_mode

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        obs, infos = self._env.reset(seed=seed, options=options)
        return obs[self._agent], infos[self._agent]

    def step(self, action):
        if action not in self.action_space:
            raise ValueError(f"action {action!r} is outside the action space Discrete(9)")
        obs, rewards, terms, truncs, infos = self._env.step({self._agent: int(action)})
        a = self._agent
        return obs[a], rewards[a], terms[a], truncs[a], infos[a]

    def render(self):
        return self._env.render()

    @property
    def trajectory_hash(self) -> str:
        return self._env.trajectory_hash


def rover_env(**kwargs) -> PegEnv:
    """`peg/Rover-v0`: the rover of a single game, against nature."""
    kwargs.setdefault("preset", "default")
    return PegEnv(agent="rover", mode="single", **kwargs)


def pursuit_evasion_env(**kwargs) -> PegEnv:
    """`peg/PursuitEvasion-v0`: the evader (or `agent="pursuer"`) against a peg agent."""
    return PegEnv(mode="pe", **kwargs)
