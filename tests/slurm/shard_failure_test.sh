#!/usr/bin/env bash
# CTest `slurm_shard_failure` (label slurm): one shard's task is cancelled while it runs; `--wait`
# must exit 1 naming the shard, its task id and log, the merge must not have run; the rerun it
# advises (sbatch --array=2 shard.sbatch, then the merge after it) must complete the batch, which
# then equals the same batch run locally (compare_stores.py).
set -euo pipefail
: "${WMRLAB_BINARY:?the wmrlab binary}" "${SLURM_CONF:?slurm.conf of tests/slurm/slurm-local.sh}"
here="$(cd "$(dirname "$0")" && pwd)"
work="$(mktemp -d /tmp/wmrlab_slurm_failure.XXXXXX)"
waiter=""
trap '[ -n "$waiter" ] && kill "$waiter" 2>/dev/null; rm -rf "$work"' EXIT
spec="$here/shard_failure.json"
shards_name="wmrlab-slurm-shard-failure-shards"

"$WMRLAB_BINARY" batch "$spec" --executor slurm --shards 4 --db "$work/store.db" --work-dir "$work/shards" --wait \
  > "$work/report.json" 2> "$work/wait.err" &
waiter=$!

# Cancel task 2 once it runs (two CPUs: tasks 0 and 1 run first, each for a few seconds).
array=""
for _ in $(seq 1 600); do
  array="$(squeue -h -r -n "$shards_name" -t running -o '%F %K' | awk '$2 == 2 { print $1 }' | head -n 1)"
  [ -n "$array" ] && break
  sleep 0.1
done
[ -n "$array" ] || { echo "task 2 never ran"; cat "$work/wait.err"; exit 1; }
sleep 0.5
scancel "${array}_2"

status=0
wait "$waiter" || status=$?
waiter=""
cat "$work/wait.err"
[ "$status" = 1 ] || { echo "--wait exited $status after a cancelled shard, not 1"; exit 1; }
grep -q "shard 2 (task ${array}_2) " "$work/wait.err"
grep -q "log: $work/shards/logs/shard-2.log" "$work/wait.err"
[ ! -f "$work/shards/merge.exit" ] || { echo "the merge ran although a shard failed"; exit 1; }
/usr/bin/python3 -c '
import json, sys
report = json.load(open(sys.argv[1]))
assert not report["merged"], report
assert [f["shard"] for f in report["failed"]] == [2], report' "$work/report.json"

# The advised rerun, as a user would paste it; the resumed shard skips what it stored whole.
rerun="$(sed -n 's/^rerun: \(.*\)   (each shard.*/\1/p' "$work/wait.err")"
[ -n "$rerun" ] || { echo "no rerun advice"; exit 1; }
merge_job="$(eval "$rerun")"
echo "rerun submitted; merge job $merge_job"
for _ in $(seq 1 1200); do
  [ -f "$work/shards/merge.exit" ] && break
  [ -z "$(squeue -h -j "$merge_job" -t pending,running,completing,configuring -o %i 2>/dev/null)" ] && sleep 0.5 && break
  sleep 0.1
done
[ "$(cat "$work/shards/merge.exit" 2>/dev/null)" = 0 ] || { echo "the rerun's merge did not succeed"; cat "$work/shards/logs/merge.log"; exit 1; }
grep -h '"shard":"2/4"' "$work/shards/logs/shard-2.log" || true

"$WMRLAB_BINARY" batch "$spec" --db "$work/local.db" --workers 2 --quiet > /dev/null || true
/usr/bin/python3 "$here/compare_stores.py" "$work/local.db" "$work/store.db" 40
