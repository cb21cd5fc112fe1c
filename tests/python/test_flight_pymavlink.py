"""Flights through pymavlink and the user scripts of tools/, at real time (--speed 1).

Every flight ends landed and auto-disarmed; all waits are bounded and generous (the
motion itself is simulation-timed, the bounds are only there so a broken stack cannot
hang CI).
"""

from __future__ import annotations

import csv
import json
import math
import time

import pytest

import slung_mav as sm
from slung_mav import mavlink

WAYPOINT_NORTH_M = 5.0


def takeoff_altitude(vehicle) -> float:
    try:
        return float(vehicle.param_read("MIS_TAKEOFF_ALT").value)
    except sm.MavTimeout:
        return 2.5  # PX4's default


def test_record_telemetry_tool(vehicle, tool, tmp_path):
    vehicle.close()  # the tool binds UDP 14550 itself
    out = tmp_path / "telemetry.csv"
    r = tool("record_telemetry.py", "--duration", "3", "--out", str(out), timeout=60)
    assert r.returncode == 0, r.stdout + r.stderr
    with open(out, newline="") as f:
        rows = list(csv.DictReader(f))
    seen = {(row["msg"], row["name"]) for row in rows}
    for key in [("ATTITUDE", "roll"), ("ATTITUDE", "pitch"), ("LOCAL_POSITION_NED", "z"),
                ("NAMED_VALUE_FLOAT", "TD_N"), ("NAMED_VALUE_FLOAT", "SW_PH_E"),
                ("DEBUG_VECT", "SWING_E.x")]:
        assert key in seen, f"{key} not recorded"
    att = [int(row["time_boot_ms"]) for row in rows if row["msg"] == "ATTITUDE"
           and row["name"] == "roll"]
    assert len(att) >= 30, f"only {len(att)} ATTITUDE samples in 3 s (20 Hz expected)"
    assert att == sorted(att), "vehicle time went backwards"
    assert all(math.isfinite(float(row["value"])) for row in rows)


def test_arm_takeoff_fly_land_disarm(vehicle):
    # Given the vehicle on the ground, disarmed,
    alt = takeoff_altitude(vehicle)
    lp0 = vehicle.wait("LOCAL_POSITION_NED", 3.0)
    home = vehicle.wait("GLOBAL_POSITION_INT", 3.0)
    # When armed and switched to TAKEOFF (pymavlink's PX4 mode mapping),
    vehicle.arm(timeout=30.0)
    vehicle.set_mode("TAKEOFF")
    # Then it climbs to the takeoff altitude and holds there (PX4: AUTO.LOITER).
    # (Heights from the start point: with the default `gps` sensing the estimate's z on the
    # ground is not exactly the local origin's; the takeoff altitude is above home.)
    def climbed() -> float:
        return vehicle.height() + lp0.z

    vehicle.wait_until(lambda: climbed() >= 0.85 * alt
                       and vehicle.landed_state == mavlink.MAV_LANDED_STATE_IN_AIR,
                       60.0, f"height {0.85 * alt:.2f} m in the air")
    vehicle.wait_mode("LOITER", 30.0)
    # When sent to a waypoint 5 m north (DO_REPOSITION, as QGC's "go to location"),
    lat, lon = sm.offset_degE7(home.lat, home.lon, WAYPOINT_NORTH_M, 0.0)
    ack = vehicle.command_int(mavlink.MAV_CMD_DO_REPOSITION,
                              mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                              [-1, mavlink.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE, 0, math.nan],
                              lat, lon, alt)
    vehicle.require_accepted(ack, "DO_REPOSITION")

    def at_waypoint():
        lp = vehicle.local_position
        return (lp is not None and abs(lp.x - lp0.x - WAYPOINT_NORTH_M) < 0.5
                and abs(lp.y - lp0.y) < 0.5 and math.hypot(lp.vx, lp.vy) < 0.3)

    # Then it gets there and stops,
    vehicle.wait_until(at_waypoint, 60.0, f"hover {WAYPOINT_NORTH_M} m north")
    assert climbed() == pytest.approx(alt, abs=0.5)
    # When the outer loop is switched to PBC in flight (CTRL_OUTER 0 -> 1), Then either it
    # is taken bumplessly or refused with the old value echoed and a STATUSTEXT (the two
    # documented behaviours); then back to ADRC. Bumpless: the largest distance from the
    # waypoint in the 5 s after the switch is no more than in the 3 s before it (ADRC's
    # lightly damped hover, ζ = k_d / (2 √k_p) ≈ 0.35, still swings there) plus 0.5 m.
    def worst_deviation(seconds: float) -> float:
        worst = 0.0
        t_end = time.monotonic() + seconds
        while time.monotonic() < t_end:
            m = vehicle.recv("LOCAL_POSITION_NED", 0.5)
            if m is not None:
                worst = max(worst, math.dist((m.x - lp0.x, m.y - lp0.y, m.z),
                                             (WAYPOINT_NORTH_M, 0.0, lp0.z - alt)))
        return worst

    before = worst_deviation(3.0)
    t0 = time.monotonic()
    echo = vehicle.param_set("CTRL_OUTER", 1)
    if echo.value == 1:
        after = worst_deviation(5.0)
        # (On the default `gps` sensing the hover itself wanders with the GNSS error, σ ≈
        # 0.5 m horizontally: the margin is that of the noisy hover, not of a bump.)
        assert after <= before + 0.5 and after < 1.5, \
            f"switching to PBC moved the hover: {before:.2f} m before, {after:.2f} m after"
        assert vehicle.param_set("CTRL_OUTER", 0).value == 0
    else:
        assert echo.value == 0
        vehicle.recv(None, 1.0)
        assert vehicle.statustext_since(t0), "in-flight switch refused without a STATUSTEXT"
    # When switched to LAND, Then it lands there and disarms by itself.
    vehicle.set_mode("LAND")
    vehicle.wait_landed_disarmed(90.0)
    lp = vehicle.wait("LOCAL_POSITION_NED", 3.0)
    assert math.hypot(lp.x - lp0.x - WAYPOINT_NORTH_M, lp.y - lp0.y) < 1.0, \
        f"landed at ({lp.x - lp0.x:.2f}, {lp.y - lp0.y:.2f}) m from the start"
    # On the ground where it started, as far as the estimate can tell: with the default
    # `gps` sensing its height follows the receiver's slowly wandering vertical error (a
    # Gauss-Markov error, σ ≈ 0.8 m) over a flight, so the bound adds twice the receiver's
    # vertical accuracy (GPS_RAW_INT.epv, cm; the EKF's own ESTIMATOR_STATUS figure treats
    # the error as white and is smaller); exact state (no receiver): 0.3 m. That it is down
    # is checked above (ON_GROUND, disarmed).
    gps = vehicle.recv("GPS_RAW_INT", 3.0)
    epv = gps.epv / 100.0 if gps is not None and gps.fix_type >= 3 and gps.epv < 65535 \
        and vehicle.recv("ESTIMATOR_STATUS", 3.0) is not None else 0.0
    tol = 0.3 + 2.0 * epv
    assert abs(lp.z - lp0.z) < tol, \
        f"not on the ground: {lp.z - lp0.z:.2f} m from the start (bound {tol:.2f} m)"


def test_fly_mission_tool(vehicle, tool):
    # The user-facing script: built-in square, MISSION_START, reached items reported.
    vehicle.close()  # the tool binds UDP 14550 itself
    r = tool("fly_mission.py", "--square", "3", "--alt", "2", "--timeout", "150", timeout=200)
    assert r.returncode == 0, r.stdout + r.stderr
    summary = json.loads(r.stdout.strip().splitlines()[-1])
    assert summary["missed_waypoints"] == []
    assert {1, 2, 3, 4} <= set(summary["reached"]), summary
    assert summary["landed"] and summary["disarmed"]
