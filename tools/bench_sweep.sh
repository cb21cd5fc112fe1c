#!/usr/bin/env bash
# Sweep throughput, side by side in one run: case-1 runs (full model, 250 Hz, 60 s) per
# minute of `mission sweep --jobs 2` and via a local Ray head, against the ideal
# 2 × 60 s ÷ T1 (T1 = the closed-loop bench's time for one 60 s run) and against the bare
# floor (the bench loop on 2 threads, no sweep machinery).
#
#   bash tools/bench_sweep.sh            # PROFILE=release (default) or PROFILE=ci
#
# Steps: `cargo bench -p mission --bench sweep` (T1, floor, local sweep: see
# mission/benches/sweep.rs); the pyslung wheel built with maturin (same profile) and
# installed in .venv; a Ray head started here on 127.0.0.1 (free ports, dashboard off,
# usage stats off, 2 CPUs, its own temporary directory) and stopped at exit;
# `mission sweep mission/sweeps/bench_case1.toml --ray ADDRESS` timed from start to exit
# (driver start, connection, worker start-up, runs, rows, parquet, summary); then the
# local sweep once more, to bracket the machine's drifting load.
set -euo pipefail
cd "$(dirname "$0")/.."
PROFILE="${PROFILE:-release}"
JOBS=2
CAMPAIGN=mission/sweeps/bench_case1.toml

if [ ! -x .venv/bin/python ]; then
  python3 -m venv .venv
fi
.venv/bin/pip install --quiet --disable-pip-version-check -r tools/requirements.txt

echo "== cargo bench --profile $PROFILE -p mission --bench sweep"
BENCH_LOG="$(mktemp)"
SWEEP_BENCH_JOBS=$JOBS cargo bench --profile "$PROFILE" -p mission --bench sweep 2>/dev/null | tee "$BENCH_LOG"
LINE="$(grep '^SWEEP_BENCH ' "$BENCH_LOG")"
field() { sed -E "s/.* $1=([^ ]+).*/\1/" <<<"$LINE"; }
RUNS="$(field runs)"
IDEAL="$(field ideal_per_min)"
FLOOR="$(field floor_per_min)"
LOCAL="$(field sweep_per_min)"
MISSION="target/$PROFILE/mission"

echo "== pyslung wheel (maturin, profile $PROFILE)"
rm -f target/wheels/pyslung-*.whl
.venv/bin/maturin build --quiet --profile "$PROFILE" -m pyslung/Cargo.toml -i .venv/bin/python -o target/wheels
.venv/bin/pip install --quiet --disable-pip-version-check --force-reinstall --no-deps target/wheels/pyslung-*.whl

echo "== local Ray head on 127.0.0.1"
RAY_TMP="$(mktemp -d /tmp/rswb.XXXXXX)"
read -r -a PORTS <<<"$(.venv/bin/python - <<'EOF'
import socket
socks = [socket.socket() for _ in range(8)]
for s in socks:
    s.bind(("127.0.0.1", 0))
print(" ".join(str(s.getsockname()[1]) for s in socks))
EOF
)"
RAY_USAGE_STATS_ENABLED=0 setsid .venv/bin/ray start --head --block --disable-usage-stats \
  --node-ip-address 127.0.0.1 --port "${PORTS[0]}" --node-manager-port "${PORTS[1]}" \
  --object-manager-port "${PORTS[2]}" --dashboard-agent-listen-port "${PORTS[3]}" \
  --dashboard-agent-grpc-port "${PORTS[4]}" --runtime-env-agent-port "${PORTS[5]}" \
  --metrics-export-port "${PORTS[6]}" --min-worker-port "${PORTS[7]}" \
  --max-worker-port "$((PORTS[7] + 40))" --include-dashboard false --num-cpus "$JOBS" \
  --object-store-memory 209715200 --temp-dir "$RAY_TMP" >"$RAY_TMP/head.log" 2>&1 &
RAY_PID=$!
stop_ray() {
  kill -TERM -- "-$RAY_PID" 2>/dev/null || true
  for _ in $(seq 30); do kill -0 "$RAY_PID" 2>/dev/null || break; sleep 0.5; done
  kill -KILL -- "-$RAY_PID" 2>/dev/null || true
  wait "$RAY_PID" 2>/dev/null || true
  rm -rf "$RAY_TMP"
}
trap stop_ray EXIT
for _ in $(seq 480); do
  grep -q "Ray runtime started" "$RAY_TMP/head.log" && break
  kill -0 "$RAY_PID" 2>/dev/null || { cat "$RAY_TMP/head.log"; exit 1; }
  sleep 0.5
done
ADDRESS="127.0.0.1:${PORTS[0]}"

echo "== mission sweep $CAMPAIGN --ray $ADDRESS"
OUT="$(mktemp -d)"
T0=$(date +%s.%N)
SLUNG_PYTHON="$PWD/.venv/bin/python" RAY_USAGE_STATS_ENABLED=0 \
  "$MISSION" sweep "$CAMPAIGN" --ray "$ADDRESS" --out "$OUT/ray" --no-progress | tee "$OUT/ray.log" | tail -2
T1=$(date +%s.%N)
# The driver's own figure: from connected to the cluster to the last row.
RAY_CONNECTED_S="$(sed -nE 's/.* runs in ([0-9.]+) s: .*/\1/p' "$OUT/ray.log" | tail -1)"

echo "== mission sweep $CAMPAIGN --jobs $JOBS (again, after Ray)"
T2=$(date +%s.%N)
"$MISSION" sweep "$CAMPAIGN" --jobs "$JOBS" --out "$OUT/local" --no-progress | tail -2
T3=$(date +%s.%N)
cmp -s "$OUT/ray/results.csv" "$OUT/local/results.csv" && SAME="identical" || SAME="DIFFERENT"
rm -rf "$OUT"

.venv/bin/python - "$RUNS" "$IDEAL" "$FLOOR" "$LOCAL" "$T0" "$T1" "$T2" "$T3" "$SAME" "$(cut -d' ' -f1-3 /proc/loadavg)" "$RAY_CONNECTED_S" <<'EOF'
import sys
runs, ideal, floor, local = (float(x) for x in sys.argv[1:5])
t0, t1, t2, t3 = (float(x) for x in sys.argv[5:9])
same, load = sys.argv[9], sys.argv[10]
ray_connected = runs / float(sys.argv[11]) * 60
ray = runs / (t1 - t0) * 60
local2 = runs / (t3 - t2) * 60
print()
print(f"summary ({int(runs)} case-1 runs of 60 s, 2 jobs; load average at the end {load}):")
print(f"  ideal 2 x 60 s / T1        {ideal:8.0f} runs/min")
print(f"  bare floor (2 threads)     {floor:8.0f} runs/min  {floor / ideal:6.3f} x ideal")
print(f"  mission sweep --jobs 2     {local:8.0f} runs/min  {local / ideal:6.3f} x ideal  {local / floor:6.3f} x floor")
print(f"  mission sweep --ray        {ray:8.0f} runs/min  {ray / ideal:6.3f} x ideal  {ray / floor:6.3f} x floor   (command start to exit)")
print(f"    counted from connection  {ray_connected:8.0f} runs/min  {ray_connected / ideal:6.3f} x ideal  {ray_connected / floor:6.3f} x floor")
print(f"  mission sweep --jobs 2 (after Ray) {local2:.0f} runs/min  {local2 / ideal:.3f} x ideal")
print(f"  results.csv local vs Ray: {same}")
EOF
