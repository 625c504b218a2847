#!/usr/bin/python3
"""CTest `deploy_kubernetes` (label deploy): deploy/kubernetes/*.yaml checked without a cluster.
1. A structural schema check of every document (ConfigMap, PersistentVolumeClaim, batch/v1 Job):
   required fields, known keys only (a typo such as `completionmode` is an error, as the API
   server's strict field validation would make it), names as Kubernetes wants them, every mounted
   volume declared, every ConfigMap and claim a Job uses defined, the Indexed Job's SHARDS equal
   to its completions and the merge Job's.
2. The pods' own scripts run here with bash (the image's paths mapped onto a scratch directory,
   the image's wmrlab replaced by WMRLAB_BINARY): every shard index, then the merge; the merged
   store must hold the whole batch, finished. So the manifests use the very shard -> merge code
   the Slurm executor uses, with options that exist."""
import glob
import json
import os
import re
import shutil
import sqlite3
import subprocess
import sys
import tempfile

import yaml

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
NAME = re.compile(r"^[a-z0-9]([-a-z0-9]{0,61}[a-z0-9])?$")

KEYS = {
    "object": {"apiVersion", "kind", "metadata", "spec", "data"},
    "metadata": {"name", "labels", "annotations", "namespace"},
    "job_spec": {"completionMode", "completions", "parallelism", "backoffLimit", "template", "ttlSecondsAfterFinished",
                 "activeDeadlineSeconds", "backoffLimitPerIndex", "podFailurePolicy", "suspend"},
    "template": {"metadata", "spec"},
    "pod_spec": {"restartPolicy", "securityContext", "containers", "volumes", "initContainers", "nodeSelector",
                 "tolerations", "affinity", "serviceAccountName"},
    "container": {"name", "image", "command", "args", "env", "resources", "volumeMounts", "imagePullPolicy",
                  "workingDir", "securityContext"},
    "volume": {"name", "configMap", "persistentVolumeClaim", "emptyDir"},
    "mount": {"name", "mountPath", "readOnly", "subPath"},
    "pvc_spec": {"accessModes", "resources", "storageClassName", "volumeMode"},
}
errors = []


def check_keys(where, value, kind):
    if not isinstance(value, dict):
        errors.append(f"{where}: an object expected")
        return
    for key in value:
        if key not in KEYS[kind]:
            errors.append(f"{where}: unknown field {key!r}")


def check_metadata(where, metadata):
    check_keys(f"{where}.metadata", metadata, "metadata")
    name = metadata.get("name", "")
    if not NAME.match(name):
        errors.append(f"{where}.metadata.name {name!r} is no DNS-1123 label")


def check_job(where, job, config_maps, claims):
    spec = job.get("spec", {})
    check_keys(f"{where}.spec", spec, "job_spec")
    template = spec.get("template", {})
    check_keys(f"{where}.spec.template", template, "template")
    pod = template.get("spec", {})
    check_keys(f"{where}.spec.template.spec", pod, "pod_spec")
    if pod.get("restartPolicy") not in ("Never", "OnFailure"):
        errors.append(f"{where}: a Job's restartPolicy must be Never or OnFailure")
    volumes = {}
    for volume in pod.get("volumes", []):
        check_keys(f"{where} volume", volume, "volume")
        volumes[volume.get("name")] = volume
        if "configMap" in volume and volume["configMap"].get("name") not in config_maps:
            errors.append(f"{where}: volume {volume['name']} uses an undefined ConfigMap")
        if "persistentVolumeClaim" in volume and volume["persistentVolumeClaim"].get("claimName") not in claims:
            errors.append(f"{where}: volume {volume['name']} uses an undefined claim")
    containers = pod.get("containers", [])
    if not containers:
        errors.append(f"{where}: no containers")
    for container in containers:
        check_keys(f"{where} container", container, "container")
        for field in ("name", "image"):
            if not container.get(field):
                errors.append(f"{where}: a container without {field}")
        for mount in container.get("volumeMounts", []):
            check_keys(f"{where} mount", mount, "mount")
            if mount.get("name") not in volumes:
                errors.append(f"{where}: mount {mount.get('name')} names no volume")
        for variable in container.get("env", []):
            if not isinstance(variable.get("value", ""), str):
                errors.append(f"{where}: env {variable.get('name')} must be a string")
    for field in ("completions", "parallelism", "backoffLimit"):
        if field in spec and (not isinstance(spec[field], int) or spec[field] < 0):
            errors.append(f"{where}: {field} must be a whole number")


def env_of(job):
    container = job["spec"]["template"]["spec"]["containers"][0]
    return {variable["name"]: variable["value"] for variable in container.get("env", [])}


def script_of(job):
    container = job["spec"]["template"]["spec"]["containers"][0]
    assert container["command"] == ["/bin/bash", "-c"], container["command"]
    return container["args"][0]


