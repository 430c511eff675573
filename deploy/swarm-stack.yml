# FTW farm across the machines of a Docker swarm: one coordinator, workers anywhere.
#
#   docker swarm init --advertise-addr MANAGER_IP          # on the coordinator's host
#   docker swarm join --token ... MANAGER_IP:2377          # on every other host
#   (load the image on every node: docker save ftw:latest | ssh HOST docker load)
#   docker stack deploy --resolve-image never -c deploy/swarm-stack.yml ftw
#   docker service scale ftw_worker=8                      # any time, also during a job
#
# Workers reach the coordinator over the stack's overlay network by its service name;
# nothing is published. To reach the API from outside the swarm, add
# deploy/swarm-publish.yml (-c deploy/swarm-stack.yml -c deploy/swarm-publish.yml), which
# publishes on every node's interfaces: set FTW_TOKEN, FTW_WORKER_TOKEN (and TLS) first. Clients inside the
# swarm can use the attachable network:
#   docker run --rm --network ftw_ftw ftw:latest jobs --coordinator http://coordinator:50051
# Environment at deploy time: FTW_IMAGE, FTW_WORKERS (initial replicas, default 2),
# FTW_TOKEN and FTW_WORKER_TOKEN (each passed only when set; the worker token is required
# with the client token, and different), RUST_LOG. TLS: add -c deploy/swarm-tls.yml (the
# certificate and key of deploy/gen-tls.sh as swarm secrets).
version: "3.8"

services:
  coordinator:
    image: ${FTW_IMAGE:-ftw:latest}
    command: ["coordinator", "--listen", "0.0.0.0:50051", "--data", "/data", "--metrics", "0.0.0.0:9090"]
    # Listed without a value: passed only when set where `docker stack deploy` runs,
    # so an unset FTW_TOKEN means "no token", not an empty one.
    environment:
      - RUST_LOG=${RUST_LOG:-info}
      - FTW_TOKEN
      - FTW_WORKER_TOKEN
      # Read by the health check below (deploy/swarm-tls.yml makes it https).
      - FTW_COORDINATOR=http://127.0.0.1:50051
    volumes:
      - coordinator-data:/data
    networks: [ftw]
    healthcheck:
      # The URL comes from FTW_COORDINATOR: `docker stack deploy` appends, rather than
      # replaces, a healthcheck test list given again in an override file.
      test: ["CMD", "ftw", "health"]
      interval: 5s
      timeout: 3s
      retries: 3
      start_period: 20s
    # SIGTERM stops the coordinator within a second; should it hang, SIGKILL after 10 s
    # is safe too (each generation is committed before the next starts).
    stop_grace_period: 10s
    read_only: true
    deploy:
      # DNS round-robin instead of a virtual IP: the coordinator is one task, and the
      # VIP needs IPVS in the kernel, which some hosts lack (the test machine does:
      # workers saw "transport error" through the VIP, none through DNS).
      endpoint_mode: dnsrr
      replicas: 1
      # The job store is a local volume: keep the coordinator on one node (the manager
      # here; label a node and constrain on node.labels.* to choose another).
      placement:
        constraints: ["node.role == manager"]
      restart_policy:
        condition: any
        delay: 2s
      # Never two coordinators on one store.
      update_config:
        order: stop-first

  worker:
    image: ${FTW_IMAGE:-ftw:latest}
    command: ["worker", "--coordinator", "http://coordinator:50051"]
    environment:
      - RUST_LOG=${RUST_LOG:-info}
      - FTW_WORKER_TOKEN
    networks: [ftw]
    # SIGTERM drains: a scaled-down worker finishes or hands back its tasks.
    stop_grace_period: 60s
    read_only: true
    deploy:
      replicas: ${FTW_WORKERS:-2}
      restart_policy:
        condition: any
        delay: 2s

networks:
  ftw:
    driver: overlay
    attachable: true

volumes:
  coordinator-data:
