"""The cost of an external controller written in Python (issue 15), on loopback:

- the round trip per control tick for each transport: the interval between two step messages
  as the Python law sees them, less the law's own step() time (so: the server's tick, the
  encoding, the transport both ways and the client's decoding; the built-in's whole tick costs
  about 1 µs here, see the RTF below), median and p99 over every tick of kanayama-circle;
- kanayama-circle's real-time factor (simulated 20 s / wall) with the Python Kanayama law
  over stdio (`wmrlab run --controller-cmd`), over the WebSocket (Client.run_external against
  `wmrlab serve`) and with the built-in `kanayama`.

    /usr/bin/python3 bench/bench_external_python.py [--binary build/wmrlab] [--repeats 3]

Prints the figures, then one JSON line. Not a test (nothing here asserts on time); run on a
quiet machine and quote `uptime` with the figures.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SOURCE = Path(__file__).resolve().parents[1]
PACKAGE = SOURCE / "clients" / "python"
EXAMPLES = PACKAGE / "examples" / "controllers"
sys.path[:0] = [str(PACKAGE), str(EXAMPLES), str(PACKAGE / "tests")]

import kanayama  # noqa: E402
import wmrlab  # noqa: E402

EXTERNAL = {"type": "external", "params": {"period": 0.01}}
SIMULATED_SECONDS = 20.0  # kanayama-circle's duration


class TimedKanayama(kanayama.Kanayama):
    """The example law, noting when each step arrived and how long step() took; at the end it
    writes them to $WMRLAB_BENCH_TIMES (the stdio law runs in a process of the CLI's)."""

    def reset(self, params, setup):
        super().reset(params, setup)
        self.arrivals, self.compute = [], []

    def step(self, obs):
        arrived = time.perf_counter()
        result = super().step(obs)
        self.arrivals.append(arrived)
        self.compute.append(time.perf_counter() - arrived)
        return result

    def end(self, status, message):
        path = os.environ.get("WMRLAB_BENCH_TIMES")
        if path:
            Path(path).write_text(json.dumps({"arrivals": self.arrivals, "compute": self.compute}))

    def round_trips(self):
        return round_trips(self.arrivals, self.compute)


def round_trips(arrivals, compute):
    """Per tick: time from one step's arrival to the next's, less the law's own compute."""
    return [(b - a) - c for a, b, c in zip(arrivals, arrivals[1:], compute)]


def percentile(values, q):
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(round(q * (len(ordered) - 1))))]


def cli(binary, *args, env=None):
    started = time.perf_counter()
    out = subprocess.run([binary, "run", "kanayama-circle", *args], capture_output=True, text=True, env=env,
                         cwd=str(SOURCE), timeout=600)
    wall = time.perf_counter() - started
    if out.returncode != 0:
        sys.exit(f"wmrlab run failed ({out.returncode}): {out.stderr}")
    return json.loads(out.stdout), wall


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--binary", default=str(SOURCE / "build" / "wmrlab"))
    parser.add_argument("--repeats", type=int, default=3, help="runs per configuration (default %(default)s)")
    args = parser.parse_args()
    os.environ["WMRLAB_BINARY"] = os.path.abspath(args.binary)
    env = dict(os.environ, PYTHONPATH=str(PACKAGE), PYTHONDONTWRITEBYTECODE="1")
    command = (f"{shlex.quote(sys.executable)} -m wmrlab.serve_controller bench_external_python:TimedKanayama "
               f"--path {shlex.quote(str(EXAMPLES))} --path {shlex.quote(str(Path(__file__).resolve().parent))}")

    figures = {"stdio": [], "websocket": []}
    rtf = {"builtin_cli": [], "stdio_cli": [], "stdio_cli_process": [], "builtin_server": [], "websocket_server": []}
    for _ in range(args.repeats):
        outcome, _ = cli(args.binary)
        rtf["builtin_cli"].append(SIMULATED_SECONDS / outcome["wall_seconds"])
        with tempfile.NamedTemporaryFile(suffix=".json", delete=False) as times:
            path = times.name
        try:
            outcome, wall = cli(args.binary, "--set", "/controller=" + json.dumps(EXTERNAL), "--controller-cmd",
                                command, env=dict(env, WMRLAB_BENCH_TIMES=path))
            recorded = json.loads(Path(path).read_text())
        finally:
            os.unlink(path)
        figures["stdio"] += round_trips(recorded["arrivals"], recorded["compute"])
        rtf["stdio_cli"].append(SIMULATED_SECONDS / outcome["wall_seconds"])
        rtf["stdio_cli_process"].append(SIMULATED_SECONDS / wall)  # with the interpreter's start

    from server import Server  # clients/python/tests/server.py: a scratch `wmrlab serve`

    server = Server(["--workers", "1"]).start()
    try:
        client = wmrlab.Client(server.url, timeout=60)
        for _ in range(args.repeats):
            run = client.run("kanayama-circle")
            rtf["builtin_server"].append(SIMULATED_SECONDS / run.data["wall_seconds"])
            law = TimedKanayama()
            run = client.run_external("kanayama-circle", law)
            if run.status != "finished":
                sys.exit(f"external run {run.id} ended {run.status}: {run.message}")
            figures["websocket"] += law.round_trips()
            rtf["websocket_server"].append(SIMULATED_SECONDS / run.data["wall_seconds"])
    finally:
        server.stop()

    load = os.getloadavg()
    summary = {"load": [round(x, 2) for x in load], "ticks_per_run": 2000, "repeats": args.repeats}
    print(f"kanayama-circle, 2000 control ticks of 0.01 s, {args.repeats} runs each; load {load[0]:.2f} "
          f"{load[1]:.2f} {load[2]:.2f}")
    for transport, values in figures.items():
        median, p99 = statistics.median(values) * 1e6, percentile(values, 0.99) * 1e6
        summary[f"{transport}_round_trip_us"] = {"median": round(median, 1), "p99": round(p99, 1), "n": len(values)}
        print(f"  {transport:9} round trip per tick: median {median:8.1f} µs, p99 {p99:8.1f} µs  ({len(values)} ticks)")
    for name, values in rtf.items():
        summary[f"rtf_{name}"] = round(statistics.median(values), 1)
        print(f"  real-time factor {name:18}: {statistics.median(values):10.1f}×  (median of {len(values)})")
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())
