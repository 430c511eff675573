# The FTW farm with TLS: the base plus the certificate of deploy/gen-tls.sh.
#   deploy/gen-tls.sh deploy/tls ftw-coordinator.ftw.svc ftw-coordinator.example.org
#   kubectl create namespace ftw
#   kubectl -n ftw create secret generic ftw-tls \
#     --from-file=ca.crt=deploy/tls/ca.crt --from-file=server.crt=deploy/tls/server.crt \
#     --from-file=server.key=deploy/tls/server.key
#   kubectl apply -k deploy/k8s/tls
# The Secret is mounted at /etc/ftw/tls (readable by the pods' fsGroup / uid 10001).
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
resources:
  - ../base
patches:
  - target: {kind: StatefulSet, name: ftw-coordinator}
    patch: |-
      - op: add
        path: /spec/template/spec/containers/0/env/-
        value: {name: FTW_TLS_CERT, value: /etc/ftw/tls/server.crt}
      - op: add
        path: /spec/template/spec/containers/0/env/-
        value: {name: FTW_TLS_KEY, value: /etc/ftw/tls/server.key}
      - op: add
        path: /spec/template/spec/containers/0/env/-
        value: {name: FTW_TLS_CA, value: /etc/ftw/tls/ca.crt}
      - op: add
        path: /spec/template/spec/containers/0/env/-
        value: {name: FTW_COORDINATOR, value: "https://localhost:50051"}
      # Without the certificate the pod must not start (the base mounts it optionally).
      - op: replace
        path: /spec/template/spec/volumes/1/secret/optional
        value: false
  - target: {kind: Deployment, name: ftw-worker}
    patch: |-
      - op: replace
        path: /spec/template/spec/containers/0/args
        value: ["worker", "--coordinator", "https://ftw-coordinator:50051"]
      - op: add
        path: /spec/template/spec/containers/0/env/-
        value: {name: FTW_TLS_CA, value: /etc/ftw/tls/ca.crt}
      - op: replace
        path: /spec/template/spec/volumes/1/secret/optional
        value: false
