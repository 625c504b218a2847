"""Defect 1: one small request must not make the server allocate in proportion to a number in it.

A JSON-Pointer override with a huge array index ("/disturbances/100000000") used to resize the
array to the index (3.1 GB, 12 s). The server here runs under a 2 GiB address-space limit
(RLIMIT_AS), so such an allocation fails instead of swapping the machine. Every route that
applies pointers is tried: runs' overrides, batches' and tunings' base.overrides, a tuning's
gains. Each must answer 400 naming the pointer, quickly, with the peak RSS staying small, and
an override at exactly size (or "-") must still work.
"""

import resource
import time

import harness

ADDRESS_SPACE = 2 << 30  # bytes
HUGE = "/disturbances/100000000"


def limit_address_space():
    resource.setrlimit(resource.RLIMIT_AS, (ADDRESS_SPACE, ADDRESS_SPACE))


class LimitedServer(harness.Server):
    def _preexec(self):
        super()._preexec()
        limit_address_space()


def main():
    results = harness.Results("override_allocation")
    with LimitedServer(["--workers", "1"]) as server:
        base_rss = server.peak_rss_kb()
        attacks = [
            ("run overrides", "/api/runs",
             {"preset": "kanayama-circle", "overrides": {HUGE: 1}}),
            ("run overrides x3", "/api/runs",
             {"preset": "kanayama-circle",
              "overrides": {HUGE: 1, "/disturbances/200000000": 1, "/plant/params/initial_pose/300000000": 1}}),
            ("batch base.overrides", "/api/batches",
             {"name": "b", "base": {"preset": "kanayama-circle", "overrides": {HUGE: 1}}, "mode": "list",
              "points": [{"/controller/params/k1": 1}]}),
            ("batch parameter pointer", "/api/batches",
             {"name": "b", "base": {"preset": "kanayama-circle"}, "mode": "list", "points": [{HUGE: 1}]}),
            ("tuning base.overrides", "/api/tunings",
             {"name": "t", "base": {"preset": "kanayama-circle", "overrides": {HUGE: 1}},
              "gains": [{"pointer": "/controller/params/k1", "min": 0.5, "max": 2}],
              "objective": {"terms": [{"metric": "/errors/position_error/itae", "weight": 1}]},
              "algorithm": "bobyqa", "budget": {"trials": 2}}),
            ("tuning gain pointer", "/api/tunings",
             {"name": "t", "base": {"preset": "kanayama-circle"},
              "gains": [{"pointer": "/disturbances/100000000/params/amplitude", "min": 0.5, "max": 2}],
              "objective": {"terms": [{"metric": "/errors/position_error/itae", "weight": 1}]},
              "algorithm": "bobyqa", "budget": {"trials": 2}}),
        ]
        for label, route, body in attacks:
            started = time.monotonic()
            reply = server.post(route, body, timeout=60)
            status, field = reply.status or f"no answer ({reply.failure})", reply.error.get("field")
            elapsed = time.monotonic() - started
            peak_mb = server.peak_rss_kb() / 1024 if server.alive() else float("nan")
            results.figure(f"{label}: {status} in {elapsed * 1000:.0f} ms, peak RSS {peak_mb:.0f} MB, "
                           f"{len(str(body).encode())}-byte body")
            results.check(f"{label}: answered 400", status == 400, f"got {status}")
            results.check(f"{label}: error.field is a pointer", isinstance(field, str) and field.startswith("/"),
                          f"field {field!r}")
            results.check(f"{label}: server alive", server.alive())
            if not server.alive():
                break
            results.check(f"{label}: peak RSS under 300 MB", peak_mb < 300, f"{peak_mb:.0f} MB")
        if server.alive():
            # Appending at exactly size, or with "-", is allowed: the preset has no disturbances.
            append = {"type": "sine", "params": {"amplitude": 0.01}}
            for pointer in ("/disturbances/0", "/disturbances/-"):
                reply = server.submit({"preset": "kanayama-circle",
                                       "overrides": {pointer: append, "/duration": 0.1}})
                results.check(f"override at {pointer} (append) is not refused as a pointer problem",
                              reply.status == 201 or (reply.status == 400 and reply.code != "invalid_pointer"),
                              f"{reply.status} {reply.code}")
            reply = server.submit({"preset": "kanayama-circle", "overrides": {"/disturbances/1": append}})
            results.check("override past size refused 400", reply.status == 400, f"{reply.status} {reply.code}")
            results.check("health still 200", server.get("/api/health").status == 200)
        results.figure(f"peak RSS before {base_rss / 1024:.0f} MB, after "
                       f"{(server.peak_rss_kb() / 1024) if server.alive() else float('nan'):.0f} MB")
        if not server.alive():
            results.check("server survived", False, "exit code " + str(server.proc.poll()))
            print("\n".join(server.output()[-5:]))
    results.finish()


if __name__ == "__main__":
    harness.run(main)
