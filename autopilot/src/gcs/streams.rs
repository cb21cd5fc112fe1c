//! # Telemetry stream scheduler (rates on the simulation clock)
//!
//! Inputs: the time (µs of simulation time, from the HIL messages' `time_usec`), the
//! default rates ([`StreamRates`]), and MAV_CMD_SET_MESSAGE_INTERVAL requests
//! (param1 message id, param2 interval µs: 0 = back to the default, −1 = disable, > 0 = that
//! interval) and MAV_CMD_REQUEST_MESSAGE (send once).
//! Outputs: which message ids are due now ([`Streams::due`]), and MESSAGE_INTERVAL answers.
//!
//! Timing: a stream enabled at time t0 is sent at t0, t0 + T, t0 + 2T, … (due times advance
//! by exactly T in integer µs, so "10 Hz" is exactly 10 messages per simulated second
//! whatever the poll rate, as long as polls are at least as frequent as the stream). At
//! most one message per stream per poll. A jump forward of more than one period restarts
//! the schedule at the current time instead of bursting; time going backwards (a new
//! simulation run) restarts it too. Intervals apply to every link (PX4 keeps them per link;
//! one table is simpler and what a single-vehicle SITL needs).

use serde::{Deserialize, Serialize};

use super::messages::msg_id;

/// Default stream rates, Hz (0 = not streamed; can still be requested). PX4's "normal"
/// UDP link is the model, trimmed to what this vehicle produces.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct StreamRates {
    /// HEARTBEAT, Hz. Default 1.
    pub heartbeat: f64,
    /// SYS_STATUS, Hz. Default 1.
    pub sys_status: f64,
    /// EXTENDED_SYS_STATE, Hz. Default 1.
    pub extended_sys_state: f64,
    /// HOME_POSITION, Hz (only once home is set). Default 0.5.
    pub home_position: f64,
    /// ATTITUDE, Hz. Default 20.
    pub attitude: f64,
    /// ATTITUDE_QUATERNION, Hz. Default 10.
    pub attitude_quaternion: f64,
    /// LOCAL_POSITION_NED, Hz. Default 10.
    pub local_position_ned: f64,
    /// GLOBAL_POSITION_INT, Hz. Default 10.
    pub global_position_int: f64,
    /// GPS_RAW_INT, Hz. Default 5.
    pub gps_raw_int: f64,
    /// VFR_HUD, Hz. Default 4.
    pub vfr_hud: f64,
    /// BATTERY_STATUS, Hz. Default 1.
    pub battery_status: f64,
    /// SYSTEM_TIME, Hz. Default 1.
    pub system_time: f64,
    /// MISSION_CURRENT, Hz. Default 1.
    pub mission_current: f64,
    /// SERVO_OUTPUT_RAW (rotor commands), Hz. Default 5.
    pub servo_output_raw: f64,
    /// NAMED_VALUE_FLOAT slung-load set (every name each period), Hz. Default 10.
    pub named_value_float: f64,
    /// DEBUG_VECT slung-load vectors, Hz. Default 10.
    pub debug_vect: f64,
    /// POSITION_TARGET_LOCAL_NED (the navigator's setpoint, while flying), Hz. Default 10.
    pub position_target_local_ned: f64,
    /// ATTITUDE_TARGET (the attitude setpoint, while flying), Hz. Default 10.
    pub attitude_target: f64,
    /// ESTIMATOR_STATUS, Hz (only while the EKF flies the vehicle). Default 1.
    pub estimator_status: f64,
}

impl Default for StreamRates {
    fn default() -> Self {
        Self {
            heartbeat: 1.0,
            sys_status: 1.0,
            extended_sys_state: 1.0,
            home_position: 0.5,
            attitude: 20.0,
            attitude_quaternion: 10.0,
            local_position_ned: 10.0,
            global_position_int: 10.0,
            gps_raw_int: 5.0,
            vfr_hud: 4.0,
            battery_status: 1.0,
            system_time: 1.0,
            mission_current: 1.0,
            servo_output_raw: 5.0,
            named_value_float: 10.0,
            debug_vect: 10.0,
            position_target_local_ned: 10.0,
            attitude_target: 10.0,
            estimator_status: 1.0,
        }
    }
}

impl StreamRates {
    /// (message id, Hz) for every stream, AUTOPILOT_VERSION included (request only).
    pub fn table(&self) -> [(u32, f64); 20] {
        [
            (msg_id::HEARTBEAT, self.heartbeat),
            (msg_id::SYS_STATUS, self.sys_status),
            (msg_id::EXTENDED_SYS_STATE, self.extended_sys_state),
            (msg_id::HOME_POSITION, self.home_position),
            (msg_id::ATTITUDE, self.attitude),
            (msg_id::ATTITUDE_QUATERNION, self.attitude_quaternion),
            (msg_id::LOCAL_POSITION_NED, self.local_position_ned),
            (msg_id::GLOBAL_POSITION_INT, self.global_position_int),
            (msg_id::GPS_RAW_INT, self.gps_raw_int),
            (msg_id::VFR_HUD, self.vfr_hud),
            (msg_id::BATTERY_STATUS, self.battery_status),
            (msg_id::SYSTEM_TIME, self.system_time),
            (msg_id::MISSION_CURRENT, self.mission_current),
            (msg_id::SERVO_OUTPUT_RAW, self.servo_output_raw),
            (msg_id::NAMED_VALUE_FLOAT, self.named_value_float),
            (msg_id::DEBUG_VECT, self.debug_vect),
            (
                msg_id::POSITION_TARGET_LOCAL_NED,
                self.position_target_local_ned,
            ),
            (msg_id::ATTITUDE_TARGET, self.attitude_target),
            (msg_id::ESTIMATOR_STATUS, self.estimator_status),
            (msg_id::AUTOPILOT_VERSION, 0.0),
        ]
    }
}

