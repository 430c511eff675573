# The FTW farm with its job store in PostgreSQL and two coordinators: one leads (a
# lease row in the database, renewed, fencing every write), the other stands by without
# listening and takes over when the leader's lease runs out (10 s). Only the leader
# passes the readiness probe, so the Service ftw-coordinator sends clients and workers
# to it. The probes that would restart a standby (startup, liveness) are left out, and
# since a standby is never ready, the pods start in parallel and are updated when
# deleted (`kubectl -n ftw delete pod ftw-coordinator-1`, then -0): a rolling update
# would wait for the standby's readiness for ever.
#   kubectl create namespace ftw
#   kubectl -n ftw create secret generic ftw-postgres --from-literal=password=PASS \
#     --from-literal=url=postgres://ftw:PASS@ftw-postgres:5432/ftw
#   kubectl apply -k deploy/k8s/postgres
# From a SQLite store: `ftw store migrate --from DIR --to URL` (README "The farm").
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
namespace: ftw
resources:
  - ../base
  - postgres.yaml
patches:
  - target: {kind: StatefulSet, name: ftw-coordinator}
    patch: |-
      - op: replace
        path: /spec/replicas
        value: 2
      - op: add
        path: /spec/podManagementPolicy
        value: Parallel
      - op: add
        path: /spec/updateStrategy
        value: {type: OnDelete}
      - op: replace
        path: /spec/template/spec/containers/0/args
        value: ["coordinator", "--listen", "0.0.0.0:50051", "--store", "$(FTW_STORE_URL)",
                "--metrics", "0.0.0.0:9090"]
      - op: add
        path: /spec/template/spec/containers/0/env/-
        value:
          name: FTW_STORE_URL
          valueFrom: {secretKeyRef: {name: ftw-postgres, key: url}}
      - op: remove
        path: /spec/template/spec/containers/0/startupProbe
      - op: remove
        path: /spec/template/spec/containers/0/livenessProbe
      # No data directory: the jobs are in the database.
      - op: remove
        path: /spec/template/spec/containers/0/volumeMounts/0
      - op: remove
        path: /spec/volumeClaimTemplates
