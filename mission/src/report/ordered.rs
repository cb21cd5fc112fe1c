//! # ordered — JSON with object keys kept in file order, flattened to table rows
//!
//! `serde_json::Value` sorts object keys (without its `preserve_order` feature), which would
//! scramble `metrics.json`'s deliberate field order in the report. This reads JSON text into a
//! small tree that keeps keys in file order, and flattens it into (path, leaf) rows:
//! object keys joined with `.`; array elements named by their `name`/`window`/`label`/`id`
//! string when they have one (that key is then not repeated as a row), else `[i]`; arrays of
//! numbers stay one leaf.

use serde::de::{Deserialize, Deserializer, MapAccess, SeqAccess, Visitor};
use serde_json::Value;

/// Keys that name an array element.
const NAME_KEYS: [&str; 4] = ["name", "window", "label", "id"];

/// A JSON tree whose objects keep their key order.
#[derive(Debug, Clone, PartialEq)]
pub enum Ordered {
    /// null, bool, number, string.
    Leaf(Value),
    /// An array.
    Seq(Vec<Ordered>),
    /// An object, keys in file order.
    Map(Vec<(String, Ordered)>),
}

struct OrderedVisitor;

impl<'de> Visitor<'de> for OrderedVisitor {
    type Value = Ordered;

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("any JSON value")
    }
    fn visit_bool<E>(self, v: bool) -> Result<Ordered, E> {
        Ok(Ordered::Leaf(Value::Bool(v)))
    }
    fn visit_i64<E>(self, v: i64) -> Result<Ordered, E> {
        Ok(Ordered::Leaf(Value::from(v)))
    }
    fn visit_u64<E>(self, v: u64) -> Result<Ordered, E> {
        Ok(Ordered::Leaf(Value::from(v)))
    }
    fn visit_f64<E>(self, v: f64) -> Result<Ordered, E> {
        Ok(Ordered::Leaf(Value::from(v)))
    }
    fn visit_str<E>(self, v: &str) -> Result<Ordered, E> {
        Ok(Ordered::Leaf(Value::from(v)))
    }
    fn visit_string<E>(self, v: String) -> Result<Ordered, E> {
        Ok(Ordered::Leaf(Value::from(v)))
    }
    fn visit_unit<E>(self) -> Result<Ordered, E> {
        Ok(Ordered::Leaf(Value::Null))
    }
    fn visit_none<E>(self) -> Result<Ordered, E> {
        Ok(Ordered::Leaf(Value::Null))
    }
    fn visit_some<D: Deserializer<'de>>(self, d: D) -> Result<Ordered, D::Error> {
        Ordered::deserialize(d)
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Ordered, A::Error> {
        let mut v = Vec::new();
        while let Some(e) = seq.next_element()? {
            v.push(e);
        }
        Ok(Ordered::Seq(v))
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Ordered, A::Error> {
        let mut v = Vec::new();
        while let Some((k, x)) = map.next_entry::<String, Ordered>()? {
            v.push((k, x));
        }
        Ok(Ordered::Map(v))
    }
}

impl<'de> Deserialize<'de> for Ordered {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(OrderedVisitor)
    }
}

impl From<&Value> for Ordered {
    fn from(v: &Value) -> Self {
        match v {
            Value::Array(a) => Ordered::Seq(a.iter().map(Ordered::from).collect()),
            Value::Object(m) => Ordered::Map(
                m.iter()
                    .map(|(k, x)| (k.clone(), Ordered::from(x)))
                    .collect(),
            ),
            leaf => Ordered::Leaf(leaf.clone()),
        }
    }
}

impl Ordered {
    /// Parse JSON text keeping key order.
    pub fn parse(text: &str) -> Result<Ordered, serde_json::Error> {
        serde_json::from_str(text)
    }

    fn name(&self) -> Option<&str> {
        match self {
            Ordered::Map(m) => NAME_KEYS.iter().find_map(|k| {
                m.iter().find_map(|(kk, v)| match v {
                    Ordered::Leaf(Value::String(s)) if kk == k => Some(s.as_str()),
                    _ => None,
                })
            }),
            _ => None,
        }
    }

    /// Back to a `serde_json::Value` (object keys lose their order).
    pub fn to_value(&self) -> Value {
        match self {
            Ordered::Leaf(v) => v.clone(),
            Ordered::Seq(a) => Value::Array(a.iter().map(Ordered::to_value).collect()),
            Ordered::Map(m) => {
                Value::Object(m.iter().map(|(k, v)| (k.clone(), v.to_value())).collect())
            }
        }
    }

    /// Flatten into (path, leaf) rows in file order.
    pub fn flatten(&self) -> Vec<(String, Value)> {
        let mut out = Vec::new();
        self.walk(String::new(), &mut out);
        out
    }

    fn walk(&self, path: String, out: &mut Vec<(String, Value)>) {
        let join = |p: &str, k: &str| {
            if p.is_empty() {
                k.to_string()
            } else {
                format!("{p}.{k}")
            }
        };
        match self {
            Ordered::Map(m) if !m.is_empty() => {
                for (k, x) in m {
                    x.walk(join(&path, k), out);
                }
            }
            Ordered::Seq(a)
                if !a.is_empty()
                    && !a
                        .iter()
                        .all(|x| matches!(x, Ordered::Leaf(Value::Number(_)))) =>
            {
                for (i, x) in a.iter().enumerate() {
                    match (x.name(), x) {
                        (Some(name), Ordered::Map(m)) => {
                            let p = join(&path, name);
                            for (k, y) in m {
                                let is_name = NAME_KEYS.contains(&k.as_str())
                                    && matches!(y, Ordered::Leaf(Value::String(_)));
                                if !is_name {
                                    y.walk(join(&p, k), out);
                                }
                            }
                        }
                        _ => x.walk(format!("{path}[{i}]"), out),
                    }
                }
            }
            other => out.push((path, other.to_value())),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_keep_file_order_and_windows_are_named() {
        let o = Ordered::parse(
            r#"{"z": 1, "a": {"y": null, "b": [1, 2]},
                "windows": [{"name": "step", "t": 3.5}, {"q": true}]}"#,
        )
        .unwrap();
        let rows = o.flatten();
        let keys: Vec<&str> = rows.iter().map(|r| r.0.as_str()).collect();
        assert_eq!(keys, ["z", "a.y", "a.b", "windows.step.t", "windows[1].q"]);
        assert_eq!(rows[1].1, Value::Null);
        assert_eq!(rows[2].1, serde_json::json!([1, 2]));
    }
}
