#!/usr/bin/env bash
# Folders form a dependency graph: anim/ knows nothing of sockets, devices or the wire; the graph
# runtime knows nothing of file import; protocol/ knows nothing of sockets, threads, devices,
# tick loops or clocks; client/ receives rigs over the wire, so it neither imports glTF nor
# embeds the default character. Fails listing every violation.
set -u
root=${1:-$(cd "$(dirname "$0")/.." && pwd)}
status=0
# Known violations, one "FILE REGEX" per line (FILE relative to the root): reported, not failed,
# until the code moves. An entry that no longer matches fails, so the list only shrinks.
known=(
  # graph::LoadRig / LoadGraphFile load rigs through the importer for the tools and tests.
  'anim/graph/graph_rig.cc #include "anim/import/'
  # posecast-view decodes a fetched rig's mesh with the importer (client/skinning/mesh_asset).
  'client/skinning/mesh_asset.cc #include "anim/import/'
)
is_known() {  # is_known FILE:LINE:TEXT
  local entry file regex
  for entry in "${known[@]}"; do
    file=${entry%% *}
    regex=${entry#* }
    if [[ "$1" == "$root/$file:"* ]] && grep -qE "$regex" <<<"${1#*:*:}"; then return 0; fi
  done
  return 1
}
check() {  # check FOLDER REGEX WHAT
  local hits line unknown=""
  hits=$(grep -rnE --include='*.h' --include='*.cc' "$2" "$root/$1" 2>/dev/null)
  while IFS= read -r line; do
    [ -z "$line" ] && continue
    if is_known "$line"; then
      echo "layering: known exception: ${line#"$root/"}"
    else
      unknown+="$line"$'\n'
    fi
  done <<<"$hits"
  if [ -n "$unknown" ]; then
    echo "layering: $1/ must not use $3:"
    printf '%s' "$unknown"
    status=1
  fi
}
check anim '#include [<"](asio|hidapi|libusb|protocol/|server/|client/)' 'sockets, devices, protocol, server or client code'
check anim 'steady_clock|system_clock|high_resolution_clock' 'a wall clock (time is an argument)'
check anim/graph '#include [<"]anim/import/' 'the glTF importer (anim/import/; rigs arrive loaded)'
check protocol '#include [<"](asio|hidapi|libusb|anim/|server/|client/)' 'sockets, devices, animation, server or client code'
check protocol 'steady_clock|system_clock|high_resolution_clock' 'a clock (time is an argument)'
check protocol '#include [<"](thread|mutex|shared_mutex|condition_variable|future|atomic|semaphore|latch|barrier|stop_token|pthread\.h|sys/socket\.h|sys/un\.h|netinet/|arpa/|netdb\.h|poll\.h|sys/poll\.h|sys/epoll\.h|sys/select\.h|unistd\.h|fcntl\.h|ifaddrs\.h|net/)' 'a socket, thread or file-descriptor header'
check client '#include [<"]anim/(import|default_rig)/' 'the glTF importer or the default rig (rigs arrive over the wire)'
check server/input '#include [<"](asio|anim/|protocol/)' 'sockets, animation or protocol code'
# tinygltf is confined to the importer.
hits=$(grep -rlE --include='*.h' --include='*.cc' 'tiny_gltf\.h' "$root/anim" "$root/protocol" "$root/server" "$root/client" 2>/dev/null | grep -v "/anim/import/")
if [ -n "$hits" ]; then echo "layering: only anim/import/ may include tiny_gltf.h:"; echo "$hits"; status=1; fi
# A known exception that no longer occurs is removed from the list.
for entry in "${known[@]}"; do
  file=${entry%% *}
  regex=${entry#* }
  if ! grep -qE "$regex" "$root/$file" 2>/dev/null; then
    echo "layering: known exception gone, remove it from tests/check_layering.sh: $entry"
    status=1
  fi
done
[ $status -eq 0 ] && echo "layering: ok"
exit $status
