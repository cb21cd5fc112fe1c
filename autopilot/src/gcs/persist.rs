//! # Parameter persistence and QGroundControl `.params` import/export
//!
//! Inputs: a [`ParamRegistry`], a file path or text. Outputs: the file / text, or the
//! registry updated (an import is all-or-nothing; loading the persisted file keeps every
//! good line and reports the others).
//!
//! File format: QGroundControl's `.params` text (QGC `ParameterManager`
//! `writeParametersToStream` / `readParametersFromStream`): lines starting with `#` are
//! comments; every other non-empty line is five tab-separated fields
//! `vehicle_id  component_id  name  value  type` (type = MAV_PARAM_TYPE: 6 INT32, 9 REAL32).
//! The persisted file is the same format, so a saved file can be loaded into QGC and back.
//! Values are written with Rust's shortest round-trip decimal, so a save/load round trip
//! is exact. On import a REAL32 value that is exactly a float32 is read through f32
//! ([`widen_f32`]), as it would have travelled over MAVLink, so QGC's full-precision f32
//! text (`0.224999994039535522`) loads as the value a PARAM_SET would give (0.225); any
//! other value keeps its f64 digits.
//!
//! Line rules: a wrong field count, a non-numeric id/value/type, an unknown name (a
//! parameter renamed or removed since the file was written), a type that does not match
//! the parameter, a value the registry refuses (e.g. a range that changed) or text that is
//! not UTF-8 is an error naming the line. [`import_qgc`] (a file a user imports) is
//! all-or-nothing: nothing changes unless every line is good. [`load`] (the persisted file
//! at start-up) keeps every good line, reports each bad one
//! ([`LoadOutcome::Partial`]) and leaves those parameters at their defaults: a corrupt or
//! partly stale file never stops the autopilot from starting, and never loses the good
//! values. Vehicle and component ids are read but not checked (a file from another system
//! id loads).
//!
//! Persistence is atomic: write `<file>.tmp`, fsync it, rename it over the file, fsync
//! the directory. A crash at any point leaves either the old or the new file, never a
//! partial one. A missing file is not an error (defaults); an unreadable one is, and the
//! registry keeps its values.

use std::fs::{self, File};
use std::io::{self, Write};
use std::path::{Path, PathBuf};

use super::messages::param_type;
use crate::params::{param_def, widen_f32, ParamError, ParamKind, ParamRegistry};

/// A `.params` line that cannot be imported.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ImportError {
    /// Not five tab-separated fields.
    #[error("line {line}: expected 5 tab-separated fields, found {found}")]
    FieldCount {
        /// 1-based line number.
        line: usize,
        /// Fields found.
        found: usize,
    },
    /// A field is not a number.
    #[error("line {line}: {field} {text:?} is not a number")]
    NotANumber {
        /// 1-based line number.
        line: usize,
        /// Which field.
        field: &'static str,
        /// The text.
        text: String,
    },
    /// The name is not a parameter.
    #[error("line {line}: unknown parameter {name:?}")]
    UnknownName {
        /// 1-based line number.
        line: usize,
        /// The name.
        name: String,
    },
    /// The type column does not match the parameter.
    #[error("line {line}: {name} has type {got}, expected {expected}")]
    WrongType {
        /// 1-based line number.
        line: usize,
        /// The parameter.
        name: String,
        /// Type in the file.
        got: u32,
        /// The parameter's type.
        expected: u8,
    },
    /// The file is not UTF-8 text.
    #[error("not a text file")]
    NotText,
    /// A line is not UTF-8 text.
    #[error("line {line}: not UTF-8 text")]
    NotTextLine {
        /// 1-based line number.
        line: usize,
    },
    /// The registry refused the value.
    #[error("line {line}: {source}")]
    Refused {
        /// 1-based line number.
        line: usize,
        /// Why.
        source: ParamError,
    },
}

/// Loading or saving the parameter file failed.
#[derive(Debug, thiserror::Error)]
pub enum PersistError {
    /// File system error.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        source: io::Error,
    },
    /// The file is corrupt; the registry was left unchanged.
    #[error("{path}: corrupt parameter file: {source}")]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// The first bad line.
        source: ImportError,
    },
}

/// Export the registry as QGroundControl `.params` text.
pub fn export_qgc(reg: &ParamRegistry, system_id: u8, component_id: u8) -> String {
    let mut s = String::with_capacity(64 * reg.len() + 256);
    s.push_str(&format!("# Onboard parameters for Vehicle {system_id}\n"));
    s.push_str("#\n# Stack: slung-sitl autopilot\n# Vehicle: Multi-Rotor\n#\n");
    s.push_str("# Vehicle-Id Component-Id Name Value Type\n");
    for (_, def, v) in reg.iter() {
        let (text, t) = match def.kind {
            ParamKind::Float => (format!("{v}"), param_type::REAL32),
            ParamKind::Int => (format!("{}", v.round() as i64), param_type::INT32),
        };
        s.push_str(&format!(
            "{system_id}\t{component_id}\t{}\t{text}\t{t}\n",
            def.name
        ));
    }
    s
}

