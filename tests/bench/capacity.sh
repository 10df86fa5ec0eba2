#!/usr/bin/env bash
# Capacity benchmark (issue #8): the largest number of Fox entities posecastd ticks with a p99
# tick time (evaluate + encode + enqueue, the daemon's posecast_tick_duration_seconds) under a
# budget (12 ms) at 60 Hz while one load-generator process (capacity_loadgen) plays V viewers,
# each subscribed to E entities (compact encoding, every tick, acknowledging every block).
#
# Each trial: a config with N wandering Fox entities (tests/graphs/fox.graph.toml on
# ../shared/assets/Fox.glb, distinct seeds), a fresh daemon, the load generator for
# warm-up + measure seconds, the daemon's /metrics read at the end. The search doubles N from
# --start until a trial misses the budget (or --max, the daemon's entity limit), then bisects
# down to --resolution. Prints one line per trial and a JSON summary (also to --out) with the
# load average before and after: the machine may be shared, so always quote it with the figure.
#
# Reproduce (Release build of posecastd and capacity_loadgen first):
#   cmake --build build --target posecastd capacity_loadgen
#   tests/bench/capacity.sh --build build
# Smoke run (a ctest, seconds long): tests/bench/capacity.sh --build build --smoke
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(cd "$here/../.." && pwd)"
build="$repo/build"
shared="${POSECAST_SHARED_DIR:-$repo/../shared}"
viewers=100
per_viewer=100
seconds=30
warmup=5
budget_ms=12
start=64
max=4096
resolution=32
out=""
smoke=0
posecastd=""
loadgen=""
only=""
transport=tcp

usage() {
  cat >&2 <<EOF
usage: $0 [--build DIR] [--posecastd BIN] [--loadgen BIN] [--shared DIR] [--viewers V]
          [--per-viewer E] [--seconds S] [--warmup S] [--budget-ms MS] [--start N] [--max N]
          [--resolution N] [--only N] [--transport tcp|udp] [--out FILE.json] [--smoke]
EOF
  exit 2
}

while [ $# -gt 0 ]; do
  [ $# -ge 2 ] || [ "$1" = "--smoke" ] || usage
  case "$1" in
    --build) build="$2"; shift 2 ;;
    --posecastd) posecastd="$2"; shift 2 ;;
    --loadgen) loadgen="$2"; shift 2 ;;
    --shared) shared="$2"; shift 2 ;;
    --viewers) viewers="$2"; shift 2 ;;
    --per-viewer) per_viewer="$2"; shift 2 ;;
    --seconds) seconds="$2"; shift 2 ;;
    --warmup) warmup="$2"; shift 2 ;;
    --budget-ms) budget_ms="$2"; shift 2 ;;
    --start) start="$2"; shift 2 ;;
    --max) max="$2"; shift 2 ;;
    --resolution) resolution="$2"; shift 2 ;;
    --only) only="$2"; shift 2 ;;
    --transport) transport="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --smoke) smoke=1; shift ;;
    *) usage ;;
  esac
done
[ -n "$posecastd" ] || posecastd="$build/server/posecastd"
[ -n "$loadgen" ] || loadgen="$build/tests/bench/capacity_loadgen"
if [ "$smoke" = 1 ]; then
  viewers=2; per_viewer=4; seconds=2; warmup=1; only=4
fi
for f in "$posecastd" "$loadgen"; do
  [ -x "$f" ] || { echo "capacity.sh: $f not built" >&2; exit 1; }
done
fox="$shared/assets/Fox.glb"
graph="$repo/tests/graphs/fox.graph.toml"
if [ ! -f "$fox" ]; then
  # Under CI (any non-empty CI) missing shared data fails; elsewhere the run is skipped, with
  # the exit status ctest reports as skipped (SKIP_RETURN_CODE 77), never as passed.
  if [ -n "${CI:-}" ]; then echo "capacity.sh: $fox missing" >&2; exit 1; fi
  echo "capacity.sh: skipped: $fox missing (set POSECAST_SHARED_DIR)"
  exit 77
fi

