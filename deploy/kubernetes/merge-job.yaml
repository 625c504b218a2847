# Merges the shard files into the data volume's store, once wmrlab-shards has completed:
#   kubectl wait --for=condition=complete job/wmrlab-shards --timeout=24h && kubectl apply -f merge-job.yaml
# (run.sh does this). `wmrlab merge` checks each file's integrity and batch; merging again after
# a retried shard changes nothing that is merged already. Stop a `wmrlab serve` on the same
# volume first when the volume is ReadWriteOnce on another node.
apiVersion: batch/v1
kind: Job
metadata:
  name: wmrlab-merge
  labels:
    app.kubernetes.io/name: wmrlab
    app.kubernetes.io/component: merge
spec:
  backoffLimit: 2
  template:
    metadata:
      labels:
        app.kubernetes.io/name: wmrlab
        app.kubernetes.io/component: merge
    spec:
      restartPolicy: Never
      securityContext:
        fsGroup: 999
      containers:
        - name: merge
          image: wmrlab:latest
          command: ["/bin/bash", "-c"]
          args:
            - |
              set -uo pipefail
              files=()
              for ((k = 0; k < SHARDS; k++)); do files+=("/shards/shard-$k.db"); done
              exec /opt/wmrlab/bin/wmrlab merge --into /data/wmrlab.db "${files[@]}"
          env:
            - name: SHARDS
              value: "16"
          resources:
            requests:
              cpu: "1"
              memory: 1Gi
          volumeMounts:
            - name: shards
              mountPath: /shards
            - name: data
              mountPath: /data
      volumes:
        - name: shards
          persistentVolumeClaim:
            claimName: wmrlab-shards
        - name: data
          persistentVolumeClaim:
            claimName: wmrlab-data
