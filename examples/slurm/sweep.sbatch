#!/usr/bin/env bash
# A basecal sweep as a Slurm job array: one array task per shard. Let
# examples/slurm/submit.sh submit it (from any directory: it sets the time,
# memory, log folder and sbatch options, and adds the merge job), or by hand
# from the repository root (after `cargo build --release`):
#
#   sbatch --export=ALL,SHARDS=8 --array=1-8 examples/slurm/sweep.sbatch
#
# The array index is the shard, 1 to SHARDS (a 0-based --array=0-7 is
# refused). Trial k always gets the seed derived from the scene's seed and k,
# so the merged file equals a single `basecal sweep` run with the same flags
# (wall_s aside), whatever the shard count.
#
# Each task writes its rows as its trials finish to OUT_DIR/shard-K.csv.partial
# and renames it to OUT_DIR/shard-K.csv at the end. It runs `basecal sweep
# --resume`: a task run again (resubmitted after a failure, a time limit or a
# preemption, or requeued) keeps the rows its partial file holds and runs the
# others; a task whose shard-K.csv is complete does nothing.
#
# Settings (environment): SCENE, TRIALS, VARY (empty: no --vary), SHARDS,
# OUT_DIR, BASECAL, EXTRA (more sweep flags, word-split, e.g. "--fast").
# Relative paths are relative to the folder the job runs in (sbatch's
# submit folder); submit.sh passes absolute ones.
#SBATCH --job-name=basecal-sweep
#SBATCH --cpus-per-task=2
#SBATCH --mem=256M
#SBATCH --time=02:00:00
#SBATCH --output=sweep-%A_%a.log
set -euo pipefail

ROOT="${BASECAL_ROOT:-${SLURM_SUBMIT_DIR:-$PWD}}"
SCENE="${SCENE:-$ROOT/scenes/ur5e-scara-6m.toml}"
TRIALS="${TRIALS:-200}"
VARY="${VARY-stand.cup.friction=0.05,0.15,0.3}"
SHARDS="${SHARDS:?set SHARDS to the array size (e.g. --export=ALL,SHARDS=8)}"
OUT_DIR="${OUT_DIR:-sweep-results}"
BASECAL="${BASECAL:-$ROOT/target/release/basecal}"
EXTRA="${EXTRA:-}" # more sweep flags, e.g. "--fast --set teaching_error_m=0.002"

task="${SLURM_ARRAY_TASK_ID:-}"
case "$SHARDS" in
'' | *[!0-9]* | 0*)
    echo "error: SHARDS=$SHARDS is not a shard count (a whole number from 1)" >&2
    exit 2
    ;;
esac
case "$task" in
'' | *[!0-9]*) task_ok=0 ;;
*) task_ok=$(((10#$task >= 1) && (10#$task <= SHARDS))) ;;
esac
if [ "$task_ok" != 1 ]; then
    echo "error: SLURM_ARRAY_TASK_ID=${task:-(unset)} is not a shard from 1 to SHARDS=$SHARDS: the array index is the 1-based shard; submit with --array=1-$SHARDS (or a list of those, e.g. --array=2,5)" >&2
    exit 2
fi
task=$((10#$task))

vary_args=()
if [ -n "$VARY" ]; then
    vary_args=(--vary "$VARY")
fi
mkdir -p "$OUT_DIR"
echo "basecal sweep: shard $task of $SHARDS, $TRIALS trials per case, on $(hostname) at $(date -u +%FT%TZ); rows go to $OUT_DIR/shard-$task.csv.partial as they finish"
# $EXTRA is split into words on purpose.
# shellcheck disable=SC2086
"$BASECAL" sweep "$SCENE" \
    --trials "$TRIALS" \
    ${vary_args[@]+"${vary_args[@]}"} \
    --jobs "${SLURM_CPUS_PER_TASK:-1}" \
    --shard "$task/$SHARDS" \
    --out "$OUT_DIR/shard-$task.csv" \
    --resume \
    $EXTRA
