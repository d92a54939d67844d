# The reverse proxy of docker/compose.scale.yaml: nginx from Debian 12's package, one address for
# several `rovlab serve` processes. entrypoint.sh writes its configuration from ROVLAB_SERVERS
# ("a=server-a:8080 b=server-b:8080": each server's --instance name and address): a live
# session's routes and WebSocket (/api/sessions/NAME-..., /ws/sessions/NAME-...) go to server
# NAME, everything else to any server in turn (docs/SCALING.md).
#   docker build -t rovlab-proxy docker/proxy
FROM debian:12-slim
RUN printf '#!/bin/sh\nexit 101\n' > /usr/sbin/policy-rc.d && chmod +x /usr/sbin/policy-rc.d \
 && apt-get update -qq \
 && apt-get install -y -qq --no-install-recommends nginx curl ca-certificates \
 && rm -rf /var/lib/apt/lists/* /usr/sbin/policy-rc.d /etc/nginx/sites-enabled/default
COPY entrypoint.sh /usr/local/bin/rovlab-proxy
ENV ROVLAB_SERVERS="a=server-a:8080 b=server-b:8080" \
    ROVLAB_PROXY_PORT=8080
EXPOSE 8080
# SIGQUIT: nginx's graceful shutdown (requests in flight finish; WebSockets closed after 5 s,
# worker_shutdown_timeout); SIGTERM would drop everything at once
STOPSIGNAL SIGQUIT
# the proxy and at least one server behind it answer
HEALTHCHECK --interval=5s --timeout=3s --start-period=5s --retries=3 \
  CMD ["sh", "-c", "exec curl -fsS -o /dev/null --max-time 2 http://127.0.0.1:${ROVLAB_PROXY_PORT}/api/health"]
ENTRYPOINT ["rovlab-proxy"]
