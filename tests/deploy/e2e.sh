#!/usr/bin/env bash
# End-to-end test of the deployment (README "Deployment", run by .ci/run):
#
#  A. compose: build the image, `up` with 3 workers, submit examples/jobs/e2e.toml from
#     the host, `docker kill` one worker and restart the coordinator mid-job; the job
#     finishes and its result.json is byte-identical to `ftw design` of the same job.
#  B. a second network: the compose workers stopped, workers on a separate Docker
#     network (another machine) join the running coordinator and do a whole job.
#     `docker compose down -v` then leaves no container, network or volume behind.
#  C. swarm: a single-node swarm (--advertise-addr 127.0.0.1), the stack deployed with
#     token and TLS (deploy/swarm-tls.yml) and one worker, scaled to 3 during the job;
#     identical result again. The swarm is left on exit.
#
# Network rules: ports are published on 127.0.0.1 only (free ports picked per run) and
# the host talks to 127.0.0.1; containers talk only inside networks this test creates.
# Every wait is bounded; the image build by FTW_E2E_BUILD_BUDGET seconds (default 1500),
# everything after it by FTW_E2E_BUDGET (default 600; a run takes about 150); all it
# made is removed on exit, failure or interrupt (trap).
# Needs: docker (engine running), docker compose or docker-compose, cargo, python3.
# Env: FTW_E2E_PHASES (default "compose lan swarm"), FTW_E2E_KEEP_IMAGE=1.
set -euo pipefail
cd "$(dirname "$0")/../.."
repo=$PWD

start=$(date +%s)
# The image build (a cold release build takes minutes) has its own bound; the run's
# budget counts from when the image is ready.
build_budget=${FTW_E2E_BUILD_BUDGET:-1500}
budget=${FTW_E2E_BUDGET:-600}
deadline=$((start + build_budget + budget))
phases=${FTW_E2E_PHASES:-compose lan swarm}
run_id="$(date +%H%M%S)-$$"
project="ftw-e2e-$run_id"          # compose project and swarm stack name
image="ftw:e2e-$run_id"
lan="$project-lan"
stack="$project"
work=$(mktemp -d /tmp/ftw-e2e.XXXXXX)
ftw="$repo/target/release/ftw"
job=examples/jobs/e2e.toml
small_job=examples/jobs/planar3-limits.toml

# The wrapper the README uses: Compose v2 or v1, whichever is installed.
compose=("$repo/deploy/compose")
"${compose[@]}" version >/dev/null || exit 2

log() { printf '[e2e %4ss] %s\n' "$(($(date +%s) - start))" "$*"; }
fail() {
    log "FAIL: $*"
    exit 1
}
has_phase() { [[ " $phases " == *" $1 "* ]]; }
remaining() { echo $((deadline - $(date +%s))); }

# wait_until SECONDS DESCRIPTION COMMAND...: poll once a second, at most SECONDS times
# and never past the run's deadline.
wait_until() {
    local limit=$1 what=$2 i
    shift 2
    for ((i = 0; i < limit; i++)); do
        if "$@" >/dev/null 2>&1; then return 0; fi
        [ "$(remaining)" -gt 0 ] || fail "run budget of ${budget}s exhausted waiting for $what"
        sleep 1
    done
    fail "timed out after ${limit}s waiting for $what"
}

# bounded COMMAND...: a client command that may not outlive the run.
bounded() {
    local left
    left=$(remaining)
    [ "$left" -gt 0 ] || fail "run budget exhausted before: $*"
    timeout --kill-after=5 "$left" "$@"
}

free_port() {
    python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'
}

# Compose on this run's project; bounded by the run's deadline (cleanup uses dc_cleanup).
dc() { FTW_IMAGE="$image" bounded "${compose[@]}" -p "$project" "$@"; }
dc_cleanup() { FTW_IMAGE="$image" timeout --kill-after=5 120 "${compose[@]}" -p "$project" "$@"; }

