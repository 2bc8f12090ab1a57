//! Statistics over seeds: every headline number of the experiments is a
//! draw from the plant's noise, so each is run for seeds `0..n` and
//! reported as a distribution beside the single run.
//!
//! | concept | type |
//! |---|---|
//! | run a closure for seeds `0..n` in parallel | [`over_seeds`] |
//! | one quantity's per-seed values and percentiles | [`OverSeeds`] |
//! | median and 10th/90th percentiles | [`Percentiles`] |
//! | mean, standard deviation, standard error | [`Moments`] |

use std::vec::Vec;

use rayon::prelude::*;

use crate::runner::RunError;

/// Runs `f(seed)` for `seed` in `0..seeds` in parallel and returns the
/// values in seed order (`values[i]` is seed `i`'s), or the first error.
///
/// # Errors
/// The first [`RunError`] `f` returns.
pub fn over_seeds<T, F>(seeds: u64, f: F) -> Result<Vec<T>, RunError>
where
    T: Send,
    F: Fn(u64) -> Result<T, RunError> + Sync + Send,
{
    (0..seeds).into_par_iter().map(f).collect()
}

/// The median and the 10th and 90th percentiles of a sample, by linear
/// interpolation between order statistics (Hyndman & Fan's type 7, the
/// default of R and NumPy: the `q` quantile of `n` sorted values is at
/// rank `q·(n − 1)`). In the unit of the values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Percentiles {
    /// The 50th percentile.
    pub median: f64,
    /// The 10th percentile.
    pub p10: f64,
    /// The 90th percentile.
    pub p90: f64,
    /// How many (non-NaN) values they summarise.
    pub n: usize,
}

impl Percentiles {
    /// The percentiles of `values`, NaNs left out (an identification that
    /// produced nothing); all NaN, with `n = 0`, when nothing is left.
    #[must_use]
    pub fn of(values: &[f64]) -> Self {
        let mut sorted: Vec<f64> = values.iter().copied().filter(|v| !v.is_nan()).collect();
        sorted.sort_by(f64::total_cmp);
        Self {
            median: quantile(&sorted, 0.5),
            p10: quantile(&sorted, 0.1),
            p90: quantile(&sorted, 0.9),
            n: sorted.len(),
        }
    }
}

/// The `q` quantile (0 ≤ q ≤ 1) of sorted, NaN-free values (type 7); NaN
/// for none.
fn quantile(sorted: &[f64], q: f64) -> f64 {
    let Some(last) = sorted.len().checked_sub(1) else {
        return f64::NAN;
    };
    #[allow(clippy::cast_precision_loss)]
    let rank = q.clamp(0.0, 1.0) * last as f64;
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let below = rank.floor() as usize;
    let at = |i: usize| sorted.get(i.min(last)).copied().unwrap_or(f64::NAN);
    #[allow(clippy::cast_precision_loss)]
    let frac = rank - below as f64;
    let (lo, hi) = (at(below), at(below.saturating_add(1)));
    // lo + frac·(hi − lo) would give NaN for equal infinities.
    if frac == 0.0 {
        lo
    } else {
        lo + frac * (hi - lo)
    }
}

/// The mean and spread of a sample, NaNs left out.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Moments {
    /// The mean.
    pub mean: f64,
    /// The sample standard deviation (`n − 1` in the denominator; NaN for
    /// fewer than two values).
    pub std: f64,
    /// How many values.
    pub n: usize,
}

impl Moments {
    /// The moments of `values`.
    #[must_use]
    pub fn of(values: &[f64]) -> Self {
        let kept = || values.iter().copied().filter(|v| !v.is_nan());
        let n = kept().count();
        #[allow(clippy::cast_precision_loss)]
        let count = n as f64;
        let mean = kept().sum::<f64>() / count;
        let std = (kept().map(|v| (v - mean).powi(2)).sum::<f64>() / (count - 1.0)).sqrt();
        Self {
            mean,
            std: if n < 2 { f64::NAN } else { std },
            n,
        }
    }

    /// The standard error of the mean, `std/√n`.
    #[must_use]
    pub fn se(&self) -> f64 {
        #[allow(clippy::cast_precision_loss)]
        let n = self.n as f64;
        self.std / n.sqrt()
    }
}

