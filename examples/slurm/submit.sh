#!/usr/bin/env bash
# Submits a sharded basecal sweep and a merge job that runs when every shard
# has finished. Usage, from the repository root:
#
#   SHARDS=8 TRIALS=200 examples/slurm/submit.sh
#
# Environment: SCENE, TRIALS, VARY, SHARDS (default 8), OUT_DIR, BASECAL, EXTRA, as in sweep.sbatch.
set -euo pipefail
export SHARDS="${SHARDS:-8}"
export OUT_DIR="${OUT_DIR:-sweep-results}"
BASECAL="${BASECAL:-target/release/basecal}"

array=$(sbatch --parsable --export=ALL --array="1-${SHARDS}" examples/slurm/sweep.sbatch)
echo "submitted shards: job array $array"
merge=$(sbatch --parsable --dependency="afterok:${array}" --job-name=basecal-merge \
    --output="$OUT_DIR/merge-%j.log" --wrap \
    "$BASECAL merge $OUT_DIR/shard-*.csv --out $OUT_DIR/merged.csv --plot $OUT_DIR/merged.svg")
echo "submitted merge: job $merge (writes $OUT_DIR/merged.csv and merged.svg)"
