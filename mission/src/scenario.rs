//! # Scenario files: what to fly, for how long, and how to judge it
//!
//! Input: a TOML scenario file (shipped ones under `mission/scenarios/`), or its text and
//! origin. Output: a validated [`Scenario`], or a [`ScenarioError`] naming the file and the
//! field (never a panic).
//!
//! ## Format
//! Top-level tables, each read strictly (unknown keys rejected) by its consumer and ignored
//! by the others; any other top-level key is an error:
//!
//! | table | consumer | contents |
//! |---|---|---|
//! | `[scenario]` | this module | `name`, `description`, `duration_s` (s, > 0), `model` (`"full"` \| `"longitudinal"`), `controller` (`"adrc"` \| `"pbc"` \| `"swing"`), `sensing` (`"ideal"` \| `"mocap"` \| `"gps"` \| `"rtk"`: the sensing profile, see `sim_bridge::sensors::profile`), `noise` (bool, the legacy sensor-noise switch, `ideal` only) |
//! | `[initial]` | `sim_bridge::scenario` | `position_m`, `velocity_m_s`, `yaw_deg`, `swing_deg` = [θ_l, φ_l], `swing_rate_deg_s`, `on_ground` (degrees at this user-facing edge) |
//! | `[plant]` | `sim_bridge::scenario` | overrides of the plant configuration, same schema as `plant.toml` (incl. `[plant.disturbance]` kicks and wind) |
//! | `[setpoint]` | `autopilot::profile` | the reference: `kind = "hold"` (`position_m`, `yaw_deg`) or `kind = "ramp"` (`start_m`, `velocity_m_s`, `until_s`, `yaw_deg`; then hold) |
//! | `[params]` | the autopilot's parameter registry | overrides by MAVLink name, e.g. `ESO_METHOD = 2` (checked against name, min, max, integer-ness) |
//! | `[[metrics.window]]` | [`crate::metrics`] | `name`, `start_s`, `end_s` (s, 0 ≤ start < end ≤ duration_s); default one window `all` = [0, duration_s) |
//! | `[mission]` | this module, `mission fly` | `plan`: a mission plan file (QGroundControl `.plan` or `QGC WPL 110`), path relative to the scenario file's directory |
//!
//! ## Scenarios with a plan
//! With `[mission] plan = "../plans/delivery_lower.plan"` the plan is the reference: the
//! scenario adds the plant and payload (`[plant]`), disturbances (`[plant.disturbance]`
//! swing kicks at given simulated times, wind), the controller, model and noise
//! (`[scenario]`) and parameters (`[params]`); `duration_s` is then the longest flight
//! `mission fly` waits for (s, simulated). Such a scenario must start on the ground
//! (`[initial] on_ground = true`: the plan takes off and lands), must not have a
//! `[setpoint]` (the plan replaces it; [`Scenario::setpoint`] then holds the initial
//! position and is not flown), and its `[[metrics.window]]` tables are optional (none by
//! default: `mission fly` adds its `flight` and `airborne` windows). The plan is read and
//! validated here; a missing file or a bad plan is an error naming the scenario, the field
//! and the plan file (with the plan reader's own line or field).
//!
//! Units SI (the unit is part of every key name), degrees only where the key says `_deg`.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use autopilot::params::ParamRegistry;
use autopilot::profile::SetpointProfile;
use sim_bridge::scenario::PlantSetup;
use sim_bridge::sensors::SensingProfile;

use crate::metrics::Window;
use crate::plan::{Plan, PlanError};

/// The outer-loop controller to fly.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Controller {
    /// Active disturbance rejection (paper 3.2), `CTRL_OUTER = 0`.
    Adrc,
    /// Passivity based (paper 3.1), `CTRL_OUTER = 1`.
    Pbc,
    /// Swing-damping LQR with the sensor-free swing estimator, `CTRL_OUTER = 2`.
    Swing,
}

impl Controller {
    /// The lower-case name used in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Controller::Adrc => "adrc",
            Controller::Pbc => "pbc",
            Controller::Swing => "swing",
        }
    }

    /// The value of the `CTRL_OUTER` parameter that selects it.
    pub fn ctrl_outer(self) -> f64 {
        match self {
            Controller::Adrc => 0.0,
            Controller::Pbc => 1.0,
            Controller::Swing => 2.0,
        }
    }
}

/// The plant model to integrate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Model {
    /// The 8-DOF model.
    Full,
    /// The x–z plane model.
    Longitudinal,
}

