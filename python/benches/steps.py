"""Env steps per second of peg's ParallelEnv against PettingZoo's pursuit,
in one run, and the cost of the Python boundary (docs/python.md, "Speed").

    python3 python/benches/steps.py [--steps N] [--rounds R] [--json]

Random actions are drawn before timing; 500 warm-up steps; resets happen
inside the timed loop; one step is one `env.step` for all agents. The two
envs alternate round by round (this machine's speed drifts between time
windows), and each figure is the median of the rounds. PettingZoo's
`pursuit_v4` is deprecated in the PettingZoo this package tests with
(1.28); `pursuit_v6` is the same environment (needs scipy and pygame).
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np

import peg


def actions_for(env, steps: int, seed: int):
    rng = np.random.default_rng(seed)
    return {a: rng.integers(0, env.action_space(a).n, size=steps) for a in env.possible_agents}


def run(env, steps: int, seed: int, native: list | None = None) -> float:
    """Steps per second over `steps` random steps (resets included)."""
    acts = actions_for(env, steps + 500, seed)
    env.reset(seed=seed)
    for i in range(500):
        if not env.agents:
            env.reset()
        env.step({a: int(acts[a][i]) for a in env.agents})
    started = time.perf_counter()
    native_ns = 0
    for i in range(500, 500 + steps):
        if not env.agents:
            env.reset()
        if native is not None:
            t0 = time.perf_counter_ns()
            env.step({a: int(acts[a][i]) for a in env.agents})
            native.append((time.perf_counter_ns() - t0, env.last_native_ns))
        else:
            env.step({a: int(acts[a][i]) for a in env.agents})
    return steps / (time.perf_counter() - started)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=5000)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    args = ap.parse_args()
    try:
        from pettingzoo.sisl import pursuit_v6
    except ImportError as e:  # scipy or pygame missing
        pursuit_v6 = None
        print(f"pursuit_v6 not measured: {e}")
    figures = {"peg": [], "peg_vs_fuzzy": [], "pursuit_v6": []}
    boundary = []
    for r in range(args.rounds):
        env = peg.parallel_env(preset="default")
        figures["peg"].append(run(env, args.steps, 1 + r))
        env = peg.parallel_env(preset="default", opponents={"pursuer": "fuzzy"})
        figures["peg_vs_fuzzy"].append(run(env, args.steps, 1 + r, native=boundary))
        if pursuit_v6 is not None:
            figures["pursuit_v6"].append(run(pursuit_v6.parallel_env(), args.steps, 1 + r))
    med = {k: statistics.median(v) for k, v in figures.items() if v}
    total = np.array([b[0] for b in boundary], dtype=np.float64) / 1000
    native = np.array([b[1] for b in boundary], dtype=np.float64) / 1000
    out = {
        "steps_per_s": med,
        "peg_over_pursuit_v6": med["peg"] / med["pursuit_v6"] if "pursuit_v6" in med else None,
        "vs_fuzzy_step_us_p50": float(np.median(total)),
        "vs_fuzzy_native_us_p50": float(np.median(native)),
        "python_boundary_us_p50": float(np.median(total - native)),
    }
    if args.json:
        print(json.dumps(out))
        return
    print(f"{args.rounds} rounds of {args.steps} random steps, median steps/s:")
    for k, v in med.items():
        print(f"  {k:<14} {v:10.0f}")
    if out["peg_over_pursuit_v6"]:
        print(f"  peg / pursuit_v6: {out['peg_over_pursuit_v6']:.1f}x")
    print(
        "against peg's fuzzy pursuer, per step (p50): "
        f"{out['vs_fuzzy_step_us_p50']:.1f} us in all, {out['vs_fuzzy_native_us_p50']:.1f} us in Rust "
        f"(referee and the pursuer's decision), {out['python_boundary_us_p50']:.1f} us the Python side"
    )


if __name__ == "__main__":
    main()
