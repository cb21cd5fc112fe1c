//! # Simulator → autopilot codec: [`SensorFrame`] ↔ one datagram (pure: bytes in, bytes out)
//!
//! [`SensorEncoder`] (simulator side) writes one exchange's datagram — ODOMETRY?, HIL_GPS?,
//! DEBUG_VECT "SWING"?, BATTERY_STATUS?, HIL_SENSOR — and the simulator's COMMAND_ACKs, into a buffer it owns
//! and reuses, with its own MAVLink sequence counter (system 1 / component 51).
//! [`SensorDecoder`] (autopilot side) assembles frames: parts received since the last
//! HIL_SENSOR are kept (one of each kind); HIL_SENSOR closes the frame and picks them up by
//! time (SWING with the same `time_usec`, ODOMETRY and HIL_GPS measured in
//! [frame − [`MAX_MEASUREMENT_AGE_US`], frame]; BATTERY_STATUS, which has no time, only
//! from the same datagram); COMMAND_ACKs from 1/51 are kept until
//! taken. Units and rounding: [`crate::sensor_messages`]. Nothing here panics on any input.
//!
//! [`MAX_MEASUREMENT_AGE_US`]: crate::constants::MAX_MEASUREMENT_AGE_US

use crate::autopilot_messages::{command_ack_from_wire, command_ack_to_wire, CommandAck};
use crate::constants::{COMMAND_ACK_ID, PENDING_ACKS, SIM_COMPONENT_ID, SIM_SYSTEM_ID};
use crate::error::HilDecodeError;
use crate::ground_truth::{ground_truth_to_wire, GroundTruth};
use crate::raw::{split_frame, write_message, write_raw_v2, Sender};
use crate::sensor_frame::{Battery, Gps, Odometry, SensorFrame, Swing};
use crate::sensor_messages::{
    battery_from_wire, battery_to_wire, gps_from_wire, gps_to_wire, hil_sensor_from_wire,
    hil_sensor_to_wire, measurement_attaches, odometry_from_wire, odometry_to_wire,
    swing_from_wire, swing_to_wire, BATTERY_STATUS_EXT, HIL_GPS_EXT, HIL_SENSOR_EXT, ODOMETRY_EXT,
};
use mavlink::dialects::common::{
    BATTERY_STATUS_DATA, COMMAND_ACK_DATA, DEBUG_VECT_DATA, HIL_GPS_DATA, HIL_SENSOR_DATA,
    ODOMETRY_DATA,
};
use mavlink::MessageData;

/// Encodes the simulator's messages; owns the MAVLink sequence counter and a reused output
/// buffer.
#[derive(Debug)]
pub struct SensorEncoder {
    sender: Sender,
    buf: Vec<u8>,
}

impl Default for SensorEncoder {
    fn default() -> Self {
        Self::new(0)
    }
}

impl SensorEncoder {
    /// An encoder whose first message carries sequence number `first_seq`.
    pub fn new(first_seq: u8) -> Self {
        Self {
            sender: Sender {
                system: SIM_SYSTEM_ID,
                component: SIM_COMPONENT_ID,
                next_seq: first_seq,
            },
            buf: Vec::with_capacity(512),
        }
    }

    /// Encode one exchange's datagram (ODOMETRY?, HIL_GPS?, DEBUG_VECT?, BATTERY_STATUS?,
    /// HIL_SENSOR) and
    /// return it. Non-finite float values are sent as they are (the autopilot rejects the
    /// datagram; the sensors never produce them); a GPS fix that integers cannot carry
    /// (non-finite, latitude beyond ±90°) is left out. [`SensorFrame::quantised`] is what the
    /// other end decodes.
    pub fn encode(&mut self, frame: &SensorFrame) -> &[u8] {
        self.buf.clear();
        if let Some(o) = &frame.odometry {
            let (data, ext) = odometry_to_wire(o);
            write_message(&mut self.buf, self.sender.next(), &data, &ext);
        }
        if let Some((data, ext)) = frame.gps.as_ref().and_then(gps_to_wire) {
            write_message(&mut self.buf, self.sender.next(), &data, &ext);
        }
        if let Some(s) = &frame.swing {
            let data = swing_to_wire(frame.time_usec, s);
            write_message(&mut self.buf, self.sender.next(), &data, &[]);
        }
        if let Some(data) = frame.battery.as_ref().and_then(battery_to_wire) {
            write_message(&mut self.buf, self.sender.next(), &data, &[]);
        }
        let data = hil_sensor_to_wire(frame);
        write_message(&mut self.buf, self.sender.next(), &data, &[0]);
        &self.buf
    }

    /// Encode a HIL_STATE_QUATERNION (ground truth, PX4's simulator interface) as its own
    /// datagram and return it ([`crate::ground_truth`] has the units).
    pub fn encode_ground_truth(&mut self, truth: &GroundTruth) -> &[u8] {
        self.buf.clear();
        let data = ground_truth_to_wire(truth);
        write_message(&mut self.buf, self.sender.next(), &data, &[]);
        &self.buf
    }

