//! # Flight modes and their PX4 `custom_mode` encoding
//!
//! Inputs: HEARTBEAT / DO_SET_MODE / SET_MODE fields (`base_mode`, `custom_mode`, or the
//! DO_SET_MODE params 1–3) and DO_SET_STANDARD_MODE's `MAV_STANDARD_MODE`. Outputs: a
//! [`FlightMode`] and the `(base_mode, custom_mode)` pair the HEARTBEAT carries.
//!
//! PX4 layout (`px4_custom_mode.h`): `custom_mode` is a little-endian u32 whose byte 2 is
//! the main mode and byte 3 the sub mode: `custom_mode = main << 16 | sub << 24`. MAVSDK
//! (for every non-ArduPilot autopilot), QGroundControl's PX4 plugin and pymavlink's
//! `mode_mapping()` (when the heartbeat says `MAV_AUTOPILOT_PX4`) read and write modes this
//! way; see DESIGN.md "Identity".
//!
//! Our modes map to PX4's as: Hold → AUTO.LOITER, Takeoff → AUTO.TAKEOFF, Mission →
//! AUTO.MISSION, Return → AUTO.RTL, Land → AUTO.LAND, Offboard → OFFBOARD. The manual
//! modes (MANUAL, ALTCTL, POSCTL, ACRO, STABILIZED) decode to [`Px4Mode`] values that we
//! recognise by name but do not fly: there is no RC input in this stack.

/// `MAV_MODE_FLAG` bits of HEARTBEAT.base_mode (minimal.xml).
pub mod base_mode {
    /// `custom_mode` carries the autopilot-specific mode.
    pub const CUSTOM_MODE_ENABLED: u8 = 1;
    /// Test mode.
    pub const TEST_ENABLED: u8 = 2;
    /// Autonomous mode.
    pub const AUTO_ENABLED: u8 = 4;
    /// Guided (position/waypoint) mode.
    pub const GUIDED_ENABLED: u8 = 8;
    /// Attitude stabilisation active.
    pub const STABILIZE_ENABLED: u8 = 16;
    /// Hardware-in-the-loop simulation.
    pub const HIL_ENABLED: u8 = 32;
    /// Remote-control input enabled.
    pub const MANUAL_INPUT_ENABLED: u8 = 64;
    /// Motors armed.
    pub const SAFETY_ARMED: u8 = 128;
}

/// PX4 main modes (`PX4_CUSTOM_MAIN_MODE_*`, byte 2 of `custom_mode`).
pub mod px4_main {
    /// MANUAL.
    pub const MANUAL: u8 = 1;
    /// ALTCTL (altitude).
    pub const ALTCTL: u8 = 2;
    /// POSCTL (position).
    pub const POSCTL: u8 = 3;
    /// AUTO (sub mode in byte 3).
    pub const AUTO: u8 = 4;
    /// ACRO.
    pub const ACRO: u8 = 5;
    /// OFFBOARD.
    pub const OFFBOARD: u8 = 6;
    /// STABILIZED.
    pub const STABILIZED: u8 = 7;
}

/// PX4 AUTO sub modes (`PX4_CUSTOM_SUB_MODE_AUTO_*`, byte 3 of `custom_mode`).
pub mod px4_auto {
    /// READY.
    pub const READY: u8 = 1;
    /// TAKEOFF.
    pub const TAKEOFF: u8 = 2;
    /// LOITER (Hold).
    pub const LOITER: u8 = 3;
    /// MISSION.
    pub const MISSION: u8 = 4;
    /// RTL.
    pub const RTL: u8 = 5;
    /// LAND.
    pub const LAND: u8 = 6;
}

/// `MAV_STANDARD_MODE` values (common.xml) used by DO_SET_STANDARD_MODE / AVAILABLE_MODES.
pub mod standard_mode {
    /// Not a standard mode.
    pub const NON_STANDARD: u8 = 0;
    /// Position hold.
    pub const POSITION_HOLD: u8 = 1;
    /// Safe recovery (return).
    pub const SAFE_RECOVERY: u8 = 5;
    /// Mission.
    pub const MISSION: u8 = 6;
    /// Land.
    pub const LAND: u8 = 7;
    /// Take off.
    pub const TAKEOFF: u8 = 8;
}