work="$(mktemp -d "${TMPDIR:-/tmp}/posecast-capacity.XXXXXX")"
daemon_pid=""
cleanup() {
  if [ -n "$daemon_pid" ]; then kill "$daemon_pid" 2>/dev/null || true; wait "$daemon_pid" 2>/dev/null || true; fi
  rm -rf "$work"
}
trap cleanup EXIT

loadavg() { cut -d' ' -f1-3 /proc/loadavg; }

write_config() {  # N FILE
  local n="$1" file="$2" i
  {
    echo 'tick_rate = 60'
    echo '[limits]'
    echo "max_entities = $max"
    echo "max_clients = $((viewers + 8))"
    echo '[rigs.fox]'
    echo "path = \"$fox\""
    echo '[graphs.fox]'
    echo "path = \"$graph\""
    echo 'rig = "fox"'
    for ((i = 0; i < n; i++)); do
      # A grid 300 units apart (the Fox is about 79 tall); wander gives each its own speeds.
      printf '[[entities]]\nid = "fox%05d"\ngraph = "fox"\nposition = [%d, 0, %d]\nwander = true\nseed = %d\n' \
        "$i" $(((i % 64) * 300)) $(((i / 64) * 300)) $((i + 1))
    done
  } >"$file"
}

# Runs one trial; prints its JSON (the load generator's, plus n and load averages) on stdout.
trial() {
  local n="$1" cfg="$work/n$1.toml" log="$work/n$1.log" port="" mport="" i
  write_config "$n" "$cfg"
  local run_for=$((${warmup%.*} + ${seconds%.*} + 60))
  "$posecastd" --listen 127.0.0.1:0 --metrics 127.0.0.1:0 --config "$cfg" --for "${run_for}s" \
    >"$log" 2>&1 &
  daemon_pid=$!
  for ((i = 0; i < 600; i++)); do
    port="$(sed -n 's/.*posecastd: listening on [^ ]*:\([0-9][0-9]*\).*/\1/p' "$log" | head -n1)"
    mport="$(sed -n 's|.*metrics on http://[^ ]*:\([0-9][0-9]*\)/metrics.*|\1|p' "$log" | head -n1)"
    if [ -n "$port" ] && [ -n "$mport" ] && grep -q 'controller token' "$log"; then break; fi
    kill -0 "$daemon_pid" 2>/dev/null || break
    sleep 0.1
  done
  if [ -z "$port" ] || [ -z "$mport" ]; then
    echo "capacity.sh: N=$n: daemon did not start:" >&2
    cat "$log" >&2
    return 1
  fi
  local before after result rc=0
  before="$(loadavg)"
  result="$("$loadgen" --port "$port" --metrics-port "$mport" --daemon-pid "$daemon_pid" --transport "$transport" --viewers "$viewers" \
    --entities-per-viewer "$per_viewer" --seconds "$seconds" --warmup "$warmup")" || rc=$?
  after="$(loadavg)"
  kill -INT "$daemon_pid" 2>/dev/null || true
  wait "$daemon_pid" 2>/dev/null || true
  daemon_pid=""
  if [ "$rc" != 0 ] || [ -z "$result" ]; then
    echo "capacity.sh: N=$n: load generator failed (status $rc); daemon log:" >&2
    tail -n 20 "$log" >&2
    return 1
  fi
  local stats
  stats="$(grep -o 'tick statistics:.*' "$log" | tail -n1 || true)"
  printf '{"n":%d,"loadavg_before":"%s","loadavg_after":"%s","daemon_exit_statistics":"%s","loadgen":%s}\n' \
    "$n" "$before" "$after" "$stats" "$result"
}

# Field of a trial's JSON by a simple pattern (no jq on the CI image).
p99_of() { sed -n 's/.*"tick_ms":{"p50":[^,]*,"p90":[^,]*,"p99":\([0-9.eE+-]*\).*/\1/p' <<<"$1"; }
num_of() { sed -n "s/.*\"$2\":\([0-9.eE+-]*\).*/\1/p" <<<"$1" | head -n1; }
passes() { awk -v p="$1" -v b="$budget_ms" 'BEGIN { exit !(p != "" && p + 0 < b + 0) }'; }

