# A sharded evaluation on Kubernetes (docker/k8s/README.md): an Indexed Job of N pods, pod i
# serving shard i/N of the split to one agent, then a Job that merges the N run directories.
# Replace the images, N (completions, parallelism and the two "/8" below), the split and the
# volumes' claims; apply this file, wait for the evaluation, then apply merge.yaml.
apiVersion: v1
kind: Namespace
metadata:
  name: onav
---
# the agent's pods reach nothing: server and agent share the pod's loopback, nothing else
apiVersion: networking.k8s.io/v1
kind: NetworkPolicy
metadata:
  name: onav-isolate-evaluation
  namespace: onav
spec:
  podSelector:
    matchLabels:
      app: onav-evaluation
  policyTypes: [Ingress, Egress]
  ingress: []
  egress: []
---
apiVersion: batch/v1
kind: Job
metadata:
  name: onav-evaluation
  namespace: onav
  labels:
    app: onav-evaluation
spec:
  completionMode: Indexed
  completions: 8
  parallelism: 8
  backoffLimit: 16
  template:
    metadata:
      labels:
        app: onav-evaluation
    spec:
      restartPolicy: OnFailure
      automountServiceAccountToken: false
      enableServiceLinks: false
      securityContext:
        runAsNonRoot: true
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: server
          image: registry.example.org/onav-server:0.1.0
          args: ["--shard", "$(ONAV_SHARD_INDEX)/8"]
          env:
            - name: ONAV_SHARD_INDEX
              valueFrom:
                fieldRef:
                  fieldPath: metadata.annotations['batch.kubernetes.io/job-completion-index']
            - name: ONAV_SPLIT
              value: /data/objectnav/test/test.json.gz
            - name: ONAV_SCENES
              value: /data/scenes
            - name: ONAV_MODE
              value: challenge
            - name: ONAV_OUT
              value: /runs/shard-$(ONAV_SHARD_INDEX)
            # one pod, one loopback: Cyclone's default configuration (lo, unicast)
            - name: CYCLONEDDS_URI
              value: file:///usr/local/share/onav/cyclonedds.xml
          resources:
            requests: {cpu: "2", memory: 4Gi}
            limits: {cpu: "4", memory: 8Gi}
          securityContext:
            runAsUser: 10001
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: [ALL]
          volumeMounts:
            - {name: data, mountPath: /data, readOnly: true}
            - {name: runs, mountPath: /runs}
            - {name: server-tmp, mountPath: /tmp}
        - name: agent
          image: registry.example.org/team-a/agent:v1
          env:
            - name: CYCLONEDDS_URI
              value: file:///usr/local/share/onav/cyclonedds.xml
            - name: ONAV_CONNECT_TIMEOUT
              value: "300"
          resources:
            requests: {cpu: "1", memory: 2Gi}
            limits: {cpu: "1", memory: 4Gi}
          securityContext:
            runAsUser: 10002
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: [ALL]
          # no scenes, no episodes, no run directory: only a scratch /tmp
          volumeMounts:
            - {name: agent-tmp, mountPath: /tmp}
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: onav-data
            readOnly: true
        - name: runs
          persistentVolumeClaim:
            claimName: onav-runs
        - name: server-tmp
          emptyDir: {}
        - name: agent-tmp
          emptyDir: {}