/// The modes this autopilot flies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum FlightMode {
    /// Hold position (with the payload hanging still) — PX4 AUTO.LOITER. The mode while
    /// disarmed, too ("standby").
    #[default]
    Hold,
    /// Climb vertically to the takeoff altitude, then Hold — AUTO.TAKEOFF.
    Takeoff,
    /// Fly the stored mission — AUTO.MISSION.
    Mission,
    /// Climb to the return altitude, fly home, land — AUTO.RTL.
    Return,
    /// Descend gently where we are until landed — AUTO.LAND.
    Land,
    /// Track external SET_POSITION_TARGET_LOCAL_NED setpoints — OFFBOARD.
    Offboard,
}

/// A decoded PX4 mode: main and sub mode bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Px4Mode {
    /// Main mode ([`px4_main`]).
    pub main: u8,
    /// Sub mode ([`px4_auto`] for AUTO, else 0).
    pub sub: u8,
}

impl Px4Mode {
    /// From a `custom_mode` u32 (byte 2 main, byte 3 sub).
    pub fn from_custom_mode(custom_mode: u32) -> Self {
        Self {
            main: ((custom_mode >> 16) & 0xff) as u8,
            sub: ((custom_mode >> 24) & 0xff) as u8,
        }
    }

    /// To a `custom_mode` u32.
    pub fn custom_mode(self) -> u32 {
        (u32::from(self.main) << 16) | (u32::from(self.sub) << 24)
    }

    /// From DO_SET_MODE's param2 (main) and param3 (sub) floats; `None` for non-integers,
    /// NaN or out-of-range values.
    pub fn from_params(param2: f32, param3: f32) -> Option<Self> {
        let byte = |p: f32| -> Option<u8> {
            if (0.0..=255.0).contains(&p) && p.fract() == 0.0 {
                Some(p as u8)
            } else {
                None
            }
        };
        // A missing sub mode (NaN) is read as 0, as PX4 does for non-AUTO modes.
        let sub = if param3.is_nan() {
            Some(0)
        } else {
            byte(param3)
        }?;
        Some(Self {
            main: byte(param2)?,
            sub,
        })
    }

    /// pymavlink / PX4 name of this mode (`mavutil.px4_map` keys, `interpret_px4_mode`).
    pub fn name(self) -> &'static str {
        match (self.main, self.sub) {
            (px4_main::MANUAL, _) => "MANUAL",
            (px4_main::ALTCTL, _) => "ALTCTL",
            (px4_main::POSCTL, _) => "POSCTL",
            (px4_main::ACRO, _) => "ACRO",
            (px4_main::OFFBOARD, _) => "OFFBOARD",
            (px4_main::STABILIZED, _) => "STABILIZED",
            (px4_main::AUTO, px4_auto::READY) => "READY",
            (px4_main::AUTO, px4_auto::TAKEOFF) => "TAKEOFF",
            (px4_main::AUTO, px4_auto::LOITER) => "LOITER",
            (px4_main::AUTO, px4_auto::MISSION) => "MISSION",
            (px4_main::AUTO, px4_auto::RTL) => "RTL",
            (px4_main::AUTO, px4_auto::LAND) => "LAND",
            _ => "UNKNOWN",
        }
    }
}

impl FlightMode {
    /// Every mode we fly, in AVAILABLE_MODES order.
    pub const ALL: [FlightMode; 6] = [
        FlightMode::Hold,
        FlightMode::Takeoff,
        FlightMode::Mission,
        FlightMode::Return,
        FlightMode::Land,
        FlightMode::Offboard,
    ];

    /// The PX4 main/sub mode this mode is reported as.
    pub fn px4(self) -> Px4Mode {
        let auto = |sub| Px4Mode {
            main: px4_main::AUTO,
            sub,
        };
        match self {
            FlightMode::Hold => auto(px4_auto::LOITER),
            FlightMode::Takeoff => auto(px4_auto::TAKEOFF),
            FlightMode::Mission => auto(px4_auto::MISSION),
            FlightMode::Return => auto(px4_auto::RTL),
            FlightMode::Land => auto(px4_auto::LAND),
            FlightMode::Offboard => Px4Mode {
                main: px4_main::OFFBOARD,
                sub: 0,
            },
        }
    }

    /// HEARTBEAT.custom_mode.
    pub fn custom_mode(self) -> u32 {
        self.px4().custom_mode()
    }