compose_leftovers() {
    docker ps -aq --filter "label=com.docker.compose.project=$project"
    docker network ls -q --filter "label=com.docker.compose.project=$project"
    docker volume ls -q --filter "label=com.docker.compose.project=$project"
    docker network ls -q --filter "name=^${project}_"
    docker volume ls -q --filter "name=^${project}_"
}

swarm_ours=0
gwbridge_before=$(docker network ls -q --filter name='^docker_gwbridge$')

stack_gone() {
    [ -z "$(docker ps -aq --filter "label=com.docker.stack.namespace=$stack")" ] &&
        [ -z "$(docker network ls -q --filter "label=com.docker.stack.namespace=$stack")" ]
}

swarm_teardown() {
    local i
    docker stack rm "$stack" >/dev/null 2>&1
    for ((i = 0; i < 60; i++)); do
        stack_gone && break
        sleep 1
    done
    for ((i = 0; i < 10; i++)); do
        docker volume rm "${stack}_coordinator-data" >/dev/null 2>&1 || true
        [ -z "$(docker volume ls -q --filter "name=^${stack}_")" ] && break
        sleep 1
    done
    docker swarm leave --force >/dev/null 2>&1
    swarm_ours=0
    if [ -z "$gwbridge_before" ]; then
        for ((i = 0; i < 10; i++)); do
            [ -z "$(docker network ls -q --filter name='^docker_gwbridge$')" ] && break
            docker network rm docker_gwbridge >/dev/null 2>&1 || sleep 1
        done
    fi
}

