"""Defect 10, the smaller ones: the viewer rate drifted (asked 50 Hz, got 34.5 Hz); batch names
accepted CR/LF; CSV cells starting with = + - @ were not neutralised; comparing a batch of more
than 500 members failed with field "ids"; error.field was a JSON Pointer in only some bad-request
answers. (The final status frame on SIGTERM is in sigterm_test.py.)
"""

import time

import harness

FORMULAS = ["=1+2", "+1+2", "-1+2", "@SUM(A1)"]


def viewer_rate(results, server):
    reply = server.submit(harness.preset_body(duration=60, realtime_factor=1))
    if not results.check("a realtime run for the viewer", reply.status == 201, f"{reply.status}"):
        return
    run_id = reply.json["id"]
    server.wait_run(run_id, statuses=("running",), timeout=10)
    ws = harness.open_viewer(server, run_id, rate=50)
    frames = harness.read_frames(ws, 4.0, max_frames=2000)
    ws.close()
    server.post(f"/api/runs/{run_id}/stop")
    samples = [(arrival, frame["t"]) for arrival, frame in frames if frame.get("type") == "sample"]
    if not results.check("sample frames arrived", len(samples) >= 20, f"{len(samples)} frames"):
        return
    # Simulated time is wall time at realtime_factor 1 and does not suffer from our own scheduling.
    sim_span = samples[-1][1] - samples[0][1]
    rate = (len(samples) - 1) / sim_span if sim_span > 0 else 0
    wall_span = samples[-1][0] - samples[0][0]
    results.figure(f"viewer asked 50 Hz: {len(samples)} frames over {sim_span:.2f} simulated s = {rate:.1f} Hz "
                   f"({(len(samples) - 1) / wall_span:.1f} Hz by arrival)")
    results.check("viewer rate within 10 % of 50 Hz", 45 <= rate <= 55, f"{rate:.1f} Hz")


def batch_names(results, server):
    for name in ("line\nbreak", "carriage\rreturn", "both\r\nX-Injected: 1"):
        reply = server.post("/api/batches", {"name": name, "base": {"preset": "kanayama-circle",
                                                                    "overrides": {"/duration": 0.1}},
                                             "seeds": {"first": 1, "count": 1}})
        results.check(f"batch name {name!r} refused 400 at /name",
                      reply.status == 400 and (reply.error.get("field") == "/name"
                                               or any(i.get("pointer") == "/name" for i in reply.error.get("issues", []))),
                      f"{reply.status} field={reply.error.get('field')!r}")


def csv_cells(results, server):
    ids = []
    for formula in FORMULAS:
        reply = server.submit({"preset": "kanayama-circle", "overrides": {"/duration": 0.1, "/name": formula}})
        if reply.status == 201:
            ids.append(reply.json["id"])
    for run_id in ids:
        server.wait_run(run_id, timeout=30)
    reply = server.get("/api/compare?ids=" + ",".join(map(str, ids)) + "&format=csv")
    results.check("compare csv answers", reply.status == 200, f"{reply.status} {reply.code}")
    text = reply.body.decode("utf-8", "replace")
    cells = [cell.strip('"') for line in text.splitlines()[1:] for cell in line.split(",")]
    dangerous = [cell for cell in cells if cell[:1] in ("=", "+", "@") or (cell[:1] == "-" and not _number(cell))]
    neutralised = [formula for formula in FORMULAS if ("'" + formula) in text]
    results.figure(f"compare csv: {len(dangerous)} cells start with = + - @, "
                   f"{len(neutralised)} of {len(FORMULAS)} names prefixed with '")
    results.check("no csv cell starts with = + - @ (text)", not dangerous, repr(dangerous[:4]))
    results.check("formula names are prefixed with a single quote", len(neutralised) == len(FORMULAS),
                  repr(neutralised))


def _number(text):
    try:
        float(text)
        return True
    except ValueError:
        return False


