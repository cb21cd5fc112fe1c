#!/usr/bin/env bash
# Runs every test of slung-sitl: formatting, lints, the Rust unit/integration tests
# (reference vectors, physics, controllers, codecs, in-process closed loops) and the
# end-to-end tests that start the real binaries and talk MAVLink over UDP, including the
# pymavlink client tests. Installs what it needs itself (a Python venv in .venv).
set -euo pipefail
cd "$(dirname "$0")/.."

echo "== toolchain"
cargo --version

echo "== python venv for the pymavlink clients (tools/requirements.txt)"
if [ ! -x .venv/bin/python ]; then
  python3 -m venv .venv
fi
.venv/bin/pip install --quiet --disable-pip-version-check -r tools/requirements.txt
export SLUNG_PYTHON="$PWD/.venv/bin/python"

echo "== Chromium for the live-view browser test (Debian's package; Playwright downloads nothing)"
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

echo "== rust-version covers every dependency's (tools/check_msrv.py)"
python3 tools/check_msrv.py

echo "== cargo fmt --check"
cargo fmt --all -- --check

# Profile ci, as the builds below: clippy's build scripts and proc macros (host code,
# compiled for real, not only checked) are then the very ones the ci build reuses.
echo "== cargo clippy -D warnings"
cargo clippy --workspace --all-targets --profile ci -- -D warnings

# Everything below builds with the `ci` profile (release optimisation, no LTO: see Cargo.toml).
echo "== binaries for the end-to-end tests (profile ci)"
cargo build --profile ci --workspace --bins
export SLUNG_BIN_DIR="$PWD/target/ci"

echo "== cargo test (workspace)"
cargo test --workspace --profile ci -- --test-threads=2

echo "== pyslung wheel for the Ray sweep test (maturin, profile ci) installed in .venv"
rm -f target/wheels/pyslung-*.whl
.venv/bin/maturin build --quiet --profile ci -m pyslung/Cargo.toml -i .venv/bin/python -o target/wheels
.venv/bin/pip install --quiet --disable-pip-version-check --force-reinstall --no-deps target/wheels/pyslung-*.whl

echo "== python end-to-end client tests (pymavlink, MAVSDK, MAVProxy against the real stack)"
"$SLUNG_PYTHON" -m pytest tests/python -q
