"""Identity, health and telemetry streams, as a ground station sees them (pymavlink).

Stream rates are counted against the vehicle's own clock (the messages' `time_boot_ms`,
which is simulation time) rather than the wall clock, so a loaded CI machine cannot make
them flaky; at `--speed 1` the two agree anyway. Expected rates are the documented defaults
(README "Telemetry", `autopilot/src/gcs/streams.rs`).
"""

from __future__ import annotations

import time
from collections import Counter

import pytest
from pymavlink import mavutil

import slung_mav as sm
from conftest import OFFBOARD_PORT, TCP_PORT
from slung_mav import mavlink

# Default stream rates, Hz (README / gcs::streams::StreamRates::default()).
EXPECTED_RATES_HZ = {
    "HEARTBEAT": 1.0,
    "SYS_STATUS": 1.0,
    "EXTENDED_SYS_STATE": 1.0,
    "ATTITUDE": 20.0,
    "ATTITUDE_QUATERNION": 10.0,
    "LOCAL_POSITION_NED": 10.0,
    "GLOBAL_POSITION_INT": 10.0,
    "GPS_RAW_INT": 5.0,
    "VFR_HUD": 4.0,
    "BATTERY_STATUS": 1.0,
    "SYSTEM_TIME": 1.0,
    "MISSION_CURRENT": 1.0,
    "SERVO_OUTPUT_RAW": 5.0,
}
#: Slung-load NAMED_VALUE_FLOAT names always sent (estimates), each at 10 Hz; the measured
#: SW_TH / SW_PH follow once a swing measurement has arrived.
SLUNG_NAMES = ["SW_TH_E", "SW_PH_E", "SW_THD_E", "SW_PHD_E", "TD_N", "TD_E", "TD_D"]
SLUNG_MEASURED = ["SW_TH", "SW_PH"]
SLUNG_VECTS = ["SWING_E", "TD_NED"]
SLUNG_RATE_HZ = 10.0
WINDOW_S = 8.0


def within(count: int, rate_hz: float, span_s: float) -> bool:
    """Count within ±10 % (at least ±2 messages) of rate × span. On the vehicle's clock the
    schedule is exact; the margin is for the window's ends and a rare lost datagram."""
    expected = rate_hz * span_s
    return abs(count - expected) <= max(2.0, 0.1 * expected)


def name_of(msg) -> str:
    n = msg.name if isinstance(msg.name, str) else msg.name.decode(errors="replace")
    return n.rstrip("\x00")


def test_heartbeat_identity(vehicle):
    # Given a fresh stack, When a ground station listens on UDP 14550,
    # Then the vehicle is system 1 / component 1, a PX4 quadrotor, MAVLink 2, disarmed.
    hb = vehicle.wait_heartbeat(5.0)
    assert (hb.get_srcSystem(), hb.get_srcComponent()) == (1, 1)
    assert hb.type == mavlink.MAV_TYPE_QUADROTOR
    assert hb.autopilot == mavlink.MAV_AUTOPILOT_PX4
    assert hb.get_msgbuf()[0] == 0xFD, "not a MAVLink 2 frame"
    assert hb.base_mode & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert not hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED, "armed at start"
    assert hb.system_status == mavlink.MAV_STATE_STANDBY
    # pymavlink's PX4 decoding (byte 2 main mode, byte 3 sub mode) knows the mode.
    assert vehicle.mode != "UNKNOWN", f"custom_mode {hb.custom_mode:#x} is no PX4 mode"
    assert vehicle.conn.mode_mapping() is mavutil.px4_map


def test_autopilot_version_capabilities(vehicle):
    # When AUTOPILOT_VERSION is requested (MAV_CMD_REQUEST_MESSAGE),
    # Then it advertises what MAVSDK/QGC need.
    caps = vehicle.fetch_capabilities(5.0)
    for bit in ("MAVLINK2", "MISSION_INT", "COMMAND_INT", "PARAM_ENCODE_BYTEWISE",
                "SET_POSITION_TARGET_LOCAL_NED", "MISSION_FENCE", "MISSION_RALLY"):
        value = getattr(mavlink, f"MAV_PROTOCOL_CAPABILITY_{bit}")
        assert caps & value, f"AUTOPILOT_VERSION.capabilities {caps:#x} lacks {bit}"


