#!/usr/bin/env python3
"""Print the golden MAVLink 2 frames of the slung-sitl HIL link (issues 4 and 9).

An independent implementation (pymavlink) encodes every message the HIL link uses, with
fixed field values, fixed sequence numbers and fixed system/component ids. The Rust codec
tests of the wire crate (`hil_wire/tests/golden.rs`) paste this output and check that our
codec produces and accepts exactly these bytes (and decodes them to the typed values).

Usage (pymavlink 2.4.50, as pinned in tools/requirements.txt):
    python3 -m venv .venv && .venv/bin/pip install pymavlink==2.4.50
    .venv/bin/python tools/golden/make_golden_frames.py

Wire protocol (specified in `hil_wire/src/lib.rs`): sim = system 1 / component 51,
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

The sensing-profile messages (issue 9), seq 20, 21, 22 in this order, frame 300 too:
  mocap ODOMETRY, measured 4 ms before the frame (time_usec 1_196_000): position as above,
    level, heading north; velocity and rates unknown (NaN); pose covariance diagonal
    2^-18 m^2 (x, y, z), 2^-16 rad^2 (roll, pitch, yaw), rest 0; velocity covariance
    unknown (NaN first); estimator_type MAV_ESTIMATOR_TYPE_MOCAP (6)
  HIL_GPS, fix measured 100 ms before the frame (time_usec 1_100_000): 3-D fix,
    lat 47.3977420, lon 8.5455940 deg, alt 488.25 m MSL, eph 0.5 m, epv 0.8 m (in cm),
    velocity (1.25, -0.5, 0.25) m/s paper -> NED cm/s (125, 50, -25), vel = 135 cm/s,
    cog = atan2(50, 125) = 21.80 deg -> 2180 cdeg, 10 satellites, id 0,
    yaw paper psi = -30 deg -> NED heading 30 deg -> 3000 cdeg
  full HIL_SENSOR (time_usec 1_200_000): the IMU above, magnetic field paper body
    (0.25, -0.0625, -0.5) gauss -> FRD (0.25, 0.0625, 0.5), abs_pressure 950 hPa
    (95 000 Pa), pressure_alt 540.5 m, temperature 11.75 degC, diff_pressure 0;
    fields_updated 0x3F | 0x1C0 | bits 9, 11, 12 = 0x1BFF
PX4's simulator interface and the payload telemetry (issue 14): see px4_frames() and
telemetry_frames().
Commands: a payload kick COMMAND_LONG (MAV_CMD_USER_1 31010, param1 0.25, param2 -0.5) and a
COMMAND_INT (31010, frame 6, param1 0.1, x 123, y -456, z 7.5) from 1/1 to 1/51, and the
simulator's COMMAND_ACK (31010, MAV_RESULT_FAILED 4) from 1/51 to 1/1.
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


def sensing_frames():
    """The mocap ODOMETRY, HIL_GPS and full HIL_SENSOR of frame 300 (seq 20, 21, 22)."""
    t = 1_200_000
    pose_cov = [0.0] * 21
    for i, v in zip([0, 6, 11, 15, 18, 20], [2.0**-18] * 3 + [2.0**-16] * 3):
        pose_cov[i] = v
    mocap = mavlink2.MAVLink_odometry_message(
        time_usec=t - 4000,
        frame_id=mavlink2.MAV_FRAME_LOCAL_NED,
        child_frame_id=mavlink2.MAV_FRAME_LOCAL_NED,
        x=1.5, y=2.25, z=-3.0,
        q=[1.0, 0.0, 0.0, 0.0],
        vx=NAN, vy=NAN, vz=NAN,
        rollspeed=NAN, pitchspeed=NAN, yawspeed=NAN,
        pose_covariance=pose_cov,
        velocity_covariance=[NAN] + [0.0] * 20,
        reset_counter=0, estimator_type=mavlink2.MAV_ESTIMATOR_TYPE_MOCAP, quality=0,
    )
    gps = mavlink2.MAVLink_hil_gps_message(
        time_usec=t - 100_000,
        fix_type=mavlink2.GPS_FIX_TYPE_3D_FIX,
        lat=473977420, lon=85455940, alt=488250,
        eph=50, epv=80,
        vel=135, vn=125, ve=50, vd=-25,
        cog=2180,
        satellites_visible=10,
        id=0, yaw=3000)
    sensor = mavlink2.MAVLink_hil_sensor_message(
        time_usec=t,
        xacc=0.5, yacc=0.25, zacc=-9.75,
        xgyro=0.125, ygyro=0.0625, zgyro=-0.03125,
        xmag=0.25, ymag=0.0625, zmag=0.5,
        abs_pressure=950.0, diff_pressure=0.0, pressure_alt=540.5, temperature=11.75,
        fields_updated=0b111111 | 0b111000000 | (1 << 9) | (1 << 11) | (1 << 12), id=0)
    return [
        ("ODOMETRY_MOCAP", frame(SIM_SYS, SIM_COMP, 20, mocap)),
        ("HIL_GPS", frame(SIM_SYS, SIM_COMP, 21, gps)),
        ("HIL_SENSOR_FULL", frame(SIM_SYS, SIM_COMP, 22, sensor)),
    ]


def command_frames():
    """A forwarded payload kick (COMMAND_LONG, seq 9), a COMMAND_INT (seq 10), and the
    simulator's COMMAND_ACK (seq 3)."""
    kick = mavlink2.MAVLink_command_long_message(
        target_system=SIM_SYS, target_component=SIM_COMP,
        command=31010, confirmation=0,
        param1=0.25, param2=-0.5, param3=0.0, param4=0.0, param5=0.0, param6=0.0, param7=0.0)
    cmd_int = mavlink2.MAVLink_command_int_message(
        target_system=SIM_SYS, target_component=SIM_COMP,
        frame=6, command=31010, current=0, autocontinue=0,
        param1=0.1, param2=0.0, param3=0.0, param4=0.0, x=123, y=-456, z=7.5)
    ack = mavlink2.MAVLink_command_ack_message(
        command=31010, result=mavlink2.MAV_RESULT_FAILED,
        progress=0, result_param2=0, target_system=AP_SYS, target_component=AP_COMP)
    return [
        ("COMMAND_LONG_KICK", frame(AP_SYS, AP_COMP, 9, kick)),
        ("COMMAND_INT", frame(AP_SYS, AP_COMP, 10, cmd_int)),
        ("COMMAND_ACK", frame(SIM_SYS, SIM_COMP, 3, ack)),
    ]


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


