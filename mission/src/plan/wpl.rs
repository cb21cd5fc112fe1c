//! # wpl — the `QGC WPL 110` mission text format
//!
//! The format MAVProxy and pymavlink's `mavwp` (`MAVWPLoader.load`/`save`), Mission Planner and
//! QGroundControl's legacy import use. Line 1 is the header `QGC WPL 110`; each further line is
//! one item with 12 fields:
//!
//! `INDEX CURRENT_WP COORD_FRAME COMMAND PARAM1 PARAM2 PARAM3 PARAM4 X/LAT Y/LON Z/ALT AUTOCONTINUE`
//!
//! separated by tabs on write. On read, like `mavwp`, any whitespace separates fields and
//! blank lines and lines starting with `#` are skipped; the INDEX column must be an integer but
//! its value is not used (`mavwp` renumbers rows in file order too).
//!
//! ## How row 0 maps (home)
//! `mavwp`, MAVProxy and ArduPilot treat the first row as the home position, not as a mission
//! item. Our vehicle is PX4 style: mission item 0 is an ordinary item. So:
//! - **write**: row 0 is [`Plan::home`] (`0 0 0 16 0 0 0 0 lat lon alt_amsl 1`, frame 0 =
//!   `GLOBAL`); all zeros when the plan has no home. Item `i` of [`Plan::items`] follows as
//!   row `i + 1`.
//! - **read**: the first data row becomes [`Plan::home`] (its x, y, z; `None` if all three are
//!   0, as written for "no home"), and every following row becomes an item, in file order.
//!
//! A `DO_JUMP`'s param1 is a row number in the file (home = row 0, as ArduPilot counts) and an
//! index into [`Plan::items`] in memory: the reader subtracts 1, the writer adds 1.
//!
//! Numbers are written with Rust's shortest round-trip formatting, so reading a file this
//! module wrote and writing it again gives byte-identical text. NaN params (allowed by MAVLink)
//! are written `NaN`, which Python's `float()` reads. Geofence, rally points and the `.plan`
//! speed/vehicle fields have no place in this format: they are dropped on write and take their
//! defaults on read.

use super::{
    GeoPoint, Plan, PlanError, PlanItem, MAV_CMD_DO_JUMP, MAV_CMD_NAV_WAYPOINT, MAV_FRAME_GLOBAL,
};

/// The only header this module reads and writes.
pub const HEADER: &str = "QGC WPL 110";

/// Number of fields per item line.
pub const FIELDS: usize = 12;

fn err(line: usize, message: impl Into<String>) -> PlanError {
    PlanError::Wpl {
        line,
        message: message.into(),
    }
}

/// Parse `QGC WPL 110` text.
pub fn from_str(text: &str) -> Result<Plan, PlanError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l));
    let header = match lines.next() {
        Some((_, l)) => l.trim(),
        None => {
            return Err(err(
                1,
                format!("empty file; expected the header `{HEADER}`"),
            ))
        }
    };
    if header != HEADER {
        let shown: String = header.chars().take(40).collect();
        return Err(err(
            1,
            format!("unsupported header `{shown}`; expected `{HEADER}`"),
        ));
    }
    let mut plan = Plan::default();
    // Line number of each item row (for errors found after all rows are read).
    let mut item_lines: Vec<usize> = Vec::new();
    let mut seen_home_row = false;
    for (line_no, raw) in lines {
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = line.split_whitespace().collect();
        if fields.len() != FIELDS {
            return Err(err(
                line_no,
                format!(
                    "expected {FIELDS} tab-separated fields, found {}",
                    fields.len()
                ),
            ));
        }
        let row = parse_row(line_no, &fields)?;
        if !seen_home_row {
            seen_home_row = true;
            // The home altitude is read at f64 precision (items' z is a float32 as on the wire).
            let alt_m = parse_f64(line_no, 10, fields[10])?;
            if row.x_lat_deg == 0.0 && row.y_lon_deg == 0.0 && alt_m == 0.0 {
                plan.home = None;
            } else {
                let home = GeoPoint {
                    lat_deg: row.x_lat_deg,
                    lon_deg: row.y_lon_deg,
                    alt_m,
                };
                home.check()
                    .map_err(|m| err(line_no, format!("home row: {m}")))?;
                plan.home = Some(home);
            }
        } else {
            let mut row = row;
            row.check().map_err(|m| err(line_no, m))?;
            if row.command == MAV_CMD_DO_JUMP {
                // In the file the target is a row number (home = row 0); in a Plan, an index.
                if !(row.param1 >= 1.0 && row.param1.fract() == 0.0) {
                    return Err(err(
                        line_no,
                        format!("DO_JUMP target row {} is not an item row (≥ 1)", row.param1),
                    ));
                }
                row.param1 -= 1.0;
            }
            plan.items.push(row);
            item_lines.push(line_no);
        }
    }
    // A DO_JUMP may name a row further down, so its target is checked once all rows are in.
    let rows = plan.items.len();
    for (it, &line_no) in plan.items.iter().zip(&item_lines) {
        if it.command == MAV_CMD_DO_JUMP && it.param1 as usize >= rows {
            return Err(err(
                line_no,
                format!(
                    "DO_JUMP target row {} is not an item row (the file has rows 1..={rows})",
                    it.param1 + 1.0
                ),
            ));
        }
    }
    Ok(plan)
}