def run_pod(script, environment, mounts, binary):
    """The pod's script with the image's paths replaced by scratch directories."""
    for path, local in mounts.items():
        script = re.sub(re.escape(path) + r"(?=[/\s\"]|$)", local, script)
    script = script.replace("/opt/wmrlab/bin/wmrlab", binary)
    return subprocess.run(["bash", "-c", script], env={**os.environ, **environment}, capture_output=True, text=True,
                          timeout=120)


def main():
    documents = []
    for path in sorted(glob.glob(os.path.join(ROOT, "deploy", "kubernetes", "*.yaml"))):
        for index, document in enumerate(yaml.safe_load_all(open(path))):
            documents.append((f"{os.path.basename(path)}#{index}", document))
    kinds = {("v1", "ConfigMap"), ("v1", "PersistentVolumeClaim"), ("batch/v1", "Job")}
    config_maps = {d["metadata"]["name"]: d for _, d in documents if d.get("kind") == "ConfigMap"}
    claims = {d["metadata"]["name"] for _, d in documents if d.get("kind") == "PersistentVolumeClaim"}
    jobs = {}
    for where, document in documents:
        check_keys(where, document, "object")
        if (document.get("apiVersion"), document.get("kind")) not in kinds:
            errors.append(f"{where}: unexpected {document.get('apiVersion')} {document.get('kind')}")
            continue
        check_metadata(where, document.get("metadata", {}))
        if document["kind"] == "Job":
            check_job(where, document, config_maps, claims)
            jobs[document["metadata"]["name"]] = document
        if document["kind"] == "PersistentVolumeClaim":
            check_keys(f"{where}.spec", document.get("spec", {}), "pvc_spec")
    shards_job, merge_job = jobs.get("wmrlab-shards"), jobs.get("wmrlab-merge")
    if not shards_job or not merge_job:
        errors.append("deploy/kubernetes must define the Jobs wmrlab-shards and wmrlab-merge")
    else:
        spec = shards_job["spec"]
        if spec.get("completionMode") != "Indexed":
            errors.append("wmrlab-shards: completionMode must be Indexed")
        if env_of(shards_job).get("SHARDS") != str(spec.get("completions")):
            errors.append("wmrlab-shards: env SHARDS must equal completions")
        if env_of(merge_job).get("SHARDS") != str(spec.get("completions")):
            errors.append("wmrlab-merge: env SHARDS must equal wmrlab-shards' completions")
        if "JOB_COMPLETION_INDEX" not in script_of(shards_job):
            errors.append("wmrlab-shards: the shard must come from JOB_COMPLETION_INDEX")
        batch = json.loads(config_maps["wmrlab-batch"]["data"]["batch.json"])
        if "base" not in batch:
            errors.append("wmrlab-batch: batch.json is no batch document")
    if errors:
        raise SystemExit("\n".join(errors))

    binary = os.environ.get("WMRLAB_BINARY")
    if not binary:
        print("schema check passed; WMRLAB_BINARY unset, the pods' scripts not run")
        return
    scratch = tempfile.mkdtemp(prefix="wmrlab_k8s_")
    try:
        mounts = {name: os.path.join(scratch, name.strip("/")) for name in ("/config", "/shards", "/data")}
        for local in mounts.values():
            os.makedirs(local)
        # A small batch of the same shape in place of the ConfigMap's (which runs minutes).
        shards = int(env_of(shards_job)["SHARDS"])
        with open(os.path.join(mounts["/config"], "batch.json"), "w") as file:
            json.dump({"name": "k8s-check", "base": {"preset": "kanayama-circle", "overrides": {"/duration": 0.2}},
                       "mode": "list", "points": [{"/controller/params/k1": 1 + i / 10} for i in range(shards + 3)]},
                      file)
        for k in range(shards):
            pod_scratch = os.path.join(scratch, f"scratch-{k}")
            os.makedirs(pod_scratch)
            result = run_pod(script_of(shards_job), {**env_of(shards_job), "JOB_COMPLETION_INDEX": str(k), "WORKERS": "1"},
                             {**mounts, "/scratch": pod_scratch}, binary)
            if result.returncode != 0:
                raise SystemExit(f"shard pod {k} exited {result.returncode}: {result.stderr}")
        result = run_pod(script_of(merge_job), env_of(merge_job), mounts, binary)
        if result.returncode != 0:
            raise SystemExit(f"merge pod exited {result.returncode}: {result.stderr}")
        db = sqlite3.connect(os.path.join(mounts["/data"], "wmrlab.db"))
        status, = db.execute("SELECT status FROM batches").fetchone()
        members, = db.execute("SELECT count(*) FROM batch_members").fetchone()
        if status != "finished" or members != shards + 3:
            raise SystemExit(f"merged batch {status} with {members} members, expected finished with {shards + 3}")
        print(f"schema check passed; {shards} shard pods and the merge pod ran: {members} members merged, finished")
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


if __name__ == "__main__":
    main()
