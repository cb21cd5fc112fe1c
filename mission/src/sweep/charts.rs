//! # Sweep charts: a metric against an axis (mean line, min–max band) and heat maps
//!
//! Input: already aggregated numbers in display units. Output: one `<svg id="plot-{id}">`
//! element as text, the same size, palette, fonts and conventions as the run reports'
//! plots (`report::svg`, drawn with `plotters`' SVG backend: no fonts or scripts to fetch).
//! Distributions are drawn with `report::svg::line_plot` itself (step lines).
//!
//! - [`band_plot`]: per group (controller), the mean as a line with dots and the range
//!   min–max as a translucent band, against the axis value.
//! - [`heat_map`]: a grid of cells coloured on the viridis scale between `scale.0` and
//!   `scale.1` (shared by the maps of one metric so they compare), each labelled with its
//!   value, an empty cell grey with "—"; a colour bar on the right.

use plotters::prelude::*;

use crate::report::svg::{PlotSpec, HEIGHT, PALETTE, WIDTH};
use crate::report::{format_number, ReportError};

fn plot_err<E: std::fmt::Debug>(e: E) -> ReportError {
    ReportError::Plot(format!("{e:?}"))
}

fn tag_id(svg: String, id: &str) -> String {
    match svg.find("<svg") {
        Some(i) => format!("{} id=\"plot-{id}\"{}", &svg[..i + 4], &svg[i + 4..]),
        None => svg,
    }
}

/// One group's aggregated points: (x, mean, min, max), x increasing.
#[derive(Debug, Clone, PartialEq)]
pub struct Band {
    /// Legend text.
    pub label: String,
    /// Points.
    pub points: Vec<(f64, f64, f64, f64)>,
}

fn span(lo: f64, hi: f64, pad: bool) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite()) {
        return (0.0, 1.0);
    }
    if hi - lo < 1e-12 * (1.0 + hi.abs().max(lo.abs())) {
        return (lo - 0.5, hi + 0.5);
    }
    if pad {
        let m = 0.06 * (hi - lo);
        (lo - m, hi + m)
    } else {
        (lo, hi)
    }
}

fn decimals(span: f64) -> usize {
    let step = span / 10.0;
    if !(step.is_finite() && step > 0.0) {
        return 2;
    }
    (-step.log10()).ceil().clamp(0.0, 6.0) as usize
}

/// Mean lines with min–max bands, one colour per group.
pub fn band_plot(spec: &PlotSpec, bands: &[Band]) -> Result<String, ReportError> {
    let all = bands.iter().flat_map(|b| b.points.iter());
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for p in all {
        x0 = x0.min(p.0);
        x1 = x1.max(p.0);
        y0 = y0.min(p.2);
        y1 = y1.max(p.3);
    }
    if !x0.is_finite() {
        return crate::report::svg::placeholder(spec, "no finite values");
    }
    let (x0, x1) = span(x0, x1, true);
    let (y0, y1) = span(y0, y1, true);
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, (WIDTH, HEIGHT)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(&spec.title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(44)
            .y_label_area_size(72)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(plot_err)?;
        let (xd, yd) = (decimals(x1 - x0), decimals(y1 - y0));
        let fx = move |v: &f64| format!("{v:.xd$}");
        let fy = move |v: &f64| format!("{v:.yd$}");
        chart
            .configure_mesh()
            .x_label_formatter(&fx)
            .y_label_formatter(&fy)
            .x_desc(spec.x_label.as_str())
            .y_desc(spec.y_label.as_str())
            .label_style(("sans-serif", 14))
            .axis_desc_style(("sans-serif", 15))
            .light_line_style(RGBColor(238, 238, 238))
            .bold_line_style(RGBColor(215, 215, 215))
            .draw()
            .map_err(plot_err)?;
        for (gi, b) in bands.iter().enumerate() {
            let (r, g, bl) = PALETTE[gi % PALETTE.len()];
            let color = RGBColor(r, g, bl);
            if b.points.len() > 1 {
                let mut poly: Vec<(f64, f64)> = b.points.iter().map(|p| (p.0, p.3)).collect();
                poly.extend(b.points.iter().rev().map(|p| (p.0, p.2)));
                chart
                    .draw_series(std::iter::once(Polygon::new(
                        poly,
                        color.mix(0.15).filled(),
                    )))
                    .map_err(plot_err)?;
            } else {
                chart
                    .draw_series(b.points.iter().map(|p| {
                        PathElement::new(vec![(p.0, p.2), (p.0, p.3)], color.stroke_width(6))
                    }))
                    .map_err(plot_err)?;
            }
            let style = ShapeStyle::from(&color).stroke_width(2);
            chart
                .draw_series(LineSeries::new(b.points.iter().map(|p| (p.0, p.1)), style))
                .map_err(plot_err)?
                .label(b.label.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 21, y)], style));
            chart
                .draw_series(
                    b.points
                        .iter()
                        .map(|p| Circle::new((p.0, p.1), 3, color.filled())),
                )
                .map_err(plot_err)?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(150, 150, 150))
            .label_font(("sans-serif", 14))
            .draw()
            .map_err(plot_err)?;
        root.present().map_err(plot_err)?;
    }
    Ok(tag_id(buf, &spec.id))
}

