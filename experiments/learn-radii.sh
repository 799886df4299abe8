#!/bin/sh
# docs/experiments.md section 10: the learning sweeps of the `radii` coding, two shards
# each (every CSV under 300 KB), then the tables. Run from the repository root after
# `cargo build --release -p peg-supervisor --bin peg`; PEG overrides the binary.
set -e
PEG=${PEG:-target/release/peg}
for p in sim5 sim6 sim10; do
  for k in 1 2; do
    "$PEG" sweep experiments/learn-radii-$p.toml --shard $k/2 --out experiments/learn-radii-$p.$k.csv --jobs 2
  done
done
"$PEG" sweep experiments/learn-sim10-mapweight.toml --out experiments/learn-sim10-mapweight.csv --jobs 2
joined=$(mktemp -d)
trap 'rm -rf "$joined"' EXIT
for p in sim5 sim6 sim10; do
  "$PEG" sweep experiments/nolearn-$p.toml --out experiments/nolearn-$p.csv --jobs 2
  cat experiments/learn-radii-$p.1.csv > "$joined/$p.csv"
  tail -n +2 experiments/learn-radii-$p.2.csv >> "$joined/$p.csv"
  python3 experiments/learn_report.py "$joined/$p.csv" experiments/nolearn-$p.csv
done
