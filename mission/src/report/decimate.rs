//! # decimate — shrink long series for plotting, keeping peaks
//!
//! Input: x and y samples (same length, x increasing, e.g. time in s). Output: at most
//! `max_points` finite (x, y) points. The samples are split into `max_points / 2` consecutive
//! buckets and each bucket keeps its minimum and its maximum (in x order), so spikes and
//! oscillation envelopes survive decimation exactly — what a plot at ~1000 px width can show.
//! The first and the last finite sample are always kept, so every line is drawn over the
//! whole run: a bucket where the signal is flat keeps only one point (its min = its max), and
//! without the last sample a series that ends flat (a constant setpoint, a hovering altitude)
//! would stop at the start of its last bucket. Non-finite samples are dropped (they would
//! break the SVG path).

/// Min/max-preserving decimation to at most `max_points` points (≥ 4 is sensible), the
/// first and last finite samples included.
pub fn min_max(x: &[f64], y: &[f64], max_points: usize) -> Vec<(f64, f64)> {
    let pts: Vec<(f64, f64)> = x
        .iter()
        .zip(y)
        .filter(|(a, b)| a.is_finite() && b.is_finite())
        .map(|(&a, &b)| (a, b))
        .collect();
    let max_points = max_points.max(4);
    if pts.len() <= max_points {
        return pts;
    }
    // Two points are reserved for the first and the last sample.
    let buckets = (max_points - 2) / 2;
    let mut out = Vec::with_capacity(max_points);
    out.push(pts[0]);
    for b in 0..buckets {
        // Bucket b covers [start, end): integer bounds spread the remainder evenly.
        let start = b * pts.len() / buckets;
        let end = (b + 1) * pts.len() / buckets;
        let chunk = &pts[start..end];
        let (mut imin, mut imax) = (0, 0);
        for (i, p) in chunk.iter().enumerate() {
            if p.1 < chunk[imin].1 {
                imin = i;
            }
            if p.1 > chunk[imax].1 {
                imax = i;
            }
        }
        let (first, second) = if imin <= imax {
            (imin, imax)
        } else {
            (imax, imin)
        };
        for i in [first, second] {
            if out.last() != Some(&chunk[i]) {
                out.push(chunk[i]);
            }
        }
    }
    // The last sample ends the line where the run ends, even where the signal is flat.
    let last = pts[pts.len() - 1];
    if out.last() != Some(&last) {
        out.push(last);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_series_pass_through_without_non_finite() {
        let x = [0.0, 1.0, 2.0];
        let y = [1.0, f64::NAN, 3.0];
        assert_eq!(min_max(&x, &y, 10), vec![(0.0, 1.0), (2.0, 3.0)]);
    }

    #[test]
    fn flat_series_are_drawn_to_the_last_sample() {
        // Given 60 s at 250 Hz of a signal that steps once and then stays flat to the end
        // (a setpoint), and one that is flat from the start (a hover altitude)
        let n = 15_001;
        let x: Vec<f64> = (0..n).map(|i| i as f64 * 0.004).collect();
        let step: Vec<f64> = x
            .iter()
            .map(|&t| if t < 10.0 { 0.0 } else { 2.0 })
            .collect();
        let flat = vec![10.0; n];
        for y in [&step, &flat] {
            // When decimated to the report's 2000 points
            let d = min_max(&x, y, 2000);
            // Then the line starts at the first and ends at the last sample, within budget
            assert!(d.len() <= 2000, "{}", d.len());
            assert_eq!(d.first(), Some(&(0.0, y[0])));
            assert_eq!(d.last(), Some(&(x[n - 1], y[n - 1])), "stops early");
            assert!(d.windows(2).all(|w| w[0].0 < w[1].0));
        }
        // And a trailing unknown (NaN) sample ends the line at the last known one.
        let mut tail_nan = flat.clone();
        tail_nan[n - 1] = f64::NAN;
        let d = min_max(&x, &tail_nan, 2000);
        assert_eq!(d.last(), Some(&(x[n - 2], 10.0)));
    }

    #[test]
    fn every_budget_is_respected() {
        let x: Vec<f64> = (0..1001).map(f64::from).collect();
        let y: Vec<f64> = x.iter().map(|t| (t * 0.37).sin()).collect();
        for max in [0, 1, 2, 3, 4, 5, 7, 100, 999, 1000] {
            let d = min_max(&x, &y, max);
            assert!(d.len() <= max.max(4), "{max}: {}", d.len());
            assert_eq!(d.first(), Some(&(0.0, y[0])), "{max}");
            assert_eq!(d.last(), Some(&(1000.0, y[1000])), "{max}");
        }
    }

    #[test]
    fn long_series_keep_extremes_and_order() {
        // Given 100 000 samples of a sine with one spike
        let n = 100_000;
        let x: Vec<f64> = (0..n).map(|i| i as f64 * 1e-3).collect();
        let mut y: Vec<f64> = x.iter().map(|t| (t * 2.0).sin()).collect();
        y[54_321] = 7.5;
        // When decimated to 2000 points
        let d = min_max(&x, &y, 2000);
        // Then the bound holds, x stays increasing, and the spike and the envelope survive
        assert!(d.len() <= 2000 && d.len() >= 1000, "{}", d.len());
        assert!(d.windows(2).all(|w| w[0].0 < w[1].0));
        assert!(d.iter().any(|p| p.1 == 7.5));
        let ymin = d.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
        let ymax_sine = d
            .iter()
            .map(|p| p.1)
            .filter(|v| *v < 2.0)
            .fold(f64::MIN, f64::max);
        assert!(ymin < -0.9999 && ymax_sine > 0.9999, "{ymin} {ymax_sine}");
    }
}
