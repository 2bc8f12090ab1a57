//! [`GyroHeading`]: a heading from a gyro's yaw rate — the rate, less the
//! bias learnt while the robot stands still, integrated — reported as a
//! hal [`HeadingSensor`] with its error figures.
//!
//! # The error model
//!
//! The rate is `ω_m = ω + b + n`, `n` white with the gyro's noise density
//! `N` (rad/s/√Hz, the angle random walk coefficient). Integrated, `n`
//! makes the heading a random walk of rate `N²` rad²/s; a bias error `δb`
//! left after the estimate makes it a ramp `δb·t`. So the sensor reports
//! ([`HeadingSample`]):
//!
//! * `random_walk_rad2_s = N²·max(1, f·Δ)`: reading every sample
//!   (`Δ ≤ 1/f` at the data rate `f`) integrates the noise as it is; a
//!   slower reader holds one sample of every `f·Δ` and multiplies the walk
//!   by that much;
//! * `bias_std_rad_s = √(σ²/n + R²·t_b)`: the standstill mean of `n`
//!   samples of standard deviation `σ` (both measured), grown by the bias
//!   instability `R` (rad/s/√s, a rate random walk) over the time `t_b`
//!   since the estimate;
//! * `noise_std_rad = σ·Δ/√3`: the part of the last interval's rate not
//!   integrated yet, the only white term.
//!
//! # Standstill
//!
//! While the caller says the robot is still (`still` in
//! [`HeadingSensor::heading`], or [`GyroHeading::set_still`]) the heading
//! is held (a zero-rate update) and the samples are averaged; once a
//! standstill has lasted [`GyroConfig::min_standstill`] its mean is the
//! bias (refined while it lasts, kept after it). The first such bias sets
//! the reference: heading 0 at that instant; before it there is no heading.

use crosstrack_core::time::{Duration, Instant};
use crosstrack_hal::orientation::{self, HeadingSample, HeadingSensor};

use crate::lsm6dso::{Interface, Lsm6dso};

/// A gyro's yaw rate, one sample at a time.
pub trait Gyro {
    /// The gyro's error.
    type Error: orientation::Error;
    /// The newest sample not read yet, rad/s counter-clockwise positive.
    ///
    /// # Errors
    /// The gyro's.
    fn yaw_rate(&mut self) -> Result<Option<f32>, Self::Error>;
    /// The data rate, Hz.
    fn rate_hz(&self) -> f32;
}

impl<I: Interface> Gyro for Lsm6dso<I> {
    type Error = crate::lsm6dso::Error<I::Error>;
    fn yaw_rate(&mut self) -> Result<Option<f32>, Self::Error> {
        Lsm6dso::yaw_rate(self)
    }
    fn rate_hz(&self) -> f32 {
        self.config().rate.hz()
    }
}

/// What the heading needs to know about its gyro.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GyroConfig {
    /// Rate noise density `N`, rad/s/√Hz (`> 0`).
    pub noise_density_rad_s_rt_hz: f32,
    /// Bias instability as a rate random walk `R`, rad/s/√s (`≥ 0`).
    pub bias_walk_rad_s_rt_s: f32,
    /// How long a standstill must last before its mean is the bias.
    pub min_standstill: Duration,
    /// Longer than this without a sample is an error (the part stopped).
    pub max_gap: Duration,
}

impl Default for GyroConfig {
    /// The LSM6DSO's typical 3.8 mdps/√Hz (6.6e-5 rad/s/√Hz, datasheet
    /// DS12140), a bias walk of 2e-6 rad/s/√s (an assumption: ST gives
    /// none; about 0.4 °/h after a minute), a 1 s standstill, 100 ms gaps.
    fn default() -> Self {
        Self {
            noise_density_rad_s_rt_hz: 3.8e-3 * core::f32::consts::PI / 180.0,
            bias_walk_rad_s_rt_s: 2e-6,
            min_standstill: Duration::from_secs(1),
            max_gap: Duration::from_millis(100),
        }
    }
}

