//! # svg — line plots as SVG text, drawn with `plotters`
//!
//! Input: a [`PlotSpec`] (id, title, axis labels) and [`Series`] of (x, y) points already in
//! display units (s, m, deg, N, ...). Output: one `<svg id="plot-{id}" ...>` element as a string,
//! with axes, tick labels, axis descriptions, a caption and a legend. Text is emitted as SVG
//! `<text>` (plotters' SVG backend needs no font files; the browser renders the text).
//! A plot with no data renders a framed placeholder stating why, so every expected plot id is
//! always present in the report.

use plotters::prelude::*;

use super::ReportError;

/// Plot size in px.
pub const WIDTH: u32 = 960;
/// Plot size in px.
pub const HEIGHT: u32 = 380;

/// Line colours (the "tab10" palette), as RGB.
pub const PALETTE: [(u8, u8, u8); 10] = [
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (127, 127, 127),
    (188, 189, 34),
    (23, 190, 207),
];

/// What a plot shows.
#[derive(Debug, Clone, PartialEq)]
pub struct PlotSpec {
    /// Identifier used for the SVG `id` (`plot-{id}`), e.g. `x_position`.
    pub id: String,
    /// Caption drawn above the plot.
    pub title: String,
    /// x-axis description, e.g. `time (s)`.
    pub x_label: String,
    /// y-axis description with unit, e.g. `x (m)`.
    pub y_label: String,
}

/// One line on a plot.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// RGB colour.
    pub color: (u8, u8, u8),
    /// Dashed (setpoints, truths) or solid.
    pub dashed: bool,
    /// Points, finite, x increasing.
    pub points: Vec<(f64, f64)>,
}

fn plot_err<E: std::fmt::Debug>(e: E) -> ReportError {
    ReportError::Plot(format!("{e:?}"))
}

/// Axis range over all points, padded by 5 %; a flat series gets ±0.5 around its value.
fn range(series: &[Series], pick: fn(&(f64, f64)) -> f64, pad: bool) -> Option<(f64, f64)> {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for p in series.iter().flat_map(|s| s.points.iter()) {
        let v = pick(p);
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !(lo.is_finite() && hi.is_finite()) {
        return None;
    }
    if hi - lo < 1e-9 * (1.0 + hi.abs().max(lo.abs())) {
        return Some((lo - 0.5, hi + 0.5));
    }
    if pad {
        let m = 0.05 * (hi - lo);
        Some((lo - m, hi + m))
    } else {
        Some((lo, hi))
    }
}

/// Decimals for tick labels of an axis spanning `span` (about 10 ticks).
fn decimals(span: f64) -> usize {
    let step = span / 10.0;
    if !(step.is_finite() && step > 0.0) {
        return 2;
    }
    (-step.log10()).ceil().clamp(0.0, 6.0) as usize
}

/// The plot corner where the legend box hides the fewest data points.
fn legend_corner(series: &[Series], xr: (f64, f64), yr: (f64, f64)) -> SeriesLabelPosition {
    // Legend box size as a fraction of the plotting area (approximate text metrics).
    let longest = series
        .iter()
        .map(|s| s.label.chars().count())
        .max()
        .unwrap_or(0);
    let plot_w = f64::from(WIDTH) - 110.0;
    let plot_h = f64::from(HEIGHT) - 110.0;
    let wf = ((36.0 + 7.5 * longest as f64) / plot_w).min(1.0);
    let hf = ((12.0 + 19.0 * series.len() as f64) / plot_h).min(1.0);
    let corners = [
        (
            SeriesLabelPosition::UpperRight,
            1.0 - wf,
            1.0,
            1.0 - hf,
            1.0,
        ),
        (SeriesLabelPosition::LowerRight, 1.0 - wf, 1.0, 0.0, hf),
        (SeriesLabelPosition::UpperLeft, 0.0, wf, 1.0 - hf, 1.0),
        (SeriesLabelPosition::LowerLeft, 0.0, wf, 0.0, hf),
    ];
    let mut hits = [0usize; 4];
    for p in series.iter().flat_map(|s| s.points.iter()) {
        let u = (p.0 - xr.0) / (xr.1 - xr.0);
        let v = (p.1 - yr.0) / (yr.1 - yr.0);
        for (k, c) in corners.iter().enumerate() {
            if u >= c.1 && u <= c.2 && v >= c.3 && v <= c.4 {
                hits[k] += 1;
            }
        }
    }
    let best = (0..4).min_by_key(|&k| hits[k]).unwrap_or(0);
    corners[best].0.clone()
}

fn tag_id(svg: String, id: &str) -> String {
    match svg.find("<svg") {
        Some(i) => {
            let mut s = String::with_capacity(svg.len() + id.len() + 16);
            s.push_str(&svg[..i + 4]);
            s.push_str(&format!(" id=\"plot-{id}\""));
            s.push_str(&svg[i + 4..]);
            s
        }
        None => svg,
    }
}

/// Draw a placeholder for a plot without data, with `reason` as text.
pub fn placeholder(spec: &PlotSpec, reason: &str) -> Result<String, ReportError> {
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, (WIDTH, HEIGHT / 2)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        root.draw(&Rectangle::new(
            [(1, 1), (WIDTH as i32 - 2, HEIGHT as i32 / 2 - 2)],
            ShapeStyle::from(&RGBColor(180, 180, 180)).stroke_width(1),
        ))
        .map_err(plot_err)?;
        root.draw(&Text::new(
            spec.title.clone(),
            (20, 30),
            ("sans-serif", 20).into_font(),
        ))
        .map_err(plot_err)?;
        root.draw(&Text::new(
            format!("no data: {reason}"),
            (20, 80),
            ("sans-serif", 16).into_font().color(&RGBColor(160, 40, 40)),
        ))
        .map_err(plot_err)?;
        root.present().map_err(plot_err)?;
    }
    Ok(tag_id(buf, &spec.id))
}

