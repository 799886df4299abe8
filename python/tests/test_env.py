"""The `peg` Python package against PettingZoo's and Gymnasium's own test
suites, and against `peg run`: same seed, same game (docs/python.md)."""

import json
import os
import pathlib
import subprocess

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import parallel_api_test, parallel_seed_test

import peg

ROOT = pathlib.Path(__file__).resolve().parents[2]


def peg_bin() -> str:
    """The `peg` binary of this checkout (`PEG_BIN` overrides)."""
    if "PEG_BIN" in os.environ:
        return os.environ["PEG_BIN"]
    for profile in ("debug", "release"):
        p = ROOT / "target" / profile / "peg"
        if p.exists():
            return str(p)
    pytest.fail("peg is not built: run `cargo build` at the repository root first")


def peg_run(*args) -> dict:
    out = subprocess.run(
        [peg_bin(), "run", "--in-process", "--json", *args],
        check=True,
        capture_output=True,
        text=True,
    )
    return json.loads(out.stdout)


def test_parallel_api_both_sides_from_python():
    parallel_api_test(peg.parallel_env(preset="sim10", max_ticks=300), num_cycles=300)


def test_parallel_api_against_a_builtin_pursuer():
    env = peg.parallel_env(preset="default", opponents={"pursuer": "fuzzy"}, max_ticks=200)
    parallel_api_test(env, num_cycles=200)


def test_parallel_seed():
    parallel_seed_test(lambda: peg.parallel_env(preset="sim10", max_ticks=100))


@pytest.mark.parametrize(
    "env_id, kwargs",
    [
        ("peg/PursuitEvasion-v0", {"max_ticks": 200}),
        ("peg/PursuitEvasion-v0", {"agent": "pursuer", "opponent": "dstar", "max_ticks": 200}),
        ("peg/Rover-v0", {"max_ticks": 200}),
    ],
)
def test_gymnasium_check_env(env_id, kwargs):
    env = gymnasium.make(env_id, render_mode="rgb_array", **kwargs)
    check_env(env.unwrapped, skip_render_check=False)


def test_builtin_agents_on_both_sides_give_peg_runs_game():
    for preset, seed in (("default", 1), ("sim10", 1003)):
        g = peg.Game(preset=preset, seed=seed)
        g.reset()
        while g.outcome() is None:
            g.step({})
        want = peg_run("--preset", preset, "--seed", str(seed))
        assert g.trajectory_hash() == want["trajectory_hash"], preset
        assert g.outcome() == want["outcome"]
        assert g.tick() == want["ticks"]


def test_python_agent_replaying_the_fuzzy_evader_gives_its_game():
    # Record the fuzzy evader's moves (and their pace) with peg's agents on
    # both seats, then play them from Python against peg's pursuer.
    g = peg.Game(preset="sim10", seed=1002)
    g.reset()
    moves = []
    while g.outcome() is None:
        rec = g.step({})
        e = rec["agents"]["evader"]
        moves.append((e["action"], e["move"], e["delay_high"]))
    recorded = g.trajectory_hash()
    assert recorded == peg_run("--preset", "sim10", "--seed", "1002")["trajectory_hash"]
    g = peg.Game(preset="sim10", seed=1002, python=["evader"])
    g.reset()
    for action, move, delay_high in moves:
        if g.observe("evader")["pausing"]:
            assert action == "pause"
            rec = g.step({})
        else:
            assert action in ("moved", "no_move"), action
            a = (move, delay_high) if action == "moved" else peg.STAY
            rec = g.step({"evader": a})
        assert rec["agents"]["evader"]["action"] == action
    assert g.outcome() is not None
    assert g.trajectory_hash() == recorded


def test_observation_holds_no_exact_position_outside_the_metazone():
    env = peg.parallel_env(preset="sim10", seed=1001, opponents={"pursuer": "fuzzy"})
    obs, _ = env.reset(seed=1001)
    kinds = set()
    rng = np.random.default_rng(0)
    while env.agents:
        o = obs["evader"]
        kinds.add(int(o["opponent_kind"]))
        if o["opponent_kind"] == 1:  # sensed: inside its 15 x 15
            assert np.abs(o["opponent_offset"]).max() <= 7
            assert o["octant"] == 8
        else:
            assert not o["opponent_offset"].any()
        obs, *_ = env.step({"evader": int(rng.integers(0, 8))})
    assert 2 in kinds, "the evader got octant reports"


def test_envs_are_independent_and_leave_no_shared_memory():
    before = set(os.listdir("/dev/shm"))
    a = peg.parallel_env(preset="sim10", max_ticks=50)
    b = peg.parallel_env(preset="sim10", max_ticks=50)
    alone = peg.parallel_env(preset="sim10", max_ticks=50)
    for e in (a, b, alone):
        e.reset(seed=7)
    step = {"evader": 0, "pursuer": 4}
    while alone.agents:
        alone.step(step)
        a.step(step)
        b.step({"evader": 2, "pursuer": 2})
    while a.agents:
        a.step(step)
    assert a.trajectory_hash == alone.trajectory_hash
    assert b.trajectory_hash != alone.trajectory_hash
    del a, b, alone
    assert set(os.listdir("/dev/shm")) == before


def test_render_is_an_rgb_array():
    env = peg.parallel_env(preset="sim10", render_mode="rgb_array")
    env.reset(seed=1)
    img = env.render()
    assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 3
    assert img.std() > 0


def test_bad_input_is_a_clear_python_exception():
    env = peg.parallel_env(preset="sim10", max_ticks=5)
    env.reset(seed=1)
    with pytest.raises(ValueError, match="outside the action space"):
        env.step({"evader": 9, "pursuer": 0})
    with pytest.raises(ValueError, match="no action for 'pursuer'"):
        env.step({"evader": 0})
    while env.agents:
        env.step({"evader": 0, "pursuer": 0})
    with pytest.raises(RuntimeError, match="after the game ended"):
        env.step({"evader": 0, "pursuer": 0})
    with pytest.raises(RuntimeError, match="the game is over"):
        env._game.step({"evader": 0, "pursuer": 0})
    with pytest.raises(ValueError, match="unknown preset|no preset|preset"):
        peg.parallel_env(preset="sim99")
    with pytest.raises(ValueError, match="is not one of fuzzy"):
        peg.parallel_env(opponents={"pursuer": "clever"})
    with pytest.raises(ValueError, match="does not play"):
        peg.parallel_env(mode="single", opponents={"pursuer": "fuzzy"})
    with pytest.raises(ValueError, match="every seat"):
        peg.parallel_env(opponents={"pursuer": "fuzzy", "evader": "greedy"})
    with pytest.raises(ValueError, match="(?s)line 1.*unknown field `speed`"):
        bad = pathlib.Path(os.environ.get("TMPDIR", "/tmp")) / f"peg-bad-{os.getpid()}.toml"
        bad.write_text("speed = 3\n")
        try:
            peg.parallel_env(scenario=str(bad))
        finally:
            bad.unlink()
    with pytest.raises(ValueError, match="mode"):
        peg.parallel_env(mode="chase")
    with pytest.raises(ValueError, match="Discrete"):
        gymnasium.make("peg/Rover-v0").unwrapped.step(12)