    /// Encode a COMMAND_ACK from 1/51 as its own datagram and return it.
    pub fn encode_command_ack(&mut self, ack: &CommandAck) -> &[u8] {
        self.buf.clear();
        let payload = command_ack_to_wire(ack);
        write_raw_v2(
            &mut self.buf,
            self.sender.next(),
            COMMAND_ACK_ID,
            COMMAND_ACK_DATA::EXTRA_CRC,
            &payload,
        );
        &self.buf
    }
}

/// Assembles [`SensorFrame`]s from the simulator's datagrams (autopilot side). Keeps at most
/// one pending part of each kind and [`PENDING_ACKS`] acknowledgements (no allocation).
#[derive(Debug, Clone, Default)]
pub struct SensorDecoder {
    pending_odometry: Option<Odometry>,
    pending_gps: Option<Gps>,
    pending_swing: Option<(u64, Swing)>,
    acks: [Option<CommandAck>; PENDING_ACKS],
    last_seq: Option<u8>,
}

impl SensorDecoder {
    /// A decoder with nothing pending.
    pub fn new() -> Self {
        Self::default()
    }

    /// The MAVLink sequence number of the HIL_SENSOR that closed the last frame.
    pub fn last_seq(&self) -> Option<u8> {
        self.last_seq
    }

    /// The oldest COMMAND_ACK from the simulator not taken yet (see [`PENDING_ACKS`]).
    pub fn take_command_ack(&mut self) -> Option<CommandAck> {
        let first = self.acks[0].take();
        self.acks.rotate_left(1);
        first
    }

    fn keep_ack(&mut self, ack: CommandAck) {
        if let Some(slot) = self.acks.iter_mut().find(|a| a.is_none()) {
            *slot = Some(ack);
        }
    }

    /// Decode one datagram. `Ok(Some(frame))` when it completes a frame (HIL_SENSOR), in
    /// which case anything after the HIL_SENSOR in the same datagram is ignored;
    /// `Ok(None)` when it only carried parts of the next frame (or COMMAND_ACKs); `Err` at
    /// the first malformed message (the parts decoded before it stay pending).
    pub fn decode(&mut self, datagram: &[u8]) -> Result<Option<SensorFrame>, HilDecodeError> {
        if datagram.is_empty() {
            return Err(HilDecodeError::Empty);
        }
        let mut rest = datagram;
        // BATTERY_STATUS carries no time: it attaches only to a HIL_SENSOR of its datagram.
        let mut battery: Option<Battery> = None;
        while !rest.is_empty() {
            let (frame, tail) = split_frame(rest)?;
            rest = tail;
            match frame.msg_id {
                ODOMETRY_DATA::ID => {
                    let (m, ext) = frame.parse::<ODOMETRY_DATA, ODOMETRY_EXT>()?;
                    self.pending_odometry = Some(odometry_from_wire(&m, ext)?);
                }
                HIL_GPS_DATA::ID => {
                    let (m, ext) = frame.parse::<HIL_GPS_DATA, HIL_GPS_EXT>()?;
                    self.pending_gps = Some(gps_from_wire(&m, ext)?);
                }
                DEBUG_VECT_DATA::ID => {
                    let (m, _) = frame.parse::<DEBUG_VECT_DATA, 0>()?;
                    self.pending_swing = Some(swing_from_wire(&m)?);
                }
                BATTERY_STATUS_DATA::ID => {
                    let (m, _) = frame.parse::<BATTERY_STATUS_DATA, BATTERY_STATUS_EXT>()?;
                    battery = Some(battery_from_wire(&m)?);
                }
                COMMAND_ACK_ID => {
                    let ack = command_ack_from_wire(&frame)?;
                    self.keep_ack(ack);
                }
                HIL_SENSOR_DATA::ID => {
                    let (m, ext) = frame.parse::<HIL_SENSOR_DATA, HIL_SENSOR_EXT>()?;
                    let groups = hil_sensor_from_wire(&m, ext)?;
                    self.last_seq = Some(frame.header.seq);
                    let t = groups.time_usec;
                    let odometry = self
                        .pending_odometry
                        .take()
                        .filter(|o| measurement_attaches(t, o.time_usec));
                    let gps = self
                        .pending_gps
                        .take()
                        .filter(|g| measurement_attaches(t, g.time_usec));
                    let swing = self
                        .pending_swing
                        .take()
                        .and_then(|(ts, s)| (ts == t).then_some(s));
                    return Ok(Some(SensorFrame {
                        time_usec: t,
                        reset: groups.reset,
                        imu: groups.imu,
                        mag: groups.mag,
                        baro: groups.baro,
                        gps,
                        odometry,
                        swing,
                        battery,
                    }));
                }
                id => return Err(HilDecodeError::UnexpectedMessage(id)),
            }
        }
        Ok(None)
    }
}
