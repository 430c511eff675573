# PostgreSQL for the job store (the overlay deploy/k8s/postgres): one server, its data
# on a PersistentVolumeClaim, reached in the cluster as ftw-postgres:5432. Its password
# is in the Secret ftw-postgres (key `password`; key `url` is the coordinators'):
#   kubectl -n ftw create secret generic ftw-postgres --from-literal=password=PASS \
#     --from-literal=url=postgres://ftw:PASS@ftw-postgres:5432/ftw
# An operator-run or managed PostgreSQL serves as well: leave this file out of the
# overlay and put its URL in the Secret.
apiVersion: v1
kind: Service
metadata:
  name: ftw-postgres
  labels: {app.kubernetes.io/name: ftw, app.kubernetes.io/component: postgres}
spec:
  type: ClusterIP
  selector: {app.kubernetes.io/name: ftw, app.kubernetes.io/component: postgres}
  ports:
    - {name: postgres, port: 5432, targetPort: postgres}
---
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: ftw-postgres
  labels: {app.kubernetes.io/name: ftw, app.kubernetes.io/component: postgres}
spec:
  serviceName: ftw-postgres
  replicas: 1
  selector:
    matchLabels: {app.kubernetes.io/name: ftw, app.kubernetes.io/component: postgres}
  template:
    metadata:
      labels: {app.kubernetes.io/name: ftw, app.kubernetes.io/component: postgres}
    spec:
      securityContext:
        runAsNonRoot: true
        runAsUser: 999
        runAsGroup: 999
        fsGroup: 999
        seccompProfile: {type: RuntimeDefault}
      containers:
        - name: postgres
          image: postgres:15-bookworm
          imagePullPolicy: IfNotPresent
          env:
            - {name: POSTGRES_USER, value: ftw}
            - {name: POSTGRES_DB, value: ftw}
            - name: POSTGRES_PASSWORD
              valueFrom: {secretKeyRef: {name: ftw-postgres, key: password}}
            - {name: PGDATA, value: /var/lib/postgresql/data/pgdata}
          ports:
            - {name: postgres, containerPort: 5432}
          readinessProbe:
            exec: {command: ["pg_isready", "-U", "ftw", "-d", "ftw"]}
            periodSeconds: 5
          resources:
            requests: {cpu: 250m, memory: 256Mi}
            limits: {memory: 1Gi}
          securityContext:
            allowPrivilegeEscalation: false
            capabilities: {drop: ["ALL"]}
          volumeMounts:
            - {name: data, mountPath: /var/lib/postgresql/data}
            - {name: run, mountPath: /var/run/postgresql}
      volumes:
        - name: run
          emptyDir: {}
  volumeClaimTemplates:
    - metadata:
        name: data
      spec:
        accessModes: ["ReadWriteOnce"]
        resources:
          requests: {storage: 5Gi}
