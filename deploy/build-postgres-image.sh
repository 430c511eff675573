#!/usr/bin/env bash
# Build a PostgreSQL image FROM scratch from this host's Debian PostgreSQL 15
# (apt-get install postgresql busybox-static), for the compose variant with the
# job store in PostgreSQL (deploy/compose.postgres.yml, FTW_POSTGRES_IMAGE) where
# no registry can be reached; elsewhere the official postgres:15-bookworm does.
#
#   deploy/build-postgres-image.sh [TAG]        default tag: ftw-postgres:local
#
# The image holds the server's programs, their shared libraries and data files,
# the time zones, a static busybox for the entry point's shell
# (deploy/postgres/entrypoint.sh), and runs as postgres (999).
set -euo pipefail
cd "$(dirname "$0")/.."
tag=${1:-ftw-postgres:local}
pg=/usr/lib/postgresql/15
[ -x "$pg/bin/postgres" ] || { echo "error: $pg/bin/postgres missing (apt-get install postgresql)" >&2; exit 2; }
[ -x /bin/busybox ] && file -L /bin/busybox | grep -q 'statically linked' ||
    { echo "error: a static /bin/busybox is needed (apt-get install busybox-static)" >&2; exit 2; }

stage=target/deploy-postgres
root=$stage/rootfs
rm -rf "$stage"
mkdir -p "$root/bin" "$root/etc" "$root/tmp" "$root/var/lib/postgresql/data" "$root/var/run/postgresql" \
    "$root/usr/share" "$root/usr/local/bin" "$(dirname "$root$pg")"
chmod 1777 "$root/tmp"
cp -a "$pg" "$root$pg"
cp -a /usr/share/postgresql "$root/usr/share/postgresql"
cp -a /usr/share/zoneinfo "$root/usr/share/zoneinfo"
cp /bin/busybox "$root/bin/busybox"
for applet in sh cat rm printf echo mkdir; do ln -sf busybox "$root/bin/$applet"; done
cp deploy/postgres/entrypoint.sh "$root/usr/local/bin/ftw-postgres-entrypoint"

# Shared libraries of every program and module, and the loader.
for f in "$pg"/bin/* "$pg"/lib/*.so; do
    ldd "$f" 2>/dev/null | awk '{ for (i = 1; i <= NF; i++) if ($i ~ /^\//) { print $i; break } }'
done | sort -u | while read -r lib; do
    mkdir -p "$root$(dirname "$lib")"
    cp -L "$lib" "$root$lib"
done

cat >"$root/etc/passwd" <<PASSWD
root:x:0:0:root:/:/sbin/nologin
postgres:x:999:999:PostgreSQL:/var/lib/postgresql:/bin/sh
PASSWD
cat >"$root/etc/group" <<GROUP
root:x:0:
postgres:x:999:
GROUP
echo 'hosts: files dns' >"$root/etc/nsswitch.conf"

cat >"$stage/Dockerfile" <<'DOCKERFILE'
FROM scratch
COPY --chown=999:999 rootfs/ /
ENV PATH=/usr/lib/postgresql/15/bin:/bin PGDATA=/var/lib/postgresql/data LANG=C
USER 999:999
VOLUME /var/lib/postgresql/data
EXPOSE 5432
ENTRYPOINT ["/usr/local/bin/ftw-postgres-entrypoint"]
DOCKERFILE
docker build -q -t "$tag" "$stage" >/dev/null
echo "$tag"
