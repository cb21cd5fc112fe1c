//! # `sim_bridge --trace FILE`: the plant's truth per exchange, as CSV
//!
//! One row per exchange (in-house and PX4 links) or per frame (ArduPilot): the truth when
//! the frame is sampled (paper frames, SI, radians) and the rotor commands in use for the
//! interval that ended there (plant rotor numbering, 0..1; zero while disarmed). The
//! payload's swing (θ_l, φ_l), the cable state (taut 0/1) and its tension are columns, so a
//! PX4 or ArduPilot flight's payload is on record even though those autopilots never see it.
//! A restarted PX4 or ArduPilot starts a new session, written to a file of its own
//! ([`session_path`]: `run.csv`, then `run-2.csv`, …), each starting at t = 0.

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::truth::Truth;

/// The CSV header (column names carry their units).
pub const TRACE_HEADER: &str = "time_s,x_m,y_m,z_m,vx_m_s,vy_m_s,vz_m_s,roll_rad,pitch_rad,yaw_rad,theta_l_rad,phi_l_rad,taut,tension_n,cmd1,cmd2,cmd3,cmd4,armed";

/// Write one row: `truth` and the commands `cmd` (plant rotors 1..4) with the armed flag.
pub fn write_trace_row(
    w: &mut impl Write,
    truth: &Truth,
    cmd: &[f64; 4],
    armed: bool,
) -> std::io::Result<()> {
    let v = &truth.vehicle;
    let p = &truth.payload;
    writeln!(
        w,
        "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
        truth.time_s,
        v.position_m[0],
        v.position_m[1],
        v.position_m[2],
        v.velocity_m_s[0],
        v.velocity_m_s[1],
        v.velocity_m_s[2],
        v.euler_rad[0],
        v.euler_rad[1],
        v.euler_rad[2],
        p.swing_rad[0],
        p.swing_rad[1],
        u8::from(truth.cable.taut),
        truth.cable.tension_n,
        cmd[0],
        cmd[1],
        cmd[2],
        cmd[3],
        u8::from(armed),
    )
}

/// The file of session `n` (1-based) of a trace to `base`: `base` itself for the first,
/// `stem-n.ext` for the others.
pub fn session_path(base: &Path, n: u32) -> PathBuf {
    if n <= 1 {
        return base.to_path_buf();
    }
    let stem = base
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let name = match base.extension() {
        Some(ext) => format!("{stem}-{n}.{}", ext.to_string_lossy()),
        None => format!("{stem}-{n}"),
    };
    base.with_file_name(name)
}

/// A trace file being written (buffered); errors stop it with a message, never the run.
#[derive(Debug)]
pub struct TraceFile {
    path: PathBuf,
    w: Option<std::io::BufWriter<std::fs::File>>,
}

impl TraceFile {
    /// Create `path` and write the header.
    pub fn create(path: &Path) -> Result<Self, String> {
        let f = std::fs::File::create(path)
            .map_err(|e| format!("cannot create {}: {e}", path.display()))?;
        let mut w = std::io::BufWriter::new(f);
        writeln!(w, "{TRACE_HEADER}").map_err(|e| format!("{}: {e}", path.display()))?;
        Ok(Self {
            path: path.to_path_buf(),
            w: Some(w),
        })
    }

    /// Append a row; on a write error the trace stops and the error is returned once.
    pub fn row(&mut self, truth: &Truth, cmd: &[f64; 4], armed: bool) -> Result<(), String> {
        let Some(w) = self.w.as_mut() else {
            return Ok(());
        };
        if let Err(e) = write_trace_row(w, truth, cmd, armed) {
            self.w = None;
            return Err(format!("trace {}: {e}; tracing stops", self.path.display()));
        }
        Ok(())
    }

    /// Flush to disk.
    pub fn flush(&mut self) -> Result<(), String> {
        match self.w.as_mut() {
            Some(w) => w
                .flush()
                .map_err(|e| format!("trace {}: {e}", self.path.display())),
            None => Ok(()),
        }
    }
}
