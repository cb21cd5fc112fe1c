"""Geofence and rally plans, DO_JUMP, DO_SET_MISSION_CURRENT and the setpoint streams,
against the real binaries with pymavlink (as QGroundControl / MAVProxy use them).

- Fence and rally plans go up and come back field for field, each in its own store (the
  mission is untouched); a broken fence upload is refused with its MAV_MISSION_RESULT and
  the stored fence is unchanged.
- A mission with DO_JUMP (repeat 1) flies its leg twice: MISSION_ITEM_REACHED for every
  pass and for the final NAV_LAND; POSITION_TARGET_LOCAL_NED and ATTITUDE_TARGET stream
  while flying.
- A mission crossing an exclusion zone triggers GF_ACTION (default 2, hold: PX4's
  AUTO.LOITER) with a CRITICAL STATUSTEXT, before the zone (GF_PREDICT).

Flights at the stack's speed (real time by default); every wait is bounded and generous.
"""

from __future__ import annotations

import math
import time

import pytest

import slung_mav as sm
from slung_mav import MissionItem, mavlink

FENCE = mavlink.MAV_MISSION_TYPE_FENCE
RALLY = mavlink.MAV_MISSION_TYPE_RALLY


def home(vehicle) -> tuple[int, int]:
    pos = vehicle.wait("GLOBAL_POSITION_INT", 3.0)
    return pos.lat, pos.lon


def fence_item(command: int, lat: int, lon: int, p1: float, p2: float = 0.0) -> MissionItem:
    return MissionItem(command, frame=mavlink.MAV_FRAME_GLOBAL, param1=p1, param2=p2,
                       x=lat, y=lon, z=0.0)


def square(lat0: int, lon0: int, command: int, n0: float, n1: float, e0: float,
           e1: float) -> list:
    pts = [(n0, e0), (n1, e0), (n1, e1), (n0, e1)]
    return [fence_item(command, *sm.offset_degE7(lat0, lon0, n, e), 4) for n, e in pts]


def assert_same(got: list, want: list) -> None:
    assert len(got) == len(want), f"{len(got)} items stored, {len(want)} expected"
    for i, (g, w) in enumerate(zip(got, want)):
        assert g.same_as(w), f"item {i} differs:\n  got  {g}\n  want {w}"


def test_fence_and_rally_round_trip(vehicle):
    lat, lon = home(vehicle)
    mission = [MissionItem(mavlink.MAV_CMD_NAV_TAKEOFF, x=lat, y=lon, z=3.0),
               MissionItem(mavlink.MAV_CMD_NAV_LAND, x=lat, y=lon, z=0.0)]
    assert vehicle.mission_upload(mission) == mavlink.MAV_MISSION_ACCEPTED
    # Given an inclusion square ±100 m, an exclusion square and an exclusion circle.
    fence = square(lat, lon, mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
                   -100, 100, -100, 100)
    fence += square(lat, lon, mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION, 20, 30, -5, 5)
    fence.append(fence_item(mavlink.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION,
                            *sm.offset_degE7(lat, lon, -40, 0), 6.0))
    rally = [MissionItem(mavlink.MAV_CMD_NAV_RALLY_POINT,
                         frame=mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                         x=la, y=lo, z=8.0)
             for la, lo in (sm.offset_degE7(lat, lon, 15, 0), sm.offset_degE7(lat, lon, 0, -15))]
    # When uploaded as FENCE and RALLY plans,
    assert vehicle.mission_upload(fence, mission_type=FENCE) == mavlink.MAV_MISSION_ACCEPTED
    vehicle.drain()
    assert vehicle.mission_upload(rally, mission_type=RALLY) == mavlink.MAV_MISSION_ACCEPTED
    vehicle.drain()
    # Then each comes back field for field, and the mission is untouched.
    assert_same(vehicle.mission_download(FENCE), fence)
    assert_same(vehicle.mission_download(RALLY), rally)
    assert_same(vehicle.mission_download(), mission)

    # When a broken fence is uploaded (a polygon announcing 5 vertices, 4 sent; a
    # self-intersecting one; a zero radius): Then it is refused with its result and the
    # stored fence is unchanged.
    short = square(lat, lon, mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION, 0, 9, 0, 9)
    for it in short:
        it.param1 = 5
    bowtie = square(lat, lon, mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION, 0, 9, 0, 9)
    bowtie[1], bowtie[2] = bowtie[2], bowtie[1]
    zero = [fence_item(mavlink.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, lat, lon, 0.0)]
    for broken, result in ((short, mavlink.MAV_MISSION_INVALID_PARAM1),
                           (bowtie, mavlink.MAV_MISSION_INVALID),
                           (zero, mavlink.MAV_MISSION_INVALID_PARAM1)):
        assert vehicle.mission_upload(broken, mission_type=FENCE) == result
        vehicle.drain()
        assert_same(vehicle.mission_download(FENCE), fence)
    # Clearing the fence leaves the rally points; clearing ALL empties everything.
    assert vehicle.mission_clear(FENCE) == mavlink.MAV_MISSION_ACCEPTED
    assert vehicle.mission_download(FENCE) == []
    assert_same(vehicle.mission_download(RALLY), rally)
    assert vehicle.mission_clear(mavlink.MAV_MISSION_TYPE_ALL) == mavlink.MAV_MISSION_ACCEPTED
    assert vehicle.mission_download(RALLY) == []
    assert vehicle.mission_download() == []


