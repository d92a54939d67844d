# rovlab: a Debian 12 build stage that uses the very scripts the README names, and a slim runtime
# stage with just the binary, web/ (with its vendored libraries), api/ and the migrations.
#   docker build -f docker/Dockerfile -t rovlab .
#   docker run -p 8080:8080 -v rovlab-data:/data rovlab
FROM debian:12 AS build
WORKDIR /src
COPY . .
# bootstrap installs the compiler, cmake, the -dev packages, node/npm and chromium; then build
RUN scripts/bootstrap && ROVLAB_TARGET=rovlab scripts/build -DROVLAB_BUILD_TESTS=OFF -DROVLAB_BUILD_BENCH=OFF

# the test image: the build stage with the whole suite as its command (compose's `test` service)
FROM build AS test
CMD ["scripts/test"]

FROM debian:12-slim AS runtime
RUN apt-get update -qq \
 && apt-get install -y -qq --no-install-recommends libsqlite3-0 libnlopt0 curl ca-certificates \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --system --uid 10001 --home-dir /data --shell /usr/sbin/nologin rovlab \
 && mkdir -p /data /opt/rovlab && chown rovlab /data
COPY --from=build /src/build/server/rovlab /opt/rovlab/bin/rovlab
COPY --from=build /src/web /opt/rovlab/web
COPY --from=build /src/api /opt/rovlab/api
COPY --from=build /src/migrations /opt/rovlab/migrations
RUN rm -rf /opt/rovlab/web/node_modules
USER rovlab
VOLUME ["/data"]
EXPOSE 8080
HEALTHCHECK --interval=15s --timeout=3s --start-period=5s --retries=3 \
  CMD curl -fsS http://127.0.0.1:8080/api/health || exit 1
ENTRYPOINT ["/opt/rovlab/bin/rovlab", "serve", "--host", "0.0.0.0", "--port", "8080", "--data-dir", "/data", "--web-root", "/opt/rovlab/web"]
