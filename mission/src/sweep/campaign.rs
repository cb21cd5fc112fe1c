//! # Campaign files: a base scenario, axes, controllers, sensing, seeds → numbered runs
//!
//! Input: a campaign TOML file (examples in `mission/sweeps/`; the format is in
//! `mission/sweeps/README.md` and the `sweep` module header), or its text and the base
//! scenario's text ([`Campaign::from_sources`], what a Ray worker gets). Output: a validated
//! [`Campaign`] that numbers its runs 0..[`Campaign::total`] and turns any run number into a
//! [`RunPoint`]: its coordinates and the scenario to fly, or a [`CampaignError`] naming the
//! file and the key.
//!
//! ## Runs and their order
//! The runs are the cartesian product, outermost first, of: the grid axes (file order), the
//! Monte Carlo samples of the random axes, the sensing profiles, the seed replicates, the
//! controllers. A run's number is its mixed-radix index in that product; `point` numbers
//! the (grid, sample) coordinate alone, so the runs of one point (every controller, sensing
//! profile and seed) share it. Shard i of n holds the runs whose number is ≡ i mod n.
//!
//! ## Randomness (common random numbers)
//! Sample s of a random axis draws from a stream derived from (campaign seed, the axis key,
//! s) only, and replicate r's seed (written to `plant.seed`: sensor noise, random gusts)
//! from (campaign seed, s, r) only (or the r-th of an explicit `seeds` list). So every grid
//! point and every controller sees the same draws and the same noise realisations: a
//! difference between two controllers, or two grid values, is not noise from different
//! draws. None of it depends on the job count, the shard or the thread a run lands on.
//!
//! ## Validation, up front
//! The base scenario with `[set]` must load; then each controller, each sensing profile and
//! each grid value is applied alone to it and the scenario parser (and the runner's setup)
//! must accept it, so an unknown key, a wrong type or an out-of-range value is reported
//! before any run, naming the campaign file, the axis key and the value, with the
//! scenario parser's own message. Random axes are probed at their bounds (mean for an
//! untruncated normal). Empty axes, bad distributions, mixed value types, a key set twice
//! (two axes, or an axis and `[set]`) and keys the campaign sets itself (`plant.seed`,
//! `scenario.controller`, `scenario.sensing`) are errors. Combinations of values are not
//! tried up front: a run whose combination the scenario refuses is a row with status
//! `error`.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::overrides::KeyPath;
use super::random::{derive, fnv1a, Distribution, Stream};
use crate::inprocess::{self, RunOptions};
use crate::scenario::{self, Controller, Scenario};
use sim_bridge::sensors::profile::SensingProfile;

/// The pseudo-key of the control rate (`mission run --rate`): not a scenario key.
pub const RATE_KEY: &str = "run.rate_hz";

/// Largest number of values one axis may have, and of runs in a campaign.
pub const MAX_AXIS_VALUES: u64 = 1_000_000;
/// Largest number of runs in a campaign.
pub const MAX_RUNS: u64 = 1 << 40;

/// Coordinate tags mixed into [`derive`] (so axis draws and seeds never coincide).
const TAG_AXIS: u64 = 1;
const TAG_SEED: u64 = 2;

/// Keys a campaign sets itself, with what to use instead.
const RESERVED: [(&str, &str); 3] = [
    (
        "plant.seed",
        "the campaign's `seeds` (a count, or a list of seeds)",
    ),
    ("scenario.controller", "the campaign's `controllers`"),
    ("scenario.sensing", "the campaign's `sensing`"),
];

/// A campaign that cannot be used.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CampaignError {
    /// The file could not be read.
    #[error("{file}: cannot read: {reason}")]
    Io {
        /// The file.
        file: String,
        /// The operating system's message.
        reason: String,
    },
    /// Not TOML, or a key of the campaign file itself is unknown or of the wrong type (the
    /// parser's message names it and the line).
    #[error("{file}: {message}")]
    Parse {
        /// The campaign file.
        file: String,
        /// The parser's message.
        message: String,
    },
    /// A key or value is wrong.
    #[error("{file}: `{key}`: {reason}")]
    Invalid {
        /// The campaign file.
        file: String,
        /// Where in the campaign: `campaign.seeds`, `axis[2] plant.physical.payload_mass_kg`, ...
        key: String,
        /// What is wrong (for a value the scenario refused: the scenario's own message).
        reason: String,
    },
}

/// How an axis gets its values.
#[derive(Debug, Clone, PartialEq)]
pub enum AxisValues {
    /// A grid: these values, in order.
    Grid(Vec<toml::Value>),
    /// A random draw per Monte Carlo sample.
    Random(Distribution),
}

/// One axis of the campaign.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// The key it sets (dotted path into the scenario, or [`RATE_KEY`]).
    pub key: KeyPath,
    /// Its values.
    pub values: AxisValues,
    /// The value type: what the results column holds.
    pub kind: ValueKind,
}

/// The type of an axis's values (and of its results column).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ValueKind {
    /// Whole numbers.
    Int,
    /// Numbers.
    Float,
    /// true / false.
    Bool,
    /// Text (strings, and arrays or tables shown as inline TOML).
    Text,
}

/// `[summary]`: what `summary.html` plots.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SummarySpec {
    /// Metric columns (`<window>.<metric>`) to plot; empty = the default choice.
    pub metrics: Vec<String>,
    /// Two axis keys for the heat maps; `None` = the first two axes with several values.
    pub heatmap: Option<[String; 2]>,
}

/// The texts a campaign is made of: what a remote worker needs to rebuild it exactly.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct CampaignSources {
    /// The campaign file's text.
    pub campaign_text: String,
    /// Its path or name, for messages.
    pub campaign_origin: String,
    /// The base scenario's text.
    pub scenario_text: String,
    /// Its path, for messages.
    pub scenario_origin: String,
    /// The directory a scenario's relative `[mission] plan` path is resolved against.
    pub scenario_dir: PathBuf,
}

impl CampaignSources {
    /// A stable 64-bit hash of the campaign and scenario texts (a results directory records
    /// it: `--resume` and `--merge` refuse results of another campaign). Paths are left out:
    /// shards run on machines with different checkouts merge.
    pub fn hash(&self) -> u64 {
        let mut bytes = Vec::new();
        for part in [self.campaign_text.as_bytes(), self.scenario_text.as_bytes()] {
            bytes.extend_from_slice(&(part.len() as u64).to_le_bytes());
            bytes.extend_from_slice(part);
        }
        fnv1a(&bytes)
    }
}