def test_do_set_mission_current_command(vehicle):
    lat, lon = home(vehicle)
    items = [MissionItem(mavlink.MAV_CMD_NAV_WAYPOINT, x=lat, y=lon, z=3.0 + k)
             for k in range(3)]
    assert vehicle.mission_upload(items) == mavlink.MAV_MISSION_ACCEPTED
    vehicle.drain()
    ack = vehicle.command_long(mavlink.MAV_CMD_DO_SET_MISSION_CURRENT, [2, 0])
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED
    vehicle.wait("MISSION_CURRENT", 3.0, cond=lambda m: m.seq == 2, what="MISSION_CURRENT 2")
    ack = vehicle.command_long(mavlink.MAV_CMD_DO_SET_MISSION_CURRENT, [7, 0])
    assert ack.result == mavlink.MAV_RESULT_FAILED
    cur = vehicle.wait("MISSION_CURRENT", 3.0)
    assert cur.seq == 2
    assert vehicle.mission_clear() == mavlink.MAV_MISSION_ACCEPTED


def no_pacing_failsafe(vehicle) -> None:
    """These flights are about missions, not real-time pacing: a loaded CI machine can
    drop HIL frames at --speed 1, and the HIL-loss failsafe would then hold the vehicle
    mid-mission. HIL_LOSS_THR = 1 turns that failsafe off (its documented off value)."""
    assert vehicle.param_set("HIL_LOSS_THR", 1.0).value == pytest.approx(1.0)


def fly_and_collect(vehicle, timeout: float, watch=None) -> tuple[list, set]:
    """Arm, MISSION_START, and gather MISSION_ITEM_REACHED and message types until the
    vehicle has flown, landed and disarmed (or `watch()` says stop)."""
    no_pacing_failsafe(vehicle)
    vehicle.arm(timeout=30.0)
    ack = vehicle.command_long(mavlink.MAV_CMD_MISSION_START, [0, 0])
    vehicle.require_accepted(ack, "MISSION_START")
    reached, seen, flown = [], set(), False
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        m = vehicle.recv(None, 0.5)
        if m is None:
            continue
        t = m.get_type()
        seen.add(t)
        if t == "MISSION_ITEM_REACHED":
            reached.append(m.seq)
        flown |= vehicle.landed_state == mavlink.MAV_LANDED_STATE_IN_AIR
        if watch is not None and watch(m):
            return reached, seen
        if flown and vehicle.landed_state == mavlink.MAV_LANDED_STATE_ON_GROUND \
                and not vehicle.armed:
            return reached, seen
    raise sm.MavTimeout(f"mission not done in {timeout:.0f} s: reached {reached}")


def test_do_jump_repeats_the_leg_and_streams_setpoints(vehicle):
    # Given: takeoff 2 m, a leg of two waypoints 3 m out, DO_JUMP back to the leg with
    # repeat count 1, land at home.
    lat, lon = home(vehicle)
    a = sm.offset_degE7(lat, lon, 3.0, 0.0)
    b = sm.offset_degE7(lat, lon, 3.0, 3.0)
    items = [MissionItem(mavlink.MAV_CMD_NAV_TAKEOFF, x=lat, y=lon, z=2.0, current=1),
             MissionItem(mavlink.MAV_CMD_NAV_WAYPOINT, param2=0.8, x=a[0], y=a[1], z=2.0),
             MissionItem(mavlink.MAV_CMD_NAV_WAYPOINT, param2=0.8, x=b[0], y=b[1], z=2.0),
             MissionItem(mavlink.MAV_CMD_DO_JUMP, frame=mavlink.MAV_FRAME_MISSION,
                         param1=1, param2=1),
             MissionItem(mavlink.MAV_CMD_NAV_LAND, x=lat, y=lon, z=0.0)]
    assert vehicle.mission_upload(items) == mavlink.MAV_MISSION_ACCEPTED
    vehicle.drain()
    assert_same(vehicle.mission_download(), items)
    # When flown,
    reached, seen = fly_and_collect(vehicle, 240.0)
    # Then the leg is flown twice (1 + repeat count), every item reported each pass, the
    # final NAV_LAND included; the setpoint streams were on while flying.
    assert reached == [0, 1, 2, 3, 1, 2, 3, 4], reached
    for t in ("POSITION_TARGET_LOCAL_NED", "ATTITUDE_TARGET"):
        assert t in seen, f"no {t} while flying"
    vehicle.mission_clear()


