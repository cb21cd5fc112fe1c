//! # Parameters: the registry of every gain, rate and choice of the control core
//!
//! Inputs: parameter sets by name or index (from PARAM_SET, a file, a test).
//! Outputs: the current values, by name or stable index (PARAM_REQUEST_LIST /
//! PARAM_REQUEST_READ), and the typed [`ControlConfig`] the scheduler runs on.
//!
//! - [`table`]: the static table ([`PARAMS`], [`ParamId`]): name, type, default, min, max,
//!   unit, description. Indices are the row order and are stable.
//! - [`config`]: [`ControlConfig`], the typed view, built with
//!   [`ControlConfig::from_registry`].
//! - the EKF's rows (`estimation::ekf::EKF_PARAMS`, PX4's `EKF2_*` names, defined beside
//!   the filter) follow the control rows; [`ParamRegistry::ekf_params`] is their typed view.
//!
//! Values are stored as f64 (SI units, as everywhere inside). MAVLink carries them as f32
//! (`ParamKind::Float` → MAV_PARAM_TYPE_REAL32) or as an int32 (`ParamKind::Int` →
//! MAV_PARAM_TYPE_INT32); the GCS link converts ([`ParamRegistry::set_f32`] widens an f32
//! through its shortest decimal so wire values equal typed ones). A set is refused — and nothing changes —
//! for an unknown name, NaN/inf, a value outside [min, max], or a non-integer value for an
//! integer parameter.
//! Persistence to disk is the shell's job: it iterates [`ParamRegistry::iter`] and loads with
//! [`ParamRegistry::set_all`] (all-or-nothing).

pub mod config;
pub mod flight;
pub mod table;

pub use config::{AxisGains, ControlConfig, EsoMode, LoopLambdas, OuterController, VehicleModel};
pub use table::{ParamId, PARAMS};

use crate::estimation::ekf::EKF_PARAMS;

/// The row at registry index `i`: the control table ([`PARAMS`]) first, then the EKF's
/// (`estimation::ekf::EKF_PARAMS`, PX4's `EKF2_*` names).
pub fn param_def(i: usize) -> Option<&'static ParamDef> {
    PARAMS
        .get(i)
        .or_else(|| EKF_PARAMS.get(i.checked_sub(PARAMS.len())?))
}

/// Every row of the registry in index order.
pub fn all_params() -> impl Iterator<Item = &'static ParamDef> + Clone {
    PARAMS.iter().chain(EKF_PARAMS.iter())
}

use thiserror::Error;

/// Widen an f32 through its shortest round-trip decimal representation (non-finite values
/// are passed through unchanged so that `set` refuses them).
pub fn widen_f32(value: f32) -> f64 {
    if !value.is_finite() {
        return f64::from(value);
    }
    // Display prints the shortest decimal that round-trips to the same f32.
    value.to_string().parse::<f64>().unwrap_or(f64::from(value))
}

/// Longest MAVLink parameter id.
pub const NAME_MAX_LEN: usize = 16;

/// How a parameter travels on MAVLink.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParamKind {
    /// Real number, MAV_PARAM_TYPE_REAL32.
    Float,
    /// Integer or enumeration, MAV_PARAM_TYPE_INT32; only integral values are accepted.
    Int,
}

/// One row of the parameter table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParamDef {
    /// MAVLink name, ≤ 16 chars, upper case.
    pub name: &'static str,
    /// Wire type.
    pub kind: ParamKind,
    /// Default value (SI unit of `unit`).
    pub default: f64,
    /// Smallest accepted value.
    pub min: f64,
    /// Largest accepted value.
    pub max: f64,
    /// Unit ("" for enumerations and dimensionless values).
    pub unit: &'static str,
    /// Short description.
    pub description: &'static str,
}

impl ParamDef {
    /// Why `value` is not acceptable for this parameter, if it is not.
    pub fn check(&self, value: f64) -> Result<(), ParamError> {
        if !value.is_finite() {
            return Err(ParamError::NotFinite {
                name: self.name,
                value,
            });
        }
        if self.kind == ParamKind::Int && value.fract() != 0.0 {
            return Err(ParamError::NotInteger {
                name: self.name,
                value,
            });
        }
        if value < self.min || value > self.max {
            return Err(ParamError::OutOfRange {
                name: self.name,
                value,
                min: self.min,
                max: self.max,
            });
        }
        Ok(())
    }
}

/// A refused parameter operation.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ParamError {
    /// No parameter has that name.
    #[error("unknown parameter {0:?}")]
    UnknownName(String),
    /// No parameter has that index.
    #[error("unknown parameter index {0}")]
    UnknownIndex(usize),
    /// NaN or infinite value.
    #[error("{name}: value {value} is not finite")]
    NotFinite {
        /// Parameter name.
        name: &'static str,
        /// Refused value.
        value: f64,
    },
    /// Outside [min, max].
    #[error("{name}: value {value} outside [{min}, {max}]")]
    OutOfRange {
        /// Parameter name.
        name: &'static str,
        /// Refused value.
        value: f64,
        /// Smallest accepted value.
        min: f64,
        /// Largest accepted value.
        max: f64,
    },
    /// Non-integral value for an integer parameter.
    #[error("{name}: value {value} is not an integer")]
    NotInteger {
        /// Parameter name.
        name: &'static str,
        /// Refused value.
        value: f64,
    },
}

