#!/usr/bin/env bash
# Submits a sharded basecal sweep as a Slurm job array (examples/slurm/sweep.sbatch,
# one task per shard) and a merge job (examples/slurm/merge.sh) that runs
# when every task has ended, succeeded or not. From any directory, after
# `cargo build --release`:
#
#   SHARDS=8 TRIALS=200 path/to/examples/slurm/submit.sh [more sbatch options]
#
# Settings (environment; relative paths are relative to the current folder):
#   SCENE, TRIALS, VARY, EXTRA   the sweep, as in sweep.sbatch (SCENE default: the repository's scenes/ur5e-scara-6m.toml)
#   SHARDS (8)                   the number of shards, the array's size
#   OUT_DIR (sweep-results)      the shards, the merged files and every log (shard-K.job-J.log, merge.job-J.log)
#   BASECAL                      the binary (default: the repository's target/release/basecal)
#   TIME (02:00:00), MEM (256M)  each task's --time and --mem (a fast or physics shard peaks at about 15 MB
#                                plus about 1.5 kB per row it holds: 256M holds over 100 000 rows)
#   MERGE_TIME (00:30:00), MERGE_MEM (1G)   the merge job's (it holds every row: about 1.5 kB each)
#   ARRAY (1-SHARDS)             the shards to submit, e.g. ARRAY=2,5 to resubmit failed ones (same settings)
#   SBATCH_ARGS                  more sbatch options for both jobs, word-split (e.g. "--partition=short --account=lab");
#                                arguments given to this script are passed to both jobs too
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
absolute() {
    case "$1" in
    /*) printf '%s\n' "$1" ;;
    *) printf '%s/%s\n' "$PWD" "$1" ;;
    esac
}

export SHARDS="${SHARDS:-8}"
case "$SHARDS" in
'' | *[!0-9]* | 0*)
    echo "error: SHARDS=$SHARDS is not a shard count (a whole number from 1)" >&2
    exit 2
    ;;
esac
OUT_DIR="$(absolute "${OUT_DIR:-sweep-results}")"
SCENE="$(absolute "${SCENE:-$root/scenes/ur5e-scara-6m.toml}")"
BASECAL="$(absolute "${BASECAL:-$root/target/release/basecal}")"
export OUT_DIR SCENE BASECAL
export BASECAL_ROOT="$root"
TIME="${TIME:-02:00:00}"
MEM="${MEM:-256M}"
MERGE_TIME="${MERGE_TIME:-00:30:00}"
MERGE_MEM="${MERGE_MEM:-1G}"
ARRAY="${ARRAY:-1-$SHARDS}"
if [ ! -x "$BASECAL" ]; then
    echo "error: $BASECAL is not an executable file: build it (cargo build --release) or set BASECAL" >&2
    exit 2
fi
if [ ! -f "$SCENE" ]; then
    echo "error: $SCENE: no such scene file (set SCENE)" >&2
    exit 2
fi
mkdir -p "$OUT_DIR"
read -r -a sbatch_args <<<"${SBATCH_ARGS:-}"

array=$(sbatch --parsable --export=ALL --array="$ARRAY" --time="$TIME" --mem="$MEM" \
    --output="$OUT_DIR/shard-%a.job-%A.log" \
    ${sbatch_args[@]+"${sbatch_args[@]}"} "$@" "$here/sweep.sbatch")
array="${array%%;*}" # --parsable prints JOBID or JOBID;CLUSTER
echo "submitted shards $ARRAY of $SHARDS: job array $array (logs $OUT_DIR/shard-K.job-$array.log)"
merge=$(sbatch --parsable --export=ALL --dependency="afterany:$array" --job-name=basecal-merge \
    --time="$MERGE_TIME" --mem="$MERGE_MEM" --output="$OUT_DIR/merge.job-%j.log" \
    ${sbatch_args[@]+"${sbatch_args[@]}"} "$@" "$here/merge.sh")
merge="${merge%%;*}"
echo "submitted merge: job $merge, when every task has ended (writes $OUT_DIR/merged.csv and merged.svg, or names the shards to resubmit in $OUT_DIR/merge.job-$merge.log)"
