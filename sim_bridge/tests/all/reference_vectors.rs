//! Equations of motion against the reference vectors (40-digit Lagrangian, ERRATA-corrected).
//!
//! Reads every `*.json` in `$SLUNG_VECTORS_DIR` (default: `sim_bridge/testdata/vectors`),
//! tells the model by the length of `state_order` (16: full 8-DOF, 8: longitudinal), uses the
//! file's `params`, and checks every case's `state_derivative` within abs 1e-9 + rel 1e-9.
//! All mismatches are collected and reported with file, case and component.

use serde_json::Value;
use sim_bridge::model::full::{self, FullState};
use sim_bridge::model::longitudinal::{self, LongitudinalState};
use sim_bridge::model::{BodyInput, PhysicalParams};
use std::path::{Path, PathBuf};

const ABS_TOL: f64 = 1e-9;
const REL_TOL: f64 = 1e-9;

fn vectors_dir() -> PathBuf {
    match std::env::var_os("SLUNG_VECTORS_DIR") {
        Some(d) => PathBuf::from(d),
        None => Path::new(env!("CARGO_MANIFEST_DIR")).join("testdata/vectors"),
    }
}

fn num(v: &Value, what: &str) -> Result<f64, String> {
    v.as_f64().ok_or_else(|| format!("{what}: not a number"))
}

fn nums(v: &Value, what: &str) -> Result<Vec<f64>, String> {
    v.as_array()
        .ok_or_else(|| format!("{what}: not an array"))?
        .iter()
        .enumerate()
        .map(|(i, x)| num(x, &format!("{what}[{i}]")))
        .collect()
}

fn params_of(doc: &Value) -> Result<PhysicalParams, String> {
    let p = &doc["params"];
    let get = |k: &str| num(&p[k], &format!("params.{k}"));
    let iyy = get("Iyy")?;
    // The longitudinal file carries only I_yy; the other axes do not enter that model.
    let ixx = p.get("Ixx").map(|v| num(v, "params.Ixx")).transpose()?;
    let izz = p.get("Izz").map(|v| num(v, "params.Izz")).transpose()?;
    Ok(PhysicalParams {
        quad_mass_kg: get("mQ")?,
        payload_mass_kg: get("ml")?,
        cable_length_m: get("l")?,
        inertia_kg_m2: [ixx.unwrap_or(iyy), iyy, izz.unwrap_or(iyy)],
        gravity_m_s2: get("g")?,
    })
}

/// (state, input, state_derivative) of one case.
type Case = (Vec<f64>, Vec<f64>, Vec<f64>);

/// Compares one parsed reference document with the models; returns one line per mismatch
/// (or structural problem).
fn compare_document(file: &str, doc: &Value) -> Vec<String> {
    compare_document_tracking(file, doc, &mut 0.0)
}

/// As [`compare_document`], also raising `max_abs_diff` to the largest |got − expected|.
fn compare_document_tracking(file: &str, doc: &Value, max_abs_diff: &mut f64) -> Vec<String> {
    let mut bad = Vec::new();
    let p = match params_of(doc) {
        Ok(p) => p,
        Err(e) => return vec![format!("{file}: {e}")],
    };
    let order: Vec<String> = match doc["state_order"].as_array() {
        Some(a) => a
            .iter()
            .map(|v| v.as_str().unwrap_or("?").to_string())
            .collect(),
        None => return vec![format!("{file}: no state_order")],
    };
    let Some(cases) = doc["cases"].as_array() else {
        return vec![format!("{file}: no cases")];
    };
    if cases.is_empty() {
        bad.push(format!("{file}: no cases"));
    }
    for (ci, case) in cases.iter().enumerate() {
        let name = case["name"].as_str().unwrap_or("?").to_string();
        let parsed: Result<Case, String> = (|| {
            Ok((
                nums(&case["state"], "state")?,
                nums(&case["input"], "input")?,
                nums(&case["state_derivative"], "state_derivative")?,
            ))
        })();
        let (state, input, expected) = match parsed {
            Ok(t) => t,
            Err(e) => {
                bad.push(format!("{file}: case {ci} '{name}': {e}"));
                continue;
            }
        };
        let got: Result<Vec<f64>, String> = match order.len() {
            16 if state.len() == 16 && input.len() == 4 && expected.len() == 16 => {
                let s = FullState::from_array(&state.clone().try_into().unwrap());
                let u = BodyInput {
                    thrust_n: input[0],
                    torque_body_nm: [input[1], input[2], input[3]],
                    ..Default::default()
                };
                full::derivative(&p, &s, &u)
                    .map(|d| d.to_array().to_vec())
                    .map_err(|e| e.to_string())
            }
            8 if state.len() == 8 && input.len() == 2 && expected.len() == 8 => {
                let s = LongitudinalState::from_array(&state.clone().try_into().unwrap());
                let u = BodyInput {
                    thrust_n: input[0],
                    torque_body_nm: [0.0, input[1], 0.0],
                    ..Default::default()
                };
                Ok(longitudinal::derivative(&p, &s, &u).to_array().to_vec())
            }
            n => Err(format!(
                "unsupported layout: state_order {n}, state {}, input {}, derivative {}",
                state.len(),
                input.len(),
                expected.len()
            )),
        };
        match got {
            Err(e) => bad.push(format!("{file}: case {ci} '{name}': {e}")),
            Ok(got) => {
                for (k, (g, e)) in got.iter().zip(expected.iter()).enumerate() {
                    let tol = ABS_TOL + REL_TOL * e.abs();
                    *max_abs_diff = max_abs_diff.max((g - e).abs());
                    // A NaN difference must count as a mismatch too.
                    let within = (g - e).abs() <= tol;
                    if !within {
                        let comp = order.get(k).map(String::as_str).unwrap_or("?");
                        bad.push(format!(
                            "{file}: case {ci} '{name}': d/dt {comp} (component {k}): \
                             got {g:.17e}, expected {e:.17e}, diff {:.3e}",
                            g - e
                        ));
                    }
                }
            }
        }
    }
    bad
}

fn load(path: &Path) -> Result<Value, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))
}

fn vector_files() -> Vec<PathBuf> {
    let dir = vectors_dir();
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("cannot read vectors dir {}: {e}", dir.display()))
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    files.sort();
    files
}

#[test]
fn every_reference_vector_matches() {
    // Given every reference file in the directory
    let files = vector_files();
    assert!(
        !files.is_empty(),
        "no *.json in {}",
        vectors_dir().display()
    );
    let mut bad = Vec::new();
    let mut checked = 0;
    let mut max_abs_diff = 0.0;
    for path in &files {
        let file = path.file_name().unwrap().to_string_lossy().to_string();
        match load(path) {
            Ok(doc) => {
                checked += doc["cases"].as_array().map_or(0, Vec::len);
                // When the models evaluate each case
                bad.extend(compare_document_tracking(&file, &doc, &mut max_abs_diff));
            }
            Err(e) => bad.push(e),
        }
    }
    eprintln!(
        "{checked} cases in {} files, max |difference| {max_abs_diff:e}",
        files.len()
    );
    // Then every component agrees within abs 1e-9 + rel 1e-9
    assert!(
        bad.is_empty(),
        "{} mismatches over {checked} cases:\n{}",
        bad.len(),
        bad.join("\n")
    );
    assert!(checked > 0);
}

#[test]
fn an_altered_value_is_reported_with_file_case_and_component() {
    // Given the repository's full-model file with one derivative component altered
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("testdata/vectors/dynamics_vectors_full.json");
    let mut doc = load(&path).unwrap();
    assert!(compare_document("full.json", &doc).is_empty());
    let v = doc["cases"][5]["state_derivative"][12].as_f64().unwrap();
    doc["cases"][5]["state_derivative"][12] = Value::from(v + 1e-6);
    // When compared
    let bad = compare_document("full.json", &doc);
    // Then exactly that mismatch is reported, naming file, case and component
    assert_eq!(bad.len(), 1, "{bad:?}");
    let name = doc["cases"][5]["name"].as_str().unwrap();
    assert!(bad[0].contains("full.json"), "{}", bad[0]);
    assert!(bad[0].contains(name), "{}", bad[0]);
    assert!(bad[0].contains("phi_l_dot"), "{}", bad[0]);
}

#[test]
fn the_printed_eq14_torque_placement_is_rejected() {
    // Given the reference file's diagnostic answer (τ put directly in the Euler slots)
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("testdata/vectors/dynamics_vectors_full.json");
    let mut doc = load(&path).unwrap();
    let cases = doc["cases"].as_array_mut().unwrap();
    let mut differing = 0;
    for c in cases.iter_mut() {
        let qd_wrong = nums(
            &c["diagnostic_qdd_if_tau_put_directly_in_euler_slots"],
            "diag",
        )
        .unwrap();
        let qd_right = nums(&c["qdd"], "qdd").unwrap();
        if qd_wrong
            .iter()
            .zip(&qd_right)
            .any(|(a, b)| (a - b).abs() > 1e-6)
        {
            differing += 1;
        }
        let sd = c["state_derivative"].as_array_mut().unwrap();
        for (k, v) in qd_wrong.iter().enumerate() {
            sd[8 + k] = Value::from(*v);
        }
    }
    // When our model is compared against the wrong answer
    let bad = compare_document("diag.json", &doc);
    // Then it disagrees on every case where the two answers differ
    assert!(differing > 0);
    let cases_reported: std::collections::BTreeSet<_> = bad
        .iter()
        .filter_map(|l| l.split('\'').nth(1).map(str::to_string))
        .collect();
    assert_eq!(cases_reported.len(), differing, "{bad:?}");
}

#[test]
fn a_layout_of_unknown_length_is_reported_not_skipped() {
    let doc: Value = serde_json::json!({
        "params": {"mQ": 1.2, "ml": 0.5, "l": 0.7, "Iyy": 0.01367, "g": 9.81},
        "state_order": ["a", "b", "c"],
        "cases": [{"name": "x", "state": [0, 0, 0], "input": [0], "state_derivative": [0, 0, 0]}]
    });
    let bad = compare_document("odd.json", &doc);
    assert_eq!(bad.len(), 1);
    assert!(bad[0].contains("unsupported layout"), "{}", bad[0]);
}