/// The viridis colour at t ∈ [0, 1].
pub fn viridis(t: f64) -> (u8, u8, u8) {
    const ANCHORS: [(f64, f64, f64); 10] = [
        (68.0, 1.0, 84.0),
        (72.0, 40.0, 120.0),
        (62.0, 74.0, 137.0),
        (49.0, 104.0, 142.0),
        (38.0, 130.0, 142.0),
        (31.0, 158.0, 137.0),
        (53.0, 183.0, 121.0),
        (109.0, 205.0, 89.0),
        (180.0, 222.0, 44.0),
        (253.0, 231.0, 37.0),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * (ANCHORS.len() - 1) as f64;
    let i = (x.floor() as usize).min(ANCHORS.len() - 2);
    let f = x - i as f64;
    let (a, b) = (ANCHORS[i], ANCHORS[i + 1]);
    let mix = |p: f64, q: f64| (p + (q - p) * f).round() as u8;
    (mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// A heat map: `cells[iy][ix]` (None = no run there), `x_labels` / `y_labels` per column /
/// row, coloured between `scale.0` and `scale.1`.
pub fn heat_map(
    spec: &PlotSpec,
    x_labels: &[String],
    y_labels: &[String],
    cells: &[Vec<Option<f64>>],
    scale: (f64, f64),
) -> Result<String, ReportError> {
    let (nx, ny) = (x_labels.len(), y_labels.len());
    if nx == 0 || ny == 0 {
        return crate::report::svg::placeholder(spec, "no cells");
    }
    let height = HEIGHT.max(140 + 34 * ny as u32).min(900);
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, (WIDTH, height)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let (main, bar) = root.split_horizontally(WIDTH - 110);
        let mut chart = ChartBuilder::on(&main)
            .caption(&spec.title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(56)
            .y_label_area_size(110)
            .build_cartesian_2d(0.0..nx as f64, 0.0..ny as f64)
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .disable_y_axis()
            .x_desc(spec.x_label.as_str())
            .y_desc(spec.y_label.as_str())
            .axis_desc_style(("sans-serif", 15))
            .draw()
            .map_err(plot_err)?;
        let (lo, hi) = scale;
        let t_of = |v: f64| {
            if hi > lo {
                (v - lo) / (hi - lo)
            } else {
                0.5
            }
        };
        for (iy, row) in cells.iter().enumerate() {
            for (ix, c) in row.iter().enumerate() {
                let (fill, text, text_color) = match c {
                    Some(v) => {
                        let (r, g, b) = viridis(t_of(*v));
                        let lum =
                            0.299 * f64::from(r) + 0.587 * f64::from(g) + 0.114 * f64::from(b);
                        let tc = if lum > 140.0 { BLACK } else { WHITE };
                        (RGBColor(r, g, b), format_number(*v), tc)
                    }
                    None => (RGBColor(225, 225, 225), "—".to_string(), BLACK),
                };
                let (x, y) = (ix as f64, iy as f64);
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(x, y), (x + 1.0, y + 1.0)],
                        fill.filled(),
                    )))
                    .map_err(plot_err)?;
                let (px, py) = chart.backend_coord(&(x + 0.5, y + 0.5));
                let style = TextStyle::from(("sans-serif", 13).into_font())
                    .color(&text_color)
                    .pos(text_anchor());
                main.draw(&Text::new(text, (px, py), style))
                    .map_err(plot_err)?;
            }
        }
        let label = TextStyle::from(("sans-serif", 13).into_font()).pos(text_anchor());
        for (ix, l) in x_labels.iter().enumerate() {
            let (px, py) = chart.backend_coord(&(ix as f64 + 0.5, 0.0));
            main.draw(&Text::new(l.clone(), (px, py + 14), label.clone()))
                .map_err(plot_err)?;
        }
        let right = TextStyle::from(("sans-serif", 13).into_font()).pos(
            plotters::style::text_anchor::Pos::new(
                plotters::style::text_anchor::HPos::Right,
                plotters::style::text_anchor::VPos::Center,
            ),
        );
        for (iy, l) in y_labels.iter().enumerate() {
            let (px, py) = chart.backend_coord(&(0.0, iy as f64 + 0.5));
            main.draw(&Text::new(l.clone(), (px - 6, py), right.clone()))
                .map_err(plot_err)?;
        }
        // Colour bar.
        let (top, bottom) = (50i32, height as i32 - 70);
        let steps = 40;
        for k in 0..steps {
            let t = 1.0 - k as f64 / steps as f64;
            let (r, g, b) = viridis(t);
            let y_a = top + (bottom - top) * k / steps;
            let y_b = top + (bottom - top) * (k + 1) / steps;
            bar.draw(&Rectangle::new(
                [(20, y_a), (44, y_b + 1)],
                RGBColor(r, g, b).filled(),
            ))
            .map_err(plot_err)?;
        }
        let small = TextStyle::from(("sans-serif", 13).into_font());
        for (y, v) in [
            (top, hi),
            ((top + bottom) / 2, 0.5 * (lo + hi)),
            (bottom, lo),
        ] {
            bar.draw(&Text::new(format_number(v), (50, y - 6), small.clone()))
                .map_err(plot_err)?;
        }
        root.present().map_err(plot_err)?;
    }
    Ok(tag_id(buf, &spec.id))
}

