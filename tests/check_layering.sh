#!/usr/bin/env bash
# Folders form a dependency graph: anim/ knows nothing of sockets, devices or the wire; protocol/
# knows nothing of sockets, devices, tick loops or clocks. Fails listing every violation.
set -u
root=${1:-$(cd "$(dirname "$0")/.." && pwd)}
status=0
check() {  # check FOLDER REGEX WHAT
  local hits
  hits=$(grep -rnE --include='*.h' --include='*.cc' "$2" "$root/$1" 2>/dev/null)
  if [ -n "$hits" ]; then
    echo "layering: $1/ must not use $3:"
    echo "$hits"
    status=1
  fi
}
check anim '#include [<"](asio|hidapi|libusb|protocol/|server/|client/)' 'sockets, devices, protocol, server or client code'
check anim 'steady_clock|system_clock|high_resolution_clock' 'a wall clock (time is an argument)'
check protocol '#include [<"](asio|hidapi|libusb|anim/|server/|client/)' 'sockets, devices, animation, server or client code'
check protocol 'steady_clock|system_clock|high_resolution_clock' 'a clock (time is an argument)'
check server/input '#include [<"](asio|anim/|protocol/)' 'sockets, animation or protocol code'
# tinygltf is confined to the importer.
hits=$(grep -rlE --include='*.h' --include='*.cc' 'tiny_gltf\.h' "$root/anim" "$root/protocol" "$root/server" "$root/client" 2>/dev/null | grep -v "/anim/import/")
if [ -n "$hits" ]; then echo "layering: only anim/import/ may include tiny_gltf.h:"; echo "$hits"; status=1; fi
[ $status -eq 0 ] && echo "layering: ok"
exit $status
