# The batch document every shard reads (docs/research-api.md). Replace batch.json with yours;
# every shard must read the very same text: the shards' batch key is a hash of it.
apiVersion: v1
kind: ConfigMap
metadata:
  name: wmrlab-batch
  labels:
    app.kubernetes.io/name: wmrlab
data:
  batch.json: |
    {"name": "k8s-sweep",
     "base": {"preset": "rmpc-cascade"},
     "mode": "grid",
     "parameters": [{"pointer": "/controller/params/outer/params/k1", "values": [0.8, 1.2, 1.6, 2.0]}],
     "seeds": [1, 2, 3, 4]}
