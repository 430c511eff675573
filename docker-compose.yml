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
#                     and then set FTW_TOKEN and TLS too)
#   FTW_PORT          host port of the gRPC API (default 50051)
#   FTW_METRICS_PORT  host port of the Prometheus metrics (default 9090)
#   FTW_TOKEN         shared token; when set, clients and workers must present it
#   FTW_TLS_DIR       host directory mounted read-only at /etc/ftw/tls (default deploy/tls)
#   FTW_TLS_CERT, FTW_TLS_KEY  PEM paths inside the container (/etc/ftw/tls/...):
#                     the coordinator serves TLS when both are set
#   FTW_TLS_CA        CA the workers (and the health check) trust for https
#   FTW_COORDINATOR_URL  URL workers and the health check use (default
#                     http://coordinator:50051; https://coordinator:50051 with TLS)
#   FTW_HEALTH_URL    URL of the health check inside the coordinator container
#                     (default http://127.0.0.1:50051; https://localhost:50051 with TLS)
#   RUST_LOG          log filter (default info)
# Variables listed without a value below are passed only when set on the host,
# so an unset FTW_TOKEN means "no token", not an empty one.

services:
  coordinator:
    image: ${FTW_IMAGE:-ftw:latest}
    command: ["coordinator", "--listen", "0.0.0.0:50051", "--data", "/data", "--metrics", "0.0.0.0:9090"]
    environment:
      - RUST_LOG=${RUST_LOG:-info}
      - FTW_TOKEN
      - FTW_TLS_CERT
      - FTW_TLS_KEY
      - FTW_TLS_CA
    ports:
      - "${FTW_BIND:-127.0.0.1}:${FTW_PORT:-50051}:50051"
      - "${FTW_BIND:-127.0.0.1}:${FTW_METRICS_PORT:-9090}:9090"
    volumes:
      - coordinator-data:/data
      - ${FTW_TLS_DIR:-./deploy/tls}:/etc/ftw/tls:ro
    # scratch has no shell: the exec form runs the binary itself.
    healthcheck:
      test: ["CMD", "ftw", "health", "--coordinator", "${FTW_HEALTH_URL:-http://127.0.0.1:50051}"]
      interval: 5s
      timeout: 3s
      retries: 3
      start_period: 20s
    restart: unless-stopped
    # The job store survives a SIGKILL (each generation is committed before the next
    # starts); ftw 0.1.0's coordinator does not exit on SIGTERM while workers are
    # connected, so a longer grace only delays every restart.
    stop_grace_period: 10s
    read_only: true
    tmpfs: /tmp

  worker:
    image: ${FTW_IMAGE:-ftw:latest}
    command: ["worker", "--coordinator", "${FTW_COORDINATOR_URL:-http://coordinator:50051}"]
    environment:
      - RUST_LOG=${RUST_LOG:-info}
      - FTW_TOKEN
      - FTW_TLS_CA
    volumes:
      - ${FTW_TLS_DIR:-./deploy/tls}:/etc/ftw/tls:ro
    depends_on:
      coordinator:
        condition: service_healthy
    restart: unless-stopped
    # SIGTERM drains: the worker finishes or hands back its tasks before exiting.
    stop_grace_period: 60s
    read_only: true

volumes:
  coordinator-data:
