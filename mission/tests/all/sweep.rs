//! `mission sweep` end to end (the real binary, short runs): identical rows whatever the
//! job count or sharding, bad campaigns refused naming the key with nothing written, a
//! sweep killed mid-way (SIGKILL) and resumed with no lost or duplicate row, failed and
//! diverged runs as rows, and the summary's plots. The Ray path is tested by
//! `tests/python/test_sweep_ray.py` (it needs the pyslung wheel and ray).

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn mission() -> Command {
    Command::new(env!("CARGO_BIN_EXE_mission"))
}

/// A fresh temporary directory for one test.
fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("slung-sweep-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn sweep(args: &[&str]) -> Output {
    let out = mission()
        .arg("sweep")
        .args(args)
        .arg("--no-progress")
        .output()
        .expect("mission sweep starts");
    out
}

fn ok(out: &Output) {
    assert!(
        out.status.success(),
        "exit {:?}\nstdout: {}\nstderr: {}",
        out.status.code(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// The data lines of a results.csv (header dropped).
fn rows(dir: &Path) -> Vec<String> {
    String::from_utf8(read(&dir.join("results.csv")))
        .unwrap()
        .lines()
        .skip(1)
        .map(str::to_string)
        .collect()
}

fn index_of(line: &str) -> u64 {
    line.split(',').next().unwrap().parse().unwrap()
}

/// 2 masses × 2 swings × 2 samples of a random cable length × 2 seeds × 2 controllers =
/// 32 runs of 4 s.
const SMALL: &str = r#"
[campaign]
name = "small"
scenario = "case1"
seed = 11
controllers = ["adrc", "pbc"]
seeds = 2
samples = 2

[set]
"scenario.duration_s" = 4.0
"metrics.window[0].end_s" = 4.0

[[axis]]
key = "plant.physical.payload_mass_kg"
values = [0.3, 0.8]

[[axis]]
key = "initial.swing_deg[1]"
start = 15
stop = 30
step = 15

[[axis]]
key = "plant.physical.cable_length_m"
distribution = "uniform"
low = 0.5
high = 1.0
"#;

#[test]
fn rows_are_identical_for_any_job_count_and_merged_shards_and_the_summary_has_its_plots() {
    let d = scratch("ident");
    let campaign = d.join("small.toml");
    std::fs::write(&campaign, SMALL).unwrap();
    let c = campaign.to_str().unwrap();
    let dir = |n: &str| d.join(n);
    let s = |n: &str| dir(n).to_str().unwrap().to_string();
    ok(&sweep(&[c, "--jobs", "1", "--out", &s("j1")]));
    ok(&sweep(&[c, "--jobs", "2", "--out", &s("j2")]));
    ok(&sweep(&[
        c,
        "--jobs",
        "2",
        "--shard",
        "0/2",
        "--out",
        &s("s0"),
    ]));
    ok(&sweep(&[
        c,
        "--jobs",
        "1",
        "--shard",
        "1/2",
        "--out",
        &s("s1"),
    ]));
    let merged = sweep(&[c, "--merge", &s("s0"), &s("s1"), "--out", &s("merged")]);
    ok(&merged);

    // Every run once, in order, all flown.
    let r = rows(&dir("j1"));
    assert_eq!(r.len(), 32);
    assert_eq!(
        r.iter().map(|l| index_of(l)).collect::<Vec<_>>(),
        (0..32).collect::<Vec<_>>()
    );
    assert!(r.iter().all(|l| l.contains(",ok,")), "{r:#?}");
    // Shards hold their own runs only.
    assert!(rows(&dir("s0")).iter().all(|l| index_of(l) % 2 == 0));
    assert_eq!(rows(&dir("s1")).len(), 16);
    // The same bytes: CSV, parquet and summary.
    for other in ["j2", "merged"] {
        for f in ["results.csv", "results.parquet", "summary.html"] {
            assert!(
                read(&dir("j1").join(f)) == read(&dir(other).join(f)),
                "{f} differs between --jobs 1 and {other}"
            );
        }
    }
    // Paired design: both controllers of one point share its seed and its random draw.
    let cells: Vec<Vec<String>> = r
        .iter()
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    for pair in cells.chunks(2) {
        assert_eq!((&pair[0][2][..], &pair[1][2][..]), ("adrc", "pbc"));
        assert_eq!(pair[0][6], pair[1][6], "seed");
        assert_eq!(pair[0][9], pair[1][9], "cable length draw");
    }
    let lengths: Vec<f64> = cells.iter().map(|c| c[9].parse().unwrap()).collect();
    assert!(lengths.iter().all(|l| (0.5..1.0).contains(l)));

    // The summary: its tables and every plot kind.
    let html = String::from_utf8(read(&dir("j1").join("summary.html"))).unwrap();
    for id in [
        "campaign-table",
        "compare-table",
        "metrics-adrc",
        "metrics-pbc",
        "plot-vs-all_swing_settle_2deg_s-plant_physical_payload_mass_kg",
        "plot-vs-all_swing_settle_2deg_s-initial_swing_deg_1_",
        "plot-vs-all_swing_settle_2deg_s-plant_physical_cable_length_m",
        "plot-heat-all_swing_settle_2deg_s-adrc",
        "plot-heat-all_swing_settle_2deg_s-pbc",
        "plot-dist-all_swing_settle_2deg_s",
        "plot-dist-all_x_peak_err_m",
    ] {
        assert!(html.contains(&format!("id=\"{id}\"")), "summary lacks {id}");
    }
    // Self-contained: no scripts, nothing to fetch (the only URLs are SVG namespaces).
    assert!(!html.contains("<script") && !html.contains("src=") && !html.contains("href=\"http"));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn bad_campaigns_are_refused_naming_the_key_and_nothing_is_written() {
    let d = scratch("bad");
    let head = "[campaign]\nname = \"bad\"\nscenario = \"case1\"\n";
    let cases: &[(&str, &[&str])] = &[
        (
            "[[axis]]\nkey = \"plant.physical.payload_mas_kg\"\nvalues = [0.5]\n",
            &["axis[0] plant.physical.payload_mas_kg", "unknown field `payload_mas_kg`"],
        ),
        (
            "[[axis]]\nkey = \"params.ADRC_KPX\"\nvalues = [1.0]\n",
            &["params.ADRC_KPX", "unknown parameter"],
        ),
        (
            "[[axis]]\nkey = \"plant.physical.payload_mass_kg\"\nvalues = []\n",
            &["plant.physical.payload_mass_kg", "empty axis"],
        ),
        (
            "[[axis]]\nkey = \"initial.swing_deg[1]\"\nstart = 30\nstop = 10\nstep = 5\n",
            &["initial.swing_deg[1]", "empty axis"],
        ),
        (
            "samples = 4\n[[axis]]\nkey = \"plant.physical.cable_length_m\"\ndistribution = \"uniform\"\nlow = 1.0\nhigh = 0.5\n",
            &["plant.physical.cable_length_m", "bad distribution", "low < high"],
        ),
        (
            "samples = 4\n[[axis]]\nkey = \"plant.physical.cable_length_m\"\ndistribution = \"gaussian\"\nmean = 1.0\nstd = 0.1\n",
            &["plant.physical.cable_length_m", "bad distribution \"gaussian\""],
        ),
        (
            "samples = 4\n[[axis]]\nkey = \"plant.physical.cable_length_m\"\ndistribution = \"normal\"\nmean = 1.0\nstd = -0.1\n",
            &["plant.physical.cable_length_m", "std > 0"],
        ),
        (
            "[[axis]]\nkey = \"plant.physical.cable_length_m\"\ndistribution = \"uniform\"\nlow = 0.5\nhigh = 1.0\n",
            &["campaign.samples", "random axes need"],
        ),
        (
            "[[axis]]\nkey = \"plant.physical.payload_mass_kg\"\nvalues = [\"heavy\"]\n",
            &["plant.physical.payload_mass_kg", "invalid type: string \"heavy\""],
        ),
        (
            "[[axis]]\nkey = \"plant.physical.payload_mass_kg\"\nvalues = [0.5, \"x\"]\n",
            &["plant.physical.payload_mass_kg", "mix types"],
        ),
        (
            "[[axis]]\nkey = \"plant.physical.payload_mass_kg\"\nvalues = [0.5, -1.0]\n",
            &["plant.physical.payload_mass_kg", "value -1.0", "> 0"],
        ),
        (
            "[[axis]]\nkey = \"initial.swing_deg[2]\"\nvalues = [5.0]\n",
            &["initial.swing_deg[2]", "out of range"],
        ),
        (
            "[[axis]]\nkey = \"plant.seed\"\nvalues = [1, 2]\n",
            &["plant.seed", "seeds"],
        ),
        (
            "[[axis]]\nkey = \"params.ADRC_KP_X\"\nvalues = [1.0]\n[[axis]]\nkey = \"params.ADRC_KP_X\"\nvalues = [2.0]\n",
            &["axis[1] params.ADRC_KP_X", "same value as axis[0]"],
        ),
        (
            "controllers = [\"adrc\", \"nope\"]\n",
            &["campaign.controllers", "`nope`", "unknown variant"],
        ),
        (
            "sensing = [\"no_such_profile\"]\n",
            &["campaign.sensing", "no_such_profile"],
        ),
        (
            "[[axis]]\nkey = \"run.rate_hz\"\nvalues = [250, 300]\n",
            &["run.rate_hz", "300", "integer multiple"],
        ),
        ("seeds = 0\n", &["campaign.seeds"]),
        ("sedes = 3\n", &["unknown field `sedes`"]),
    ];
    for (i, (body, wanted)) in cases.iter().enumerate() {
        let f = d.join(format!("bad{i}.toml"));
        std::fs::write(&f, format!("{head}{body}")).unwrap();
        let out_dir = d.join(format!("out{i}"));
        let out = sweep(&[f.to_str().unwrap(), "--out", out_dir.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "case {i}: {err}");
        assert!(
            err.contains(&format!("bad{i}.toml")),
            "case {i} names the file: {err}"
        );
        for w in *wanted {
            assert!(err.contains(w), "case {i}: `{w}` not in: {err}");
        }
        assert!(!out_dir.exists(), "case {i}: nothing is written");
    }
    // A missing file, and an output directory that holds other results.
    let out = sweep(&[d.join("missing.toml").to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let _ = std::fs::remove_dir_all(&d);
}

/// 160 runs of 10 s on one thread: long enough to kill mid-way.
const LONG: &str = r#"
[campaign]
name = "long"
scenario = "case1"
controllers = ["adrc", "pbc"]
seeds = 4

[set]
"scenario.duration_s" = 10.0
"metrics.window[0].end_s" = 10.0

[[axis]]
key = "initial.swing_deg[1]"
start = 5.0
stop = 40.0
num = 20
"#;

#[test]
fn a_killed_sweep_resumes_with_no_lost_or_duplicate_row() {
    let d = scratch("kill");
    let campaign = d.join("long.toml");
    std::fs::write(&campaign, LONG).unwrap();
    let c = campaign.to_str().unwrap();
    let out = d.join("out");
    let o = out.to_str().unwrap();

    let mut child = mission()
        .args(["sweep", c, "--jobs", "1", "--no-progress", "--out", o])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Wait for a few rows, then kill it (SIGKILL: no chance to clean up).
    let csv = out.join("results.csv");
    let t0 = Instant::now();
    loop {
        let n = std::fs::read_to_string(&csv).map_or(0, |t| t.lines().count());
        if n >= 6 {
            break;
        }
        assert!(
            child.try_wait().unwrap().is_none(),
            "the sweep ended before it was killed"
        );
        assert!(t0.elapsed() < Duration::from_secs(300), "no rows appeared");
        std::thread::sleep(Duration::from_millis(2));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let before = rows(&out);
    assert!(
        before.len() >= 5 && before.len() < 160,
        "{} rows at the kill",
        before.len()
    );
    // A write cut short by the kill: a last line without its end.
    let mut text = String::from_utf8(read(&csv)).unwrap();
    text.push_str("77,38,pbc,,0,1,");
    std::fs::write(&csv, text).unwrap();

    // Without --resume the directory is not touched.
    let again = sweep(&[c, "--out", o]);
    assert_eq!(again.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&again.stderr).contains("--resume"));

    let resumed = sweep(&[c, "--jobs", "2", "--resume", "--out", o]);
    ok(&resumed);
    let said = String::from_utf8_lossy(&resumed.stdout);
    assert!(
        said.contains(&format!("{} of 160 rows already written", before.len())),
        "{said}"
    );
    assert!(said.contains("cut short was dropped"), "{said}");
    let after = rows(&out);
    assert_eq!(
        after.iter().map(|l| index_of(l)).collect::<Vec<_>>(),
        (0..160).collect::<Vec<_>>(),
        "every run once, in order"
    );
    // The rows written before the kill are kept as they were.
    for l in &before {
        assert!(
            after.contains(l),
            "a row written before the kill changed: {l}"
        );
    }
    // And everything equals an uninterrupted sweep.
    let fresh = d.join("fresh");
    ok(&sweep(&[
        c,
        "--jobs",
        "2",
        "--out",
        fresh.to_str().unwrap(),
    ]));
    for f in ["results.csv", "results.parquet", "summary.html"] {
        assert!(
            read(&out.join(f)) == read(&fresh.join(f)),
            "{f} differs from a fresh sweep"
        );
    }
    // Resuming a finished sweep runs nothing and changes nothing.
    let done = sweep(&[c, "--resume", "--out", o]);
    ok(&done);
    assert!(String::from_utf8_lossy(&done.stdout).contains("0 runs to go"));
    assert!(read(&out.join("results.csv")) == read(&fresh.join("results.csv")));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn failed_and_diverged_runs_are_rows_with_their_status_and_error() {
    let d = scratch("fail");
    let campaign = d.join("fail.toml");
    // Payload mass ~ N(0.1, 0.3²): some draws are negative, which the plant refuses; a
    // swing rate of 5000 deg/s from 85° flips the cable through the singular vertical.
    std::fs::write(
        &campaign,
        r#"
[campaign]
name = "fail"
scenario = "case1"
samples = 8
seed = 3

[set]
"scenario.duration_s" = 3.0
"metrics.window[0].end_s" = 3.0
"initial.swing_deg" = [85.0, 0.0]

[[axis]]
key = "initial.swing_rate_deg_s"
values = [[0.0, 0.0], [5000.0, 0.0]]

[[axis]]
key = "plant.physical.payload_mass_kg"
distribution = "normal"
mean = 0.1
std = 0.3
"#,
    )
    .unwrap();
    let out = d.join("out");
    let run = sweep(&[campaign.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    ok(&run);
    let r = rows(&out);
    assert_eq!(r.len(), 16);
    let errors: Vec<&String> = r.iter().filter(|l| l.contains(",error,")).collect();
    let diverged: Vec<&String> = r.iter().filter(|l| l.contains(",diverged,")).collect();
    assert!(!errors.is_empty(), "some draws are negative masses: {r:#?}");
    assert!(errors
        .iter()
        .all(|l| l.contains("payload_mass_kg") && l.contains("> 0")));
    assert!(!diverged.is_empty(), "{r:#?}");
    assert!(diverged
        .iter()
        .all(|l| l.contains("the plant stopped at t =")));
    assert!(r.iter().any(|l| l.contains(",ok,")));
    let html = String::from_utf8(read(&out.join("summary.html"))).unwrap();
    assert!(html.contains("id=\"failed-table\""));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn keep_traces_writes_each_runs_files_and_the_same_rows() {
    let d = scratch("traces");
    let campaign = d.join("t.toml");
    std::fs::write(
        &campaign,
        "[campaign]\nname = \"t\"\nscenario = \"case1\"\ncontrollers = [\"adrc\", \"pbc\"]\n\
         [set]\n\"scenario.duration_s\" = 2.0\n\"metrics.window[0].end_s\" = 2.0\n",
    )
    .unwrap();
    let c = campaign.to_str().unwrap();
    let (with, without) = (d.join("with"), d.join("without"));
    ok(&sweep(&[
        c,
        "--keep-traces",
        "--out",
        with.to_str().unwrap(),
    ]));
    ok(&sweep(&[c, "--out", without.to_str().unwrap()]));
    for run in ["run-000000", "run-000001"] {
        for f in ["trace.csv", "metrics.json", "params.json", "report.html"] {
            assert!(with.join("traces").join(run).join(f).is_file(), "{run}/{f}");
        }
    }
    assert!(!without.join("traces").exists());
    assert!(read(&with.join("results.csv")) == read(&without.join("results.csv")));
    // The trace has the run's 2 s at 250 Hz.
    let trace = String::from_utf8(read(&with.join("traces/run-000001/trace.csv"))).unwrap();
    assert_eq!(trace.lines().count(), 1 + 500);
    let _ = std::fs::remove_dir_all(&d);
}
