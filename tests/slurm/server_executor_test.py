#!/usr/bin/python3
"""CTest `slurm_server_executor` (label slurm): POST /api/batches with "executor": "slurm" on a real
`wmrlab serve` and the one-node Slurm of slurm-local.sh. The 200-member sweep goes to Slurm as 4
shards; GET /api/batches/{id} says it is in the queue / running k of 4 shards while the server
merges each shard as it ends; it ends finished and equal, bit for bit, to the sweep run locally.
A second (slow) batch is cancelled: scancel empties the queue and the batch reads cancelled.
Bad executor fields are a 400 naming the field."""
import json
import os
import re
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.request

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from compare_stores import start_server  # noqa: E402
BINARY = os.environ["WMRLAB_BINARY"]


def call(port, method, path, body=None):
    data = json.dumps(body).encode() if body is not None else None
    request = urllib.request.Request(f"http://127.0.0.1:{port}{path}", data=data, method=method,
                                     headers={"Content-Type": "application/json"})
    try:
        with urllib.request.urlopen(request, timeout=60) as response:
            return response.status, json.load(response)
    except urllib.error.HTTPError as error:
        return error.code, json.load(error)


def queued(array_job):
    out = subprocess.run(["squeue", "-h", "-r", "-j", array_job, "-o", "%i"], capture_output=True, text=True)
    return [line for line in out.stdout.split() if line]


def main():
    work = tempfile.mkdtemp(prefix="wmrlab_slurm_server_")
    server, port = start_server(BINARY, os.path.join(work, "data"))
    try:
        sweep = json.load(open(os.path.join(HERE, "sweep200.json")))

        status, answer = call(port, "POST", "/api/batches", {**sweep, "executor": "slurm", "shards": 0})
        assert status == 400 and "/shards" in json.dumps(answer), (status, answer)
        status, answer = call(port, "POST", "/api/batches", {**sweep, "executor": "kubernetes"})
        assert status == 400 and "/executor" in json.dumps(answer), (status, answer)

        begin = time.time()
        status, answer = call(port, "POST", "/api/batches", {**sweep, "executor": "slurm", "shards": 4})
        assert status == 201, (status, answer)
        batch_id, array_job = answer["id"], answer["array_job"]
        print(f"batch {batch_id}: array job {array_job}")
        messages = []
        while True:
            status, batch = call(port, "GET", f"/api/batches/{batch_id}?members=0")
            assert status == 200, batch
            if not messages or messages[-1] != batch["message"]:
                messages.append(batch["message"])
                print(f"  {time.time() - begin:5.1f} s  {batch['status']}: {batch['message']}")
            if batch["status"] != "running":
                break
            assert time.time() - begin < 120, "the Slurm batch did not end within 120 s"
            time.sleep(0.2)
        assert batch["status"] == "finished", batch
        assert batch["progress"]["done"] == 200, batch["progress"]
        assert any(re.match(r"(in Slurm's queue|running: \d of 4 shards ended)", m) for m in messages), messages

        local = os.path.join(work, "local.db")
        subprocess.run([BINARY, "batch", os.path.join(HERE, "sweep200.json"), "--db", local, "--workers", "2",
                        "--quiet"], check=True, stdout=subprocess.DEVNULL)
        subprocess.run(["/usr/bin/python3", os.path.join(HERE, "compare_stores.py"), local,
                        os.path.join(work, "data", "wmrlab.db"), "200"], check=True,
                       env={k: v for k, v in os.environ.items() if k != "WMRLAB_BINARY"})

        slow = json.load(open(os.path.join(HERE, "shard_failure.json")))
        status, answer = call(port, "POST", "/api/batches", {**slow, "executor": "slurm", "shards": 4})
        assert status == 201, (status, answer)
        time.sleep(1)
        status, answer_cancel = call(port, "POST", f"/api/batches/{answer['id']}/cancel")
        assert status == 202, (status, answer_cancel)
        for _ in range(100):
            if not queued(answer["array_job"]):
                break
            time.sleep(0.2)
        assert not queued(answer["array_job"]), "scancel left the array in the queue"
        status, batch = call(port, "GET", f"/api/batches/{answer['id']}?members=0")
        assert batch["status"] == "cancelled", batch
        status, again = call(port, "POST", f"/api/batches/{answer['id']}/cancel")
        assert status == 409, (status, again)
        print("Slurm batch through the server: finished and equal to the local run; cancel is scancel")
    finally:
        server.terminate()
        server.wait(timeout=30)
        subprocess.run(["rm", "-rf", work])


if __name__ == "__main__":
    main()
