#!/usr/bin/env bash
# The server's layers include one way (server/README.md, "Layers"):
#
#   cli -> net -> app -> {live, jobs} -> storage -> io -> core
#
# A file of a layer (server/src/<layer>/, server/include/rovlab/<layer>/) may include its own
# layer's headers and those of any layer below it, never one above it or beside it (live and
# jobs do not know each other). core includes no server header at all. Each server layer's
# files are in its namespace, rovlab::<layer>. Prints every backwards include or stray namespace
# and exits 1 if there is one. Usage: layers_test.sh [SOURCE_DIR]
set -uo pipefail
root=${1:-$(dirname "$0")/..}
cd "$root" || exit 2
declare -A rank=([core]=0 [io]=1 [storage]=2 [live]=3 [jobs]=3 [app]=4 [net]=5 [cli]=6)
bad=0
checked=0
check_file() {  # FILE LAYER
  local file=$1 layer=$2 inc target
  while IFS= read -r inc; do
    target=${inc#rovlab/}
    target=${target%%/*}
    if [[ -z ${rank[$target]:-} ]]; then
      echo "$file: includes $inc, which is in no layer (rovlab/<layer>/...)"
      bad=1
    elif [[ $target != "$layer" ]] && ((rank[$target] >= rank[$layer])); then
      echo "$file: layer '$layer' includes $inc of layer '$target' (not below it)"
      bad=1
    fi
  done < <(grep -hoE '^[[:space:]]*#[[:space:]]*include[[:space:]]*[<"]rovlab/[^">]+' "$file" | sed -E 's/.*[<"]//')
  # one folder = one namespace: a server layer's file declares rovlab::<layer> (nested ones such
  # as rovlab::<layer>::detail too), never the bare rovlab namespace; forward declarations of a
  # lower layer's classes (namespace rovlab::storage { class JobStore; }) are allowed
  if [[ $layer != core ]] && grep -qE '^[[:space:]]*namespace[[:space:]]+rovlab' "$file"; then
    if grep -qE '^[[:space:]]*namespace[[:space:]]+rovlab[[:space:]]*\{' "$file"; then
      echo "$file: declares the bare namespace rovlab (its layer's is rovlab::$layer)"
      bad=1
    elif ! grep -qE "^[[:space:]]*namespace[[:space:]]+rovlab::$layer([[:space:]]|::|\{)" "$file"; then
      echo "$file: declares no namespace rovlab::$layer"
      bad=1
    fi
  fi
  checked=$((checked + 1))
}
for layer in "${!rank[@]}"; do
  for dir in "server/src/$layer" "server/include/rovlab/$layer"; do
    [[ -d $dir ]] || continue
    while IFS= read -r f; do check_file "$f" "$layer"; done < <(find "$dir" -type f \( -name '*.cpp' -o -name '*.hpp' \))
  done
done
# core: its own headers only
while IFS= read -r f; do check_file "$f" core; done < <(find core/src core/include -type f \( -name '*.cpp' -o -name '*.hpp' \))
# every server source sits in a layer's folder
while IFS= read -r f; do
  echo "$f: not in a layer's folder (server/src/<layer>/)"
  bad=1
done < <(find server/src -maxdepth 1 -type f)
if [[ -d server/include/rovlab/server ]]; then
  echo "server/include/rovlab/server/: headers belong under server/include/rovlab/<layer>/"
  bad=1
fi
echo "layers: $checked files checked, $([[ $bad == 0 ]] && echo "no backwards include, every layer in its namespace" || echo "faults above")"
exit $bad
