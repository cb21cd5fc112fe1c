//! # The parameter table: every gain, rate and choice of the control core
//!
//! One row per MAVLink parameter: name (≤ 16 chars, upper case, prefix by group), type,
//! default, min, max, unit, description. The row order is the PARAM_REQUEST_LIST index and
//! must only ever be appended to (indices are stable across versions).
//!
//! Defaults: paper Tables 1 (VEH_/PAY_), 3 (ESO_), 2 (CDKF_), 4 (PBC_), 5 (ADRC_), the ERRATA
//! choices (ESO_METHOD current, ADRC_X_INPUT measured pitch, ATT_FF kinematic) and the rotor
//! constants shared with the plant (arm 0.225 m, f_max 10 N, k_Q 0.016 m). The lateral (y)
//! gains default to the x-axis gains (the paper designs only x–z; y is the same construction).
//! The commander (`COM_`, `FS_`, `LND_`, `MIS_`, `GF_`) and navigator (`NAV_`) rows mirror the
//! defaults and ranges documented in `commander/params.rs` and `navigator/params.rs`; their
//! typed views are [`super::flight`].

use super::{ParamDef, ParamKind};

macro_rules! param_table {
    ($( $id:ident => $name:literal, $kind:ident, $default:expr, $min:expr, $max:expr,
        $unit:literal, $desc:literal; )*) => {
        /// Typed handle of a parameter; `id as usize` is its stable index in [`PARAMS`].
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        #[repr(usize)]
        pub enum ParamId {
            $(
                #[doc = $desc]
                $id,
            )*
        }

        impl ParamId {
            /// Every id, in index order.
            pub const ALL: &'static [ParamId] = &[$(ParamId::$id),*];

            /// The stable index (PARAM_VALUE `param_index`).
            pub const fn index(self) -> usize {
                self as usize
            }

            /// The table row.
            pub fn def(self) -> &'static ParamDef {
                &PARAMS[self as usize]
            }
        }

        /// The table, in index order.
        pub static PARAMS: &[ParamDef] = &[$(
            ParamDef {
                name: $name,
                kind: ParamKind::$kind,
                default: $default,
                min: $min,
                max: $max,
                unit: $unit,
                description: $desc,
            },
        )*];
    };
}

