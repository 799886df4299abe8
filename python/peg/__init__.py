"""peg for Python: pursuit-evasion games on real terrain with the thesis's
cognitive agents, as PettingZoo and Gymnasium environments (docs/python.md).

    import peg
    env = peg.parallel_env(preset="default", opponents={"pursuer": "fuzzy"})
    obs, infos = env.reset(seed=1)
"""

import gymnasium

from . import _peg
from ._peg import Game
from .env import MOVES, STAY, WINDOW, PegParallelEnv, parallel_env
from .gym import PegEnv, pursuit_evasion_env, rover_env

__all__ = [
    "Game",
    "MOVES",
    "STAY",
    "WINDOW",
    "PegEnv",
    "PegParallelEnv",
    "parallel_env",
    "pursuit_evasion_env",
    "rover_env",
]

for _id, _entry in (
    ("peg/PursuitEvasion-v0", "peg.gym:pursuit_evasion_env"),
    ("peg/Rover-v0", "peg.gym:rover_env"),
):
    if _id not in gymnasium.registry:
        gymnasium.register(id=_id, entry_point=_entry)
