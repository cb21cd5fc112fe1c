//! # Typed views of the commander and navigator parameters
//!
//! Input: a [`ParamRegistry`] (values always within their ranges). Outputs:
//! [`CommanderParams`] (`MIS_TAKEOFF_ALT`, `COM_`, `FS_`, `LND_` rows) and
//! [`NavigatorParams`] (`NAV_` rows), in SI units, for [`crate::commander::Commander`] and
//! [`crate::navigator::Navigator`]. The registry is the single source of defaults: a fresh
//! registry gives exactly `CommanderParams::default()` and `NavigatorParams::default()`
//! (tested), so the ground station reads and sets the values the stack flies with.

use super::{ParamId as P, ParamRegistry};
use crate::commander::battery_failsafe::{BatteryFailsafeParams, LowBatteryAction};
use crate::commander::hil_loss::HilLossParams;
use crate::commander::{CommanderParams, GcsLossAction, GeofenceAction, GeofenceParams};
use crate::navigator::NavigatorParams;

/// What the vehicle does when its position estimate stays invalid (`COM_POS_FS_ACT`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PositionLossAction {
    /// Land (the commander's estimate-loss landing, flown on the dead-reckoned estimate).
    #[default]
    Land,
    /// Keep the current mode on the dead-reckoned estimate (a warning is sent).
    Hold,
}

impl ParamRegistry {
    /// The commander's parameters.
    pub fn commander_params(&self) -> CommanderParams {
        let g = |id: P| self.get(id);
        let action = g(P::FsGcsAction);
        CommanderParams {
            takeoff_alt_m: g(P::MisTakeoffAlt),
            max_alt_m: g(P::ComAltMax),
            disarm_land_delay_s: g(P::ComDisarmLand),
            disarm_preflight_s: g(P::ComDisarmPrflt),
            gcs_timeout_s: g(P::FsGcsTimeout),
            // The row's range is 0..=3 and integral, so the cast is exact.
            gcs_action: GcsLossAction::from_index(action.clamp(0.0, 3.0) as u8).unwrap_or_default(),
            gcs_action_delay_s: g(P::FsGcsDelay),
            offboard_timeout_s: g(P::ComOfLossT),
            land_alt_max_m: g(P::LndAltMax),
            land_vz_max_m_s: g(P::LndVzMax),
            land_vxy_max_m_s: g(P::LndVxyMax),
            land_trigger_s: g(P::LndTrigTime),
            hil_loss: HilLossParams {
                threshold: g(P::HilLossThr),
                window_s: g(P::HilLossWin),
                land_after_s: g(P::HilLossLandT),
            },
            battery: BatteryFailsafeParams {
                low: g(P::BatLowThr),
                critical: g(P::BatCritThr),
                emergency: g(P::BatEmergenThr),
                // The row's range is 0..=3 and integral, so the cast is exact.
                action: LowBatteryAction::from_index(g(P::ComLowBatAct).clamp(0.0, 3.0) as u8)
                    .unwrap_or_default(),
            },
            geofence: GeofenceParams {
                // The row's range is 0..=5 and integral, so the cast is exact.
                action: GeofenceAction::from_index(g(P::GfAction).clamp(0.0, 5.0) as u8)
                    .unwrap_or_default(),
                max_horizontal_m: g(P::GfMaxHorDist),
                max_vertical_m: g(P::GfMaxVerDist),
                predict: g(P::GfPredict) != 0.0,
            },
        }
    }

    /// The navigator's parameters.
    pub fn navigator_params(&self) -> NavigatorParams {
        let g = |id: P| self.get(id);
        NavigatorParams {
            cruise_speed_m_s: g(P::NavSpeed),
            max_speed_m_s: g(P::NavSpeedMax),
            climb_speed_m_s: g(P::NavClimbSpd),
            descent_speed_m_s: g(P::NavDescSpd),
            land_speed_m_s: g(P::NavLandSpd),
            accel_max_m_s2: g(P::NavAccMax),
            jerk_max_m_s3: g(P::NavJerkMax),
            ramp_min_s: g(P::NavRampMin),
            accept_radius_m: g(P::NavAccRad),
            accept_alt_m: g(P::NavAccAlt),
            rtl_alt_m: g(P::NavRtlAlt),
            mission_climb_first_m: g(P::NavMisClimb),
            yaw_rate_max_rad_s: g(P::NavYawRate),
            land_lead_m: g(P::NavLandLead),
        }
    }

    /// Position-loss failsafe: (delay s, action) from `COM_POS_FS_DELAY`, `COM_POS_FS_ACT`.
    pub fn position_failsafe(&self) -> (f64, PositionLossAction) {
        let action = if self.get(P::ComPosFsAct) >= 1.0 {
            PositionLossAction::Hold
        } else {
            PositionLossAction::Land
        };
        (self.get(P::ComPosFsDelay), action)
    }
}
