"""Defect 5: no connection cap. Under `ulimit -n 1024`, 1,100 idle viewers held every fd, health
never answered, and accept failures logged 10 lines a second. Wanted: connections capped globally
and per client address (503 too_many_connections, JSON), viewers capped per run (503
too_many_viewers), and an accept loop that backs off.

The server runs with --max-connections 64 --max-connections-per-client 16
--max-viewers-per-run 4 and RLIMIT_NOFILE 256; clients bind distinct loopback source addresses
(127.0.0.2, ...) to be distinct clients.
"""

import socket
import time

import websocket

import harness

NOFILE = 256


def connect_from(port, source, timeout=3):
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.settimeout(timeout)
    sock.bind((source, 0))
    sock.connect((harness.LOOPBACK, port))
    return sock


def ask_health(port, source, timeout=3):
    """(status, error code) of a health request from `source`; (None, reason) without an answer."""
    try:
        sock = connect_from(port, source, timeout)
    except OSError as e:
        return None, f"connect: {e.__class__.__name__}"
    try:
        sock.sendall(f"GET /api/health HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nConnection: close\r\n\r\n".encode())
        data = b""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and len(data) < 65536:
            try:
                chunk = sock.recv(65536)
            except socket.timeout:
                break
            except OSError:
                break
            if not chunk:
                break
            data += chunk
        status, _, body = harness.parse_raw_response(data)
        if status is None:
            return None, "no answer"
        return status, harness.Reply(status, {}, body).code
    except OSError as e:
        return None, e.__class__.__name__
    finally:
        sock.close()


def raw_upgrade_body(port, run_id, timeout=3):
    """The body of the answer to a WebSocket upgrade of /ws/runs/RUN, sent by hand."""
    sock = connect_from(port, "127.0.0.1", timeout)
    try:
        sock.sendall((f"GET /ws/runs/{run_id} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\n"
                      "Connection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
                      "Sec-WebSocket-Version: 13\r\n\r\n").encode())
        data = b""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and len(data) < 65536:
            try:
                chunk = sock.recv(65536)
            except OSError:
                break
            if not chunk:
                break
            data += chunk
        return harness.parse_raw_response(data)[2] or b""
    finally:
        sock.close()


def hold(port, sources, per_source):
    held = []
    for source in sources:
        for _ in range(per_source):
            try:
                held.append(connect_from(port, source))
            except OSError:
                pass
    time.sleep(0.3)  # the server accepts them
    return held


def release(sockets):
    for sock in sockets:
        try:
            sock.close()
        except OSError:
            pass


def main():
    results = harness.Results("connection_cap")
    caps = ["--max-connections", "64", "--max-connections-per-client", "16", "--max-viewers-per-run", "4"]
    with harness.start_server(results, ["--workers", "1"], caps, nofile=NOFILE) as server:
        port = server.port
        time.sleep(0.2)
        baseline = server.socket_count()

        held = hold(port, ["127.0.0.2"], 16)
        status, code = ask_health(port, "127.0.0.2")
        results.check("17th connection from one client -> 503 too_many_connections",
                      status == 503 and code == "too_many_connections", f"{status} {code}")
        status, code = ask_health(port, "127.0.0.1")
        results.check("another client is still served", status == 200, f"{status} {code}")
        held += hold(port, ["127.0.0.3", "127.0.0.4", "127.0.0.5"], 16)
        status, code = ask_health(port, "127.0.0.6")
        results.check("beyond 64 connections in all -> 503 too_many_connections",
                      status == 503 and code == "too_many_connections", f"{status} {code}")
        release(held)
        time.sleep(0.5)

        run = server.submit(harness.preset_body(duration=120, realtime_factor=1))
        run_id = run.json["id"]
        server.wait_run(run_id, statuses=("running",), timeout=10)
        viewers = []
        for _ in range(4):
            try:
                viewers.append(harness.open_viewer(server, run_id))
            except (websocket.WebSocketException, OSError) as e:
                results.check("viewer within the cap opens", False, repr(e))
        results.check("4 viewers within the per-run cap open", len(viewers) == 4, f"{len(viewers)} open")
        # A viewer counts once the server has joined it, just after its 101 (an upgrade that
        # slips in before that gets an error frame and a close instead of the 503, see
        # server/api/run_viewer.cc): each viewer's first frame says it is joined.
        for viewer in viewers:
            try:
                viewer.recv()
            except (websocket.WebSocketException, OSError) as e:
                results.check("a viewer within the cap gets its first frame", False, repr(e))
        try:
            extra = harness.open_viewer(server, run_id)
            extra.close()
            results.check("5th viewer of one run -> 503 too_many_viewers", False, "101")
        except websocket.WebSocketBadStatusException as e:
            results.check("5th viewer of one run -> 503", e.status_code == 503, f"{e.status_code}")
            # python3-websocket 1.2 (Debian 12) keeps no body of a refused upgrade: ask again by hand.
            body = getattr(e, "resp_body", None) or raw_upgrade_body(port, run_id)
            results.check("... with code too_many_viewers", b"too_many_viewers" in body, repr(body[:120]))
        except (websocket.WebSocketException, OSError) as e:
            results.check("5th viewer of one run -> 503 too_many_viewers", False, repr(e))
        for ws in viewers:
            ws.close()
        server.post(f"/api/runs/{run_id}/stop")

        # A flood past the fd limit from 20 clients (15 each: within the per-client cap).
        lines_before = len(server.output())
        flood = hold(port, [f"127.0.1.{i}" for i in range(1, 21)], 15)
        answered, probes, latencies = 0, 14, []
        for _ in range(probes):
            started = time.monotonic()
            status, code = ask_health(port, "127.0.0.1", timeout=3)
            latencies.append(time.monotonic() - started)
            answered += status in (200, 503)
        time.sleep(1)
        log_lines = len(server.output()) - lines_before
        results.figure(f"{len(flood)} connections held (RLIMIT_NOFILE {NOFILE}): {answered} of {probes} health probes "
                       f"answered, p99 {harness.percentile(latencies, 0.99) * 1000:.0f} ms; {log_lines} log lines")
        results.check("every health probe answered during the flood (200 or 503)", answered == probes,
                      f"{answered} of {probes}")
        results.check("the accept loop backs off (fewer than 30 log lines)", log_lines < 30, f"{log_lines} lines")
        release(flood)
        deadline = time.monotonic() + 10
        count = server.socket_count()
        while time.monotonic() < deadline and abs(count - baseline) > 2:
            time.sleep(0.2)
            count = server.socket_count()
        results.check("socket count back to baseline +-2 (the store's pooled read connections are not sockets)", abs(count - baseline) <= 2, f"{baseline} -> {count}")
        status, code = ask_health(port, "127.0.0.1")
        results.check("health 200 after the flood", status == 200, f"{status} {code}")
        results.check("server alive", server.alive())
    results.finish()


if __name__ == "__main__":
    harness.run(main)
