//! # Targets: the file readers (scenario TOML, plant TOML, QGC `.plan`, `QGC WPL 110`,
//! `.params`)
//!
//! Input: the shipped files and test files with text mutations (numbers replaced by
//! hostile ones — NaN, infinities, overflowing integers, negatives —, lines deleted,
//! duplicated or swapped, identifiers exchanged, random text inserted, truncation) and raw
//! random text. Invariants: no panic; a file that is accepted is valid (its own
//! validation passes), and writing it back and reading it again gives the same value
//! (plant TOML, `.plan`, WPL); a `.params` file accepted holds only values their
//! definitions accept, and importing a refused file changes no parameter.

use crate::{run, Budget, Progress, Report};
use autopilot::gcs::persist;
use autopilot::params::ParamRegistry;
use mission::plan::Plan;
use mission::scenario::Scenario;
use proptest::collection::vec;
use proptest::prelude::*;
use sim_bridge::params::PlantConfig;

/// One text mutation.
#[derive(Debug, Clone)]
pub enum Edit {
    /// Replace the k-th number with a hostile one.
    Number(usize, &'static str),
    /// Delete line k.
    DeleteLine(usize),
    /// Duplicate line k.
    DuplicateLine(usize),
    /// Swap lines a and b.
    SwapLines(usize, usize),
    /// Replace the k-th identifier with the j-th.
    Word(usize, usize),
    /// Insert text at a byte position (moved to a char boundary).
    Insert(usize, String),
    /// Cut at a byte position.
    Truncate(usize),
}

const HOSTILE_NUMBERS: &[&str] = &[
    "nan",
    "inf",
    "-inf",
    "NaN",
    "1e309",
    "-1e309",
    "-1",
    "0",
    "-0",
    "1e-320",
    "99999999999999999999",
    "4294967296",
    "-9223372036854775809",
    "18446744073709551616",
    "1e18",
    "0.0",
    "65536",
    "256",
    "-2147483649",
    "3.4e38",
    "1",
    "\"1\"",
    "[]",
    "{}",
    "true",
    "null",
    "0x10",
    "1_000",
];

fn edit() -> impl Strategy<Value = Edit> {
    (
        (0u32..15, any::<usize>(), any::<usize>()),
        0usize..HOSTILE_NUMBERS.len(),
        prop_oneof![".{0,12}", "[\\[\\]{}=,:\"\t\n#-]{1,4}"],
    )
        .prop_map(|((k, a, b), n, text)| match k {
            0..=5 => Edit::Number(a, HOSTILE_NUMBERS[n]),
            6 | 7 => Edit::DeleteLine(a),
            8 => Edit::DuplicateLine(a),
            9 => Edit::SwapLines(a, b),
            10 | 11 => Edit::Word(a, b),
            12 | 13 => Edit::Insert(a, text),
            _ => Edit::Truncate(a),
        })
}

/// Byte spans of numbers and of identifiers in `text`.
fn spans(text: &str, number: bool) -> Vec<(usize, usize)> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let is = |c: u8| {
            if number {
                c.is_ascii_digit() || c == b'.' || c == b'-' || c == b'e' || c == b'E' || c == b'+'
            } else {
                c.is_ascii_alphanumeric() || c == b'_'
            }
        };
        let starts = if number {
            b[i].is_ascii_digit() || b[i] == b'-'
        } else {
            b[i].is_ascii_alphabetic()
        };
        if starts {
            let s = i;
            while i < b.len() && is(b[i]) {
                i += 1;
            }
            out.push((s, i));
        } else {
            i += 1;
        }
    }
    out
}

fn boundary(text: &str, mut p: usize) -> usize {
    p %= text.len() + 1;
    while !text.is_char_boundary(p) {
        p -= 1;
    }
    p
}

/// Apply the edits to `seed`.
pub fn mutate(seed: &str, edits: &[Edit]) -> String {
    let mut t = seed.to_string();
    for e in edits {
        match e {
            Edit::Number(k, n) => {
                let s = spans(&t, true);
                if !s.is_empty() {
                    let (a, b) = s[k % s.len()];
                    t.replace_range(a..b, n);
                }
            }
            Edit::Word(k, j) => {
                let s = spans(&t, false);
                if !s.is_empty() {
                    let (a, b) = s[k % s.len()];
                    let (c, d) = s[j % s.len()];
                    let w = t[c..d].to_string();
                    t.replace_range(a..b, &w);
                }
            }
            Edit::DeleteLine(k) | Edit::DuplicateLine(k) | Edit::SwapLines(k, _) => {
                let mut lines: Vec<String> = t.lines().map(str::to_string).collect();
                if lines.is_empty() {
                    continue;
                }
                let n = lines.len();
                match e {
                    Edit::DeleteLine(_) => {
                        lines.remove(k % n);
                    }
                    Edit::DuplicateLine(_) => {
                        let l = lines[k % n].clone();
                        lines.insert(k % n, l);
                    }
                    Edit::SwapLines(_, b) => lines.swap(k % n, b % n),
                    _ => {}
                }
                t = lines.join("\n");
            }
            Edit::Insert(p, s) => {
                let p = boundary(&t, *p);
                t.insert_str(p, s);
            }
            Edit::Truncate(p) => {
                let p = boundary(&t, *p);
                t.truncate(p);
            }
        }
    }
    t
}

