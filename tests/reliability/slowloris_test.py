"""Slow clients (slowloris): 96 connections from four loopback addresses (127.0.0.2-5, 24 each,
within the default per-client cap) send their headers a byte at a time for about 10 s, others
open and never send. Health probes from 127.0.0.1 must all answer, with their p99 latency under
1 s. The figure says how many slow connections the server cut.
"""

import socket
import threading
import time

import harness

SOURCES = ["127.0.0.2", "127.0.0.3", "127.0.0.4", "127.0.0.5"]
PER_SOURCE = 24
DURATION = 10.0  # s of dripping
P99_BOUND = 1.0  # s


def slow_client(port, source, stats, stop, silent):
    try:
        sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        sock.settimeout(5)
        sock.bind((source, 0))
        sock.connect((harness.LOOPBACK, port))
    except OSError:
        stats["connect_failures"] += 1
        return
    request = b"GET /api/health HTTP/1.1\r\nHost: 127.0.0.1:" + str(port).encode() + b"\r\n" + b"X-Slow: " + b"a" * 4000
    try:
        for i in range(len(request)):
            if stop.is_set():
                break
            if not silent:
                sock.sendall(request[i:i + 1])
            stop.wait(0.1)
        stats["survived"] += 1
    except OSError:
        stats["cut"] += 1  # the server closed it: fine
    finally:
        sock.close()


def main():
    results = harness.Results("slowloris")
    with harness.Server(["--workers", "1"]) as server:
        stats = {"connect_failures": 0, "survived": 0, "cut": 0}
        stop = threading.Event()
        threads = [threading.Thread(target=slow_client, args=(server.port, source, stats, stop, i % 4 == 3), daemon=True)
                   for source in SOURCES for i in range(PER_SOURCE)]
        for thread in threads:
            thread.start()
        time.sleep(1)
        latencies = []
        failed = 0
        deadline = time.monotonic() + DURATION
        while time.monotonic() < deadline and len(latencies) < 1000:
            latency = server.health_latency(timeout=5)
            latencies.append(latency)
            failed += latency > 5
            time.sleep(0.05)
        stop.set()
        for thread in threads:
            thread.join(10)
        probes = len(latencies)
        latencies = harness.corrected_latencies(latencies, 0.05)  # a stall counts for every probe it delayed
        p50, p99, worst = (harness.percentile(latencies, q) for q in (0.5, 0.99, 1.0))
        results.figure(f"{len(threads)} slow connections: health p50 {p50 * 1000:.1f} ms, p99 {p99 * 1000:.1f} ms, "
                       f"max {worst * 1000:.1f} ms over {probes} probes, {failed} failed; "
                       f"slow clients cut by the server {stats['cut']}, held to the end {stats['survived']}, "
                       f"connect failures {stats['connect_failures']}")
        results.check("every health probe answered", failed == 0, f"{failed} of {probes} failed")
        results.check(f"health p99 under {P99_BOUND:.0f} s", p99 < P99_BOUND, f"{p99 * 1000:.1f} ms")
        results.check("server alive", server.alive())
    results.finish()


if __name__ == "__main__":
    harness.run(main)