cleanup() {
    local rc=$?
    set +e
    trap - EXIT INT TERM
    if [ "$rc" -ne 0 ]; then
        log "failed (status $rc); diagnostics:"
        docker ps -a --filter "label=com.docker.compose.project=$project" \
            --filter "label=ftw-e2e=$run_id" 2>/dev/null
        dc_cleanup logs --no-color --tail 40 coordinator 2>/dev/null | tail -40
        dc_cleanup logs --no-color --tail 10 worker 2>/dev/null | tail -20
        [ "$swarm_ours" = 1 ] && docker service logs --tail 30 "${stack}_coordinator" 2>&1 | tail -30
    fi
    dc_cleanup down -v --remove-orphans -t 5 >/dev/null 2>&1
    local extra
    extra=$(docker ps -aq --filter "label=ftw-e2e=$run_id")
    [ -n "$extra" ] && docker rm -f $extra >/dev/null 2>&1
    docker network rm "$lan" >/dev/null 2>&1
    [ "$swarm_ours" = 1 ] && swarm_teardown
    [ "${FTW_E2E_KEEP_IMAGE:-0}" = 1 ] || docker image rm "$image" >/dev/null 2>&1
    rm -rf "$work"
    local left
    left=$(compose_leftovers; docker ps -aq --filter "label=ftw-e2e=$run_id"
        docker network ls -q --filter "name=^$lan\$")
    [ -n "$left" ] && log "WARNING: left behind: $left"
    log "cleaned up; total $(($(date +%s) - start)) s"
    exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

# Host-side client: the same binary the image holds, against the published port.
client() { bounded "$ftw" "$@"; }

# Job progress from `ftw jobs` (a header, then one line per job:
# ID STATE DONE/MAX BEST EVALUATIONS NAME). $jobs_cmd is the client to ask.
jobs_cmd=client
job_line() { "$jobs_cmd" jobs 2>/dev/null | awk -v id="$1" '$1 == id' | head -1; }
job_state() { job_line "$1" | awk '{ print $2 }'; }
job_running() { job_state "$1" | grep -qE '^(queued|running)$'; }
job_generation() { job_line "$1" | grep -oE '[0-9]+ */ *[0-9]+' | head -1 | cut -d/ -f1 | tr -d ' '; }
job_past_generation() {
    local g
    g=$(job_generation "$1")
    [ -n "$g" ] && [ "$g" -ge "$2" ]
}

# The coordinator's ftw_workers gauge (connected workers), from the published metrics port.
metric_workers() {
    curl -fsS --max-time 5 "http://127.0.0.1:$metrics_port/metrics" 2>/dev/null |
        awk '$1 == "ftw_workers" { print int($2) }'
}
workers_connected() { [ "$(metric_workers)" = "$1" ]; }

compare_results() { # DIR_A DIR_B LABEL
    cmp "$1/result.json" "$2/result.json" || fail "$3: result.json differs from the embedded run"
    local f
    for f in best.toml best.urdf; do
        if cmp -s "$1/$f" "$2/$f"; then :; else log "note: $3: $f differs from the embedded run"; fi
    done
    log "$3: result.json byte-identical to the embedded run ($(wc -c <"$1/result.json") bytes)"
}

# ---------------------------------------------------------------------------------
log "run $run_id: phases [$phases], budget ${build_budget}s build + ${budget}s run, ${compose[*]}, work dir $work"
export FTW_TOKEN="e2e-$run_id-$RANDOM$RANDOM"
export FTW_WORKER_TOKEN="e2e-worker-$run_id-$RANDOM$RANDOM"
unset FTW_TLS_CERT FTW_TLS_KEY FTW_TLS_CA FTW_COORDINATOR_URL FTW_HEALTH_URL
t0=$(date +%s)
timeout --kill-after=10 "$build_budget" deploy/build-images.sh "$image" ||
    fail "deploy/build-images.sh failed or took over ${build_budget}s"
deadline=$(($(date +%s) + budget))
log "image built in $(($(date +%s) - t0)) s"
[ "$(docker image inspect -f '{{.Config.User}}' "$image")" = "10001:10001" ] || fail "image does not run as 10001"

t0=$(date +%s)
"$ftw" design "$job" --out "$work/embedded" >/dev/null
embedded_s=$(($(date +%s) - t0))
"$ftw" design "$small_job" --out "$work/embedded-small" >/dev/null
log "embedded reference: $job in ${embedded_s} s"

if has_phase compose || has_phase lan; then
    port=$(free_port)
    metrics_port=$(free_port)
    http_port=$(free_port)
    export FTW_PORT=$port FTW_METRICS_PORT=$metrics_port FTW_HTTP_PORT=$http_port
    export FTW_COORDINATOR="http://127.0.0.1:$port"
    t0=$(date +%s)
    dc up -d --scale worker=3
    coord=$(dc ps -q coordinator)
    [ -n "$coord" ] || fail "no coordinator container"
    coord_healthy() { [ "$(docker inspect -f '{{.State.Health.Status}}' "$coord")" = healthy ]; }
    wait_until 90 "coordinator healthy" coord_healthy
    wait_until 30 "gRPC health from the host" client health
    # Logs in as a browser does (the token in the form, a session id back in the cookie),
    # then reads the workers' API with that session.
    dashboard_up() {
        curl -fsS --max-time 5 -c "$work/dashboard-cookies" -o /dev/null \
            --data-urlencode "token=$FTW_TOKEN" "http://127.0.0.1:$http_port/login" >/dev/null 2>&1 &&
            curl -fsS --max-time 5 -b "$work/dashboard-cookies" \
                "http://127.0.0.1:$http_port/api/workers" >/dev/null 2>&1
    }
    wait_until 30 "the dashboard on the published port" dashboard_up
    workers_running() {
        [ "$(docker ps -q --filter "label=com.docker.compose.project=$project" \
            --filter label=com.docker.compose.service=worker --filter status=running | wc -l)" -eq "$1" ]
    }
    wait_until 60 "3 workers running" workers_running 3
    wait_until 60 "3 workers connected (ftw_workers metric)" workers_connected 3
    log "compose up (coordinator healthy, 3 workers) in $(($(date +%s) - t0)) s on 127.0.0.1:$port"
    if env -u FTW_TOKEN "$ftw" jobs >/dev/null 2>&1; then
        fail "the coordinator answered a client without the token"
    fi
    log "a client without FTW_TOKEN is refused"
fi

if has_phase compose; then
    t0=$(date +%s)
    jid=$(client submit "$job")
    [ -n "$jid" ] || fail "submit printed no job id"
    log "submitted $job as $jid"
    wait_until 120 "job $jid past generation 2" job_past_generation "$jid" 2
    victim=$(docker ps -q --filter "label=com.docker.compose.project=$project" \
        --filter label=com.docker.compose.service=worker --filter status=running | head -1)
    docker kill "$victim" >/dev/null
    log "killed worker $victim at generation $(job_generation "$jid")"
    wait_until 60 "job $jid past generation 4" job_past_generation "$jid" 4
    job_running "$jid" || fail "job $jid no longer running before the coordinator restart (job too short?)"
    log "restarting the coordinator at generation $(job_generation "$jid")"
    t1=$(date +%s)
    docker restart -t 10 "$coord" >/dev/null
    t2=$(date +%s)
    wait_until 90 "coordinator healthy after the restart" coord_healthy
    log "coordinator back (docker restart $((t2 - t1)) s, healthy after $(($(date +%s) - t2)) s more); job at generation $(job_generation "$jid" || true)"
    bounded "$ftw" watch "$jid" >"$work/watch.log" 2>&1 || {
        tail -5 "$work/watch.log"
        fail "ftw watch $jid did not report success"
    }
    farm_s=$(($(date +%s) - t0))
    client result "$jid" --out "$work/compose" >/dev/null
    compare_results "$work/embedded" "$work/compose" "compose (3 workers, one killed, coordinator restarted)"
    log "compose job took ${farm_s} s (embedded ${embedded_s} s); killed worker now $(docker inspect -f '{{.State.Status}} (restarts {{.RestartCount}})' "$victim")"
fi

if has_phase lan; then
    t0=$(date +%s)
    dc stop -t 30 worker >/dev/null 2>&1
    wait_until 60 "compose workers stopped" workers_running 0
    docker network create --label "ftw-e2e=$run_id" "$lan" >/dev/null
    docker network connect --alias ftw-coordinator "$lan" "$coord"
    for i in 1 2; do
        docker run -d --name "$project-remote-$i" --hostname "ftw-remote-$i" --label "ftw-e2e=$run_id" \
            --network "$lan" --read-only -e FTW_WORKER_TOKEN -e RUST_LOG=info "$image" \
            worker --coordinator http://ftw-coordinator:50051 >/dev/null
    done
    wait_until 60 "the 2 workers of $lan connected (ftw_workers metric)" workers_connected 2
    for i in 1 2; do
        docker logs "$coord" 2>&1 | grep "worker joined" | grep -q "ftw-remote-$i" ||
            fail "the coordinator did not log worker ftw-remote-$i joining"
    done
    log "2 workers on network $lan joined (no compose worker running)"
    jid=$(client submit "$small_job")
    bounded timeout 180 "$ftw" watch "$jid" >"$work/watch-lan.log" 2>&1 || {
        tail -5 "$work/watch-lan.log"
        fail "job $jid on the second network's workers did not succeed"
    }
    client result "$jid" --out "$work/lan" >/dev/null
    compare_results "$work/embedded-small" "$work/lan" "second network ($small_job)"
    for i in 1 2; do
        [ "$(docker inspect -f '{{.State.Running}}' "$project-remote-$i")" = true ] ||
            fail "remote worker $i is not running"
    done
    docker stop -t 30 "$project-remote-1" "$project-remote-2" >/dev/null
    docker rm "$project-remote-1" "$project-remote-2" >/dev/null
    docker network disconnect "$lan" "$coord"
    docker network rm "$lan" >/dev/null
    log "second network: done in $(($(date +%s) - t0)) s"
fi

if has_phase compose || has_phase lan; then
    t0=$(date +%s)
    dc down -v -t 30 >/dev/null 2>&1
    left=$(compose_leftovers)
    [ -z "$left" ] || fail "docker compose down -v left behind: $left"
    log "compose down -v: nothing left behind ($(($(date +%s) - t0)) s)"
fi

if has_phase swarm; then
    state=$(docker info -f '{{.Swarm.LocalNodeState}}')
    [ "$state" = inactive ] || fail "this engine is already in a swarm ($state); not touching it"
    t0=$(date +%s)
    docker swarm init --advertise-addr 127.0.0.1 >/dev/null
    swarm_ours=1
    # The multi-host route: token and TLS (deploy/gen-tls.sh, as swarm secrets).
    deploy/gen-tls.sh "$work/tls" >/dev/null
    FTW_IMAGE="$image" FTW_WORKERS=1 FTW_TLS_DIR="$work/tls" \
        docker stack deploy --resolve-image never -c deploy/swarm-stack.yml \
        -c deploy/swarm-tls.yml "$stack" >/dev/null
    service_containers() {
        docker ps -q --filter "label=com.docker.swarm.service.name=${stack}_$1" --filter status=running
    }
    swarm_coord_healthy() {
        local c
        c=$(service_containers coordinator | head -1)
        [ -n "$c" ] && [ "$(docker inspect -f '{{.State.Health.Status}}' "$c")" = healthy ]
    }
    swarm_workers() { [ "$(service_containers worker | wc -l)" -eq "$1" ]; }
    wait_until 120 "swarm coordinator healthy" swarm_coord_healthy
    wait_until 60 "1 swarm worker" swarm_workers 1
    log "swarm stack up (token, TLS from secrets) in $(($(date +%s) - t0)) s"
    if sclient jobs --coordinator http://coordinator:50051 >/dev/null 2>&1; then
        fail "swarm: the coordinator answered plain HTTP with TLS on"
    fi
    mkdir -p "$work/swarm"
    chmod 0777 "$work/swarm"
    # The client runs in a container on the stack's attachable overlay network.
    sclient() {
        bounded docker run --rm --label "ftw-e2e=$run_id" --network "${stack}_ftw" --read-only \
            -e FTW_TOKEN -e FTW_COORDINATOR=https://coordinator:50051 -e FTW_TLS_CA=/tls/ca.crt \
            -v "$work/tls/ca.crt:/tls/ca.crt:ro" \
            -v "$repo/examples/jobs:/jobs:ro" -v "$work/swarm:/out" "$image" "$@"
    }
    jobs_cmd=sclient
    t0=$(date +%s)
    jid=$(sclient submit "/jobs/$(basename "$job")")
    [ -n "$jid" ] || fail "swarm: submit printed no job id"
    log "swarm: submitted $jid with 1 worker"
    wait_until 120 "swarm job past generation 3" job_past_generation "$jid" 3
    docker service scale -d "${stack}_worker=3" >/dev/null
    wait_until 90 "3 swarm workers" swarm_workers 3
    job_running "$jid" || fail "swarm job finished before the scale-up completed (job too short?)"
    log "swarm: scaled to 3 workers mid-job, at generation $(job_generation "$jid")"
    sclient watch "$jid" >"$work/watch-swarm.log" 2>&1 || {
        tail -5 "$work/watch-swarm.log"
        fail "swarm: ftw watch $jid did not report success"
    }
    sclient result "$jid" --out /out >/dev/null
    compare_results "$work/embedded" "$work/swarm" "swarm (1 -> 3 workers mid-job)"
    log "swarm job took $(($(date +%s) - t0)) s"
    t0=$(date +%s)
    swarm_teardown
    [ "$(docker info -f '{{.Swarm.LocalNodeState}}')" = inactive ] || fail "swarm not left"
    log "swarm: stack removed, volume removed, swarm left ($(($(date +%s) - t0)) s)"
fi

log "PASS ($phases) in $(($(date +%s) - start)) s"
