#!/usr/bin/env bash
# Makes the two base images the container test builds the pmtg-server image
# from, out of Debian packages, for machines that reach no image registry
# (this project's CI): debootstrap into a folder, then `podman import`.
#
#   localhost/pmtg-runtime-base:bookworm  debootstrap --variant=minbase bookworm,
#                                         docs, manuals and apt lists removed
#   localhost/pmtg-builder-base:bookworm  minbase + gcc and libc6-dev, with this
#                                         machine's Rust toolchain (`rustc --print
#                                         sysroot`: bin, lib, libexec) copied in,
#                                         since Debian's rustc is too old for
#                                         edition 2024, and this machine's CA
#                                         bundle (for crates.io through its network)
#
# Users with a registry do not need this: the Dockerfile's defaults are the
# public rust:1.95-bookworm and debian:bookworm-slim images.
#
# Usage: deploy/container/local-bases.sh [WORKDIR]   (default: target/container-bases)
# Needs root (debootstrap), podman, and the Debian mirror apt uses. Images
# that exist already are kept (delete them with `podman rmi` to rebuild).
set -euo pipefail
cd "$(dirname "$0")/../.."
work="${1:-target/container-bases}"
mirror="${PMTG_DEBIAN_MIRROR:-http://deb.debian.org/debian}"
mkdir -p "$work"

have() { podman image exists "$1"; }

slim() {  # what a runtime image does not need
  rm -rf "$1"/usr/share/doc/* "$1"/usr/share/man/* "$1"/usr/share/info/* "$1"/var/lib/apt/lists/* \
    "$1"/var/cache/apt/archives/*.deb "$1"/var/log/*.log
  find "$1"/usr/share/locale -mindepth 1 -maxdepth 1 ! -name 'C.UTF-8' -exec rm -rf {} + 2>/dev/null || true
}

if ! have localhost/pmtg-runtime-base:bookworm; then
  echo "debootstrap: the runtime base (minbase bookworm)"
  rm -rf "$work/runtime"
  debootstrap --variant=minbase bookworm "$work/runtime" "$mirror" >"$work/runtime.log" 2>&1 \
    || { tail -20 "$work/runtime.log"; exit 1; }
  slim "$work/runtime"
  tar -C "$work/runtime" -c . | podman import \
    --change 'ENV PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin' \
    --change 'CMD ["/bin/bash"]' - localhost/pmtg-runtime-base:bookworm
  rm -rf "$work/runtime"
fi

if ! have localhost/pmtg-builder-base:bookworm; then
  sysroot="$(rustc --print sysroot)"
  echo "debootstrap: the builder base (minbase bookworm + gcc, libc6-dev, ca-certificates; Rust from $(rustc --version))"
  rm -rf "$work/builder"
  debootstrap --variant=minbase --include=gcc,libc6-dev,ca-certificates bookworm "$work/builder" "$mirror" \
    >"$work/builder.log" 2>&1 || { tail -20 "$work/builder.log"; exit 1; }
  slim "$work/builder"
  # The build downloads crates: trust what this machine trusts (a network
  # that re-signs TLS with its own CA needs it; elsewhere it is Debian's list).
  cp /etc/ssl/certs/ca-certificates.crt "$work/builder/etc/ssl/certs/ca-certificates.crt"
  mkdir -p "$work/builder/usr/local/rust"
  cp -a "$sysroot/bin" "$sysroot/lib" "$work/builder/usr/local/rust/"
  [ -d "$sysroot/libexec" ] && cp -a "$sysroot/libexec" "$work/builder/usr/local/rust/"
  tar -C "$work/builder" -c . | podman import \
    --change 'ENV PATH=/usr/local/rust/bin:/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin' \
    --change 'ENV CARGO_HOME=/usr/local/cargo' \
    --change 'CMD ["/bin/bash"]' - localhost/pmtg-builder-base:bookworm
  rm -rf "$work/builder"
fi
podman images --format '{{.Repository}}:{{.Tag}} {{.Size}}' | grep pmtg-.*-base
