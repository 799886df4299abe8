#!/usr/bin/env python3
"""Does the pursuer close in on the evader and follow its path? (thesis §6.4.2 result 2, sim10)

Plays `peg run --preset PRESET --mode pe --seed S --in-process --out DIR` for seeds
FROM..FROM+N-1 (FROM: 1 unless given) into a temporary folder (replays are not kept)
and reads each replay.jsonl:
Chebyshev distance pursuer-evader at tick 0, its minimum, at the end; whether the
pursuer ever had the evader in its 15 x 15 metazone (distance <= 7); and the share
of the pursuer's moves after that first sighting that land within 2 cells of a
cell the evader had already visited ("tracing").
    python3 experiments/trace.py [PRESET] [N] [FROM] [--first]   # default: sim10-v1 30 1
With --first the agents are the first specification's (a scenario laid over the
preset with decision.route "straight", avoid "none", separation "share");
without it, today's default agent.
"""
import json, os, subprocess, sys, tempfile

from peg_games import PEG, command_line, scenario_args

preset, n, start, first_spec = command_line("sim10-v1", 30, 1)

cheb = lambda a, b: max(abs(a[0] - b[0]), abs(a[1] - b[1]))
rows = []
with tempfile.TemporaryDirectory() as tmp:
    scenario = scenario_args(preset, first_spec, tmp)
    for seed in range(start, start + n):
        out = os.path.join(tmp, str(seed))
        subprocess.run([PEG, "run", *scenario, "--mode", "pe", "--seed", str(seed),
                        "--in-process", "--out", out], check=True, capture_output=True)
        lines = [json.loads(l) for l in open(os.path.join(out, "replay.jsonl"))]
        head = lines[0]
        e, p = head["starts"]["evader"], head["starts"]["pursuer"]
        d0 = cheb(e, p)
        dists, trail, sighted, near, after = [], {tuple(e)}, None, 0, 0
        for l in lines[1:]:
            if l.get("type") != "tick":
                continue
            e, p = l["positions"]["evader"], l["positions"]["pursuer"]
            d = cheb(e, p)
            dists.append(d)
            if sighted is None and d <= 7:
                sighted = l["tick"]
            if sighted is not None:
                after += 1
                near += any(cheb(p, c) <= 2 for c in trail)
            trail.add(tuple(e))
        outcome = json.load(open(os.path.join(out, "result.json")))["outcome"]
        rows.append((seed, outcome, d0, min(dists), dists[-1], sighted, near / after if after else None))

agent = "first specification" if first_spec else "today's default agent"
print(f"**{preset}, pe, seeds {start}..{start + n - 1}, {agent}: pursuer-evader distance (Chebyshev)**\n")
print("| seeds | outcome | start (mean) | min (mean) | end (mean) | sighted (d <= 7) | pursuer moves on the evader's trail after sighting |")
print("|---|---|---|---|---|---|---|")
for oc in sorted({r[1] for r in rows}):
    g = [r for r in rows if r[1] == oc]
    m = lambda i: sum(r[i] for r in g) / len(g)
    tr = [r[6] for r in g if r[6] is not None]
    print(f"| {len(g)} | {oc} | {m(2):.0f} | {m(3):.1f} | {m(4):.1f} | {sum(r[5] is not None for r in g)}/{len(g)} | "
          + (f"{sum(tr) / len(tr):.2f}" if tr else "-") + " |")
