#!/usr/bin/env bash
# Soak test: the SITL stack at full lockstep speed for an hour (default) under telemetry,
# mission and parameter traffic from four clients; reports RSS over time and every error.
# See tools/soak.py for what the clients do. Builds the binaries (profile ci) first and uses
# the repository's .venv (tools/requirements.txt) if there is one.
#   tools/soak.sh                      # one hour
#   tools/soak.sh --duration 60        # one minute (what the test suite runs)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --quiet --profile ci -p sim_bridge -p autopilot --bins
export SLUNG_BIN_DIR="${SLUNG_BIN_DIR:-$PWD/target/ci}"
py="${SLUNG_PYTHON:-python3}"
[[ -x .venv/bin/python ]] && py="${SLUNG_PYTHON:-.venv/bin/python}"
exec "$py" tools/soak.py "$@"
