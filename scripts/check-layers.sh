#!/usr/bin/env bash
# The crate layering of docs/architecture.md, checked on the resolved
# dependency graph (normal dependencies, transitively): the domain never
# links transport, the clients never link the server or the physics.
set -euo pipefail
cd "$(dirname "$0")/.."
fail=0
deps() {
  # fuzz/ is its own workspace (cargo-fuzz builds it with its own flags).
  if [ "$1" = pmtg-fuzz ]; then
    cargo tree --locked --manifest-path fuzz/Cargo.toml -e normal --prefix none | awk '{print $1}' | sort -u
  else
    cargo tree --locked -e normal --prefix none -p "$1" | awk '{print $1}' | sort -u
  fi
}
forbid() {
  local crate=$1; shift
  local have; have=$(deps "$crate")
  for bad in "$@"; do
    if grep -qx "$bad" <<<"$have"; then
      echo "layering: $crate links $bad (docs/architecture.md forbids it)" >&2
      fail=1
    fi
  done
}
forbid pmtg-core tonic prost rapier3d pmtg-envs pmtg-proto pmtg-server
forbid pmtg-envs tonic prost pmtg-proto pmtg-server
forbid pmtg-proto rapier3d pmtg-envs pmtg-server
forbid pmtg-client-native rapier3d pmtg-envs pmtg-server
forbid pmtg-ars pmtg-server
forbid pmtg-fidelity tonic pmtg-server
forbid pmtg-fuzz pmtg-server
[ "$fail" = 0 ] && echo "layering: ok (core and envs link no transport; clients and the fuzz target link no server; clients no rapier3d)"
exit "$fail"
