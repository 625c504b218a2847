"""Defect 4: DNS rebinding. A page on evil.example that rebinds its name to 127.0.0.1 sends
`Host: evil.example:P` and `Origin: http://evil.example:P`, which used to pass the Origin == Host
check. The Host must be on an allowlist (127.0.0.1:P, localhost:P, [::1]:P and --allowed-host
names): others get 421 misdirected_host on every route and on the WebSocket upgrade; the Origin
is compared against the same list with its scheme (403 cross_origin); a body needs
Content-Type: application/json (415 unsupported_media_type); the page may not be framed.
"""

import base64
import os

import harness


def upgrade(port, host, origin=None, path="/ws/runs/1"):
    """A raw WebSocket handshake; returns (status, body)."""
    key = base64.b64encode(os.urandom(16)).decode()
    lines = [f"GET {path} HTTP/1.1", f"Host: {host}", "Upgrade: websocket", "Connection: Upgrade",
             f"Sec-WebSocket-Key: {key}", "Sec-WebSocket-Version: 13"]
    if origin:
        lines.append(f"Origin: {origin}")
    data = harness.raw_exchange(port, ("\r\n".join(lines) + "\r\n\r\n").encode(), timeout=5)
    if data.startswith(b"HTTP/1.1 101"):
        return 101, b""
    status, _, body = harness.parse_raw_response(data)
    return status, body


def main():
    results = harness.Results("host_allowlist")
    with harness.start_server(results, ["--workers", "1"], ["--allowed-host", "lab.example"],
                              env={"WMRLAB_ALLOWED_HOSTS": "lab-env.example"}) as server:
        port = server.port
        run = server.submit(harness.preset_body(duration=0.2))
        run_id = run.json["id"] if run.status == 201 else 1
        server.wait_run(run_id)
        evil = {"Host": f"evil.example:{port}", "Origin": f"http://evil.example:{port}"}
        probes = [
            ("GET /api/runs", "GET", "/api/runs", None),
            ("GET /api/runs/{id}", "GET", f"/api/runs/{run_id}", None),
            ("GET series", "GET", f"/api/runs/{run_id}/series", None),
            ("GET /", "GET", "/", None),
            ("POST /api/runs", "POST", "/api/runs", harness.preset_body(duration=0.1)),
            ("PATCH params", "PATCH", f"/api/runs/{run_id}/params", {"params": {"k1": 2}}),
            ("POST batch", "POST", "/api/batches",
             {"name": "b", "base": {"preset": "kanayama-circle", "overrides": {"/duration": 0.1}},
              "seeds": {"first": 1, "count": 3}}),
            ("DELETE run", "DELETE", f"/api/runs/{run_id}", None),
        ]
        refused = 0
        for label, method, path, body in probes:
            for headers in (evil, {"Host": f"evil.example:{port}"}):
                reply = server.request(method, path, body, headers=headers)
                ok = reply.status == 421 and reply.code == "misdirected_host" and reply.error.get("field") == "Host"
                refused += ok
                results.check(f"{label} with Host evil.example ({'with' if 'Origin' in headers else 'no'} Origin)"
                              " -> 421 misdirected_host, field Host", ok,
                              f"{reply.status} {reply.code} field={reply.error.get('field')!r}")
        results.check("the run survived the DELETE attempts", server.run(run_id) is not None)
        results.figure(f"{refused} of {2 * len(probes)} rebinding requests refused with 421")
        if server.run(run_id) is None:  # deleted by the attack (today's code): a new one for the checks below
            run_id = server.submit(harness.preset_body(duration=0.2)).json["id"]
            server.wait_run(run_id)
        status, _ = upgrade(port, f"evil.example:{port}", f"http://evil.example:{port}", f"/ws/runs/{run_id}")
        results.check("WebSocket upgrade with Host evil.example -> 421", status == 421, f"got {status}")

        for host in (f"127.0.0.1:{port}", f"localhost:{port}", f"[::1]:{port}", f"lab.example:{port}"):
            reply = server.get("/api/runs", headers={"Host": host})
            results.check(f"Host {host} allowed", reply.status == 200, f"{reply.status} {reply.code}")
        # The command line wins over the environment, for this list as for every option: the
        # names of --allowed-host replace those of WMRLAB_ALLOWED_HOSTS.
        reply = server.get("/api/runs", headers={"Host": f"lab-env.example:{port}"})
        results.check("Host lab-env.example (env only, replaced by --allowed-host) -> 421", reply.status == 421,
                      f"{reply.status} {reply.code}")
        status, _ = upgrade(port, f"127.0.0.1:{port}", f"http://127.0.0.1:{port}", f"/ws/runs/{run_id}")
        results.check("WebSocket upgrade from the own origin -> 101", status == 101, f"got {status}")

        own = {"Host": f"127.0.0.1:{port}"}
        for origin in (f"http://evil.example:{port}", f"https://127.0.0.1:{port}", "null", f"http://127.0.0.1:{port + 1}"):
            reply = server.submit(harness.preset_body(duration=0.1), headers={**own, "Origin": origin})
            results.check(f"POST with Origin {origin} -> 403 cross_origin, field Origin",
                          reply.status == 403 and reply.code == "cross_origin" and reply.error.get("field") == "Origin",
                          f"{reply.status} {reply.code} field={reply.error.get('field')!r}")
        status, _ = upgrade(port, f"127.0.0.1:{port}", f"http://evil.example:{port}", f"/ws/runs/{run_id}")
        results.check("WebSocket upgrade with a foreign Origin -> 403", status == 403, f"got {status}")
        reply = server.submit(harness.preset_body(duration=0.1), headers={**own, "Origin": f"http://localhost:{port}"})
        results.check("POST with Origin http://localhost:P -> 201", reply.status == 201, f"{reply.status} {reply.code}")

        for content_type in (None, "text/plain", "application/x-www-form-urlencoded", "multipart/form-data; boundary=x"):
            reply = server.request("POST", "/api/runs", harness.preset_body(duration=0.1), content_type=content_type)
            results.check(f"POST with Content-Type {content_type} -> 415 unsupported_media_type, field Content-Type",
                          reply.status == 415 and reply.code == "unsupported_media_type"
                          and reply.error.get("field") == "Content-Type",
                          f"{reply.status} {reply.code} field={reply.error.get('field')!r}")
        reply = server.request("POST", "/api/runs", harness.preset_body(duration=0.1),
                               content_type="application/json; charset=utf-8")
        results.check("POST with application/json; charset=utf-8 -> 201", reply.status == 201, f"{reply.status}")

        page = server.get("/")
        results.check("the page is served", page.status == 200, f"{page.status}")
        results.check("X-Frame-Options: DENY", page.headers.get("x-frame-options", "").upper() == "DENY",
                      repr(page.headers.get("x-frame-options")))
        results.check("CSP frame-ancestors 'none'",
                      "frame-ancestors 'none'" in page.headers.get("content-security-policy", ""),
                      repr(page.headers.get("content-security-policy")))
    results.finish()


if __name__ == "__main__":
    harness.run(main)
