#!/usr/bin/env bash
# Builds the example clients (issue 16): TypeScript on Node (npm ci, tsc)
# and C++ (Debian's libgrpc++-dev and protobuf-compiler-grpc, make).
# Installs the Debian packages when they are missing and it runs as root.
set -euo pipefail
cd "$(dirname "$0")"
need=()
for p in libgrpc++-dev libprotobuf-dev protobuf-compiler protobuf-compiler-grpc pkg-config; do
  dpkg -s "$p" >/dev/null 2>&1 || need+=("$p")
done
if [ ${#need[@]} -gt 0 ]; then
  if [ "$(id -u)" = 0 ]; then
    apt-get update -qq && apt-get install -y -qq --no-install-recommends "${need[@]}"
  else
    echo "clients/build.sh: install ${need[*]} (Debian packages) first" >&2
    exit 1
  fi
fi
command -v node >/dev/null || { echo "clients/build.sh: Node.js (node, npm) is needed" >&2; exit 1; }
(cd typescript && npm ci --no-audit --no-fund --loglevel=error && npx tsc -p .)
make -C cpp
