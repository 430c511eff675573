# kubectl apply -k deploy/k8s       the farm without TLS (the manifests are in base/)
# kubectl apply -k deploy/k8s/tls   the farm with TLS (see tls/kustomization.yaml)
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
resources:
  - base