/// Draw a line plot. Series without points are left out of the plot and the legend.
pub fn line_plot(spec: &PlotSpec, series: &[Series]) -> Result<String, ReportError> {
    let drawn: Vec<&Series> = series.iter().filter(|s| !s.points.is_empty()).collect();
    let owned: Vec<Series> = drawn.iter().map(|s| (*s).clone()).collect();
    let (Some((x0, x1)), Some((y0, y1))) =
        (range(&owned, |p| p.0, false), range(&owned, |p| p.1, true))
    else {
        return placeholder(spec, "no finite samples");
    };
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
        for s in &owned {
            let (r, g, b) = s.color;
            let style = ShapeStyle::from(&RGBColor(r, g, b)).stroke_width(2);
            let legend_style = style;
            let pts = s.points.iter().copied();
            if s.dashed {
                chart
                    .draw_series(DashedLineSeries::new(pts, 7, 5, style))
                    .map_err(plot_err)?
                    .label(s.label.clone())
                    .legend(move |(x, y)| {
                        EmptyElement::at((x, y))
                            + PathElement::new(vec![(0, 0), (8, 0)], legend_style)
                            + PathElement::new(vec![(13, 0), (21, 0)], legend_style)
                    });
            } else {
                chart
                    .draw_series(LineSeries::new(pts, style))
                    .map_err(plot_err)?
                    .label(s.label.clone())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 21, y)], legend_style)
                    });
            }
        }
        chart
            .configure_series_labels()
            .position(legend_corner(&owned, (x0, x1), (y0, y1)))
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(150, 150, 150))
            .label_font(("sans-serif", 14))
            .draw()
            .map_err(plot_err)?;
        root.present().map_err(plot_err)?;
    }
    Ok(tag_id(buf, &spec.id))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec() -> PlotSpec {
        PlotSpec {
            id: "demo".into(),
            title: "Demo".into(),
            x_label: "time (s)".into(),
            y_label: "x (m)".into(),
        }
    }

    #[test]
    fn plot_has_id_axes_labels_and_legend() {
        let s = vec![
            Series {
                label: "x".into(),
                color: PALETTE[0],
                dashed: false,
                points: (0..100)
                    .map(|i| (i as f64 * 0.1, (i as f64 * 0.1).sin()))
                    .collect(),
            },
            Series {
                label: "x setpoint".into(),
                color: PALETTE[1],
                dashed: true,
                points: vec![(0.0, 0.0), (9.9, 1.0)],
            },
        ];
        let svg = line_plot(&spec(), &s).unwrap();
        assert!(svg.starts_with("<svg id=\"plot-demo\""), "{}", &svg[..80]);
        for text in ["Demo", "time (s)", "x (m)", "x setpoint"] {
            assert!(svg.contains(text), "missing {text}");
        }
    }

    #[test]
    fn empty_plot_is_a_placeholder() {
        let svg = line_plot(&spec(), &[]).unwrap();
        assert!(svg.contains("plot-demo") && svg.contains("no data"));
    }
}
