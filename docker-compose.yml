# FTW farm on one host: a coordinator and any number of workers.
#
#   deploy/build-images.sh                       # builds the ftw:latest image
#   docker compose up -d --scale worker=3        # (docker-compose with Compose v1)
#   ftw submit examples/jobs/planar3-limits.toml # client on the host, 127.0.0.1:50051
#   docker compose down -v                       # stops and removes everything, data too
#
# Settable from the environment (or an .env file next to this one):
#   FTW_IMAGE         image to run (default ftw:latest)
#   FTW_BIND          host address the ports are published on (default 127.0.0.1;
#                     set the host's LAN address so workers on other machines reach it,
#                     and then set FTW_TOKEN, FTW_WORKER_TOKEN and TLS too)
#   FTW_PORT          host port of the gRPC API (default 50051)
#   FTW_METRICS_PORT  host port of the Prometheus metrics (default 9090)
#   FTW_HTTP_PORT     host port of the web dashboard (default 8080)
#   FTW_TOKEN         client token; when set, clients must present it, and
#   FTW_WORKER_TOKEN  the workers' token (required with FTW_TOKEN, and different:
#                     a client token cannot open a worker session, a worker token
#                     cannot submit); both passed only when set, so unset means "none"
#   COMPOSE_FILE=docker-compose.yml:deploy/compose.tls.yml   turns TLS on, with the
#                     files of deploy/gen-tls.sh in FTW_TLS_DIR (default deploy/tls)
#   RUST_LOG          log filter (default info)
# The host's own FTW_TLS_CA / FTW_COORDINATOR (for the ftw client on the host) are
# not passed in: they name host paths and addresses.

services:
  coordinator:
    image: ${FTW_IMAGE:-ftw:latest}
    command: ["coordinator", "--listen", "0.0.0.0:50051", "--data", "/data", "--metrics", "0.0.0.0:9090", "--http", "0.0.0.0:8080"]
    environment:
      - RUST_LOG=${RUST_LOG:-info}
      - FTW_TOKEN
      - FTW_WORKER_TOKEN
    ports:
      - "${FTW_BIND:-127.0.0.1}:${FTW_PORT:-50051}:50051"
      - "${FTW_BIND:-127.0.0.1}:${FTW_METRICS_PORT:-9090}:9090"
      - "${FTW_BIND:-127.0.0.1}:${FTW_HTTP_PORT:-8080}:8080"
    volumes:
      - coordinator-data:/data
    # scratch has no shell: the exec form runs the binary itself.
    healthcheck:
      test: ["CMD", "ftw", "health", "--coordinator", "http://127.0.0.1:50051"]
      interval: 5s
      timeout: 3s
      retries: 3
      start_period: 20s
    restart: unless-stopped
    # SIGTERM stops the coordinator within a second; should it hang, SIGKILL after 10 s
    # is safe too (each generation is committed before the next starts).
    stop_grace_period: 10s
    read_only: true
    tmpfs: /tmp

  worker:
    image: ${FTW_IMAGE:-ftw:latest}
    command: ["worker", "--coordinator", "http://coordinator:50051"]
    environment:
      - RUST_LOG=${RUST_LOG:-info}
      - FTW_WORKER_TOKEN
    depends_on:
      coordinator:
        condition: service_healthy
    restart: unless-stopped
    # SIGTERM drains: the worker finishes or hands back its tasks before exiting.
    stop_grace_period: 60s
    read_only: true

volumes:
  coordinator-data:
