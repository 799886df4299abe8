#!/usr/bin/env bash
# One task of a sweep's Slurm job array: plays shard $SLURM_ARRAY_TASK_ID of
# $SLURM_ARRAY_TASK_COUNT into PARTS/part-ID.csv (docs/scale-out.md, "Slurm").
# Submitted by `experiments/slurm/submit`, which sets --array and these:
#   PEG          the peg binary (every host must run the same build)
#   PEG_SWEEP    the sweep file (the same absolute path on every host)
#   PEG_PARTS    the folder of the shards' CSVs
#   PEG_CANARY   optional: the trajectory hash `peg run --preset sim5
#                --in-process --seed 1 --json` gives on the submitting host;
#                a task whose host gives another refuses to play (exit 3)
# A requeued or resubmitted task resumes its shard from its own CSV.
#SBATCH --job-name=peg-sweep
#SBATCH --output=slurm-%A_%a.out
set -euo pipefail
: "${PEG:?}" "${PEG_SWEEP:?}" "${PEG_PARTS:?}"
task=${SLURM_ARRAY_TASK_ID:?not a job array task}
count=${SLURM_ARRAY_TASK_COUNT:?not a job array task}
echo "peg sweep shard $task/$count on $(hostname): $(sha256sum "$(command -v "$PEG")")"
if [ -n "${PEG_CANARY:-}" ]; then
    hash=$("$PEG" run --preset sim5 --in-process --seed 1 --json |
        sed -n 's/.*"trajectory_hash": *"\([0-9a-f]*\)".*/\1/p')
    if [ "$hash" != "$PEG_CANARY" ]; then
        echo "canary: this host plays sim5 seed 1 as $hash, the submitting host as $PEG_CANARY: refusing to play" >&2
        exit 3
    fi
fi
exec "$PEG" sweep "$PEG_SWEEP" --shard "$task/$count" \
    --out "$PEG_PARTS/part-$task.csv" --jobs "${SLURM_CPUS_PER_TASK:-1}"
