#!/usr/bin/env bash
# Static checks of the deployment files (seconds, no containers started): the compose
# file, the swarm stack and its publish override parse; the Kubernetes manifests render
# with kustomize and validate against the Kubernetes schemas (kubernetes-validate from
# PyPI, installed into target/deploy-venv; skipped with a note when it cannot be).
set -euo pipefail
cd "$(dirname "$0")/../.."

if docker compose version >/dev/null 2>&1; then compose=(docker compose); else compose=(docker-compose); fi
"${compose[@]}" -f docker-compose.yml config -q
"${compose[@]}" -f docker-compose.yml -f deploy/compose.tls.yml config -q
"${compose[@]}" -f docker-compose.yml -f deploy/compose.postgres.yml config -q
echo "ok: docker-compose.yml, with deploy/compose.tls.yml, with deploy/compose.postgres.yml (${compose[*]} config)"
docker stack config -c deploy/swarm-stack.yml >/dev/null
docker stack config -c deploy/swarm-stack.yml -c deploy/swarm-publish.yml >/dev/null
FTW_TLS_DIR=/nonexistent docker stack config -c deploy/swarm-stack.yml -c deploy/swarm-tls.yml >/dev/null
echo "ok: deploy/swarm-stack.yml with swarm-publish.yml, swarm-tls.yml (docker stack config)"

if ! command -v kubectl >/dev/null 2>&1; then
    echo "skip: kubectl not installed, deploy/k8s not rendered"
    exit 0
fi
rendered=$(mktemp /tmp/ftw-k8s.XXXXXX.yaml)
rendered_tls=$(mktemp /tmp/ftw-k8s-tls.XXXXXX.yaml)
rendered_pg=$(mktemp /tmp/ftw-k8s-postgres.XXXXXX.yaml)
trap 'rm -f "$rendered" "$rendered_tls" "$rendered_pg"' EXIT
kubectl kustomize deploy/k8s >"$rendered"
kubectl kustomize deploy/k8s/tls >"$rendered_tls"
kubectl kustomize deploy/k8s/postgres >"$rendered_pg"
echo "ok: deploy/k8s, deploy/k8s/tls and deploy/k8s/postgres render ($(grep -c '^kind:' "$rendered") objects)"
venv=target/deploy-venv
if [ ! -x "$venv/bin/kubernetes-validate" ]; then
    if ! { python3 -m venv "$venv" && "$venv/bin/pip" install -q kubernetes-validate; } >/dev/null 2>&1; then
        echo "skip: kubernetes-validate could not be installed; schemas not checked"
        exit 0
    fi
fi
for v in 1.29.0 1.37.0; do
    "$venv/bin/kubernetes-validate" --strict --quiet -k "$v" "$rendered" "$rendered_tls" "$rendered_pg"
done
echo "ok: deploy/k8s, deploy/k8s/tls and deploy/k8s/postgres valid against the Kubernetes 1.29 and 1.37 schemas (strict)"
