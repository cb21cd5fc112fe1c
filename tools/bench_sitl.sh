#!/usr/bin/env bash
# SITL benchmark: closed-loop real-time factor of the two real binaries (sim_bridge +
# autopilot) over UDP lockstep at --speed 0, Case 1 (mission/scenarios/case1.toml: full
# 8-DOF model, 1 kHz physics, 4 substeps per 250 Hz exchange, ADRC), default rates; and,
# with --realtime, the control period's jitter at --speed 1 (the autopilot's wall-clock
# interval between stepped frames, p50/p99/max, logged at its exit).
#
# Usage: tools/bench_sitl.sh [-n RUNS] [--duration S] [--realtime] [--cpu auto|none|N]
#                            [--sensing P1,P2,...] [--bin-dir DIR] [--no-build]
#   -n RUNS       lockstep runs (default 5) per sensing profile; each prints its real-time
#                 factor, then the median
#   --sensing L   sensing profiles to compare side by side (default ideal; e.g. ideal,gps):
#                 the runs interleave the profiles (run 1 of each, then run 2, …) so that a
#                 change in the machine's load hits them alike; each profile's median and
#                 its ratio to the first profile's are printed. With a profile other than
#                 ideal the autopilot's EKF flies on the raw sensors (started at the
#                 scenario's airborne initial state, as in-process)
#   --bin-dir DIR the binaries' directory (default target/release; implies --no-build)
#   --duration S  simulated seconds per run (default 60)
#   --realtime    then one run of S seconds at --speed 1 (takes S seconds of wall clock)
#   --cpu X       passed to both binaries (default auto: in lockstep both pin themselves to
#                 the same CPU, chosen from the HIL port, the autopilot once it sees
#                 lockstep frames; in real time neither pins; none = scheduler's choice)
#   --no-build    use the existing target/release binaries
#
# The real-time factor is the simulator's own figure from its exit line
# (`counters: … sim_time_s=… wall_s=… real_time_factor=…`, wall clock from frame 0 to the
# end). The autopilot runs as users run it (GCS telemetry streams on, to two UDP ports
# nobody listens on; no TCP server; a scratch parameter directory). Prints `uptime` before
# and after: on this 2-core machine the figures drop when other jobs compete for the CPU.
set -euo pipefail
cd "$(dirname "$0")/.."

runs=5
duration=60
realtime=0
cpu=auto
build=1
sensing=ideal
bin_dir=target/release
while [ $# -gt 0 ]; do
  case "$1" in
    -n) runs="$2"; shift 2 ;;
    --duration) duration="$2"; shift 2 ;;
    --realtime) realtime=1; shift ;;
    --cpu) cpu="$2"; shift 2 ;;
    --no-build) build=0; shift ;;
    --sensing) sensing="$2"; shift 2 ;;
    --bin-dir) bin_dir="$2"; build=0; shift 2 ;;
    -h|--help) sed -n '2,31p' "$0"; exit 0 ;;
    *) echo "unknown argument: $1 (see --help)" >&2; exit 2 ;;
  esac
done

if [ "$build" = 1 ]; then
  cargo build --release -p sim_bridge -p autopilot --bins
fi
sim=$bin_dir/sim_bridge
ap=$bin_dir/autopilot
IFS=, read -r -a profiles <<<"$sensing"
scenario=mission/scenarios/case1.toml
tmp=$(mktemp -d -t bench_sitl.XXXXXX)
sim_pid=""
ap_pid=""
cleanup() {
  # Only the two processes this script started.
  [ -n "$ap_pid" ] && kill -INT "$ap_pid" 2>/dev/null || true
  [ -n "$sim_pid" ] && kill -INT "$sim_pid" 2>/dev/null || true
  rm -rf "$tmp"
}
trap cleanup EXIT

