//! Averaging the good headings of an identification period.
//!
//! The identifier is noise-limited (math.md §5: the Cramér–Rao bound of
//! `B_p` scales with `σ²·T`), and the sonars produce a pair every ~40 ms while
//! the identifier runs every 500 ms. [`HeadingAverage`] keeps the last `N`
//! good orientations (fixed size, no heap) and reports the mean heading of
//! those within a window before `now`, with its standard deviation.
//!
//! # The standard deviation of the mean
//!
//! With [`PairCorrelation::Independent`] the pairs are assumed independent,
//! and the mean of `n` headings of standard deviations `σ_k` has
//!
//! ```text
//! σ_mean = σ̄/√n,   σ̄ = √(Σσ_k²/n)   (= σ/√n for equal σ)
//! ```
//!
//! That assumption does **not** hold for [`TwinSonar`](crate::TwinSonar)'s
//! output, where every ping completes a pair with the other sensor's
//! previous ping, so consecutive pairs share a ping. Pings `p_0 … p_n`
//! alternate front/rear, pair `k` is `Δ_k = ±(p_k − p_{k−1})` with the sign
//! that makes it `r_R − r_F`, and the sum over `n` consecutive pairs
//! telescopes with every interior ping counted twice:
//!
//! ```text
//! Σ Δ_k = ±(p_0 − 2·p_1 + 2·p_2 − … ± p_n)   ⇒   var(Σ Δ_k) = (4n − 2)·σ_r²
//! ```
//!
//! instead of `2n·σ_r²` for independent pairs. Hence, with
//! [`PairCorrelation::SharedPings`],
//!
//! ```text
//! σ_mean = (σ̄/√n)·√(2 − 1/n)
//! ```
//!
//! — for the 12 pairs of a 500 ms window a factor 1.38 above the naive
//! `σ/√n`: overlapping pairs carry the information of the `n + 1` pings, as
//! many as disjoint pairs would, but with twice the time resolution. When
//! pairs are missing fewer pings are shared and the factor is an upper bound
//! (conservative). The propagation term (B7), independent from pair to pair,
//! is treated the same way, which also errs on the safe side.
//!
//! The mean is the heading at the mean instant of its samples
//! ([`AveragedHeading::at`]) if the heading changes linearly over the
//! window; on the paper's run it drifts by ~0.006°/s, far below the noise.

use crosstrack_core::identifier::Heading;
use crosstrack_core::time::{Duration, Instant};

use crate::config::ConfigError;
use crate::estimator::Orientation;

/// How the averaged headings are correlated (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum PairCorrelation {
    /// Every ping in at most one pair: `σ_mean = σ̄/√n`.
    Independent,
    /// Consecutive pairs share a ping, as [`TwinSonar`](crate::TwinSonar)
    /// produces them: `σ_mean = (σ̄/√n)·√(2 − 1/n)`.
    #[default]
    SharedPings,
}

/// A mean heading over a window.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AveragedHeading {
    /// The mean heading, rad (positive CCW), with the standard deviation of
    /// the mean, rad (`> 0`).
    pub heading: Heading,
    /// The mean instant of the samples, µs since the epoch.
    pub at: Instant,
    /// Number of headings averaged.
    pub count: u16,
}

#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Sample {
    at: Instant,
    rad: f32,
    std_rad: f32,
}

/// The mean of the good headings of the last `window`, over at most `N`
/// samples (a ring buffer: the oldest is overwritten).
///
/// ```
/// use crosstrack_sonar::{HeadingAverage, PairCorrelation};
/// use crosstrack_sonar::{Duration, Heading, Instant, Orientation, Quality};
///
/// let mut avg: HeadingAverage<16> =
///     HeadingAverage::new(Duration::from_millis(500), PairCorrelation::Independent)?;
/// for k in 0..4_u64 {
///     let rad = if k % 2 == 0 { 0.011 } else { 0.009 };
///     avg.push(&Orientation {
///         heading: Heading { rad, std_rad: 0.002 },
///         wall_distance_mm: 700.0,
///         wall_distance_std_mm: 0.7,
///         at: Instant::from_millis(40 * k),
///         span: Duration::from_millis(40),
///         quality: Quality::Good,
///     });
/// }
/// let mean = avg.mean(Instant::from_millis(200)).unwrap();
/// assert!((mean.heading.rad - 0.010).abs() < 1e-6);
/// assert!((mean.heading.std_rad - 0.001).abs() < 1e-6); // 0.002/√4
/// assert_eq!(mean.count, 4);
/// # Ok::<(), crosstrack_sonar::ConfigError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct HeadingAverage<const N: usize> {
    window: Duration,
    correlation: PairCorrelation,
    samples: [Sample; N],
    len: usize,
    next: usize,
    newest: Option<Sample>,
    ignored: u32,
}

