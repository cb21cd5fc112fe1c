"""sim_bridge's PX4 and ArduPilot interfaces read by independent clients (issue 14).

pymavlink plays PX4's ``simulator_mavlink`` (a TCP client: HEARTBEAT, SET_MESSAGE_INTERVAL for
HIL_STATE_QUATERNION, HIL_ACTUATOR_CONTROLS with the lockstep flag) and decodes every frame
``sim_bridge --protocol px4`` sends: HIL_SENSOR (groups, reset bit, hPa), HIL_GPS,
HIL_STATE_QUATERNION (PX4's units) and the COMMAND_ACK with its target extension fields.
Python's ``struct`` and ``json`` play ArduPilot's JSON backend (as ArduPilot's own
``libraries/SITL/examples/JSON`` scripts do) against ``--protocol ardupilot``, and pymavlink
decodes the payload telemetry. Each test starts its own ``sim_bridge`` on free ports (no
stack fixture); nothing waits on a tight wall-clock bound (the simulator is in lockstep).
"""

from __future__ import annotations

import json
import socket
import struct
import subprocess
import time

import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink2

from conftest import require_bin

HUNG_S = 60.0


def free_port(kind: int) -> int:
    s = socket.socket(socket.AF_INET, kind)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


@pytest.fixture
def sim_bridge():
    """Start sim_bridge with the given arguments; stopped (SIGINT, then kill) at teardown."""
    procs = []

    def start(*args: str) -> subprocess.Popen:
        exe = require_bin("sim_bridge")
        p = subprocess.Popen([str(exe), *args, "--cpu", "none"], stdout=subprocess.DEVNULL,
                             stderr=subprocess.PIPE, text=True)
        procs.append(p)
        return p

    yield start
    for p in procs:
        if p.poll() is None:
            p.send_signal(2)
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()


def connect_tcp(port: int):
    end = time.time() + HUNG_S
    while True:
        try:
            return mavutil.mavlink_connection(f"tcp:127.0.0.1:{port}", source_system=1,
                                              source_component=1, autoreconnect=False)
        except OSError:
            if time.time() > end:
                raise
            time.sleep(0.05)


def test_pymavlink_decodes_the_px4_frames_in_px4s_units(sim_bridge):
    port = free_port(socket.SOCK_STREAM)
    sim_bridge("--protocol", "px4", "--bind", f"127.0.0.1:{port}", "--altitude", "10")
    px4 = connect_tcp(port)
    # PX4's simulator_mavlink: HEARTBEAT first, then the ground-truth request.
    px4.mav.heartbeat_send(0, mavlink2.MAV_AUTOPILOT_PX4, 0, 0, 0)
    px4.mav.command_long_send(0, 0, mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL, 0, 115, 5000,
                              0, 0, 0, 0, 0)
    hover = 1.7 * 9.81 / 40.0
    seen: dict[str, list] = {}
    frame0 = None
    end = time.time() + HUNG_S
    while time.time() < end:
        m = px4.recv_match(blocking=True, timeout=HUNG_S)
        assert m is not None, "sim_bridge stopped sending"
        seen.setdefault(m.get_type(), []).append(m)
        if m.get_type() == "HIL_SENSOR":
            if frame0 is None:
                frame0 = m
            px4.mav.hil_actuator_controls_send(
                m.time_usec, [hover] * 4 + [0.0] * 12,
                mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mavlink2.MAV_MODE_FLAG_SAFETY_ARMED,
                mavlink2.HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP)
            if m.time_usec >= 400_000:
                break
    # Frame 0: time 0, reset bit, IMU + mag + baro groups complete, sensor id 0.
    assert frame0.time_usec == 0
    assert frame0.fields_updated & (1 << 31)
    full = 0b111111111 | (1 << 9) | (1 << 11) | (1 << 12)
    assert frame0.fields_updated & full == full
    assert frame0.id == 0
    # hPa at 498 m MSL (home 488 m + 10 m), temperature in °C, gauss of PX4's home field
    assert 940.0 < frame0.abs_pressure < 970.0
    assert abs(frame0.pressure_alt - 498.0) < 5.0
    assert -10.0 < frame0.temperature < 30.0
    field = (frame0.xmag ** 2 + frame0.ymag ** 2 + frame0.zmag ** 2) ** 0.5
    assert abs(field - 0.4822) < 0.1 and frame0.zmag > 0.3  # inclination 63° down
    # Frames every 4 ms, monotonic.
    times = [s.time_usec for s in seen["HIL_SENSOR"]]
    assert all(b - a == 4000 for a, b in zip(times, times[1:]))
    # COMMAND_ACK from the simulator to PX4 (extension fields: target 1/1).
    ack = seen["COMMAND_ACK"][0]
    assert (ack.command, ack.result) == (mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL,
                                         mavlink2.MAV_RESULT_ACCEPTED)
    assert (ack.target_system, ack.target_component) == (1, 1)
    # HIL_STATE_QUATERNION every 5 ms at most: with 4 ms frames, every other frame.
    gts = seen["HIL_STATE_QUATERNION"]
    assert 40 <= len(gts) <= 60
    gt = gts[-1]
    assert abs(gt.alt - 498_000) < 50  # mm: hovering at 10 m
    assert abs(gt.attitude_quaternion[0] - 1.0) < 1e-5
    assert abs(gt.vz) <= 5  # cm/s
    # HIL_GPS: 3-D fix, accuracies in cm, velocity in cm/s, yaw extension 0 (no heading).
    gps = seen["HIL_GPS"][-1]
    assert gps.fix_type == 3 and gps.eph == 50 and gps.epv == 80
    assert abs(gps.alt - 498_000) < 5_000
    assert gps.satellites_visible == 10