/// The result of an accepted set.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParamChange {
    /// Stable index of the parameter.
    pub index: usize,
    /// Value before the set.
    pub old: f64,
    /// Value now stored.
    pub new: f64,
}

/// Current values of every parameter in [`PARAMS`].
#[derive(Debug, Clone, PartialEq)]
pub struct ParamRegistry {
    values: Vec<f64>,
}

impl Default for ParamRegistry {
    fn default() -> Self {
        Self::new()
    }
}

impl ParamRegistry {
    /// A registry holding every default.
    pub fn new() -> Self {
        Self {
            values: all_params().map(|d| d.default).collect(),
        }
    }

    /// Number of parameters (PARAM_VALUE `param_count`).
    pub fn len(&self) -> usize {
        self.values.len()
    }

    /// Always false: the table is not empty.
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// Stable index of `name` (exact, case-sensitive match as in MAVLink).
    pub fn index_of(name: &str) -> Option<usize> {
        all_params().position(|d| d.name == name)
    }

    /// Table row and current value at `index`.
    pub fn by_index(&self, index: usize) -> Option<(&'static ParamDef, f64)> {
        Some((param_def(index)?, self.values[index]))
    }

    /// Stable index, table row and current value of `name`.
    pub fn by_name(&self, name: &str) -> Option<(usize, &'static ParamDef, f64)> {
        let i = Self::index_of(name)?;
        Some((i, param_def(i)?, self.values[i]))
    }

    /// Current value of `name`.
    pub fn value(&self, name: &str) -> Option<f64> {
        Self::index_of(name).map(|i| self.values[i])
    }

    /// Current value by typed id (never fails).
    pub fn get(&self, id: ParamId) -> f64 {
        self.values[id.index()]
    }

    /// Set `name` to `value`; refused sets change nothing.
    pub fn set(&mut self, name: &str, value: f64) -> Result<ParamChange, ParamError> {
        let i = Self::index_of(name).ok_or_else(|| ParamError::UnknownName(name.to_owned()))?;
        self.set_index(i, value)
    }

    /// Set the parameter at `index` to `value`; refused sets change nothing.
    pub fn set_index(&mut self, index: usize, value: f64) -> Result<ParamChange, ParamError> {
        let def = param_def(index).ok_or(ParamError::UnknownIndex(index))?;
        def.check(value)?;
        let old = self.values[index];
        self.values[index] = value;
        Ok(ParamChange {
            index,
            old,
            new: value,
        })
    }

    /// Set from a MAVLink PARAM_SET float. The f32 is widened through its shortest decimal
    /// form (0.225f32 → 0.225, not 0.224999994…), so a value a ground station echoes back
    /// equals the stored one and a bound like 0.01 can be set exactly.
    pub fn set_f32(&mut self, name: &str, value: f32) -> Result<ParamChange, ParamError> {
        self.set(name, widen_f32(value))
    }

    /// Set by typed id; refused sets change nothing.
    pub fn set_id(&mut self, id: ParamId, value: f64) -> Result<ParamChange, ParamError> {
        self.set_index(id.index(), value)
    }

    /// Apply many sets all-or-nothing: every pair is checked first; on the first refusal
    /// nothing changes and that error is returned. A name may appear more than once (the last
    /// value wins).
    pub fn set_all<'a, I>(&mut self, pairs: I) -> Result<usize, ParamError>
    where
        I: IntoIterator<Item = (&'a str, f64)> + Clone,
    {
        for (name, value) in pairs.clone() {
            let def = Self::index_of(name)
                .and_then(param_def)
                .ok_or_else(|| ParamError::UnknownName(name.to_owned()))?;
            def.check(value)?;
        }
        let mut n = 0;
        for (name, value) in pairs {
            if let Some(i) = Self::index_of(name) {
                self.values[i] = value;
                n += 1;
            }
        }
        Ok(n)
    }

    /// Every parameter in index order: (index, row, value).
    pub fn iter(&self) -> impl Iterator<Item = (usize, &'static ParamDef, f64)> + '_ {
        all_params()
            .zip(self.values.iter())
            .enumerate()
            .map(|(i, (d, v))| (i, d, *v))
    }

    /// Restore every default.
    pub fn reset_to_defaults(&mut self) {
        for (v, d) in self.values.iter_mut().zip(all_params()) {
            *v = d.default;
        }
    }

    /// The typed configuration for the scheduler.
    pub fn control_config(&self) -> ControlConfig {
        ControlConfig::from_registry(self)
    }

    /// The EKF's typed configuration (its rows are always in range, so it validates).
    pub fn ekf_params(&self) -> crate::estimation::ekf::EkfParams {
        let mut p = crate::estimation::ekf::EkfParams::default();
        for (_, def, v) in self.iter().skip(PARAMS.len()) {
            // Every EKF row has its field: set cannot fail for an in-range value.
            let _ = p.set(def.name, v);
        }
        p
    }
}
