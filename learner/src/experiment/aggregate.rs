//! Seeds folded into what the figures and tables show: a series per seed resampled onto a common
//! grid of env steps (mean and the min–max spread at each point), summary statistics of a final
//! value, and the ratio of two arms' medians with its bootstrap interval.

use rand::Rng as _;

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
    let median = median(&mut sorted);
    Some(Stat {
        n,
        mean,
        sd,
        median,
        min: sorted[0],
        max: sorted[n - 1],
    })
}

/// The ratio of two arms' medians over their seeds, `median(a) / median(b)`, and its 95%
/// percentile bootstrap interval: each arm's seeds resampled with replacement, independently,
/// [`RATIO_RESAMPLES`] times from a fixed stream, so a table drawn again from the same runs
/// reads the same. A resample whose `b` median is 0 counts as an infinite ratio (or 1 where its
/// `a` median is 0 too), which can only widen the interval.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MedianRatio {
    pub ratio: f64,
    pub low: f64,
    pub high: f64,
}

/// Resamples behind a [`MedianRatio`].
pub const RATIO_RESAMPLES: usize = 10_000;

/// The median of `values`, which it leaves sorted; `values` holds at least one.
fn median(values: &mut [f64]) -> f64 {
    crate::gridworld_study::summary::median(values).expect("a median of at least one value")
}

fn ratio(a: f64, b: f64) -> f64 {
    match (a, b) {
        (a, b) if b != 0.0 => a / b,
        (a, _) if a == 0.0 => 1.0,
        _ => f64::INFINITY,
    }
}

/// `median(a) / median(b)` with its bootstrap interval, or `None` where either arm has no seed or
/// `b`'s median is 0 (no ratio to state).
pub fn median_ratio(a: &[f64], b: &[f64]) -> Option<MedianRatio> {
    if a.is_empty() || b.is_empty() {
        return None;
    }
    let (ma, mb) = (median(&mut a.to_vec()), median(&mut b.to_vec()));
    if mb == 0.0 {
        return None;
    }
    let mut rng = lnt_seeding::rng(0, &["experiment", "median-ratio"], 0);
    let (mut xa, mut xb) = (vec![0.0; a.len()], vec![0.0; b.len()]);
    let mut ratios: Vec<f64> = (0..RATIO_RESAMPLES)
        .map(|_| {
            xa.iter_mut().for_each(|x| *x = a[rng.random_range(0..a.len())]);
            xb.iter_mut().for_each(|x| *x = b[rng.random_range(0..b.len())]);
            ratio(median(&mut xa), median(&mut xb))
        })
        .collect();
    ratios.sort_by(f64::total_cmp);
    let at = |q: f64| ratios[((q * RATIO_RESAMPLES as f64) as usize).min(RATIO_RESAMPLES - 1)];
    Some(MedianRatio {
        ratio: ma / mb,
        low: at(0.025),
        high: at(0.975),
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
    fn a_median_ratio_brackets_its_ratio_and_narrows_with_agreeing_seeds() {
        let r = median_ratio(&[1.0, 2.0, 3.0], &[2.0, 4.0, 6.0]).unwrap();
        assert_eq!(r.ratio, 0.5);
        assert!(r.low <= 0.5 && 0.5 <= r.high && r.low < r.high, "{r:?}");
        assert!(
            r.low >= 1.0 / 6.0 && r.high <= 1.5,
            "within the extreme resamples: {r:?}"
        );
        assert_eq!(
            median_ratio(&[1.0, 2.0, 3.0], &[2.0, 4.0, 6.0]),
            Some(r),
            "a fixed stream"
        );
        let same = median_ratio(&[3.0; 5], &[2.0; 4]).unwrap();
        assert_eq!((same.ratio, same.low, same.high), (1.5, 1.5, 1.5));
        // Seeds that agree less give a wider interval around the same ratio.
        let wide = median_ratio(&[1.0, 5.0, 9.0], &[10.0, 10.0, 10.0]).unwrap();
        let narrow = median_ratio(&[4.0, 5.0, 6.0], &[10.0, 10.0, 10.0]).unwrap();
        assert_eq!((wide.ratio, narrow.ratio), (0.5, 0.5));
        assert!(
            wide.high - wide.low > narrow.high - narrow.low,
            "{wide:?} {narrow:?}"
        );
        // A denominator resampled to 0 is an infinite ratio; a median of 0 states none.
        let zeros = median_ratio(&[1.0, 1.0], &[0.0, 4.0, 4.0]).unwrap();
        assert_eq!((zeros.ratio, zeros.high), (0.25, f64::INFINITY));
        assert_eq!(median_ratio(&[1.0], &[0.0, 0.0, 4.0]), None);
        assert_eq!(median_ratio(&[], &[1.0]), None);
        assert_eq!(
            median_ratio(&[0.0, 0.0], &[3.0, 5.0]).map(|r| (r.ratio, r.low, r.high)),
            Some((0.0, 0.0, 0.0))
        );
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