impl Model {
    /// The lower-case name used in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Model::Full => "full",
            Model::Longitudinal => "longitudinal",
        }
    }

    /// The simulator's model kind.
    pub fn kind(self) -> sim_bridge::model::ModelKind {
        match self {
            Model::Full => sim_bridge::model::ModelKind::Full,
            Model::Longitudinal => sim_bridge::model::ModelKind::Longitudinal,
        }
    }
}

/// The `[scenario]` table.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioMeta {
    /// Short name (used in output directory names).
    pub name: String,
    /// One line for people.
    #[serde(default)]
    pub description: String,
    /// Simulated duration, s (> 0).
    pub duration_s: f64,
    /// Default plant model. Default `full`.
    #[serde(default = "default_model")]
    pub model: Model,
    /// Default controller. Default `adrc`.
    #[serde(default = "default_controller")]
    pub controller: Controller,
    /// Sensor noise models on (the legacy switch: it applies to the `ideal` profile only;
    /// the other profiles are noisy by definition). Default false (ideal sensors, as in
    /// the paper's comparison).
    #[serde(default)]
    pub noise: bool,
    /// The sensing profile the scenario is flown with. `None`: in-process runs use `ideal`,
    /// `mission sitl`/`fly` use [`crate::sitl::DEFAULT_SITL_SENSING`].
    #[serde(default)]
    pub sensing: Option<SensingProfile>,
}

fn default_model() -> Model {
    Model::Full
}

fn default_controller() -> Controller {
    Controller::Adrc
}

/// The `[metrics]` table.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct MetricsSpec {
    #[serde(default)]
    window: Vec<Window>,
}

/// The `[mission]` table.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct MissionSpec {
    /// Plan file, relative to the scenario file's directory (or absolute).
    plan: String,
}

/// The tables this module reads; the simulator's tables are ignored here.
#[derive(Debug, Deserialize)]
struct MissionView {
    scenario: ScenarioMeta,
    #[serde(default)]
    setpoint: Option<SetpointProfile>,
    #[serde(default)]
    mission: Option<MissionSpec>,
    #[serde(default)]
    params: toml::Table,
    #[serde(default)]
    metrics: MetricsSpec,
}

/// The top-level tables a scenario may have.
pub const TABLES: [&str; 7] = [
    "scenario", "initial", "plant", "setpoint", "params", "metrics", "mission",
];

/// A scenario file that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// A bare name that matches no file.
    #[error("scenario `{name}` not found (looked for: {})", .searched.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", "))]
    NotFound {
        /// The name given.
        name: String,
        /// The paths tried.
        searched: Vec<PathBuf>,
    },
    /// The file could not be read.
    #[error("{file}: cannot read: {source}")]
    Io {
        /// The file's path.
        file: String,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// Not valid TOML, a wrong type, a missing or unknown key (the parser names it and the line).
    #[error("{file}: {message}")]
    Parse {
        /// Where the text came from.
        file: String,
        /// The parser's message.
        message: String,
    },
    /// A value is out of range.
    #[error("{file}: invalid `{field}`: {reason}")]
    Invalid {
        /// Where the text came from.
        file: String,
        /// Dotted path of the field.
        field: String,
        /// What is wrong.
        reason: String,
    },
    /// The plan named by `[mission] plan` cannot be read or is invalid.
    #[error("{file}: `mission.plan` = {plan}: {source}")]
    Plan {
        /// The scenario file.
        file: String,
        /// The plan file (resolved path).
        plan: String,
        /// The plan reader's error (names the line or field).
        #[source]
        source: PlanError,
    },
    /// The simulator's tables (`[initial]`, `[plant]`, `[scenario] model`) are wrong.
    #[error(transparent)]
    Plant(#[from] sim_bridge::scenario::ScenarioError),
}

/// A validated scenario.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// Where it came from (path or name), for messages.
    pub origin: String,
    /// `[scenario]`.
    pub meta: ScenarioMeta,
    /// `[initial]`, `[plant]` and the model, as the simulator reads them.
    pub plant: PlantSetup,
    /// `[setpoint]`; for a scenario with a plan (no `[setpoint]`), a hold at the initial
    /// position that is not flown.
    pub setpoint: SetpointProfile,
    /// `[params]`: (MAVLink name, value), in name order; each accepted by the registry.
    pub params: Vec<(String, f64)>,
    /// `[[metrics.window]]`, file order (at least one, except for a scenario with a plan:
    /// only those given).
    pub windows: Vec<Window>,
    /// `[mission] plan`: the plan to fly from the ground, read and validated.
    pub plan: Option<ScenarioPlan>,
}

