# The job store in PostgreSQL for docker-compose.yml, with a standby coordinator:
# a `postgres` service (its data on a volume, not published), the coordinator on
# `--store`, and `coordinator-standby` on the same database. One leads (a lease row in
# the database, renewed every 3 s, fencing every write); the other stands by without
# listening, and takes over, resuming every job from its last stored generation, when
# the leader's lease runs out (10 s). Both answer to the name `coordinator` on the
# compose network, so workers reach whichever leads (they reconnect by themselves).
#   COMPOSE_FILE=docker-compose.yml:deploy/compose.postgres.yml docker compose up -d --scale worker=3
#   ftw jobs                                       # the leader, 127.0.0.1:50051
#   ftw jobs --coordinator http://127.0.0.1:50051,http://127.0.0.1:50052  # whichever leads
# FTW_POSTGRES_PASSWORD (default ftw) is the database password; the database is on the
# compose network only. FTW_STANDBY_PORT (default 50052) publishes the standby's gRPC.
# SQLite to PostgreSQL: `ftw store migrate --from DIR --to postgres://...` with the
# coordinators stopped (README "The farm").
services:
  postgres:
    image: ${FTW_POSTGRES_IMAGE:-postgres:15-bookworm}
    environment:
      - POSTGRES_USER=ftw
      - POSTGRES_PASSWORD=${FTW_POSTGRES_PASSWORD:-ftw}
      - POSTGRES_DB=ftw
    volumes:
      - postgres-data:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD", "pg_isready", "-U", "ftw", "-d", "ftw"]
      interval: 2s
      timeout: 3s
      retries: 15
    restart: unless-stopped

  coordinator:
    command: ["coordinator", "--listen", "0.0.0.0:50051",
              "--store", "postgres://ftw:${FTW_POSTGRES_PASSWORD:-ftw}@postgres:5432/ftw",
              "--metrics", "0.0.0.0:9090", "--http", "0.0.0.0:8080"]
    depends_on:
      postgres:
        condition: service_healthy
    networks:
      default:
        aliases: [coordinator]

  coordinator-standby:
    image: ${FTW_IMAGE:-ftw:latest}
    command: ["coordinator", "--listen", "0.0.0.0:50051",
              "--store", "postgres://ftw:${FTW_POSTGRES_PASSWORD:-ftw}@postgres:5432/ftw",
              "--metrics", "0.0.0.0:9090"]
    environment:
      - RUST_LOG=${RUST_LOG:-info}
      - FTW_TOKEN
      - FTW_WORKER_TOKEN
    ports:
      - "${FTW_BIND:-127.0.0.1}:${FTW_STANDBY_PORT:-50052}:50051"
    # It starts once the first coordinator leads, so that `coordinator` is the leader
    # the workers' start waits for (after a failover either may lead).
    depends_on:
      postgres:
        condition: service_healthy
      coordinator:
        condition: service_healthy
    networks:
      default:
        aliases: [coordinator]
    # Unhealthy while it stands by (it does not listen); healthy once it leads.
    healthcheck:
      test: ["CMD", "ftw", "health", "--coordinator", "http://127.0.0.1:50051"]
      interval: 5s
      timeout: 3s
      retries: 3
    restart: unless-stopped
    stop_grace_period: 10s
    read_only: true
    tmpfs: /tmp

volumes:
  postgres-data:
