#!/usr/bin/env bash
# Runs a batch on Kubernetes: the document into the ConfigMap, the Indexed Job, then the merge.
#   deploy/kubernetes/run.sh SPEC.json [NAMESPACE]
# Edit completions / SHARDS in shards-job.yaml (and SHARDS in merge-job.yaml) first.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
spec="${1:?SPEC.json}"
namespace="${2:-default}"
kubectl -n "$namespace" apply -f "$here/volumes.yaml"
kubectl -n "$namespace" create configmap wmrlab-batch --from-file=batch.json="$spec" --dry-run=client -o yaml |
  kubectl -n "$namespace" apply -f -
kubectl -n "$namespace" delete job wmrlab-shards wmrlab-merge --ignore-not-found
kubectl -n "$namespace" apply -f "$here/shards-job.yaml"
if ! kubectl -n "$namespace" wait --for=condition=complete job/wmrlab-shards --timeout=24h; then
  echo "a shard failed: kubectl -n $namespace get pods -l app.kubernetes.io/component=shards;" \
       "its log: kubectl -n $namespace logs <pod>; re-applying shards-job.yaml resumes every shard" >&2
  exit 1
fi
kubectl -n "$namespace" apply -f "$here/merge-job.yaml"
kubectl -n "$namespace" wait --for=condition=complete job/wmrlab-merge --timeout=2h
kubectl -n "$namespace" logs job/wmrlab-merge
