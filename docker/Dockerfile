# rovlab: a Debian 12 build stage that uses the very scripts the README and CI call
# (scripts/bootstrap, scripts/build), a test stage that runs scripts/test, and a slim runtime
# stage with just the binary, web/ (with its vendored libraries), api/ and the migrations,
# running as a non-root user with the database on a volume. See docs/DOCKER.md.
#   docker build -f docker/Dockerfile -t rovlab .
#   docker run -p 127.0.0.1:8080:8080 -v rovlab-data:/data rovlab
FROM debian:12 AS build
WORKDIR /src
# bootstrap's inputs alone first, so its layer (apt, npm ci, vendoring: minutes) is taken from
# the cache unless one of them changes; a source edit re-runs only the compile below
COPY scripts/bootstrap scripts/bootstrap
COPY web/package.json web/package-lock.json web/
COPY web/scripts/ web/scripts/
RUN scripts/bootstrap
# the rest (minus .dockerignore: build folders, databases, docs): the server alone, configured as
# scripts/test configures its build, so the test stage recompiles only what the server lacks
COPY . .
RUN ROVLAB_TARGET=rovlab scripts/build -DROVLAB_WARNINGS_AS_ERRORS=ON -DROVLAB_BUILD_TESTS=ON -DROVLAB_BUILD_BENCH=ON \
 && mkdir -p /out/bin \
 && cp build/server/rovlab docker/entrypoint.sh docker/healthcheck.sh /out/bin/ \
 && cp -r web api migrations /out/ \
 && rm -rf /out/web/node_modules

# the test image: the build stage with the whole suite as its command (compose's `test` service):
# the -Werror build, ctest (unit, integration, fault), the browser tests, the ASan+UBSan build and
# the short fuzz pass
FROM build AS test
CMD ["scripts/test"]

FROM debian:12-slim AS runtime
# the binary's shared libraries (ldd: libsqlite3, libpq, libnlopt, libstdc++) and curl for HEALTHCHECK;
# user and group rovlab, both 10001 (a fixed id to chown a bind-mounted folder to)
RUN apt-get update -qq \
 && apt-get install -y -qq --no-install-recommends libsqlite3-0 libpq5 libnlopt0 curl ca-certificates \
 && rm -rf /var/lib/apt/lists/* \
 && groupadd --gid 10001 rovlab \
 && useradd --uid 10001 --gid rovlab --no-create-home --no-log-init --home-dir /data --shell /usr/sbin/nologin rovlab \
 && mkdir -p /data /opt/rovlab && chown rovlab:rovlab /data
# node_modules stayed behind in the build stage: no layer here holds them
COPY --from=build /out /opt/rovlab
# `rovlab serve` reads each of its flags from these variables (server/README.md): override them
# with -e, or pass flags after the image name (a flag beats its variable)
ENV PATH=/opt/rovlab/bin:$PATH \
    ROVLAB_HOST=0.0.0.0 \
    ROVLAB_PORT=8080 \
    ROVLAB_DATA_DIR=/data \
    ROVLAB_WEB_ROOT=/opt/rovlab/web
USER rovlab:rovlab
VOLUME ["/data"]
EXPOSE 8080
# asks the port the server was given (its --port flag, else ROVLAB_PORT): every 5 s, as the
# engines of Debian 12 (docker.io 20.10) know no --start-interval
HEALTHCHECK --interval=5s --timeout=3s --start-period=5s --retries=3 CMD ["healthcheck.sh"]
# entrypoint.sh checks that the data folder is writable (else says how to chown it), then execs
# `rovlab serve "$@"`
ENTRYPOINT ["entrypoint.sh", "rovlab", "serve"]
