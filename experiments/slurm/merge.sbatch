#!/usr/bin/env bash
# The merge step of a sweep on Slurm: runs once every task of the array has
# ended well (`--dependency=afterok`, set by `experiments/slurm/submit`).
# Joins PEG_PARTS/part-*.csv into PEG_OUT/merged.csv in the sweep's order
# (`peg sweep --merge`: it refuses a game with two different trajectories,
# and exits 1 if a game is missing) and writes its summary to
# PEG_OUT/summary.json and the chart beside merged.csv.
#SBATCH --job-name=peg-merge
#SBATCH --output=slurm-%j.out
set -euo pipefail
: "${PEG:?}" "${PEG_SWEEP:?}" "${PEG_PARTS:?}" "${PEG_OUT:?}"
shopt -s nullglob
parts=("$PEG_PARTS"/part-*.csv)
if [ "${#parts[@]}" -eq 0 ]; then
    echo "merge: no part-*.csv in $PEG_PARTS" >&2
    exit 1
fi
"$PEG" sweep "$PEG_SWEEP" --out "$PEG_OUT/merged.csv" --merge "${parts[@]}" \
    --summary --json > "$PEG_OUT/summary.json.tmp"
mv "$PEG_OUT/summary.json.tmp" "$PEG_OUT/summary.json"
