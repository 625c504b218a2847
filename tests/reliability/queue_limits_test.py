"""Defect 7: no limits on queued work. 5,000 day-long runs were accepted in 5.6 s; 200 batches
put 3,136 runs in the run queue and an interactive run waited 7.4 s; each tuning had its own
OS thread (200 tunings -> 207 threads). Wanted: 429 too_many_queued with Retry-After beyond
--max-queued-runs, one bounded pool for batches and tunings, and a slot kept for interactive
runs.
"""

import time

import harness

QUEUE_CAP = 20
REALTIME_LONG = {"duration": 3600, "realtime_factor": 1}


def long_run():
    return harness.preset_body(**REALTIME_LONG)


def main():
    results = harness.Results("queue_limits")
    with harness.start_server(results, ["--workers", "2"], ["--max-queued-runs", str(QUEUE_CAP)]) as server:
        accepted, refused, retry_after, first_refusal = [], None, None, None
        for i in range(QUEUE_CAP + 10):
            reply = server.submit(long_run())
            if reply.status == 201:
                accepted.append(reply.json["id"])
                continue
            refused = reply
            first_refusal = i
            retry_after = reply.headers.get("retry-after")
            break
        results.figure(f"{len(accepted)} accepted before the first refusal "
                       f"({refused.status if refused else 'none'}), cap {QUEUE_CAP} queued + 2 workers")
        results.check("a refusal beyond the queue cap", refused is not None, f"{len(accepted)} accepted")
        if refused is not None:
            results.check("429 too_many_queued", refused.status == 429 and refused.code == "too_many_queued",
                          f"{refused.status} {refused.code}")
            results.check("Retry-After is a number of seconds", retry_after is not None and retry_after.isdigit()
                          and int(retry_after) >= 1, repr(retry_after))
            results.check("refused at the cap, not before", first_refusal >= QUEUE_CAP, f"after {first_refusal}")
        results.check("health answers with a full queue", server.get("/api/health").status == 200)
        for run_id in accepted:
            server.post(f"/api/runs/{run_id}/stop")
        for run_id in accepted[-3:]:
            server.wait_run(run_id, timeout=30)

        # Batches of long realtime runs fill the shared pool; an interactive run still starts.
        threads_before = server.thread_count()
        batches = []
        for i in range(10):
            reply = server.post("/api/batches", {"name": f"flood {i}",
                                                 "base": {"preset": "kanayama-circle",
                                                          "overrides": {"/duration": 3600, "/realtime_factor": 1}},
                                                 "seeds": {"first": 1, "count": 50}, "max_parallel": 8})
            if reply.status == 201:
                batches.append(reply.json["id"])
        results.figure(f"{len(batches)} batches of 50 accepted")
        time.sleep(1)
        queued = 0
        reply = server.get("/api/runs?status=queued&limit=1")
        if reply.status == 200:
            queued = reply.json["total"]
        results.figure(f"{queued} runs in the run queue under 10 batches (max_parallel 8 each)")
        results.check("batches do not flood the run queue", queued <= QUEUE_CAP, f"{queued} queued")
        reply = server.submit(harness.preset_body(duration=0.5))
        results.check("an interactive run is accepted under the batch flood", reply.status == 201,
                      f"{reply.status} {reply.code}")
        if reply.status == 201:
            interactive = reply.json["id"]
            run = server.wait_run(interactive, statuses=("running", "finished"), timeout=10)
            results.check("the interactive run starts (a slot is kept for it)",
                          run is not None and run["status"] in ("running", "finished"),
                          repr(run and run["status"]))
        for batch_id in batches:
            server.post(f"/api/batches/{batch_id}/cancel")

        tunings = []
        for i in range(20):
            reply = server.post("/api/tunings", {
                "name": f"t{i}", "base": {"preset": "kanayama-circle", "overrides": {"/duration": 3600,
                                                                                    "/realtime_factor": 1}},
                "gains": [{"pointer": "/controller/params/k1", "min": 0.5, "max": 2}],
                "objective": {"terms": [{"metric": "/errors/position_error/itae", "weight": 1}]},
                "algorithm": "bobyqa", "budget": {"trials": 5}})
            if reply.status == 201:
                tunings.append(reply.json["id"])
        time.sleep(1)
        threads_after = server.thread_count()
        results.figure(f"{len(tunings)} tunings accepted; server threads {threads_before} -> {threads_after}")
        results.check("tunings share a bounded pool (threads grow by fewer than the tunings)",
                      threads_after - threads_before < max(10, len(tunings)),
                      f"+{threads_after - threads_before} threads for {len(tunings)} tunings")
        for tuning_id in tunings:
            server.post(f"/api/tunings/{tuning_id}/cancel")
        results.check("server alive", server.alive())
    results.finish()


if __name__ == "__main__":
    harness.run(main)
