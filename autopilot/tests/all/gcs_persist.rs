//! Parameter persistence (atomic), corrupt files, QGroundControl `.params` import/export.

use std::io::Write;
use std::path::PathBuf;

use autopilot::gcs::persist::{
    export_qgc, import_qgc, load, save, temp_path, write_atomic_with, ImportError, LoadOutcome,
    PersistError,
};
use autopilot::params::ParamRegistry;

fn tmp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gcs_persist_{}_{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("mkdir");
    d
}

#[test]
fn save_then_load_round_trips_exactly() {
    // Given: a registry with changed values, one of them not representable in f32.
    let dir = tmp_dir("rt");
    let path = dir.join("params.params");
    let mut reg = ParamRegistry::new();
    reg.set("ADRC_KP_X", 0.1 + 0.2).expect("ok");
    reg.set("CTRL_OUTER", 1.0).expect("ok");
    reg.set("CDKF_R", 1.234_567_890_123e-5).expect("ok");
    // When: saved and loaded into a fresh registry.
    save(&path, &reg, 1, 1).expect("save");
    let mut back = ParamRegistry::new();
    assert_eq!(
        load(&path, &mut back).expect("load"),
        LoadOutcome::Loaded(reg.len())
    );
    // Then: identical, and no temporary file is left behind.
    assert_eq!(back, reg);
    assert!(!temp_path(&path).exists());
}

#[test]
fn a_missing_file_keeps_the_defaults() {
    let dir = tmp_dir("missing");
    let mut reg = ParamRegistry::new();
    assert_eq!(
        load(&dir.join("none.params"), &mut reg).expect("ok"),
        LoadOutcome::NotFound
    );
    assert_eq!(reg, ParamRegistry::new());
}

#[test]
fn a_crash_mid_write_leaves_the_old_file() {
    // Given: a saved file with ADRC_KP_X = 3.
    let dir = tmp_dir("crash");
    let path = dir.join("params.params");
    let mut reg = ParamRegistry::new();
    reg.set("ADRC_KP_X", 3.0).expect("ok");
    save(&path, &reg, 1, 1).expect("save");
    let before = std::fs::read(&path).expect("read");
    // When: the next save dies after writing half of the new contents.
    reg.set("ADRC_KP_X", 4.0).expect("ok");
    let text = export_qgc(&reg, 1, 1);
    let tmp = temp_path(&path);
    let r = write_atomic_with(&path, text.as_bytes(), |f, b| {
        // The new bytes go to the temporary file, never to the live one.
        assert!(tmp.exists());
        f.write_all(&b[..b.len() / 2])?;
        Err(std::io::Error::other("power cut"))
    });
    // Then: an error, the old file byte for byte, no temporary file, and it still loads.
    assert!(matches!(r, Err(PersistError::Io { .. })));
    assert_eq!(std::fs::read(&path).expect("read"), before);
    assert!(!tmp.exists());
    let mut back = ParamRegistry::new();
    load(&path, &mut back).expect("load");
    assert_eq!(back.value("ADRC_KP_X"), Some(3.0));
}

