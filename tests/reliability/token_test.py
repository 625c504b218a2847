"""Defect 8: with WMRLAB_TOKEN set, reads were open (every GET answered 200 without the token)
and ?token= worked on REST routes (it ends up in logs and Referer headers). Wanted: the token
on every route but /api/health and the static page, as `Authorization: Bearer`; `?token=` only
on the WebSocket upgrade. The server runs on 127.0.0.1: a token given on loopback is enforced
there too.
"""

import time

import websocket

import harness

TOKEN = "reliability-token-3f9a"


def main():
    results = harness.Results("token")
    with harness.Server(["--workers", "1"], env={"WMRLAB_TOKEN": TOKEN}) as server:
        bearer = {"Authorization": f"Bearer {TOKEN}"}
        created = server.submit(harness.preset_body(duration=0.2), headers=bearer)
        results.check("POST with the bearer token -> 201", created.status == 201, f"{created.status} {created.code}")
        run_id = created.json["id"] if created.status == 201 else 1
        for _ in range(200):  # reads need the token now: poll with it
            reply = server.get(f"/api/runs/{run_id}", headers=bearer)
            if reply.status != 200 or reply.json["status"] not in ("queued", "running"):
                break
            time.sleep(0.05)

        reads = ["/api/runs", f"/api/runs/{run_id}", f"/api/runs/{run_id}/series", f"/api/runs/{run_id}/series?format=csv",
                 f"/api/runs/{run_id}/export", f"/api/runs/{run_id}/events", f"/api/runs/{run_id}/manifest",
                 f"/api/compare?ids={run_id}", "/api/batches", "/api/tunings", "/api/catalog", "/api/presets",
                 "/api/openapi.json", "/api/golden"]
        open_reads = 0
        for path in reads:
            reply = server.get(path)
            refused = reply.status == 401 and reply.code == "unauthorized"
            open_reads += not refused
            results.check(f"GET {path} without the token -> 401 unauthorized", refused, f"{reply.status} {reply.code}")
            if refused:
                results.check(f"GET {path}: error.field is Authorization", reply.error.get("field") == "Authorization",
                              repr(reply.error.get("field")))
            reply = server.get(path, headers=bearer)
            results.check(f"GET {path} with the bearer token -> 200", reply.status == 200, f"{reply.status} {reply.code}")
        results.figure(f"{open_reads} of {len(reads)} reads answered without the token")

        for path in (f"/api/runs?token={TOKEN}", f"/api/runs/{run_id}/export?token={TOKEN}"):
            reply = server.get(path)
            results.check(f"GET {path.split('?')[0]}?token= (REST) -> 401", reply.status == 401, f"{reply.status}")
        reply = server.request("POST", f"/api/runs?token={TOKEN}", harness.preset_body(duration=0.1))
        results.check("POST /api/runs?token= (REST) -> 401", reply.status == 401, f"{reply.status} {reply.code}")
        reply = server.request("DELETE", f"/api/runs/{run_id}", headers={"Authorization": "Bearer wrong"})
        results.check("DELETE with a wrong token -> 401", reply.status == 401, f"{reply.status}")

        reply = server.get("/api/health")
        results.check("GET /api/health without the token -> 200", reply.status == 200, f"{reply.status}")
        reply = server.get("/")
        results.check("GET / (the page) without the token -> 200", reply.status == 200, f"{reply.status}")

        try:
            ws = harness.open_viewer(server, run_id, token=TOKEN)
            frames = harness.read_frames(ws, 3, max_frames=2)
            ws.close()
            results.check("WebSocket with ?token= -> open, hello", bool(frames) and frames[0][1].get("type") == "hello",
                          f"{len(frames)} frames")
        except (websocket.WebSocketException, OSError) as e:
            results.check("WebSocket with ?token= -> open", False, repr(e))
        try:
            ws = harness.open_viewer(server, run_id)
            ws.close()
            results.check("WebSocket without the token refused", False, "101")
        except websocket.WebSocketBadStatusException as e:
            results.check("WebSocket without the token refused 401", e.status_code == 401, f"{e.status_code}")
        except (websocket.WebSocketException, OSError) as e:
            results.check("WebSocket without the token refused", True, repr(e))
    results.finish()


if __name__ == "__main__":
    harness.run(main)
