#!/usr/bin/env bash
# tests/check_layering.sh fails on each rule it enforces: a scratch tree with the real sources
# passes, then one planted violation per rule must fail and be listed.
set -u
here=$(cd "$(dirname "$0")" && pwd)
src=$(cd "$here/.." && pwd)
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT
fail=0
fresh() {
  rm -rf "$scratch/tree"
  mkdir -p "$scratch/tree"
  cp -r "$src/anim" "$src/protocol" "$src/client" "$src/server" "$scratch/tree/"
}
fresh
if ! bash "$here/check_layering.sh" "$scratch/tree" >/dev/null; then
  echo "FAIL: the unchanged tree does not pass"
  fail=1
fi
plant() {  # plant FILE LINE: the line must make the check fail and be listed
  fresh
  mkdir -p "$(dirname "$scratch/tree/$1")"
  printf '%s\n' "$2" >>"$scratch/tree/$1"
  local out
  out=$(bash "$here/check_layering.sh" "$scratch/tree")
  if [ $? -eq 0 ] || ! grep -qF "$1" <<<"$out"; then
    echo "FAIL: not caught: $1: $2"
    fail=1
  fi
}
plant anim/graph/planted.cc '#include "anim/import/gltf_import.h"'
plant client/lib/planted.cc '#include "anim/import/gltf_import.h"'
plant client/view/planted.h '#include "anim/default_rig/default_character.h"'
for header in '<thread>' '<mutex>' '<condition_variable>' '<atomic>' '<sys/socket.h>' \
              '<netinet/in.h>' '<arpa/inet.h>' '<asio.hpp>' '<unistd.h>' '<poll.h>'; do
  plant protocol/planted.cc "#include $header"
done
plant protocol/planted.cc 'auto now = std::chrono::steady_clock::now();'
plant anim/planted.cc '#include "protocol/wire.h"'
# A known exception that disappears must be removed from the list.
fresh
sed -i '/anim\/import\//d' "$scratch/tree/anim/graph/graph_rig.cc"
if bash "$here/check_layering.sh" "$scratch/tree" >/dev/null; then
  echo "FAIL: a known exception that is gone was not reported"
  fail=1
fi
[ $fail -eq 0 ] && echo "check_layering_test: ok"
exit $fail