def compare_big_batch(results, server):
    reply = server.post("/api/batches", {"name": "six hundred", "base": {"preset": "kanayama-circle",
                                                                        "overrides": {"/duration": 0.02}},
                                         "seeds": {"first": 1, "count": 600}})
    if not results.check("a 600-member batch is accepted", reply.status == 201, f"{reply.status} {reply.code}"):
        return
    batch_id = reply.json["id"]
    deadline = time.monotonic() + 120
    batch = None
    while time.monotonic() < deadline:
        batch = server.get(f"/api/batches/{batch_id}?members=0").json
        if batch and batch.get("status") != "running":
            break
        time.sleep(0.25)
    results.check("the batch finished", batch and batch.get("status") == "finished", repr(batch and batch.get("status")))
    # The comparison of a large batch is paged (docs/research-api.md): follow the pages.
    ids, statuses, total, offset = set(), [], None, 0
    for _ in range(10):
        reply = server.get(f"/api/compare?batch={batch_id}&metrics=/effort&offset={offset}")
        statuses.append(reply.status)
        if reply.status != 200 or not reply.json:
            break
        page_runs = reply.json.get("runs", [])
        ids.update(run["id"] for run in page_runs)
        total = (reply.json.get("page") or {}).get("total")
        offset += len(page_runs)
        if not page_runs or total is None or offset >= total:
            break
    results.figure(f"compare of a 600-member batch: HTTP {sorted(set(statuses))}, {len(ids)} distinct runs over "
                   f"{len(statuses)} pages (page.total {total})")
    results.check("compare of a 600-member batch -> every page 200, 600 runs in all", set(statuses) == {200}
                  and len(ids) == 600 and total == 600, f"{statuses} {len(ids)} {total}")


def error_fields(results, server):
    """(label, method, target, body, expected field or a predicate)."""
    pointer = lambda field: isinstance(field, str) and field.startswith("/")  # noqa: E731
    cases = [
        ("bad limit", "GET", "/api/runs?limit=abc", None, "limit"),
        ("unknown query parameter", "GET", "/api/runs?bogus=1", None, "bogus"),
        ("bad status filter", "GET", "/api/runs?status=nope", None, "status"),
        ("bad run id", "GET", "/api/runs/abc", None, "id"),
        ("missing run", "GET", "/api/runs/999999", None, "id"),
        ("bad series format", "GET", "/api/runs/1/series?format=xml", None, "format"),
        ("bad max_points", "GET", "/api/runs/1/series?max_points=1", None, "max_points"),
        ("empty compare ids", "GET", "/api/compare?ids=", None, "ids"),
        ("missing preset", "GET", "/api/presets/nope", None, "name"),
        ("body not JSON", "POST", "/api/runs", "not json", ""),
        ("body an array", "POST", "/api/runs", [], ""),
        ("preset not a string", "POST", "/api/runs", {"preset": 5}, "/preset"),
        ("unknown field beside preset", "POST", "/api/runs", {"preset": "kanayama-circle", "x": 1}, "/x"),
        ("bad override value", "POST", "/api/runs", {"preset": "kanayama-circle", "overrides": {"/duration": -1}},
         pointer),
        ("bad override key", "POST", "/api/runs", {"preset": "kanayama-circle", "overrides": {"duration": 1}},
         pointer),
        ("scenario problem", "POST", "/api/runs", {**harness.load_preset("kanayama-circle"), "dt": -1}, "/dt"),
        ("batch without base", "POST", "/api/batches", {"name": "b"}, pointer),
        ("tuning without gains", "POST", "/api/tunings", {"name": "t", "base": {"preset": "kanayama-circle"}}, pointer),
        ("params not an object", "PATCH", "/api/runs/1/params", {"params": 1}, "/params"),
        ("method not allowed", "PUT", "/api/runs", None, "method"),
        ("no such route", "GET", "/api/nope", None, "target"),
        ("bad percent escape", "GET", "/api/runs/%zz", None, "target"),
        ("websocket path without upgrade", "GET", "/ws/runs/1", None, lambda f: f in ("Upgrade", "Connection", "target")),
    ]
    consistent = 0
    for label, method, target, body, expected in cases:
        reply = server.request(method, target, body)
        field = reply.error.get("field", "<missing>")
        ok = reply.status is not None and 400 <= reply.status < 500 and (
            expected(field) if callable(expected) else field == expected)
        consistent += ok
        wanted = "a pointer" if expected is pointer else "as the rule says" if callable(expected) else repr(expected)
        results.check(f"{label}: error.field {wanted}", ok,
                      f"{reply.status} {reply.code} field={field!r}")
    raw = harness.raw_exchange(server.port, b"GARBAGE\r\n\r\n")
    status, _, body = harness.parse_raw_response(raw)
    reply = harness.Reply(status, {}, body)
    field = reply.error.get("field", "<missing>")
    ok = status == 400 and field in ("method", "target")
    consistent += ok
    results.check("malformed request line: 400, error.field method or target", ok, f"{status} field={field!r}")
    results.figure(f"error.field follows the rule in {consistent} of {len(cases) + 1} bad requests")


def main():
    results = harness.Results("smaller_defects")
    with harness.Server(["--workers", "2"]) as server:
        server.wait_run(server.submit(harness.preset_body(duration=0.1)).json["id"])  # run 1 for the cases above
        error_fields(results, server)
        batch_names(results, server)
        csv_cells(results, server)
        viewer_rate(results, server)
        compare_big_batch(results, server)
        results.check("server alive", server.alive())
    results.finish()


if __name__ == "__main__":
    harness.run(main)
