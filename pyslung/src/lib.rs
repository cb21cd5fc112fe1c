//! # pyslung — slung-sitl's sweep runner as a Python module (for Ray)
//!
//! Input: a campaign as a JSON job (its texts, from [`load_campaign`], so a worker on any
//! machine rebuilds exactly the same runs) and run numbers. Output: results rows, as the
//! exact CSV records `mission sweep` writes ([`run_points_csv`]) or as JSON objects
//! ([`run_point`]); and [`Results`], the results directory (append, resume, finish:
//! `results.csv`, `results.parquet`, `summary.html`) written by the same code as
//! `mission sweep`. Everything crossing the boundary is plain `str`, `int` and `list`
//! (Ray pickles task arguments and results; pyo3 classes are not picklable): only the
//! driver holds a [`Results`].
//!
//! The runs release the GIL (`Python::detach`): several Python threads can run in
//! parallel, and a Ray worker's other threads (heartbeats, object transfers) keep going.
//! A panic inside a run is a row with status `panic` (as in `mission sweep`), never a
//! Python exception; a bad campaign is a `ValueError` naming the file and the key.
//!
//! ```python
//! import pyslung
//! job = pyslung.load_campaign("mission/sweeps/case1_mass_swing.toml")
//! info = json.loads(pyslung.campaign_info(job))        # name, total runs, columns
//! row = json.loads(pyslung.run_point(job, 0))          # {column: value}
//! lines = pyslung.run_points_csv(job, [0, 1, 2])       # results.csv records
//! ```

use std::collections::HashMap;
use std::path::Path;
use std::sync::{Arc, Mutex};

use mission::sweep::results::{ResultsDir, Shard};
use mission::sweep::{Loaded, SweepError};
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;

fn to_py(e: SweepError) -> PyErr {
    match e {
        SweepError::Campaign(_)
        | SweepError::Exists { .. }
        | SweepError::Mismatch { .. }
        | SweepError::Job(_) => PyValueError::new_err(e.to_string()),
        SweepError::Io { .. } => PyOSError::new_err(e.to_string()),
        SweepError::Results { .. } => PyRuntimeError::new_err(e.to_string()),
    }
}

/// Parsed jobs by (hash, length) of their text.
type JobCache = HashMap<(u64, usize), Arc<Loaded>>;

/// Jobs parsed in this process (a Ray worker runs many batches of one campaign: parse it
/// once).
static JOBS: Mutex<Option<JobCache>> = Mutex::new(None);

/// Most jobs kept parsed per process.
const MAX_CACHED_JOBS: usize = 8;

fn job(text: &str) -> Result<Arc<Loaded>, SweepError> {
    let key = (mission::sweep::random::fnv1a(text.as_bytes()), text.len());
    let mut guard = JOBS.lock().unwrap_or_else(|p| p.into_inner());
    let cache = guard.get_or_insert_with(HashMap::new);
    if let Some(l) = cache.get(&key) {
        return Ok(l.clone());
    }
    let l = Arc::new(Loaded::from_job(text)?);
    if cache.len() >= MAX_CACHED_JOBS {
        cache.clear();
    }
    cache.insert(key, l.clone());
    Ok(l)
}

/// Reads and validates the campaign file at `path`; returns the campaign as a JSON job
/// (its texts). Raises ValueError naming the file and the key when it is wrong.
#[pyfunction]
fn load_campaign(py: Python<'_>, path: &str) -> PyResult<String> {
    let path = path.to_string();
    py.detach(move || mission::sweep::load(Path::new(&path)).map(|l| l.job_json()))
        .map_err(to_py)
}

/// The campaign's name, run and point counts, columns and CSV header, as JSON.
#[pyfunction]
fn campaign_info(job_json: &str) -> PyResult<String> {
    let l = job(job_json).map_err(to_py)?;
    let c = &l.campaign;
    Ok(serde_json::json!({
        "name": c.name,
        "total": c.total(),
        "points": c.points(),
        "columns": l.schema.columns.iter().map(|c| c.name.clone()).collect::<Vec<_>>(),
        "header": l.schema.header(),
    })
    .to_string())
}

/// Runs run `index` of the campaign (GIL released); returns its row as a JSON object.
#[pyfunction]
fn run_point(py: Python<'_>, job_json: &str, index: u64) -> PyResult<String> {
    let l = job(job_json).map_err(to_py)?;
    py.detach(move || l.run(index, None).map(|r| r.to_json(&l.schema).to_string()))
        .map_err(to_py)
}

