#!/usr/bin/env bash
# A throwaway PostgreSQL server for the tests of the PostgreSQL job store
# (README "Set-up"): a fresh cluster in DIR, listening on 127.0.0.1:PORT only,
# trusting local connections (it holds nothing but test databases).
#
#   tests/farm/postgres.sh start DIR [PORT]   prints the server's URL
#   tests/farm/postgres.sh stop DIR           stops it (the cluster stays in DIR)
#   tests/farm/postgres.sh restart DIR        starts a stopped cluster again
#
# Debian: `apt-get install postgresql` (any version; its tools are found under
# /usr/lib/postgresql/*/bin). As root the server runs as user `postgres` (it
# refuses to run as root), otherwise as the calling user.
#   export FTW_TEST_POSTGRES_URL=$(tests/farm/postgres.sh start /tmp/ftw-pg 55432)
set -euo pipefail

usage() { echo "usage: $0 start DIR [PORT] | stop DIR | restart DIR" >&2; exit 2; }
[ $# -ge 2 ] || usage
cmd=$1
dir=$2
port=${3:-55432}

bin=""
if command -v pg_config >/dev/null && [ -x "$(pg_config --bindir)/initdb" ]; then
    bin=$(pg_config --bindir)
else
    for d in /usr/lib/postgresql/*/bin; do [ -x "$d/initdb" ] && bin=$d; done
fi
[ -n "$bin" ] || { echo "$0: no initdb found: install PostgreSQL (Debian: apt-get install postgresql)" >&2; exit 1; }

# Runs a server tool as the user that owns the cluster.
as_owner() {
    if [ "$(id -u)" = 0 ]; then
        runuser -u postgres -- "$@"
    else
        "$@"
    fi
}

case "$cmd" in
start)
    mkdir -p "$dir"
    if [ "$(id -u)" = 0 ]; then
        chown postgres: "$dir"
        runuser -u postgres -- test -w "$dir" \
            || { echo "$0: user postgres cannot reach $dir (a parent directory is closed to it)" >&2; exit 1; }
    fi
    if [ ! -f "$dir/PG_VERSION" ]; then
        log="$(dirname "$dir")/$(basename "$dir").initdb.log"
        as_owner "$bin/initdb" -D "$dir" -U postgres --auth=trust -E UTF8 --no-sync >"$log" 2>&1 \
            || { cat "$log" >&2; exit 1; }
        echo "include_if_exists 'ftw.conf'" | as_owner tee -a "$dir/postgresql.conf" >/dev/null
    fi
    # 127.0.0.1 only; 200 connections (the tests open databases of their own,
    # in parallel); fsync off: a test server, its data is thrown away.
    printf '%s\n' "listen_addresses = '127.0.0.1'" "port = $port" \
        "unix_socket_directories = '$dir'" "max_connections = 200" "fsync = off" \
        | as_owner tee "$dir/ftw.conf" >/dev/null
    # Started already (a second `start`): its URL again.
    if ! as_owner "$bin/pg_ctl" -D "$dir" status >/dev/null 2>&1; then
        as_owner "$bin/pg_ctl" -D "$dir" -l "$dir/server.log" -w -t 30 start >/dev/null
    fi
    echo "postgres://postgres@127.0.0.1:$port/postgres"
    ;;
restart)
    as_owner "$bin/pg_ctl" -D "$dir" -l "$dir/server.log" -w -t 30 start >/dev/null
    ;;
stop)
    as_owner "$bin/pg_ctl" -D "$dir" -m fast -w -t 30 stop >/dev/null
    ;;
*) usage ;;
esac
