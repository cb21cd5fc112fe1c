//! # sweep — parameter sweeps and Monte Carlo campaigns (`mission sweep`)
//!
//! Input: a campaign file (TOML; examples and a walk-through in `mission/sweeps/`). Output:
//! a results directory with `results.csv`, `results.parquet` (one row per run: coordinates,
//! seed, controller, sensing, status, error, every metric of every window) and
//! `summary.html` (tables and plots), see [`results`], [`row`] and [`summary`].
//!
//! ## Campaign file
//! ```toml
//! [campaign]
//! name = "mass_swing"            # results go to out/sweep-<name> by default
//! description = "..."            # optional, shown in the summary
//! scenario = "case1"             # base scenario: a name (as `mission run`) or a path
//!                                # relative to this file
//! seed = 2026                    # campaign seed (random axes, derived run seeds); default 0
//! controllers = ["adrc", "pbc"]  # or "all"; default: the scenario's controller
//! sensing = ["ideal", "mocap"]   # optional, or "all": sets `[scenario] sensing` per run
//! seeds = 3                      # runs per point with different seeds (plant.seed), or a
//!                                # list of seeds: [1, 2, 3]; default 1
//! samples = 20                   # Monte Carlo draws per grid point (random axes only)
//!
//! [set]                          # fixed overrides applied to every run
//! "scenario.duration_s" = 20.0
//! "run.rate_hz" = 500            # the control rate (`mission run --rate`); default 250
//!
//! [[axis]]                       # a grid of values
//! key = "plant.physical.payload_mass_kg"
//! values = [0.25, 0.5, 1.0]
//!
//! [[axis]]                       # a range: start + i·step up to stop (included on the grid)
//! key = "initial.swing_deg[1]"
//! start = 10
//! stop = 40
//! step = 10
//!
//! [[axis]]                       # evenly spaced: num values from start to stop
//! key = "params.ADRC_KP_X"
//! start = 0.5
//! stop = 2.0
//! num = 4
//!
//! [[axis]]                       # random: one draw per sample
//! key = "plant.physical.cable_length_m"
//! distribution = "uniform"       # uniform (low, high) | loguniform (low, high) |
//! low = 0.5                      # normal (mean, std, optional low/high truncation) |
//! high = 1.5                     # integer (low, high inclusive) | choice (choices = [...])
//!
//! [summary]                      # optional
//! metrics = ["all.swing_settle_2deg_s", "all.x_peak_err_m"]   # plotted metrics
//! heatmap = ["plant.physical.payload_mass_kg", "initial.swing_deg[1]"]
//! ```
//! An axis `key` is any dotted path into the scenario TOML (`plant.…`, `params.…`,
//! `initial.…`, `scenario.…`, `setpoint.…`, `metrics.window[i].…`; an `[i]` index sets one
//! array element, see [`overrides`]), or `run.rate_hz`. The values' TOML types must be
//! those the scenario expects. Runs, their numbering, shards and seeds: see [`campaign`].
//! Everything is validated before the first run: see [`campaign`] ("Validation").
//!
//! ## Modules
//! [`cli`] (`mission sweep`), [`campaign`] (file → numbered runs), [`overrides`] (dotted keys), [`random`] (seeds and
//! distributions), [`execute`] (one run → one row, panics caught), [`row`] (columns, CSV),
//! [`results`] (the directory: append, resume, finish, merge), [`parquet_file`],
//! [`summary`] and [`charts`] (`summary.html`), [`local`] (threads and progress bar). The
//! Python package `pyslung` (crate `pyslung/`) exposes the same campaign and runner to
//! `tools/ray_sweep.py`, which fans the runs out as Ray tasks.

pub mod campaign;
pub mod charts;
pub mod cli;
pub mod execute;
pub mod local;
pub mod overrides;
pub mod parquet_file;
pub mod random;
pub mod results;
pub mod row;
pub mod summary;

use std::path::Path;

pub use campaign::{Campaign, CampaignError, CampaignSources};
pub use results::{ResultsDir, Shard};
pub use row::{Row, Schema};

/// A sweep that cannot go on.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// The campaign file is wrong.
    #[error(transparent)]
    Campaign(#[from] CampaignError),
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// The output directory already holds results (and `--resume` was not given).
    #[error(
        "{dir} already holds sweep results: continue them with --resume, or choose another --out"
    )]
    Exists {
        /// The directory.
        dir: String,
    },
    /// The directory holds results that do not belong to this campaign or shard.
    #[error("{dir}: {reason}")]
    Mismatch {
        /// The directory.
        dir: String,
        /// What differs.
        reason: String,
    },
    /// A results file is malformed.
    #[error("{file}: line {line}: {reason}")]
    Results {
        /// The file.
        file: String,
        /// 1-based line (0: not from a file).
        line: usize,
        /// What is wrong.
        reason: String,
    },
    /// A serialised campaign (a Ray job) is malformed.
    #[error("campaign job: {0}")]
    Job(String),
}

/// A loaded campaign and its results schema.
#[derive(Debug, Clone)]
pub struct Loaded {
    /// The campaign.
    pub campaign: Campaign,
    /// Its columns.
    pub schema: Schema,
}

/// Reads and validates a campaign file.
pub fn load(path: &Path) -> Result<Loaded, SweepError> {
    let campaign = Campaign::load(path)?;
    let schema = Schema::of(&campaign).map_err(|reason| CampaignError::Invalid {
        file: path.display().to_string(),
        key: "axis".into(),
        reason,
    })?;
    Ok(Loaded { campaign, schema })
}

impl Loaded {
    /// The campaign as a self-contained JSON job: its texts, so a worker on another
    /// machine rebuilds exactly the same runs ([`Loaded::from_job`]).
    pub fn job_json(&self) -> String {
        serde_json::to_string(&self.campaign.sources).expect("strings serialise")
    }

    /// Rebuilds a campaign from [`Loaded::job_json`] (structure checked, values trusted:
    /// the driver validated them).
    pub fn from_job(json: &str) -> Result<Loaded, SweepError> {
        let sources: CampaignSources =
            serde_json::from_str(json).map_err(|e| SweepError::Job(e.to_string()))?;
        let campaign = Campaign::from_sources(sources, false)?;
        let schema = Schema::of(&campaign).map_err(SweepError::Job)?;
        Ok(Loaded { campaign, schema })
    }

    /// Run `index`'s row (see [`execute::run_row`]).
    pub fn run(&self, index: u64, traces: Option<&Path>) -> Result<Row, SweepError> {
        if index >= self.campaign.total() {
            return Err(SweepError::Job(format!(
                "run {index} does not exist: the campaign has {} runs",
                self.campaign.total()
            )));
        }
        Ok(execute::run_row(
            &self.campaign,
            &self.schema,
            index,
            traces,
        ))
    }

    /// The row of run `index` when its task was lost (status `error`, the reason).
    pub fn lost_row(&self, index: u64, reason: &str) -> Row {
        execute::failed_row(
            &self.campaign,
            &self.schema,
            index,
            execute::status::ERROR,
            reason,
        )
    }
}
