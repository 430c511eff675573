# TLS for deploy/swarm-stack.yml: the files of deploy/gen-tls.sh become swarm secrets
# (held encrypted by the managers, mounted in memory only where a task runs).
#   deploy/gen-tls.sh deploy/tls MANAGER_NAME_OR_IP
#   docker stack deploy --resolve-image never -c deploy/swarm-stack.yml -c deploy/swarm-tls.yml ftw
# FTW_TLS_DIR overrides the directory (relative paths are relative to deploy/).
# Clients then use https://coordinator:50051 with FTW_TLS_CA=the ca.crt.
version: "3.8"

services:
  coordinator:
    environment:
      - FTW_TLS_CERT=/run/secrets/ftw-server.crt
      - FTW_TLS_KEY=/run/secrets/ftw-server.key
      - FTW_TLS_CA=/run/secrets/ftw-ca.crt
      - FTW_COORDINATOR=https://localhost:50051
    secrets:
      - {source: ftw-ca, target: ftw-ca.crt, mode: 0444}
      - {source: ftw-server-crt, target: ftw-server.crt, mode: 0444}
      - {source: ftw-server-key, target: ftw-server.key, uid: "10001", gid: "10001", mode: 0400}
    # (the health check reads FTW_COORDINATOR, see deploy/swarm-stack.yml)

  worker:
    command: ["worker", "--coordinator", "https://coordinator:50051"]
    environment:
      - FTW_TLS_CA=/run/secrets/ftw-ca.crt
    secrets:
      - {source: ftw-ca, target: ftw-ca.crt, mode: 0444}

secrets:
  ftw-ca:
    file: ${FTW_TLS_DIR:-./tls}/ca.crt
  ftw-server-crt:
    file: ${FTW_TLS_DIR:-./tls}/server.crt
  ftw-server-key:
    file: ${FTW_TLS_DIR:-./tls}/server.key
