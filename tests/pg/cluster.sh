#!/usr/bin/env bash
# A throw-away PostgreSQL server for the tests: a new cluster (initdb) in a temporary folder,
# started with pg_ctl on 127.0.0.1 and a free port, trust authentication for the user rovlab,
# nothing kept. scripts/test starts one for the postgres-labelled tests and stops it after.
#
#   tests/pg/cluster.sh start DIR   creates and starts it in DIR (must not exist); prints the
#                                   server's base URI, postgresql://rovlab@127.0.0.1:PORT (append
#                                   /DBNAME), on stdout; the log is DIR/log
#   tests/pg/cluster.sh stop DIR    stops it (fast shutdown) and removes DIR
#   tests/pg/cluster.sh restart DIR restarts it on the same port (immediate stop: a crash)
#   tests/pg/cluster.sh createdb BASE NAME   a new, empty database NAME on the server at BASE
#                                   (a base URI as start prints); prints BASE/NAME
#   tests/pg/cluster.sh dropdb BASE NAME     drops it (and ends its connections)
#
# PostgreSQL refuses to run as root: as root, the cluster belongs to the `postgres` user that
# Debian's postgresql package creates (runuser). Needs Debian's postgresql package (initdb,
# pg_ctl under /usr/lib/postgresql/*/bin); scripts/bootstrap installs it.
set -euo pipefail
cmd=${1:-}
dir=${2:-}
[[ -n $cmd && -n $dir ]] || { echo "usage: $0 start|stop|restart DIR | createdb|dropdb BASE NAME" >&2; exit 2; }
if [[ $cmd == createdb || $cmd == dropdb ]]; then
  base=$dir name=${3:-}
  [[ $name =~ ^[a-z_][a-z0-9_]{0,62}$ ]] || { echo "cluster.sh: a database name is [a-z_][a-z0-9_]*" >&2; exit 2; }
  psql=$(ls -d /usr/lib/postgresql/*/bin/psql 2>/dev/null | sort -V | tail -1 || true)
  [[ -x $psql ]] || psql=$(command -v psql || true)
  [[ -x $psql ]] || { echo "cluster.sh: no psql (install Debian's postgresql)" >&2; exit 1; }
  if [[ $cmd == createdb ]]; then
    "$psql" -q -X -v ON_ERROR_STOP=1 "$base/postgres" -c "CREATE DATABASE $name" >/dev/null
    echo "$base/$name"
  else
    "$psql" -q -X -v ON_ERROR_STOP=1 "$base/postgres" -c "DROP DATABASE IF EXISTS $name WITH (FORCE)" >/dev/null
  fi
  exit 0
fi
dir=$(realpath -m "$dir")  # the commands below run from /

bin=$(ls -d /usr/lib/postgresql/*/bin 2>/dev/null | sort -V | tail -1 || true)
[[ -x $bin/initdb ]] || { echo "cluster.sh: no PostgreSQL server (install Debian's postgresql)" >&2; exit 1; }

as_owner() {
  if [[ $(id -u) -eq 0 ]]; then runuser -u postgres -- "$@"; else "$@"; fi
}
# the server's user must reach its programs and its folder: from a folder it may enter, and
# through a root directory it may search. A root made by `mktemp -d` (a chroot, as
# ../shared/tools/fresh-debian-check makes one) is mode 0700, which no other user can pass
# through; a real system's / is 0755. So, as root, the search bit for others is added to /.
if [[ $(id -u) -eq 0 ]] && ! runuser -u postgres -- test -x "$bin/initdb" 2>/dev/null; then
  echo "cluster.sh: the postgres user cannot reach $bin (/ is mode $(stat -c %a /)); adding o+x to /" >&2
  chmod o+x /
fi
cd /

case $cmd in
  start)
    [[ ! -e $dir ]] || { echo "cluster.sh: $dir exists" >&2; exit 1; }
    mkdir -p "$dir"
    [[ $(id -u) -ne 0 ]] || chown postgres "$dir"
    as_owner "$bin/initdb" -D "$dir/data" -U rovlab -A trust -E UTF8 --no-sync >"$dir/initdb.log" 2>&1 ||
      { cat "$dir/initdb.log" >&2; exit 1; }
    # a free port: try a few at random in the dynamic range until one starts
    for _ in 1 2 3 4 5 6 7 8; do
      port=$((20000 + RANDOM % 30000))
      # fsync off: a test server need not survive a power cut (a crash of PostgreSQL itself, as
      # the restart test makes, loses nothing: the kernel still has every write)
      if as_owner "$bin/pg_ctl" -D "$dir/data" -l "$dir/log" -w -t 60 \
        -o "-p $port -k $dir -c listen_addresses=127.0.0.1 -c fsync=off -c max_connections=300 -c shared_buffers=64MB" \
        start >/dev/null 2>&1; then
        echo "$port" >"$dir/port"
        echo "postgresql://rovlab@127.0.0.1:$port"
        exit 0
      fi
    done
    echo "cluster.sh: PostgreSQL did not start; its log:" >&2
    cat "$dir/log" >&2 || true
    exit 1
    ;;
  stop)
    [[ -d $dir/data ]] && as_owner "$bin/pg_ctl" -D "$dir/data" -m fast -w stop >/dev/null 2>&1 || true
    rm -rf "$dir"
    ;;
  restart)
    as_owner "$bin/pg_ctl" -D "$dir/data" -m immediate -w stop >/dev/null 2>&1 || true
    port=$(cat "$dir/port")
    as_owner "$bin/pg_ctl" -D "$dir/data" -l "$dir/log" -w -t 60 \
      -o "-p $port -k $dir -c listen_addresses=127.0.0.1 -c fsync=off -c max_connections=300 -c shared_buffers=64MB" \
      start >/dev/null
    ;;
  *) echo "usage: $0 start|stop|restart DIR | createdb|dropdb BASE NAME" >&2; exit 2 ;;
esac
