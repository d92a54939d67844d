# rovlab: a Debian 12 build stage that uses the very scripts the README and CI call
# (scripts/bootstrap, scripts/build), a test stage that runs scripts/test, and a slim runtime
# stage with just the binary, web/ (with its vendored libraries), api/ and the migrations,
# running as a non-root user with the database on a volume. See docs/DOCKER.md.
#   docker build -f docker/Dockerfile -t rovlab .
#   docker run -p 8080:8080 -v rovlab-data:/data rovlab
FROM debian:12 AS build
WORKDIR /src
COPY . .
# bootstrap installs the compiler, cmake, the -dev packages, clang, node/npm and chromium and
# vendors the web client's libraries (npm ci from web/package-lock.json); then the server alone
RUN scripts/bootstrap \
 && ROVLAB_TARGET=rovlab scripts/build -DROVLAB_BUILD_TESTS=OFF -DROVLAB_BUILD_BENCH=OFF \
 && mkdir -p /out/bin \
 && cp build/server/rovlab /out/bin/rovlab \
 && cp -r web api migrations /out/ \
 && rm -rf /out/web/node_modules

# the test image: the build stage with the whole suite as its command (compose's `test` service):
# the -Werror build, ctest (unit, integration, fault), the browser tests, the ASan+UBSan build and
# the short fuzz pass
FROM build AS test
CMD ["scripts/test"]

FROM debian:12-slim AS runtime
# the binary's shared libraries (ldd: libsqlite3, libnlopt, libstdc++) and curl for HEALTHCHECK
RUN apt-get update -qq \
 && apt-get install -y -qq --no-install-recommends libsqlite3-0 libnlopt0 curl ca-certificates \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --system --uid 10001 --home-dir /data --shell /usr/sbin/nologin rovlab \
 && mkdir -p /data /opt/rovlab && chown rovlab /data
# node_modules stayed behind in the build stage: no layer here holds them
COPY --from=build /out /opt/rovlab
USER rovlab
VOLUME ["/data"]
EXPOSE 8080
HEALTHCHECK --interval=15s --timeout=3s --start-period=5s --retries=3 \
  CMD curl -fsS http://127.0.0.1:8080/api/health || exit 1
ENTRYPOINT ["/opt/rovlab/bin/rovlab", "serve", "--host", "0.0.0.0", "--port", "8080", "--data-dir", "/data", "--web-root", "/opt/rovlab/web"]