def px4_frames():
    """PX4's simulator interface (issue 14): the ground truth the simulator sends PX4
    (HIL_STATE_QUATERNION from 1/51, seq 30) and what PX4's simulator_mavlink sends, from
    MAV_SYS_ID 2 (instance 1) / component 1: its HEARTBEAT (MAVLink 2, seq 5: type 0,
    autopilot 12, base_mode armed), HIL_ACTUATOR_CONTROLS in MAVLink 1 (seq 6: PX4's channel
    may speak version 1; mode custom | armed, lockstep flag) and its SET_MESSAGE_INTERVAL
    request for HIL_STATE_QUATERNION (MAVLink 2, seq 7, param1 115, param2 5000 us, target 0/0).

    Ground truth of frame 300: level, heading north (q = 1, 0, 0, 0); body rates paper
    (0.25, 0.5, -0.75) rad/s -> FRD (0.25, -0.5, 0.75); lat/lon/alt of the golden HIL_GPS;
    velocity paper (1.25, -0.5, 0.25) m/s -> NED cm/s (125, 50, -25); acceleration paper
    (0.5, -0.25, 1.0) m/s^2 -> NED mm/s^2 (500, 250, -1000) (PX4 reads xacc/1000 as m/s^2);
    airspeed 1.5 m/s -> 150 cm/s (indicated = true)."""
    from pymavlink.dialects.v10 import common as mavlink1
    truth = mavlink2.MAVLink_hil_state_quaternion_message(
        time_usec=1_200_000,
        attitude_quaternion=[1.0, 0.0, 0.0, 0.0],
        rollspeed=0.25, pitchspeed=-0.5, yawspeed=0.75,
        lat=473977420, lon=85455940, alt=488250,
        vx=125, vy=50, vz=-25,
        ind_airspeed=150, true_airspeed=150,
        xacc=500, yacc=250, zacc=-1000)
    hb = mavlink2.MAVLink_heartbeat_message(
        type=0, autopilot=mavlink2.MAV_AUTOPILOT_PX4,
        base_mode=mavlink2.MAV_MODE_FLAG_SAFETY_ARMED, custom_mode=0,
        system_status=0, mavlink_version=3)
    act = mavlink1.MAVLink_hil_actuator_controls_message(
        time_usec=1_200_000,
        controls=[0.5, 0.625, 0.375, 0.75] + [0.0] * 12,
        mode=mavlink1.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mavlink1.MAV_MODE_FLAG_SAFETY_ARMED,
        flags=1)
    mav1 = mavlink1.MAVLink(None, srcSystem=2, srcComponent=1)
    mav1.seq = 6
    interval = mavlink2.MAVLink_command_long_message(
        target_system=0, target_component=0,
        command=mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL, confirmation=0,
        param1=115.0, param2=5000.0, param3=0.0, param4=0.0, param5=0.0, param6=0.0,
        param7=0.0)
    return [
        ("HIL_STATE_QUATERNION", frame(SIM_SYS, SIM_COMP, 30, truth)),
        ("PX4_HEARTBEAT", frame(2, 1, 5, hb)),
        ("PX4_HIL_ACTUATOR_CONTROLS_V1", bytes(act.pack(mav1))),
        ("PX4_SET_MESSAGE_INTERVAL", frame(2, 1, 7, interval)),
    ]


