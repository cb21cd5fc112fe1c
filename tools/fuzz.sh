#!/usr/bin/env bash
# Long fuzz run of every target that takes outside input (the `slung_fuzz` crate):
# ≥ 10^6 inputs per target from a fixed seed, built with overflow checks (profile `fuzz`;
# FUZZ_PROFILE=ci reuses the test build, without them).
# Prints per target: inputs, wall time, inputs/s, slowest input, panics, hangs, invariant
# violations (a failure shows its shrunk input); exits non-zero on any failure or hang.
#
#   tools/fuzz.sh                         # all targets, 10^6 inputs each, seed 1
#   tools/fuzz.sh --inputs 20000          # a quicker pass
#   tools/fuzz.sh --target gcs_router     # one target (repeatable); --list names them
#   FUZZ_LOG=fuzz.txt tools/fuzz.sh       # also keep the table in a file
#
# The bounded run in the test suite is `cargo test -p slung_fuzz` (300 inputs x 2 seeds).
set -euo pipefail
cd "$(dirname "$0")/.."

args=("$@")
if [[ ! " ${args[*]-} " =~ " --inputs " ]]; then
  args+=(--inputs 1000000)
fi

profile="${FUZZ_PROFILE:-fuzz}"
cargo build --quiet --profile "$profile" -p slung_fuzz --bin slung_fuzz
start=$(date +%s)
set +e
if [[ -n "${FUZZ_LOG:-}" ]]; then
  ./target/"$profile"/slung_fuzz "${args[@]}" | tee "$FUZZ_LOG"
  rc=${PIPESTATUS[0]}
else
  ./target/"$profile"/slung_fuzz "${args[@]}"
  rc=$?
fi
set -e
echo "fuzz.sh: $(( $(date +%s) - start )) s wall, exit $rc"
exit "$rc"
