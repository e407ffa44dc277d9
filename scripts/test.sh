#!/usr/bin/env bash
# The whole test suite, from a fresh clone: formatting, lints, Rust tests,
# and the Python client's tests against the real server binary.
# Installs what it needs itself (a Python venv in .venv with the client's
# test extra); Rust crates come from crates.io; no system protoc is needed.
set -euo pipefail
cd "$(dirname "$0")/.."

# Each step says when it starts (minutes since the start); about 35-40 minutes
# on a fresh 2-core machine, most of it first builds (README.md).
T0=$(date +%s)
step() { printf '\n==> [%s min] %s\n' "$(( ($(date +%s) - T0) / 60 ))" "$*"; }
# pip, showing what it fetches and builds as it goes; a failed install fails the script (pipefail).
pip_install() {
  "$@" --progress-bar off 2>&1 | { grep --line-buffered -E "^(Collecting|Building wheel|Successfully|ERROR)" || true; }
}

step "rustfmt"
cargo fmt --all -- --check

step "clippy (-D warnings)"
cargo clippy --workspace --all-targets --locked -- -D warnings

step "crate layering (docs/architecture.md)"
bash scripts/check-layers.sh

step "cargo test"
cargo test --workspace --locked

step "load test: 64 clients on one server, trajectories checked against each client stepped alone"
cargo build --locked -p pmtg-server --bin pmtg-load
./target/debug/pmtg-load --clients 1,2,4,64

# cargo-fuzz on the stable toolchain: RUSTC_BOOTSTRAP lets it pass its -Z
# flags; without a sanitizer (-s none) libFuzzer still finds panics, which
# is what a memory-safe target can do wrong. PMTG_SKIP_FUZZ=1 skips it.
if [ "${PMTG_SKIP_FUZZ:-0}" != "1" ]; then
  step "fuzz: request decoding and validation for ${PMTG_FUZZ_SECONDS:-60} s"
  # cargo-fuzz pinned; its first build of the target takes about 8 minutes.
  if [ "$(cargo fuzz --version 2>/dev/null)" != "cargo-fuzz 0.13.2" ]; then
    cargo install --locked cargo-fuzz --version 0.13.2
  fi
  (cd fuzz && RUSTC_BOOTSTRAP=1 cargo fuzz build -s none requests)
  (cd fuzz && RUSTC_BOOTSTRAP=1 cargo fuzz run -s none requests -- \
    -max_total_time="${PMTG_FUZZ_SECONDS:-60}" -rss_limit_mb=4096 -print_final_stats=1 2>&1 | tail -n 15)
fi

PY=${PYTHON:-python3}
# A venv at $1 (kept between runs) with a current pip.
venv_at() {
  [ -x "$1/bin/python" ] || "$PY" -m venv "$1"
  "$1/bin/python" -m pip install --quiet --upgrade pip
}
cargo build --locked -p pmtg-server --bin pmtg-server
export PMTG_SERVER_BIN="$PWD/target/debug/pmtg-server"

# The client as a Python-only user installs it: no Rust toolchain on PATH, a
# fresh HOME (so nothing finds ~/.cargo or ~/.rustup); pip's own settings and
# proxies pass through. It must install, and run on grpcio.
step "python client on a Python-only machine (env -i, no cargo): install, then pytest on grpcio"
rm -rf .venv-py
"$PY" -m venv .venv-py
PYONLY_HOME=$(mktemp -d)
keep=$(env | grep -E '^(PIP_[A-Z_]*|https?_proxy|HTTPS?_PROXY|no_proxy|NO_PROXY)=' || true)
t0=$(date +%s)
# shellcheck disable=SC2086
pip_install env -i PATH=/usr/local/bin:/usr/bin:/bin HOME="$PYONLY_HOME" $keep \
  .venv-py/bin/python -m pip install "./client-py[test]"
echo "python-only install: $(( $(date +%s) - t0 )) s"
rm -rf "$PYONLY_HOME"
.venv-py/bin/python -c 'import pmtg_client.connection as c; assert c._native_module() is None, "a native transport got installed"'
(cd client-py && PMTG_TRANSPORT=grpcio ../.venv-py/bin/python -m pytest -q -p no:cacheprovider)

step "python client with the native transport (client-py/native: maturin, Rust)"
venv_at .venv
t0=$(date +%s)
pip_install .venv/bin/python -m pip install "./client-py[test]" ./client-py/native
echo "install with the native transport: $(( $(date +%s) - t0 )) s"
# The browser-replay test opens the page in Debian's headless chromium
# (WebGL in software, SwiftShader); about 1 min to install on a fresh
# machine. PMTG_SKIP_BROWSER=1 skips the install, and the test then skips.
if [ "${PMTG_SKIP_BROWSER:-0}" != "1" ]; then
  step "chromium for the browser-replay test (Debian's chromium)"
  if ! command -v chromium >/dev/null; then
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends chromium
  fi
  chromium --version
  export PMTG_REQUIRE_CHROMIUM=1
fi
step "pytest (client-py, transport=native)"
(cd client-py && PMTG_TRANSPORT=native ../.venv/bin/python -m pytest -q -p no:cacheprovider)