const NAMES: [&str; FIELDS] = [
    "INDEX",
    "CURRENT_WP",
    "COORD_FRAME",
    "COMMAND",
    "PARAM1",
    "PARAM2",
    "PARAM3",
    "PARAM4",
    "X/LATITUDE",
    "Y/LONGITUDE",
    "Z/ALTITUDE",
    "AUTOCONTINUE",
];

fn parse_int<T: std::str::FromStr>(
    line: usize,
    col: usize,
    s: &str,
    range: &str,
) -> Result<T, PlanError> {
    s.parse::<T>().map_err(|_| {
        err(
            line,
            format!(
                "field {} ({}) `{s}` is not an integer in {range}",
                col + 1,
                NAMES[col]
            ),
        )
    })
}

fn parse_bool(line: usize, col: usize, s: &str) -> Result<bool, PlanError> {
    match s {
        "0" => Ok(false),
        "1" => Ok(true),
        _ => Err(err(
            line,
            format!("field {} ({}) `{s}` must be 0 or 1", col + 1, NAMES[col]),
        )),
    }
}

fn parse_f64(line: usize, col: usize, s: &str) -> Result<f64, PlanError> {
    s.parse::<f64>().map_err(|_| {
        err(
            line,
            format!("field {} ({}) `{s}` is not a number", col + 1, NAMES[col]),
        )
    })
}

fn parse_f32(line: usize, col: usize, s: &str) -> Result<f32, PlanError> {
    s.parse::<f32>().map_err(|_| {
        err(
            line,
            format!("field {} ({}) `{s}` is not a number", col + 1, NAMES[col]),
        )
    })
}

fn parse_row(line: usize, f: &[&str]) -> Result<PlanItem, PlanError> {
    let _index: u32 = parse_int(line, 0, f[0], "0..=4294967295")?;
    Ok(PlanItem {
        current: parse_bool(line, 1, f[1])?,
        frame: parse_int(line, 2, f[2], "0..=255")?,
        command: parse_int(line, 3, f[3], "0..=65535")?,
        param1: parse_f32(line, 4, f[4])?,
        param2: parse_f32(line, 5, f[5])?,
        param3: parse_f32(line, 6, f[6])?,
        param4: parse_f32(line, 7, f[7])?,
        x_lat_deg: parse_f64(line, 8, f[8])?,
        y_lon_deg: parse_f64(line, 9, f[9])?,
        z_m: parse_f32(line, 10, f[10])?,
        autocontinue: parse_bool(line, 11, f[11])?,
    })
}

fn push_row(out: &mut String, index: usize, it: &PlanItem) {
    use std::fmt::Write as _;
    // Writing to a String cannot fail.
    let _ = writeln!(
        out,
        "{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}",
        index,
        u8::from(it.current),
        it.frame,
        it.command,
        it.param1,
        it.param2,
        it.param3,
        it.param4,
        it.x_lat_deg,
        it.y_lon_deg,
        it.z_m,
        u8::from(it.autocontinue)
    );
}

/// Write a plan as `QGC WPL 110` text (home in row 0, items from row 1; see the module docs).
pub fn to_string(plan: &Plan) -> Result<String, PlanError> {
    plan.validate()?;
    let mut out = String::with_capacity(64 * (plan.items.len() + 2));
    out.push_str(HEADER);
    out.push('\n');
    {
        use std::fmt::Write as _;
        // Row 0 = home, frame GLOBAL (altitude AMSL), written at f64 precision.
        let (lat, lon, alt) = plan
            .home
            .map_or((0.0, 0.0, 0.0), |h| (h.lat_deg, h.lon_deg, h.alt_m));
        let _ = writeln!(
            out,
            "0\t0\t{MAV_FRAME_GLOBAL}\t{MAV_CMD_NAV_WAYPOINT}\t0\t0\t0\t0\t{lat}\t{lon}\t{alt}\t1"
        );
    }
    for (i, it) in plan.items.iter().enumerate() {
        if it.command == MAV_CMD_DO_JUMP {
            let mut row = *it;
            // Item index → row number (row 0 is home).
            row.param1 += 1.0;
            push_row(&mut out, i + 1, &row);
        } else {
            push_row(&mut out, i + 1, it);
        }
    }
    Ok(out)
}