def test_python_json_and_struct_speak_the_ardupilot_interface(sim_bridge):
    port = free_port(socket.SOCK_DGRAM)
    gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    gcs.bind(("127.0.0.1", 0))
    gcs.settimeout(HUNG_S)
    sim_bridge("--protocol", "ardupilot", "--bind", f"127.0.0.1:{port}", "--altitude", "10",
               "--payload-telemetry", f"127.0.0.1:{gcs.getsockname()[1]}")
    ap = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    # Short reads: before sim_bridge has bound its port a packet is lost, and ArduPilot
    # resends the same frame count (answered again, never stepped twice).
    ap.settimeout(0.5)
    states = []
    for frame in range(240):
        # ArduPilot's servo_packet_16: magic, frame_rate, frame_count, pwm[16]
        pkt = struct.pack("<HHI16H", 18458, 1200, frame, *([1417] * 4 + [1000] * 12))
        end = time.time() + HUNG_S
        while True:
            try:
                ap.sendto(pkt, ("127.0.0.1", port))
                data, _ = ap.recvfrom(4096)
                break
            except (ConnectionRefusedError, socket.timeout):
                if time.time() > end:
                    raise
                time.sleep(0.05)
        text = data.decode("ascii")
        assert text.startswith("\n{") and text.endswith("}\n")
        states.append(json.loads(text))
    first, last = states[0], states[-1]
    assert set(first) == {"timestamp", "imu", "position", "velocity", "quaternion", "attitude"}
    assert first["timestamp"] == 0 and first["position"] == [0, 0, -10]
    assert abs(last["timestamp"] - 239 / 1200) < 1e-12
    assert abs(last["imu"]["accel_body"][2] + 9.81) < 0.01  # hovering: −g on FRD z
    # The payload telemetry, decoded by pymavlink: system 51, component 51.
    mav = mavlink2.MAVLink(None)
    names = set()
    for _ in range(5):
        data, _ = gcs.recvfrom(4096)
        for m in mav.parse_buffer(data) or []:
            assert (m.get_srcSystem(), m.get_srcComponent()) == (51, 51)
            if m.get_type() in ("DEBUG_VECT", "NAMED_VALUE_FLOAT"):
                names.add(m.name)
    assert {"SWING", "SWING_RATE", "PL_REL_NED", "TENSION", "TAUT"} <= names
