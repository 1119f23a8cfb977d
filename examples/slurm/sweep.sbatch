#!/usr/bin/env bash
# A basecal physics sweep as a Slurm job array: one array task per shard,
# then one dependent job that merges the shards. Submit from the repository
# root (after `cargo build --release`):
#
#   sbatch --export=ALL,SHARDS=8 --array=1-8 examples/slurm/sweep.sbatch
#
# or let examples/slurm/submit.sh do both submissions. Trial k always gets the
# seed derived from the scene's seed and k, so the merged file is identical to
# a single `basecal sweep` run with the same flags, whatever the shard count.
#SBATCH --job-name=basecal-sweep
#SBATCH --cpus-per-task=2
#SBATCH --mem=1G
#SBATCH --time=02:00:00
#SBATCH --output=sweep-%A_%a.log
set -euo pipefail

SCENE="${SCENE:-scenes/ur5e-scara-6m.toml}"
TRIALS="${TRIALS:-200}"
VARY="${VARY:-stand.cup.friction=0.05,0.15,0.3}"
SHARDS="${SHARDS:?set SHARDS to the array size (e.g. --export=ALL,SHARDS=8)}"
OUT_DIR="${OUT_DIR:-sweep-results}"
BASECAL="${BASECAL:-target/release/basecal}"
EXTRA="${EXTRA:-}" # more sweep flags, e.g. "--fast --set teaching_error_m=0.002"

mkdir -p "$OUT_DIR"
"$BASECAL" sweep "$SCENE" \
    --trials "$TRIALS" \
    --vary "$VARY" \
    --jobs "${SLURM_CPUS_PER_TASK:-1}" \
    --shard "${SLURM_ARRAY_TASK_ID}/${SHARDS}" \
    --out "$OUT_DIR/shard-${SLURM_ARRAY_TASK_ID}.csv" \
    $EXTRA
