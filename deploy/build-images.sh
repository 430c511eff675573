#!/usr/bin/env bash
# Build the release `ftw` binary and the `ftw` container image, FROM scratch.
#
#   deploy/build-images.sh [TAG ...]        default tag: ftw:latest
#
# No registry is needed: the image holds the binary built here, the shared
# libraries `ldd` lists for it, the dynamic loader, /etc/passwd and /etc/group
# naming the user ftw (10001) and an empty /data owned by it. Coordinator and
# worker are this one image with different commands (docker-compose.yml).
# Env: FTW_SKIP_CARGO=1 reuses an existing target/release/ftw.
set -euo pipefail
cd "$(dirname "$0")/.."

tags=("$@")
[ ${#tags[@]} -gt 0 ] || tags=(ftw:latest)
uid=10001

if [ "${FTW_SKIP_CARGO:-0}" != 1 ]; then
    cargo build --release --locked -p ftw
fi
bin=target/release/ftw
[ -x "$bin" ] || { echo "error: $bin missing (run without FTW_SKIP_CARGO)" >&2; exit 2; }

stage=target/deploy
root=$stage/rootfs
rm -rf "$stage"
mkdir -p "$root/usr/local/bin" "$root/etc" "$root/data" "$root/tmp"
chmod 1777 "$root/tmp"
# The release profile keeps line tables for backtraces; the image does not need them.
strip --strip-all -o "$root/usr/local/bin/ftw" "$bin"

# Shared libraries and the loader, at the paths the binary asks for. ldd prints
# either `name => /path (addr)` or `/path (addr)` (the loader).
ldd_out=$(ldd "$bin" 2>&1) || true
if grep -q 'not found' <<<"$ldd_out"; then
    echo "error: unresolved shared library:" >&2; echo "$ldd_out" >&2; exit 2
fi
libs=$(awk '{ for (i = 1; i <= NF; i++) if ($i ~ /^\//) { print $i; break } }' <<<"$ldd_out")
for lib in $libs; do
    mkdir -p "$root$(dirname "$lib")"
    cp -L "$lib" "$root$lib"
done
# The ELF interpreter may not be listed by ldd under the same path; make sure it is there.
interp=$(readelf -l "$bin" | sed -n 's/.*Requesting program interpreter: \(.*\)]/\1/p')
if [ -n "$interp" ] && [ ! -e "$root$interp" ]; then
    mkdir -p "$root$(dirname "$interp")"
    cp -L "$interp" "$root$interp"
fi

cat >"$root/etc/passwd" <<PASSWD
root:x:0:0:root:/:/sbin/nologin
ftw:x:$uid:$uid:ftw:/data:/sbin/nologin
PASSWD
cat >"$root/etc/group" <<GROUP
root:x:0:
ftw:x:$uid:
GROUP
# glibc resolves service names (coordinator) through Docker's DNS; say so explicitly.
echo 'hosts: files dns' >"$root/etc/nsswitch.conf"

# Everything root-owned and read-only but /data (uid 10001) and /tmp; fixed mtimes
# so the same binary gives the same layer.
tar_opts=(--numeric-owner --mtime=@0 --sort=name -C "$root")
tar "${tar_opts[@]}" --owner=0 --group=0 -cf "$stage/rootfs.tar" \
    $(cd "$root" && ls -A | grep -v '^data$')
tar "${tar_opts[@]}" --owner=$uid --group=$uid -rf "$stage/rootfs.tar" data

# The legacy builder needs no helper images; BuildKit only if buildx is installed.
if ! docker buildx version >/dev/null 2>&1; then
    export DOCKER_BUILDKIT=0
fi
version=$("$bin" --version | awk '{ print $2 }')
revision=$(git rev-parse --short HEAD 2>/dev/null || echo unknown)
tag_args=()
for t in "${tags[@]}"; do tag_args+=(-t "$t"); done
docker build -q -f deploy/Dockerfile \
    --label org.opencontainers.image.title=ftw \
    --label org.opencontainers.image.version="$version" \
    --label org.opencontainers.image.revision="$revision" \
    "${tag_args[@]}" . >/dev/null

size=$(docker image inspect -f '{{.Size}}' "${tags[0]}")
echo "built ${tags[*]} (ftw $version, $revision): $((size / 1024)) KiB, user $uid"
