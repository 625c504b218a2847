"""Defect 2: a full disk lost data silently and lied about it. With the data directory on a 2 MiB
tmpfs, a 300,001-sample run ended `finished` with sample_count 300001 but ~2,257 samples stored;
without an earlier small run it stayed `running` forever. Wanted: status `storage_full`, counters
that count only what was committed (stored == reported), 507 storage_full on writes while the
store cannot write, reads that keep working, and new runs accepted once space is back.

Needs root (mount -t tmpfs); skipped otherwise.
"""

import os
import subprocess
import tempfile
import time

import harness


def stored_samples(db_path, run_id):
    rows = harness.sqlite_query(db_path, f"SELECT COALESCE(SUM(count), 0) FROM samples WHERE run_id = {int(run_id)} "
                                         f"AND channel = (SELECT MIN(channel) FROM samples WHERE run_id = {int(run_id)})")
    return int(rows[0]) if rows else -1


def main():
    results = harness.Results("disk_full")
    if os.geteuid() != 0:
        results.skip("disk full needs root to mount a tmpfs (mount -t tmpfs -o size=2m)")
    mount_point = tempfile.mkdtemp(prefix="reliability-full-", dir="/tmp")
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=2m", "tmpfs", mount_point],
                             capture_output=True, text=True)
    if mounted.returncode != 0:
        os.rmdir(mount_point)
        results.skip("cannot mount a tmpfs here: " + mounted.stderr.strip())
    try:
        run_disk_full(results, mount_point)
    finally:
        subprocess.run(["umount", "-l", mount_point], capture_output=True)
        try:
            os.rmdir(mount_point)
        except OSError:
            pass
    results.finish()


def run_disk_full(results, mount_point):
    server = harness.Server(["--workers", "1"], data_dir=mount_point)
    try:
        # A small run first (the reproduction: with it, the big run claimed `finished`
        # with every sample; without it, the big run stayed `running` forever).
        reply = server.submit(harness.preset_body(duration=0.5))
        results.check("a small run is accepted", reply.status == 201, f"{reply.status} {reply.code}")
        if reply.status == 201:
            server.wait_run(reply.json["id"], timeout=30)
        # 3000 s at a 10 ms control period: 300,001 samples, far more than 2 MiB holds.
        reply = server.submit(harness.preset_body(duration=3000, dt=0.01))
        results.check("the big run is accepted", reply.status == 201, f"{reply.status} {reply.code}")
        if reply.status != 201:
            return
        big = reply.json["id"]
        run = server.wait_run(big, timeout=60)
        status = run and run["status"]
        stored = stored_samples(server.db_path, big)
        reported = run and run["sample_count"]
        results.figure(f"2 MiB store: status {status}, sample_count {reported}, samples_dropped "
                       f"{run and run['samples_dropped']}, stored {stored}")
        results.check("the run does not stay running", status not in ("queued", "running", None), repr(status))
        results.check("the run ended storage_full", status == "storage_full", repr(status))
        results.check("stored == reported sample_count", stored == reported, f"stored {stored}, reported {reported}")

        reply = server.submit(harness.preset_body(duration=0.5))
        results.check("a new run while full -> 507 storage_full", reply.status == 507 and reply.code == "storage_full",
                      f"{reply.status} {reply.code}")
        if reply.status == 201:
            server.wait_run(reply.json["id"], timeout=30)
        reply = server.post("/api/batches", {"name": "b", "base": {"preset": "kanayama-circle",
                                                                   "overrides": {"/duration": 0.1}},
                                             "seeds": {"first": 1, "count": 2}})
        results.check("a batch while full -> 507 storage_full", reply.status == 507 and reply.code == "storage_full",
                      f"{reply.status} {reply.code}")
        for path in ("/api/health", "/api/runs", f"/api/runs/{big}", f"/api/runs/{big}/series?max_points=100"):
            reply = server.get(path)
            results.check(f"read {path} while full -> 200", reply.status == 200, f"{reply.status} {reply.code}")

        grown = subprocess.run(["mount", "-o", "remount,size=64m", mount_point], capture_output=True, text=True)
        results.check("tmpfs grown to 64 MiB", grown.returncode == 0, grown.stderr.strip())
        accepted = None
        for _ in range(50):  # the store may need a moment (or one probe) to notice the space
            reply = server.submit(harness.preset_body(duration=1))
            if reply.status == 201:
                accepted = reply.json["id"]
                break
            time.sleep(0.2)
        results.check("a new run is accepted once space is back", accepted is not None, f"{reply.status} {reply.code}")
        if accepted:
            run = server.wait_run(accepted, timeout=60)
            stored = stored_samples(server.db_path, accepted)
            results.check("it finishes with every sample stored",
                          run and run["status"] == "finished" and stored == run["sample_count"],
                          f"{run and run['status']}, stored {stored}, reported {run and run['sample_count']}")
        reply = server.request("DELETE", f"/api/runs/{big}")
        results.check("the storage_full run can be deleted", reply.status == 200, f"{reply.status} {reply.code}")
        integrity = harness.sqlite_query(server.db_path, "PRAGMA integrity_check")
        results.check("integrity_check ok", integrity == ["ok"], repr(integrity[:3]))
        results.check("server alive throughout", server.alive(), f"exit code {server.proc.poll()}")
        if not server.alive():
            print("\n".join(server.output()[-5:]))
    finally:
        server.close()


if __name__ == "__main__":
    harness.run(main)
