# docker compose -f docker/compose.yaml up server      # the server on http://localhost:8080
# docker compose -f docker/compose.yaml run --rm test  # the whole suite (scripts/test) in Debian 12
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
      ROVLAB_ADMIN_KEY: ${ROVLAB_ADMIN_KEY:-}
    restart: unless-stopped
  test:
    build:
      context: ..
      dockerfile: docker/Dockerfile
      target: test
    environment:
      CI: "true"
volumes:
  rovlab-data:
