"""The same flight through MAVSDK (`mavsdk` 4.x: MAVSDK's C++ core bundled in the wheel,
offline, no mavsdk_server), on UDP 14540 as against PX4 SITL.

The client runs in its own process (tests/python/clients/mavsdk_flight.py) so that the
subprocess timeout bounds anything the C library might block on.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from conftest import OFFBOARD_PORT

CLIENT = Path(__file__).parent / "clients" / "mavsdk_flight.py"
STEPS = ["connect", "health", "params", "mission_raw", "arm", "takeoff", "goto", "land_disarm"]


def test_mavsdk_flight(stack):
    try:
        r = subprocess.run(
            [sys.executable, str(CLIENT), "--connect", f"udpin://127.0.0.1:{OFFBOARD_PORT}"],
            capture_output=True, text=True, timeout=240)
    except subprocess.TimeoutExpired as e:
        out = (e.stdout or b"").decode(errors="replace") if isinstance(e.stdout, bytes) \
            else (e.stdout or "")
        raise AssertionError(f"MAVSDK flight did not finish in 240 s:\n{out}") from None
    done = [ln.split()[1] for ln in r.stdout.splitlines() if ln.startswith("STEP ")]
    assert r.returncode == 0 and r.stdout.rstrip().endswith("PASS"), \
        f"steps passed: {done}\n{r.stdout}\n{r.stderr[-3000:]}"
    assert done == STEPS