def telemetry_frames():
    """The payload telemetry stream (issue 14) from system 51 / component 51: HEARTBEAT
    (seq 0: generic, autopilot invalid, active), DEBUG_VECT "SWING" (seq 1, frame 300:
    x = 0.0625, y = -0.1875, z = 0) and NAMED_VALUE_FLOAT "TENSION" (seq 2, 1200 ms, 8.375 N)."""
    hb = mavlink2.MAVLink_heartbeat_message(
        type=mavlink2.MAV_TYPE_GENERIC, autopilot=mavlink2.MAV_AUTOPILOT_INVALID,
        base_mode=0, custom_mode=0, system_status=mavlink2.MAV_STATE_ACTIVE,
        mavlink_version=3)
    swing = mavlink2.MAVLink_debug_vect_message(
        name=b"SWING", time_usec=1_200_000, x=0.0625, y=-0.1875, z=0.0)
    tension = mavlink2.MAVLink_named_value_float_message(
        time_boot_ms=1200, name=b"TENSION", value=8.375)
    return [
        ("TELEMETRY_HEARTBEAT", frame(51, 51, 0, hb)),
        ("TELEMETRY_SWING", frame(51, 51, 1, swing)),
        ("TELEMETRY_TENSION", frame(51, 51, 2, tension)),
    ]


def battery_frames():
    """BATTERY_STATUS from the simulator (1/51): seq 255, a 4S pack at 15.832 V (cell 0, the
    rest UINT16_MAX), 14.25 A, 1234 mAh and 64 800 J (648 hJ) drawn, 73 % left, temperature
    unknown, id 0, function ALL, type LIPO, no extensions (it goes before the frame-0
    HIL_SENSOR, seq 0); seq 7, a 70 V pack (65 534 mV in cell 0 + 4 466 mV in cell 1) with
    everything else unknown (-1)."""
    def status(voltages, current, consumed, energy, remaining):
        return mavlink2.MAVLink_battery_status_message(
            id=0, battery_function=mavlink2.MAV_BATTERY_FUNCTION_ALL,
            type=mavlink2.MAV_BATTERY_TYPE_LIPO, temperature=32767,
            voltages=voltages + [65535] * (10 - len(voltages)), current_battery=current,
            current_consumed=consumed, energy_consumed=energy, battery_remaining=remaining)
    return [
        ("BATTERY_STATUS_4S", frame(SIM_SYS, SIM_COMP, 255, status([15832], 1425, 1234, 648, 73))),
        ("BATTERY_STATUS_70V", frame(SIM_SYS, SIM_COMP, 7, status([65534, 4466], -1, -1, -1, -1))),
    ]


def main():
    for name, data in (sim_frames() + sim_frame0() + sensing_frames() + autopilot_frames()
                       + command_frames() + px4_frames() + telemetry_frames()
                       + battery_frames()):
        print(f"{name} ({len(data)} bytes):")
        print(data.hex())


if __name__ == "__main__":
    main()