    /// HEARTBEAT.base_mode, as PX4's commander builds it: custom mode enabled, armed flag,
    /// and stabilise + guided + auto for the autonomous modes (all of ours).
    pub fn base_mode(self, armed: bool) -> u8 {
        let mut b = base_mode::CUSTOM_MODE_ENABLED
            | base_mode::STABILIZE_ENABLED
            | base_mode::GUIDED_ENABLED
            | base_mode::AUTO_ENABLED;
        if armed {
            b |= base_mode::SAFETY_ARMED;
        }
        b
    }

    /// The mode a PX4 main/sub pair selects, if we fly it.
    pub fn from_px4(mode: Px4Mode) -> Option<Self> {
        match (mode.main, mode.sub) {
            (px4_main::AUTO, px4_auto::LOITER) => Some(FlightMode::Hold),
            (px4_main::AUTO, px4_auto::TAKEOFF) => Some(FlightMode::Takeoff),
            (px4_main::AUTO, px4_auto::MISSION) => Some(FlightMode::Mission),
            (px4_main::AUTO, px4_auto::RTL) => Some(FlightMode::Return),
            (px4_main::AUTO, px4_auto::LAND) => Some(FlightMode::Land),
            (px4_main::OFFBOARD, _) => Some(FlightMode::Offboard),
            _ => None,
        }
    }

    /// Decode a HEARTBEAT (or SET_MODE) pair; `None` unless CUSTOM_MODE_ENABLED is set and
    /// the PX4 mode is one we fly.
    pub fn decode(base: u8, custom_mode: u32) -> Option<Self> {
        if base & base_mode::CUSTOM_MODE_ENABLED == 0 {
            return None;
        }
        Self::from_px4(Px4Mode::from_custom_mode(custom_mode))
    }

    /// pymavlink's name for the mode (`mavutil.px4_map`, what `master.flightmode` shows).
    pub fn pymavlink_name(self) -> &'static str {
        self.px4().name()
    }

    /// The mode for a pymavlink name (`master.set_mode("LOITER")`), case-insensitive.
    pub fn from_pymavlink_name(name: &str) -> Option<Self> {
        Self::ALL
            .into_iter()
            .find(|m| m.pymavlink_name().eq_ignore_ascii_case(name))
    }

    /// The `(base_mode, main, sub)` triple pymavlink's `set_mode_px4` sends in DO_SET_MODE
    /// params 1–3 (`mavutil.px4_map`).
    pub fn pymavlink_set_mode_params(self) -> (u8, u8, u8) {
        let p = self.px4();
        (self.base_mode(false), p.main, p.sub)
    }

    /// MAVSDK's `Telemetry::FlightMode` name for the mode.
    pub fn mavsdk_name(self) -> &'static str {
        match self {
            FlightMode::Hold => "Hold",
            FlightMode::Takeoff => "Takeoff",
            FlightMode::Mission => "Mission",
            FlightMode::Return => "ReturnToLaunch",
            FlightMode::Land => "Land",
            FlightMode::Offboard => "Offboard",
        }
    }

    /// `MAV_STANDARD_MODE` of the mode (AVAILABLE_MODES), NON_STANDARD for Offboard.
    pub fn standard_mode(self) -> u8 {
        match self {
            FlightMode::Hold => standard_mode::POSITION_HOLD,
            FlightMode::Takeoff => standard_mode::TAKEOFF,
            FlightMode::Mission => standard_mode::MISSION,
            FlightMode::Return => standard_mode::SAFE_RECOVERY,
            FlightMode::Land => standard_mode::LAND,
            FlightMode::Offboard => standard_mode::NON_STANDARD,
        }
    }

    /// The mode DO_SET_STANDARD_MODE selects.
    pub fn from_standard_mode(mode: u8) -> Option<Self> {
        match mode {
            standard_mode::POSITION_HOLD => Some(FlightMode::Hold),
            standard_mode::TAKEOFF => Some(FlightMode::Takeoff),
            standard_mode::MISSION => Some(FlightMode::Mission),
            standard_mode::SAFE_RECOVERY => Some(FlightMode::Return),
            standard_mode::LAND => Some(FlightMode::Land),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn custom_mode_bytes_match_px4() {
        // AUTO.MISSION: main 4 in byte 2, sub 4 in byte 3.
        assert_eq!(FlightMode::Mission.custom_mode(), 0x0404_0000);
        assert_eq!(FlightMode::Offboard.custom_mode(), 0x0006_0000);
        for m in FlightMode::ALL {
            assert_eq!(
                FlightMode::decode(m.base_mode(true), m.custom_mode()),
                Some(m)
            );
        }
    }
}
