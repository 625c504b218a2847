#!/bin/bash
# Merges the shard files of shard.sbatch into one store, after every shard ended well (submit
# with --dependency=afterok:<array job> --kill-on-invalid-dep=yes, as submit.sh does). Merging
# again (after a rerun shard) changes nothing that is merged already.
#SBATCH --job-name=wmrlab-merge
#SBATCH --cpus-per-task=1
#SBATCH --time=01:00:00
#SBATCH --output=shards/logs/merge.log
set -uo pipefail
: "${OUT:?the shared directory of the shard files}"
: "${SHARDS:?the number of shards}"
: "${STORE:?the store to merge into, e.g. \$HOME/wmrlab-data/wmrlab.db}"
WMRLAB="${WMRLAB:-wmrlab}"
files=()
for ((k = 0; k < SHARDS; k++)); do files+=("$OUT/shard-$k.db"); done
"$WMRLAB" merge --into "$STORE" "${files[@]}" > "$OUT/merge.json"
status=$?
echo "$status" > "$OUT/merge.exit"
exit "$status"