results=()
run() {  # N -> sets last_p99, appends to results, prints a table row
  local json
  json="$(trial "$1")" || return 1
  results+=("$json")
  last_p99="$(p99_of "$json")"
  printf '%6d  p99 %7s ms  p50 %7s ms  daemon cpu/tick %6s ms  overruns %4s  blocks/s %9s of %9s  gaps %6s  tick-to-wire p50 %6s p99 %6s ms  read-latency p50 %6s p99 %6s ms  loadgen cpu %5s  load %s\n' \
    "$1" "$last_p99" "$(sed -n 's/.*"tick_ms":{"p50":\([0-9.eE+-]*\).*/\1/p' <<<"$json" | cut -c1-6)" \
    "$(num_of "$json" cpu_ms_per_tick | cut -c1-6)" \
    "$(num_of "$json" overruns)" "$(num_of "$json" blocks_per_s | cut -d. -f1)" \
    "$(num_of "$json" expected_blocks_per_s | cut -d. -f1)" "$(num_of "$json" gaps)" \
    "$(sed -n 's/.*"tick_to_wire_ms":{"p50":\([0-9.eE+-]*\).*/\1/p' <<<"$json" | cut -c1-6)" \
    "$(sed -n 's/.*"tick_to_wire_ms":{"p50":[^,]*,"p90":[^,]*,"p99":\([0-9.eE+-]*\).*/\1/p' <<<"$json" | cut -c1-6)" \
    "$(sed -n 's/.*"tick_start_to_read_ms":{"p50":\([0-9.eE+-]*\).*/\1/p' <<<"$json")" \
    "$(sed -n 's/.*"tick_start_to_read_ms":{"p50":[^,]*,"p90":[^,]*,"p99":\([0-9.eE+-]*\).*/\1/p' <<<"$json")" \
    "$(num_of "$json" loadgen_cpu_share | cut -c1-5)" "$(sed -n 's/.*"loadavg_before":"\([^"]*\)".*/\1/p' <<<"$json")" >&2
}

echo "capacity.sh: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), load $(loadavg)" >&2
echo "capacity.sh: transport=$transport viewers=$viewers per_viewer=$per_viewer seconds=$seconds warmup=$warmup budget=${budget_ms}ms" >&2
load_start="$(loadavg)"
best=0
worst=""
if [ -n "$only" ]; then
  run "$only"
  passes "$last_p99" && best="$only" || worst="$only"
else
  n="$start"
  while true; do
    run "$n"
    if passes "$last_p99"; then
      best="$n"
      [ "$n" -ge "$max" ] && break
      n=$((n * 2 > max ? max : n * 2))
    else
      worst="$n"
      break
    fi
  done
  if [ -n "$worst" ]; then
    lo="$best"
    hi="$worst"
    while [ $((hi - lo)) -gt "$resolution" ]; do
      mid=$(((lo + hi) / 2))
      run "$mid"
      if passes "$last_p99"; then lo="$mid"; else hi="$mid"; fi
    done
    best="$lo"
    worst="$hi"  # the smallest failing N found
  fi
fi
load_end="$(loadavg)"

summary="{\"capacity_entities\":$best,\"smallest_failing\":${worst:-null},\"budget_ms\":$budget_ms,\"tick_rate_hz\":60,\"viewers\":$viewers,\"entities_per_viewer\":$per_viewer,\"transport\":\"$transport\",\"seconds\":$seconds,\"warmup\":$warmup,\"cores\":$(nproc),\"loadavg_start\":\"$load_start\",\"loadavg_end\":\"$load_end\",\"trials\":[$(IFS=,; echo "${results[*]}")]}"
echo "$summary"
[ -z "$out" ] || echo "$summary" >"$out"
echo "capacity.sh: capacity $best Fox entities (p99 tick < ${budget_ms} ms; smallest failing: ${worst:-none up to $max}); load $load_start -> $load_end" >&2
if [ "$smoke" = 1 ]; then
  # The smoke run checks the machinery, not the figure: frames flowed and every session lived.
  blocks="$(num_of "${results[0]}" blocks)"
  closed="$(num_of "${results[0]}" closed_sessions)"
  [ -n "$last_p99" ] && [ "${blocks:-0}" -gt 0 ] && [ "${closed:-1}" = 0 ] || {
    echo "capacity.sh: smoke run failed: no frames, a lost session or no metrics" >&2
    exit 1
  }
fi
