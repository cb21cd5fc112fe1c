#!/usr/bin/env bash
# Runs every test of slung-sitl: formatting, lints, the Rust unit/integration tests
# (reference vectors, physics, controllers, codecs, in-process closed loops) and the
# end-to-end tests that start the real binaries and talk MAVLink over UDP, including the
# pymavlink client tests. Installs what it needs itself (a Python venv in .venv).
set -euo pipefail
cd "$(dirname "$0")/.."

# Each phase's wall time and CPU time (user+sys of the processes it waited for, from
# /proc: 0 where there is none), printed as a table at the end, failed or not. On a shared
# machine the wall time is inflated by the others' load; CPU seconds / cores is what the
# phase costs on a free machine.
PHASE_NAME=""
PHASE_ROWS=()
TEST_T0=$(date +%s%N)
cpu_ticks() { if [ -r /proc/$$/stat ]; then awk '{print $16 + $17}' /proc/$$/stat; else echo 0; fi; }
TEST_C0=$(cpu_ticks)
TICKS=$(getconf CLK_TCK 2>/dev/null || echo 100)
phase_row() {  # NAME T0_NS T1_NS C0_TICKS C1_TICKS
  awk -v n="$1" -v t0="$2" -v t1="$3" -v c0="$4" -v c1="$5" -v hz="$TICKS" \
    'BEGIN { printf "%8.1f s wall %8.1f s cpu  %s\n", (t1 - t0) / 1e9, (c1 - c0) / hz, n }'
}
phase_end() {
  if [ -n "$PHASE_NAME" ]; then
    PHASE_ROWS+=("$(phase_row "$PHASE_NAME" "$PHASE_T0" "$(date +%s%N)" "$PHASE_C0" "$(cpu_ticks)")")
  fi
  PHASE_NAME=""
}
phase() {  # phase NAME: ends the running phase, starts NAME
  phase_end
  PHASE_NAME="$1" PHASE_T0=$(date +%s%N) PHASE_C0=$(cpu_ticks)
  echo "== $1"
}
phase_summary() {
  local rc=$?
  phase_end
  echo "== time per phase (wall, and CPU = user+sys of the phase's processes)"
  printf '%s\n' "${PHASE_ROWS[@]}"
  phase_row "total" "$TEST_T0" "$(date +%s%N)" "$TEST_C0" "$(cpu_ticks)"
  return $rc
}
trap phase_summary EXIT

phase "toolchain"
cargo --version

phase "python venv for the pymavlink clients (tools/requirements.txt)"
if [ ! -x .venv/bin/python ]; then
  python3 -m venv .venv
fi
.venv/bin/pip install --quiet --disable-pip-version-check -r tools/requirements.txt
export SLUNG_PYTHON="$PWD/.venv/bin/python"

phase "Chromium for the live-view browser test (Debian's package; Playwright downloads nothing)"
if ! command -v chromium >/dev/null 2>&1; then
  if [ "$(id -u)" -eq 0 ] && command -v apt-get >/dev/null 2>&1; then
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends chromium >/dev/null
  else
    echo "chromium is not installed: run 'sudo apt-get install chromium' (or set SLUNG_CHROMIUM)" >&2
    exit 1
  fi
fi
export SLUNG_CHROMIUM="${SLUNG_CHROMIUM:-$(command -v chromium)}"
"$SLUNG_CHROMIUM" --version

phase "rust-version covers every dependency's (tools/check_msrv.py)"
python3 tools/check_msrv.py

phase "cargo fmt --check"
cargo fmt --all -- --check

# Profile ci, as the builds below: clippy's build scripts and proc macros (host code,
# compiled for real, not only checked) are then the very ones the ci build reuses.
phase "cargo clippy -D warnings"
cargo clippy --workspace --all-targets --profile ci -- -D warnings

# Everything below builds with the `ci` profile (release optimisation, no LTO: see Cargo.toml).
phase "binaries for the end-to-end tests (profile ci)"
cargo build --profile ci --workspace --bins
export SLUNG_BIN_DIR="$PWD/target/ci"

phase "cargo test (workspace)"
cargo test --workspace --profile ci -- --test-threads=2

phase "pyslung wheel for the Ray sweep test (maturin, profile ci) installed in .venv"
rm -f target/wheels/pyslung-*.whl
.venv/bin/maturin build --quiet --profile ci -m pyslung/Cargo.toml -i .venv/bin/python -o target/wheels
.venv/bin/pip install --quiet --disable-pip-version-check --force-reinstall --no-deps target/wheels/pyslung-*.whl

phase "python end-to-end client tests (pymavlink, MAVSDK, MAVProxy against the real stack)"
"$SLUNG_PYTHON" -m pytest tests/python -q
