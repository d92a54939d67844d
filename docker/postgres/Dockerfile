# PostgreSQL 15 from Debian 12's `postgresql` package, for docker/compose.scale.yaml (servers and
# workers on one database; docs/SCALING.md). No cluster is made at build time: entrypoint.sh
# makes one with initdb at the first start, into the volume /var/lib/postgresql/data, with the
# role and database rovlab (password ROVLAB_DB_PASSWORD), and later starts only serve it.
#   docker build -t rovlab-postgres docker/postgres
FROM debian:12-slim
# policy-rc.d: the package's scripts must not try to start a server inside the build; the
# package's own cluster (main) is dropped, ours lives in the volume
RUN printf '#!/bin/sh\nexit 101\n' > /usr/sbin/policy-rc.d && chmod +x /usr/sbin/policy-rc.d \
 && apt-get update -qq \
 && apt-get install -y -qq --no-install-recommends postgresql \
 && rm -rf /var/lib/apt/lists/* /usr/sbin/policy-rc.d \
 && (pg_dropcluster 15 main 2>/dev/null || true) \
 && mkdir -p /var/lib/postgresql/data /run/postgresql \
 && chown postgres:postgres /var/lib/postgresql/data /run/postgresql \
 && chmod 700 /var/lib/postgresql/data
COPY entrypoint.sh /usr/local/bin/rovlab-postgres
ENV PATH=/usr/lib/postgresql/15/bin:$PATH \
    PGDATA=/var/lib/postgresql/data
USER postgres
VOLUME ["/var/lib/postgresql/data"]
EXPOSE 5432
# SIGINT is PostgreSQL's fast shutdown (SIGTERM's smart shutdown would wait for every client)
STOPSIGNAL SIGINT
# accepting connections on TCP: never during the first start's set-up, which listens on the
# socket only
HEALTHCHECK --interval=2s --timeout=3s --start-period=60s --retries=5 \
  CMD ["pg_isready", "-q", "-h", "127.0.0.1", "-p", "5432"]
ENTRYPOINT ["rovlab-postgres"]