/// A validated campaign.
#[derive(Debug, Clone)]
pub struct Campaign {
    /// Where it came from.
    pub sources: CampaignSources,
    /// `[campaign] name`.
    pub name: String,
    /// `[campaign] description`.
    pub description: String,
    /// `[campaign] seed`.
    pub seed: u64,
    /// Controllers (names as in scenario files); empty = the scenario's own.
    pub controllers: Vec<String>,
    /// Sensing profiles (`[scenario] sensing` values); empty = the scenario's own.
    pub sensing: Vec<String>,
    /// Explicit seeds, or `None` with [`Campaign::replicates`] derived seeds.
    pub seed_list: Option<Vec<u64>>,
    /// Seed replicates per point.
    pub replicates: u64,
    /// Monte Carlo samples of the random axes per grid point.
    pub samples: u64,
    /// The axes, file order.
    pub axes: Vec<Axis>,
    /// `[set]`: fixed overrides, applied before the axes.
    pub fixed: Vec<(KeyPath, toml::Value)>,
    /// `[summary]`.
    pub summary: SummarySpec,
    /// The base scenario with `[set]` applied (TOML tree).
    base: toml::Table,
    /// The base scenario with `[set]` applied, loaded (windows, defaults).
    base_scenario: Scenario,
    /// Grid axes' indices into `axes`, and their sizes.
    grid: Vec<(usize, u64)>,
}

/// One run of a campaign: coordinates and what to fly.
#[derive(Debug, Clone)]
pub struct RunPoint {
    /// Run number in the whole campaign.
    pub index: u64,
    /// Number of the (grid, sample) coordinate.
    pub point: u64,
    /// Monte Carlo sample.
    pub sample: u64,
    /// Seed replicate.
    pub replicate: u64,
    /// The run's seed (`plant.seed`).
    pub seed: u64,
    /// The controller asked for (`None` = the scenario's).
    pub controller: Option<String>,
    /// The sensing profile asked for (`None` = the scenario's).
    pub sensing: Option<String>,
    /// Each axis's value, axis order.
    pub values: Vec<toml::Value>,
    /// The control rate, Hz.
    pub rate_hz: f64,
    /// The scenario to fly, or why it cannot be flown (the scenario parser's message).
    pub scenario: Result<Scenario, String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CampaignFile {
    campaign: CampaignTable,
    #[serde(default)]
    set: toml::Table,
    #[serde(default)]
    axis: Vec<toml::Table>,
    #[serde(default)]
    summary: SummaryTable,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CampaignTable {
    name: String,
    #[serde(default)]
    description: String,
    scenario: String,
    #[serde(default)]
    seed: Option<toml::Value>,
    #[serde(default)]
    controllers: Option<toml::Value>,
    #[serde(default)]
    sensing: Option<toml::Value>,
    #[serde(default)]
    seeds: Option<toml::Value>,
    #[serde(default)]
    samples: Option<toml::Value>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct SummaryTable {
    #[serde(default)]
    metrics: Vec<String>,
    #[serde(default)]
    heatmap: Option<Vec<String>>,
}

/// The keys an `[[axis]]` table may have.
const AXIS_KEYS: [&str; 12] = [
    "key",
    "values",
    "start",
    "stop",
    "step",
    "num",
    "distribution",
    "low",
    "high",
    "mean",
    "std",
    "choices",
];

/// A TOML parser message without its snippet of the generated text (line numbers there
/// point into the scenario as rewritten for one run, not into any file).
pub fn message_tail(message: &str) -> String {
    const MARK: &str = "TOML parse error at line";
    let mut out: Vec<String> = Vec::new();
    for (i, l) in message.lines().map(str::trim_end).enumerate() {
        let t = l.trim_start();
        let snippet = t.starts_with('|')
            || t.split_once('|')
                .is_some_and(|(n, _)| n.trim().chars().all(|c| c.is_ascii_digit()));
        if t.is_empty() || snippet {
            continue;
        }
        match l.find(MARK) {
            // "FILE: TOML parse error at line 3, column 1": keep "FILE:".
            Some(at) if i == 0 && at > 0 => out.push(l[..at].trim_end().to_string()),
            Some(_) => {}
            None => out.push(l.to_string()),
        }
    }
    if out.is_empty() {
        return message.trim().to_string();
    }
    let mut s = out[0].clone();
    for part in &out[1..] {
        s.push_str(if s.ends_with(':') { " " } else { "; " });
        s.push_str(part);
    }
    s
}

/// A scenario tree → a loaded scenario, or the parser's message.
fn load_tree(tree: &toml::Table, origin: &str, dir: &Path) -> Result<Scenario, String> {
    let text = toml::to_string(tree).map_err(|e| format!("{origin}: cannot write TOML: {e}"))?;
    Scenario::from_toml_str_in(&text, origin, dir).map_err(|e| message_tail(&e.to_string()))
}

/// The runner's own checks that the scenario parser cannot make (reserved parameters, the
/// rate, the plant's setup), without flying.
fn check_setup(scn: &Scenario, rate_hz: f64) -> Result<(), String> {
    let opt = RunOptions {
        rate_hz: Some(rate_hz),
        ..RunOptions::default()
    };
    if scn.plan.is_some() {
        inprocess::registry_for(scn, scn.meta.controller, rate_hz).map_err(|e| e.to_string())?;
        if inprocess::substeps(scn.plant.config.physics_rate_hz, rate_hz).is_none() {
            return Err(format!(
                "physics rate {} Hz is not an integer multiple of the control rate {rate_hz} Hz",
                scn.plant.config.physics_rate_hz
            ));
        }
        Ok(())
    } else {
        inprocess::Runner::new(scn, &opt)
            .map(drop)
            .map_err(|e| e.to_string())
    }
}

fn type_name(v: &toml::Value) -> &'static str {
    v.type_str()
}

fn kind_of(values: &[toml::Value]) -> Result<ValueKind, String> {
    let mut kinds = values.iter().map(|v| match v {
        toml::Value::Integer(_) => ValueKind::Int,
        toml::Value::Float(_) => ValueKind::Float,
        toml::Value::Boolean(_) => ValueKind::Bool,
        _ => ValueKind::Text,
    });
    let first = kinds.next().ok_or("no values")?;
    let mut kind = first;
    for (i, k) in kinds.enumerate() {
        kind = match (kind, k) {
            (a, b) if a == b => a,
            (ValueKind::Int, ValueKind::Float) | (ValueKind::Float, ValueKind::Int) => {
                ValueKind::Float
            }
            _ => {
                return Err(format!(
                    "values mix types: {} and {} (value {})",
                    type_name(&values[0]),
                    type_name(&values[i + 1]),
                    i + 1
                ))
            }
        };
    }
    if kind == ValueKind::Text {
        let t = type_name(&values[0]);
        if let Some((i, v)) = values.iter().enumerate().find(|(_, v)| type_name(v) != t) {
            return Err(format!(
                "values mix types: {t} and {} (value {i})",
                type_name(v)
            ));
        }
    }
    Ok(kind)
}

/// A number of a TOML value, if it is one.
fn number(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Integer(i) => Some(*i as f64),
        toml::Value::Float(f) => Some(*f),
        _ => None,
    }
}

/// `[set]` flattened to (dotted key, leaf value): nested tables are descended, so both
/// `"scenario.duration_s" = 20.0` and `scenario.duration_s = 20.0` work.
fn flatten_set(prefix: &str, t: &toml::Table, out: &mut Vec<(String, toml::Value)>) {
    for (k, v) in t {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            toml::Value::Table(sub) => flatten_set(&key, sub, out),
            leaf => out.push((key, leaf.clone())),
        }
    }
}

