"""Python agents as their own processes in a multi-process game, over
iceoryx2's Python bindings (`python3 -m peg.agent`, docs/python.md).
Python agents do not learn: the games are of mode `pe`."""

import json
import os
import pathlib
import subprocess
import sys
import time
import uuid

import peg
from test_env import peg_bin

HERE = pathlib.Path(__file__).resolve().parent
AGENT = f"{sys.executable} -m peg.agent replay_policy:act"


def record_evader(preset: str, seed: int, path: pathlib.Path) -> str:
    """Plays the game with peg's agents on both seats, writes the evader's
    decisions (by observed tick) to `path`, returns the game's hash."""
    g = peg.Game(preset=preset, mode="pe", seed=seed)
    g.reset()
    moves = {}
    while g.outcome() is None:
        rec = g.step({})
        e = rec["agents"]["evader"]
        if e["action"] == "moved":
            moves[rec["tick"] - 1] = [e["move"], e["delay_high"]]
        elif e["action"] == "no_move":
            moves[rec["tick"] - 1] = [peg.STAY, False]
    path.write_text(json.dumps(moves))
    return g.trajectory_hash()


def shm_of(game: str):
    """The game's files in /dev/shm (its domain folder and prefixed files)."""
    import hashlib

    h = hashlib.sha256(game.encode()).hexdigest()[:16]
    return [n for n in os.listdir("/dev/shm") if n.startswith(f"peg{h}_") or n == f"peg-{h}"]


def run_env(tmp_path):
    env = dict(os.environ)
    env["PEG_REPLAY_MOVES"] = str(tmp_path / "moves.json")
    return env


def test_a_python_agent_process_replaying_the_fuzzy_evader_gives_its_game(tmp_path):
    recorded = record_evader("sim10", 1002, tmp_path / "moves.json")
    game = f"py-{uuid.uuid4().hex[:12]}"
    out = subprocess.run(
        [peg_bin(), "run", "--preset", "sim10", "--mode", "pe", "--seed", "1002", "--game", game,
         "--evader-cmd", AGENT, "--json"],
        cwd=HERE, env=run_env(tmp_path), capture_output=True, text=True, timeout=120,
    )
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)
    assert result["trajectory_hash"] == recorded
    ev = result["agents"]["evader"]
    assert ev["rejected_moves"] == 0 and ev["missed_deadlines"] == 0, ev
    assert shm_of(game) == []


def test_peg_ctl_replace_seats_a_python_agent_mid_game(tmp_path):
    recorded = record_evader("sim10", 1003, tmp_path / "moves.json")
    game = f"py-{uuid.uuid4().hex[:12]}"
    run = subprocess.Popen(
        [peg_bin(), "run", "--preset", "sim10", "--mode", "pe", "--seed", "1003", "--game", game,
         "--turn-delay-ms", "5", "--json"],
        cwd=HERE, env=run_env(tmp_path), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    try:
        tick = 0
        deadline = time.monotonic() + 60
        while tick < 10 and time.monotonic() < deadline:
            st = subprocess.run([peg_bin(), "ctl", "--game", game, "status", "--json"],
                                capture_output=True, text=True)
            if st.returncode == 0:
                tick = json.loads(st.stdout)["tick"]
            time.sleep(0.02)
        assert tick >= 10, "the game did not get going"
        rep = subprocess.run(
            [peg_bin(), "ctl", "--game", game, "replace", "evader", "--cmd", AGENT],
            capture_output=True, text=True, env=run_env(tmp_path), cwd=HERE,
        )
        assert rep.returncode == 0, rep.stderr
        stdout, stderr = run.communicate(timeout=120)
    finally:
        if run.poll() is None:
            run.kill()
    assert run.returncode == 0, stderr
    result = json.loads(stdout)
    assert result["trajectory_hash"] == recorded
    assert result["agents"]["evader"]["restarts"] == 1
    assert [e["event"] for e in result["events"]] == ["replace"]
    assert shm_of(game) == []


def test_a_python_agent_that_answers_garbage_is_refused_and_counted(tmp_path):
    (tmp_path / "bad_policy.py").write_text("def act(obs):\n    return 12\n")
    (tmp_path / "short.toml").write_text('base = "sim10"\nmode = "pe"\nmax_ticks = 30\n')
    game = f"py-{uuid.uuid4().hex[:12]}"
    out = subprocess.run(
        [peg_bin(), "run", "short.toml", "--game", game,
         "--evader-cmd", f"{sys.executable} -m peg.agent bad_policy:act", "--json"],
        cwd=tmp_path, capture_output=True, text=True, timeout=120,
    )
    assert out.returncode == 0, out.stderr
    ev = json.loads(out.stdout)["agents"]["evader"]
    assert ev["rejected_moves"] > 0 and ev["path_length"] == 0, ev
    assert shm_of(game) == []


def test_a_late_python_agent_misses_its_deadline_and_the_game_goes_on(tmp_path):
    (tmp_path / "slow_policy.py").write_text(
        "import time\n"
        "def act(obs):\n"
        "    if obs['tick'] == 3:\n"
        "        time.sleep(0.6)\n"
        "    return 8\n"
    )
    (tmp_path / "short.toml").write_text('base = "sim10"\nmode = "pe"\nmax_ticks = 30\n')
    game = f"py-{uuid.uuid4().hex[:12]}"
    out = subprocess.run(
        [peg_bin(), "run", "short.toml", "--game", game, "--deadline-ms", "200",
         "--evader-cmd", f"{sys.executable} -m peg.agent slow_policy:act", "--json"],
        cwd=tmp_path, capture_output=True, text=True, timeout=120,
    )
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)
    assert result["agents"]["evader"]["missed_deadlines"] >= 1, result["agents"]["evader"]
    assert result["outcome"] in ("timeout", "captured")
    assert shm_of(game) == []


def test_a_python_agent_on_kept_processes_plays_each_game_of_a_sweep(tmp_path):
    # Two games of the same trajectory in a row (max_ticks only bounds a
    # game that ends earlier) on one set of processes: the Python agent
    # answers the NEXT between them and replays the evader again.
    recorded = record_evader("sim10", 1002, tmp_path / "moves.json")
    (tmp_path / "s.toml").write_text(
        'preset = "sim10"\nmode = "pe"\nseeds = { from = 1002, to = 1002 }\n\n'
        '[grid]\n"max_ticks" = [5000, 6000]\n'
    )
    game = f"py-{uuid.uuid4().hex[:12]}"
    out = subprocess.run(
        [peg_bin(), "sweep", str(tmp_path / "s.toml"), "--out", str(tmp_path / "s.csv"),
         "--jobs", "1", "--layout", "processes", "--game", game, "--evader-cmd", AGENT],
        cwd=HERE, env=run_env(tmp_path) | {"RUST_LOG": "warn"}, capture_output=True, text=True,
        timeout=180,
    )
    assert out.returncode == 0, out.stderr
    assert "starting new ones" not in out.stderr, out.stderr
    import csv

    rows = list(csv.DictReader(open(tmp_path / "s.csv")))
    assert len(rows) == 2
    assert [r["trajectory_hash"] for r in rows] == [recorded, recorded]
    assert shm_of(f"{game}-0-1") == []
