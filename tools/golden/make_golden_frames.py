#!/usr/bin/env python3
"""Print the golden MAVLink 2 frames of the slung-sitl HIL link (issue 4).

An independent implementation (pymavlink) encodes every message the HIL links use, with
fixed field values, fixed sequence numbers and fixed system/component ids. The Rust codec
tests (`autopilot/tests/hil_codec.rs`, `sim_bridge/tests/hil_codec.rs`) paste this output and
check that rust-mavlink + our typed codecs produce and accept exactly these bytes.

Usage:
    python3 -m venv /tmp/golden-venv && /tmp/golden-venv/bin/pip install pymavlink
    /tmp/golden-venv/bin/python tools/golden/make_golden_frames.py

Wire protocol (see `sim_bridge/src/link/mod.rs`): sim = system 1 / component 51,
autopilot = system 1 / component 1; MAVLink 2, unsigned. All values below are exactly
representable in float32 so both sides agree bit for bit.

The typed sensor frame behind the sim → autopilot golden datagram, in the paper's frames
(x fwd/N, y left/W, z up; body x fwd, y left, z up), converted to NED/FRD as the
frames modules do (N = x, E = -y, D = -z; body F = x, R = -y, D = -z):
  frame 300, time_usec = 300 * 4000 = 1_200_000
  IMU specific force (0.5, -0.25, 9.75) m/s^2  -> FRD (0.5, 0.25, -9.75)
  gyro (0.125, -0.0625, 0.03125) rad/s         -> FRD (0.125, 0.0625, -0.03125)
  position (1.5, -2.25, 3.0) m                 -> NED (1.5, 2.25, -3.0)
  velocity (0.5, 0.75, -0.125) m/s             -> NED (0.5, -0.75, 0.125)
  attitude level, heading north                -> q = (1, 0, 0, 0)
  body rates (0.25, 0.5, -0.75) rad/s          -> FRD (0.25, -0.5, 0.75)
  swing theta_l = 0.0625, phi_l = -0.1875 rad  (paper eq. 2 convention, not converted)
"""

from pymavlink.dialects.v20 import common as mavlink2

SIM_SYS, SIM_COMP = 1, 51
AP_SYS, AP_COMP = 1, 1
NAN = float("nan")


def frame(sys_id, comp_id, seq, msg):
    mav = mavlink2.MAVLink(None, srcSystem=sys_id, srcComponent=comp_id)
    mav.seq = seq
    return bytes(msg.pack(mav))


def sim_frames():
    """The sim -> autopilot messages of frame 300 (seq 10, 11, 12 in this order)."""
    t = 1_200_000
    odom = mavlink2.MAVLink_odometry_message(
        time_usec=t,
        frame_id=mavlink2.MAV_FRAME_LOCAL_NED,
        child_frame_id=mavlink2.MAV_FRAME_LOCAL_NED,
        x=1.5, y=2.25, z=-3.0,
        q=[1.0, 0.0, 0.0, 0.0],
        vx=0.5, vy=-0.75, vz=0.125,
        rollspeed=0.25, pitchspeed=-0.5, yawspeed=0.75,
        pose_covariance=[NAN] + [0.0] * 20,
        velocity_covariance=[NAN] + [0.0] * 20,
        reset_counter=0, estimator_type=0, quality=0,
    )
    swing = mavlink2.MAVLink_debug_vect_message(
        name=b"SWING", time_usec=t, x=0.0625, y=-0.1875, z=0.0)
    sensor = mavlink2.MAVLink_hil_sensor_message(
        time_usec=t,
        xacc=0.5, yacc=0.25, zacc=-9.75,
        xgyro=0.125, ygyro=0.0625, zgyro=-0.03125,
        xmag=0.0, ymag=0.0, zmag=0.0,
        abs_pressure=0.0, diff_pressure=0.0, pressure_alt=0.0, temperature=0.0,
        fields_updated=0b111111, id=0)
    return [
        ("ODOMETRY", frame(SIM_SYS, SIM_COMP, 10, odom)),
        ("DEBUG_VECT_SWING", frame(SIM_SYS, SIM_COMP, 11, swing)),
        ("HIL_SENSOR", frame(SIM_SYS, SIM_COMP, 12, sensor)),
    ]


def sim_frame0():
    """Frame 0 after a (re)start: HIL_SENSOR only, IMU bits + HIL_SENSOR_UPDATED_RESET."""
    sensor = mavlink2.MAVLink_hil_sensor_message(
        time_usec=0,
        xacc=0.0, yacc=0.0, zacc=-9.8125,
        xgyro=0.0, ygyro=0.0, zgyro=0.0,
        xmag=0.0, ymag=0.0, zmag=0.0,
        abs_pressure=0.0, diff_pressure=0.0, pressure_alt=0.0, temperature=0.0,
        fields_updated=0b111111 | (1 << 31), id=0)
    return [("HIL_SENSOR_FRAME0_RESET", frame(SIM_SYS, SIM_COMP, 0, sensor))]


def autopilot_frames():
    """The autopilot -> sim messages: the answer to frame 300 and a heartbeat."""
    controls = [0.5, 0.625, 0.375, 0.75] + [0.0] * 12
    act = mavlink2.MAVLink_hil_actuator_controls_message(
        time_usec=1_200_000,
        controls=controls,
        mode=mavlink2.MAV_MODE_FLAG_SAFETY_ARMED | mavlink2.MAV_MODE_FLAG_HIL_ENABLED,
        flags=mavlink2.HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP)
    hb = mavlink2.MAVLink_heartbeat_message(
        type=mavlink2.MAV_TYPE_QUADROTOR,
        autopilot=mavlink2.MAV_AUTOPILOT_PX4,
        base_mode=mavlink2.MAV_MODE_FLAG_HIL_ENABLED | mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
        custom_mode=0,
        system_status=mavlink2.MAV_STATE_STANDBY,
        mavlink_version=3)
    return [
        ("HIL_ACTUATOR_CONTROLS", frame(AP_SYS, AP_COMP, 7, act)),
        ("HEARTBEAT", frame(AP_SYS, AP_COMP, 8, hb)),
    ]


def main():
    for name, data in sim_frames() + sim_frame0() + autopilot_frames():
        print(f"{name} ({len(data)} bytes):")
        print(data.hex())


if __name__ == "__main__":
    main()
