# Edge-case mining as a Kubernetes Indexed Job: each pod runs its shard of one job
# (`pita mine --shard auto --shards N` reads JOB_COMPLETION_INDEX, which Kubernetes sets in
# Indexed mode), writing to its own folder on a shared volume; a second Job merges them.
#
#   kubectl apply -f deploy/k8s/mine-job.yaml -l stage=mine
#   kubectl wait --for=condition=complete job/pita-mine --timeout=24h
#   kubectl apply -f deploy/k8s/mine-job.yaml -l stage=merge
#
# The image holds the `pita` binary (and its bundled models); the volume `pita-data` holds
# the rounD data/ folder at /shared/data and collects the shards under /shared/mined.
# completions and --shards must be the same number.
apiVersion: batch/v1
kind: Job
metadata:
  name: pita-mine
  labels:
    app: pita
    stage: mine
spec:
  completionMode: Indexed
  completions: 16
  parallelism: 16
  backoffLimitPerIndex: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: mine
          image: pita-studio:latest
          command: ["sh", "-c"]
          args:
            - >-
              pita mine --data /shared/data --target collision --budget 1000000 --seed 1
              --shard auto --shards 16
              --out /shared/mined/shard-${JOB_COMPLETION_INDEX} --force
          resources:
            requests: {cpu: "4", memory: 8Gi}
          volumeMounts:
            - {name: shared, mountPath: /shared}
      volumes:
        - name: shared
          persistentVolumeClaim:
            claimName: pita-data
---
# The merge, once every index has completed (apply it with -l stage=merge after the wait).
apiVersion: batch/v1
kind: Job
metadata:
  name: pita-mine-merge
  labels:
    app: pita
    stage: merge
spec:
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: pita-studio:latest
          command: ["sh", "-c"]
          args:
            - pita merge /shared/mined/shard-* --out /shared/mined/all --force
          volumeMounts:
            - {name: shared, mountPath: /shared}
      volumes:
        - name: shared
          persistentVolumeClaim:
            claimName: pita-data