impl<const N: usize> HeadingAverage<N> {
    /// An empty average over `window` (µs, non-zero) for `N` samples
    /// (`1 <= N <= 65535`).
    ///
    /// # Errors
    /// [`ConfigError::InvalidParameter`] (`window` or `N`).
    pub fn new(window: Duration, correlation: PairCorrelation) -> Result<Self, ConfigError> {
        if window.is_zero() {
            return Err(ConfigError::InvalidParameter("window"));
        }
        if N == 0 || N > usize::from(u16::MAX) {
            return Err(ConfigError::InvalidParameter("N"));
        }
        Ok(Self {
            window,
            correlation,
            samples: [Sample::default(); N],
            len: 0,
            next: 0,
            newest: None,
            ignored: 0,
        })
    }

    /// The window, µs.
    #[must_use]
    pub const fn window(&self) -> Duration {
        self.window
    }

    /// Number of samples held (in the window or not).
    #[must_use]
    pub const fn len(&self) -> usize {
        self.len
    }

    /// `true` when no sample is held.
    #[must_use]
    pub const fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Orientations refused by [`HeadingAverage::push`] so far.
    #[must_use]
    pub const fn ignored(&self) -> u32 {
        self.ignored
    }

    /// Drops every sample.
    pub fn clear(&mut self) {
        self.len = 0;
        self.next = 0;
        self.newest = None;
    }

    /// Adds `o` if it is [`Quality::Good`](crate::Quality::Good), finite with
    /// `std_rad > 0`, not older than the newest sample and not that sample
    /// again; returns whether it was added (refusals are counted in
    /// [`HeadingAverage::ignored`]).
    pub fn push(&mut self, o: &Orientation) -> bool {
        let h = o.heading;
        let usable = o.quality.is_good()
            && h.rad.is_finite()
            && h.std_rad.is_finite()
            && h.std_rad > 0.0
            && self.newest.is_none_or(|n| {
                o.at > n.at || (o.at == n.at && h.rad.to_bits() != n.rad.to_bits())
            });
        if !usable {
            self.ignored = self.ignored.saturating_add(1);
            return false;
        }
        let sample = Sample {
            at: o.at,
            rad: h.rad,
            std_rad: h.std_rad,
        };
        if let Some(slot) = self.samples.get_mut(self.next) {
            *slot = sample;
        }
        // `next < N` and `len < N` here, so neither addition saturates.
        let after = self.next.saturating_add(1);
        self.next = if after >= N { 0 } else { after };
        if self.len < N {
            self.len = self.len.saturating_add(1);
        }
        self.newest = Some(sample);
        true
    }

