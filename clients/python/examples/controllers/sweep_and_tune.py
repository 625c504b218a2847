"""A 50-member sweep and a 20-trial NLopt tuning of the Python Kanayama law's k2 through the
server, shown in compare next to a built-in `kanayama` run (issue 15's second done-when point).

The server must be able to start the law by itself (one process per member), under a name the
operator allowlisted:

    PYTHONPATH=$PWD/clients/python wmrlab serve --workers 2 --allow-controller-command \\
        kanayama_py="/usr/bin/python3 -m wmrlab.serve_controller kanayama:Kanayama --path $PWD/clients/python/examples/controllers"
    /usr/bin/python3 clients/python/examples/controllers/sweep_and_tune.py --url http://127.0.0.1:8080

Prints the sweep's best and worst members, the tuning's best k2 and improvement, and the
compare table (GET /api/compare?ids=...) of the built-in run, the sweep's best member and the
tuned run; the last line is JSON.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the package, without pip

import wmrlab  # noqa: E402

K2 = "/controller/params/parameters/k2"
ITAE = "/errors/position_error/itae"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--url", default="http://127.0.0.1:8080")
    parser.add_argument("--token", default=None)
    parser.add_argument("--command", default="kanayama_py", help="the allowlisted NAME (default %(default)s)")
    parser.add_argument("--duration", type=float, default=10.0, help="s of each run (default %(default)s)")
    parser.add_argument("--members", type=int, default=50)
    parser.add_argument("--trials", type=int, default=20)
    args = parser.parse_args()
    client = wmrlab.Client(args.url, args.token, timeout=60)

    external = {"type": "external", "params": {"period": 0.01, "command": args.command, "parameters": {"k2": 4.0}}}
    base = {"preset": "kanayama-circle", "overrides": {"/duration": args.duration, "/controller": external}}
    builtin = client.run("kanayama-circle", {"/duration": args.duration}, name="built-in kanayama")

    sweep = client.batch({"name": f"py kanayama k2 sweep ({args.members})", "base": base, "mode": "grid",
                          "parameters": [{"pointer": K2, "min": 0.5, "max": 20, "steps": args.members}]},
                         progress=False)
    statuses = sweep.statuses
    members = [m for m in sweep.members() if m.get("run_id") is not None]
    scored = []
    for member in members:
        run = client.get_run(member["run_id"])
        value = run.metrics.get("errors", {}).get("position_error", {}).get("itae")
        scored.append((value if isinstance(value, (int, float)) else math.inf, member["values"][K2], run.id))
    scored.sort()
    print(f"sweep {sweep.id}: {len(members)} members, statuses {statuses}")
    print(f"  best  k2 = {scored[0][1]:.4g} 1/m²: position error ITAE {scored[0][0]:.6g} m·s² (run {scored[0][2]})")
    print(f"  worst k2 = {scored[-1][1]:.4g} 1/m²: position error ITAE {scored[-1][0]:.6g} m·s² (run {scored[-1][2]})")

    tuning = client.tune({"name": f"py kanayama k2 tuning ({args.trials})", "base": base,
                          "gains": [{"pointer": K2, "min": 0.5, "max": 20}],
                          "objective": {"terms": [{"metric": ITAE, "weight": 1}]},
                          "algorithm": "bobyqa", "budget": {"trials": args.trials}, "seed": 1}, progress=False)
    best = tuning.best or {}
    trials = tuning.trials
    print(f"tuning {tuning.id}: {tuning.status}, {len(trials)} trials, best k2 = {best.get('gains', {}).get(K2)} 1/m², "
          f"objective {best.get('objective')} m·s² (improvement {tuning.improvement})")
    tuned = tuning.apply()

    ids = [builtin.id, scored[0][2], tuned.id]
    compare = client._transport.json("GET", "/api/compare", {"ids": ids, "metrics": [ITAE, "/errors/position_error/rms"]})
    print(f"GET /api/compare?ids={','.join(map(str, ids))}")
    for index, run in enumerate(compare["runs"]):
        values = [m["values"][index] for m in compare["metrics"]]
        print(f"  run {run['id']:5} {run['controller'] or '':10} {run['name'][:40]:40} "
              + "  ".join(f"{m['pointer']} = {v:.6g}" for m, v in zip(compare["metrics"], values)))
    summary = {"sweep": {"id": sweep.id, "members": len(members), "statuses": statuses,
                         "best_k2": scored[0][1], "best_itae": scored[0][0]},
               "tuning": {"id": tuning.id, "status": tuning.status, "trials": len(trials),
                          "best_k2": best.get("gains", {}).get(K2), "best_objective": best.get("objective"),
                          "improvement": tuning.improvement},
               "compare_ids": ids,
               "compare": {m["pointer"]: m["values"] for m in compare["metrics"]}}
    print(json.dumps(summary))
    ok = statuses.get("finished") == len(members) == args.members and len(trials) == args.trials
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
