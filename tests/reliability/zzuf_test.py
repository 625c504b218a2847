"""A bounded zzuf mutation pass: 500 mutations (seeds 1-500, fixed) of scenario bodies (every
shipped preset as a full scenario, and preset + overrides requests) POSTed to /api/runs. The
server must never crash, must answer every request with a JSON body, and never with a 5xx
except 503 and 507 (refusals by design). Every run a mutation starts is stopped at once.
"""

import json
import os
import subprocess

import harness

MUTATIONS = 500
RATIO = "0.004"


def seed_bodies():
    bodies = []
    presets = sorted(name[:-5] for name in os.listdir(os.path.join(harness.REPO_ROOT, "presets")) if name.endswith(".json"))
    for name in presets:
        scenario = harness.load_preset(name)
        scenario["duration"] = 0.2  # a mutated digit may still make it long: every started run is stopped
        bodies.append(json.dumps(scenario, indent=1).encode())
    bodies.append(json.dumps({"preset": "kanayama-circle", "overrides": {"/duration": 0.2, "/controller/params/k1": 2,
                                                                        "/disturbances/-": {"type": "sine",
                                                                                            "params": {"amplitude": 0.1}}}
                              }).encode())
    bodies.append(json.dumps({"preset": "wmm-helix", "overrides": {"/duration": 0.2, "/dt": 0.001}}).encode())
    return bodies


def mutate(body, seed):
    result = subprocess.run(["zzuf", "-s", str(seed), "-r", RATIO], input=body, capture_output=True, timeout=30)
    return result.stdout


def main():
    results = harness.Results("zzuf")
    if subprocess.run(["which", "zzuf"], capture_output=True).returncode != 0:
        results.check("zzuf is installed (scripts/setup installs it)", False)
        results.finish()
    bodies = seed_bodies()
    counts = {}
    bad = []
    with harness.Server(["--workers", "1"]) as server:
        for seed in range(1, MUTATIONS + 1):
            body = mutate(bodies[seed % len(bodies)], seed)
            reply = server.request("POST", "/api/runs", body, timeout=30)
            counts[reply.status] = counts.get(reply.status, 0) + 1
            if reply.status == 201 and reply.json:
                server.post(f"/api/runs/{reply.json['id']}/stop")
            problem = None
            if reply.status is None:
                problem = f"no answer ({reply.failure})"
            elif reply.json is None:
                problem = "a body that is not JSON"
            elif reply.status >= 500 and reply.status not in (503, 507):
                problem = f"{reply.status} {reply.code}"
            elif reply.status >= 400 and not reply.error.get("code"):
                problem = "an error body without error.code"
            if problem:
                bad.append((seed, problem))
                if len(bad) <= 5:
                    print(f"seed {seed}: {problem}: {body[:120]!r}")
            if not server.alive():
                break
        results.figure(f"{sum(counts.values())} mutated bodies: " +
                       ", ".join(f"{status}: {n}" for status, n in sorted(counts.items(), key=lambda kv: str(kv[0]))))
        results.check("server alive after every mutation", server.alive(), f"exit code {server.proc.poll()}")
        results.check("every answer JSON, no 5xx but 503/507", not bad, f"{len(bad)} bad, first seeds "
                      f"{[seed for seed, _ in bad[:10]]}")
        results.check("health answers after the pass", server.get("/api/health").status == 200)
    results.finish()


if __name__ == "__main__":
    harness.run(main)
