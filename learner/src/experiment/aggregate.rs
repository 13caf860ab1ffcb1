//! Seeds folded into what the figures and tables show: a series per seed resampled onto a common
//! grid of env steps (mean and the min–max spread at each point), and summary statistics of a
//! final value.

/// Statistics of one value over seeds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stat {
    pub n: usize,
    pub mean: f64,
    /// The sample standard deviation (0 for one seed).
    pub sd: f64,
    pub median: f64,
    pub min: f64,
    pub max: f64,
}

/// The statistics of `values`, or `None` when there are none.
pub fn stat(values: &[f64]) -> Option<Stat> {
    if values.is_empty() {
        return None;
    }
    let n = values.len();
    let mean = values.iter().sum::<f64>() / n as f64;
    let sd = if n > 1 {
        (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
    } else {
        0.0
    };
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let median = if n % 2 == 1 {
        sorted[n / 2]
    } else {
        0.5 * (sorted[n / 2 - 1] + sorted[n / 2])
    };
    Some(Stat {
        n,
        mean,
        sd,
        median,
        min: sorted[0],
        max: sorted[n - 1],
    })
}

/// A series at `x`: linear between its points, its first value before them; `None` past its last
/// point (a seed that has not got that far says nothing there).
pub fn sample(series: &[(f64, f64)], x: f64) -> Option<f64> {
    let (first, last) = (series.first()?, series.last()?);
    if x > last.0 {
        return None;
    }
    if x <= first.0 {
        return Some(first.1);
    }
    let i = series.partition_point(|p| p.0 < x);
    let (a, b) = (series[i - 1], series[i]);
    if b.0 == a.0 {
        return Some(b.1);
    }
    Some(a.1 + (b.1 - a.1) * (x - a.0) / (b.0 - a.0))
}

/// The rate of a cumulative count (`cumulative` sorted by x, from x = 0) per 10 000 x, over
/// `windows` equal windows of its span: one point per window, at the window's middle. How the
/// hard resets per 10k env steps change over a run.
pub fn rate_per_10k(cumulative: &[(f64, f64)], windows: usize) -> Vec<(f64, f64)> {
    let Some(&(span, _)) = cumulative.last() else {
        return vec![];
    };
    if span <= 0.0 || windows == 0 {
        return vec![];
    }
    let width = span / windows as f64;
    (0..windows)
        .filter_map(|i| {
            let (a, b) = (width * i as f64, width * (i + 1) as f64);
            let rate = (sample(cumulative, b.min(span))? - sample(cumulative, a)?) / width * 1e4;
            Some((0.5 * (a + b), rate))
        })
        .collect()
}

/// Seeds' series folded on a grid: at each point the mean and spread of the seeds that reach it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Band {
    pub x: Vec<f64>,
    pub mean: Vec<f64>,
    pub min: Vec<f64>,
    pub max: Vec<f64>,
}

/// `points` evenly spaced grid points from 0 to the furthest x any series reaches.
pub fn grid(series: &[Vec<(f64, f64)>], points: usize) -> Vec<f64> {
    let xmax = series
        .iter()
        .filter_map(|s| s.last().map(|p| p.0))
        .fold(0.0, f64::max);
    if xmax <= 0.0 || points < 2 {
        return vec![xmax];
    }
    (0..points)
        .map(|i| xmax * i as f64 / (points - 1) as f64)
        .collect()
}

/// The band of `series` (each sorted by x) over `x`; grid points no series reaches are left out.
pub fn band(series: &[Vec<(f64, f64)>], x: &[f64]) -> Band {
    let mut b = Band::default();
    for &xi in x {
        let values: Vec<f64> = series.iter().filter_map(|s| sample(s, xi)).collect();
        if let Some(s) = stat(&values) {
            b.x.push(xi);
            b.mean.push(s.mean);
            b.min.push(s.min);
            b.max.push(s.max);
        }
    }
    b
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn statistics_of_fixed_values() {
        let s = stat(&[3.0, 1.0, 2.0, 10.0]).unwrap();
        assert_eq!((s.n, s.mean, s.median, s.min, s.max), (4, 4.0, 2.5, 1.0, 10.0));
        assert!((s.sd - (50.0f64 / 3.0).sqrt()).abs() < 1e-12);
        let one = stat(&[5.0]).unwrap();
        assert_eq!((one.sd, one.median), (0.0, 5.0));
        assert!(stat(&[]).is_none());
    }

    #[test]
    fn sampling_interpolates_and_stops_at_the_last_point() {
        let s = [(0.0, 0.0), (10.0, 1.0), (20.0, 3.0)];
        assert_eq!(sample(&s, -5.0), Some(0.0));
        assert_eq!(sample(&s, 5.0), Some(0.5));
        assert_eq!(sample(&s, 15.0), Some(2.0));
        assert_eq!(sample(&s, 20.0), Some(3.0));
        assert_eq!(sample(&s, 20.5), None);
        assert_eq!(sample(&[], 1.0), None);
        assert_eq!(sample(&[(4.0, 7.0)], 4.0), Some(7.0));
    }

    #[test]
    fn a_rate_is_the_count_per_10k_in_each_window() {
        let c = [(0.0, 0.0), (20_000.0, 10.0), (40_000.0, 12.0)];
        assert_eq!(rate_per_10k(&c, 2), [(10_000.0, 5.0), (30_000.0, 1.0)]);
        let r = rate_per_10k(&c, 4);
        assert_eq!(r.len(), 4);
        assert!((r[0].1 - 5.0).abs() < 1e-9 && (r[3].1 - 1.0).abs() < 1e-9);
        assert!(rate_per_10k(&[], 3).is_empty());
        assert!(rate_per_10k(&[(0.0, 0.0)], 3).is_empty());
    }

    #[test]
    fn a_band_folds_the_seeds_that_reach_each_point() {
        let a = vec![(0.0, 0.0), (100.0, 10.0)];
        let b = vec![(0.0, 2.0), (50.0, 4.0)];
        let x = grid(&[a.clone(), b.clone()], 3);
        assert_eq!(x, [0.0, 50.0, 100.0]);
        let band = band(&[a, b], &x);
        assert_eq!(band.x, [0.0, 50.0, 100.0]);
        assert_eq!(band.mean, [1.0, 4.5, 10.0]);
        assert_eq!(band.min, [0.0, 4.0, 10.0]);
        assert_eq!(band.max, [2.0, 5.0, 10.0]);
    }
}
