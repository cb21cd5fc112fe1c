//! # One run of a campaign → one results row
//!
//! Input: a [`Campaign`], its [`Schema`] and a run number. Output: the run's [`Row`] (see
//! `row` for the columns), whatever happens: a scenario the parser refuses, a runner that
//! refuses to start, a plant that diverges or a plan that does not finish are rows with
//! their status and message; a panic inside the runner (a bug) is caught here as a last
//! resort and becomes a row with status `panic` and the panic's message and location.
//!
//! The row depends on the campaign and the run number only (never on the thread, the job
//! count or the machine's load): the same number gives the same row, bit for bit, in
//! `mission sweep` on any number of jobs or shards and in a Ray task.
//!
//! With a traces directory, the run's `trace.csv`, `metrics.json`, `params.json` and
//! `report.html` go to `DIR/run-<index>/` (as `mission run` writes them); writing them is
//! most of a single run's wall time, which is why a sweep skips them by default.

use std::cell::{Cell, RefCell};
use std::panic::{self, AssertUnwindSafe};
use std::path::Path;
use std::sync::Once;

use super::campaign::{Campaign, RunPoint};
use super::row::{one_line, Row, Schema, Value, ID_COLUMNS};
use crate::inprocess::{self, RunOptions, RunOutput};

thread_local! {
    /// True while this thread runs a guarded closure: its panic messages are captured.
    static GUARDED: Cell<bool> = const { Cell::new(false) };
    /// The last captured panic message (with its location).
    static CAPTURED: RefCell<Option<String>> = const { RefCell::new(None) };
}

static HOOK: Once = Once::new();

/// Installs (once) a panic hook that captures the message of a guarded panic instead of
/// printing it (a sweep turns it into a row); other panics go to the previous hook.
fn install_hook() {
    HOOK.call_once(|| {
        let previous = panic::take_hook();
        panic::set_hook(Box::new(move |info| {
            if GUARDED.with(Cell::get) {
                CAPTURED.with(|c| *c.borrow_mut() = Some(info.to_string()));
            } else {
                previous(info);
            }
        }));
    });
}

/// Runs `f`, turning a panic into `Err(message with location)`.
pub fn guarded<T>(f: impl FnOnce() -> T) -> Result<T, String> {
    install_hook();
    let was = GUARDED.with(|g| g.replace(true));
    let r = panic::catch_unwind(AssertUnwindSafe(f));
    GUARDED.with(|g| g.set(was));
    r.map_err(|payload| {
        CAPTURED.with(|c| c.borrow_mut().take()).unwrap_or_else(|| {
            payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "panic with a non-text payload".into())
        })
    })
}

/// Status values of the `status` column.
pub mod status {
    /// Ran to the end.
    pub const OK: &str = "ok";
    /// The plant state went non-finite or singular; the run stopped.
    pub const DIVERGED: &str = "diverged";
    /// A plan flight did not finish (land and disarm) within the scenario's duration.
    pub const INCOMPLETE: &str = "incomplete";
    /// The run could not be set up (the scenario or the runner refused it).
    pub const ERROR: &str = "error";
    /// The runner panicked (a bug); caught so the sweep goes on.
    pub const PANIC: &str = "panic";
}

/// What a flown run gave.
struct Flown {
    output: RunOutput,
    status: &'static str,
    note: Option<String>,
}

fn fly(p: &RunPoint) -> Result<Flown, String> {
    let scn = p.scenario.as_ref().map_err(Clone::clone)?;
    let opt = RunOptions {
        rate_hz: Some(p.rate_hz),
        ..RunOptions::default()
    };
    let stopped = |o: &RunOutput| {
        o.stopped_at_s
            .map(|t| format!("the plant stopped at t = {t} s (non-finite or singular state)"))
    };
    if scn.plan.is_some() {
        let r = crate::plan_run::run_plan(scn, &opt).map_err(|e| e.to_string())?;
        if let Some(n) = stopped(&r.output) {
            return Ok(Flown {
                output: r.output,
                status: status::DIVERGED,
                note: Some(n),
            });
        }
        let (st, note) = if r.completed {
            (status::OK, None)
        } else {
            (
                status::INCOMPLETE,
                Some(format!(
                    "the plan did not finish within {} s of simulated time (mission items reached {:?})",
                    scn.meta.duration_s, r.items_reached
                )),
            )
        };
        Ok(Flown {
            output: r.output,
            status: st,
            note,
        })
    } else {
        let o = inprocess::run(scn, &opt).map_err(|e| e.to_string())?;
        let note = stopped(&o);
        Ok(Flown {
            status: if note.is_some() {
                status::DIVERGED
            } else {
                status::OK
            },
            output: o,
            note,
        })
    }
}

