//! # html — assemble the report page
//!
//! Input: runs and rendered figures. Output: one HTML5 document with inline CSS and inline SVG
//! (nothing external, opens offline): a header naming the runs, the figures in order
//! (`<figure id="fig-{id}">`, each SVG drawing its own title), the metrics table
//! (`id="metrics-table"`: one row per leaf of `metrics.json` in file order, one column per run,
//! null → "—") and the parameters table (`id="params-table"`). All text from files is
//! HTML-escaped.

use std::fmt::Write as _;

use super::plots::Figure;
use super::{format_value, RunData};

/// Escape text for HTML content and attribute values.
pub fn escape(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&#39;"),
            c => o.push(c),
        }
    }
    o
}

pub(crate) const CSS: &str =
    "body{font-family:system-ui,-apple-system,'Segoe UI',Roboto,sans-serif;\
margin:0 auto;max-width:1000px;padding:16px;color:#222;background:#fafafa}\
h1{font-size:1.6em;margin:.4em 0}h2{margin-top:1.6em;border-bottom:1px solid #ccc}\
.run{display:inline-block;padding:2px 10px;margin:2px;border-radius:10px;color:#fff}\
nav a{margin-right:10px;font-size:.9em}\
figure{margin:18px 0;background:#fff;border:1px solid #ddd;padding:6px}\
svg{max-width:100%;height:auto;display:block}\
.note{color:#a33;font-size:.9em;margin:4px}\
table{border-collapse:collapse;background:#fff;font-size:.9em}\
th,td{border:1px solid #ccc;padding:3px 8px;text-align:right}\
th:first-child,td:first-child{text-align:left;font-family:ui-monospace,monospace}\
thead th{background:#eee}footer{margin-top:2em;color:#777;font-size:.8em}";

/// Build the HTML document.
pub fn assemble(runs: &[RunData], figures: &[Figure]) -> String {
    let mut h = String::with_capacity(figures.iter().map(|f| f.svg.len()).sum::<usize>() + 16_384);
    let labels: Vec<String> = runs.iter().map(|r| escape(&r.label)).collect();
    let title = if runs.len() == 1 {
        format!("Slung-load flight report — {}", labels[0])
    } else {
        format!("Slung-load flight comparison — {}", labels.join(" vs "))
    };
    // Writing to a String cannot fail; results are ignored with `let _`.
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n\
         <title>{title}</title>\n<style>{CSS}</style>\n</head>\n<body>\n<h1>{title}</h1>\n"
    );
    h.push_str("<p id=\"runs\">Runs: ");
    for (i, l) in labels.iter().enumerate() {
        let (r, g, b) = super::svg::PALETTE[i % super::svg::PALETTE.len()];
        let _ = write!(
            h,
            "<span class=\"run\" style=\"background:rgb({r},{g},{b})\">{l}</span>"
        );
    }
    let _ = writeln!(
        h,
        " ({} samples{})</p>",
        runs.iter()
            .map(|r| r.trace.rows().to_string())
            .collect::<Vec<_>>()
            .join(" / "),
        if runs.len() > 1 { " per run" } else { "" }
    );
    h.push_str("<nav>");
    for f in figures {
        let _ = write!(h, "<a href=\"#fig-{}\">{}</a>", f.id, escape(&f.title));
    }
    h.push_str("<a href=\"#metrics\">Metrics</a><a href=\"#parameters\">Parameters</a></nav>\n");

    h.push_str("<section id=\"plots\">\n<h2>Plots</h2>\n");
    for f in figures {
        // The SVG draws its own title, so the figure needs no caption.
        let _ = write!(h, "<figure id=\"fig-{}\">\n{}\n", f.id, f.svg);
        for n in &f.notes {
            let _ = writeln!(h, "<p class=\"note\">{}</p>", escape(n));
        }
        h.push_str("</figure>\n");
    }
    h.push_str("</section>\n");

    // Metrics: union of leaf paths over runs, in first-seen order.
    let flat: Vec<&Vec<(String, serde_json::Value)>> = runs.iter().map(|r| &r.metrics).collect();
    let mut keys: Vec<&str> = Vec::new();
    for f in &flat {
        for (k, _) in f.iter() {
            if !keys.contains(&k.as_str()) {
                keys.push(k);
            }
        }
    }
    h.push_str("<section id=\"metrics\">\n<h2>Metrics</h2>\n");
    table_head(&mut h, "metrics-table", "metric", &labels);
    for k in &keys {
        // `windows.<name>.<metric>` (metrics.json's layout) reads better as `<name> · <metric>`.
        let shown = match k.strip_prefix("windows.").and_then(|r| r.split_once('.')) {
            Some((w, m)) => format!("{w} · {m}"),
            None if k.is_empty() => "(value)".to_string(),
            None => (*k).to_string(),
        };
        let _ = write!(h, "<tr><td>{}</td>", escape(&shown));
        for f in &flat {
            let cell = f
                .iter()
                .find(|(kk, _)| kk == k)
                .map_or_else(|| "—".to_string(), |(_, v)| format_value(v));
            let _ = write!(h, "<td>{}</td>", escape(&cell));
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</tbody></table>\n</section>\n");

    let mut pkeys: Vec<&str> = Vec::new();
    for r in runs {
        for (k, _) in &r.params {
            if !pkeys.contains(&k.as_str()) {
                pkeys.push(k);
            }
        }
    }
    h.push_str("<section id=\"parameters\">\n<h2>Parameters</h2>\n");
    if pkeys.is_empty() {
        h.push_str("<p>No parameters recorded (no params.json).</p>\n");
    }
    table_head(&mut h, "params-table", "parameter", &labels);
    for k in &pkeys {
        let _ = write!(h, "<tr><td>{}</td>", escape(k));
        for r in runs {
            let cell = r
                .params
                .iter()
                .find(|(kk, _)| kk == k)
                .map_or("—", |(_, v)| v.as_str());
            let _ = write!(h, "<td>{}</td>", escape(cell));
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</tbody></table>\n</section>\n");
    let _ = write!(
        h,
        "<footer>Generated by slung-sitl <code>mission</code> {}; plots drawn in Rust \
         (plotters, SVG); self-contained, no external resources.</footer>\n</body>\n</html>\n",
        env!("CARGO_PKG_VERSION")
    );
    h
}

fn table_head(h: &mut String, id: &str, first: &str, labels: &[String]) {
    let _ = write!(h, "<table id=\"{id}\"><thead><tr><th>{first}</th>");
    for l in labels {
        let _ = write!(h, "<th>{l}</th>");
    }
    h.push_str("</tr></thead><tbody>\n");
}