    /// The mean of the samples stamped within `window` before `now` (and not
    /// after it); `None` when there is none.
    #[must_use]
    pub fn mean(&self, now: Instant) -> Option<AveragedHeading> {
        let in_window =
            |s: &&Sample| s.at <= now && now.saturating_duration_since(s.at) <= self.window;
        let held = self.samples.iter().take(self.len);
        let mut n: u16 = 0;
        let mut sum = 0.0_f32;
        let mut max_std = 0.0_f32;
        let mut newest = Instant::ZERO;
        for s in held.clone().filter(in_window) {
            n = n.saturating_add(1);
            sum += s.rad;
            if s.std_rad > max_std {
                max_std = s.std_rad;
            }
            if s.at > newest {
                newest = s.at;
            }
        }
        if n == 0 || max_std.is_nan() || max_std <= 0.0 {
            return None;
        }
        let nf = f32::from(n);
        // RMS of the stds, scaled by the largest so that nothing underflows.
        let mut sum_sq = 0.0_f32;
        let mut sum_age: u128 = 0;
        for s in held.filter(in_window) {
            let q = s.std_rad / max_std;
            sum_sq += q * q;
            // At most N ages below 2^64 each: cannot saturate.
            sum_age = sum_age.saturating_add(u128::from(
                newest.saturating_duration_since(s.at).as_micros(),
            ));
        }
        let rms = max_std * crosstrack_fpu::sqrtf(sum_sq / nf);
        let factor = match self.correlation {
            PairCorrelation::Independent => 1.0,
            PairCorrelation::SharedPings => crosstrack_fpu::sqrtf(2.0 - 1.0 / nf),
        };
        let std_rad = rms * factor / crosstrack_fpu::sqrtf(nf);
        // `n > 0` (checked above), so the division always succeeds.
        let mean_age = sum_age
            .checked_div(u128::from(n))
            .and_then(|m| u64::try_from(m).ok())
            .unwrap_or(u64::MAX);
        let at = Instant::from_micros(newest.as_micros().saturating_sub(mean_age));
        let rad = sum / nf;
        (rad.is_finite() && std_rad.is_finite() && std_rad > 0.0).then_some(AveragedHeading {
            heading: Heading { rad, std_rad },
            at,
            count: n,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimator::Quality;
    use crosstrack_hal::orientation::SonarId;

    fn o(ms: u64, rad: f32, std_rad: f32, quality: Quality) -> Orientation {
        Orientation {
            heading: Heading { rad, std_rad },
            wall_distance_mm: 700.0,
            wall_distance_std_mm: 1.0,
            at: Instant::from_millis(ms),
            span: Duration::from_millis(40),
            quality,
        }
    }

    #[test]
    fn only_good_finite_in_order() {
        let mut a: HeadingAverage<4> =
            HeadingAverage::new(Duration::from_millis(500), PairCorrelation::Independent).unwrap();
        assert!(a.push(&o(100, 0.01, 0.002, Quality::Good)));
        assert!(!a.push(&o(100, 0.01, 0.002, Quality::Good)), "duplicate");
        assert!(!a.push(&o(50, 0.01, 0.002, Quality::Good)), "older");
        assert!(!a.push(&o(150, f32::NAN, 0.002, Quality::Good)));
        assert!(!a.push(&o(150, 0.01, 0.0, Quality::Good)));
        assert!(!a.push(&o(150, 0.01, 0.002, Quality::Locking(SonarId::Front))));
        assert_eq!(a.ignored(), 5);
        assert_eq!(a.len(), 1);
    }

    #[test]
    fn ring_keeps_the_newest_and_the_window_applies() {
        let mut a: HeadingAverage<3> =
            HeadingAverage::new(Duration::from_millis(100), PairCorrelation::Independent).unwrap();
        for k in 0..5_u64 {
            let rad = 0.001 * f32::from(u16::try_from(k).unwrap());
            a.push(&o(40 * k, rad, 0.002, Quality::Good));
        }
        assert_eq!(a.len(), 3);
        // Held: 80, 120, 160 ms; at 200 ms the window keeps 120 and 160.
        let m = a.mean(Instant::from_millis(200)).unwrap();
        assert_eq!(m.count, 2);
        assert!((m.heading.rad - 0.0035).abs() < 1e-6);
        assert_eq!(m.at, Instant::from_millis(140));
        // Nothing from the future, nothing too old.
        assert_eq!(a.mean(Instant::from_millis(10)), None);
        assert_eq!(a.mean(Instant::from_millis(1000)), None);
        a.clear();
        assert!(a.is_empty());
    }

    #[test]
    fn shared_pings_inflate_the_std() {
        let mut a: HeadingAverage<16> =
            HeadingAverage::new(Duration::from_millis(500), PairCorrelation::SharedPings).unwrap();
        for k in 0..12_u64 {
            a.push(&o(40 * k, 0.0, 0.002, Quality::Good));
        }
        let m = a.mean(Instant::from_millis(450)).unwrap();
        let expected = 0.002 / 12.0_f32.sqrt() * (2.0_f32 - 1.0 / 12.0).sqrt();
        assert!((m.heading.std_rad - expected).abs() < 1e-7);
    }

    #[test]
    fn bad_parameters() {
        assert!(HeadingAverage::<4>::new(Duration::ZERO, PairCorrelation::Independent).is_err());
        assert_eq!(
            HeadingAverage::<0>::new(Duration::from_millis(1), PairCorrelation::Independent),
            Err(ConfigError::InvalidParameter("N"))
        );
    }
}