/// The identifying and axis cells of a run.
fn coordinate_cells(c: &Campaign, schema: &Schema, p: &RunPoint) -> Vec<Value> {
    let controller = p
        .controller
        .clone()
        .unwrap_or_else(|| c.base_scenario().meta.controller.name().to_string());
    let mut cells = vec![
        Value::Int(p.index as i64),
        Value::Int(p.point as i64),
        Value::text(controller),
        // Asked for, else the base scenario's (the campaign's `sensing` is the only source
        // of `scenario.sensing`), else the in-process default.
        Value::text(p.sensing.clone().unwrap_or_else(|| {
            c.base_scenario()
                .meta
                .sensing
                .unwrap_or_default()
                .name()
                .to_string()
        })),
        Value::Int(p.sample as i64),
        Value::Int(p.replicate as i64),
        Value::Int(p.seed as i64),
    ];
    debug_assert_eq!(cells.len(), ID_COLUMNS.len());
    for (col, v) in schema.axis_columns().iter().zip(&p.values) {
        cells.push(Value::of_toml(v, col.kind));
    }
    cells
}

/// The metric cells of `output`, schema order (null where a window or value is missing).
fn metric_cells(schema: &Schema, output: Option<&RunOutput>) -> Vec<Value> {
    let mut cells = Vec::with_capacity(schema.windows.len() * schema.fields.len());
    for w in &schema.windows {
        let json = output
            .and_then(|o| o.metrics.windows.iter().find(|m| &m.name == w))
            .and_then(|m| serde_json::to_value(m).ok());
        for f in &schema.fields {
            let v = json
                .as_ref()
                .and_then(|j| j.get(f))
                .and_then(serde_json::Value::as_f64)
                .map_or(Value::Null, Value::Float);
            cells.push(v);
        }
    }
    cells
}

/// A row from its parts.
fn assemble(
    mut cells: Vec<Value>,
    schema: &Schema,
    rate_hz: f64,
    flown: Option<&Flown>,
    status: &str,
    error: Option<String>,
) -> Row {
    let out = flown.map(|f| &f.output);
    cells.push(Value::Float(rate_hz));
    cells.push(out.map_or(Value::Null, |o| Value::text(o.spec.model.name())));
    cells.push(Value::text(status));
    cells.push(Value::text(error.map(|e| one_line(&e)).unwrap_or_default()));
    cells.push(
        out.and_then(|o| o.stopped_at_s)
            .map_or(Value::Null, Value::Float),
    );
    cells.extend(metric_cells(schema, out));
    debug_assert_eq!(cells.len(), schema.columns.len());
    Row(cells)
}

fn compute(c: &Campaign, schema: &Schema, index: u64, traces: Option<&Path>) -> Row {
    let p = c.point(index);
    let cells = coordinate_cells(c, schema, &p);
    match fly(&p) {
        Err(e) => assemble(cells, schema, p.rate_hz, None, status::ERROR, Some(e)),
        Ok(f) => {
            let mut note = f.note.clone();
            if let Some(dir) = traces {
                let d = dir.join(format!("run-{index:06}"));
                if let Err(e) = f.output.write_dir(&d) {
                    let msg = format!("trace not written to {}: {e}", d.display());
                    note = Some(match note {
                        Some(n) => format!("{n}; {msg}"),
                        None => msg,
                    });
                }
            }
            assemble(cells, schema, p.rate_hz, Some(&f), f.status, note)
        }
    }
}

/// Run `index` of `c` → its row (never panics; see the module header). With `traces`, the
/// run's files go to `traces/run-<index>/`.
pub fn run_row(c: &Campaign, schema: &Schema, index: u64, traces: Option<&Path>) -> Row {
    match guarded(|| compute(c, schema, index, traces)) {
        Ok(row) => row,
        Err(msg) => panic_row(c, schema, index, &msg),
    }
}

/// The row of a run that panicked (or whose task was lost): coordinates if they can be
/// computed, the status and the message.
pub fn failed_row(c: &Campaign, schema: &Schema, index: u64, status: &str, msg: &str) -> Row {
    let (cells, rate) = match guarded(|| {
        let p = c.point(index);
        (coordinate_cells(c, schema, &p), p.rate_hz)
    }) {
        Ok(x) => x,
        Err(_) => {
            let mut v = vec![Value::Int(index as i64)];
            v.resize(ID_COLUMNS.len() + schema.n_axes, Value::Null);
            (v, f64::NAN)
        }
    };
    let mut row = assemble(cells, schema, rate, None, status, Some(msg.to_string()));
    if rate.is_nan() {
        row.0[ID_COLUMNS.len() + schema.n_axes] = Value::Null;
    }
    row
}

fn panic_row(c: &Campaign, schema: &Schema, index: u64, msg: &str) -> Row {
    failed_row(
        c,
        schema,
        index,
        status::PANIC,
        &format!("the runner panicked (a bug, please report it): {msg}"),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_guarded_panic_is_a_message_with_its_location() {
        let r: Result<(), String> = guarded(|| panic!("boom {}", 42));
        let m = r.unwrap_err();
        assert!(m.contains("boom 42") && m.contains("execute.rs"), "{m}");
        assert_eq!(guarded(|| 7), Ok(7));
    }
}