/// One `.params` line (1-based number `line`): `Ok(None)` for a comment or blank line.
fn parse_line(line: usize, raw: &str) -> Result<Option<(&'static str, f64)>, ImportError> {
    let l = raw.trim_end_matches('\r');
    if l.trim().is_empty() || l.trim_start().starts_with('#') {
        return Ok(None);
    }
    let f: Vec<&str> = l.split('\t').collect();
    if f.len() != 5 {
        return Err(ImportError::FieldCount {
            line,
            found: f.len(),
        });
    }
    let num = |field: &'static str, t: &str| ImportError::NotANumber {
        line,
        field,
        text: t.to_owned(),
    };
    f[0].trim()
        .parse::<u32>()
        .map_err(|_| num("vehicle id", f[0]))?;
    f[1].trim()
        .parse::<u32>()
        .map_err(|_| num("component id", f[1]))?;
    let name = f[2].trim();
    let value: f64 = f[3].trim().parse().map_err(|_| num("value", f[3]))?;
    let t: u32 = f[4].trim().parse().map_err(|_| num("type", f[4]))?;
    let Some(def) = ParamRegistry::index_of(name).and_then(param_def) else {
        return Err(ImportError::UnknownName {
            line,
            name: name.to_owned(),
        });
    };
    let expected = match def.kind {
        ParamKind::Float => param_type::REAL32,
        ParamKind::Int => param_type::INT32,
    };
    let type_ok = match def.kind {
        ParamKind::Float => t == u32::from(param_type::REAL32),
        // QGC may write any integer width for an integer parameter.
        ParamKind::Int => (1..=6).contains(&t),
    };
    if !type_ok {
        return Err(ImportError::WrongType {
            line,
            name: name.to_owned(),
            got: t,
            expected,
        });
    }
    // A value that is exactly a float32 (QGC prints f32 with 18 digits) is read as the
    // f32 it was; any other text keeps its full f64 value (our own exact saves).
    let value = match def.kind {
        ParamKind::Float if value.is_finite() && f64::from(value as f32) == value => {
            widen_f32(value as f32)
        }
        _ => value,
    };
    def.check(value)
        .map_err(|source| ImportError::Refused { line, source })?;
    Ok(Some((def.name, value)))
}

/// Parse `.params` text into (name, value) pairs, checking names, types and values; the
/// first bad line is the error.
pub fn parse_qgc(text: &str) -> Result<Vec<(&'static str, f64)>, ImportError> {
    let mut out = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        if let Some(pair) = parse_line(i + 1, raw)? {
            out.push(pair);
        }
    }
    Ok(out)
}

/// Parse `.params` bytes line by line: the good (name, value) pairs and an error for each
/// bad line (a line that is not UTF-8 included).
pub fn parse_qgc_lenient(bytes: &[u8]) -> (Vec<(&'static str, f64)>, Vec<ImportError>) {
    let mut good = Vec::new();
    let mut bad = Vec::new();
    let body = bytes.strip_suffix(b"\n").unwrap_or(bytes);
    if body.is_empty() {
        return (good, bad);
    }
    for (i, raw) in body.split(|&b| b == b'\n').enumerate() {
        let line = i + 1;
        match std::str::from_utf8(raw) {
            Err(_) => bad.push(ImportError::NotTextLine { line }),
            Ok(text) => match parse_line(line, text) {
                Ok(Some(pair)) => good.push(pair),
                Ok(None) => {}
                Err(e) => bad.push(e),
            },
        }
    }
    (good, bad)
}

/// Import `.params` text into the registry, all-or-nothing; returns the number of values.
pub fn import_qgc(text: &str, reg: &mut ParamRegistry) -> Result<usize, ImportError> {
    let pairs = parse_qgc(text)?;
    // Every value was checked line by line, so this cannot refuse; map it anyway.
    reg.set_all(pairs.iter().copied())
        .map_err(|source| ImportError::Refused { line: 0, source })
}

fn io_err(path: &Path, source: io::Error) -> PersistError {
    PersistError::Io {
        path: path.to_owned(),
        source,
    }
}

/// The default data directory (parameter file, signing key): `$XDG_DATA_HOME/slung-sitl`,
/// else `$HOME/.local/share/slung-sitl`, else `.`.
pub fn default_data_dir() -> PathBuf {
    let env_dir = |k: &str| {
        std::env::var_os(k)
            .filter(|v| !v.is_empty())
            .map(PathBuf::from)
    };
    if let Some(d) = env_dir("XDG_DATA_HOME") {
        d.join("slung-sitl")
    } else if let Some(h) = env_dir("HOME") {
        h.join(".local").join("share").join("slung-sitl")
    } else {
        PathBuf::from(".")
    }
}

/// The temporary file a save writes first.
pub fn temp_path(path: &Path) -> PathBuf {
    let mut name = path
        .file_name()
        .map(|n| n.to_os_string())
        .unwrap_or_default();
    name.push(".tmp");
    path.with_file_name(name)
}

/// Write `bytes` to `path` atomically, writing through `write` (tests inject failures).
/// On any error the temporary file is removed and `path` is untouched.
pub fn write_atomic_with<F>(path: &Path, bytes: &[u8], write: F) -> Result<(), PersistError>
where
    F: FnOnce(&mut File, &[u8]) -> io::Result<()>,
{
    let tmp = temp_path(path);
    let result = (|| {
        let mut f = File::create(&tmp)?;
        write(&mut f, bytes)?;
        f.sync_all()?;
        drop(f);
        fs::rename(&tmp, path)?;
        // Make the rename itself durable.
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            if let Ok(d) = File::open(dir) {
                let _ = d.sync_all();
            }
        }
        Ok(())
    })();
    result.map_err(|e| {
        let _ = fs::remove_file(&tmp);
        io_err(path, e)
    })
}

