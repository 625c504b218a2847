"""Defect 3: no budget per run. {"/duration":2000,"/dt":1e-5,"/controller/params/period":0} was
valid and wrote 62 MB/s (28.6 GB projected). Wanted: a cap on recorded samples per run
(--max-samples-per-run, default 20,000,000) and on the store's size (--max-store-bytes), refused
at submit with 400 over_budget naming the figure, and a wall-clock budget per run
(--run-time-limit) that ends a run with status `timeout`.
"""

import re
import time

import harness

HUGE_RUN = {"preset": "kanayama-circle",
            "overrides": {"/duration": 2000, "/dt": 1e-5, "/controller/params/period": 0}}


def stop_if_started(server, reply):
    if reply.status == 201:
        server.post(f"/api/runs/{reply.json['id']}/stop")
        server.wait_run(reply.json["id"], timeout=30)


def check_over_budget(results, label, reply):
    message = reply.error.get("message", "")
    field = reply.error.get("field")
    results.check(f"{label}: 400 over_budget", reply.status == 400 and reply.code == "over_budget",
                  f"{reply.status} {reply.code}")
    results.check(f"{label}: the message carries the figure", re.search(r"\d{4,}|\d[\d,.]*\s*(e\d+|[kMG]B|GiB|MiB)",
                                                                      message.replace(",", "")) is not None, repr(message[:200]))
    results.check(f"{label}: error.field is a pointer", isinstance(field, str) and field.startswith("/"), repr(field))
    results.figure(f"{label}: {reply.status} {message[:160]!r}")


def main():
    results = harness.Results("budget")
    with harness.Server(["--workers", "1"]) as server:
        started = time.monotonic()
        reply = server.submit(HUGE_RUN)
        check_over_budget(results, "2e8-sample run on the defaults", reply)
        if reply.status == 201:
            time.sleep(1)
            run = server.run(reply.json["id"])
            results.figure(f"the accepted run recorded {run and run['sample_count']} samples in "
                           f"{time.monotonic() - started:.1f} s")
        stop_if_started(server, reply)
        reply = server.submit(harness.preset_body(duration=20))
        results.check("an ordinary run is accepted on the defaults", reply.status == 201, f"{reply.status}")
        stop_if_started(server, reply)

    with harness.start_server(results, ["--workers", "1"],
                              ["--max-samples-per-run", "50000", "--run-time-limit", "2"]) as server:
        # kanayama-circle records one sample per control tick (period 0.01 s): 100 s = 10,001 samples.
        reply = server.submit(harness.preset_body(duration=1000))
        check_over_budget(results, "100,001 samples over a 50,000 cap", reply)
        stop_if_started(server, reply)
        reply = server.submit(harness.preset_body(duration=400))
        results.check("40,001 samples under a 50,000 cap -> 201", reply.status == 201, f"{reply.status} {reply.code}")
        if reply.status == 201:
            run = server.wait_run(reply.json["id"], timeout=60)
            results.check("it finished", run and run["status"] == "finished", run and run["status"])
        reply = server.submit(harness.preset_body(duration=60, realtime_factor=1))
        results.check("a 60 s realtime run is accepted", reply.status == 201, f"{reply.status} {reply.code}")
        if reply.status == 201:
            started = time.monotonic()
            run = server.wait_run(reply.json["id"], timeout=20)
            status = run and run["status"]
            results.figure(f"realtime run under --run-time-limit 2: {status} after {time.monotonic() - started:.1f} s, "
                           f"end_time {run and run.get('end_time')}")
            results.check("the run ended with status timeout", status == "timeout", repr(status))
            stop_if_started(server, reply)

    with harness.start_server(results, ["--workers", "1"], ["--max-store-bytes", "1000000"]) as server:
        # 1,000,001 samples of a dozen channels: far over a 1 MB store.
        reply = server.submit(harness.preset_body(duration=1000, dt=0.001, controller__params__period=0.001))
        check_over_budget(results, "a run over a 1 MB store cap", reply)
        stop_if_started(server, reply)
        reply = server.submit(harness.preset_body(duration=0.5))
        results.check("a small run still fits the store cap -> 201", reply.status == 201, f"{reply.status} {reply.code}")
    results.finish()


if __name__ == "__main__":
    harness.run(main)