/// A seed file mutated, or random text.
fn text(seeds: Vec<String>) -> impl Strategy<Value = String> {
    (
        0u32..10,
        proptest::sample::select(seeds),
        vec(edit(), 0..5),
        vec(any::<u8>(), 0..200),
    )
        .prop_map(|(k, s, e, raw)| match k {
            0..=7 => mutate(&s, &e),
            // Random text: valid UTF-8 from random bytes (the readers take &str).
            _ => String::from_utf8_lossy(&raw).into_owned(),
        })
}

fn repo_file(rel: &str) -> Option<String> {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    std::fs::read_to_string(root.join(rel)).ok()
}

fn files_in(dir: &str, ext: &[&str]) -> Vec<String> {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(dir);
    let mut out: Vec<String> = std::fs::read_dir(root)
        .map(|d| {
            d.filter_map(Result::ok)
                .map(|e| e.path())
                .filter(|p| {
                    p.extension()
                        .and_then(|x| x.to_str())
                        .is_some_and(|x| ext.contains(&x))
                })
                .filter_map(|p| std::fs::read_to_string(p).ok())
                .collect()
        })
        .unwrap_or_default();
    out.sort();
    out
}

/// Scenario TOML (mission/scenarios).
pub fn scenario(budget: &Budget, progress: &Progress) -> Report {
    let mut seeds = files_in("mission/scenarios", &["toml"]);
    seeds.push(String::new());
    let origin =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../mission/scenarios/fuzz.toml");
    let origin = origin.display().to_string();
    run("scenario_toml", budget, progress, text(seeds), move |t| {
        let _ = Scenario::from_toml_str(t, &origin);
        Ok(())
    })
}

/// Plant TOML (sim_bridge's `--params`).
pub fn plant(budget: &Budget, progress: &Progress) -> Report {
    let default = PlantConfig::default().to_toml_string().unwrap_or_default();
    let mut seeds = vec![default];
    // The scenarios' [plant] tables are plant configurations too.
    for s in files_in("mission/scenarios", &["toml"]) {
        if let Ok(v) = s.parse::<toml::Table>() {
            if let Some(p) = v.get("plant") {
                seeds.push(toml::to_string(p).unwrap_or_default());
            }
        }
    }
    run("plant_toml", budget, progress, text(seeds), |t| {
        let Ok(cfg) = PlantConfig::from_toml_str(t, "fuzz.toml") else {
            return Ok(());
        };
        cfg.validate()
            .map_err(|e| format!("accepted but invalid: {e}"))?;
        let again = cfg
            .to_toml_string()
            .map_err(|e| format!("cannot write back: {e}"))?;
        let back = PlantConfig::from_toml_str(&again, "again.toml")
            .map_err(|e| format!("written back, refused: {e}"))?;
        if back != cfg {
            return Err("written and read back differs".into());
        }
        Ok(())
    })
}

fn plan_target(
    name: &'static str,
    budget: &Budget,
    progress: &Progress,
    ext: &'static str,
) -> Report {
    let mut seeds = files_in("mission/plans", &[ext]);
    seeds.extend(files_in("mission/tests/data/plans", &[ext]));
    run(name, budget, progress, text(seeds), |t| {
        let Ok(plan) = Plan::parse(t) else {
            return Ok(());
        };
        plan.validate()
            .map_err(|e| format!("accepted but invalid: {e}"))?;
        let written = match Plan::detect_format(t) {
            mission::plan::PlanFormat::Wpl => mission::plan::wpl::to_string(&plan),
            mission::plan::PlanFormat::QgcPlan => mission::plan::qgc_plan::to_string(&plan),
        };
        let Ok(written) = written else {
            // The format cannot hold this plan (e.g. WPL without a home): not a reader bug.
            return Ok(());
        };
        let back =
            Plan::parse(&written).map_err(|e| format!("written back, refused: {e}\n{written}"))?;
        if back.items != plan.items {
            return Err(format!("items differ after writing back:\n{written}"));
        }
        Ok(())
    })
}

/// QGroundControl `.plan` (JSON).
pub fn plan_json(budget: &Budget, progress: &Progress) -> Report {
    plan_target("plan_json", budget, progress, "plan")
}

/// `QGC WPL 110` waypoints.
pub fn plan_wpl(budget: &Budget, progress: &Progress) -> Report {
    plan_target("plan_wpl", budget, progress, "waypoints")
}

/// `.params` files (QGC format, the autopilot's `--data-dir` file).
pub fn params_file(budget: &Budget, progress: &Progress) -> Report {
    let fresh = ParamRegistry::new();
    let mut changed = ParamRegistry::new();
    if let Some((def, _)) = fresh.by_index(0) {
        let _ = changed.set(def.name, 0.5 * (def.min + def.max));
    }
    let seeds = vec![
        persist::export_qgc(&fresh, 1, 1),
        persist::export_qgc(&changed, 1, 1),
        repo_file("tools/golden/params.params").unwrap_or_default(),
    ];
    run("params_file", budget, progress, text(seeds), |t| {
        let mut reg = ParamRegistry::new();
        let before: Vec<u64> = reg.iter().map(|(_, _, v)| v.to_bits()).collect();
        match persist::import_qgc(t, &mut reg) {
            Ok(_) => {
                for (_, def, v) in reg.iter() {
                    def.check(v)
                        .map_err(|e| format!("imported a refused value: {e}"))?;
                }
            }
            Err(_) => {
                let after: Vec<u64> = reg.iter().map(|(_, _, v)| v.to_bits()).collect();
                if after != before {
                    return Err("a refused import changed parameters".into());
                }
            }
        }
        Ok(())
    })
}