impl GyroConfig {
    /// Checks every field.
    ///
    /// # Errors
    /// The name of the first bad field.
    pub fn validate(&self) -> Result<(), &'static str> {
        if !(self.noise_density_rad_s_rt_hz.is_finite() && self.noise_density_rad_s_rt_hz > 0.0) {
            return Err("noise_density_rad_s_rt_hz");
        }
        if !(self.bias_walk_rad_s_rt_s.is_finite() && self.bias_walk_rad_s_rt_s >= 0.0) {
            return Err("bias_walk_rad_s_rt_s");
        }
        if self.min_standstill.is_zero() {
            return Err("min_standstill");
        }
        if self.max_gap.is_zero() {
            return Err("max_gap");
        }
        Ok(())
    }
}

/// A running mean and variance (Welford; `f32` is enough for the
/// thousands of similar samples of a standstill).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Stats {
    n: u32,
    mean: f32,
    m2: f32,
    since: Option<Instant>,
}

impl Stats {
    fn push(&mut self, x: f32) {
        self.n = self.n.saturating_add(1);
        #[allow(clippy::cast_precision_loss)]
        let n = self.n as f32;
        let d = x - self.mean;
        self.mean += d / n;
        self.m2 += d * (x - self.mean);
    }

    fn variance(&self) -> f32 {
        #[allow(clippy::cast_precision_loss)]
        let n = self.n.saturating_sub(1).max(1) as f32;
        (self.m2 / n).max(0.0)
    }
}

/// The bias in force.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Bias {
    rad_s: f32,
    /// Variance of the estimate when it was made, (rad/s)².
    var: f32,
    /// The sample standard deviation seen, rad/s.
    sample_std: f32,
    at: Instant,
}

/// A heading from a gyro; see the [module docs](self).
#[derive(Debug)]
pub struct GyroHeading<G> {
    gyro: G,
    config: GyroConfig,
    still: bool,
    standstill: Stats,
    bias: Option<Bias>,
    since: Option<Instant>,
    heading_rad: f32,
    /// The newest sample and when it was read.
    rate: Option<(f32, Instant)>,
    /// Time between the last two samples read, s.
    sample_interval_s: f32,
    last: Option<Instant>,
}

