//! # decimate — shrink long series for plotting, keeping peaks
//!
//! Input: x and y samples (same length, x increasing, e.g. time in s). Output: at most
//! `max_points` finite (x, y) points. The samples are split into `max_points / 2` consecutive
//! buckets and each bucket keeps its minimum and its maximum (in x order), so spikes and
//! oscillation envelopes survive decimation exactly — what a plot at ~1000 px width can show.
//! Non-finite samples are dropped (they would break the SVG path).

/// Min/max-preserving decimation to at most `max_points` points (≥ 2 is sensible).
pub fn min_max(x: &[f64], y: &[f64], max_points: usize) -> Vec<(f64, f64)> {
    let pts: Vec<(f64, f64)> = x
        .iter()
        .zip(y)
        .filter(|(a, b)| a.is_finite() && b.is_finite())
        .map(|(&a, &b)| (a, b))
        .collect();
    let max_points = max_points.max(2);
    if pts.len() <= max_points {
        return pts;
    }
    let buckets = max_points / 2;
    let mut out = Vec::with_capacity(buckets * 2);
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
        out.push(chunk[first]);
        if second != first {
            out.push(chunk[second]);
        }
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
