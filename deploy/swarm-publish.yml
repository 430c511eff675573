# Publishes the coordinator's API and metrics on the node that runs it (the manager,
# see the placement constraint), on all its interfaces: swarm cannot bind a published
# port to one address, so with this file the API is open to the network; set FTW_TOKEN
# and TLS when deploying. Host mode, because the coordinator's endpoint_mode dnsrr
# leaves no routing mesh.
#   docker stack deploy --resolve-image never -c deploy/swarm-stack.yml -c deploy/swarm-publish.yml ftw
version: "3.8"
services:
  coordinator:
    ports:
      - target: 50051
        published: ${FTW_PORT:-50051}
        protocol: tcp
        mode: host
      - target: 9090
        published: ${FTW_METRICS_PORT:-9090}
        protocol: tcp
        mode: host