def test_health_and_home(vehicle):
    # SYS_STATUS: IMU present, enabled, healthy; the pre-arm check bit present.
    st = vehicle.wait("SYS_STATUS", 3.0)
    imu = mavlink.MAV_SYS_STATUS_SENSOR_3D_GYRO | mavlink.MAV_SYS_STATUS_SENSOR_3D_ACCEL
    for field in ("onboard_control_sensors_present", "onboard_control_sensors_enabled",
                  "onboard_control_sensors_health"):
        assert getattr(st, field) & imu == imu, f"SYS_STATUS.{field} lacks gyro/accel"
    assert st.onboard_control_sensors_present & mavlink.MAV_SYS_STATUS_PREARM_CHECK
    # EXTENDED_SYS_STATE: on the ground at start.
    ext = vehicle.wait("EXTENDED_SYS_STATE", 3.0)
    assert ext.landed_state == mavlink.MAV_LANDED_STATE_ON_GROUND
    # HOME_POSITION on request, at the vehicle's position.
    ack = vehicle.request_message(mavlink.MAVLINK_MSG_ID_HOME_POSITION)
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED
    home = vehicle.wait("HOME_POSITION", 3.0)
    pos = vehicle.wait("GLOBAL_POSITION_INT", 3.0)
    assert abs(home.latitude - pos.lat) < 100 and abs(home.longitude - pos.lon) < 100, \
        "home is not where the vehicle stands (> ~1 m)"


def test_streams_at_documented_rates(vehicle):
    # When listening for WINDOW_S, Then every stream arrives at its default rate (±10 %)
    # measured on the vehicle's clock (ATTITUDE.time_boot_ms spans the window).
    counts: Counter = Counter()
    slung: Counter = Counter()
    first_boot = last_boot = None
    t_end = time.monotonic() + WINDOW_S
    while time.monotonic() < t_end:
        m = vehicle.recv(None, 0.5)
        if m is None:
            continue
        t = m.get_type()
        if t == "ATTITUDE":
            if first_boot is None:
                first_boot = m.time_boot_ms
                counts.clear()
                slung.clear()
                continue  # count from the first ATTITUDE on
            last_boot = m.time_boot_ms
        if first_boot is None:
            continue
        counts[t] += 1
        if t == "NAMED_VALUE_FLOAT":
            slung[name_of(m)] += 1
        elif t == "DEBUG_VECT":
            slung["vect:" + name_of(m)] += 1
    assert first_boot is not None and last_boot is not None, "no ATTITUDE stream"
    span = (last_boot - first_boot) / 1000.0
    assert span > WINDOW_S * 0.5, f"vehicle clock advanced only {span:.2f} s in {WINDOW_S} s"
    bad = {t: (counts[t], round(r * span, 1)) for t, r in EXPECTED_RATES_HZ.items()
           if not within(counts[t], r, span)}
    bad.update({n: (slung[n], round(SLUNG_RATE_HZ * span, 1)) for n in SLUNG_NAMES
                if not within(slung[n], SLUNG_RATE_HZ, span)})
    bad.update({n: (slung[n], round(SLUNG_RATE_HZ * span, 1)) for n in SLUNG_MEASURED
                if slung[n] and not within(slung[n], SLUNG_RATE_HZ, span)})
    bad.update({v: (slung["vect:" + v], round(SLUNG_RATE_HZ * span, 1)) for v in SLUNG_VECTS
                if not within(slung["vect:" + v], SLUNG_RATE_HZ, span)})
    assert not bad, f"(got, expected) over {span:.2f} s of vehicle time: {bad}"


def test_set_message_interval(vehicle):
    # When ATTITUDE is set to 5 Hz, Then it arrives at 5 Hz; When reset (interval 0),
    # Then it is back at its default 20 Hz.
    def rate(seconds=4.0):
        first = last = None
        n = 0
        t_end = time.monotonic() + seconds
        while time.monotonic() < t_end:
            m = vehicle.recv("ATTITUDE", 0.5)
            if m is None:
                continue
            if first is None:
                first = m.time_boot_ms
                continue
            last, n = m.time_boot_ms, n + 1
        assert first is not None and last is not None and last > first, "no ATTITUDE"
        return n / ((last - first) / 1000.0)

    ack = vehicle.command_long(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL,
                               [mavlink.MAVLINK_MSG_ID_ATTITUDE, 200000])
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED
    try:
        vehicle.recv(None, 0.5)
        assert rate() == pytest.approx(5.0, rel=0.2)
    finally:
        ack = vehicle.command_long(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL,
                                   [mavlink.MAVLINK_MSG_ID_ATTITUDE, 0])
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED
    vehicle.recv(None, 0.5)
    assert rate() == pytest.approx(20.0, rel=0.2)


def test_every_peer_answered(vehicle):
    # Given a second ground station on UDP 14540 (MAVSDK's port) and one on TCP 5760,
    # When each asks for a parameter, Then each gets its own answer.
    for url in (f"udpin:127.0.0.1:{OFFBOARD_PORT}", f"tcp:127.0.0.1:{TCP_PORT}"):
        other = sm.Vehicle.connect(url, timeout=10.0)
        try:
            p = other.param_read("CTRL_OUTER")
            assert p.name == "CTRL_OUTER", url
        finally:
            other.close()
    p = vehicle.param_read("CTRL_OUTER")
    assert p.name == "CTRL_OUTER"
