#!/usr/bin/env bash
# CTest `slurm_sweep` (label slurm): the 200-member sweep tests/slurm/sweep200.json run locally
# and as 4 shards through `wmrlab batch --executor slurm --wait` on the one-node Slurm that
# slurm-local.sh started (fixture slurm_cluster); the merged store must hold the same batch bit
# for bit (compare_stores.py). Prints both wall times.
set -euo pipefail
: "${WMRLAB_BINARY:?the wmrlab binary}" "${SLURM_CONF:?slurm.conf of tests/slurm/slurm-local.sh}"
here="$(cd "$(dirname "$0")" && pwd)"
work="$(mktemp -d /tmp/wmrlab_slurm_sweep.XXXXXX)"
trap 'rm -rf "$work"' EXIT

ms() { echo $(( $(date +%s%N) / 1000000 )); }
elapsed() { local t=$(( $(ms) - $1 )); printf '%d.%03d' $((t / 1000)) $((t % 1000)); }
begin="$(ms)"
"$WMRLAB_BINARY" batch "$here/sweep200.json" --db "$work/local.db" --workers 2 --quiet > /dev/null
local_seconds="$(elapsed "$begin")"

begin="$(ms)"
"$WMRLAB_BINARY" batch "$here/sweep200.json" --executor slurm --shards 4 --db "$work/slurm/store.db" --wait \
  > "$work/report.json"
slurm_seconds="$(elapsed "$begin")"
cat "$work/report.json"
/usr/bin/python3 -c 'import json, sys; r = json.load(open(sys.argv[1])); assert r["merged"] and not r["failed"], r' \
  "$work/report.json"

/usr/bin/python3 "$here/compare_stores.py" "$work/local.db" "$work/slurm/store.db" 200
echo "200-member sweep: local (2 workers) ${local_seconds} s, 4 Slurm shards + merge ${slurm_seconds} s; load: $(uptime)"
