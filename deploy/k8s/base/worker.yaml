# Workers: stateless, any number, on any node that reaches the coordinator's Service.
#   kubectl -n ftw scale deployment/ftw-worker --replicas=10     (also during a job)
# SIGTERM drains a worker (it hands back what it cannot finish), hence the grace period.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: ftw-worker
  labels: {app.kubernetes.io/name: ftw, app.kubernetes.io/component: worker}
spec:
  replicas: 3
  selector:
    matchLabels: {app.kubernetes.io/name: ftw, app.kubernetes.io/component: worker}
  strategy:
    rollingUpdate: {maxUnavailable: 0, maxSurge: 1}
  template:
    metadata:
      labels: {app.kubernetes.io/name: ftw, app.kubernetes.io/component: worker}
    spec:
      terminationGracePeriodSeconds: 60
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001          # the TLS Secret's files are readable by the ftw user
        seccompProfile: {type: RuntimeDefault}
      # Spread workers over the nodes.
      topologySpreadConstraints:
        - maxSkew: 1
          topologyKey: kubernetes.io/hostname
          whenUnsatisfiable: ScheduleAnyway
          labelSelector:
            matchLabels: {app.kubernetes.io/name: ftw, app.kubernetes.io/component: worker}
      containers:
        - name: worker
          image: ftw
          imagePullPolicy: IfNotPresent
          # https://ftw-coordinator:50051 with the TLS overlay (deploy/k8s/tls).
          args: ["worker", "--coordinator", "http://ftw-coordinator:50051"]
          env:
            - {name: RUST_LOG, value: info}
          # The worker token only: a worker never holds the client token.
          envFrom:
            - secretRef: {name: ftw-worker-secret, optional: true}
          resources:
            requests: {cpu: "1", memory: 128Mi}
            limits: {memory: 1Gi}
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: {drop: ["ALL"]}
          volumeMounts:
            - {name: tmp, mountPath: /tmp}
            - {name: tls, mountPath: /etc/ftw/tls, readOnly: true}
      volumes:
        - name: tmp
          emptyDir: {}
        - name: tls
          secret: {secretName: ftw-tls, optional: true, defaultMode: 0440}