/// Write `bytes` to `path` atomically like [`write_atomic_with`], the file readable and
/// writable by its owner only (mode 0600, created so: never readable by others, even for
/// a moment; on non-Unix systems the platform's default).
pub fn write_atomic_private(path: &Path, bytes: &[u8]) -> Result<(), PersistError> {
    let tmp = temp_path(path);
    let result = (|| {
        // A stale temporary file could carry other permissions: start afresh.
        match fs::remove_file(&tmp) {
            Ok(()) => {}
            Err(e) if e.kind() == io::ErrorKind::NotFound => {}
            Err(e) => return Err(e),
        }
        let mut opts = fs::OpenOptions::new();
        opts.write(true).create_new(true);
        #[cfg(unix)]
        {
            use std::os::unix::fs::OpenOptionsExt;
            opts.mode(0o600);
        }
        let mut f = opts.open(&tmp)?;
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            f.set_permissions(fs::Permissions::from_mode(0o600))?;
        }
        f.write_all(bytes)?;
        f.sync_all()?;
        drop(f);
        fs::rename(&tmp, path)?;
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            if let Ok(d) = File::open(dir) {
                let _ = d.sync_all();
            }
        }
        Ok(())
    })();
    result.map_err(|e| {
        let _ = fs::remove_file(&tmp);
        io_err(path, e)
    })
}

/// Save the registry to `path` atomically (QGC `.params` format).
pub fn save(
    path: &Path,
    reg: &ParamRegistry,
    system_id: u8,
    component_id: u8,
) -> Result<(), PersistError> {
    let text = export_qgc(reg, system_id, component_id);
    write_atomic_with(path, text.as_bytes(), |f, b| f.write_all(b))
}

/// What [`load`] found.
#[derive(Debug, Clone, PartialEq)]
pub enum LoadOutcome {
    /// No file: the registry keeps its defaults.
    NotFound,
    /// This many values were loaded; every line was good.
    Loaded(usize),
    /// Some lines were bad: the good values were loaded, the parameters of the bad lines
    /// keep their current (default) values.
    Partial {
        /// Values loaded.
        loaded: usize,
        /// One error per bad line, naming it.
        skipped: Vec<ImportError>,
    },
}

/// Load `path` into the registry: every good line is applied, every bad line is reported
/// ([`LoadOutcome::Partial`]). A missing file leaves the registry as is; an unreadable one
/// is an error and leaves it as is too.
pub fn load(path: &Path, reg: &mut ParamRegistry) -> Result<LoadOutcome, PersistError> {
    let bytes = match fs::read(path) {
        Ok(t) => t,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(LoadOutcome::NotFound),
        Err(e) => return Err(io_err(path, e)),
    };
    let (good, skipped) = parse_qgc_lenient(&bytes);
    // Every value was checked line by line, so this cannot refuse; map it anyway.
    let loaded = reg
        .set_all(good.iter().copied())
        .map_err(|source| PersistError::Corrupt {
            path: path.to_owned(),
            source: ImportError::Refused { line: 0, source },
        })?;
    Ok(if skipped.is_empty() {
        LoadOutcome::Loaded(loaded)
    } else {
        LoadOutcome::Partial { loaded, skipped }
    })
}