/// A refused SET_MESSAGE_INTERVAL.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum IntervalError {
    /// We do not produce that message.
    #[error("message {0} is not available")]
    UnknownMessage(u32),
    /// param2 is NaN, < −1, or a fractional/zero-length interval.
    #[error("invalid interval")]
    InvalidInterval,
}

fn hz_to_us(hz: f64) -> Option<i64> {
    if hz.is_finite() && hz > 0.0 {
        Some(((1e6 / hz).round() as i64).max(1))
    } else {
        None
    }
}

#[derive(Debug, Clone, Copy)]
struct Entry {
    msg_id: u32,
    default_us: Option<i64>,
    interval_us: Option<i64>,
    next_due_us: Option<i64>,
}

/// The scheduler: one entry per stream; no allocation after construction.
#[derive(Debug, Clone)]
pub struct Streams {
    entries: Vec<Entry>,
    once: Vec<u32>,
}

impl Streams {
    /// Streams at the default rates.
    pub fn new(rates: &StreamRates) -> Self {
        let entries = rates
            .table()
            .iter()
            .map(|&(msg_id, hz)| Entry {
                msg_id,
                default_us: hz_to_us(hz),
                interval_us: hz_to_us(hz),
                next_due_us: None,
            })
            .collect();
        Self {
            entries,
            once: Vec::with_capacity(16),
        }
    }

    fn entry_mut(&mut self, msg_id: u32) -> Option<&mut Entry> {
        self.entries.iter_mut().find(|e| e.msg_id == msg_id)
    }

    /// True if we can produce `msg_id`.
    pub fn supports(&self, msg_id: u32) -> bool {
        self.entries.iter().any(|e| e.msg_id == msg_id)
    }

    /// MAV_CMD_SET_MESSAGE_INTERVAL: `interval_us` is param2 (0 default, −1 disable).
    /// Intervals from 1 µs to `i32::MAX` µs (about 36 min, the most MESSAGE_INTERVAL can
    /// report) are accepted; anything else is refused (a 3.4·10³⁸ µs interval once
    /// overflowed the schedule).
    pub fn set_interval(&mut self, msg_id: u32, interval_us: f32) -> Result<(), IntervalError> {
        let e = self
            .entry_mut(msg_id)
            .ok_or(IntervalError::UnknownMessage(msg_id))?;
        let new = if interval_us == 0.0 {
            e.default_us
        } else if interval_us == -1.0 {
            None
        } else if interval_us.is_finite()
            && interval_us >= 1.0
            && f64::from(interval_us).round() <= f64::from(i32::MAX)
        {
            Some(f64::from(interval_us).round() as i64)
        } else {
            return Err(IntervalError::InvalidInterval);
        };
        if new != e.interval_us {
            e.interval_us = new;
            e.next_due_us = None;
        }
        Ok(())
    }

    /// Current interval for MESSAGE_INTERVAL: µs, −1 when disabled.
    pub fn interval_us(&self, msg_id: u32) -> Option<i32> {
        self.entries.iter().find(|e| e.msg_id == msg_id).map(|e| {
            e.interval_us
                .map_or(-1, |v| v.min(i64::from(i32::MAX)) as i32)
        })
    }

    /// MAV_CMD_REQUEST_MESSAGE: send `msg_id` once at the next poll.
    pub fn request_once(&mut self, msg_id: u32) -> Result<(), IntervalError> {
        if !self.supports(msg_id) {
            return Err(IntervalError::UnknownMessage(msg_id));
        }
        if !self.once.contains(&msg_id) {
            self.once.push(msg_id);
        }
        Ok(())
    }

    /// Call `emit(msg_id)` for every stream due at `now_us` (and every one-shot request).
    pub fn due(&mut self, now_us: i64, mut emit: impl FnMut(u32)) {
        for id in self.once.drain(..) {
            emit(id);
        }
        for e in &mut self.entries {
            let Some(t) = e.interval_us else { continue };
            let next = match e.next_due_us {
                // Restart on a new enable, or when time went backwards.
                None => now_us,
                Some(n) if n > now_us.saturating_add(t) => now_us,
                Some(n) => n,
            };
            if now_us >= next {
                emit(e.msg_id);
                let mut n = next.saturating_add(t);
                if n <= now_us {
                    // More than a period behind (time jump): no burst.
                    n = now_us.saturating_add(t);
                }
                e.next_due_us = Some(n);
            } else {
                e.next_due_us = Some(next);
            }
        }
    }
}
