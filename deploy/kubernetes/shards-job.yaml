# One pod per shard: an Indexed Job, JOB_COMPLETION_INDEX is the shard, `completions` the shard
# count (keep SHARDS equal to it). Each pod runs `wmrlab batch --shard k/N` (the code the Slurm
# executor runs, server/research/batch_shard.h) into node-local scratch (SQLite's WAL wants a
# local file system) and copies the file to the shared volume; a pod that is retried starts from
# the copy there and runs only the members not stored whole. Then merge-job.yaml.
apiVersion: batch/v1
kind: Job
metadata:
  name: wmrlab-shards
  labels:
    app.kubernetes.io/name: wmrlab
    app.kubernetes.io/component: shards
spec:
  completionMode: Indexed
  completions: 16
  parallelism: 16
  backoffLimit: 32
  template:
    metadata:
      labels:
        app.kubernetes.io/name: wmrlab
        app.kubernetes.io/component: shards
    spec:
      restartPolicy: Never
      securityContext:
        fsGroup: 999
      containers:
        - name: shard
          image: wmrlab:latest
          command: ["/bin/bash", "-c"]
          args:
            - |
              set -uo pipefail
              k="$JOB_COMPLETION_INDEX"
              [ -f "/shards/shard-$k.db" ] && cp "/shards/shard-$k.db" /scratch/shard.db
              /opt/wmrlab/bin/wmrlab batch /config/batch.json --shard "$k/$SHARDS" --db /scratch/shard.db \
                --workers "$WORKERS" --quiet
              status=$?
              cp /scratch/shard.db "/shards/shard-$k.db.part" && mv "/shards/shard-$k.db.part" "/shards/shard-$k.db"
              echo "$status" > "/shards/shard-$k.exit"
              exit "$status"
          env:
            - name: SHARDS
              value: "16"
            - name: WORKERS
              value: "4"
          resources:
            requests:
              cpu: "4"
              memory: 2Gi
            limits:
              cpu: "4"
              memory: 4Gi
          volumeMounts:
            - name: batch
              mountPath: /config
              readOnly: true
            - name: shards
              mountPath: /shards
            - name: scratch
              mountPath: /scratch
      volumes:
        - name: batch
          configMap:
            name: wmrlab-batch
        - name: shards
          persistentVolumeClaim:
            claimName: wmrlab-shards
        - name: scratch
          emptyDir: {}