# One flight. $1 = speed, $2 = tag, $3 = sensing profile; leaves the logs in $tmp/sim.$2
# and $tmp/ap.$2.
fly() {
  local speed=$1 tag=$2 profile=${3:-ideal}
  local port=$((20000 + RANDOM % 20000))
  timeout $((duration * 2 + 60)) "$sim" --scenario "$scenario" --duration "$duration" \
    --sensing "$profile" \
    --speed "$speed" --bind "127.0.0.1:$port" --cpu "$cpu" >"$tmp/sim.$tag" 2>&1 &
  sim_pid=$!
  sleep 0.2
  "$ap" --sim "127.0.0.1:$port" --scenario "$scenario" --cpu "$cpu" \
    --gcs-udp "127.0.0.1:$((port + 1)),127.0.0.1:$((port + 2))" \
    --gcs-bind 127.0.0.1:0,127.0.0.1:0 --no-tcp --data-dir "$tmp/data" \
    >"$tmp/ap.$tag" 2>&1 &
  ap_pid=$!
  local rc=0
  wait "$sim_pid" || rc=$?
  sim_pid=""
  kill -INT "$ap_pid" 2>/dev/null || true
  wait "$ap_pid" || true
  ap_pid=""
  if [ "$rc" != 0 ]; then
    echo "sim_bridge failed (exit $rc):" >&2
    tail -5 "$tmp/sim.$tag" >&2
    exit 1
  fi
}

field() { grep -o "$1=[0-9.]*" | tail -1 | cut -d= -f2; }

echo "== $(nproc) CPUs; load before: $(uptime | sed 's/.*load average/load average/')"
echo "== lockstep (--speed 0), Case 1, ${duration} s simulated, --cpu $cpu, $runs runs of ${profiles[*]}"
declare -A rtfs
for i in $(seq 1 "$runs"); do
  for p in "${profiles[@]}"; do
    tag="$p.$i"
    fly 0 "$tag" "$p"
    line=$(grep 'counters:' "$tmp/sim.$tag" | tail -1)
    rtf=$(echo "$line" | field real_time_factor)
    wall=$(echo "$line" | field wall_s)
    frames=$(echo "$line" | field frames_sent)
    resent=$(echo "$line" | field resent)
    us=$(awk -v w="$wall" -v f="$frames" 'BEGIN { printf "%.1f", (f > 0 ? w * 1e6 / f : 0) }')
    pin=$(grep -o 'pinned to CPU [0-9]*' "$tmp/sim.$tag" | head -1 | sed 's/pinned to //' || true)
    ap_pin=$(grep -o 'pinned to CPU [0-9]*' "$tmp/ap.$tag" | head -1 | sed 's/pinned to //' || true)
    echo "run $i $p: real_time_factor=$rtf wall_s=$wall frames=$frames resent=$resent (${us} µs per exchange; sim on ${pin:-any CPU}, autopilot on ${ap_pin:-any CPU})"
    rtfs[$p]="${rtfs[$p]:-} $rtf"
  done
done
median_of() { printf '%s\n' $1 | sort -g | awk '{ a[NR] = $1 } END { if (NR % 2) print a[(NR + 1) / 2]; else printf "%.1f\n", (a[NR / 2] + a[NR / 2 + 1]) / 2 }'; }
# The median, and the best run (the least disturbed by other jobs on a shared machine).
best_of() { printf '%s\n' $1 | sort -g | tail -1; }
base=""
base_best=""
for p in "${profiles[@]}"; do
  m=$(median_of "${rtfs[$p]}")
  b=$(best_of "${rtfs[$p]}")
  if [ -z "$base" ]; then
    base=$m
    base_best=$b
    echo "median $p: real_time_factor=$m, best $b (target ≥ 250, at least 200)"
  else
    ratio=$(awk -v a="$m" -v b="$base" 'BEGIN { printf "%.2f", (b > 0 ? a / b : 0) }')
    ratio_best=$(awk -v a="$b" -v b="$base_best" 'BEGIN { printf "%.2f", (b > 0 ? a / b : 0) }')
    echo "median $p: real_time_factor=$m = ${ratio} × ${profiles[0]}; best $b = ${ratio_best} × ${profiles[0]}'s best"
  fi
done

if [ "$realtime" = 1 ]; then
  echo "== real time (--speed 1), Case 1, ${duration} s"
  fly 1 rt
  grep -o 'missed=[0-9]* lost_events=[0-9]* overruns=[0-9]*' "$tmp/sim.rt" | tail -1 |
    sed 's/^/sim: /'
  jitter=$(grep -o 'frame interval.*' "$tmp/ap.rt" | tail -1)
  echo "autopilot control period (nominal 4000 µs): ${jitter#*: }"
fi
echo "== load after: $(uptime | sed 's/.*load average/load average/')"
