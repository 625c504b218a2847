#!/usr/bin/env bash
# Submits shard.sbatch as an array of SHARDS tasks and merge.sbatch after it.
#   deploy/slurm/submit.sh SPEC.json SHARDS STORE.db [OUT_DIR]
# CPUS=N overrides shard.sbatch's --cpus-per-task (each shard runs that many simulations at once);
# further sbatch options go in SBATCH_ARGS (e.g. SBATCH_ARGS="--partition=short --time=00:20:00").
# Prints the two job ids. A failed task kills the merge (--kill-on-invalid-dep); rerun it with
#   sbatch --array=K --export=ALL,SPEC=...,OUT=...,SHARDS=... shard.sbatch
# and submit the merge again with --dependency=afterok:<that job>.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
spec="$(realpath "${1:?SPEC.json}")"
shards="${2:?SHARDS}"
store="$(realpath -m "${3:?STORE.db}")"
out="$(realpath -m "${4:-$PWD/shards}")"
mkdir -p "$out/logs"
export SPEC="$spec" OUT="$out" SHARDS="$shards" STORE="$store"
read -r -a extra <<< "${SBATCH_ARGS:-}"
[ -n "${CPUS:-}" ] && extra+=("--cpus-per-task=$CPUS")
array="$(sbatch --parsable --array="0-$((shards - 1))" --output="$out/logs/shard-%a.log" --export=ALL ${extra[@]+"${extra[@]}"} \
  "$here/shard.sbatch")"
merge="$(sbatch --parsable --dependency="afterok:${array%%;*}" --kill-on-invalid-dep=yes \
  --output="$out/logs/merge.log" --export=ALL "$here/merge.sbatch")"
echo "shards: array job ${array%%;*} (tasks 0-$((shards - 1))), merge: job ${merge%%;*}"
echo "follow: squeue -j ${array%%;*},${merge%%;*}; logs in $out/logs/"
