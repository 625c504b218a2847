"""kill -9 at random points, 10 times, on one data directory. After each restart: PRAGMA
integrity_check is ok, the killed run is `interrupted`, and at most 250 ms of samples are lost.

How the loss is measured: the run goes at realtime_factor 1, so simulated time is wall time. A
viewer at 60 Hz watches it; from the last sample frame it got (t, arrival) the simulated time at
the moment of the kill is t + (kill - arrival). The loss is that minus the last stored sample's
time (MAX(t_last) of the run's sample chunks). The delays are drawn from a fixed seed.
"""

import random
import threading
import time

import harness

CYCLES = 10
MAX_LOSS = 0.25  # s of samples
TOLERANCE = 0.05  # s: the viewer's frame period and our own scheduling on a loaded machine


class Watcher(threading.Thread):
    """Keeps the last sample frame (t, arrival) of one viewer."""

    def __init__(self, ws):
        super().__init__(daemon=True)
        self.ws = ws
        self.last = None

    def run(self):
        for _ in range(100000):
            frames = harness.read_frames(self.ws, 0.5, max_frames=1)
            if not frames:
                if not self.ws.connected:
                    return
                continue
            arrival, frame = frames[0]
            if frame.get("type") == "sample":
                self.last = (frame["t"], arrival)
            if frame.get("type") == "status":
                return


def main():
    results = harness.Results("kill9")
    rng = random.Random(9)
    server = harness.Server(["--workers", "1"], keep_data=True)
    losses = []
    try:
        for cycle in range(CYCLES):
            reply = server.submit(harness.preset_body(duration=600, realtime_factor=1))
            if not results.check(f"cycle {cycle}: run accepted", reply.status == 201, f"{reply.status}"):
                break
            run_id = reply.json["id"]
            server.wait_run(run_id, statuses=("running",), timeout=10)
            ws = harness.open_viewer(server, run_id, rate=60)
            watcher = Watcher(ws)
            watcher.start()
            time.sleep(rng.uniform(0.3, 2.0))
            last = watcher.last
            killed_at = time.monotonic()
            server.kill9()
            try:
                ws.close()
            except Exception:  # noqa: BLE001 - the peer is gone
                pass
            stored = harness.sqlite_query(server.db_path, f"SELECT COALESCE(MAX(t_last), -1) FROM samples "
                                                          f"WHERE run_id = {run_id}")
            stored_t = float(stored[0]) if stored else -1.0
            server.start()
            integrity = harness.sqlite_query(server.db_path, "PRAGMA integrity_check")
            results.check(f"cycle {cycle}: integrity_check ok", integrity == ["ok"], repr(integrity[:3]))
            run = server.run(run_id)
            results.check(f"cycle {cycle}: the killed run is interrupted", run and run["status"] == "interrupted",
                          repr(run and run["status"]))
            if last is None:
                results.check(f"cycle {cycle}: the viewer saw samples", False)
                continue
            at_kill = last[0] + (killed_at - last[1])
            loss = at_kill - stored_t
            losses.append(loss)
            results.check(f"cycle {cycle}: at most {MAX_LOSS * 1000:.0f} ms of samples lost",
                          loss <= MAX_LOSS + TOLERANCE,
                          f"simulated {at_kill:.3f} s at the kill, stored up to {stored_t:.3f} s: "
                          f"{loss * 1000:.0f} ms lost")
            results.check(f"cycle {cycle}: the API's sample_count matches the store",
                          run and run["sample_count"] == _stored_count(server, run_id),
                          f"{run and run['sample_count']} vs {_stored_count(server, run_id)}")
        if losses:
            results.figure(f"{len(losses)} kills: samples lost max {max(losses) * 1000:.0f} ms, "
                           f"median {sorted(losses)[len(losses) // 2] * 1000:.0f} ms")
        results.check("server alive after the last restart", server.alive())
    finally:
        server.keep_data = False
        server.close()
    results.finish()


def _stored_count(server, run_id):
    rows = harness.sqlite_query(server.db_path, f"SELECT COALESCE(SUM(count), 0) FROM samples WHERE run_id = {run_id} "
                                                f"AND channel = (SELECT MIN(channel) FROM samples WHERE run_id = {run_id})")
    return int(rows[0]) if rows else -1


if __name__ == "__main__":
    harness.run(main)