fn text_anchor() -> plotters::style::text_anchor::Pos {
    plotters::style::text_anchor::Pos::new(
        plotters::style::text_anchor::HPos::Center,
        plotters::style::text_anchor::VPos::Center,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(id: &str) -> PlotSpec {
        PlotSpec {
            id: id.into(),
            title: "T".into(),
            x_label: "mass (kg)".into(),
            y_label: "settle (s)".into(),
        }
    }

    #[test]
    fn band_and_heat_map_render_with_their_ids_and_labels() {
        let b = vec![Band {
            label: "adrc".into(),
            points: vec![(0.25, 1.0, 0.8, 1.2), (0.5, 1.5, 1.2, 1.9)],
        }];
        let svg = band_plot(&spec("vs"), &b).unwrap();
        assert!(svg.starts_with("<svg id=\"plot-vs\"") && svg.contains("adrc"));
        assert!(
            svg.contains("<polygon") || svg.contains("<path"),
            "band drawn"
        );
        let cells = vec![vec![Some(1.0), None], vec![Some(2.0), Some(3.0)]];
        let svg = heat_map(
            &spec("heat"),
            &["0.25".into(), "0.5".into()],
            &["10".into(), "30".into()],
            &cells,
            (1.0, 3.0),
        )
        .unwrap();
        assert!(svg.starts_with("<svg id=\"plot-heat\""));
        for t in ["0.25", "30", "—", "mass (kg)"] {
            assert!(svg.contains(t), "missing {t}");
        }
        assert_eq!(viridis(0.0), (68, 1, 84));
        assert_eq!(viridis(1.0), (253, 231, 37));
    }
}
