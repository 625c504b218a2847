#!/usr/bin/python3
"""Rewrites the solve-time sentence of every MPC preset's description from `bench_mpc --presets`.

Usage: /usr/bin/python3 bench/preset_timings.py [--bench build/bench_mpc] [--json FILE] [--check]

Runs the bench (or reads its output saved in FILE), takes its last line (one JSON object: per
preset the solver, the controller's solve_us median and p99, median of 3 runs; the machine and
the load before and after) and replaces, in presets/<name>.json, the one sentence

    Solve time by `bench_mpc --presets` (solver S, ...): median X µs, p99 Y µs [machine; load L].

so that the figures a preset quotes always come from one measurement with its machine and load.
Only that sentence changes (the file is edited as text, so the rest keeps its formatting). A
preset without the sentence is reported and left alone; --check only reports what would change.
"""

import argparse
import datetime
import json
import pathlib
import re
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
SENTENCE = re.compile(r"Solve time by `bench_mpc --presets` \([^)]*\): median [0-9.]+ µs, p99 [0-9.]+ µs \[[^\]]*\]\.")


def figures_text(name, figures, summary):
    load = summary.get("load_before", "?").split(" ")[0]
    date = datetime.date.today().isoformat()
    return (f"Solve time by `bench_mpc --presets` (solver {figures['solver']}, the controller's solve_us per tick, "
            f"median of 3 runs): median {figures['median_us']:.1f} µs, p99 {figures['p99_us']:.1f} µs "
            f"[{summary.get('machine', 'unknown machine')}; load {load}, {date}].")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bench", default=str(ROOT / "build" / "bench_mpc"))
    parser.add_argument("--json", help="a saved `bench_mpc --presets` output instead of running it")
    parser.add_argument("--check", action="store_true", help="report only, write nothing")
    args = parser.parse_args()
    if args.json:
        output = pathlib.Path(args.json).read_text()
    else:
        output = subprocess.run([args.bench, "--presets"], check=True, capture_output=True, text=True).stdout
    summary = json.loads(output.strip().splitlines()[-1])
    missing = []
    for name, figures in summary["presets"].items():
        path = ROOT / "presets" / f"{name}.json"
        text = path.read_text()
        sentence = figures_text(name, figures, summary)
        found = SENTENCE.findall(text)
        if len(found) != 1:
            missing.append(f"{name}: {len(found)} timing sentences (needs exactly one)")
            continue
        print(f"{name}: {sentence}")
        if not args.check:
            # The sentence holds no character JSON escapes, so it goes into the string as is.
            path.write_text(SENTENCE.sub(lambda _: sentence, text))
    for problem in missing:
        print(problem, file=sys.stderr)
    return 1 if missing else 0


if __name__ == "__main__":
    sys.exit(main())