/// Runs the given runs one after the other (GIL released); returns their rows as the
/// exact `results.csv` records `mission sweep` writes (no line ends), in the same order.
#[pyfunction]
fn run_points_csv(py: Python<'_>, job_json: &str, indices: Vec<u64>) -> PyResult<Vec<String>> {
    let l = job(job_json).map_err(to_py)?;
    py.detach(move || {
        indices
            .iter()
            .map(|&i| l.run(i, None).map(|r| r.to_csv()))
            .collect::<Result<Vec<_>, _>>()
    })
    .map_err(to_py)
}

/// Rows (CSV records) with status `error` and `reason` for runs whose task was lost (a
/// worker that died, a node that left).
#[pyfunction]
fn lost_rows_csv(job_json: &str, indices: Vec<u64>, reason: &str) -> PyResult<Vec<String>> {
    let l = job(job_json).map_err(to_py)?;
    Ok(indices
        .iter()
        .map(|&i| l.lost_row(i, reason).to_csv())
        .collect())
}

/// The results directory of a sweep (the driver's side): as `mission sweep --out DIR`.
#[pyclass(module = "pyslung")]
struct Results {
    loaded: Arc<Loaded>,
    dir: Option<ResultsDir>,
}

impl Results {
    fn open(&mut self) -> PyResult<&mut ResultsDir> {
        self.dir
            .as_mut()
            .ok_or_else(|| PyRuntimeError::new_err("the results directory is finished"))
    }
}

#[pymethods]
impl Results {
    /// Opens `out_dir` for shard `shard_index` of `shard_count` of the campaign: new
    /// (refused if it already holds results), or resumed with `resume=True`.
    #[new]
    #[pyo3(signature = (out_dir, job_json, shard_index = 0, shard_count = 1, resume = false))]
    fn new(
        out_dir: &str,
        job_json: &str,
        shard_index: u64,
        shard_count: u64,
        resume: bool,
    ) -> PyResult<Self> {
        if shard_count == 0 || shard_index >= shard_count {
            return Err(PyValueError::new_err(format!(
                "shard {shard_index}/{shard_count}: needs 0 <= index < count"
            )));
        }
        let loaded = job(job_json).map_err(to_py)?;
        let shard = Shard {
            index: shard_index,
            count: shard_count,
        };
        let dir = ResultsDir::open(
            Path::new(out_dir),
            &loaded.campaign,
            &loaded.schema,
            shard,
            resume,
        )
        .map_err(to_py)?;
        Ok(Results {
            loaded,
            dir: Some(dir),
        })
    }

    /// The shard's runs not yet written, ascending.
    fn pending(&mut self) -> PyResult<Vec<u64>> {
        Ok(self.open()?.pending())
    }

    /// Rows written so far.
    fn done(&mut self) -> PyResult<u64> {
        Ok(self.open()?.done())
    }

    /// Runs of the shard.
    fn shard_runs(&mut self) -> PyResult<u64> {
        Ok(self.open()?.shard_runs())
    }

    /// Rows found when resuming, and whether a last line cut short was dropped.
    fn resumed(&mut self) -> PyResult<(u64, bool)> {
        let d = self.open()?;
        Ok((d.resumed_rows(), d.dropped_partial()))
    }

    /// Appends rows (CSV records from `run_points_csv`), each handed to the OS at once.
    fn append(&mut self, lines: Vec<String>) -> PyResult<()> {
        let d = self.open()?;
        for l in &lines {
            d.append_line(l).map_err(to_py)?;
        }
        Ok(())
    }

    /// Rewrites results.csv in run order, writes results.parquet and summary.html; returns
    /// {"rows", "expected", "statuses": [[status, count], ...]} as JSON.
    fn finish(&mut self, py: Python<'_>) -> PyResult<String> {
        let d = self
            .dir
            .take()
            .ok_or_else(|| PyRuntimeError::new_err("the results directory is finished"))?;
        let loaded = self.loaded.clone();
        let f = py
            .detach(move || d.finish(&loaded.campaign))
            .map_err(to_py)?;
        Ok(serde_json::json!({
            "rows": f.rows,
            "expected": f.expected,
            "statuses": f.statuses,
        })
        .to_string())
    }
}

/// The version of the slung-sitl workspace this module was built from.
#[pyfunction]
fn version() -> &'static str {
    env!("CARGO_PKG_VERSION")
}

/// The Python module.
#[pymodule]
mod pyslung {
    #[pymodule_export]
    use super::{
        campaign_info, load_campaign, lost_rows_csv, run_point, run_points_csv, version, Results,
    };
}