param_table! {
    // --- outer-loop choice ---
    CtrlOuter => "CTRL_OUTER", Int, 0.0, 0.0, 2.0, "",
        "Outer-loop controller: 0 ADRC (paper 3.2), 1 PBC (paper 3.1), 2 swing-damping LQR";
    // --- ADRC (Table 5) ---
    AdrcKpX => "ADRC_KP_X", Float, 2.0, 0.01, 100.0, "1/s^2", "ADRC x position gain k_px (Table 5)";
    AdrcKdX => "ADRC_KD_X", Float, 1.0, 0.01, 100.0, "1/s", "ADRC x velocity gain k_dx (Table 5)";
    AdrcKpY => "ADRC_KP_Y", Float, 2.0, 0.01, 100.0, "1/s^2", "ADRC y position gain (as x)";
    AdrcKdY => "ADRC_KD_Y", Float, 1.0, 0.01, 100.0, "1/s", "ADRC y velocity gain (as x)";
    AdrcKpZ => "ADRC_KP_Z", Float, 2.0, 0.01, 100.0, "1/s^2", "ADRC z position gain k_pz (Table 5)";
    AdrcKdZ => "ADRC_KD_Z", Float, 1.0, 0.01, 100.0, "1/s", "ADRC z velocity gain k_dz (Table 5)";
    AdrcXInput => "ADRC_X_INPUT", Int, 0.0, 0.0, 1.0, "",
        "x/y ESO input: 0 measured g*pitch (ERRATA), 1 printed g*theta_d (diverges)";
    AdrcVelSrc => "ADRC_VEL_SRC", Int, 0.0, 0.0, 1.0, "",
        "ADRC PD velocity: 0 measured, 1 ESO estimate";
    // --- ESO (Table 3) ---
    EsoOmega => "ESO_OMEGA", Float, 1000.0, 1.0, 10000.0, "rad/s",
        "ESO bandwidth Omega; beta = 3 Omega, 3 Omega^2, Omega^3 (Table 3)";
    EsoMethod => "ESO_METHOD", Int, 0.0, 0.0, 2.0, "",
        "ESO discretisation: 0 current (default), 1 Tustin, 2 forward Euler (needs >= 954 Hz)";
    // --- PBC (Table 4) ---
    PbcKpX => "PBC_KP_X", Float, 1.0, 0.01, 100.0, "1/s^2", "PBC x position gain k_px (Table 4)";
    PbcKdX => "PBC_KD_X", Float, 0.6, 0.01, 100.0, "1/s", "PBC x velocity gain k_dx (Table 4)";
    PbcKpY => "PBC_KP_Y", Float, 1.0, 0.01, 100.0, "1/s^2", "PBC y position gain (as x)";
    PbcKdY => "PBC_KD_Y", Float, 0.6, 0.01, 100.0, "1/s", "PBC y velocity gain (as x)";
    PbcKpZ => "PBC_KP_Z", Float, 5.0, 0.01, 100.0, "1/s^2", "PBC z position gain k_pz (Table 4)";
    PbcKdZ => "PBC_KD_Z", Float, 1.7, 0.01, 100.0, "1/s", "PBC z velocity gain k_dz (Table 4)";
    PbcLaw => "PBC_LAW", Int, 0.0, 0.0, 1.0, "",
        "PBC law: 0 eqs 34-35 (ERRATA), 1 exact thrust-vector inversion";
    // --- CDKF (Table 2) ---
    CdkfR => "CDKF_R", Float, 0.01, 1e-8, 10.0, "rad^2",
        "CDKF swing-angle measurement variance (Table 2)";
    CdkfQc => "CDKF_QC", Float, 0.25, 1e-8, 1000.0, "rad^2/s^3",
        "CDKF process-noise spectral density q_c (Table 2, ERRATA)";
    CdkfModel => "CDKF_MODEL", Int, 0.0, 0.0, 1.0, "",
        "CDKF model: 0 fixed pivot w0^2 = g/l (paper), 1 free vehicle w0^2 = g M/(l m_Q)";
    CdkfP0Rate => "CDKF_P0_RATE", Float, 1.0, 1e-6, 1e6, "rad^2/s^2",
        "CDKF initial swing-rate variance after a reset";
    // --- angle loop (Tables 4, 5; ERRATA) ---
    AttLamAdrc => "ATT_LAM_ADRC", Float, 10.0, 0.1, 100.0, "1/s",
        "Angle-loop decay lambda_theta with ADRC (Table 5)";
    AttLamPbc => "ATT_LAM_PBC", Float, 12.0, 0.1, 100.0, "1/s",
        "Angle-loop decay lambda_theta with PBC (Table 4)";
    AttFf => "ATT_FF", Int, 0.0, 0.0, 2.0, "",
        "Angle-loop feed-forward: 0 kinematic (ERRATA), 1 none, 2 command filter";
    AttFfWn => "ATT_FF_WN", Float, 20.0, 0.5, 500.0, "rad/s",
        "Command-filter natural frequency (ATT_FF = 2)";
    AttFfZeta => "ATT_FF_ZETA", Float, 1.0, 0.2, 5.0, "",
        "Command-filter damping ratio (ATT_FF = 2)";
    AttTiltMax => "ATT_TILT_MAX", Float, 0.6109, 0.05, 1.4, "rad",
        "Tilt limit (35 deg): outer loops limit sqrt(phi_d^2 + theta_d^2), angle loop each";
    // --- rate loop (Tables 4, 5) ---
    RateLamAdrc => "RATE_LAM_ADRC", Float, 5.0, 0.1, 200.0, "1/s",
        "Rate-loop decay lambda_omega with ADRC (Table 5)";
    RateLamPbc => "RATE_LAM_PBC", Float, 5.0, 0.1, 200.0, "1/s",
        "Rate-loop decay lambda_omega with PBC (Table 4)";
    // --- mixer (rotor constants shared with the plant) ---
    MixArmLen => "MIX_ARM_LEN", Float, 0.225, 0.01, 5.0, "m", "Arm length L (Table 1)";
    MixKq => "MIX_KQ", Float, 0.016, 1e-4, 1.0, "m", "Rotor yaw-moment coefficient k_Q = Q/f";
    MixThrMax => "MIX_THR_MAX", Float, 10.0, 0.1, 1000.0, "N", "Maximum thrust per rotor";
    // --- scheduler ---
    SchedRateHz => "SCHED_RATE_HZ", Int, 250.0, 50.0, 2000.0, "Hz",
        "Nominal control rate (ESO sample time = control period)";
    // --- model constants the controllers use (Table 1) ---
    VehMass => "VEH_MASS", Float, 1.2, 0.01, 100.0, "kg", "Quadcopter mass m_Q (Table 1)";
    VehIxx => "VEH_IXX", Float, 1.367e-2, 1e-5, 100.0, "kg m^2", "Inertia I_xx (Table 1)";
    VehIyy => "VEH_IYY", Float, 1.367e-2, 1e-5, 100.0, "kg m^2", "Inertia I_yy (Table 1)";
    VehIzz => "VEH_IZZ", Float, 2.586e-2, 1e-5, 100.0, "kg m^2", "Inertia I_zz (Table 1)";
    VehGravity => "VEH_GRAVITY", Float, 9.81, 1.0, 30.0, "m/s^2", "Gravitational acceleration g";
    PayMass => "PAY_MASS", Float, 0.5, 0.0, 100.0, "kg", "Payload mass m_l (Table 1)";
    PayCableLen => "PAY_CABLE_LEN", Float, 0.7, 0.01, 50.0, "m", "Cable length l (Table 1)";
    // --- commander (commander/params.rs; PX4 names where PX4 has them) ---
    MisTakeoffAlt => "MIS_TAKEOFF_ALT", Float, 2.5, 0.5, 100.0, "m",
        "Takeoff height above home when NAV_TAKEOFF gives none";
    ComAltMax => "COM_ALT_MAX", Float, 120.0, 1.0, 1000.0, "m",
        "Highest height above home a takeoff or reposition may ask for";
    ComDisarmLand => "COM_DISARM_LAND", Float, 2.0, -1.0, 20.0, "s",
        "Auto-disarm delay after landing (< 0 disables)";
    ComDisarmPrflt => "COM_DISARM_PRFLT", Float, 10.0, 0.0, 60.0, "s",
        "Auto-disarm when armed on the ground without takeoff (0 disables)";
    FsGcsTimeout => "FS_GCS_TIMEOUT", Float, 5.0, 1.0, 60.0, "s",
        "Ground-station silence that counts as link loss (sim clock)";
    FsGcsAction => "FS_GCS_ACTION", Int, 2.0, 0.0, 3.0, "",
        "GCS link loss: 0 none, 1 hold, 2 hold then return, 3 hold then land";
    FsGcsDelay => "FS_GCS_DELAY", Float, 10.0, 0.0, 300.0, "s",
        "Hold this long after GCS link loss before returning / landing";
    ComOfLossT => "COM_OF_LOSS_T", Float, 1.0, 0.1, 10.0, "s",
        "Offboard setpoint silence that triggers the offboard failsafe (hold)";
    LndAltMax => "LND_ALT_MAX", Float, 0.3, 0.05, 5.0, "m",
        "Land detector: height above home under which the vehicle may be landed";
    LndVzMax => "LND_VZ_MAX", Float, 0.25, 0.05, 2.0, "m/s",
        "Land detector: vertical speed under which the vehicle may be landed";
    LndVxyMax => "LND_VXY_MAX", Float, 0.5, 0.05, 5.0, "m/s",
        "Land detector: horizontal speed under which the vehicle may be landed";
    LndTrigTime => "LND_TRIG_TIME", Float, 0.5, 0.0, 10.0, "s",
        "Land detector: how long the landed conditions must hold";
    HilLossThr => "HIL_LOSS_THR", Float, 0.2, 0.01, 1.0, "",
        "Share of HIL sensor frames lost over HIL_LOSS_WIN that holds (1 disables)";
    HilLossWin => "HIL_LOSS_WIN", Float, 2.0, 0.2, 30.0, "s",
        "Window of the HIL frame-loss share (sim clock)";
    HilLossLandT => "HIL_LOSS_LAND_T", Float, 5.0, 0.0, 120.0, "s",
        "Land if the HIL link is still degraded this long after the hold";
    BatLowThr => "BAT_LOW_THR", Float, 0.15, 0.05, 0.5, "",
        "Battery remaining fraction that warns";
    BatCritThr => "BAT_CRIT_THR", Float, 0.07, 0.05, 0.5, "",
        "Battery remaining fraction that returns or lands (COM_LOW_BAT_ACT)";
    BatEmergenThr => "BAT_EMERGEN_THR", Float, 0.05, 0.03, 0.5, "",
        "Battery remaining fraction that lands (COM_LOW_BAT_ACT 3)";
    ComLowBatAct => "COM_LOW_BAT_ACT", Int, 3.0, 0.0, 3.0, "",
        "Low battery: 0 warn, 1 return at critical, 2 land at critical, 3 return at critical and land at emergency";
    // --- navigator (navigator/params.rs; limits chosen for the slung load) ---
    NavSpeed => "NAV_SPEED", Float, 3.0, 0.1, 15.0, "m/s", "Default horizontal cruise speed";
    NavSpeedMax => "NAV_SPEED_MAX", Float, 6.0, 0.5, 15.0, "m/s",
        "Cap for cruise, DO_CHANGE_SPEED and reposition speeds";
    NavClimbSpd => "NAV_CLIMB_SPD", Float, 1.0, 0.1, 5.0, "m/s", "Climb speed";
    NavDescSpd => "NAV_DESC_SPD", Float, 0.8, 0.1, 5.0, "m/s", "Descent speed for transits";
    NavLandSpd => "NAV_LAND_SPD", Float, 0.5, 0.1, 2.0, "m/s", "Final landing sink rate";
    NavAccMax => "NAV_ACC_MAX", Float, 1.0, 0.1, 5.0, "m/s^2",
        "Reference acceleration limit (quasi-static swing ~ a/g)";
    NavJerkMax => "NAV_JERK_MAX", Float, 1.0, 0.1, 20.0, "m/s^3", "Reference jerk limit";
    NavRampMin => "NAV_RAMP_MIN", Float, 2.8, 0.0, 10.0, "s",
        "Shortest speed ramp (about two pendulum periods)";
    NavAccRad => "NAV_ACC_RAD", Float, 1.0, 0.05, 50.0, "m",
        "Default horizontal acceptance radius of a waypoint";
    NavAccAlt => "NAV_ACC_ALT", Float, 0.5, 0.05, 10.0, "m", "Vertical acceptance of a waypoint";
    NavRtlAlt => "NAV_RTL_ALT", Float, 10.0, 0.0, 200.0, "m", "Lowest return height above home";
    NavMisClimb => "NAV_MIS_CLIMB", Float, 1.0, 0.0, 10.0, "m",
        "Below this height a mission item is reached by climbing vertically first";
    NavYawRate => "NAV_YAW_RATE", Float, 0.5, 0.05, 3.0, "rad/s", "Yaw reference rate limit";
    NavLandLead => "NAV_LAND_LEAD", Float, 0.5, 0.1, 3.0, "m",
        "Landing reference kept at most this far below the vehicle";
    // --- ESO on a state estimate (issue 9; choice and numbers in params/config.rs) ---
    EsoMode => "ESO_MODE", Int, 0.0, 0.0, 2.0, "",
        "ESO structure: 0 auto (full on an exact state, reduced on an estimate), 1 full (paper), 2 reduced";
    EsoOmegaXy => "ESO_OMEGA_XY", Float, 20.0, 10.0, 1000.0, "rad/s",
        "ESO bandwidth of x and y on an estimated state (ESO_OMEGA applies on an exact state)";
    EsoOmegaZ => "ESO_OMEGA_Z", Float, 20.0, 1.0, 1000.0, "rad/s",
        "ESO bandwidth of z on an estimated state (ESO_OMEGA applies on an exact state)";
    EsoTdLpf => "ESO_TD_LPF", Float, 0.0, 0.0, 100.0, "Hz",
        "Low-pass cut-off on the disturbance feed-forward on an estimated state (0 off)";
    CdkfQcEst => "CDKF_QC_EST", Float, 0.02, 1e-8, 1000.0, "rad^2/s^3",
        "CDKF process-noise density on an estimated state (noisy swing sensor); CDKF_QC on an exact state";
    // --- swing-damping outer loop (CTRL_OUTER = 2; control/swing*.rs) ---
    SwingSrc => "SWING_SRC", Int, 2.0, 0.0, 2.0, "",
        "Swing estimate from: 0 swing sensor, 1 accelerometer only (no sensor), 2 fused";
    SwingPosTol => "SWING_POS_TOL", Float, 0.2438, 0.01, 100.0, "m",
        "Swing LQR: position-error tolerance (1/tol^2 weight; Table 1 payload, rescaled)";
    SwingVelTol => "SWING_VEL_TOL", Float, 1.3084, 0.01, 100.0, "m/s",
        "Swing LQR: velocity-error tolerance (Table 1 payload, rescaled)";
    SwingAngTol => "SWING_ANG_TOL", Float, 0.1993, 0.001, 10.0, "rad",
        "Swing LQR: swing-angle tolerance (Table 1 payload, rescaled)";
    SwingRateTol => "SWING_RATE_TOL", Float, 20.1795, 0.001, 1000.0, "rad/s",
        "Swing LQR: swing-rate tolerance (Table 1 payload, rescaled)";
    SwingTiltTol => "SWING_TILT_TOL", Float, 0.3549, 0.001, 10.0, "rad",
        "Swing LQR: tilt-command tolerance (input weight 1/tol^2)";
    SwingFineK => "SWING_FINE_K", Float, 2.8643, 1.0, 100.0, "",
        "Swing gain schedule: swing tolerances divided by this at small swing (1 = no schedule)";
    SwingFineLo => "SWING_FINE_LO", Float, 0.0, 0.0, 1.5, "rad",
        "Swing gain schedule: amplitude at and below which the fine gain flies";
    SwingFineHi => "SWING_FINE_HI", Float, 0.3702, 0.001, 3.0, "rad",
        "Swing gain schedule: amplitude at and above which the coarse gain flies (> SWING_FINE_LO)";
    SwingPosCom => "SWING_POS_COM", Float, 0.2344, -2.0, 2.0, "",
        "Swing LQR: the position weight acts on x - k*mu*l*alpha (0 the vehicle, 1 the centre of mass)";
    AttLamSwing => "ATT_LAM_SWING", Float, 15.0, 0.1, 100.0, "1/s",
        "Angle-loop decay lambda_theta with the swing controller";
    RateLamSwing => "RATE_LAM_SWING", Float, 25.0, 0.1, 200.0, "1/s",
        "Rate-loop decay lambda_omega with the swing controller";
    SweRSens => "SWE_R_SENS", Float, 0.01, 1e-8, 10.0, "rad^2",
        "Swing estimator: swing-sensor angle variance";
    SweAccStd => "SWE_ACC_STD", Float, 0.05, 1e-4, 100.0, "m/s^2",
        "Swing estimator: accelerometer noise std dev per axis";
    SweQ => "SWE_Q", Float, 1.0, 1e-6, 1e6, "1/s^3",
        "Swing estimator: process-noise density on the cable acceleration";
    SweTMin => "SWE_T_MIN", Float, 0.5, 0.0, 1000.0, "N",
        "Swing estimator: least cable tension for the accelerometer direction";
    // --- geofence (commander/geofence.rs; PX4's names, numbering and defaults) ---
    GfAction => "GF_ACTION", Int, 2.0, 0.0, 5.0, "",
        "Geofence breach action: 0 none, 1 warning, 2 hold, 3 return, 4 terminate (motors off), 5 land";
    GfMaxHorDist => "GF_MAX_HOR_DIST", Float, 0.0, 0.0, 10000.0, "m",
        "Geofence: largest horizontal distance from home (0 disables)";
    GfMaxVerDist => "GF_MAX_VER_DIST", Float, 0.0, 0.0, 10000.0, "m",
        "Geofence: largest height above home (0 disables)";
    GfPredict => "GF_PREDICT", Int, 1.0, 0.0, 1.0, "",
        "Geofence: 1 also checks where a stop begun now would end (acts before the breach), 0 only the position";
    // --- position-loss failsafe (vehicle.rs; PX4's COM_POS_FS_DELAY) ---
    ComPosFsDelay => "COM_POS_FS_DELAY", Float, 1.0, 0.0, 100.0, "s",
        "Position invalid (dead-reckoning past EKF2_NOAID_TOUT) this long: position-loss failsafe";
    ComPosFsAct => "COM_POS_FS_ACT", Int, 0.0, 0.0, 1.0, "",
        "Position-loss failsafe: 0 land, 1 hold on the dead-reckoned estimate";
}