# The example clients in two more languages (issue 16): TypeScript on Node
# and C++ (Debian's libgrpc++-dev), built, then run against a real server and
# checked against the Python client's and pmtg-ars's reports for the same
# actions. About 1 minute (apt, npm ci, the C++ build). PMTG_SKIP_CLIENTS=1 skips it.
if [ "${PMTG_SKIP_CLIENTS:-0}" != "1" ]; then
  step "example clients: TypeScript (npm ci, tsc) and C++ (make)"
  bash clients/build.sh
  cargo build --locked -p pmtg-ars
  step "pytest (clients/: the same suite reports from TypeScript, C++, Python and Rust)"
  PMTG_ARS_BIN="$PWD/target/debug/pmtg-ars" .venv/bin/python -m pytest -q -p no:cacheprovider clients/tests
fi

# Scaling out (issue 11, deploy/): pmtg-ars spreading rollouts over three
# local replicas while one is SIGKILLed, one hangs and one drains (the curve
# must equal in-process), the Kubernetes manifests against the API schemas,
# and the container image: its two bases made from Debian packages
# (debootstrap; no registry is reachable here), the multi-stage build, then
# health, an episode with token and TLS, and a SIGTERM stop. About 8 min on
# a fresh machine, most of it the image's release build. PMTG_SKIP_CONTAINERS=1
# skips the image (its test then skips).
step "scaling out: python packages for deploy/tests (kubernetes-validate)"
pip_install .venv/bin/python -m pip install -r deploy/tests/requirements.txt
cargo build --locked -p pmtg-ars
if [ "${PMTG_SKIP_CONTAINERS:-0}" != "1" ]; then
  step "container image: podman, the bases from Debian packages, the build"
  if ! command -v podman >/dev/null || ! command -v runc >/dev/null || ! command -v debootstrap >/dev/null; then
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
      podman runc debootstrap uidmap slirp4netns containernetworking-plugins netavark aardvark-dns \
      fuse-overlayfs openssl
  fi
  podman --version
  export CONTAINERS_CONF="$PWD/deploy/container/ci-containers.conf"
  t0=$(date +%s)
  bash deploy/container/local-bases.sh
  echo "bases: $(( $(date +%s) - t0 )) s"
  t0=$(date +%s)
  podman build --quiet -t localhost/pmtg-server:ci -f deploy/container/Dockerfile \
    --build-arg BUILDER_IMAGE=localhost/pmtg-builder-base:bookworm \
    --build-arg RUNTIME_IMAGE=localhost/pmtg-runtime-base:bookworm .
  echo "image build: $(( $(date +%s) - t0 )) s, $(podman image inspect localhost/pmtg-server:ci --format '{{.Size}}') bytes"
  export PMTG_IMAGE=localhost/pmtg-server:ci PMTG_REQUIRE_CONTAINERS=1
fi
step "pytest (deploy/tests: fan-out under faults, Kubernetes manifests, the container)"
(cd deploy/tests && PMTG_ARS_BIN="$PWD/../../target/debug/pmtg-ars" \
  ../../.venv/bin/python -m pytest -q -p no:cacheprovider)

# The cross-simulator suite: this project's Minitaur against the reference,
# pybullet 3.2.7's MinitaurGymEnv, in its own venv (.venv-ref; the client
# never depends on pybullet). About 1.5 min plus a 100 MB wheel on a fresh
# machine. PMTG_SKIP_REFERENCE=1 skips it.
if [ "${PMTG_SKIP_REFERENCE:-0}" != "1" ]; then
  step "python venv with the reference simulator (pybullet 3.2.7)"
  venv_at .venv-ref
  echo "installing pybullet 3.2.7 (a 100 MB wheel)"
  pip_install .venv-ref/bin/python -m pip install -r reference/requirements.txt
  cargo build --locked -p pmtg-fidelity
  step "pytest (reference/: the cross-simulator suite, about 1.5 min)"
  (cd reference && PMTG_FIDELITY_BIN="$PWD/../target/debug/pmtg-fidelity" \
    ../.venv-ref/bin/python -m pytest -q -p no:cacheprovider -rxX tests)
fi

# Stable-Baselines3 (torch) lives in its own venv so that the client's own
# tests above prove they need no torch: the client's SB3 adapter and the PPO
# experiments' package (training/, pmtg-train). PMTG_SKIP_SB3=1 skips this part.
if [ "${PMTG_SKIP_SB3:-0}" != "1" ]; then
  step "python venv with stable-baselines3 (torch) and the PPO package"
  venv_at .venv-train
  echo "installing stable-baselines3 and torch (about 5 GB, a few minutes the first time)"
  pip_install .venv-train/bin/python -m pip install "./client-py[sb3,test]" "./training[test]"
  step "pytest (client-py SB3 adapter, training/)"
  (cd client-py && ../.venv-train/bin/python -m pytest -q -p no:cacheprovider tests/test_sb3.py)
  (cd training && ../.venv-train/bin/python -m pytest -q -p no:cacheprovider tests)
  # Ray RLlib (issue 11): the client's `ray` extra in the same venv (it reuses
  # torch; RLlib pins gymnasium 1.2.2, which the client and SB3 take), then
  # RLlib's PPO on a local Ray cluster whose two env-runner worker processes
  # step envs on a server. About 2 min. PMTG_SKIP_RAY=1 skips it.
  if [ "${PMTG_SKIP_RAY:-0}" != "1" ]; then
    step "Ray RLlib: the client's ray extra, PPO with 2 env-runner processes (client-py/tests_ray)"
    pip_install .venv-train/bin/python -m pip install "./client-py[ray]"
    (cd client-py && ../.venv-train/bin/python -m pytest -q -p no:cacheprovider tests_ray)
  fi
fi
