# The pmtg-server image: a release build, then a small runtime image that
# runs the server as a non-root user. From the repository root:
#
#   podman build -t pmtg-server -f deploy/container/Dockerfile .    (or docker build)
#   podman run --rm -p 50051:50051 \
#     -v ./secrets:/run/secrets/pmtg:ro pmtg-server \
#     --listen 0.0.0.0:50051 --auth-token-file /run/secrets/pmtg/token \
#     --tls-cert /run/secrets/pmtg/tls.crt --tls-key /run/secrets/pmtg/tls.key
#
# The token and the TLS key come from mounted files (a Kubernetes Secret, a
# podman/docker secret or a bind mount), never from the image or the command
# line. Without a registry, build the two bases from Debian packages first
# (deploy/container/local-bases.sh) and pass them in:
#   --build-arg BUILDER_IMAGE=localhost/pmtg-builder-base:bookworm
#   --build-arg RUNTIME_IMAGE=localhost/pmtg-runtime-base:bookworm
ARG BUILDER_IMAGE=docker.io/library/rust:1.95-bookworm
ARG RUNTIME_IMAGE=docker.io/library/debian:bookworm-slim

FROM ${BUILDER_IMAGE} AS build
WORKDIR /src
# The Rust workspace only (.containerignore / .dockerignore keep the rest out).
COPY . .
# No debug info and a stripped binary: the image ships the server alone.
ENV CARGO_PROFILE_RELEASE_DEBUG=0 CARGO_PROFILE_RELEASE_STRIP=true CARGO_TERM_PROGRESS_WHEN=never
RUN cargo build --release --locked -p pmtg-server --bin pmtg-server \
 && install -D -m 0755 target/release/pmtg-server /out/pmtg-server

FROM ${RUNTIME_IMAGE}
RUN groupadd --system --gid 10001 pmtg \
 && useradd --system --uid 10001 --gid 10001 --no-create-home --home-dir /nonexistent \
      --shell /usr/sbin/nologin pmtg
COPY --from=build /out/pmtg-server /usr/local/bin/pmtg-server
USER 10001:10001
EXPOSE 50051
# SIGTERM drains: in-flight calls get --shutdown-grace seconds (default 5) to finish.
STOPSIGNAL SIGTERM
ENTRYPOINT ["/usr/local/bin/pmtg-server"]
CMD ["--listen", "0.0.0.0:50051"]
