#!/usr/bin/env bash
# Merges the shards of examples/slurm/sweep.sbatch into OUT_DIR/merged.csv and
# merged.svg. submit.sh runs it as a job after every array task has ended,
# whether it succeeded or not (--dependency=afterany), so it never waits for
# a task that failed; run it by hand after a recovery:
#
#   SHARDS=8 OUT_DIR=sweep-results examples/slurm/merge.sh
#
# It merges OUT_DIR/shard-1.csv to shard-SHARDS.csv only (a leftover
# shard-K.csv of an earlier run with another SHARDS is not picked up). When a
# shard is missing or unfinished it names each one ("shard K of N"), says how
# to resubmit them, and exits 1 without merging.
set -euo pipefail

SHARDS="${SHARDS:?set SHARDS to the number of shards of the sweep}"
OUT_DIR="${OUT_DIR:-sweep-results}"
ROOT="${BASECAL_ROOT:-${SLURM_SUBMIT_DIR:-$PWD}}"
BASECAL="${BASECAL:-$ROOT/target/release/basecal}"

case "$SHARDS" in
'' | *[!0-9]* | 0*)
    echo "error: SHARDS=$SHARDS is not a shard count (a whole number from 1)" >&2
    exit 2
    ;;
esac
files=()
missing=()
for k in $(seq 1 "$SHARDS"); do
    file="$OUT_DIR/shard-$k.csv"
    if [ -f "$file" ]; then
        files+=("$file")
    elif [ -f "$file.partial" ]; then
        missing+=("$k")
        rows=$(($(wc -l <"$file.partial") - 1))
        echo "shard $k of $SHARDS: unfinished, $rows rows in $file.partial (the task stopped: time limit, preemption, cancellation or a failure; its log says which)" >&2
    else
        missing+=("$k")
        echo "shard $k of $SHARDS: no results file (the task did not run, or failed before its first trial; see its log)" >&2
    fi
done
if [ "${#missing[@]}" -gt 0 ]; then
    list=$(
        IFS=,
        echo "${missing[*]}"
    )
    echo "error: ${#missing[@]} of $SHARDS shards missing or unfinished ($list): resubmit them with the same settings, ARRAY=$list examples/slurm/submit.sh (an unfinished shard continues from its partial file; raise TIME for one that ran out of time), and the new merge job merges them" >&2
    exit 1
fi
"$BASECAL" merge "${files[@]}" --out "$OUT_DIR/merged.csv" --plot "$OUT_DIR/merged.svg"
