# wmrlab-shards: where each pod copies its shard's store file when it ends (ReadWriteMany, so
# that every pod and the merge see it). wmrlab-data: the store a `wmrlab serve` uses, merged into.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: wmrlab-shards
  labels:
    app.kubernetes.io/name: wmrlab
spec:
  accessModes: ["ReadWriteMany"]
  resources:
    requests:
      storage: 20Gi
---
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: wmrlab-data
  labels:
    app.kubernetes.io/name: wmrlab
spec:
  accessModes: ["ReadWriteOnce"]
  resources:
    requests:
      storage: 50Gi