/// The values of a range `start, stop, step` (stop included when it falls on the grid).
fn range_values(
    start: &toml::Value,
    stop: &toml::Value,
    step: &toml::Value,
) -> Result<Vec<toml::Value>, String> {
    if let (toml::Value::Integer(a), toml::Value::Integer(b), toml::Value::Integer(s)) =
        (start, stop, step)
    {
        let (a, b, s) = (*a as i128, *b as i128, *s as i128);
        if s == 0 {
            return Err("`step` must not be 0".into());
        }
        if (b - a).signum() * s.signum() < 0 {
            return Err(format!(
                "empty axis: `step` {s} goes away from `stop` {b} (start {a})"
            ));
        }
        let n = (b - a) / s + 1;
        if n as u64 > MAX_AXIS_VALUES {
            return Err(format!("{n} values, more than {MAX_AXIS_VALUES}"));
        }
        return Ok((0..n)
            .map(|i| toml::Value::Integer((a + i * s) as i64))
            .collect());
    }
    let (Some(a), Some(b), Some(s)) = (number(start), number(stop), number(step)) else {
        return Err("`start`, `stop` and `step` must be numbers".into());
    };
    if !(a.is_finite() && b.is_finite() && s.is_finite()) {
        return Err("`start`, `stop` and `step` must be finite".into());
    }
    if s == 0.0 {
        return Err("`step` must not be 0".into());
    }
    let span = (b - a) / s;
    if span < -1e-9 {
        return Err(format!(
            "empty axis: `step` {s} goes away from `stop` {b} (start {a})"
        ));
    }
    // Values a + i·s (not accumulated), i = 0..=n; stop counts if within 1e-9 steps.
    let n = (span + 1e-9).floor().max(0.0);
    if n + 1.0 > MAX_AXIS_VALUES as f64 {
        return Err(format!("{} values, more than {MAX_AXIS_VALUES}", n + 1.0));
    }
    Ok((0..=(n as u64))
        .map(|i| toml::Value::Float(a + i as f64 * s))
        .collect())
}

/// `num` values from `start` to `stop` inclusive, evenly spaced (`stop` exactly last).
fn linspace_values(
    start: &toml::Value,
    stop: &toml::Value,
    num: &toml::Value,
) -> Result<Vec<toml::Value>, String> {
    let (Some(a), Some(b)) = (number(start), number(stop)) else {
        return Err("`start` and `stop` must be numbers".into());
    };
    if !(a.is_finite() && b.is_finite()) {
        return Err("`start` and `stop` must be finite".into());
    }
    let n = match num {
        toml::Value::Integer(n) if *n >= 1 && (*n as u64) <= MAX_AXIS_VALUES => *n as u64,
        toml::Value::Integer(n) if *n < 1 => {
            return Err(format!("empty axis: `num` must be >= 1, got {n}"))
        }
        other => {
            return Err(format!(
                "`num` must be a whole number in 1..={MAX_AXIS_VALUES}, got {other}"
            ))
        }
    };
    if n == 1 {
        return Ok(vec![toml::Value::Float(a)]);
    }
    let d = (b - a) / (n - 1) as f64;
    Ok((0..n)
        .map(|i| toml::Value::Float(if i == n - 1 { b } else { a + i as f64 * d }))
        .collect())
}

fn float_field(t: &toml::Table, k: &str) -> Result<Option<f64>, String> {
    match t.get(k) {
        None => Ok(None),
        Some(v) => match number(v) {
            Some(x) if x.is_finite() => Ok(Some(x)),
            _ => Err(format!("`{k}` must be a finite number, got {v}")),
        },
    }
}

/// Parses an `[[axis]]` table's values (not yet checked against the scenario).
fn axis_values(t: &toml::Table) -> Result<(AxisValues, ValueKind), String> {
    if let Some(k) = t.keys().find(|k| !AXIS_KEYS.contains(&k.as_str())) {
        return Err(format!(
            "unknown key `{k}` in [[axis]] (expected: {})",
            AXIS_KEYS.join(", ")
        ));
    }
    let has = |k: &str| t.contains_key(k);
    let forms = [
        ("values", has("values")),
        ("start/stop/step", has("step")),
        ("start/stop/num", has("num")),
        ("distribution", has("distribution")),
    ];
    let given: Vec<&str> = forms.iter().filter(|f| f.1).map(|f| f.0).collect();
    if given.len() != 1 {
        return Err(format!(
            "give exactly one of `values = [...]`, `start`/`stop`/`step`, `start`/`stop`/`num` \
             or `distribution = ...`; found {}",
            if given.is_empty() {
                "none".to_string()
            } else {
                given.join(" and ")
            }
        ));
    }
    let allowed: &[&str] = match given[0] {
        "values" => &["key", "values"],
        "start/stop/step" => &["key", "start", "stop", "step"],
        "start/stop/num" => &["key", "start", "stop", "num"],
        _ => &[
            "key",
            "distribution",
            "low",
            "high",
            "mean",
            "std",
            "choices",
        ],
    };
    if let Some(k) = t.keys().find(|k| !allowed.contains(&k.as_str())) {
        return Err(format!("`{k}` does not go with {}", given[0]));
    }
    let grid = |vals: Vec<toml::Value>| -> Result<(AxisValues, ValueKind), String> {
        if vals.is_empty() {
            return Err("empty axis: no values".into());
        }
        if vals.len() as u64 > MAX_AXIS_VALUES {
            return Err(format!(
                "{} values, more than {MAX_AXIS_VALUES}",
                vals.len()
            ));
        }
        if let Some(v) = vals
            .iter()
            .find(|v| number(v).is_some_and(|x| !x.is_finite()))
        {
            return Err(format!("values must be finite, got {v}"));
        }
        let kind = kind_of(&vals)?;
        Ok((AxisValues::Grid(vals), kind))
    };
    let need = |k: &str| t.get(k).ok_or_else(|| format!("{} needs `{k}`", given[0]));
    match given[0] {
        "values" => match &t["values"] {
            toml::Value::Array(a) => grid(a.clone()),
            other => Err(format!(
                "`values` must be an array, got {}",
                other.type_str()
            )),
        },
        "start/stop/step" => grid(range_values(need("start")?, need("stop")?, need("step")?)?),
        "start/stop/num" => grid(linspace_values(
            need("start")?,
            need("stop")?,
            need("num")?,
        )?),
        _ => {
            let name = match &t["distribution"] {
                toml::Value::String(s) => s.as_str(),
                other => {
                    return Err(format!(
                        "`distribution` must be a string, got {}",
                        other.type_str()
                    ))
                }
            };
            let only = |keys: &[&str]| -> Result<(), String> {
                match t.keys().find(|k| {
                    !["key", "distribution"].contains(&k.as_str()) && !keys.contains(&k.as_str())
                }) {
                    Some(k) => Err(format!("`{k}` does not go with distribution \"{name}\"")),
                    None => Ok(()),
                }
            };
            let bounds = |lo: Option<f64>, hi: Option<f64>| -> Result<(f64, f64), String> {
                let (Some(lo), Some(hi)) = (lo, hi) else {
                    return Err(format!("distribution \"{name}\" needs `low` and `high`"));
                };
                if lo >= hi {
                    return Err(format!(
                        "bad distribution: needs low < high, got low = {lo}, high = {hi}"
                    ));
                }
                Ok((lo, hi))
            };
            let lo = float_field(t, "low")?;
            let hi = float_field(t, "high")?;
            match name {
                "uniform" => {
                    only(&["low", "high"])?;
                    let (low, high) = bounds(lo, hi)?;
                    Ok((
                        AxisValues::Random(Distribution::Uniform { low, high }),
                        ValueKind::Float,
                    ))
                }
                "loguniform" => {
                    only(&["low", "high"])?;
                    let (low, high) = bounds(lo, hi)?;
                    if low <= 0.0 {
                        return Err(format!(
                            "bad distribution: \"loguniform\" needs 0 < low, got {low}"
                        ));
                    }
                    Ok((
                        AxisValues::Random(Distribution::LogUniform { low, high }),
                        ValueKind::Float,
                    ))
                }
                "normal" => {
                    only(&["mean", "std", "low", "high"])?;
                    let mean = float_field(t, "mean")?
                        .ok_or("distribution \"normal\" needs `mean` and `std`")?;
                    let std = float_field(t, "std")?
                        .ok_or("distribution \"normal\" needs `mean` and `std`")?;
                    if std <= 0.0 {
                        return Err(format!("bad distribution: needs std > 0, got {std}"));
                    }
                    if let (Some(l), Some(h)) = (lo, hi) {
                        if l >= h {
                            return Err(format!(
                                "bad distribution: needs low < high, got low = {l}, high = {h}"
                            ));
                        }
                    }
                    if lo.is_some_and(|l| l > mean + 6.0 * std)
                        || hi.is_some_and(|h| h < mean - 6.0 * std)
                    {
                        return Err(
                            "bad distribution: the truncation bounds leave (almost) no mass".into(),
                        );
                    }
                    Ok((
                        AxisValues::Random(Distribution::Normal {
                            mean,
                            std,
                            low: lo,
                            high: hi,
                        }),
                        ValueKind::Float,
                    ))
                }
                "integer" => {
                    only(&["low", "high"])?;
                    let int = |k: &str| match t.get(k) {
                        Some(toml::Value::Integer(i)) => Ok(*i),
                        Some(v) => Err(format!("`{k}` must be a whole number, got {v}")),
                        None => Err("distribution \"integer\" needs `low` and `high`".to_string()),
                    };
                    let (low, high) = (int("low")?, int("high")?);
                    if low > high {
                        return Err(format!(
                            "bad distribution: needs low <= high, got low = {low}, high = {high}"
                        ));
                    }
                    Ok((
                        AxisValues::Random(Distribution::Integer { low, high }),
                        ValueKind::Int,
                    ))
                }
                "choice" => {
                    only(&["choices"])?;
                    let vals = match t.get("choices") {
                        Some(toml::Value::Array(a)) if !a.is_empty() => a.clone(),
                        Some(toml::Value::Array(_)) => {
                            return Err("empty axis: `choices` is empty".into())
                        }
                        _ => return Err("distribution \"choice\" needs `choices = [...]`".into()),
                    };
                    let kind = kind_of(&vals)?;
                    Ok((AxisValues::Random(Distribution::Choice(vals)), kind))
                }
                other => Err(format!(
                    "bad distribution \"{other}\": expected \"uniform\", \"loguniform\", \
                     \"normal\", \"integer\" or \"choice\""
                )),
            }
        }
    }
}

/// The values an axis is checked with up front.
fn probe_values(axis: &Axis) -> Vec<toml::Value> {
    match &axis.values {
        AxisValues::Grid(v) => v.clone(),
        AxisValues::Random(d) => match d {
            Distribution::Uniform { low, high } | Distribution::LogUniform { low, high } => {
                vec![toml::Value::Float(*low), toml::Value::Float(*high)]
            }
            Distribution::Normal {
                mean, low, high, ..
            } => {
                let mut v = vec![toml::Value::Float(*mean)];
                v.extend(low.map(toml::Value::Float));
                v.extend(high.map(toml::Value::Float));
                v
            }
            Distribution::Integer { low, high } => {
                vec![toml::Value::Integer(*low), toml::Value::Integer(*high)]
            }
            Distribution::Choice(v) => v.clone(),
        },
    }
}