/// One quantity over seeds: its per-seed values (`values[i]` is seed `i`'s)
/// and their percentiles.
#[derive(Debug, Clone, PartialEq)]
pub struct OverSeeds {
    /// The value of each seed, in seed order (NaN where a seed gave none).
    pub values: Vec<f64>,
    /// Their median and 10th/90th percentiles.
    pub percentiles: Percentiles,
}

impl OverSeeds {
    /// The distribution of `values` (in seed order).
    #[must_use]
    pub fn new(values: Vec<f64>) -> Self {
        let percentiles = Percentiles::of(&values);
        Self {
            values,
            percentiles,
        }
    }

    /// The distribution of `f` over per-seed records.
    #[must_use]
    pub fn of<T>(records: &[T], f: impl Fn(&T) -> f64) -> Self {
        Self::new(records.iter().map(f).collect())
    }

    /// Seed `seed`'s value, if it was run.
    #[must_use]
    pub fn at(&self, seed: u64) -> Option<f64> {
        usize::try_from(seed)
            .ok()
            .and_then(|i| self.values.get(i).copied())
    }

    /// The fraction of seeds (with a value) whose value is at least
    /// `threshold`, 0–1.
    #[must_use]
    pub fn fraction_at_least(&self, threshold: f64) -> f64 {
        let hits = self.values.iter().filter(|v| **v >= threshold).count();
        #[allow(clippy::cast_precision_loss)]
        let f = hits as f64 / self.percentiles.n as f64;
        f
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_interpolate_between_order_statistics() {
        // 1..=11: ranks q·10 fall on the values themselves.
        let v: Vec<f64> = (1..=11).rev().map(f64::from).collect();
        let p = Percentiles::of(&v);
        assert_eq!((p.p10, p.median, p.p90, p.n), (2.0, 6.0, 10.0, 11));
        // Four values: rank 0.3, 1.5 and 2.7 between 1, 2, 3, 4.
        let p = Percentiles::of(&[4.0, 1.0, 3.0, 2.0]);
        assert!((p.p10 - 1.3).abs() < 1e-12);
        assert!((p.median - 2.5).abs() < 1e-12);
        assert!((p.p90 - 3.7).abs() < 1e-12);
    }

    #[test]
    fn percentiles_leave_out_nan_and_report_an_empty_sample() {
        let p = Percentiles::of(&[f64::NAN, 5.0, f64::NAN]);
        assert_eq!((p.p10, p.median, p.p90, p.n), (5.0, 5.0, 5.0, 1));
        let none = Percentiles::of(&[f64::NAN]);
        assert!(none.median.is_nan() && none.p10.is_nan() && none.p90.is_nan());
        assert_eq!(none.n, 0);
    }

    #[test]
    fn moments_are_the_sample_mean_and_std() {
        // 2, 4, 4, 4, 5, 5, 7, 9: mean 5, Σ(x − 5)² = 32, std √(32/7).
        let m = Moments::of(&[2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0, f64::NAN]);
        assert_eq!((m.mean, m.n), (5.0, 8));
        assert!((m.std - (32.0_f64 / 7.0).sqrt()).abs() < 1e-12);
        assert!((m.se() - (32.0_f64 / 7.0 / 8.0).sqrt()).abs() < 1e-12);
        assert!(Moments::of(&[1.0]).std.is_nan());
    }

    #[test]
    fn over_seeds_keeps_seed_order_and_counts_fractions() {
        let v = over_seeds(50, |seed| {
            #[allow(clippy::cast_precision_loss)]
            Ok(seed as f64)
        })
        .unwrap_or_default();
        let d = OverSeeds::new(v);
        assert_eq!(d.at(7), Some(7.0));
        assert_eq!(d.at(50), None);
        // 0..50: ranks 4.9, 24.5 and 44.1.
        assert!((d.percentiles.p10 - 4.9).abs() < 1e-12);
        assert!((d.percentiles.median - 24.5).abs() < 1e-12);
        assert!((d.percentiles.p90 - 44.1).abs() < 1e-12);
        assert!((d.fraction_at_least(40.0) - 0.2).abs() < 1e-12);
    }
}
