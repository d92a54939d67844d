# rovlab past one machine's process, on one host (docs/SCALING.md, docs/DOCKER.md): PostgreSQL 15,
# two `rovlab serve` (instances a and b), two `rovlab worker` processes and nginx in front, the
# one address a browser uses. A file of its own beside compose.yaml (whose single `server` it
# leaves as it is), as it needs two secrets compose.yaml does not:
#   ROVLAB_ADMIN_KEY    the admin key, the same on both servers (16 characters or more)
#   ROVLAB_DB_PASSWORD  the role rovlab's, set at PostgreSQL's first start and kept from then on
# in the shell or in docker/.env beside this file (git ignores it), e.g.
#   (umask 077; printf 'ROVLAB_ADMIN_KEY=%s\nROVLAB_DB_PASSWORD=%s\n' "$(openssl rand -hex 24)" "$(openssl rand -hex 24)" > docker/.env)
#   docker-compose -p rovlab-scale -f docker/compose.scale.yaml up -d --build   # http://127.0.0.1:8080
#   docker-compose -p rovlab-scale -f docker/compose.scale.yaml down            # (-v: the database too)
# (or `docker compose ...`, v2). docker/compose-check.sh brings this stack up, checks the routing,
# a batch and the session list through the proxy, and removes it.
#
# Networks: `front` joins the proxy and the servers; `back` (internal: no way out of the host)
# joins the servers, the workers and PostgreSQL, whose port is published nowhere. Only the
# proxy's port is published, on the host's loopback unless ROVLAB_PUBLISH says otherwise.
x-rovlab: &rovlab
  build:
    context: ..
    dockerfile: docker/Dockerfile
    target: runtime
  image: rovlab
  restart: unless-stopped
  depends_on:
    postgres:
      condition: service_healthy   # migrations run under an advisory lock: starting together is fine

services:
  postgres:
    build: postgres
    image: rovlab-postgres
    environment:
      # needed at the first start only (an empty volume), to make the role rovlab
      - ROVLAB_DB_PASSWORD=${ROVLAB_DB_PASSWORD:?set ROVLAB_DB_PASSWORD, the database password (docker/compose.scale.yaml)}
    volumes:
      - rovlab-pg:/var/lib/postgresql/data
    networks:
      - back
    shm_size: 256mb
    stop_grace_period: 30s
    restart: unless-stopped
    healthcheck:
      test: ["CMD", "pg_isready", "-q", "-h", "127.0.0.1", "-p", "5432", "-U", "rovlab", "-d", "rovlab"]
      interval: 2s
      timeout: 3s
      retries: 5
      start_period: 60s

  # the servers: every REST route on either; a live session on the one that made it (its id
  # starts with its instance name, which the proxy routes by). No job threads of their own
  # (ROVLAB_SERVER_WORKERS=N to give them some): the worker processes run the jobs.
  server-a:
    <<: *rovlab
    hostname: server-a
    environment:
      - ROVLAB_INSTANCE=a
      - ROVLAB_DATABASE=postgresql://rovlab@postgres:5432/rovlab?application_name=rovlab-a
      - PGPASSWORD=${ROVLAB_DB_PASSWORD:?set ROVLAB_DB_PASSWORD, the database password (docker/compose.scale.yaml)}
      - ROVLAB_ADMIN_KEY=${ROVLAB_ADMIN_KEY:?set ROVLAB_ADMIN_KEY (16 characters or more), the admin key both servers share}
      - ROVLAB_WORKERS=${ROVLAB_SERVER_WORKERS:-0}
      # passed on when set: the address clients reach the proxy at (https://lab.example), which
      # makes ws_url absolute; unset, it is a path on the host the client used, as routed here
      - ROVLAB_PUBLIC_URL
    tmpfs:
      - /data:uid=10001,gid=10001,mode=0700   # nothing is kept there with a database URL and an admin key given
    networks:
      - front
      - back
    stop_grace_period: 15s   # SIGTERM stores live runs as interrupted (--shutdown-timeout 10)

  server-b:
    <<: *rovlab
    hostname: server-b
    environment:
      - ROVLAB_INSTANCE=b
      - ROVLAB_DATABASE=postgresql://rovlab@postgres:5432/rovlab?application_name=rovlab-b
      - PGPASSWORD=${ROVLAB_DB_PASSWORD:?set ROVLAB_DB_PASSWORD, the database password (docker/compose.scale.yaml)}
      - ROVLAB_ADMIN_KEY=${ROVLAB_ADMIN_KEY:?set ROVLAB_ADMIN_KEY (16 characters or more), the admin key both servers share}
      - ROVLAB_WORKERS=${ROVLAB_SERVER_WORKERS:-0}
      - ROVLAB_PUBLIC_URL
    tmpfs:
      - /data:uid=10001,gid=10001,mode=0700
    networks:
      - front
      - back
    stop_grace_period: 15s

  # the job loop, no HTTP: the database alone (no port, no key); its name in the jobs' `worker`
  # column is HOSTNAME:pid. ROVLAB_WORKER_THREADS threads each (1).
  worker-1:
    <<: *rovlab
    hostname: worker-1
    entrypoint: ["rovlab", "worker"]
    environment:
      - ROVLAB_DATABASE=postgresql://rovlab@postgres:5432/rovlab?application_name=rovlab-worker-1
      - PGPASSWORD=${ROVLAB_DB_PASSWORD:?set ROVLAB_DB_PASSWORD, the database password (docker/compose.scale.yaml)}
      - ROVLAB_WORKERS=${ROVLAB_WORKER_THREADS:-1}
    tmpfs:
      - /data:uid=10001,gid=10001,mode=0700   # unused; else the image's VOLUME leaves a volume behind at each `down`
    networks:
      - back
    healthcheck:
      disable: true   # the image's check asks the HTTP port a worker does not have
    stop_grace_period: 40s   # SIGTERM: the jobs in hand get --drain (30 s), then are given back

  worker-2:
    <<: *rovlab
    hostname: worker-2
    entrypoint: ["rovlab", "worker"]
    environment:
      - ROVLAB_DATABASE=postgresql://rovlab@postgres:5432/rovlab?application_name=rovlab-worker-2
      - PGPASSWORD=${ROVLAB_DB_PASSWORD:?set ROVLAB_DB_PASSWORD, the database password (docker/compose.scale.yaml)}
      - ROVLAB_WORKERS=${ROVLAB_WORKER_THREADS:-1}
    tmpfs:
      - /data:uid=10001,gid=10001,mode=0700
    networks:
      - back
    healthcheck:
      disable: true
    stop_grace_period: 40s

  # one address: /api/sessions/NAME-... and /ws/sessions/NAME-... to server NAME, the rest to
  # either in turn (docker/proxy/entrypoint.sh writes the nginx configuration)
  proxy:
    build: proxy
    image: rovlab-proxy
    environment:
      - ROVLAB_SERVERS=a=server-a:8080 b=server-b:8080
    ports:
      - "${ROVLAB_PUBLISH:-127.0.0.1:8080}:8080"
    networks:
      - front
    depends_on:
      server-a:
        condition: service_healthy   # nginx resolves the servers' names when it starts
      server-b:
        condition: service_healthy
    restart: unless-stopped
    stop_grace_period: 10s

networks:
  front:
  back:
    internal: true

volumes:
  rovlab-pg:
