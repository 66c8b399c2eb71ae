# After every shard of onav-evaluation is complete
# (kubectl -n onav wait --for=condition=complete job/onav-evaluation --timeout=24h):
# joins /runs/shard-0 .. /runs/shard-7 into /runs/merged (onav-server --merge refuses an
# overlap, a gap or an unfinished shard, naming it) and prints the results table.
apiVersion: batch/v1
kind: Job
metadata:
  name: onav-merge
  namespace: onav
spec:
  completions: 1
  backoffLimit: 0
  template:
    spec:
      restartPolicy: Never
      automountServiceAccountToken: false
      securityContext:
        runAsNonRoot: true
      containers:
        - name: merge
          image: registry.example.org/onav-server:0.1.0
          command: ["onav-server", "--merge", "/runs/merged",
                    "/runs/shard-0", "/runs/shard-1", "/runs/shard-2", "/runs/shard-3",
                    "/runs/shard-4", "/runs/shard-5", "/runs/shard-6", "/runs/shard-7"]
          securityContext:
            runAsUser: 10001
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: [ALL]
          volumeMounts:
            - {name: runs, mountPath: /runs}
      volumes:
        - name: runs
          persistentVolumeClaim:
            claimName: onav-runs
