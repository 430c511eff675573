#!/usr/bin/env bash
# The compose variant with the job store in PostgreSQL (issue 41), run for real on the
# local Docker engine: docker-compose.yml with deploy/compose.postgres.yml, a PostgreSQL
# image built FROM scratch from this host's Debian packages (deploy/build-postgres-image.sh,
# since no registry is reachable), the leader and a standby coordinator, two workers.
# It submits examples/jobs/e2e.toml, kills the leader's container (SIGKILL) in the middle
# of the job, waits for the standby to serve on its own port, follows the job there to
# its end and checks that result.json is byte-identical to `ftw design`'s. Cleans up.
#
#   tests/deploy/e2e-postgres.sh          (README "Deployment tests"; about 2 minutes)
#
# Needs Docker, Debian's postgresql and busybox-static. Every wait is bounded;
# FTW_E2E_BUDGET (default 600 s) bounds the whole run.
set -euo pipefail
cd "$(dirname "$0")/../.."
repo=$PWD
budget=${FTW_E2E_BUDGET:-600}
start=$(date +%s)
run_id="$$-$(date +%s)"
project="ftwpg$$"
image="ftw:pg-e2e-$run_id"
pg_image="ftw-postgres:e2e-$run_id"
work=$(mktemp -d /tmp/ftw-e2e-pg.XXXXXX)
log() { echo "[e2e-pg $(($(date +%s) - start))s] $*"; }
fail() { log "FAIL: $*"; exit 1; }
left() { echo $((budget - ($(date +%s) - start))); }
bounded() { local l; l=$(left); [ "$l" -gt 0 ] || fail "over the budget of ${budget}s"; timeout --kill-after=5 "$l" "$@"; }

free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }
port=$(free_port); standby_port=$(free_port); metrics_port=$(free_port); http_port=$(free_port)
export COMPOSE_FILE=docker-compose.yml:deploy/compose.postgres.yml
export FTW_IMAGE="$image" FTW_POSTGRES_IMAGE="$pg_image" FTW_PORT="$port" FTW_STANDBY_PORT="$standby_port" \
    FTW_METRICS_PORT="$metrics_port" FTW_HTTP_PORT="$http_port" FTW_POSTGRES_PASSWORD="e2e-$run_id"
compose=(docker-compose)
command -v docker-compose >/dev/null || compose=(docker compose)
dc() { bounded "${compose[@]}" -p "$project" "$@"; }
cleanup() {
    timeout --kill-after=5 120 "${compose[@]}" -p "$project" down -v --remove-orphans >/dev/null 2>&1 || true
    docker image rm "$image" "$pg_image" >/dev/null 2>&1 || true
    rm -rf "$work"
    log "cleaned up; total $(($(date +%s) - start)) s"
}
trap cleanup EXIT
trap 'exit 143' TERM

log "images: ftw (FROM scratch, target/release/ftw) and PostgreSQL 15 (FROM scratch, Debian's)"
bounded deploy/build-images.sh "$image" >/dev/null || fail "deploy/build-images.sh"
bounded deploy/build-postgres-image.sh "$pg_image" >/dev/null || fail "deploy/build-postgres-image.sh"
ftw="$repo/target/release/ftw"

wait_until() { # SECONDS WHAT COMMAND...
    local secs=$1 what=$2; shift 2
    local deadline=$(($(date +%s) + secs))
    until "$@"; do
        [ "$(date +%s)" -lt "$deadline" ] || fail "not $what within ${secs}s"
        sleep 0.5
    done
}
healthy() { bounded "$ftw" health --coordinator "http://127.0.0.1:$1" >/dev/null 2>&1; }

dc up -d --scale worker=2 >"$work/up.log" 2>&1 || { cat "$work/up.log"; fail "compose up"; }
wait_until 120 "the leader healthy" healthy "$port"
log "up: postgres, the leader on $port, the standby on $standby_port (not listening), 2 workers"

leader="http://127.0.0.1:$port"
jid=$(bounded "$ftw" submit examples/jobs/e2e.toml --coordinator "$leader") || fail "submit"
generation() { bounded "$ftw" jobs --coordinator "$1" 2>/dev/null | awk -v id="$jid" '$1 == id { split($3, g, "/"); print g[1] }'; }
past() { local g; g=$(generation "$leader"); [ -n "$g" ] && [ "$g" -ge 3 ]; }
wait_until 120 "$jid past generation 3" past
before=$(generation "$leader")
container=$(dc ps -q coordinator)
[ -n "$container" ] || fail "no leader container"
t0=$(date +%s.%N)
docker kill "$container" >/dev/null || fail "docker kill"
log "killed the leader (SIGKILL) at generation $before of $jid"
wait_until 60 "the standby serving" healthy "$standby_port"
took=$(python3 -c "import time; print(f'{time.time() - $t0:.1f}')")
log "the standby serves $took s after the kill (its lease: 10 s)"
# Clients given both addresses follow the one that listens.
standby="http://127.0.0.1:$port,http://127.0.0.1:$standby_port"
after=$(generation "$standby")
[ -n "$after" ] && [ "$after" -ge "$before" ] || fail "generations lost: $before before, $after after"
bounded "$ftw" watch "$jid" --coordinator "$standby" >/dev/null 2>&1 || fail "$jid did not succeed on the standby"
bounded "$ftw" result "$jid" --coordinator "$standby" --out "$work/farm" >/dev/null || fail "result"
bounded "$ftw" design examples/jobs/e2e.toml --out "$work/embedded" >/dev/null 2>&1 || fail "embedded design"
cmp -s "$work/farm/result.json" "$work/embedded/result.json" ||
    fail "result.json after the failover differs from the embedded run's"
log "PASS: $jid ended on the standby with the embedded run's result.json, byte for byte"