/// A plan referenced by a scenario.
#[derive(Debug, Clone)]
pub struct ScenarioPlan {
    /// The plan file, resolved against the scenario file's directory.
    pub path: PathBuf,
    /// The plan as read (validated).
    pub plan: Plan,
}

impl Scenario {
    /// Parses and validates scenario `text`; `origin` is quoted in errors. A relative
    /// `[mission] plan` path is resolved against `origin`'s directory (the current
    /// directory when `origin` has none); see [`Scenario::from_toml_str_in`].
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, ScenarioError> {
        let base = Path::new(origin)
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_default();
        Self::from_toml_str_in(text, origin, &base)
    }

    /// Parses and validates scenario `text`; `origin` is quoted in errors, a relative
    /// `[mission] plan` path is resolved against `base_dir`.
    pub fn from_toml_str_in(
        text: &str,
        origin: &str,
        base_dir: &Path,
    ) -> Result<Self, ScenarioError> {
        let parse = |e: toml::de::Error| ScenarioError::Parse {
            file: origin.to_string(),
            message: e.to_string().trim_end().to_string(),
        };
        let invalid = |field: String, reason: String| ScenarioError::Invalid {
            file: origin.to_string(),
            field,
            reason,
        };

        let top: toml::Table = toml::from_str(text).map_err(parse)?;
        if let Some(k) = top.keys().find(|k| !TABLES.contains(&k.as_str())) {
            return Err(invalid(
                k.clone(),
                format!(
                    "unknown top-level key; expected one of {}",
                    TABLES.join(", ")
                ),
            ));
        }
        let view: MissionView = toml::from_str(text).map_err(parse)?;
        let plant = sim_bridge::scenario::plant_setup_from_str(text, origin)?;

        let meta = view.scenario;
        if !(meta.duration_s.is_finite() && meta.duration_s > 0.0) {
            return Err(invalid(
                "scenario.duration_s".into(),
                format!("must be finite and > 0, got {}", meta.duration_s),
            ));
        }
        if meta.name.is_empty()
            || !meta
                .name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        {
            return Err(invalid(
                "scenario.name".into(),
                format!(
                    "must be non-empty ASCII letters, digits, '_' or '-', got {:?}",
                    meta.name
                ),
            ));
        }

        // [mission] plan: the plan is the reference, flown from the ground.
        let plan = match &view.mission {
            None => None,
            Some(m) => Some(load_plan(&m.plan, origin, base_dir)?),
        };
        let setpoint = match (&plan, view.setpoint) {
            (None, Some(sp)) => sp,
            (None, None) => {
                return Err(ScenarioError::Parse {
                    file: origin.to_string(),
                    message: "missing table `[setpoint]` (or `[mission] plan`): the \
                              scenario needs a reference to fly"
                        .into(),
                })
            }
            (Some(p), Some(_)) => {
                return Err(invalid(
                    "setpoint".into(),
                    format!(
                        "a scenario with `[mission] plan` ({}) flies the plan; remove `[setpoint]`",
                        p.path.display()
                    ),
                ))
            }
            (Some(_), None) => SetpointProfile::Hold {
                position_m: plant.initial.position_m,
                yaw_rad: plant.initial.yaw_rad,
            },
        };
        if let Some(p) = &plan {
            if !plant.initial.on_ground {
                return Err(invalid(
                    "initial.on_ground".into(),
                    format!(
                        "a scenario with `[mission] plan` ({}) starts on the ground (the plan \
                         takes off and lands): set `on_ground = true`",
                        p.path.display()
                    ),
                ));
            }
        }
        setpoint
            .validate()
            .map_err(|e| invalid("setpoint".into(), e.to_string()))?;

        // [params]: numbers (integers or floats) the registry accepts.
        let mut registry = ParamRegistry::new();
        let mut params = Vec::with_capacity(view.params.len());
        for (name, value) in &view.params {
            let field = format!("params.{name}");
            let v = match value {
                toml::Value::Integer(i) => *i as f64,
                toml::Value::Float(f) => *f,
                other => {
                    return Err(invalid(
                        field,
                        format!("must be a number, got {}", other.type_str()),
                    ))
                }
            };
            registry
                .set(name, v)
                .map_err(|e| invalid(field, e.to_string()))?;
            params.push((name.clone(), v));
        }

        let mut windows = view.metrics.window;
        if windows.is_empty() && plan.is_none() {
            windows.push(Window {
                name: "all".into(),
                start_s: 0.0,
                end_s: meta.duration_s,
            });
        }
        for (i, w) in windows.iter().enumerate() {
            let ok = w.start_s.is_finite()
                && w.end_s.is_finite()
                && w.start_s >= 0.0
                && w.start_s < w.end_s
                && w.end_s <= meta.duration_s;
            if !ok {
                return Err(invalid(
                    format!("metrics.window[{i}]"),
                    format!(
                        "needs 0 <= start_s < end_s <= duration_s = {}, got [{}, {})",
                        meta.duration_s, w.start_s, w.end_s
                    ),
                ));
            }
            if w.name.is_empty() {
                return Err(invalid(
                    format!("metrics.window[{i}].name"),
                    "must not be empty".into(),
                ));
            }
        }

        Ok(Scenario {
            origin: origin.to_string(),
            meta,
            plant,
            setpoint,
            params,
            windows,
            plan,
        })
    }

