"""SIGTERM: the server exits 0, the running and queued runs become `interrupted` with their
samples so far written, and every live viewer gets a final status frame before the close
(issue 10, defect 10: they used to get only close 1001).
"""

import harness


def main():
    results = harness.Results("sigterm")
    server = harness.Server(["--workers", "1"], keep_data=True)
    try:
        running = server.submit(harness.preset_body(duration=600, realtime_factor=1)).json["id"]
        queued = server.submit(harness.preset_body(duration=600, realtime_factor=1)).json["id"]
        server.wait_run(running, statuses=("running",), timeout=10)
        viewers = [harness.open_viewer(server, running, rate=10) for _ in range(3)]
        for ws in viewers:
            harness.read_frames(ws, 0.3, max_frames=1)  # the hello
        harness.read_frames(viewers[0], 1.0)
        code = server.terminate(timeout=30)
        results.check("exit code 0 after SIGTERM", code == 0, f"exit code {code}")
        finals = 0
        for ws in viewers:
            frames = harness.read_frames(ws, 5.0)
            statuses = [frame for _, frame in frames if frame.get("type") == "status"]
            finals += bool(statuses)
            results.check("a viewer got a final status frame", bool(statuses),
                          f"last frames {[f.get('type') for _, f in frames[-3:]]}")
            if statuses:
                results.check("the final frame says interrupted", statuses[-1].get("status") == "interrupted",
                              repr(statuses[-1].get("status")))
            ws.close()
        results.figure(f"{finals} of {len(viewers)} viewers got a final status frame; exit code {code}; "
                       f"last line {server.output()[-1:]}")
        integrity = harness.sqlite_query(server.db_path, "PRAGMA integrity_check")
        results.check("integrity_check ok", integrity == ["ok"], repr(integrity[:3]))
        statuses = dict(row.split("|") for row in harness.sqlite_query(
            server.db_path, f"SELECT id, status FROM runs WHERE id IN ({running}, {queued})"))
        results.check("the running run is interrupted", statuses.get(str(running)) == "interrupted", repr(statuses))
        results.check("the queued run is interrupted", statuses.get(str(queued)) == "interrupted", repr(statuses))
        stored = harness.sqlite_query(server.db_path, f"SELECT COUNT(*) FROM samples WHERE run_id = {running}")
        results.check("the running run's samples so far are stored", stored and int(stored[0]) > 0, repr(stored))
        server.start()
        run = server.run(running)
        results.check("after a restart the API says interrupted", run and run["status"] == "interrupted",
                      repr(run and run["status"]))
    finally:
        server.keep_data = False
        server.close()
    results.finish()


if __name__ == "__main__":
    harness.run(main)
