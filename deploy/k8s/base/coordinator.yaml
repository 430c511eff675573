# The coordinator: one replica (it owns the job store) with its data on a
# PersistentVolumeClaim, so a rescheduled pod resumes every unfinished job.
# Optional, read only when it exists:
#   Secret ftw-secret, key FTW_TOKEN (clients) and Secret ftw-worker-secret, key
#   FTW_WORKER_TOKEN (workers; required with FTW_TOKEN, and different):
#     kubectl -n ftw create secret generic ftw-secret --from-literal=FTW_TOKEN=...
#     kubectl -n ftw create secret generic ftw-worker-secret --from-literal=FTW_WORKER_TOKEN=...
# TLS: the overlay deploy/k8s/tls (kubectl apply -k deploy/k8s/tls) with the Secret ftw-tls.
apiVersion: v1
kind: Service
metadata:
  name: ftw-coordinator
  labels: {app.kubernetes.io/name: ftw, app.kubernetes.io/component: coordinator}
spec:
  type: ClusterIP
  selector: {app.kubernetes.io/name: ftw, app.kubernetes.io/component: coordinator}
  ports:
    - {name: grpc, port: 50051, targetPort: grpc}
    - {name: metrics, port: 9090, targetPort: metrics}
---
# Governing (headless) service of the StatefulSet: ftw-coordinator-0.ftw-coordinator-headless.
apiVersion: v1
kind: Service
metadata:
  name: ftw-coordinator-headless
  labels: {app.kubernetes.io/name: ftw, app.kubernetes.io/component: coordinator}
spec:
  clusterIP: None
  selector: {app.kubernetes.io/name: ftw, app.kubernetes.io/component: coordinator}
  ports:
    - {name: grpc, port: 50051, targetPort: grpc}
---
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: ftw-coordinator
  labels: {app.kubernetes.io/name: ftw, app.kubernetes.io/component: coordinator}
spec:
  serviceName: ftw-coordinator-headless
  replicas: 1            # never more: one coordinator per job store
  selector:
    matchLabels: {app.kubernetes.io/name: ftw, app.kubernetes.io/component: coordinator}
  template:
    metadata:
      labels: {app.kubernetes.io/name: ftw, app.kubernetes.io/component: coordinator}
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "9090"
        prometheus.io/path: /metrics
    spec:
      # SIGTERM stops the coordinator within a second; SIGKILL is safe too (each
      # generation is committed before the next starts).
      terminationGracePeriodSeconds: 10
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001          # the PVC is writable by the ftw user
        seccompProfile: {type: RuntimeDefault}
      containers:
        - name: coordinator
          image: ftw
          imagePullPolicy: IfNotPresent
          args: ["coordinator", "--listen", "0.0.0.0:50051", "--data", "/data", "--metrics", "0.0.0.0:9090"]
          env:
            - {name: RUST_LOG, value: info}
          envFrom:
            - secretRef: {name: ftw-secret, optional: true}
            - secretRef: {name: ftw-worker-secret, optional: true}
          ports:
            - {name: grpc, containerPort: 50051}
            - {name: metrics, containerPort: 9090}
          # The image has no shell: exec the binary's own gRPC health client. It asks
          # FTW_COORDINATOR (default http://127.0.0.1:50051; the TLS overlay sets
          # https://localhost:50051) and presents FTW_TOKEN like any client.
          startupProbe:
            exec: {command: ["ftw", "health"]}
            periodSeconds: 2
            failureThreshold: 60
          readinessProbe:
            exec: {command: ["ftw", "health"]}
            periodSeconds: 5
            timeoutSeconds: 3
          livenessProbe:
            exec: {command: ["ftw", "health"]}
            periodSeconds: 10
            timeoutSeconds: 3
            failureThreshold: 6
          resources:
            requests: {cpu: 250m, memory: 128Mi}
            limits: {memory: 1Gi}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: {drop: ["ALL"]}
          volumeMounts:
            - {name: data, mountPath: /data}
            - {name: tmp, mountPath: /tmp}
            - {name: tls, mountPath: /etc/ftw/tls, readOnly: true}
      volumes:
        - name: tmp
          emptyDir: {}
        - name: tls
          secret: {secretName: ftw-tls, optional: true, defaultMode: 0440}
  volumeClaimTemplates:
    - metadata:
        name: data
      spec:
        accessModes: ["ReadWriteOnce"]
        resources:
          requests: {storage: 1Gi}
