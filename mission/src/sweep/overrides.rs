//! # Overrides: set a value at a dotted key path of a scenario's TOML tree
//!
//! Input: a TOML table (a parsed scenario file), a key path and a value. Output: the table
//! with that value in place, or an [`OverrideError`] naming the key.
//!
//! Key syntax ([`KeyPath::parse`]): table names and keys joined by `.`, each optionally
//! followed by one or more `[i]` array indices, e.g. `plant.physical.payload_mass_kg`,
//! `params.ADRC_KP_X`, `initial.swing_deg` (the whole array), `initial.swing_deg[1]` (φ_l
//! alone), `metrics.window[0].end_s`. A missing table on the way is created (the base
//! scenario need not have `[plant.physical]` to sweep the payload mass); an index must name
//! an element the base scenario already has (there is no default to fill the others with).
//! Whether the key exists at all is not decided here: the scenario parser rejects unknown
//! keys and wrong types once the override is applied, naming the key.
//! Quoted keys containing `.` are not supported (no scenario key has one).

use std::fmt;

/// One step of a key path: a table key, then array indices.
#[derive(Debug, Clone, PartialEq, Eq)]
struct Segment {
    key: String,
    indices: Vec<usize>,
}

/// A parsed dotted key path.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct KeyPath {
    text: String,
    segments: Vec<Segment>,
}

/// A key path that cannot be parsed or applied.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("`{key}`: {reason}")]
pub struct OverrideError {
    /// The key path as written.
    pub key: String,
    /// What is wrong.
    pub reason: String,
}

impl fmt::Display for KeyPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.text)
    }
}

fn is_bare_key_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_' || c == '-'
}

impl KeyPath {
    /// Parses `a.b[1].c`.
    pub fn parse(text: &str) -> Result<Self, OverrideError> {
        let err = |reason: String| OverrideError {
            key: text.to_string(),
            reason,
        };
        if text.trim().is_empty() {
            return Err(err("empty key".into()));
        }
        let mut segments = Vec::new();
        for part in text.split('.') {
            let (key, mut rest) = match part.find('[') {
                Some(i) => (&part[..i], &part[i..]),
                None => (part, ""),
            };
            if key.is_empty() || !key.chars().all(is_bare_key_char) {
                return Err(err(format!(
                    "`{part}` is not a key (ASCII letters, digits, '_' or '-', then optional [index])"
                )));
            }
            let mut indices = Vec::new();
            while !rest.is_empty() {
                let close = rest
                    .find(']')
                    .filter(|_| rest.starts_with('['))
                    .ok_or_else(|| err(format!("malformed index in `{part}`")))?;
                let n: usize = rest[1..close].parse().map_err(|_| {
                    err(format!("index `{}` is not a whole number", &rest[1..close]))
                })?;
                indices.push(n);
                rest = &rest[close + 1..];
            }
            segments.push(Segment {
                key: key.to_string(),
                indices,
            });
        }
        Ok(KeyPath {
            text: text.to_string(),
            segments,
        })
    }

    /// The key path as written.
    pub fn as_str(&self) -> &str {
        &self.text
    }

    /// The first key (the scenario's top-level table, e.g. `plant`).
    pub fn root(&self) -> &str {
        &self.segments[0].key
    }

    /// True if `self` and `other` can touch the same value (one is a prefix of the other).
    pub fn overlaps(&self, other: &KeyPath) -> bool {
        let (a, b) = (self.tokens(), other.tokens());
        let n = a.len().min(b.len());
        a[..n] == b[..n]
    }

    /// The path as a flat list of keys and indices.
    fn tokens(&self) -> Vec<(Option<&str>, usize)> {
        let mut v = Vec::new();
        for seg in &self.segments {
            v.push((Some(seg.key.as_str()), 0));
            v.extend(seg.indices.iter().map(|&i| (None, i)));
        }
        v
    }

    /// Sets `value` at this path in `root`, creating missing tables on the way.
    pub fn set(&self, root: &mut toml::Table, value: toml::Value) -> Result<(), OverrideError> {
        let err = |reason: String| OverrideError {
            key: self.text.clone(),
            reason,
        };
        let mut table = root;
        let last = self.segments.len() - 1;
        let mut value = Some(value);
        for (si, seg) in self.segments.iter().enumerate() {
            let here = self.prefix(si, 0);
            if seg.indices.is_empty() {
                if si == last {
                    table.insert(seg.key.clone(), value.take().expect("set once"));
                    return Ok(());
                }
                let entry = table
                    .entry(seg.key.clone())
                    .or_insert_with(|| toml::Value::Table(toml::Table::new()));
                table = match entry {
                    toml::Value::Table(t) => t,
                    other => {
                        return Err(err(format!(
                            "`{here}` is a {}, not a table",
                            other.type_str()
                        )))
                    }
                };
                continue;
            }
            let mut slot = table.get_mut(&seg.key).ok_or_else(|| {
                err(format!(
                    "`{here}` is not set in the base scenario, so it has no element to index \
                     (set the whole value instead)"
                ))
            })?;
            for (ii, &i) in seg.indices.iter().enumerate() {
                let at = self.prefix(si, ii);
                let arr = match slot {
                    toml::Value::Array(a) => a,
                    other => {
                        return Err(err(format!(
                            "`{at}` is a {}, not an array",
                            other.type_str()
                        )))
                    }
                };
                let len = arr.len();
                slot = arr.get_mut(i).ok_or_else(|| {
                    err(format!(
                        "index {i} is out of range: `{at}` has {len} element{} in the base scenario",
                        if len == 1 { "" } else { "s" }
                    ))
                })?;
            }
            if si == last {
                *slot = value.take().expect("set once");
                return Ok(());
            }
            table = match slot {
                toml::Value::Table(t) => t,
                other => {
                    return Err(err(format!(
                        "`{}` is a {}, not a table",
                        self.prefix(si, seg.indices.len()),
                        other.type_str()
                    )))
                }
            };
        }
        unreachable!("a key path has at least one segment")
    }

    /// The path text up to segment `si` with its first `n_idx` indices.
    fn prefix(&self, si: usize, n_idx: usize) -> String {
        let mut s = String::new();
        for (k, seg) in self.segments[..=si].iter().enumerate() {
            if k > 0 {
                s.push('.');
            }
            s.push_str(&seg.key);
            let n = if k == si { n_idx } else { seg.indices.len() };
            for i in &seg.indices[..n] {
                s.push_str(&format!("[{i}]"));
            }
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(text: &str) -> toml::Table {
        toml::from_str(text).unwrap()
    }

    #[test]
    fn sets_creates_tables_and_indexes_arrays() {
        let mut t = table(
            "[initial]\nswing_deg = [0.0, 30.0]\n[plant]\nphysics_rate_hz = 1000.0\n\
             [[metrics.window]]\nname = \"all\"\nend_s = 60.0\n",
        );
        KeyPath::parse("plant.physical.payload_mass_kg")
            .unwrap()
            .set(&mut t, toml::Value::Float(0.25))
            .unwrap();
        KeyPath::parse("initial.swing_deg[1]")
            .unwrap()
            .set(&mut t, toml::Value::Float(10.0))
            .unwrap();
        KeyPath::parse("metrics.window[0].end_s")
            .unwrap()
            .set(&mut t, toml::Value::Float(20.0))
            .unwrap();
        assert_eq!(
            t["plant"]["physical"]["payload_mass_kg"].as_float(),
            Some(0.25)
        );
        assert_eq!(t["initial"]["swing_deg"][1].as_float(), Some(10.0));
        assert_eq!(t["metrics"]["window"][0]["end_s"].as_float(), Some(20.0));
    }

    #[test]
    fn errors_name_the_key() {
        let mut t = table("[initial]\nswing_deg = [0.0, 30.0]\nyaw_deg = 0.0\n");
        let e = KeyPath::parse("initial.swing_deg[2]")
            .unwrap()
            .set(&mut t, toml::Value::Float(1.0))
            .unwrap_err();
        assert!(
            e.to_string().contains("initial.swing_deg[2]") && e.reason.contains("2 elements"),
            "{e}"
        );
        let e = KeyPath::parse("initial.yaw_deg.x")
            .unwrap()
            .set(&mut t, toml::Value::Float(1.0))
            .unwrap_err();
        assert!(e.reason.contains("`initial.yaw_deg` is a float"), "{e}");
        let e = KeyPath::parse("initial.velocity_m_s[0]")
            .unwrap()
            .set(&mut t, toml::Value::Float(1.0))
            .unwrap_err();
        assert!(e.reason.contains("not set in the base scenario"), "{e}");
        for bad in ["", "a..b", "a.b[x]", "a[1", "a b"] {
            assert!(KeyPath::parse(bad).is_err(), "{bad:?}");
        }
    }

    #[test]
    fn overlap_is_prefix_relation() {
        let p = |s| KeyPath::parse(s).unwrap();
        assert!(p("initial.swing_deg").overlaps(&p("initial.swing_deg[1]")));
        assert!(p("plant").overlaps(&p("plant.physical.payload_mass_kg")));
        assert!(!p("initial.swing_deg[0]").overlaps(&p("initial.swing_deg[1]")));
        assert!(!p("plant.physical.payload_mass_kg").overlaps(&p("plant.physical.cable_length_m")));
    }
}
