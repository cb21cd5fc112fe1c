//! # table — a small numeric CSV reader, columns by header name
//!
//! Reads `trace.csv` (written by [`crate::trace`]) into named `f64` columns so the report does
//! not depend on column order. Input: CSV text with one header line of column names and
//! numeric rows (`,` separated, no quoting of numbers). Empty fields and `nan` read as NaN
//! (a gap in a plot); `true`/`false` read as 1/0 (e.g. a `taut` flag). Lines starting with
//! `#` and blank lines are skipped. Every malformed line is an error naming the file and line.

use super::ReportError;

/// Named numeric columns of equal length.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Table {
    names: Vec<String>,
    cols: Vec<Vec<f64>>,
}

fn csv_err(file: &str, line: usize, message: impl Into<String>) -> ReportError {
    ReportError::Csv {
        file: file.to_string(),
        line,
        message: message.into(),
    }
}

fn parse_field(s: &str) -> Option<f64> {
    let s = s.trim();
    if s.is_empty() {
        return Some(f64::NAN);
    }
    match s {
        "true" | "True" | "TRUE" => return Some(1.0),
        "false" | "False" | "FALSE" => return Some(0.0),
        _ => {}
    }
    s.parse::<f64>().ok()
}

impl Table {
    /// Parse CSV text; `file` names the source in error messages.
    pub fn parse(text: &str, file: &str) -> Result<Table, ReportError> {
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let mut lines = text
            .lines()
            .enumerate()
            .map(|(i, l)| (i + 1, l.trim_end_matches('\r')))
            .filter(|(_, l)| !l.trim().is_empty() && !l.starts_with('#'));
        let (hline, header) = lines
            .next()
            .ok_or_else(|| csv_err(file, 1, "empty file: no header line"))?;
        let names: Vec<String> = header
            .split(',')
            .map(|s| s.trim().trim_matches('"').to_string())
            .collect();
        for (i, n) in names.iter().enumerate() {
            if n.is_empty() {
                return Err(csv_err(
                    file,
                    hline,
                    format!("column {} has an empty name", i + 1),
                ));
            }
            if names[..i].contains(n) {
                return Err(csv_err(file, hline, format!("duplicate column name `{n}`")));
            }
            if parse_field(n).is_some_and(f64::is_finite) {
                return Err(csv_err(
                    file,
                    hline,
                    format!(
                        "the first line must be a header of column names, found the number `{n}`"
                    ),
                ));
            }
        }
        let mut cols = vec![Vec::new(); names.len()];
        for (line_no, line) in lines {
            let mut count = 0;
            for (i, field) in line.split(',').enumerate() {
                count = i + 1;
                if i >= names.len() {
                    continue;
                }
                let v = parse_field(field).ok_or_else(|| {
                    csv_err(
                        file,
                        line_no,
                        format!("column `{}`: `{}` is not a number", names[i], field.trim()),
                    )
                })?;
                cols[i].push(v);
            }
            if count != names.len() {
                return Err(csv_err(
                    file,
                    line_no,
                    format!("expected {} fields, found {count}", names.len()),
                ));
            }
        }
        Ok(Table { names, cols })
    }

    /// Build from named columns (all the same length, names unique).
    pub fn from_columns(columns: Vec<(String, Vec<f64>)>) -> Result<Table, ReportError> {
        let mut t = Table::default();
        for (name, col) in columns {
            if t.names.contains(&name) {
                return Err(ReportError::Input(format!("duplicate column `{name}`")));
            }
            if let Some(first) = t.cols.first() {
                if first.len() != col.len() {
                    return Err(ReportError::Input(format!(
                        "column `{name}` has {} rows, expected {}",
                        col.len(),
                        first.len()
                    )));
                }
            }
            t.names.push(name);
            t.cols.push(col);
        }
        Ok(t)
    }

    /// Column names in file order.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// Number of data rows.
    pub fn rows(&self) -> usize {
        self.cols.first().map_or(0, Vec::len)
    }

    /// A column by name.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|i| self.cols[i].as_slice())
    }

    /// A column by name, or [`ReportError::MissingColumn`].
    pub fn require(&self, name: &str) -> Result<&[f64], ReportError> {
        self.column(name).ok_or_else(|| ReportError::MissingColumn {
            column: name.to_string(),
            available: self.names.join(", "),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn columns_by_name_in_any_order() {
        // Given a CSV with columns in an unusual order, a NaN gap and a boolean flag
        let t = Table::parse("z_m,time_s,taut\n1,0,true\n,0.1,false\n", "t.csv").unwrap();
        // Then columns are found by name
        assert_eq!(t.rows(), 2);
        assert_eq!(t.require("time_s").unwrap(), &[0.0, 0.1]);
        assert!(t.column("z_m").unwrap()[1].is_nan());
        assert_eq!(t.column("taut").unwrap(), &[1.0, 0.0]);
        assert!(matches!(
            t.require("x_m"),
            Err(ReportError::MissingColumn { .. })
        ));
    }

    #[test]
    fn bad_rows_name_the_line() {
        let e = Table::parse("a,b\n1,2\n3\n", "t.csv").unwrap_err();
        assert!(e.to_string().contains("line 3"), "{e}");
        let e = Table::parse("a,b\n1,x\n", "t.csv").unwrap_err();
        assert!(
            e.to_string().contains("line 2") && e.to_string().contains("`b`"),
            "{e}"
        );
        let e = Table::parse("", "t.csv").unwrap_err();
        assert!(e.to_string().contains("header"), "{e}");
        let e = Table::parse("1,2\n3,4\n", "t.csv").unwrap_err();
        assert!(e.to_string().contains("header"), "{e}");
    }
}
