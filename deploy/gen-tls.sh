#!/usr/bin/env bash
# Write a private CA and a coordinator certificate for FTW's TLS.
#
#   deploy/gen-tls.sh DIR [NAME_OR_IP ...]
#
# DIR/ca.crt (give it to workers and clients as FTW_TLS_CA), DIR/server.crt and
# DIR/server.key (FTW_TLS_CERT, FTW_TLS_KEY of the coordinator). The certificate
# names coordinator, localhost and 127.0.0.1 (the compose service and its health
# check) plus every extra NAME_OR_IP (the coordinator host as workers on other
# machines address it). Valid 825 days. Needs openssl.
set -euo pipefail
dir=${1:?usage: deploy/gen-tls.sh DIR [NAME_OR_IP ...]}
shift
mkdir -p "$dir"
san="DNS:coordinator,DNS:ftw-coordinator,DNS:localhost,IP:127.0.0.1"
for n in "$@"; do
    if [[ $n =~ ^[0-9.]+$ || $n == *:* ]]; then san+=",IP:$n"; else san+=",DNS:$n"; fi
done
openssl req -x509 -newkey rsa:3072 -nodes -days 825 -subj "/CN=FTW private CA" \
    -keyout "$dir/ca.key" -out "$dir/ca.crt" 2>/dev/null
openssl req -newkey rsa:3072 -nodes -subj "/CN=ftw-coordinator" \
    -keyout "$dir/server.key" -out "$dir/server.csr" 2>/dev/null
printf 'subjectAltName=%s\nbasicConstraints=CA:FALSE\nkeyUsage=digitalSignature,keyEncipherment\nextendedKeyUsage=serverAuth\n' \
    "$san" >"$dir/server.cnf"
openssl x509 -req -in "$dir/server.csr" -CA "$dir/ca.crt" -CAkey "$dir/ca.key" \
    -CAcreateserial -days 825 -extfile "$dir/server.cnf" -out "$dir/server.crt" 2>/dev/null
rm -f "$dir/server.csr" "$dir/server.cnf" "$dir/ca.srl"
chmod 600 "$dir/ca.key"
# The containers run as uid 10001 and read the key through a bind mount.
if [ "$(id -u)" = 0 ]; then
    chown 10001:10001 "$dir/server.key" && chmod 600 "$dir/server.key"
else
    chmod 644 "$dir/server.key"
    echo "note: $dir/server.key is world-readable so uid 10001 can read it; run as root to chown it" >&2
fi
echo "wrote $dir/ca.crt $dir/server.crt $dir/server.key for $san"
