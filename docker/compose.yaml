# docker-compose -f docker/compose.yaml up -d server     # the server on http://127.0.0.1:8080
# docker-compose -f docker/compose.yaml run --rm test    # the whole suite (scripts/test) in Debian 12
# (Debian 12's docker-compose 1.29 and Docker's `docker compose` v2 both read this file; it has
# no `version:` key, which v2 would warn about.) See docs/DOCKER.md.
services:
  server:
    build:
      context: ..
      dockerfile: docker/Dockerfile
      target: runtime
    # on the host's loopback only, as the server itself defaults to; ROVLAB_PUBLISH=0.0.0.0:8080
    # (or another address:port) to publish it elsewhere
    ports:
      - "${ROVLAB_PUBLISH:-127.0.0.1:8080}:8080"
    volumes:
      - rovlab-data:/data
    environment:
      # passed on only when set in the calling shell (an empty value would be refused: the key has
      # at least 16 characters); unset, the key is generated at the first start, printed once
      # (docker compose logs server) and kept in the volume as /data/admin_key
      - ROVLAB_ADMIN_KEY
    stop_grace_period: 15s   # SIGTERM stores live runs as interrupted (--shutdown-timeout 10)
    # a data folder it cannot write stops it with exit code 78 and a message (docker/entrypoint.sh)
    restart: unless-stopped
  test:
    build:
      context: ..
      dockerfile: docker/Dockerfile
      target: test
    environment:
      CI: "true"
      ROVLAB_TEST_QUICK: "0"
    # LeakSanitizer (the ASan stage) stops the process's threads with ptrace; Chromium wants
    # more shared memory than Docker's 64 MB default
    cap_add:
      - SYS_PTRACE
    shm_size: 1gb
volumes:
  rovlab-data:
