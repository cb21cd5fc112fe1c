//! # Results rows: the columns of `results.csv` / `results.parquet`, and their CSV text
//!
//! Input: a [`Campaign`] (its axes, its base scenario's metric windows). Output: the
//! [`Schema`] (column names and types, fixed before any run) and [`Row`]s, written as one
//! CSV record per line ([`Row::to_csv`]) and read back exactly ([`Schema::parse_line`]).
//!
//! Columns, in order:
//!
//! | column | type | what |
//! |---|---|---|
//! | `index` | int | run number in the whole campaign (0-based; see `campaign`) |
//! | `point` | int | number of the (grid, sample) point: runs sharing it differ only by controller, sensing or seed |
//! | `controller` | text | the controller asked for (or the scenario's) |
//! | `sensing` | text | the sensing profile asked for, else the scenario's (`ideal` by default) |
//! | `sample` | int | Monte Carlo sample of the random axes |
//! | `replicate` | int | seed replicate |
//! | `seed` | int | the run's `plant.seed` (sensor noise, random gusts) |
//! | one per axis, named by its key | int, float, bool or text | the axis's value (arrays and tables as inline TOML text) |
//! | `rate_hz` | float | control rate, Hz |
//! | `model` | text | plant model flown (empty if the run could not be set up) |
//! | `status` | text | `ok`, `diverged` (the plant state went non-finite or singular: the run stopped), `incomplete` (a plan not finished within the duration), `error` (the run could not be set up; see `error`), `panic` (a bug: the runner panicked; see `error`) |
//! | `error` | text | why, for every status but `ok` |
//! | `stopped_at_s` | float | simulated time at which a diverged run stopped, s |
//! | `<window>.<metric>` | float | every field of every metrics window (`metrics.json`'s, same names and units: degrees, m, s, m/s²); empty = unknown (`null` in `metrics.json`) |
//!
//! CSV text: RFC 4180 (`,`, fields with `,` or `"` in double quotes, `""` for a quote), one
//! record per line (line breaks inside error texts become `; `), UTF-8, `\n` line ends.
//! Numbers: floats in Rust's shortest round-trip form (`0.1`, `2`, `0.000001`; never an
//! exponent), so a parser reading them gets the very same `f64` bits; empty field = null.

use super::campaign::{value_text, Campaign, ValueKind};
use crate::metrics::{self, MetricOptions, Window};
use crate::report::ordered::Ordered;

/// A column's type.
pub type ColumnKind = ValueKind;

/// One column.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Column {
    /// Name (header text).
    pub name: String,
    /// Type.
    pub kind: ColumnKind,
}

/// A cell.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// Unknown / not applicable (empty CSV field, parquet null).
    Null,
    /// A whole number.
    Int(i64),
    /// A number.
    Float(f64),
    /// true / false.
    Bool(bool),
    /// Text (never empty: empty text is [`Value::Null`]).
    Text(String),
}

impl Value {
    /// Text, or null when empty.
    pub fn text(s: impl Into<String>) -> Value {
        let s: String = s.into();
        if s.is_empty() {
            Value::Null
        } else {
            Value::Text(s)
        }
    }

    /// The value as a number (ints and floats; bools as 0/1), if it is one.
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Value::Int(i) => Some(*i as f64),
            Value::Float(f) => Some(*f),
            Value::Bool(b) => Some(f64::from(u8::from(*b))),
            _ => None,
        }
    }

    /// The value as text (null → empty).
    pub fn as_text(&self) -> String {
        match self {
            Value::Null => String::new(),
            Value::Int(i) => i.to_string(),
            Value::Float(f) => format!("{f}"),
            Value::Bool(b) => b.to_string(),
            Value::Text(s) => s.clone(),
        }
    }

    /// The cell of an axis value of kind `kind`.
    pub fn of_toml(v: &toml::Value, kind: ColumnKind) -> Value {
        match (kind, v) {
            (ValueKind::Int, toml::Value::Integer(i)) => Value::Int(*i),
            (ValueKind::Float, toml::Value::Integer(i)) => Value::Float(*i as f64),
            (ValueKind::Float, toml::Value::Float(f)) => Value::Float(*f),
            (ValueKind::Bool, toml::Value::Boolean(b)) => Value::Bool(*b),
            (_, other) => Value::text(value_text(other)),
        }
    }
}

/// A row: one value per schema column.
#[derive(Debug, Clone, PartialEq)]
pub struct Row(pub Vec<Value>);

/// The metrics windows a run of `campaign` reports, in order: a plan scenario's `flight`
/// and `airborne` windows (added by `plan_run`), then the scenario's own.
pub fn window_names(campaign: &Campaign) -> Vec<String> {
    let scn = campaign.base_scenario();
    let mut names: Vec<String> = Vec::new();
    if scn.plan.is_some() {
        names.extend(["flight".to_string(), "airborne".to_string()]);
    }
    for w in &scn.windows {
        if !names.contains(&w.name) {
            names.push(w.name.clone());
        }
    }
    names
}

/// The fields of a metrics window, in `metrics.json` order (without name and bounds).
pub fn metric_fields() -> Vec<String> {
    let w = Window {
        name: String::new(),
        start_s: 0.0,
        end_s: 1.0,
    };
    let opt = MetricOptions {
        include_td: true,
        gravity_m_s2: 9.81,
    };
    let m = metrics::window_metrics(&[], &w, &opt);
    let text = serde_json::to_string(&m).expect("metrics serialise");
    match Ordered::parse(&text) {
        Ok(Ordered::Map(fields)) => fields
            .into_iter()
            .map(|(k, _)| k)
            .filter(|k| !["name", "start_s", "end_s"].contains(&k.as_str()))
            .collect(),
        _ => Vec::new(),
    }
}

/// The identifying columns before the axes.
pub const ID_COLUMNS: [(&str, ColumnKind); 7] = [
    ("index", ValueKind::Int),
    ("point", ValueKind::Int),
    ("controller", ValueKind::Text),
    ("sensing", ValueKind::Text),
    ("sample", ValueKind::Int),
    ("replicate", ValueKind::Int),
    ("seed", ValueKind::Int),
];

/// The outcome columns after the axes.
pub const OUTCOME_COLUMNS: [(&str, ColumnKind); 5] = [
    ("rate_hz", ValueKind::Float),
    ("model", ValueKind::Text),
    ("status", ValueKind::Text),
    ("error", ValueKind::Text),
    ("stopped_at_s", ValueKind::Float),
];

/// The columns of a campaign's results.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Schema {
    /// Every column, in order.
    pub columns: Vec<Column>,
    /// Number of axis columns (after [`ID_COLUMNS`]).
    pub n_axes: usize,
    /// The metric windows, and the metric fields of each.
    pub windows: Vec<String>,
    /// The metric fields.
    pub fields: Vec<String>,
}

/// A results line that cannot be read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("line {line}: {reason}")]
pub struct LineError {
    /// 1-based line number in the file.
    pub line: usize,
    /// What is wrong.
    pub reason: String,
}

impl Schema {
    /// The schema of `campaign`'s results; an error if two columns would share a name.
    pub fn of(campaign: &Campaign) -> Result<Schema, String> {
        let mut columns: Vec<Column> = ID_COLUMNS
            .iter()
            .map(|(n, k)| Column {
                name: n.to_string(),
                kind: *k,
            })
            .collect();
        for a in &campaign.axes {
            columns.push(Column {
                name: a.key.as_str().to_string(),
                kind: a.kind,
            });
        }
        columns.extend(OUTCOME_COLUMNS.iter().map(|(n, k)| Column {
            name: n.to_string(),
            kind: *k,
        }));
        let windows = window_names(campaign);
        let fields = metric_fields();
        for w in &windows {
            for f in &fields {
                columns.push(Column {
                    name: format!("{w}.{f}"),
                    kind: ValueKind::Float,
                });
            }
        }
        for (i, c) in columns.iter().enumerate() {
            if columns[..i].iter().any(|d| d.name == c.name) {
                return Err(format!(
                    "two results columns would be named `{}` (an axis key equal to a column name or a window `name.field`)",
                    c.name
                ));
            }
        }
        Ok(Schema {
            columns,
            n_axes: campaign.axes.len(),
            windows,
            fields,
        })
    }

    /// The header line (no line end).
    pub fn header(&self) -> String {
        self.columns
            .iter()
            .map(|c| quote(&c.name))
            .collect::<Vec<_>>()
            .join(",")
    }

    /// Position of column `name`.
    pub fn position(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c.name == name)
    }

    /// The metric column names, in order.
    pub fn metric_columns(&self) -> impl Iterator<Item = &str> {
        self.columns[ID_COLUMNS.len() + self.n_axes + OUTCOME_COLUMNS.len()..]
            .iter()
            .map(|c| c.name.as_str())
    }

    /// The axis columns.
    pub fn axis_columns(&self) -> &[Column] {
        &self.columns[ID_COLUMNS.len()..ID_COLUMNS.len() + self.n_axes]
    }

    /// Reads one results line (`line_no` for messages).
    pub fn parse_line(&self, line: &str, line_no: usize) -> Result<Row, LineError> {
        let err = |reason: String| LineError {
            line: line_no,
            reason,
        };
        let fields = split_record(line).map_err(err)?;
        if fields.len() != self.columns.len() {
            return Err(err(format!(
                "expected {} fields, found {}",
                self.columns.len(),
                fields.len()
            )));
        }
        let mut row = Vec::with_capacity(fields.len());
        for (c, f) in self.columns.iter().zip(fields) {
            let v =
                if f.is_empty() {
                    Value::Null
                } else {
                    match c.kind {
                        ValueKind::Int => Value::Int(f.parse().map_err(|_| {
                            err(format!("column `{}`: `{f}` is not a whole number", c.name))
                        })?),
                        ValueKind::Float => Value::Float(f.parse().map_err(|_| {
                            err(format!("column `{}`: `{f}` is not a number", c.name))
                        })?),
                        ValueKind::Bool => Value::Bool(match f.as_str() {
                            "true" => true,
                            "false" => false,
                            _ => {
                                return Err(err(format!(
                                    "column `{}`: `{f}` is not true/false",
                                    c.name
                                )))
                            }
                        }),
                        ValueKind::Text => Value::Text(f),
                    }
                };
            row.push(v);
        }
        if !matches!(row[0], Value::Int(i) if i >= 0) {
            return Err(err("column `index`: missing".into()));
        }
        Ok(Row(row))
    }
}

impl Row {
    /// The run number (column `index`).
    pub fn index(&self) -> u64 {
        match self.0.first() {
            Some(Value::Int(i)) => *i as u64,
            _ => u64::MAX,
        }
    }

    /// The CSV record (no line end).
    pub fn to_csv(&self) -> String {
        let mut s = String::with_capacity(16 * self.0.len());
        for (i, v) in self.0.iter().enumerate() {
            if i > 0 {
                s.push(',');
            }
            match v {
                Value::Text(t) => s.push_str(&quote(t)),
                other => s.push_str(&other.as_text()),
            }
        }
        s
    }

    /// The row as a JSON object (column → value; null for unknown).
    pub fn to_json(&self, schema: &Schema) -> serde_json::Value {
        let mut m = serde_json::Map::new();
        for (c, v) in schema.columns.iter().zip(&self.0) {
            let j = match v {
                Value::Null => serde_json::Value::Null,
                Value::Int(i) => serde_json::json!(i),
                Value::Float(f) => serde_json::json!(f),
                Value::Bool(b) => serde_json::json!(b),
                Value::Text(t) => serde_json::json!(t),
            };
            m.insert(c.name.clone(), j);
        }
        serde_json::Value::Object(m)
    }
}

/// One line of text: line breaks (and the spaces around them) become `; `.
pub fn one_line(s: &str) -> String {
    let parts: Vec<&str> = s.lines().map(str::trim).filter(|l| !l.is_empty()).collect();
    parts.join("; ")
}

/// A CSV field: quoted when it holds `,`, `"` or a line break.
pub fn quote(s: &str) -> String {
    let s = if s.contains(['\n', '\r']) {
        one_line(s)
    } else {
        s.to_string()
    };
    if s.contains([',', '"']) || s.starts_with(' ') || s.ends_with(' ') {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s
    }
}

/// Splits one CSV record (RFC 4180 quoting, no line breaks inside).
pub fn split_record(line: &str) -> Result<Vec<String>, String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut chars = line.chars().peekable();
    let mut quoted = false;
    let mut at_start = true;
    while let Some(c) = chars.next() {
        if quoted {
            if c == '"' {
                if chars.peek() == Some(&'"') {
                    chars.next();
                    cur.push('"');
                } else {
                    quoted = false;
                    match chars.peek() {
                        None | Some(',') => {}
                        Some(x) => return Err(format!("`{x}` after a closing quote")),
                    }
                }
            } else {
                cur.push(c);
            }
            continue;
        }
        match c {
            '"' if at_start => {
                quoted = true;
                at_start = false;
            }
            '"' => return Err("a quote inside an unquoted field".into()),
            ',' => {
                out.push(std::mem::take(&mut cur));
                at_start = true;
            }
            c => {
                cur.push(c);
                at_start = false;
            }
        }
    }
    if quoted {
        return Err("an unterminated quoted field".into());
    }
    out.push(cur);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_fields_round_trip() {
        let fields = ["plain", "a,b", "say \"hi\"", "", " x", "[0.0, 30.0]"];
        let line = fields
            .iter()
            .map(|f| quote(f))
            .collect::<Vec<_>>()
            .join(",");
        assert_eq!(split_record(&line).unwrap(), fields);
        assert_eq!(quote("two\n  lines\n"), "two; lines");
        assert!(split_record("\"open").is_err());
        assert!(split_record("a\"b").is_err());
    }

    #[test]
    fn floats_are_written_exactly() {
        for x in [
            0.1 + 0.2,
            1e-7,
            123456.789,
            -0.0,
            2.0,
            1e21,
            f64::MIN_POSITIVE,
        ] {
            let t = Value::Float(x).as_text();
            let back: f64 = t.parse().unwrap();
            assert_eq!(back.to_bits(), x.to_bits(), "{t}");
            assert!(!t.contains('e'), "{t}");
        }
    }

    #[test]
    fn metric_fields_follow_metrics_json() {
        let f = metric_fields();
        assert_eq!(f.first().map(String::as_str), Some("swing_settle_2deg_s"));
        assert!(f.iter().any(|x| x == "td_z_final"));
        assert!(!f.iter().any(|x| x == "name"));
    }
}
