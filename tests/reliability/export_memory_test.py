"""Defect 6: reads built whole runs in memory on the I/O threads. Exporting a 2e6-sample run
peaked at 1.8 GB RSS; two at once 3.3 GB, and /api/health stalled 7.9 s. Wanted: series and
exports streamed (chunked), a bound on what one response holds, heavy handlers off the I/O
threads.

The run: kanayama-circle at dt = 10 ms for 20,000 s, recording t, x, y, u0 at every tick
(2,000,001 samples, about 9 s to simulate). Then two exports and one CSV series at once while
health is probed every 50 ms; the server's RSS is sampled every 20 ms from /proc.
"""

import http.client
import threading
import time

import harness

RSS_BOUND_MB = 300
P99_BOUND = 1.0  # s


def stream(port, path, outcome):
    """Reads the whole body in 64 KiB pieces, keeping only its size and last bytes."""
    started = time.monotonic()
    conn = http.client.HTTPConnection(harness.LOOPBACK, port, timeout=300)
    try:
        conn.request("GET", path)
        response = conn.getresponse()
        outcome["status"] = response.status
        outcome["chunked"] = response.getheader("Transfer-Encoding", "").lower() == "chunked"
        size, tail = 0, b""
        for _ in range(1 << 20):
            piece = response.read(65536)
            if not piece:
                break
            size += len(piece)
            tail = (tail + piece)[-64:]
        outcome["bytes"] = size
        outcome["tail"] = tail
    except (OSError, http.client.HTTPException) as e:
        outcome["error"] = repr(e)
    finally:
        outcome["seconds"] = time.monotonic() - started
        conn.close()


def main():
    results = harness.Results("export_memory")
    with harness.Server(["--workers", "1"]) as server:
        started = time.monotonic()
        reply = server.submit(harness.preset_body(duration=20000, dt=0.01,
                                                  record={"rate": 0, "channels": ["t", "x", "y", "u0"]}))
        if not results.check("the 2e6-sample run is accepted", reply.status == 201, f"{reply.status} {reply.code}"):
            results.finish()
        run_id = reply.json["id"]
        run = server.wait_run(run_id, timeout=180)
        results.check("it finished with 2,000,001 samples", run and run["status"] == "finished"
                      and run["sample_count"] == 2000001, f"{run and run['status']} {run and run['sample_count']}")
        results.figure(f"2,000,001-sample run stored in {time.monotonic() - started:.1f} s")
        rss_before = server.rss_kb() / 1024

        outcomes = [{}, {}, {}]
        paths = [f"/api/runs/{run_id}/export", f"/api/runs/{run_id}/export", f"/api/runs/{run_id}/series?format=csv"]
        readers = [threading.Thread(target=stream, args=(server.port, path, outcome), daemon=True)
                   for path, outcome in zip(paths, outcomes)]
        peak = [0]
        done = threading.Event()

        def sample_rss():
            for _ in range(100000):
                if done.is_set():
                    return
                peak[0] = max(peak[0], server.rss_kb())
                time.sleep(0.02)

        sampler = threading.Thread(target=sample_rss, daemon=True)
        sampler.start()
        for reader in readers:
            reader.start()
        latencies = []
        deadline = time.monotonic() + 240
        while any(reader.is_alive() for reader in readers) and time.monotonic() < deadline and len(latencies) < 5000:
            latencies.append(server.health_latency(timeout=10))
            time.sleep(0.05)
        for reader in readers:
            reader.join(30)
        done.set()
        sampler.join(5)
        peak_mb = peak[0] / 1024
        probes = len(latencies)
        latencies = harness.corrected_latencies(latencies, 0.05)  # a stall counts for every probe it delayed
        p50, p99, worst = (harness.percentile(latencies, q) for q in (0.5, 0.99, 1.0))
        results.figure(f"two exports + one CSV at once: peak RSS {peak_mb:.0f} MB (before {rss_before:.0f} MB, "
                       f"VmHWM {server.peak_rss_kb() / 1024:.0f} MB); health p50 {p50 * 1000:.0f} ms, "
                       f"p99 {p99 * 1000:.0f} ms, max {worst * 1000:.0f} ms over {probes} probes; " +
                       "; ".join(f"{path.split('/')[-1]}: {o.get('status')} {o.get('bytes', 0) / 1e6:.0f} MB in "
                                 f"{o.get('seconds', 0):.1f} s" for path, o in zip(paths, outcomes)))
        for path, outcome in zip(paths, outcomes):
            label = path.split("/")[-1]
            results.check(f"{label}: 200 and whole", outcome.get("status") == 200 and outcome.get("bytes", 0) > 10e6
                          and "error" not in outcome, f"{outcome.get('status')} {outcome.get('error', '')}")
            results.check(f"{label}: streamed (Transfer-Encoding: chunked)", outcome.get("chunked") is True)
        results.check("the exports end as JSON documents", all(o.get("tail", b"").rstrip().endswith(b"}")
                                                               for o in outcomes[:2]))
        results.check(f"peak RSS under {RSS_BOUND_MB} MB", peak_mb < RSS_BOUND_MB, f"{peak_mb:.0f} MB")
        results.check(f"health p99 under {P99_BOUND:.0f} s", p99 < P99_BOUND, f"{p99 * 1000:.0f} ms")
        results.check("server alive", server.alive())
    results.finish()


if __name__ == "__main__":
    harness.run(main)
