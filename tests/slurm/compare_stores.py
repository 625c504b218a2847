#!/usr/bin/python3
"""Checks that the newest batch of two stores is the same batch member for member: status,
scenario, metrics text, event count and every sample chunk's bytes (bit for bit), in member
order; and, when WMRLAB_BINARY is set, that GET /api/compare?batch= answers the same metric
table for both (each store served by its own `wmrlab serve --port 0`).
usage: compare_stores.py EXPECTED.db ACTUAL.db [MEMBERS]"""
import json
import os
import re
import sqlite3
import subprocess
import sys
import tempfile
import urllib.request


def members(path):
    db = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    batch_id, status = db.execute("SELECT id, status FROM batches ORDER BY id DESC LIMIT 1").fetchone()
    rows = db.execute(
        """SELECT m.member_index, r.status, r.scenario, me.data, r.sample_count,
                  (SELECT count(*) FROM events e WHERE e.run_id = r.id),
                  (SELECT group_concat(hex(data), '') FROM
                     (SELECT data FROM samples s WHERE s.run_id = r.id ORDER BY channel, chunk))
           FROM batch_members m JOIN runs r ON r.id = m.run_id LEFT JOIN metrics me ON me.run_id = r.id
           WHERE m.batch_id = ? ORDER BY m.member_index""", (batch_id,)).fetchall()
    return batch_id, status, rows


def start_server(binary, data_dir):
    """`wmrlab serve --port 0` on data_dir: (process, port). The caller terminates it."""
    server = subprocess.Popen([binary, "serve", "--port", "0", "--data-dir", data_dir],
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    for line in server.stdout:
        found = re.search(r"listening on http://[^:]+:(\d+)/", line)
        if found:
            return server, int(found.group(1))
    server.wait(timeout=30)
    raise SystemExit("wmrlab serve did not say where it listens")


def compare_api(path, batch_id, binary):
    """The metric table of GET /api/compare?batch=ID, the store served by a fresh wmrlab serve."""
    data_dir = tempfile.mkdtemp(prefix="wmrlab_slurm_compare_")
    os.symlink(os.path.abspath(path), os.path.join(data_dir, "wmrlab.db"))
    server, port = start_server(binary, data_dir)
    try:
        rows = []
        offset = 0
        while True:  # pages of at most 500 runs
            url = f"http://127.0.0.1:{port}/api/compare?batch={batch_id}&offset={offset}&limit=500"
            with urllib.request.urlopen(url, timeout=60) as response:
                page = json.load(response)
            table = {"metrics": page["metrics"], "parameters": page["parameters"]}  # run ids differ
            rows.append(json.dumps(table, sort_keys=True))
            offset += page["page"]["returned"]
            if offset >= page["page"]["total"]:
                return rows
    finally:
        server.terminate()
        server.wait(timeout=30)
        subprocess.run(["rm", "-rf", data_dir])


def main():
    expected_path, actual_path = sys.argv[1], sys.argv[2]
    want = int(sys.argv[3]) if len(sys.argv) > 3 else None
    expected_id, _, expected = members(expected_path)
    actual_id, actual_status, actual = members(actual_path)
    if want is not None and len(expected) != want:
        raise SystemExit(f"{expected_path}: {len(expected)} members, expected {want}")
    if actual_status != "finished":
        raise SystemExit(f"{actual_path}: batch {actual_id} is {actual_status}, not finished")
    if len(actual) != len(expected):
        raise SystemExit(f"{actual_path}: {len(actual)} members, {expected_path}: {len(expected)}")
    for a, b in zip(expected, actual):
        if a != b:
            fields = ["index", "status", "scenario", "metrics", "sample_count", "events", "samples"]
            differing = [name for name, x, y in zip(fields, a, b) if x != y]
            raise SystemExit(f"member {a[0]} differs in {', '.join(differing)}")
    binary = os.environ.get("WMRLAB_BINARY")
    if binary:
        if compare_api(expected_path, expected_id, binary) != compare_api(actual_path, actual_id, binary):
            raise SystemExit("GET /api/compare?batch= answers differently for the two stores")
    print(f"{len(actual)} members identical (status, scenario, metrics, events, samples"
          f"{', compare API' if binary else ''})")


if __name__ == "__main__":
    main()
