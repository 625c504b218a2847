"""1,000 connect-drop cycles: connections closed at once, after half a request line, after
headers without the body, after a whole request without reading the answer, and reset (RST)
with a request in flight. The server's socket count (sockets in /proc/PID/fd; the store's
bounded pool of read connections is not counted) must come back to its baseline (within 2) and
health must answer throughout.
"""

import socket
import threading
import struct
import time

import harness

CYCLES = 1000


def drop(port, kind):
    sock = socket.create_connection((harness.LOOPBACK, port), timeout=5)
    try:
        if kind == 1:
            sock.sendall(b"GET /api/hea")
        elif kind == 2:
            sock.sendall(b"POST /api/runs HTTP/1.1\r\nHost: 127.0.0.1:" + str(port).encode() + b"\r\nContent-Type: application/json\r\n"
                         b"Content-Length: 100\r\n\r\n{\"pre")
        elif kind == 3:
            sock.sendall(b"GET /api/runs HTTP/1.1\r\nHost: 127.0.0.1:" + str(port).encode() + b"\r\n\r\n")
        elif kind == 4:
            sock.sendall(b"GET /api/health HTTP/1.1\r\nHost: 127.0.0.1:" + str(port).encode() + b"\r\n\r\n")
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))  # close = RST
        elif kind == 5:
            sock.sendall(b"GET /ws/runs/1 HTTP/1.1\r\nHost: 127.0.0.1:" + str(port).encode() + b"\r\nUpgrade: websocket\r\n"
                         b"Connection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
                         b"Sec-WebSocket-Version: 13\r\n\r\n")
    finally:
        sock.close()


def settled_socket_count(server, baseline, seconds=10):
    """Polls until the count is within 2 of the baseline (closing sockets take a moment)."""
    deadline = time.monotonic() + seconds
    count = server.socket_count()
    while time.monotonic() < deadline and abs(count - baseline) > 2:
        time.sleep(0.1)
        count = server.socket_count()
    return count


def main():
    results = harness.Results("connect_drop")
    with harness.Server(["--workers", "1"]) as server:
        run = server.submit(harness.preset_body(duration=0.1))
        server.wait_run(run.json["id"])
        results.check("health before", server.get("/api/health").status == 200)
        # Warm-up: each thread that reads the store (the request threads, and the I/O threads that
        # send a stored run to a viewer) opens its read connection (db + wal) on its first read
        # and keeps it; bounded by the thread count, not leaks, so they belong in the baseline.
        def warm_up():
            for _ in range(4):
                server.get("/api/runs")
                try:
                    harness.open_viewer(server, run.json["id"]).close()
                except Exception:  # the viewer is only a warm-up
                    pass
        # Concurrently, so that every thread gets a request (sequential ones all go to the first).
        warmers = [threading.Thread(target=warm_up) for _ in range(6)]
        for thread in warmers:
            thread.start()
        for thread in warmers:
            thread.join(timeout=30)
        time.sleep(0.3)
        baseline = server.socket_count()
        failures = 0
        peak = baseline
        started = time.monotonic()
        for i in range(CYCLES):
            try:
                drop(server.port, i % 6)
            except OSError:
                failures += 1
            if i % 100 == 99:
                peak = max(peak, server.socket_count())
                if server.get("/api/health", timeout=10).status != 200:
                    failures += 1
        elapsed = time.monotonic() - started
        after = settled_socket_count(server, baseline)
        results.figure(f"{CYCLES} connect-drop cycles in {elapsed:.1f} s: sockets {baseline} before, peak {peak}, "
                       f"{after} after; {failures} connect or health failures")
        results.check("every connect and health probe succeeded", failures == 0, f"{failures} failures")
        results.check("socket count back to baseline +-2", abs(after - baseline) <= 2, f"{baseline} -> {after}")
        results.check("health after", server.get("/api/health").status == 200)
        results.check("server alive", server.alive())
    results.finish()


if __name__ == "__main__":
    harness.run(main)