#[test]
fn a_corrupt_or_stale_file_keeps_its_good_lines_and_names_each_bad_one() {
    // Given a saved file with PBC_KP_X = 2 and ADRC_KP_X = 2.5, then a stale parameter (a
    // name that no longer exists), a line with 4 fields, a value out of range, a type that
    // does not match, a line that is not UTF-8, and a good line after all of them
    let dir = tmp_dir("corrupt");
    let path = dir.join("params.params");
    let mut good = ParamRegistry::new();
    good.set("PBC_KP_X", 2.0).expect("ok");
    good.set("ADRC_KP_X", 2.5).expect("ok");
    let mut bytes = export_qgc(&good, 1, 1).into_bytes();
    let first_bad = bytes.iter().filter(|&&b| b == b'\n').count() + 1;
    bytes.extend_from_slice(b"1\t1\tOLD_RENAMED\t3\t9\n");
    bytes.extend_from_slice(b"1\t1\tPBC_KD_X\t0.7\n");
    bytes.extend_from_slice(b"1\t1\tADRC_KP_Z\t1e9\t9\n");
    bytes.extend_from_slice(b"1\t1\tADRC_KP_Y\t2\t6\n");
    bytes.extend_from_slice(&[0xff, 0xfe, b'\t', 0x41, b'\n']);
    bytes.extend_from_slice(b"1\t1\tPBC_KD_Z\t0.75\t9\n");
    std::fs::write(&path, &bytes).expect("write");

    // When it is loaded
    let mut reg = ParamRegistry::new();
    let outcome = load(&path, &mut reg).expect("a bad line is not a failure");

    // Then the good values are applied, each bad line is reported by number, and the
    // parameters of the bad lines keep their defaults
    let LoadOutcome::Partial { loaded, skipped } = outcome else {
        panic!("expected a partial load, got {outcome:?}");
    };
    assert_eq!(
        loaded,
        reg.len() + 1,
        "every saved line and the last good one"
    );
    let lines: Vec<usize> = skipped
        .iter()
        .map(|e| match e {
            ImportError::UnknownName { line, .. }
            | ImportError::FieldCount { line, .. }
            | ImportError::Refused { line, .. }
            | ImportError::WrongType { line, .. }
            | ImportError::NotTextLine { line } => *line,
            other => panic!("unexpected {other:?}"),
        })
        .collect();
    assert_eq!(lines, (first_bad..first_bad + 5).collect::<Vec<_>>());
    let msgs: Vec<String> = skipped.iter().map(|e| e.to_string()).collect();
    assert!(
        msgs[0].contains("OLD_RENAMED") && msgs[0].contains(&format!("line {first_bad}")),
        "{msgs:?}"
    );
    assert!(msgs[4].contains("not UTF-8"), "{msgs:?}");
    assert_eq!(reg.value("PBC_KP_X"), Some(2.0));
    assert_eq!(reg.value("ADRC_KP_X"), Some(2.5));
    assert_eq!(reg.value("PBC_KD_Z"), Some(0.75));
    let defaults = ParamRegistry::new();
    for name in ["PBC_KD_X", "ADRC_KP_Z", "ADRC_KP_Y"] {
        assert_eq!(reg.value(name), defaults.value(name), "{name}");
    }

    // Binary junk: every line reported, nothing applied, no panic
    std::fs::write(&path, [0xff, 0xfe, 0x00, 0x41]).expect("write");
    let mut reg = ParamRegistry::new();
    match load(&path, &mut reg).expect("not a failure") {
        LoadOutcome::Partial { loaded, skipped } => {
            assert_eq!((loaded, skipped.len()), (0, 1));
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(reg, ParamRegistry::new());
}

#[test]
fn qgc_export_format_and_round_trip() {
    let mut reg = ParamRegistry::new();
    reg.set("ESO_OMEGA", 750.0).expect("ok");
    let text = export_qgc(&reg, 1, 1);
    // Comment header, then `1 1 NAME VALUE TYPE` tab-separated, one per parameter.
    assert!(text.starts_with("# Onboard parameters for Vehicle 1\n"));
    assert!(text.contains("# Vehicle-Id Component-Id Name Value Type\n"));
    let rows: Vec<&str> = text.lines().filter(|l| !l.starts_with('#')).collect();
    assert_eq!(rows.len(), reg.len());
    assert!(rows.contains(&"1\t1\tCTRL_OUTER\t0\t6"));
    assert!(rows.contains(&"1\t1\tESO_OMEGA\t750\t9"));
    let mut back = ParamRegistry::new();
    assert_eq!(import_qgc(&text, &mut back), Ok(reg.len()));
    assert_eq!(back, reg);
}

#[test]
fn qgc_written_files_import_including_f32_full_precision_values() {
    // As QGroundControl writes them: float32 printed with 18 digits, CRLF line ends.
    let text =
        "# Onboard parameters for Vehicle 1\r\n#\r\n# Vehicle-Id Component-Id Name Value Type\r\n\
                1\t1\tMIX_ARM_LEN\t0.224999994039535522\t9\r\n\
                1\t1\tSCHED_RATE_HZ\t500\t6\r\n\r\n";
    let mut reg = ParamRegistry::new();
    assert_eq!(import_qgc(text, &mut reg), Ok(2));
    assert_eq!(reg.value("MIX_ARM_LEN"), Some(0.225));
    assert_eq!(reg.value("SCHED_RATE_HZ"), Some(500.0));
}

type IsExpected = fn(&ImportError) -> bool;

#[test]
fn import_errors_name_the_line() {
    let head = "# c\n1\t1\tADRC_KP_X\t2.5\t9\n";
    let cases: [(&str, IsExpected); 6] = [
        ("1\t1\tNOT_A_PARAM\t1\t9", |e| {
            matches!(e, ImportError::UnknownName { line: 3, .. })
        }),
        ("1\t1\tADRC_KP_Y\t2.0", |e| {
            matches!(e, ImportError::FieldCount { line: 3, found: 4 })
        }),
        ("1\t1\tADRC_KP_Y\tabc\t9", |e| {
            matches!(
                e,
                ImportError::NotANumber {
                    line: 3,
                    field: "value",
                    ..
                }
            )
        }),
        ("1\t1\tADRC_KP_Y\tnan\t9", |e| {
            matches!(e, ImportError::Refused { line: 3, .. })
        }),
        ("1\t1\tADRC_KP_Y\t1e9\t9", |e| {
            matches!(e, ImportError::Refused { line: 3, .. })
        }),
        ("1\t1\tCTRL_OUTER\t1\t9", |e| {
            matches!(
                e,
                ImportError::WrongType {
                    line: 3,
                    got: 9,
                    expected: 6,
                    ..
                }
            )
        }),
    ];
    for (bad, check) in cases {
        let mut reg = ParamRegistry::new();
        let e = import_qgc(&format!("{head}{bad}\n"), &mut reg).expect_err(bad);
        assert!(check(&e), "{bad}: {e:?}");
        assert!(e.to_string().starts_with("line 3"), "{e}");
        assert_eq!(reg, ParamRegistry::new(), "nothing applied for {bad}");
    }
}
