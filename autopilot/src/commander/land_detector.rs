//! # Land detector
//!
//! Inputs: the state estimate (paper frame, z up) and the home position, each step with the
//! sim-clock time. Output: `landed` (for EXTENDED_SYS_STATE, auto-disarm and the navigator).
//! Rule: landed once height above home < `LND_ALT_MAX`, |v_z| < `LND_VZ_MAX` and
//! |v_xy| < `LND_VXY_MAX` have held for `LND_TRIG_TIME`; airborne as soon as any of them
//! fails (the flat ground the simulator models lies at home height). With a slung load the
//! payload touches down first and the cable goes slack; the vehicle then settles on its
//! own legs, which is what these thresholds detect.
//!
//! On an estimated state (the EKF: GNSS + baro height wanders by tens of centimetres over a
//! flight) the height above home alone cannot tell the ground, so — as PX4's multicopter
//! land detector does — ground contact also counts: the commanded collective thrust below
//! [`GROUND_CONTACT_THRUST_FRACTION`] of the hover thrust (a vehicle in the air at low speed
//! needs about hover thrust; one pressed onto the ground by a landing reference below it,
//! or with its motors off, does not). The shell passes that fraction only while an
//! estimator flies the vehicle; on the exact state the rule is the height one above.

use super::params::CommanderParams;

/// Commanded collective thrust / hover thrust under which the vehicle is taken to rest on
/// the ground (PX4's "low thrust" ground-contact condition), with the speed conditions.
pub const GROUND_CONTACT_THRUST_FRACTION: f64 = 0.3;

/// Hysteretic land detector.
#[derive(Debug, Clone, Copy)]
pub struct LandDetector {
    landed: bool,
    candidate_since_s: Option<f64>,
}

impl Default for LandDetector {
    fn default() -> Self {
        // At boot the vehicle stands on the ground.
        Self {
            landed: true,
            candidate_since_s: None,
        }
    }
}

impl LandDetector {
    /// Update with the height above home (m), velocity (m/s) and, on an estimated state,
    /// the commanded thrust as a fraction of hover (`None`: the height rule only); returns
    /// `landed`.
    pub fn update(
        &mut self,
        now_s: f64,
        height_m: f64,
        velocity_m_s: [f64; 3],
        thrust_fraction: Option<f64>,
        p: &CommanderParams,
    ) -> bool {
        let vxy = velocity_m_s[0].hypot(velocity_m_s[1]);
        let contact = thrust_fraction.is_some_and(|f| f < GROUND_CONTACT_THRUST_FRACTION);
        let ok = height_m.is_finite()
            && vxy.is_finite()
            && velocity_m_s[2].is_finite()
            && (height_m < p.land_alt_max_m || contact)
            && velocity_m_s[2].abs() < p.land_vz_max_m_s
            && vxy < p.land_vxy_max_m_s;
        if !ok {
            self.landed = false;
            self.candidate_since_s = None;
        } else if !self.landed {
            let since = *self.candidate_since_s.get_or_insert(now_s);
            if now_s - since >= p.land_trigger_s {
                self.landed = true;
            }
        }
        self.landed
    }

    /// Current verdict.
    pub fn landed(&self) -> bool {
        self.landed
    }
}
