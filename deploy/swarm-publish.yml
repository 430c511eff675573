# Publishes the coordinator's API and metrics on every swarm node (routing mesh).
# Swarm cannot bind a published port to one address: with this file the API is open
# to the network, so set FTW_TOKEN and TLS when deploying.
#   docker stack deploy --resolve-image never -c deploy/swarm-stack.yml -c deploy/swarm-publish.yml ftw
version: "3.8"
services:
  coordinator:
    ports:
      - target: 50051
        published: ${FTW_PORT:-50051}
        protocol: tcp
      - target: 9090
        published: ${FTW_METRICS_PORT:-9090}
        protocol: tcp
