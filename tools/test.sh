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
# uv installs the ~2 GB of wheels (ray, MAVProxy's numpy/matplotlib/opencv, pyarrow,
# playwright) in parallel: ~20 s where pip takes minutes, the registry's downloads being
# uncached. Same pins; pip installs them if uv cannot be had.
UV_VERSION=0.13.8
if [ ! -x .venv/bin/uv ]; then
  .venv/bin/pip install --quiet --disable-pip-version-check "uv==$UV_VERSION" || true
fi
if ! { [ -x .venv/bin/uv ] && .venv/bin/uv pip install --quiet --compile-bytecode \
         --python .venv/bin/python -r tools/requirements.txt; }; then
  .venv/bin/pip install --quiet --disable-pip-version-check -r tools/requirements.txt
fi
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

# One compile serves clippy and the tests. clippy-driver is rustc plus clippy's lints: as
# cargo's RUSTC_WORKSPACE_WRAPPER (what `cargo clippy` itself sets, with CLIPPY_ARGS
# carrying `-D warnings`) it lints every workspace crate while compiling it for real, so
# `cargo test --all-targets --no-run` below is `cargo clippy --all-targets -D warnings`
# and the test build at once. (A separate `cargo clippy` is a check build: it type-checks
# every dependency a second time and every workspace crate twice more.) Dependencies are
# built by plain rustc, as with `cargo clippy`. Every cargo command below, maturin's
# included, sees the same wrapper, so none rebuilds what another built.
CLIPPY_DRIVER="$(rustc --print sysroot)/bin/clippy-driver"
if [ ! -x "$CLIPPY_DRIVER" ]; then
  echo "clippy is not installed: rustup component add clippy" >&2
  exit 1
fi
export RUSTC_WORKSPACE_WRAPPER="$CLIPPY_DRIVER"
export CLIPPY_ARGS="-D__CLIPPY_HACKERY__warnings__CLIPPY_HACKERY__"

# Everything builds with the `ci` profile (release optimisation, no LTO: see Cargo.toml).
# The binaries and examples first, with the dev-dependencies on (an example needs them):
# cargo then resolves the dependencies' features as for the tests (criterion turns on more
# of regex-automata, serde, nix), so the test build below reuses all of it. A plain
# `cargo build --bins` resolves them without, and the test build compiled every workspace
# crate a second time.
phase "clippy -D warnings + build of the libraries, binaries, examples (profile ci)"
cargo build --workspace --bins --examples --profile ci
export SLUNG_BIN_DIR="$PWD/target/ci"
for exe in mission sim_bridge autopilot; do
  if [ ! -x "$SLUNG_BIN_DIR/$exe" ]; then
    echo "$SLUNG_BIN_DIR/$exe was not built" >&2
    exit 1
  fi
done

phase "pyslung wheel for the Ray sweep test (maturin, profile ci) installed in .venv"
rm -f target/wheels/pyslung-*.whl
.venv/bin/maturin build --quiet --profile ci -m pyslung/Cargo.toml -i .venv/bin/python -o target/wheels
.venv/bin/pip install --quiet --disable-pip-version-check --force-reinstall --no-deps target/wheels/pyslung-*.whl

# The Python suite spends most of its time waiting on the vehicle's real-time telemetry
# (the clients keep wall-clock timeouts, so its stacks fly at real time): it runs in the
# background while the Rust tests build and run, its output kept for the end. Three
# pytest-xdist workers (SLUNG_PYTEST_WORKERS overrides), one more than this 2-core machine's
# cores since the flights mostly wait on the wall clock (warm target, side by side: 2 workers
# 321-357 s, 3 workers 234 s, all passing; the stacks run paced lockstep, so a busy machine
# slows a flight but does not change it), each with its own stack on
# its own ports (tests/python/conftest.py); a module's tests share its stack, so a module
# runs whole on one worker (--dist loadfile). The Rust tests start stacks of their own, so
# the suite's ports move off the defaults (SLUNG_E2E_PORT_OFFSET, here 10000 unless set:
# 14560, 24550, 24540, 15760, below the ephemeral range the Rust tests' ports come from).
PYTEST_LOG="$PWD/target/pytest-e2e.log"
PYTEST_T0=$(date +%s%N)
SLUNG_E2E_PORT_OFFSET="${SLUNG_E2E_PORT_OFFSET:-10000}" setsid "$SLUNG_PYTHON" -m pytest \
  tests/python -q -n "${SLUNG_PYTEST_WORKERS:-3}" --dist loadfile --durations=15 \
  >"$PYTEST_LOG" 2>&1 </dev/null &
PYTEST_PID=$!
echo "== python end-to-end client tests started in the background (pid $PYTEST_PID, log $PYTEST_LOG)"
stop_pytest() {  # on an early exit: Ctrl-C to the suite (its fixtures stop their stacks)
  if [ -n "${PYTEST_PID:-}" ] && kill -0 "$PYTEST_PID" 2>/dev/null; then
    kill -INT -- "-$PYTEST_PID" 2>/dev/null || true
    for _ in $(seq 60); do kill -0 "$PYTEST_PID" 2>/dev/null || break; sleep 0.5; done
    kill -KILL -- "-$PYTEST_PID" 2>/dev/null || true
    # Stacks a fixture started in their own session survive a killed suite and would hold
    # the ports of the next run: stop this checkout's binaries that are still running.
    pkill -KILL -f "^$SLUNG_BIN_DIR/(sim_bridge|autopilot) " 2>/dev/null || true
  fi
}
trap 'phase_end; stop_pytest; phase_summary' EXIT

phase "clippy -D warnings + build of the tests and benches (profile ci)"
cargo test --workspace --all-targets --profile ci --no-run

# --no-fail-fast: every test binary runs and every failure is listed, and a Rust failure
# does not cut the Python suite short (both are reported, then the exit status is non-zero).
phase "cargo test (workspace)"
RUST_TEST_RC=0
cargo test --workspace --profile ci --no-fail-fast -- --test-threads=2 || RUST_TEST_RC=$?

# This phase's wall time is what is left of the suite after the Rust tests; its CPU time is
# the whole suite's (counted when it ends). The row after it: the suite's own wall time.
phase "python end-to-end client tests (pymavlink, MAVSDK, MAVProxy against the real stack)"
PYTEST_RC=0
wait "$PYTEST_PID" || PYTEST_RC=$?
PYTEST_PID=""
cat "$PYTEST_LOG"
phase_end
PHASE_ROWS+=("$(awk -v t0="$PYTEST_T0" -v t1="$(date +%s%N)" \
  'BEGIN { printf "%8.1f s wall                python suite from its start (beside the Rust tests)\n", (t1 - t0) / 1e9 }')")
if [ "$RUST_TEST_RC" -ne 0 ]; then
  echo "cargo test failed (exit $RUST_TEST_RC): see its output above" >&2
fi
if [ "$PYTEST_RC" -ne 0 ]; then
  echo "the Python client tests failed (exit $PYTEST_RC)" >&2
fi
[ "$RUST_TEST_RC" -eq 0 ] && [ "$PYTEST_RC" -eq 0 ]
