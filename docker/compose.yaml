# docker compose -f docker/compose.yaml up server      # the server on http://localhost:8080
# docker compose -f docker/compose.yaml run --rm test  # the whole suite (scripts/test) in Debian 12
# See docs/DOCKER.md.
services:
  server:
    build:
      context: ..
      dockerfile: docker/Dockerfile
      target: runtime
    ports:
      - "8080:8080"
    volumes:
      - rovlab-data:/data
    environment:
      # passed on only when set in the calling shell (an empty value would be refused: the key has
      # at least 16 characters); unset, the key is generated at the first start, printed once
      # (docker compose logs server) and kept in the volume as /data/admin_key
      - ROVLAB_ADMIN_KEY
    stop_grace_period: 15s   # SIGTERM stores live runs as interrupted (--shutdown-timeout 10)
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
