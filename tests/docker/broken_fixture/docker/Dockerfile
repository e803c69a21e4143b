# Fixture for docker_static_checks_detect_errors: a missing COPY source, root user, no healthcheck.
FROM debian:bookworm AS build
COPY does-not-exist /src
RUN make
FROM debian:bookworm-slim AS runtime
COPY --from=build /src/out/nothing /opt/nothing
CMD ["frobnicate"]
