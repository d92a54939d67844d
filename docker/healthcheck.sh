#!/bin/sh
# The image's HEALTHCHECK: GET /api/health on the port the server was given: its --port flag
# (read from the command line of process 1, the server), else ROVLAB_PORT, else 8080; on
# 127.0.0.1 unless --host / ROVLAB_HOST names one address other than 0.0.0.0.
port=${ROVLAB_PORT:-8080}
host=${ROVLAB_HOST:-127.0.0.1}
prev=
for a in $(tr '\0' ' ' </proc/1/cmdline 2>/dev/null); do
  case $a in --port=*) port=${a#--port=} ;; --host=*) host=${a#--host=} ;; esac
  [ "$prev" = --port ] && port=$a
  [ "$prev" = --host ] && host=$a
  prev=$a
done
case $host in 0.0.0.0 | "" | :: | "[::]") host=127.0.0.1 ;; esac
exec curl -fsS -o /dev/null --max-time 2 "http://$host:$port/api/health"
