"""A policy that replays recorded moves (tests): `PEG_REPLAY_MOVES` names a
JSON object mapping each observed tick to `[action, delay_high]`."""

import json
import os

_moves = None


def act(obs):
    global _moves
    if _moves is None:
        with open(os.environ["PEG_REPLAY_MOVES"]) as f:
            _moves = {int(k): tuple(v) for k, v in json.load(f).items()}
    action, delay_high = _moves[int(obs["tick"])]
    return int(action), bool(delay_high)
