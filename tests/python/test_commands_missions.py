"""Commands (COMMAND_ACK) and the mission protocol, on the ground (pymavlink)."""

from __future__ import annotations

import time

import pytest

import slung_mav as sm
from slung_mav import MissionItem, mavlink

# ----------------------------------------------------------------------------- commands

UNSUPPORTED_COMMANDS = [
    mavlink.MAV_CMD_DO_GRIPPER,  # a real command this vehicle has no hardware for
    mavlink.MAV_CMD_DO_SET_SERVO,
    40123,  # no such command at all
]


@pytest.mark.parametrize("command", UNSUPPORTED_COMMANDS)
def test_unknown_command_long_unsupported(vehicle, command):
    ack = vehicle.command_long(command, [1, 2, 3])
    assert ack.result == mavlink.MAV_RESULT_UNSUPPORTED, f"COMMAND_ACK.result {ack.result}"
    assert ack.get_srcComponent() == 1


def test_unknown_command_int_unsupported(vehicle):
    ack = vehicle.command_int(40123, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, [1, 2, 3, 4])
    assert ack.result == mavlink.MAV_RESULT_UNSUPPORTED


# ----------------------------------------------------------------------------- missions

def home(vehicle) -> tuple[int, int]:
    pos = vehicle.wait("GLOBAL_POSITION_INT", 3.0)
    return pos.lat, pos.lon


def sample_mission(vehicle) -> list:
    lat, lon = home(vehicle)
    items = [MissionItem(mavlink.MAV_CMD_NAV_TAKEOFF, x=lat, y=lon, z=3.0, current=1)]
    for k, (n, e) in enumerate(((5.0, 0.0), (5.0, 5.0), (0.0, 5.0))):
        la, lo = sm.offset_degE7(lat, lon, n, e)
        items.append(MissionItem(mavlink.MAV_CMD_NAV_WAYPOINT, param1=1.0 + k, param2=0.8,
                                 x=la, y=lo, z=3.0 + k))
    items.append(MissionItem(mavlink.MAV_CMD_DO_CHANGE_SPEED, frame=mavlink.MAV_FRAME_MISSION,
                             param1=1, param2=2.0, param3=-1))
    items.append(MissionItem(mavlink.MAV_CMD_NAV_LOITER_TIME, param1=2.0, x=lat, y=lon, z=3.0))
    items.append(MissionItem(mavlink.MAV_CMD_NAV_LAND, x=lat, y=lon, z=0.0))
    return items


def assert_same_mission(got: list, want: list) -> None:
    assert len(got) == len(want), f"{len(got)} items stored, {len(want)} expected"
    for i, (g, w) in enumerate(zip(got, want)):
        assert g.same_as(w), f"item {i} differs:\n  got  {g}\n  want {w}"


@pytest.fixture
def stored(vehicle):
    """A known mission in the vehicle; cleared afterwards."""
    items = sample_mission(vehicle)
    assert vehicle.mission_upload(items) == mavlink.MAV_MISSION_ACCEPTED
    vehicle.drain()  # a repeated ACK (the vehicle re-requested the last item) goes here
    yield items
    vehicle.mission_clear()


def test_round_trip_and_clear(vehicle, stored):
    assert_same_mission(vehicle.mission_download(), stored)
    # Replacing it with a shorter one replaces it whole.
    shorter = stored[:2] + stored[-1:]
    assert vehicle.mission_upload(shorter) == mavlink.MAV_MISSION_ACCEPTED
    assert_same_mission(vehicle.mission_download(), shorter)
    assert vehicle.mission_clear() == mavlink.MAV_MISSION_ACCEPTED
    assert vehicle.mission_download() == []


def test_deprecated_mission_request_answered_with_item_int(vehicle, stored):
    vehicle.conn.mav.mission_request_list_send(1, 1, 0)
    cnt = vehicle.wait("MISSION_COUNT", 3.0)
    assert cnt.count == len(stored)
    vehicle.conn.mav.mission_request_send(1, 1, 1, 0)
    item = vehicle.wait(["MISSION_ITEM_INT", "MISSION_ITEM"], 3.0)
    assert item.get_type() == "MISSION_ITEM_INT" and item.seq == 1
    assert MissionItem.from_msg(item).same_as(stored[1])
    vehicle.conn.mav.mission_ack_send(1, 1, mavlink.MAV_MISSION_ACCEPTED, 0)


