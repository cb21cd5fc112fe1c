"""The tools without a vehicle: command lines and the mission file readers.

The plan files are the `mission` crate's reference files (written by QGroundControl and by
pymavlink's mavwp), so the Python reader and the Rust one read the same missions.
"""

from __future__ import annotations

import math
import subprocess
import sys

import pytest

import slung_mav as sm
from conftest import REPO, TOOLS
from slung_mav import mavlink

PLANS = REPO / "mission" / "tests" / "data" / "plans"
SCRIPTS = ["fly_mission.py", "perturb_payload.py", "tune_live.py", "record_telemetry.py"]


@pytest.mark.parametrize("script", SCRIPTS)
def test_help(script):
    r = subprocess.run([sys.executable, str(TOOLS / script), "--help"], capture_output=True,
                       text=True, timeout=30)
    assert r.returncode == 0, r.stderr
    assert "--connect" in r.stdout and sm.DEFAULT_CONNECT in r.stdout


@pytest.mark.parametrize("script,args", [
    ("perturb_payload.py", ["--theta-rate", "0", "--phi-rate", "0"]),  # a kick of nothing
    ("perturb_payload.py", ["--phi-rate", "nan"]),
    ("tune_live.py", []),  # nothing to do
    ("tune_live.py", ["--set", "ADRC_KP_X"]),  # no value
    ("record_telemetry.py", ["--messages", "NO_SUCH_MESSAGE"]),
    ("record_telemetry.py", ["--rate", "ATTITUDE=-5"]),
])
def test_bad_arguments_rejected(script, args):
    r = subprocess.run([sys.executable, str(TOOLS / script), *args], capture_output=True,
                       text=True, timeout=30)
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert "error:" in r.stderr


def test_qgc_plan_read():
    items = sm.load_plan(str(PLANS / "qgc_written.plan"))
    assert [i.command for i in items] == [22, 16, 178, 177, 21]
    assert items[0].frame == mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    assert (items[1].x, items[1].y, items[1].z) == (473985099, 85451002, 15.0)
    assert items[1].param1 == 2.5  # hold time
    assert math.isnan(items[1].param4)  # QGC's null yaw
    assert items[2].frame == mavlink.MAV_FRAME_MISSION
    assert items[2].param2 == 3.5  # DO_CHANGE_SPEED 3.5 m/s
    assert items[3].param1 == 1.0  # DO_JUMP to doJumpId 2 = item index 1
    assert items[0].current == 1 and sum(i.current for i in items) == 1


def test_wpl_read_skips_home_row():
    items = sm.load_plan(str(PLANS / "mavwp_written.waypoints"))
    assert [i.command for i in items] == [22, 16, 16, 177, 21]  # row 0 (home) is no item
    assert (items[0].x, items[0].y, items[0].z) == (473977420, 85455940, 15.0)
    assert items[3].param1 == 1.0  # DO_JUMP to row 2 = item index 1
    assert items[2].y == 85458590  # the whitespace-separated row


@pytest.mark.parametrize("name,why", [
    ("bad_header.waypoints", "header"),
    ("wrong_columns.waypoints", "12 fields"),
    ("non_finite.waypoints", "non-finite"),
    ("non_numeric.waypoints", "abc"),
    ("truncated.plan", "JSON"),
    ("unknown_filetype.plan", "fileType"),
    ("missing_mission.plan", "missing"),
    ("bad_jump.plan", "DO_JUMP"),
    ("complex_item.plan", "complex"),
])
def test_bad_plan_files_refused(name, why):
    with pytest.raises(sm.PlanError, match=why):
        sm.load_plan(str(PLANS / name))


def test_square_mission_geometry():
    lat0, lon0 = 473977420, 85455940
    items = sm.square_mission(lat0, lon0, side_m=10.0, alt_m=3.0)
    assert [i.command for i in items] == [22, 16, 16, 16, 16, 21]
    # The NE corner is 10 m north and 10 m east (flat earth, ~1 cm).
    ne = items[2]
    dn = (ne.x - lat0) * 1e-7 * math.pi / 180 * 6371000
    de = (ne.y - lon0) * 1e-7 * math.pi / 180 * 6371000 * math.cos(math.radians(lat0 * 1e-7))
    assert dn == pytest.approx(10.0, abs=0.02) and de == pytest.approx(10.0, abs=0.02)
    assert all(i.z == 3.0 for i in items[:-1]) and items[-1].z == 0.0


def test_bytewise_int_encoding_round_trip():
    # PX4 / PARAM_ENCODE_BYTEWISE: an int32 travels as the float with the same bytes.
    for value in (0, 1, 2, -1, 123456, 2**31 - 1):
        wire = sm._bytewise_float_from_int(value)
        assert sm._bytewise_int_from_float(wire) == value
    assert sm._bytewise_float_from_int(1) != 1.0  # bytewise, not a cast


@pytest.mark.parametrize("name", ["square_survey", "delivery_lower"])
def test_shipped_plan_same_in_both_formats(name):
    # The project's shipped plans exist as QGC .plan and as QGC WPL 110: both read the same.
    plan = sm.load_plan(str(REPO / "mission" / "plans" / f"{name}.plan"))
    wpl = sm.load_plan(str(REPO / "mission" / "plans" / f"{name}.waypoints"))
    assert len(plan) == len(wpl) > 2
    for i, (a, b) in enumerate(zip(plan, wpl)):
        assert a.same_as(b, tol=1e-6), f"item {i}: {a} != {b}"
