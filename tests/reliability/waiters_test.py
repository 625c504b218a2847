"""?wait=S parks a request without a thread (server/api/end_waiters.h): 200 clients waiting on
one long run at once must leave /api/health, the run list and a series answering, hold no
thread each, and all be answered when the run ends; a SIGTERM releases waiters at once with
the run's state then.
"""

import threading
import time

import harness

WAITERS = 200


busy = []  # 503 busy answers seen (retried)


def wait_in_threads(server, path, count, timeout):
    """Starts `count` threads each sending GET `path`; returns (threads, replies list)."""
    replies = []
    lock = threading.Lock()

    def one():
        # GET /api/runs/{id} runs on the bounded request pool: a burst beyond its queue gets
        # 503 busy with Retry-After, which a client honours (the count is reported).
        for _ in range(50):
            try:
                reply = server.get(path, timeout=timeout)
            except OSError as error:
                reply = error
            if getattr(reply, "status", None) != 503:
                break
            with lock:
                busy.append(1)
            time.sleep(0.2)
        with lock:
            replies.append(reply)

    threads = [threading.Thread(target=one, daemon=True) for _ in range(count)]
    for thread in threads:
        thread.start()
    return threads, replies


def main():
    results = harness.Results("waiters")
    args = ["--workers", "2", "--max-connections", "1000", "--max-connections-per-client", "1000"]
    with harness.start_server(results, args) as server:
        long_run = server.submit(harness.preset_body(duration=3600, realtime_factor=1)).json["id"]
        short = server.submit(harness.preset_body(duration=2)).json["id"]
        server.wait_run(short)
        threads_before = server.thread_count()
        threads, replies = wait_in_threads(server, f"/api/runs/{long_run}?wait=120", WAITERS, 150)
        time.sleep(2)  # every waiter connected and parked (no reply can come before the run ends)
        results.check("no waiter is answered while the run is running", not replies, f"{len(replies)} answered")
        latencies = [server.health_latency() for _ in range(20)]  # timeout + 1 s for a failed one
        results.figure(f"health with {WAITERS} parked waiters: max {max(latencies) * 1000:.1f} ms over 20 requests")
        results.check("health answers with 200 parked waiters", max(latencies) <= 10, f"max {max(latencies):.2f} s")
        results.check("the run list answers", server.get("/api/runs?limit=5").status == 200)
        results.check("a series answers (the request pool is free)",
                      server.get(f"/api/runs/{short}/series?format=f64").status == 200)
        threads_parked = server.thread_count()
        results.figure(f"server threads: {threads_before} before, {threads_parked} with {WAITERS} waiters parked")
        results.check("waiters hold no thread each", threads_parked - threads_before < 10,
                      f"{threads_before} -> {threads_parked}")
        server.post(f"/api/runs/{long_run}/stop")
        for thread in threads:
            thread.join(timeout=60)
        statuses = [getattr(r, "status", None) for r in replies]
        stopped = [r for r in replies if getattr(r, "status", None) == 200 and r.json["status"] == "stopped"]
        results.figure(f"{len(busy)} busy (503) answers to the burst of {WAITERS} waiters, retried")
        results.check(f"all {WAITERS} waiters answered once the run ended", len(replies) == WAITERS,
                      f"{len(replies)} replies")
        results.check("each answer is 200 with the ended run", len(stopped) == WAITERS,
                      f"{len(stopped)} stopped; statuses {sorted(set(map(str, statuses)))}")

        # SIGTERM with waiters parked: they are answered (the run still running) before the exit.
        again = server.submit(harness.preset_body(duration=3600, realtime_factor=1)).json["id"]
        server.wait_run(again, statuses=("running",), timeout=30)
        threads, replies = wait_in_threads(server, f"/api/runs/{again}?wait=300", 20, 60)
        time.sleep(1)
        started = time.monotonic()
        server.terminate()
        for thread in threads:
            thread.join(timeout=30)
        released = time.monotonic() - started
        running = [r for r in replies if getattr(r, "status", None) == 200 and r.json["status"] == "running"]
        results.figure(f"SIGTERM released 20 waiters in {released:.2f} s")
        results.check("SIGTERM answers every waiter with the current state", len(running) == 20,
                      f"{len(running)} of {len(replies)} answered running")
    return results.finish()


if __name__ == "__main__":
    raise SystemExit(main())