def test_count_beyond_capacity_refused(vehicle, stored):
    vehicle.conn.mav.mission_count_send(1, 1, 65535, 0)
    ack = vehicle.wait("MISSION_ACK", 3.0)
    assert ack.type == mavlink.MAV_MISSION_NO_SPACE, f"MISSION_ACK.type {ack.type}"
    assert_same_mission(vehicle.mission_download(), stored)


def test_out_of_sequence_item_refused(vehicle, stored):
    # Given an upload of 3 items, When item 2 comes when item 0 was asked for,
    # Then the upload fails (INVALID_SEQUENCE, PX4) and the stored mission is unchanged.
    lat, lon = home(vehicle)
    new = [MissionItem(mavlink.MAV_CMD_NAV_WAYPOINT, x=lat, y=lon, z=9.0) for _ in range(3)]
    vehicle.conn.mav.mission_count_send(1, 1, 3, 0)
    req = vehicle.wait(["MISSION_REQUEST_INT", "MISSION_REQUEST"], 3.0)
    assert req.seq == 0
    new[2].send(vehicle.conn, 2)
    ack = vehicle.recv("MISSION_ACK", 3.0)
    assert ack is None or ack.type != mavlink.MAV_MISSION_ACCEPTED
    if ack is None:
        # The vehicle ignored it and keeps asking for item 0; we give up (client ACK).
        vehicle.conn.mav.mission_ack_send(1, 1, mavlink.MAV_MISSION_OPERATION_CANCELLED, 0)
    assert_same_mission(vehicle.mission_download(), stored)


def test_abandoned_upload_times_out_unchanged(vehicle, stored):
    # Given an upload of 4 items of which the client sends only 2, Then the vehicle re-asks
    # for item 2 (retries), gives up within its transfer timeout, and keeps the old mission.
    lat, lon = home(vehicle)
    new = [MissionItem(mavlink.MAV_CMD_NAV_WAYPOINT, x=lat, y=lon, z=7.0) for _ in range(4)]
    vehicle.conn.mav.mission_count_send(1, 1, 4, 0)
    asked = []
    ack = None
    gave_up = False
    last_rx = time.monotonic()
    deadline = time.monotonic() + 20.0
    while time.monotonic() < deadline:
        m = vehicle.recv(["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"], 0.5)
        if m is None:
            if time.monotonic() - last_rx > 3.0:
                gave_up = True  # no more requests: the vehicle gave up without an ACK
                break
            continue
        last_rx = time.monotonic()
        if m.get_type() == "MISSION_ACK":
            ack, gave_up = m, True
            break
        asked.append(m.seq)
        if m.seq < 2:
            new[m.seq].send(vehicle.conn, m.seq)
    assert gave_up, f"still requesting after 20 s: {asked[-10:]}"
    assert asked[:3] == [0, 1, 2], f"requests {asked}"
    assert asked.count(2) >= 2, f"item 2 never re-requested: {asked}"
    assert ack is None or ack.type != mavlink.MAV_MISSION_ACCEPTED
    assert_same_mission(vehicle.mission_download(), stored)


@pytest.mark.parametrize("mission_type", [3, 7])
def test_unknown_mission_type_unsupported(vehicle, stored, mission_type):
    # Fence (1) and rally (2) plans are stored (test_fence_rally_jump.py); other types are
    # refused in their own type, the mission kept.
    vehicle.conn.mav.mission_count_send(1, 1, 1, mission_type)
    ack = vehicle.wait("MISSION_ACK", 3.0, cond=lambda m: m.mission_type == mission_type)
    assert ack.type == mavlink.MAV_MISSION_UNSUPPORTED
    assert_same_mission(vehicle.mission_download(), stored)


def test_set_current(vehicle, stored):
    vehicle.conn.mav.mission_set_current_send(1, 1, 2)
    cur = vehicle.wait("MISSION_CURRENT", 3.0, cond=lambda m: m.seq == 2,
                       what="MISSION_CURRENT seq 2")
    assert cur.seq == 2
