# FTW farm on Kubernetes, plain gRPC: kubectl apply -k deploy/k8s (TLS: deploy/k8s/tls)
# The image ftw:latest must be on every node (no registry: load the image built by
# deploy/build-images.sh, e.g. `docker save ftw:latest | ctr -n k8s.io images import -`,
# or push it to your registry and change `images:` below).
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
namespace: ftw
resources:
  - namespace.yaml
  - coordinator.yaml
  - worker.yaml
images:
  - name: ftw
    newTag: latest
