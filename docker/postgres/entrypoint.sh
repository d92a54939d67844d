#!/bin/sh
# The PostgreSQL image's entry point: at the first start (an empty data folder) initdb, the role
# ROVLAB_DB_USER (rovlab) with the password ROVLAB_DB_PASSWORD and the database ROVLAB_DB_NAME
# (rovlab) owned by it, set up on the Unix socket alone; then, at every start, the server on
# every interface of the container (the compose network: the port is published nowhere), each
# TCP client with a password (scram-sha-256). Extra arguments go to postgres (-c name=value).
set -eu
PGDATA=${PGDATA:-/var/lib/postgresql/data}
user=${ROVLAB_DB_USER:-rovlab}
db=${ROVLAB_DB_NAME:-rovlab}
if [ ! -s "$PGDATA/PG_VERSION" ]; then
  if [ -z "${ROVLAB_DB_PASSWORD:-}" ]; then
    echo "rovlab-postgres: the data folder $PGDATA is empty and ROVLAB_DB_PASSWORD is not set: it is the password of the role $user, needed once to make the cluster" >&2
    exit 78
  fi
  echo "rovlab-postgres: first start: initdb into $PGDATA"
  # the superuser postgres: the socket and peer authentication only (docker exec ... psql)
  initdb --pgdata="$PGDATA" --username=postgres --encoding=UTF8 --locale=C.UTF-8 \
    --auth-local=peer --auth-host=scram-sha-256 >/dev/null
  cat >>"$PGDATA/pg_hba.conf" <<HBA
# rovlab (docker/postgres/entrypoint.sh): any address of the compose network, with a password
host    all             all             0.0.0.0/0               scram-sha-256
host    all             all             ::/0                    scram-sha-256
HBA
  cat >>"$PGDATA/postgresql.conf" <<CONF
# rovlab (docker/postgres/entrypoint.sh): the container's interfaces; the port is published nowhere
listen_addresses = '*'
CONF
  pg_ctl --pgdata="$PGDATA" --options="-c listen_addresses=''" --wait --silent start
  # the password read from the environment by psql itself (never on a command line), quoted by it
  ROVLAB_DB_USER=$user ROVLAB_DB_NAME=$db \
    psql -v ON_ERROR_STOP=1 --quiet --no-psqlrc --username=postgres --dbname=postgres <<'SQL'
\getenv user ROVLAB_DB_USER
\getenv db ROVLAB_DB_NAME
\getenv pw ROVLAB_DB_PASSWORD
CREATE ROLE :"user" LOGIN PASSWORD :'pw';
CREATE DATABASE :"db" OWNER :"user";
SQL
  pg_ctl --pgdata="$PGDATA" --mode=fast --wait --silent stop
  : >"$PGDATA/rovlab-initialized"
  echo "rovlab-postgres: role $user and database $db made"
elif [ ! -e "$PGDATA/rovlab-initialized" ]; then
  echo "rovlab-postgres: the first start's set-up of $PGDATA did not finish (its log is above the restart); remove the volume to start again" >&2
  exit 78
elif [ "$(cat "$PGDATA/PG_VERSION")" != 15 ]; then
  echo "rovlab-postgres: $PGDATA holds a PostgreSQL $(cat "$PGDATA/PG_VERSION") cluster; this image runs 15 (pg_upgrade it, or dump and restore)" >&2
  exit 78
fi
exec postgres -D "$PGDATA" "$@"