/// A value as results-table text: strings bare, everything else as inline TOML.
pub fn value_text(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

impl Campaign {
    /// Reads and validates the campaign file at `path`; its `scenario` is a scenario name
    /// (looked up as `mission run` does) or a path relative to the campaign file.
    pub fn load(path: &Path) -> Result<Self, CampaignError> {
        let origin = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| CampaignError::Io {
            file: origin.clone(),
            reason: e.to_string(),
        })?;
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        let file: CampaignFile = toml::from_str(&text).map_err(|e| CampaignError::Parse {
            file: origin.clone(),
            message: e.to_string().trim_end().to_string(),
        })?;
        let invalid = |key: &str, reason: String| CampaignError::Invalid {
            file: origin.clone(),
            key: key.to_string(),
            reason,
        };
        let arg = &file.campaign.scenario;
        let scenario_path = if arg.contains('/') || arg.ends_with(".toml") {
            let p = Path::new(arg);
            if p.is_absolute() {
                p.to_path_buf()
            } else {
                dir.join(p)
            }
        } else {
            scenario::resolve(arg).map_err(|e| invalid("campaign.scenario", e.to_string()))?
        };
        // Absolute, so the runs (and a worker elsewhere) resolve a plan path the same way.
        let scenario_path = scenario_path.canonicalize().unwrap_or(scenario_path);
        let scenario_text = std::fs::read_to_string(&scenario_path).map_err(|e| {
            invalid(
                "campaign.scenario",
                format!("{}: cannot read: {e}", scenario_path.display()),
            )
        })?;
        let sources = CampaignSources {
            campaign_text: text,
            campaign_origin: origin,
            scenario_text,
            scenario_origin: scenario_path.display().to_string(),
            scenario_dir: scenario_path
                .parent()
                .map(Path::to_path_buf)
                .unwrap_or_default(),
        };
        Self::from_sources(sources, true)
    }

    /// Builds the campaign from its texts. With `validate` every value is checked against
    /// the scenario up front (see the module header); a worker that receives sources already
    /// validated by its driver passes `false` (the structure is still checked).
    pub fn from_sources(sources: CampaignSources, validate: bool) -> Result<Self, CampaignError> {
        let origin = sources.campaign_origin.clone();
        let parse_err = |message: String| CampaignError::Parse {
            file: origin.clone(),
            message,
        };
        let invalid = |key: &str, reason: String| CampaignError::Invalid {
            file: origin.clone(),
            key: key.to_string(),
            reason,
        };
        let file: CampaignFile = toml::from_str(&sources.campaign_text)
            .map_err(|e| parse_err(e.to_string().trim_end().to_string()))?;
        let c = file.campaign;
        if c.name.is_empty()
            || !c
                .name
                .chars()
                .all(|ch| ch.is_ascii_alphanumeric() || ch == '_' || ch == '-')
        {
            return Err(invalid(
                "campaign.name",
                format!(
                    "must be non-empty ASCII letters, digits, '_' or '-', got {:?}",
                    c.name
                ),
            ));
        }
        let seed = match &c.seed {
            None => 0,
            Some(toml::Value::Integer(i)) if *i >= 0 => *i as u64,
            Some(v) => {
                return Err(invalid(
                    "campaign.seed",
                    format!("must be a whole number >= 0, got {v}"),
                ))
            }
        };
        let controllers: Vec<String> = match &c.controllers {
            None => Vec::new(),
            Some(toml::Value::String(s)) if s == "all" => {
                <Controller as clap::ValueEnum>::value_variants()
                    .iter()
                    .map(|c| c.name().to_string())
                    .collect()
            }
            Some(toml::Value::Array(a)) if !a.is_empty() => a
                .iter()
                .map(|v| match v {
                    toml::Value::String(s) => Ok(s.clone()),
                    other => Err(invalid(
                        "campaign.controllers",
                        format!("must be controller names, got {other}"),
                    )),
                })
                .collect::<Result<_, _>>()?,
            Some(toml::Value::Array(_)) => {
                return Err(invalid("campaign.controllers", "empty list".into()))
            }
            Some(v) => {
                return Err(invalid(
                    "campaign.controllers",
                    format!("must be a list of controller names or \"all\", got {v}"),
                ))
            }
        };
        let sensing: Vec<String> = match &c.sensing {
            None => Vec::new(),
            Some(toml::Value::String(s)) if s == "all" => SensingProfile::ALL
                .iter()
                .map(|p| p.name().to_string())
                .collect(),
            Some(toml::Value::Array(a)) if !a.is_empty() => a
                .iter()
                .map(|v| match v {
                    toml::Value::String(s) => Ok(s.clone()),
                    other => Err(invalid(
                        "campaign.sensing",
                        format!("must be sensing profile names, got {other}"),
                    )),
                })
                .collect::<Result<_, _>>()?,
            Some(toml::Value::Array(_)) => {
                return Err(invalid("campaign.sensing", "empty list".into()))
            }
            Some(v) => {
                return Err(invalid(
                    "campaign.sensing",
                    format!("must be a list of sensing profile names or \"all\", got {v}"),
                ))
            }
        };
        for (key, list) in [
            ("campaign.controllers", &controllers),
            ("campaign.sensing", &sensing),
        ] {
            if let Some((i, d)) = list
                .iter()
                .enumerate()
                .find(|(i, v)| list[..*i].contains(v))
            {
                return Err(invalid(key, format!("`{d}` is listed twice (entry {i})")));
            }
        }
        let (seed_list, replicates) = match &c.seeds {
            None => (None, 1),
            Some(toml::Value::Integer(n)) if *n >= 1 && (*n as u64) <= MAX_AXIS_VALUES => {
                (None, *n as u64)
            }
            Some(toml::Value::Array(a)) if !a.is_empty() => {
                let list: Vec<u64> = a
                    .iter()
                    .map(|v| match v {
                        toml::Value::Integer(i) if *i >= 0 => Ok(*i as u64),
                        other => Err(invalid(
                            "campaign.seeds",
                            format!("seeds must be whole numbers >= 0, got {other}"),
                        )),
                    })
                    .collect::<Result<_, _>>()?;
                let n = list.len() as u64;
                (Some(list), n)
            }
            Some(v) => {
                return Err(invalid(
                    "campaign.seeds",
                    format!(
                        "must be a count in 1..={MAX_AXIS_VALUES} or a non-empty list of seeds, got {v}"
                    ),
                ))
            }
        };

        // [set], then the axes.
        let mut set_pairs = Vec::new();
        flatten_set("", &file.set, &mut set_pairs);
        let mut fixed = Vec::new();
        for (k, v) in set_pairs {
            let key = KeyPath::parse(&k).map_err(|e| invalid(&format!("set.{k}"), e.reason))?;
            fixed.push((key, v));
        }
        let mut axes = Vec::new();
        for (i, t) in file.axis.iter().enumerate() {
            let key_text = match t.get("key") {
                Some(toml::Value::String(s)) => s.clone(),
                Some(v) => {
                    return Err(invalid(
                        &format!("axis[{i}].key"),
                        format!("must be a string, got {}", v.type_str()),
                    ))
                }
                None => {
                    return Err(invalid(
                        &format!("axis[{i}]"),
                        "needs `key = \"table.key\"` (a dotted path into the scenario)".into(),
                    ))
                }
            };
            let here = format!("axis[{i}] {key_text}");
            let key = KeyPath::parse(&key_text).map_err(|e| invalid(&here, e.reason))?;
            let (values, kind) = axis_values(t).map_err(|r| invalid(&here, r))?;
            axes.push(Axis { key, values, kind });
        }
        // Keys set twice, or set by the campaign itself.
        let named: Vec<(String, &KeyPath)> = fixed
            .iter()
            .map(|(k, _)| (format!("set.{k}"), k))
            .chain(
                axes.iter()
                    .enumerate()
                    .map(|(i, a)| (format!("axis[{i}] {}", a.key), &a.key)),
            )
            .collect();
        for (i, (name, key)) in named.iter().enumerate() {
            for (reserved, instead) in RESERVED {
                let r = KeyPath::parse(reserved).expect("reserved keys parse");
                if key.overlaps(&r) {
                    return Err(invalid(
                        name,
                        format!("`{reserved}` is set by the campaign: use {instead}"),
                    ));
                }
            }
            if let Some((other, _)) = named[..i].iter().find(|(_, k)| k.overlaps(key)) {
                return Err(invalid(
                    name,
                    format!("sets the same value as {other}: give each key once"),
                ));
            }
            if key.root() == "run" && key.as_str() != RATE_KEY {
                return Err(invalid(
                    name,
                    format!("the only run option a campaign sets is `{RATE_KEY}` (the control rate, Hz)"),
                ));
            }
        }
        for a in &axes {
            if a.key.as_str() == RATE_KEY && !matches!(a.kind, ValueKind::Int | ValueKind::Float) {
                return Err(invalid(
                    &format!("axis {RATE_KEY}"),
                    "the control rate must be a number (Hz)".into(),
                ));
            }
        }

        let random = axes
            .iter()
            .any(|a| matches!(a.values, AxisValues::Random(_)));
        let samples = match &c.samples {
            None if random => {
                return Err(invalid(
                    "campaign.samples",
                    "random axes need `samples = N` (Monte Carlo draws per grid point)".into(),
                ))
            }
            None => 1,
            Some(toml::Value::Integer(n)) if *n >= 1 && (*n as u64) <= MAX_AXIS_VALUES => *n as u64,
            Some(v) => {
                return Err(invalid(
                    "campaign.samples",
                    format!("must be a count in 1..={MAX_AXIS_VALUES}, got {v}"),
                ))
            }
        };
        if samples > 1 && !random {
            return Err(invalid(
                "campaign.samples",
                format!("samples = {samples} without a random axis would repeat the same runs; use `seeds` for noise realisations"),
            ));
        }

        // The base scenario with [set] applied.
        let mut base: toml::Table = toml::from_str(&sources.scenario_text).map_err(|e| {
            invalid(
                "campaign.scenario",
                format!(
                    "{}: {}",
                    sources.scenario_origin,
                    message_tail(&e.to_string())
                ),
            )
        })?;
        let mut rate_hz = inprocess::DEFAULT_RATE_HZ;
        for (k, v) in &fixed {
            if k.as_str() == RATE_KEY {
                rate_hz = number(v).ok_or_else(|| {
                    invalid(
                        &format!("set.{k}"),
                        format!("must be a number (Hz), got {v}"),
                    )
                })?;
                continue;
            }
            k.set(&mut base, v.clone())
                .map_err(|e| invalid(&format!("set.{k}"), e.reason))?;
        }
        let base_scenario = load_tree(&base, &sources.scenario_origin, &sources.scenario_dir)
            .map_err(|m| {
                invalid(
                    if fixed.is_empty() {
                        "campaign.scenario"
                    } else {
                        "set"
                    },
                    format!("the base scenario does not load: {m}"),
                )
            })?;

        let grid: Vec<(usize, u64)> = axes
            .iter()
            .enumerate()
            .filter_map(|(i, a)| match &a.values {
                AxisValues::Grid(v) => Some((i, v.len() as u64)),
                AxisValues::Random(_) => None,
            })
            .collect();
        let mut total: u64 = 1;
        for n in grid.iter().map(|g| g.1).chain([
            samples,
            sensing.len().max(1) as u64,
            replicates,
            controllers.len().max(1) as u64,
        ]) {
            total = total
                .checked_mul(n)
                .filter(|t| *t <= MAX_RUNS)
                .ok_or_else(|| invalid("axis", format!("more than {MAX_RUNS} runs")))?;
        }

        let summary = SummarySpec {
            metrics: file.summary.metrics,
            heatmap: match file.summary.heatmap {
                None => None,
                Some(v) if v.len() == 2 => Some([v[0].clone(), v[1].clone()]),
                Some(v) => {
                    return Err(invalid(
                        "summary.heatmap",
                        format!("needs two axis keys, got {}", v.len()),
                    ))
                }
            },
        };
        if let Some(h) = &summary.heatmap {
            for k in h {
                if !axes.iter().any(|a| a.key.as_str() == k) {
                    return Err(invalid(
                        "summary.heatmap",
                        format!("`{k}` is not an axis key of this campaign"),
                    ));
                }
            }
        }

        let campaign = Campaign {
            sources,
            name: c.name,
            description: c.description,
            seed,
            controllers,
            sensing,
            seed_list,
            replicates,
            samples,
            axes,
            fixed,
            summary,
            base,
            base_scenario,
            grid,
        };
        let columns = super::row::Schema::of(&campaign).map_err(|r| invalid("axis", r))?;
        for m in &campaign.summary.metrics {
            if columns.metric_columns().all(|c| c != m) {
                return Err(invalid(
                    "summary.metrics",
                    format!(
                        "`{m}` is not a metric column (`<window>.<metric>`, e.g. `{}`)",
                        columns
                            .metric_columns()
                            .next()
                            .unwrap_or("all.swing_peak_deg")
                    ),
                ));
            }
        }
        if validate {
            campaign.validate(rate_hz)?;
        }
        Ok(campaign)
    }

    /// Applies each controller, sensing profile and axis value alone to the base.
    fn validate(&self, rate_hz: f64) -> Result<(), CampaignError> {
        let invalid = |key: String, reason: String| CampaignError::Invalid {
            file: self.sources.campaign_origin.clone(),
            key,
            reason,
        };
        let try_one = |key: &KeyPath, v: &toml::Value| -> Result<(), String> {
            if key.as_str() == RATE_KEY {
                let r = number(v).ok_or("the control rate must be a number (Hz)")?;
                return check_setup(&self.base_scenario, r);
            }
            let mut t = self.base.clone();
            key.set(&mut t, v.clone()).map_err(|e| e.reason)?;
            let scn = load_tree(
                &t,
                &self.sources.scenario_origin,
                &self.sources.scenario_dir,
            )?;
            check_setup(&scn, rate_hz)
        };
        check_setup(&self.base_scenario, rate_hz).map_err(|r| {
            invalid(
                "set".into(),
                format!("the base scenario cannot be flown: {r}"),
            )
        })?;
        let ctrl_key = KeyPath::parse("scenario.controller").expect("key");
        for c in &self.controllers {
            try_one(&ctrl_key, &toml::Value::String(c.clone())).map_err(|r| {
                invalid(
                    "campaign.controllers".into(),
                    format!("`{c}` rejected by the scenario: {r}"),
                )
            })?;
        }
        let sensing_key = KeyPath::parse("scenario.sensing").expect("key");
        for s in &self.sensing {
            try_one(&sensing_key, &toml::Value::String(s.clone())).map_err(|r| {
                invalid(
                    "campaign.sensing".into(),
                    format!("`{s}` (sets `scenario.sensing`) rejected by the scenario: {r}"),
                )
            })?;
        }
        for (i, a) in self.axes.iter().enumerate() {
            for v in probe_values(a) {
                try_one(&a.key, &v).map_err(|r| {
                    invalid(
                        format!("axis[{i}] {}", a.key),
                        format!("value {v} rejected by the scenario: {r}"),
                    )
                })?;
            }
        }
        Ok(())
    }

    /// Number of runs.
    pub fn total(&self) -> u64 {
        self.grid.iter().map(|g| g.1).product::<u64>()
            * self.samples
            * self.sensing.len().max(1) as u64
            * self.replicates
            * self.controllers.len().max(1) as u64
    }

    /// Number of (grid, sample) points.
    pub fn points(&self) -> u64 {
        self.grid.iter().map(|g| g.1).product::<u64>() * self.samples
    }

    /// The base scenario with `[set]` applied.
    pub fn base_scenario(&self) -> &Scenario {
        &self.base_scenario
    }

    /// The control rate of a run whose axes hold `values`.
    fn rate_of(&self, values: &[toml::Value]) -> f64 {
        let mut rate = inprocess::DEFAULT_RATE_HZ;
        for (k, v) in &self.fixed {
            if k.as_str() == RATE_KEY {
                rate = number(v).unwrap_or(rate);
            }
        }
        for (a, v) in self.axes.iter().zip(values) {
            if a.key.as_str() == RATE_KEY {
                rate = number(v).unwrap_or(rate);
            }
        }
        rate
    }

    /// The seed of replicate `r` of sample `s`.
    pub fn seed_of(&self, sample: u64, replicate: u64) -> u64 {
        match &self.seed_list {
            Some(list) => list[replicate as usize],
            // 53 bits: exact in a double (JSON, JavaScript, spreadsheets).
            None => derive(self.seed, &[TAG_SEED, sample, replicate]) >> 11,
        }
    }

    /// Run number `index` (< [`Campaign::total`]): its coordinates and scenario.
    pub fn point(&self, index: u64) -> RunPoint {
        assert!(index < self.total(), "run {index} of {}", self.total());
        let n_ctrl = self.controllers.len().max(1) as u64;
        let n_sens = self.sensing.len().max(1) as u64;
        let mut rest = index;
        let ctrl = rest % n_ctrl;
        rest /= n_ctrl;
        let replicate = rest % self.replicates;
        rest /= self.replicates;
        let sens = rest % n_sens;
        rest /= n_sens;
        let point = rest;
        let sample = rest % self.samples;
        rest /= self.samples;
        let mut grid_idx = vec![0u64; self.grid.len()];
        for (gi, &(_, n)) in self.grid.iter().enumerate().rev() {
            grid_idx[gi] = rest % n;
            rest /= n;
        }
        let values: Vec<toml::Value> = self
            .axes
            .iter()
            .enumerate()
            .map(|(ai, a)| match &a.values {
                AxisValues::Grid(v) => {
                    let gi = self.grid.iter().position(|g| g.0 == ai).expect("grid axis");
                    v[grid_idx[gi] as usize].clone()
                }
                AxisValues::Random(d) => {
                    let key_hash = fnv1a(a.key.as_str().as_bytes());
                    let mut s = Stream::new(derive(self.seed, &[TAG_AXIS, key_hash, sample]));
                    d.sample(&mut s)
                }
            })
            .collect();
        let controller = self.controllers.get(ctrl as usize).cloned();
        let sensing = self.sensing.get(sens as usize).cloned();
        let seed = self.seed_of(sample, replicate);
        let rate_hz = self.rate_of(&values);

        let mut tree = self.base.clone();
        let mut apply = || -> Result<(), String> {
            for (a, v) in self.axes.iter().zip(&values) {
                if a.key.as_str() != RATE_KEY {
                    a.key.set(&mut tree, v.clone()).map_err(|e| e.to_string())?;
                }
            }
            let set = |tree: &mut toml::Table, k: &str, v: toml::Value| {
                KeyPath::parse(k)
                    .expect("key")
                    .set(tree, v)
                    .map_err(|e| e.to_string())
            };
            if let Some(c) = &controller {
                set(
                    &mut tree,
                    "scenario.controller",
                    toml::Value::String(c.clone()),
                )?;
            }
            if let Some(s) = &sensing {
                set(
                    &mut tree,
                    "scenario.sensing",
                    toml::Value::String(s.clone()),
                )?;
            }
            set(&mut tree, "plant.seed", toml::Value::Integer(seed as i64))?;
            Ok(())
        };
        let origin = format!("{} [run {index}]", self.sources.scenario_origin);
        let scenario = apply()
            .map_err(|e| format!("{origin}: {e}"))
            .and_then(|()| load_tree(&tree, &origin, &self.sources.scenario_dir));
        RunPoint {
            index,
            point,
            sample,
            replicate,
            seed,
            controller,
            sensing,
            values,
            rate_hz,
            scenario,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const CASE1: &str = include_str!("../../scenarios/case1.toml");

    fn campaign(text: &str) -> Result<Campaign, CampaignError> {
        Campaign::from_sources(
            CampaignSources {
                campaign_text: text.to_string(),
                campaign_origin: "test.toml".into(),
                scenario_text: CASE1.to_string(),
                scenario_origin: "case1.toml".into(),
                scenario_dir: PathBuf::new(),
            },
            true,
        )
    }

    #[test]
    fn ranges_include_stop_on_the_grid_and_are_not_accumulated() {
        let f = |a: f64, b: f64, s: f64| -> Vec<f64> {
            range_values(
                &toml::Value::Float(a),
                &toml::Value::Float(b),
                &toml::Value::Float(s),
            )
            .unwrap()
            .iter()
            .map(|v| v.as_float().unwrap())
            .collect()
        };
        // 0.3 / 0.1 = 2.9999999999999996: stop still counts; values are a + i·s.
        assert_eq!(f(0.0, 0.3, 0.1), vec![0.0, 0.1, 0.2, 0.1 * 3.0]);
        assert_eq!(f(1.0, 0.0, -0.5), vec![1.0, 0.5, 0.0]);
        assert_eq!(f(0.0, 1.0, 0.4), vec![0.0, 0.4, 0.8]);
        let i = range_values(
            &toml::Value::Integer(10),
            &toml::Value::Integer(40),
            &toml::Value::Integer(15),
        )
        .unwrap();
        assert_eq!(
            i,
            vec![
                toml::Value::Integer(10),
                toml::Value::Integer(25),
                toml::Value::Integer(40)
            ]
        );
        let l = linspace_values(
            &toml::Value::Float(0.5),
            &toml::Value::Float(2.0),
            &toml::Value::Integer(4),
        )
        .unwrap();
        assert_eq!(l.last(), Some(&toml::Value::Float(2.0)));
        assert_eq!(l.len(), 4);
    }

    #[test]
    fn runs_are_numbered_controller_innermost_and_draws_are_common_random_numbers() {
        let c = campaign(
            r#"
[campaign]
name = "t"
scenario = "case1"
seed = 9
controllers = ["adrc", "pbc"]
seeds = 2
samples = 3
[[axis]]
key = "plant.physical.payload_mass_kg"
values = [0.25, 0.5]
[[axis]]
key = "plant.physical.cable_length_m"
distribution = "uniform"
low = 0.5
high = 1.0
"#,
        )
        .unwrap();
        assert_eq!((c.total(), c.points()), (2 * 3 * 2 * 2, 6));
        // A grid value's block: 3 samples × 2 seeds × 2 controllers = 12 runs.
        let p = c.point(15); // grid 1, sample 0, replicate 1, pbc
        assert_eq!((p.point, p.sample, p.replicate), (3, 0, 1));
        assert_eq!(p.controller.as_deref(), Some("pbc"));
        assert_eq!(p.values[0], toml::Value::Float(0.5));
        // Sample 0's draw and seed are the same at both grid points and for both controllers.
        let q = c.point(1); // grid 0, sample 0, replicate 0, pbc
        let r = c.point(2); // grid 0, sample 0, replicate 1, adrc
        assert_eq!(p.values[1], q.values[1]);
        assert_eq!(p.seed, r.seed);
        assert_ne!(c.point(0).seed, c.point(2).seed, "replicates differ");
        assert_ne!(c.point(0).values[1], c.point(4).values[1], "samples differ");
        // The scenario flown carries every override, bit for bit.
        let scn = p.scenario.as_ref().unwrap();
        let drawn = p.values[1].as_float().unwrap();
        assert_eq!(
            scn.plant.config.physical.cable_length_m.to_bits(),
            drawn.to_bits()
        );
        assert_eq!(scn.plant.config.physical.payload_mass_kg, 0.5);
        assert_eq!(scn.plant.config.seed, p.seed);
        assert_eq!(scn.meta.controller, Controller::Pbc);
    }

    #[test]
    fn a_campaign_is_rebuilt_identically_from_its_sources() {
        let text = "[campaign]\nname = \"t\"\nscenario = \"case1\"\nseed = 4\nsamples = 2\n\
                    [[axis]]\nkey = \"params.ADRC_KP_X\"\ndistribution = \"normal\"\nmean = 2.0\nstd = 0.3\n";
        let a = campaign(text).unwrap();
        let b = Campaign::from_sources(a.sources.clone(), false).unwrap();
        for i in 0..a.total() {
            assert_eq!(a.point(i).values, b.point(i).values);
            assert_eq!(a.point(i).seed, b.point(i).seed);
        }
        assert_eq!(a.sources.hash(), b.sources.hash());
    }

    #[test]
    fn toml_messages_lose_the_generated_snippet() {
        let m = "case1.toml: TOML parse error at line 20, column 1\n   |\n20 | payload_mas_kg = 0.5\n   | ^^^^\nunknown field `payload_mas_kg`";
        assert_eq!(
            message_tail(m),
            "case1.toml: unknown field `payload_mas_kg`"
        );
    }
}
