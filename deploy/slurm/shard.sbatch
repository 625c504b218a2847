#!/bin/bash
# One shard of a wmrlab batch per array task: the members whose index = k (mod N) into their own
# SQLite store, merged afterwards by merge.sbatch (docs/scale-out.md). The same thing
# `wmrlab batch SPEC --executor slurm` writes for you; this copy is for adapting by hand
# (modules, accounts, scratch). Submit with submit.sh, or:
#   sbatch --array=0-63 --export=ALL,SPEC=$PWD/sweep.json,OUT=$PWD/shards,SHARDS=64 shard.sbatch
#SBATCH --job-name=wmrlab-shards
#SBATCH --cpus-per-task=32
#SBATCH --time=01:00:00
#SBATCH --output=shards/logs/shard-%a.log
# Site-specific lines go here, e.g.:
##SBATCH --partition=compute
##SBATCH --account=my-project
set -uo pipefail
: "${SPEC:?the batch document (absolute path on a shared file system)}"
: "${OUT:?the shared directory for shard files}"
: "${SHARDS:?the number of shards (the array size)}"
WMRLAB="${WMRLAB:-wmrlab}"   # or: module load wmrlab
shard="$SLURM_ARRAY_TASK_ID"
mkdir -p "$OUT/logs"

# SQLite's WAL wants a local file system: the shard runs on node-local scratch and its store file
# is copied to $OUT when it ends. A rerun of the task starts from the copy already in $OUT, so a
# shard cut short by its time limit resumes instead of starting over.
scratch="${TMPDIR:-/tmp}/wmrlab-shard-$SLURM_JOB_ID-$shard"
mkdir -p "$scratch"
trap 'rm -rf "$scratch"' EXIT
[ -f "$OUT/shard-$shard.db" ] && cp "$OUT/shard-$shard.db" "$scratch/shard.db"
[ -f "$OUT/shard-$shard.db-wal" ] && cp "$OUT/shard-$shard.db-wal" "$scratch/shard.db-wal"

# scancel and the time limit send SIGTERM to every process of the task: wmrlab stops its members
# (they rerun on resume) and exits 1; this script waits for it and still copies the file back.
trap 'echo "shard $shard: SIGTERM (time limit or scancel): keeping what is stored"' TERM
rm -f "$OUT/shard-$shard.exit"
"$WMRLAB" batch "$SPEC" --shard "$shard/$SHARDS" --db "$scratch/shard.db" \
  --workers "${SLURM_CPUS_PER_TASK:-1}" --quiet
status=$?
# wmrlab folds its WAL into the file when it closes the store; were it killed, the WAL holds the
# last commits and goes along.
cp "$scratch/shard.db" "$OUT/shard-$shard.db.part" && mv "$OUT/shard-$shard.db.part" "$OUT/shard-$shard.db"
if [ -f "$scratch/shard.db-wal" ]; then cp "$scratch/shard.db-wal" "$OUT/shard-$shard.db-wal"; else rm -f "$OUT/shard-$shard.db-wal"; fi
echo "$status" > "$OUT/shard-$shard.exit"
exit "$status"
