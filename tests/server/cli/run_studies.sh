#!/usr/bin/env bash
# Runs every study of studies/ (docs/studies.md) with `wmrlab study`, one after the other, and
# fails when a verdict differs from its expected one or a study does not run.
#   run_studies.sh --reduced   CI's version (CTest studies_reduced, label studies): each study's
#                              "reduced" keys, a scratch store, reports in a scratch directory
#   run_studies.sh --full      the full studies (ninja -C build studies_full): the store
#                              data/studies.db and the reports in reports/<name>/
# Environment: WMRLAB_BINARY (default build/wmrlab), WMRLAB_STUDY_WORKERS (default 2),
# WMRLAB_STUDIES_DIR (default studies/). Prints each study's verdict line and wall time.
set -u
mode="${1:---reduced}"
binary="${WMRLAB_BINARY:-build/wmrlab}"
workers="${WMRLAB_STUDY_WORKERS:-2}"
studies_dir="${WMRLAB_STUDIES_DIR:-studies}"
case "$mode" in
  --reduced) scratch="$(mktemp -d)"; trap 'rm -rf "$scratch"' EXIT; db="$scratch/studies.db"; out_root="$scratch/reports"; flag=--reduced ;;
  --full) db="data/studies.db"; out_root="reports"; flag="" ;;
  *) echo "usage: $0 [--reduced | --full]" >&2; exit 2 ;;
esac
names=$("$binary" study --list --studies-dir "$studies_dir" | cut -f1) || { echo "wmrlab study --list failed" >&2; exit 1; }
[ -n "$names" ] || { echo "no studies in $studies_dir" >&2; exit 1; }
failed=()
total_start=$(date +%s%N)
for name in $names; do
  start=$(date +%s%N)
  "$binary" study "$name" $flag --studies-dir "$studies_dir" --db "$db" --workers "$workers" --out "$out_root/$name" --quiet
  code=$?
  ms=$(( ($(date +%s%N) - start) / 1000000 ))
  printf '  %s: exit %d, %d.%03d s\n' "$name" "$code" $((ms / 1000)) $((ms % 1000))
  [ "$code" -eq 0 ] || failed+=("$name (exit $code)")
done
total_ms=$(( ($(date +%s%N) - total_start) / 1000000 ))
printf 'studies %s: %d run, %d.%03d s in all\n' "$mode" "$(echo "$names" | wc -w)" $((total_ms / 1000)) $((total_ms % 1000))
if [ ${#failed[@]} -gt 0 ]; then
  printf 'verdicts that differ from the expected ones (exit 3) or studies that did not run:\n' >&2
  printf '  %s\n' "${failed[@]}" >&2
  exit 1
fi
