#!/usr/bin/env python3
"""sim8 with the pursuer's intel schedule changed: is the evader then caught
near its destination, as the thesis's simulation 8 shows? (docs/experiments.md
section 11, "Not met: sim8's near the destination")

    python3 experiments/sim8_intel.py [N] [FROM]      # default: 100 seeds from 1001

For each `intel.pursuer_period` (how many of its own decisions pass between the
evader's octant told to the pursuer; SPEC: 10) plays `peg run` of `base = "sim8"`
with that period, in process, seeds FROM..FROM+N-1, and prints the outcomes and,
for the captures, the Euclidean distance of the evader from its destination:
median and how many within 60 cells.
"""
import json, math, os, statistics, subprocess, sys, tempfile

from peg_games import PEG

PERIODS = [10, 20, 30, 50, 70, 100, 1000]
n = int(sys.argv[1]) if len(sys.argv) > 1 else 100
start = int(sys.argv[2]) if len(sys.argv) > 2 else 1001
dest = (250, 250)  # sim8's evader destination (the thesis's figure 72)

print(f"sim8, seeds {start}-{start + n - 1}; distance of the evader from {dest} at capture")
print("| pursuer_period | captured | reached | timeout | median distance | within 60 |")
print("|---|---|---|---|---|---|")
with tempfile.TemporaryDirectory() as tmp:
    for period in PERIODS:
        path = os.path.join(tmp, f"p{period}.toml")
        with open(path, "w") as f:
            f.write(f'base = "sim8"\n[intel]\npursuer_period = {period}\n')
        outcomes, dists = {}, []
        for seed in range(start, start + n):
            r = json.loads(subprocess.run([PEG, "run", path, "--seed", str(seed), "--in-process",
                                           "--json"], check=True, capture_output=True,
                                          text=True).stdout)
            outcomes[r["outcome"]] = outcomes.get(r["outcome"], 0) + 1
            if r["capture"]:
                dists.append(math.dist(r["capture"]["evader"], dest))
        median = f"{statistics.median(dists):.0f}" if dists else "-"
        print(f"| {period} | {outcomes.get('captured', 0)} | {outcomes.get('reached', 0)} | "
              f"{outcomes.get('timeout', 0)} | {median} | {sum(d <= 60 for d in dists)} |")
