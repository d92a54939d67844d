#!/bin/sh
# The proxy image's entry point: writes /etc/nginx/nginx.conf from ROVLAB_SERVERS (NAME=HOST:PORT
# ..., a server's --instance name and where the proxy reaches it) and ROVLAB_PROXY_PORT, checks
# it (nginx -t) and runs nginx in the foreground. Every server is named: a session's id starts
# with its server's name and a dash (rovlab serve --instance NAME), which is the routing rule.
# ROVLAB_PROXY_CONF=/path: use that file as it is instead.
set -eu
conf=/etc/nginx/nginx.conf
if [ -n "${ROVLAB_PROXY_CONF:-}" ]; then
  conf=$ROVLAB_PROXY_CONF
else
  port=${ROVLAB_PROXY_PORT:-8080}
  upstreams= any= routes=
  for s in ${ROVLAB_SERVERS:?ROVLAB_SERVERS is NAME=HOST:PORT ...}; do
    name=${s%%=*} addr=${s#*=}
    case $name in "" | *[!a-z0-9]* | ?????????????????*) echo "rovlab-proxy: '$name' in ROVLAB_SERVERS is not an --instance name (1-16 of a-z, 0-9)" >&2; exit 78 ;; esac
    [ "$addr" != "$s" ] && [ -n "$addr" ] || { echo "rovlab-proxy: '$s' in ROVLAB_SERVERS is not NAME=HOST:PORT" >&2; exit 78; }
    upstreams="$upstreams    upstream rovlab_$name { zone rovlab_$name 64k; server $addr; keepalive 8; }
"
    any="$any        server $addr;
"
    routes="$routes        ~^/(api|ws)/sessions/$name- rovlab_$name;
"
  done
  cat >"$conf" <<CONF
# written by rovlab-proxy (docker/proxy/entrypoint.sh) from ROVLAB_SERVERS=$ROVLAB_SERVERS
user www-data;
worker_processes auto;
# at docker stop (SIGQUIT) requests in flight finish; open WebSockets are closed after 5 s
worker_shutdown_timeout 5s;
pid /run/nginx.pid;
error_log /dev/stderr warn;
events { worker_connections 4096; }
http {
    access_log off;
    server_tokens off;
$upstreams    # one round robin for every nginx worker process (zone): requests alternate between servers
    upstream rovlab_any {
        zone rovlab_any 64k;
$any        keepalive 16;
    }
    # a live session's routes and its WebSocket to the server that holds it: its id's prefix
    map \$uri \$rovlab_upstream {
        default rovlab_any;
$routes    }
    # a WebSocket upgrade passes on; any other request keeps the upstream connection alive
    map \$http_upgrade \$rovlab_connection {
        default upgrade;
        ''      '';
    }
    server {
        listen $port;
        # the servers judge a body's size themselves (--max-body, 413 payload_too_large)
        client_max_body_size 64m;
        location / {
            proxy_pass http://\$rovlab_upstream;
            proxy_http_version 1.1;
            proxy_set_header Upgrade \$http_upgrade;
            proxy_set_header Connection \$rovlab_connection;
            # the Host the browser used, port included: the servers compare a WebSocket's Origin
            # with it
            proxy_set_header Host \$http_host;
            proxy_set_header X-Forwarded-For \$proxy_add_x_forwarded_for;
            proxy_set_header X-Forwarded-Proto \$scheme;
            # a live session's WebSocket is quiet for long only when its server lets it be
            # (--idle-timeout); a long identification answer is the servers' to time
            proxy_read_timeout 3600s;
            proxy_send_timeout 3600s;
            proxy_buffering off;
        }
    }
}
CONF
fi
nginx -t -q -c "$conf"
exec nginx -c "$conf" -g 'daemon off;'
