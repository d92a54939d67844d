#!/bin/sh
# The image's entry point: `rovlab serve` with the container's arguments, after checking that the
# data folder (--data-dir, else ROVLAB_DATA_DIR) is writable by this user, so a root-owned
# bind mount says what to do instead of failing on the admin key in a restart loop.
set -eu
dir=${ROVLAB_DATA_DIR:-/data}
prev=
for a in "$@"; do
  case $a in --data-dir=*) dir=${a#--data-dir=} ;; esac
  [ "$prev" = --data-dir ] && dir=$a
  prev=$a
done
mkdir -p "$dir" 2>/dev/null || true
probe="$dir/.rovlab-write-check.$$"
if ! (: >"$probe") 2>/dev/null; then
  cat >&2 <<MSG
rovlab: the data folder $dir is not writable by uid $(id -u), gid $(id -g) (the image's user rovlab is 10001:10001).
  A bind mount (-v /host/folder:$dir) keeps the host folder's owner. Give it to the image's user:
      sudo chown -R 10001:10001 /host/folder
  or run with a named volume (-v rovlab-data:$dir), which Docker creates with the right owner,
  or as your own user: docker run --user "\$(id -u):\$(id -g)" ... (the folder must be yours).
MSG
  exit 78
fi
rm -f "$probe"
exec "$@"
