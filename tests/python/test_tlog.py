"""`mission fly`'s flight.tlog read by pymavlink, as users and ground stations read it.

Flies the shipped square-survey plan through ``mission fly`` (the real ``sim_bridge`` and
``autopilot`` from ``$SLUNG_BIN_DIR``, lockstep at ``--speed 0``, on free ports, so it runs
beside any other stack), then reads ``flight.tlog``:

- with ``mavutil.mavlink_connection(tlog)`` (pymavlink's ``mavlogfile``): every record is a
  timestamped MAVLink frame with a valid CRC (``robust_parsing`` off: a bad frame raises);
  the vehicle's heartbeats, mission progress and the slung-load telemetry are there;
- with ``mavlogdump.py`` (pymavlink's command-line dumper, the same interpreter's script):
  it exits 0 and prints the message types.

This module does not use the shared ``stack`` fixture: ``mission fly`` starts and stops its
own processes.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from pymavlink import mavutil

from conftest import bin_dir, require_bin

REPO = Path(__file__).resolve().parents[2]
PLAN = REPO / "mission" / "plans" / "square_survey.plan"




@pytest.fixture(scope="module")
def flown(tmp_path_factory) -> Path:
    mission = require_bin("mission")
    for exe in ("sim_bridge", "autopilot"):
        require_bin(exe)
    out = tmp_path_factory.mktemp("fly-square")
    env = dict(os.environ, SLUNG_BIN_DIR=str(bin_dir()), HOME=str(out))
    p = subprocess.run([str(mission), "fly", str(PLAN), "--speed", "0", "--no-progress",
                        "--out", str(out)], capture_output=True, text=True, timeout=300,
                       env=env, cwd=out)
    if p.returncode != 0:
        logs = "\n".join(f"--- {n}\n{(out / n).read_text(errors='replace')[-3000:]}"
                         for n in ("autopilot.log", "sim_bridge.log") if (out / n).exists())
        pytest.fail(f"mission fly failed ({p.returncode}):\n{p.stdout}\n{p.stderr}\n{logs}")
    return out


def test_pymavlink_reads_every_frame_of_the_tlog(flown: Path):
    log = mavutil.mavlink_connection(str(flown / "flight.tlog"), robust_parsing=False)
    types: dict[str, int] = {}
    reached: set[int] = set()
    last_ts = 0.0
    while True:
        m = log.recv_match()
        if m is None:
            break
        t = m.get_type()
        assert t != "BAD_DATA", f"undecodable frame: {m}"
        types[t] = types.get(t, 0) + 1
        ts = getattr(m, "_timestamp", 0.0)
        assert ts >= last_ts - 1e-6, "tlog timestamps go back"
        last_ts = ts
        if t == "MISSION_ITEM_REACHED":
            reached.add(m.seq)
        if t == "HEARTBEAT":
            assert m.get_srcSystem() == 1
            assert m.autopilot == mavutil.mavlink.MAV_AUTOPILOT_PX4
    for needed in ("HEARTBEAT", "EXTENDED_SYS_STATE", "LOCAL_POSITION_NED", "NAMED_VALUE_FLOAT",
                   "DEBUG_VECT"):
        assert types.get(needed, 0) > 0, f"no {needed} in the tlog: {sorted(types)}"
    # The square survey has 7 items (takeoff, 5 waypoints, land): every item before the
    # landing reports reached (the landing ends landed and disarmed, which `mission fly`
    # waits for before it stops the stack).
    assert set(range(6)) <= reached, f"items reached: {sorted(reached)}"


def test_mavlogdump_dumps_the_tlog(flown: Path):
    script = shutil.which("mavlogdump.py", path=str(Path(sys.executable).parent)) or \
        shutil.which("mavlogdump.py")
    if script is None:
        pytest.fail("mavlogdump.py not installed with pymavlink (tools/requirements.txt)")
    p = subprocess.run([sys.executable, script, "--types", "HEARTBEAT,MISSION_ITEM_REACHED",
                        str(flown / "flight.tlog")], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert "HEARTBEAT" in p.stdout
    assert "MISSION_ITEM_REACHED" in p.stdout