impl<G: Gyro> GyroHeading<G> {
    /// A heading on `gyro` (initialised); no reference until the first
    /// standstill.
    ///
    /// # Errors
    /// The name of a bad [`GyroConfig`] field.
    pub fn new(gyro: G, config: GyroConfig) -> Result<Self, &'static str> {
        config.validate()?;
        Ok(Self {
            gyro,
            config,
            still: false,
            standstill: Stats::default(),
            bias: None,
            since: None,
            heading_rad: 0.0,
            rate: None,
            sample_interval_s: 0.0,
            last: None,
        })
    }

    /// The gyro.
    pub fn gyro_mut(&mut self) -> &mut G {
        &mut self.gyro
    }

    /// Gives the gyro back.
    pub fn release(self) -> G {
        self.gyro
    }

    /// The bias in force, rad/s.
    #[must_use]
    pub fn bias_rad_s(&self) -> Option<f32> {
        self.bias.map(|b| b.rad_s)
    }

    /// Tells the heading whether the robot is still (held until changed).
    pub fn set_still(&mut self, still: bool) {
        if still != self.still {
            self.standstill = Stats::default();
        }
        self.still = still;
    }

    /// Reads the gyro and advances the heading to `now`. Call it at least
    /// at the gyro's data rate to integrate every sample (see the module
    /// docs); [`HeadingSensor::heading`] calls it too.
    ///
    /// # Errors
    /// The gyro's (a gap in the samples is [`HeadingSensor::heading`]'s
    /// [`GapError::Gap`]).
    pub fn update(&mut self, now: Instant) -> Result<(), G::Error> {
        let dt = self
            .last
            .and_then(|t| now.checked_duration_since(t))
            .map_or(0.0, Duration::as_secs_f32);
        if self.last.is_some_and(|t| now < t) {
            // Time went backwards: nothing to integrate.
            return Ok(());
        }
        self.last = Some(now);
        // The rate held since the last update is integrated first.
        if !self.still
            && let (Some((rate, _)), Some(bias)) = (self.rate, self.bias)
        {
            self.heading_rad += (rate - bias.rad_s) * dt;
        }
        let sample = self.gyro.yaw_rate()?;
        if let Some(rate) = sample.filter(|r| r.is_finite()) {
            if let Some((_, at)) = self.rate {
                self.sample_interval_s = now.saturating_duration_since(at).as_secs_f32();
            }
            self.rate = Some((rate, now));
            if self.still {
                self.learn(rate, now);
            }
        }
        Ok(())
    }

    /// One standstill sample.
    fn learn(&mut self, rate: f32, now: Instant) {
        if self.standstill.since.is_none() {
            self.standstill.since = Some(now);
        }
        self.standstill.push(rate);
        let lasted = self
            .standstill
            .since
            .map_or(Duration::ZERO, |t| now.saturating_duration_since(t));
        if lasted >= self.config.min_standstill && self.standstill.n >= 2 {
            let var = self.standstill.variance();
            #[allow(clippy::cast_precision_loss)]
            let n = self.standstill.n as f32;
            self.bias = Some(Bias {
                rad_s: self.standstill.mean,
                var: var / n,
                sample_std: libm::sqrtf(var),
                at: now,
            });
            if self.since.is_none() {
                self.since = Some(now);
                self.heading_rad = 0.0;
            }
        }
    }

    /// The heading at the last update with its error figures, if there is
    /// a reference.
    #[must_use]
    pub fn sample(&self) -> Option<HeadingSample> {
        let (since, bias, at) = (self.since?, self.bias?, self.last?);
        let n = self.config.noise_density_rad_s_rt_hz;
        let rate = self.gyro.rate_hz();
        let held = (self.sample_interval_s * rate).max(1.0);
        let t_b = at.saturating_duration_since(bias.at).as_secs_f32();
        let r = self.config.bias_walk_rad_s_rt_s;
        let interval = if rate > 0.0 { 1.0 / rate } else { 0.0 };
        Some(HeadingSample {
            at,
            since,
            rad: self.heading_rad,
            noise_std_rad: bias.sample_std * self.sample_interval_s.max(interval)
                / libm::sqrtf(3.0),
            random_walk_rad2_s: n * n * held,
            bias_std_rad_s: libm::sqrtf(bias.var + r * r * t_b),
        })
    }

    /// `true` when no sample came for longer than
    /// [`GyroConfig::max_gap`].
    fn starved(&self, now: Instant) -> bool {
        self.rate
            .is_some_and(|(_, at)| now.saturating_duration_since(at) > self.config.max_gap)
    }
}

/// The error of a [`GyroHeading`]: its gyro's, or a gap in the samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GapError<E> {
    /// The gyro's error.
    Gyro(E),
    /// No sample for longer than [`GyroConfig::max_gap`] (the heading kept
    /// integrating the last rate).
    Gap,
}

impl<E: orientation::Error> orientation::Error for GapError<E> {
    fn kind(&self) -> orientation::ErrorKind {
        match self {
            Self::Gyro(e) => e.kind(),
            Self::Gap => orientation::ErrorKind::Timeout,
        }
    }
}

impl<G: Gyro> orientation::ErrorType for GyroHeading<G> {
    type Error = GapError<G::Error>;
}

impl<G: Gyro> HeadingSensor for GyroHeading<G> {
    fn heading(&mut self, now: Instant, still: bool) -> Result<Option<HeadingSample>, Self::Error> {
        self.update(now).map_err(GapError::Gyro)?;
        self.set_still(still);
        if self.starved(now) {
            return Err(GapError::Gap);
        }
        Ok(self.sample())
    }
}
