"""Defect 9: non-finite values of diverged runs came out as bare JSON null in metrics, series,
export and WebSocket history. Wanted: such a value is the string "NaN", "Infinity" or
"-Infinity", never a null where a number is promised. (A metric `settling_time` of null, "never
settled", is the one null the metrics document.)

The run: an open-loop command of 1e300 rad/s at t = 0.5 s, which diverges with an infinite effort.
"""

import json

import harness

NON_FINITE = {"NaN", "Infinity", "-Infinity"}
DIVERGING = {"preset": "kanayama-circle",
             "overrides": {"/duration": 1,
                           "/controller": {"type": "open-loop",
                                           "params": {"commands": [[0, 0.1, 0], [0.5, 1e300, 0]]}}}}


def metric_nulls(metrics, path="/metrics"):
    """Pointers of null metric leaves (settling_time excepted)."""
    found = []
    if isinstance(metrics, dict):
        for key, value in metrics.items():
            if value is None and key != "settling_time":
                found.append(f"{path}/{key}")
            else:
                found.extend(metric_nulls(value, f"{path}/{key}"))
    elif isinstance(metrics, list):
        for i, value in enumerate(metrics):
            found.extend(metric_nulls(value, f"{path}/{i}"))
    return found


def non_finite_strings(value):
    if isinstance(value, str):
        return 1 if value in NON_FINITE else 0
    if isinstance(value, dict):
        return sum(non_finite_strings(v) for v in value.values())
    if isinstance(value, list):
        return sum(non_finite_strings(v) for v in value)
    return 0


def main():
    results = harness.Results("nonfinite")
    with harness.Server(["--workers", "1"]) as server:
        reply = server.submit(DIVERGING)
        results.check("the diverging run is accepted", reply.status == 201, f"{reply.status} {reply.code}")
        if reply.status != 201:
            results.finish()
        run_id = reply.json["id"]
        run = server.wait_run(run_id, timeout=60)
        results.check("it ended diverged", run and run["status"] == "diverged", repr(run and run["status"]))

        documents = {
            "GET /api/runs/{id} metrics": (run or {}).get("metrics"),
            "export": server.get(f"/api/runs/{run_id}/export").json,
            "series": server.get(f"/api/runs/{run_id}/series").json,
            "compare": server.get(f"/api/compare?ids={run_id}").json,
        }
        ws = harness.open_viewer(server, run_id)
        frames = harness.read_frames(ws, 5, max_frames=5)
        ws.close()
        for _, frame in frames:
            documents[f"WebSocket {frame.get('type')} frame"] = frame
        total_nulls = 0
        total_strings = 0
        for label, document in documents.items():
            if document is None:
                results.check(f"{label}: parses as JSON", False)
                continue
            nulls = harness.find_bare_null_numbers(document)
            metrics = document
            if isinstance(document, dict) and "run" in document and isinstance(document["run"], dict):
                metrics = document["run"].get("metrics")
            elif isinstance(document, dict) and "metrics" in document:
                metrics = document["metrics"]
            nulls += metric_nulls(metrics) if label != "compare" else []
            total_nulls += len(nulls)
            total_strings += non_finite_strings(document)
            results.check(f"{label}: no bare null where a number is promised", not nulls, ", ".join(nulls[:5]))
        results.check("the infinite effort is written as a string", total_strings > 0,
                      f"{total_strings} NaN/Infinity strings")
        results.figure(f"{total_nulls} bare nulls and {total_strings} NaN/Infinity strings over "
                       f"{len(documents)} documents")
        text = server.get(f"/api/runs/{run_id}/export").body.decode()
        results.check("export is strict JSON (no bare NaN/Infinity tokens)",
                      _strict_json(text), "json.loads with parse_constant refused")
    results.finish()


def _strict_json(text):
    def refuse(name):
        raise ValueError(name)

    try:
        json.loads(text, parse_constant=refuse)
        return True
    except ValueError:
        return False


if __name__ == "__main__":
    harness.run(main)