    /// Reads and validates the scenario file at `path` (a relative plan path is resolved
    /// against the file's directory).
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        let origin = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Io {
            file: origin.clone(),
            source,
        })?;
        let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Self::from_toml_str_in(&text, &origin, &base)
    }

    /// Resolves `arg` (see [`resolve`]) and loads it.
    pub fn find_and_load(arg: &str) -> Result<Self, ScenarioError> {
        Self::load(&resolve(arg)?)
    }
}

/// Reads and validates the plan `rel` of scenario `origin`, relative to `base_dir`.
fn load_plan(rel: &str, origin: &str, base_dir: &Path) -> Result<ScenarioPlan, ScenarioError> {
    let invalid = |reason: String| ScenarioError::Invalid {
        file: origin.to_string(),
        field: "mission.plan".into(),
        reason,
    };
    if rel.trim().is_empty() {
        return Err(invalid("must name a plan file, got an empty string".into()));
    }
    let p = Path::new(rel);
    let path = if p.is_absolute() {
        p.to_path_buf()
    } else {
        base_dir.join(p)
    };
    if !path.is_file() {
        return Err(invalid(format!(
            "plan file {} not found ({rel:?} is resolved against the scenario file's directory{})",
            path.display(),
            if base_dir.as_os_str().is_empty() {
                String::new()
            } else {
                format!(" {}", base_dir.display())
            }
        )));
    }
    let plan_err = |source: PlanError| ScenarioError::Plan {
        file: origin.to_string(),
        plan: path.display().to_string(),
        source,
    };
    let plan = Plan::read_file(&path).map_err(plan_err)?;
    plan.validate().map_err(plan_err)?;
    if plan.items.is_empty() {
        return Err(invalid(format!(
            "plan file {} has no mission items",
            path.display()
        )));
    }
    Ok(ScenarioPlan { path, plan })
}

/// The directories searched for a bare scenario name, in order:
/// 1. `$MISSION_SCENARIOS_DIR` when set;
/// 2. `mission/scenarios` of the workspace the running executable was built in (the
///    executable lives in `<workspace>/target/<profile>/`, or one level deeper for tests and
///    benches in `deps/`);
/// 3. `mission/scenarios` as compiled in (`CARGO_MANIFEST_DIR/scenarios`, the source tree
///    this binary was built from).
pub fn scenario_dirs() -> Vec<PathBuf> {
    let mut dirs = Vec::new();
    if let Some(d) = std::env::var_os("MISSION_SCENARIOS_DIR") {
        dirs.push(PathBuf::from(d));
    }
    if let Ok(exe) = std::env::current_exe() {
        for up in exe.ancestors().skip(2).take(3) {
            let d = up.join("mission").join("scenarios");
            if !dirs.contains(&d) {
                dirs.push(d);
            }
        }
    }
    let built = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    if !dirs.contains(&built) {
        dirs.push(built);
    }
    dirs
}

/// Turns a command-line scenario argument into a path: an existing file, or anything that
/// contains a path separator or ends in `.toml`, is a path; a bare name `N` is looked up as
/// `N.toml` in [`scenario_dirs`].
pub fn resolve(arg: &str) -> Result<PathBuf, ScenarioError> {
    let p = Path::new(arg);
    if p.is_file()
        || arg.contains(std::path::MAIN_SEPARATOR)
        || arg.contains('/')
        || arg.ends_with(".toml")
    {
        return Ok(p.to_path_buf());
    }
    let searched: Vec<PathBuf> = scenario_dirs()
        .into_iter()
        .map(|d| d.join(format!("{arg}.toml")))
        .collect();
    searched
        .iter()
        .find(|p| p.is_file())
        .cloned()
        .ok_or(ScenarioError::NotFound {
            name: arg.to_string(),
            searched,
        })
}