def test_position_and_attitude_targets_are_consistent(vehicle):
    # While hovering (takeoff), POSITION_TARGET_LOCAL_NED is in LOCAL_NED with yaw rate
    # ignored, ATTITUDE_TARGET a unit quaternion near level with thrust near hover.
    no_pacing_failsafe(vehicle)
    vehicle.set_mode("LOITER")  # out of mission mode (the previous test's mission is gone)
    vehicle.arm(timeout=30.0)
    vehicle.set_mode("TAKEOFF")
    vehicle.wait_mode("LOITER", 60.0)
    pt = vehicle.wait("POSITION_TARGET_LOCAL_NED", 5.0)
    assert pt.coordinate_frame == mavlink.MAV_FRAME_LOCAL_NED
    assert pt.type_mask & mavlink.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE
    lp = vehicle.wait("LOCAL_POSITION_NED", 3.0)
    assert abs(pt.z - lp.z) < 0.5 and pt.z < -1.0, (pt.z, lp.z)
    at = vehicle.wait("ATTITUDE_TARGET", 5.0)
    assert abs(math.sqrt(sum(q * q for q in at.q)) - 1.0) < 1e-3
    assert abs(at.q[0]) > 0.99, at.q  # level within ~16°
    assert 0.1 < at.thrust < 0.9, at.thrust
    vehicle.set_mode("LAND")
    vehicle.wait_landed_disarmed(90.0)


def test_mission_crossing_an_exclusion_zone_holds_before_it(vehicle):
    # Given an exclusion square 8..14 m north across a 20 m leg, GF_ACTION 2 (hold).
    lat, lon = home(vehicle)
    assert vehicle.param_set("GF_ACTION", 2).value == 2
    fence = square(lat, lon, mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION, 8, 14, -5, 5)
    assert vehicle.mission_upload(fence, mission_type=FENCE) == mavlink.MAV_MISSION_ACCEPTED
    vehicle.drain()
    far = sm.offset_degE7(lat, lon, 20.0, 0.0)
    items = [MissionItem(mavlink.MAV_CMD_NAV_TAKEOFF, x=lat, y=lon, z=3.0, current=1),
             MissionItem(mavlink.MAV_CMD_NAV_WAYPOINT, x=far[0], y=far[1], z=3.0),
             MissionItem(mavlink.MAV_CMD_NAV_LAND, x=far[0], y=far[1], z=0.0)]
    assert vehicle.mission_upload(items) == mavlink.MAV_MISSION_ACCEPTED
    vehicle.drain()
    lp0 = vehicle.wait("LOCAL_POSITION_NED", 3.0)
    t0 = time.monotonic()
    # When flown: Then the breach is reported CRITICAL and the vehicle holds (AUTO.LOITER).
    breach = [None]

    def breached(m):
        if m.get_type() == "STATUSTEXT" and "Geofence breached" in str(m.text):
            breach[0] = m
            return True
        return False

    reached, _ = fly_and_collect(vehicle, 120.0, watch=breached)
    assert breach[0] is not None, vehicle.statustext_since(t0)
    assert breach[0].severity <= mavlink.MAV_SEVERITY_CRITICAL
    assert "exclusion zone 0" in str(breach[0].text) and "holding" in str(breach[0].text)
    vehicle.wait_mode("LOITER", 10.0)
    # It comes to rest before the zone (GF_PREDICT), the far waypoint never reached.
    def settled():
        lp = vehicle.local_position
        return lp is not None and math.hypot(lp.vx, lp.vy) < 0.1
    vehicle.wait_until(settled, 30.0, "at rest after the breach")
    north = vehicle.local_position.x - lp0.x
    assert 3.0 < north < 8.5, f"stopped {north:.2f} m north (zone from 8 m)"
    assert 1 not in reached
    # Then the pilot lands it.
    vehicle.set_mode("LAND")
    vehicle.wait_landed_disarmed(90.0)
    assert vehicle.mission_clear(mavlink.MAV_MISSION_TYPE_ALL) == mavlink.MAV_MISSION_ACCEPTED
