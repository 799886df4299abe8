#!/usr/bin/env python3
"""Where are evaders caught? (thesis §6.4, simulation 8: "near the evader's target")

    python3 experiments/capture_where.py PRESET [N] [FROM] [--first]   # default: sim8 100 1001

Plays `peg run --preset PRESET --mode pe --seed S --in-process --json` for seeds
FROM..FROM+N-1 (with --first, a scenario laid over the preset with the first
specification's decision keys) and prints the outcomes, and for the captures the
Euclidean distance of the evader from its destination: median, quartiles, and how
many were caught within 30 and 60 cells of it.
"""
import json, math, os, statistics, subprocess, sys, tempfile

from peg_games import PEG, command_line, scenario_args

preset, n, start, first_spec = command_line("sim8", 100, 1001)

with tempfile.TemporaryDirectory() as tmp:
    scenario = scenario_args(preset, first_spec, tmp)
    printed = subprocess.run([PEG, "run", *scenario, "--print-scenario"], check=True,
                             capture_output=True, text=True).stdout
    dest = None
    section = None
    for line in printed.splitlines():
        if line.startswith("["):
            section = line.strip("[] ")
        elif section == "agents.evader" and line.startswith("destination"):
            dest = json.loads(line.split("=", 1)[1])
    outcomes, dists = {}, []
    for seed in range(start, start + n):
        r = json.loads(subprocess.run([PEG, "run", *scenario, "--mode", "pe", "--seed", str(seed),
                                       "--in-process", "--json"], check=True,
                                      capture_output=True, text=True).stdout)
        outcomes[r["outcome"]] = outcomes.get(r["outcome"], 0) + 1
        if r["capture"]:
            dists.append(math.dist(r["capture"]["evader"], dest))
print(f"{preset}{' (first spec)' if first_spec else ''}, seeds {start}-{start + n - 1}: {outcomes}")
if dists:
    q = statistics.quantiles(dists, n=4) if len(dists) > 1 else [dists[0]] * 3
    print(f"capture distance from the destination {dest}: median {statistics.median(dists):.1f}, "
          f"quartiles {q[0]:.1f}-{q[2]:.1f}, within 30: {sum(d <= 30 for d in dists)}, "
          f"within 60: {sum(d <= 60 for d in dists)} of {len(dists)}")
