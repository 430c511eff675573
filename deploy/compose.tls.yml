# TLS for docker-compose.yml: the coordinator serves TLS with the certificate of
# deploy/gen-tls.sh; workers and the health check verify it against the private CA.
#   deploy/gen-tls.sh deploy/tls [HOST_NAME_OR_IP ...]
#   COMPOSE_FILE=docker-compose.yml:deploy/compose.tls.yml docker compose up -d --scale worker=3
#   FTW_TLS_CA=deploy/tls/ca.crt ftw jobs --coordinator https://127.0.0.1:50051
# FTW_TLS_DIR (default deploy/tls) is the host directory holding ca.crt, server.crt
# and server.key; it is mounted read-only at /etc/ftw/tls.
services:
  coordinator:
    environment:
      - FTW_TLS_CERT=/etc/ftw/tls/server.crt
      - FTW_TLS_KEY=/etc/ftw/tls/server.key
      - FTW_TLS_CA=/etc/ftw/tls/ca.crt
    volumes:
      - ${FTW_TLS_DIR:-./deploy/tls}:/etc/ftw/tls:ro
    healthcheck:
      test: ["CMD", "ftw", "health", "--coordinator", "https://localhost:50051"]

  worker:
    command: ["worker", "--coordinator", "https://coordinator:50051"]
    environment:
      - FTW_TLS_CA=/etc/ftw/tls/ca.crt
    volumes:
      - ${FTW_TLS_DIR:-./deploy/tls}:/etc/ftw/tls:ro
