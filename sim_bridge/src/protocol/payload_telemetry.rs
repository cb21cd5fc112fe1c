//! # Payload telemetry for PX4 and ArduPilot flights (`--payload-telemetry ADDR`)
//!
//! Neither PX4 nor ArduPilot knows the cable, so their telemetry has no payload. When asked,
//! `sim_bridge` streams the plant's payload truth on UDP to `ADDR` (a ground station's
//! port, *not* the one the autopilot sends to: a `udpin` link such as MAVProxy's answers only
//! its last sender) as MAVLink 2 from system 51 / component 51 (`hil_wire::telemetry`: a
//! system id that is not the vehicle's, a non-autopilot HEARTBEAT). Add it as a second link
//! in QGroundControl (Application Settings → Comm Links, UDP, listening port) and plot the
//! values in the MAVLink Inspector beside the autopilot's; MAVProxy: a second `--master`,
//! then `graph DEBUG_VECT.x`.
//!
//! At `rate_hz` of **simulated** time (default 50 Hz), from the plant's truth:
//!
//! | message | name | value |
//! |---|---|---|
//! | `DEBUG_VECT` | `SWING` | x = θ_l, y = φ_l (rad, paper eq. 2 convention), z = 0 |
//! | `DEBUG_VECT` | `SWING_RATE` | x = θ̇_l, y = φ̇_l (rad/s), z = 0 |
//! | `DEBUG_VECT` | `PL_REL_NED` | payload − vehicle position, NED, m |
//! | `NAMED_VALUE_FLOAT` | `TENSION` | cable tension, N (0 when slack) |
//! | `NAMED_VALUE_FLOAT` | `TAUT` | 1 taut, 0 slack |
//!
//! and a `HEARTBEAT` every simulated second. `time_usec` / `time_boot_ms` are simulation
//! time (restarting at 0 with the autopilot). Pure: [`PayloadTelemetry::sample`] returns the
//! datagram to send, the shell sends it.

use hil_wire::frames::ned_from_paper;
use hil_wire::TelemetryEncoder;

use crate::truth::Truth;

/// Default telemetry rate, Hz of simulated time.
pub const DEFAULT_RATE_HZ: f64 = 50.0;
const HEARTBEAT_PERIOD_US: u64 = 1_000_000;

/// The telemetry schedule and encoder.
#[derive(Debug)]
pub struct PayloadTelemetry {
    encoder: TelemetryEncoder,
    period_us: u64,
    next_due_us: u64,
    next_heartbeat_us: u64,
}

impl PayloadTelemetry {
    /// Telemetry at `rate_hz` (clamped to 0.1..=1000 Hz) from `system`/`component`.
    pub fn new(rate_hz: f64, system: u8, component: u8) -> Self {
        let rate = if rate_hz.is_finite() {
            rate_hz.clamp(0.1, 1000.0)
        } else {
            DEFAULT_RATE_HZ
        };
        Self {
            encoder: TelemetryEncoder::new(system, component),
            period_us: (1e6 / rate).round() as u64,
            next_due_us: 0,
            next_heartbeat_us: 0,
        }
    }

    /// Start over at simulation time 0 (the autopilot restarted).
    pub fn restart(&mut self) {
        self.next_due_us = 0;
        self.next_heartbeat_us = 0;
    }

    /// The datagram due at `truth.time_s`, if any (call at every exchange / frame).
    pub fn sample(&mut self, truth: &Truth) -> Option<&[u8]> {
        let t_us = (truth.time_s * 1e6).round().max(0.0) as u64;
        if t_us < self.next_due_us {
            return None;
        }
        self.next_due_us = t_us + self.period_us;
        let e = &mut self.encoder;
        e.clear();
        if t_us >= self.next_heartbeat_us {
            e.heartbeat();
            self.next_heartbeat_us = t_us + HEARTBEAT_PERIOD_US;
        }
        let p = &truth.payload;
        let v = &truth.vehicle;
        let rel = [0, 1, 2].map(|k| p.position_m[k] - v.position_m[k]);
        // The names are constants of at most 10 ASCII characters: these cannot fail.
        let _ = e.debug_vect("SWING", t_us, [p.swing_rad[0], p.swing_rad[1], 0.0]);
        let _ = e.debug_vect(
            "SWING_RATE",
            t_us,
            [p.swing_rate_rad_s[0], p.swing_rate_rad_s[1], 0.0],
        );
        let _ = e.debug_vect("PL_REL_NED", t_us, ned_from_paper(rel));
        let _ = e.named_value_float("TENSION", t_us, truth.cable.tension_n);
        let _ = e.named_value_float("TAUT", t_us, f64::from(u8::from(truth.cable.taut)));
        Some(e.datagram())
    }
}
