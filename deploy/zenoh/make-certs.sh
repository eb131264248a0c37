#!/bin/sh
# Certificates for the bridge over mutual TLS (bridge-tls.json5 and the
# -tls client files): a CA, the bridge's certificate for HOST, and one
# client certificate per role, whose common name is the role the bridge's
# access control knows (operator, viewer).
#
#   deploy/zenoh/make-certs.sh [DIR] [HOST]     (default: deploy/zenoh/certs localhost)
#
# Keep ca.key off the robot; give each machine only its own key.
set -eu
dir=${1:-$(dirname "$0")/certs}
host=${2:-localhost}
mkdir -p "$dir"
cd "$dir"
ec="-newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes"
# shellcheck disable=SC2086
openssl req -x509 $ec -keyout ca.key -out ca.pem -days 825 -subj "/CN=balbot-ca" 2>/dev/null
issue() {
  # shellcheck disable=SC2086
  openssl req $ec -keyout "$1.key" -out "$1.csr" -subj "/CN=$2" 2>/dev/null
  printf 'subjectAltName=%s\nbasicConstraints=CA:FALSE\nextendedKeyUsage=%s\n' "$3" "$4" > "$1.ext"
  openssl x509 -req -in "$1.csr" -CA ca.pem -CAkey ca.key -CAcreateserial -out "$1.pem" -days 825 \
    -extfile "$1.ext" 2>/dev/null
  rm "$1.csr" "$1.ext"
}
issue bridge "$host" "DNS:$host,IP:127.0.0.1" serverAuth
issue operator operator "DNS:operator" clientAuth
issue viewer viewer "DNS:viewer" clientAuth
echo "certificates in $dir: ca.pem, bridge.pem/.key ($host), operator.pem/.key, viewer.pem/.key"
