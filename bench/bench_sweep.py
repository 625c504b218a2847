"""The 1000-run sweep of issue 17 through the server, as a user runs it: a real
`wmrlab serve --workers 2` on loopback with a fresh data directory, one POST /api/batches of a
grid of N members of the 60 s rmpc-cascade (outer k1 x k2 varied, as bench/bench_batch.cc does
in-process), then GET /api/batches/{id}?wait=1 until the batch has ended.

Prints wall s (from the POST to the batch's end), runs/s, the members' statuses, the store's
size (wmrlab.db + its WAL, the reserve file not counted) total and per run with the record
rate the runs used (the file and the WAL apart, and the float64 payload), the server's CPU s
(every thread) per run, then one JSON line of the figures.

    /usr/bin/python3 bench/bench_sweep.py [--binary build/wmrlab] [--members 1000]
        [--duration 60] [--workers 2] [--rate HZ]

--rate overrides /record/rate (default: the preset's own). Not a test (nothing here asserts on
time); run on a quiet machine and quote `uptime` with the figures.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "tests", "reliability"))
import harness  # noqa: E402  (the reliability suite's server process and HTTP client)


def grid_shape(members):
    """Rows x columns as square as the member count allows (bench_batch's grid)."""
    rows = 1
    r = 1
    while r * r <= members:
        if members % r == 0:
            rows = r
        r += 1
    return rows, members // rows


def file_bytes(path):
    return os.path.getsize(path) if os.path.exists(path) else 0


def cpu_seconds(pid):
    """User + system CPU s of a process so far (/proc/PID/stat), every thread."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--binary", help="the wmrlab binary (default build/wmrlab or $WMRLAB_BINARY)")
    parser.add_argument("--members", type=int, default=1000)
    parser.add_argument("--duration", type=float, default=60.0, help="simulated s per run")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--rate", type=float, help="record rate, Hz (default: the preset's)")
    args = parser.parse_args()
    if args.members < 1 or args.members > 10000 or args.duration <= 0 or args.workers < 1:
        parser.error("members 1..10000, duration > 0 s, workers >= 1")
    if args.binary:
        os.environ["WMRLAB_BINARY"] = args.binary

    rows, columns = grid_shape(args.members)
    overrides = {"/duration": args.duration}
    if args.rate is not None:
        overrides["/record/rate"] = args.rate
    document = {"name": "bench sweep", "base": {"preset": "rmpc-cascade", "overrides": overrides}, "mode": "grid",
                "parameters": [{"pointer": "/controller/params/outer/params/k1", "min": 0.8, "max": 1.6, "steps": rows},
                               {"pointer": "/controller/params/outer/params/k2", "min": 0.8, "max": 1.6,
                                "steps": columns}]}
    rate = args.rate if args.rate is not None else harness.load_preset("rmpc-cascade").get("record", {}).get("rate")

    server = harness.Server(["--workers", str(args.workers)], start_timeout=60)
    try:
        cpu_before = cpu_seconds(server.pid)
        start = time.monotonic()
        reply = server.post("/api/batches", document, timeout=120)
        if reply.status != 201:
            print(f"bench_sweep: POST /api/batches answered {reply.status}: {reply.body[:300]!r}", file=sys.stderr)
            return 1
        batch_id = reply.json["id"]
        posted = time.monotonic() - start
        batch = None
        last_tenth = -1
        deadline = start + 3600
        while time.monotonic() < deadline:
            reply = server.get(f"/api/batches/{batch_id}?members=0&wait=1", timeout=30)
            if reply.status != 200:
                print(f"bench_sweep: GET batch answered {reply.status}", file=sys.stderr)
                return 1
            batch = reply.json
            if batch["status"] != "running":
                break
            tenth = int(batch["progress"]["fraction"] * 10)
            if tenth != last_tenth:
                print(f"sweep: {tenth * 10} % after {time.monotonic() - start:.1f} s", file=sys.stderr, flush=True)
                last_tenth = tenth
        wall = time.monotonic() - start
        cpu = cpu_seconds(server.pid) - cpu_before
        db = file_bytes(server.db_path)
        wal = file_bytes(server.db_path + "-wal")
        size = db + wal
        sample_bytes = int(harness.sqlite_query(server.db_path, "SELECT COALESCE(SUM(length(data)), 0) FROM samples")[0])
        pages = harness.sqlite_query(server.db_path, "PRAGMA page_size")[0]
        # The rate the members ran with, from their stored scenario (the server's presets decide it).
        stored_rate = harness.sqlite_query(server.db_path,
                                           "SELECT json_extract(scenario, '$.record.rate') FROM runs LIMIT 1")
        rate = float(stored_rate[0]) if stored_rate and stored_rate[0] else rate
        statuses = batch.get("statuses", {}) if batch else {}
        finished = statuses.get("finished", 0)
        print(f"sweep through the server: {args.members} members of {args.duration:g} s rmpc-cascade on "
              f"{args.workers} workers in {wall:.2f} s = {args.members / wall:.1f} runs/s (POST answered in "
              f"{posted * 1e3:.0f} ms); batch {batch and batch['status']}, statuses {json.dumps(statuses)}")
        print(f"server CPU: {cpu:.1f} s = {cpu / args.members * 1e3:.1f} ms per run (every thread)")
        print(f"store: {size / 1e6:.1f} MB for {args.members} runs = {size / args.members / 1e3:.1f} kB per run "
              f"(file {db / 1e6:.1f} MB + WAL {wal / 1e6:.1f} MB; samples {sample_bytes / 1e6:.1f} MB of float64; "
              f"{pages}-byte pages; record rate {rate} Hz)")
        print(f"load: {open('/proc/loadavg').read().split()[:3]}")
        print(json.dumps({"bench": "sweep", "members": args.members, "duration_s": args.duration,
                          "workers": args.workers, "record_rate_hz": rate, "wall_s": round(wall, 3),
                          "runs_per_s": round(args.members / wall, 2), "finished": finished, "statuses": statuses,
                          "server_cpu_s": round(cpu, 2), "server_cpu_ms_per_run": round(cpu / args.members * 1e3, 1),
                          "store_bytes": size, "store_bytes_per_run": round(size / args.members), "file_bytes": db,
                          "wal_bytes": wal, "sample_data_bytes": sample_bytes,
                          "loadavg": open("/proc/loadavg").read().split()[:3]}))
        return 0 if batch and batch["status"] == "finished" and finished == args.members else 1
    finally:
        server.close()


if __name__ == "__main__":
    sys.exit(main())
