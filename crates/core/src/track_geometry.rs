//! Track geometry — the radius ratio `C_R = D_R/D_L` and the effective
//! gauge — and their joint estimator from any heading source.
//!
//! This is the one estimator of the robot's systematic odometry parameters:
//! the supervisor runs it online against the sonars (or an IMU), and the
//! offline calibration (`crosstrack-calibrate`) runs the same code on logged
//! encoder ticks and motion-capture, IMU or compass headings.
//!
//! # The heading-increment model
//!
//! Over any interval, let `d_L`, `d_R` be the distances the encoders report
//! at the *nominal* diameter `D_n` (mm). The tracks really travelled
//! `(D_L/D_n)·d_L` and `(D_R/D_n)·d_R`, and the robot turned by their
//! difference over the **effective gauge** `b` (for skid steering the
//! ICR-expanded gauge `χ·b_track`, for wheels with castors whatever turns the
//! robot as it really turns):
//!
//! ```text
//! Δθ = ((D_R/D_n)·d_R − (D_L/D_n)·d_L)/b  =  g·a + h·c
//! a  = (d_R − d_L)/b_n       (the nominal rotation, rad)
//! c  = (d_R + d_L)/b_n       (twice the nominal distance over b_n)
//! g  = (D_m/D_n)·(b_n/b),    h = g·(C_R − 1)/(C_R + 1)
//! ```
//!
//! with `b_n` the nominal gauge and `D_m = (D_L + D_R)/2`. The model is
//! **linear** in `(g, h)` and uses the *measured* wheel increments, so it
//! holds whichever controller drove the robot (the cross-coupled loop,
//! another, or a person with a joystick) and on straights, arcs and spot
//! turns alike. Straight driving (`a ≈ 0`) observes `h` times the distance;
//! turning (`c ≈ 0`) observes `g` times the rotation: without turns the
//! gauge is not observable, and without the gauge a straight-line `C_R`
//! is wrong by the gauge's error (`C_R − 1` short by `1/χ` on tracks).
//! Back to the geometry:
//!
//! ```text
//! C_R = (g + h)/(g − h),     b = b_n·(D_m/D_n)/g
//! ```
//!
//! Headings alone measure `b/D_m`: the gauge in mm is reported at the
//! nominal mean diameter (`D_m = D_n`) unless the mean diameter is known
//! otherwise (from positions: the offline calibration measures it).
//!
//! # The estimator
//!
//! [`GeometryEstimator`] is the Kalman filter of that model with the heading
//! as a third state, `x = (θ, g, h)`. Between headings it accumulates the
//! wheel increments ([`GeometryEstimator::advance`], a few additions per
//! control period: the propagation matrices of consecutive intervals simply
//! add); a heading ([`GeometryEstimator::measure`]) applies the accumulated
//! propagation and the measurement update in one go. The heading's own
//! wander — slip the encoders do not see — is a random walk whose variance
//! grows with the rotation, the distance and the time driven
//! ([`HeadingWalk`]); the heading source's noise is white with the
//! standard deviation it reports. For this linear Gaussian model the
//! filter's covariance is the Cramér–Rao bound of the data it has seen, so
//! [`GeometryEstimate`] reports it as the bound, and beside it the
//! standard deviations scaled by the observed consistency of the
//! innovations (their mean normalised square), so that a noise model that
//! is too optimistic shows in the reported uncertainty instead of hiding
//! in it.
//!
//! Which headings are fed is the caller's choice, and the same filter
//! serves both uses: online, every independent heading the sensor gives
//! (every disjoint sonar pair: the supervisor's `heading_interval`);
//! offline from a log, a heading at the start and at the end of each run
//! (a *closure*: the whole run's accumulated drift in one observation),
//! [`GeometryEstimator::reanchor`] between runs.
//!
//! The heading's random walk is learnt, not configured: one filter per
//! level of [`WALK_GRID_PER_MM`], mixed by the likelihood of the headings
//! ([`GeometryEstimate::walk_per_mm`] reports the level the data support).
//!
//! # The heading noise
//!
//! A heading's reported std is its source's belief (for the sonars, the
//! range noise a user read off a datasheet), so the white noise is learnt
//! too: each hypothesis scales every reported variance `r` by `κ`, and
//! uses `κ·r` in the anchor, the glitch gate, the update and the
//! likelihood. With `P` the predicted heading variance and `S = P + κ·r`
//! the innovation's, `(ν² − P)/r` is an unbiased estimate of `κ` of
//! variance `2·(S/r)²`; `κ` is their weighted mean, each weighted by its
//! information relative to a heading that is all sensor noise,
//! `(κ·r/S)²`, beside a prior `κ = 1` worth [`NOISE_PRIOR_HEADINGS`]
//! headings, inside [`NOISE_SCALE_RANGE`]. Dense headings (`P ≪ κ·r`: the
//! sonars' every pair) learn it within a few per cent in a minute; an
//! innovation the prediction dominates (a closure over a whole run)
//! teaches almost nothing, so it cannot confuse the white noise with the
//! walk. [`GeometryEstimate::heading_noise_scale`] reports it; the
//! consistency scaling of the std (mean NIS above 1) then sees only what
//! the learnt noise and walk leave unexplained.
//!
//! # Robustness
//!
//! Headings may be wrapped or unwrapped: the innovation is wrapped to
//! `(−π, π]` about the prediction. An innovation beyond `gate_sigma`
//! standard deviations is a glitch: it is rejected and counted, and after
//! `max_consecutive_rejects` in a row the heading reference is dropped and
//! re-anchored (the robot was lifted, the wall ended, the sensor
//! re-initialised). Every rejection leaves the estimate unchanged; bad
//! inputs are errors that leave the whole estimator unchanged.
//!
//! ```
//! use crosstrack_core::identifier::Heading;
//! use crosstrack_core::time::Duration;
//! use crosstrack_core::track_geometry::{EstimatorConfig, Geometry, GeometryEstimator};
//! use crosstrack_core::tracks::Tracks;
//!
//! // A robot whose right wheel is 0.3 % larger and whose effective gauge is
//! // 640 mm, though its nominal gauge is 600 mm; it drives a square.
//! let truth = Geometry { c_r: 1.003, gauge_mm: 640.0 };
//! let mut est = GeometryEstimator::new(EstimatorConfig::new(600.0))?;
//! let h = |rad| Heading { rad, std_rad: 1e-3 };
//! let (mut theta, dt) = (0.0_f32, Duration::from_millis(100));
//! est.measure(h(theta))?;
//! for side in 0..8 {
//!     // 1 m straight (10 mm steps), then a quarter turn on the spot.
//!     for _ in 0..100 {
//!         let d = Tracks::both(10.0);
//!         theta += truth.heading_increment_rad(d, 600.0);
//!         est.advance(d, dt)?;
//!     }
//!     let turn = if side < 4 { 1.0 } else { -1.0 } * core::f32::consts::FRAC_PI_2 * 300.0 / 50.0;
//!     for _ in 0..50 {
//!         let d = Tracks::new(-turn, turn);
//!         theta += truth.heading_increment_rad(d, 600.0);
//!         est.advance(d, dt)?;
//!     }
//!     est.measure(h(theta))?;
//! }
//! let e = est.estimate();
//! assert!((e.geometry.c_r - 1.003).abs() < 3.0 * e.c_r_std_bound);
//! assert!((e.geometry.gauge_mm - 640.0).abs() < 3.0 * e.gauge_std_bound_mm);
//! # Ok::<(), crosstrack_core::Error>(())
//! ```

use crate::error::{Error, Result};
use crate::identifier::{Estimate, Freeze, Heading, Identifier, IdentifierInput, Status};
use crate::num::{bounded_input, non_negative_param, positive_param, wrap_angle};
use crate::time::Duration;
use crate::tracks::Tracks;

/// Largest plausible distance of either track in one [`GeometryEstimator::advance`]
/// call, mm (1 km): more is an encoder fault or a counter wrap.
pub const MAX_ADVANCE_MM: f32 = 1e6;

/// Longest time one [`GeometryEstimator::advance`] call may span (1 h).
pub const MAX_ADVANCE: Duration = Duration::from_secs(3600);

/// Checks one interval's encoder distances `d` (mm) and span `dt` against
/// [`MAX_ADVANCE_MM`] and [`MAX_ADVANCE`].
pub(crate) fn check_advance(d: Tracks<f32>, dt: Duration) -> Result<()> {
    bounded_input(d.left, MAX_ADVANCE_MM, "distance")?;
    bounded_input(d.right, MAX_ADVANCE_MM, "distance")?;
    if dt > MAX_ADVANCE {
        return Err(Error::InvalidTimeStep {
            dt_us: dt.as_micros(),
            max_us: MAX_ADVANCE.as_micros(),
        });
    }
    Ok(())
}

/// The geometry the odometry needs beyond the nominal values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Geometry {
    /// The radius ratio `C_R = D_R/D_L` (dimensionless): the compensation
    /// gain that makes the tracks' ground speeds equal when `C_L = 1`.
    pub c_r: f32,
    /// The effective gauge `b`, mm: what turns the robot as it really turns
    /// (for tracks, the ICR-expanded gauge).
    pub gauge_mm: f32,
}

impl Geometry {
    /// The nominal geometry: equal diameters and the nominal gauge (mm).
    #[must_use]
    pub const fn nominal(gauge_mm: f32) -> Self {
        Self { c_r: 1.0, gauge_mm }
    }

    /// Checks that `C_R` is in `(0.5, 2)` and the gauge is positive and finite.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] (`c_r` or `gauge_mm`).
    pub fn validate(&self) -> Result<()> {
        if !(self.c_r.is_finite() && self.c_r > 0.5 && self.c_r < 2.0) {
            return Err(Error::InvalidParameter("c_r"));
        }
        positive_param(self.gauge_mm, "gauge_mm")?;
        Ok(())
    }

    /// The model gains `(g, h)` (dimensionless) of this geometry for the
    /// nominal gauge `nominal_gauge_mm` (mm), at the nominal mean diameter.
    #[must_use]
    pub fn gains(&self, nominal_gauge_mm: f32) -> Gains {
        let g = nominal_gauge_mm / self.gauge_mm;
        Gains {
            g,
            h: g * (self.c_r - 1.0) / (self.c_r + 1.0),
        }
    }

    /// The geometry of the model gains `gains` for the nominal gauge
    /// `nominal_gauge_mm` (mm), at the nominal mean diameter.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] (`gains`) unless `0 < |h| < g` holds loosely
    /// enough for a finite, plausible geometry ([`Geometry::validate`]).
    pub fn from_gains(gains: Gains, nominal_gauge_mm: f32) -> Result<Self> {
        let Gains { g, h } = gains;
        let geometry = Self {
            c_r: (g + h) / (g - h),
            gauge_mm: nominal_gauge_mm / g,
        };
        geometry
            .validate()
            .map_err(|_| Error::InvalidInput("gains"))?;
        Ok(geometry)
    }

    /// The true track distances (mm) for encoder distances `d` at the
    /// nominal diameter (mm), at the nominal mean diameter:
    /// `d_L·2/(1 + C_R)` and `d_R·2·C_R/(1 + C_R)`. With these and
    /// [`Geometry::gauge_mm`], dead reckoning is calibrated.
    #[must_use]
    pub fn true_distances(&self, d: Tracks<f32>) -> Tracks<f32> {
        let k = 2.0 / (1.0 + self.c_r);
        Tracks::new(d.left * k, d.right * k * self.c_r)
    }

    /// The heading change (rad) of encoder distances `d` (mm, at the nominal
    /// diameter) for nominal gauge `nominal_gauge_mm` (mm): `g·a + h·c`.
    #[must_use]
    pub fn heading_increment_rad(&self, d: Tracks<f32>, nominal_gauge_mm: f32) -> f32 {
        self.gains(nominal_gauge_mm)
            .heading_increment_rad(Regressors::of(d, nominal_gauge_mm))
    }
}

/// The model gains: `Δθ = g·a + h·c` (both dimensionless).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gains {
    /// `g = (D_m/D_n)·(b_n/b)`: the rotation gain, 1 for the nominal robot.
    pub g: f32,
    /// `h = g·(C_R − 1)/(C_R + 1)`: the straight-line drift gain, 0 for
    /// equal diameters.
    pub h: f32,
}

impl Gains {
    /// `g·a + h·c`, rad.
    #[must_use]
    pub fn heading_increment_rad(&self, r: Regressors) -> f32 {
        self.g * r.a + self.h * r.c
    }
}

/// The regressors of an interval: `a = (d_R − d_L)/b_n` (rad) and
/// `c = (d_R + d_L)/b_n` (dimensionless), for encoder distances at the
/// nominal diameter.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Regressors {
    /// Nominal rotation `(d_R − d_L)/b_n`, rad.
    pub a: f32,
    /// `(d_R + d_L)/b_n`, dimensionless.
    pub c: f32,
}

impl Regressors {
    /// The regressors of encoder distances `d` (mm) for nominal gauge
    /// `nominal_gauge_mm` (mm).
    #[must_use]
    pub fn of(d: Tracks<f32>, nominal_gauge_mm: f32) -> Self {
        Self {
            a: d.difference() / nominal_gauge_mm,
            c: d.sum() / nominal_gauge_mm,
        }
    }
}

/// The heading's random walk: the slip that turns the robot without the
/// encoders seeing it. Its variance grows by
/// `per_rad·|a| + per_mm·|d| + per_s·dt` over an interval with nominal
/// rotation `a` (rad), distance of the centre `d` (mm) and duration `dt`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct HeadingWalk {
    /// rad² per rad of nominal rotation, `>= 0`.
    pub per_rad: f32,
    /// rad² per mm driven, `>= 0`.
    pub per_mm: f32,
    /// rad² per second, `>= 0`.
    pub per_s: f32,
}

impl HeadingWalk {
    /// No wander: the heading obeys the model exactly (white sensor noise
    /// only).
    pub const NONE: Self = Self {
        per_rad: 0.0,
        per_mm: 0.0,
        per_s: 0.0,
    };

    /// Checks that every rate is finite and `>= 0`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the rate.
    pub fn validate(&self) -> Result<()> {
        non_negative_param(self.per_rad, "walk_per_rad")?;
        non_negative_param(self.per_mm, "walk_per_mm")?;
        non_negative_param(self.per_s, "walk_per_s")?;
        Ok(())
    }
}

/// How many levels of the heading's random walk the estimator weighs.
pub const WALK_HYPOTHESES: usize = 8;

/// The default levels, rad² per mm driven: none, then one decade apart
/// from 1e-11 (a heading wander of 0.006°/√m) to 1e-8 (0.18°/√m), which
/// spans smooth floors to loose ground.
pub const WALK_GRID_PER_MM: [f32; WALK_HYPOTHESES] =
    [0.0, 1e-11, 3.16e-11, 1e-10, 3.16e-10, 1e-9, 3.16e-9, 1e-8];

/// The prior of the heading noise's scale `κ = 1` (the source's reported
/// std is right) weighs as much as this many headings whose innovation is
/// all sensor noise: enough that the first innovations (one `χ²(1)` draw
/// each) cannot throw it far, few enough that 60 s of sonar pairs
/// (≈ 700 headings) learn it to a few per cent.
pub const NOISE_PRIOR_HEADINGS: f32 = 4.0;

/// The range of the heading noise's scale `κ` (on the reported variance,
/// dimensionless): a reported std from 10× too large to 10× too small.
pub const NOISE_SCALE_RANGE: (f32, f32) = (1e-2, 1e2);

/// Prior knowledge of the geometry: a mean and a standard deviation for
/// each parameter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prior {
    /// Prior mean.
    pub mean: Geometry,
    /// Prior standard deviation of `C_R` (dimensionless), `> 0`.
    pub c_r_std: f32,
    /// Prior standard deviation of the gauge *relative to its mean*
    /// (dimensionless), `>= 0`. Zero holds the gauge at its prior mean: the
    /// paper's straight-line identification, which needs the gauge known.
    pub gauge_rel_std: f32,
}

/// Tuning of the [`GeometryEstimator`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EstimatorConfig {
    /// Nominal gauge `b_n`, mm, `> 0`: the gauge the encoder distances are
    /// referred to (the regressors' scale).
    pub nominal_gauge_mm: f32,
    /// What is known before any heading.
    pub prior: Prior,
    /// The heading's random walk that every hypothesis has.
    pub walk: HeadingWalk,
    /// The hypotheses of the walk's unknown level, rad² per mm driven, each
    /// `>= 0`, added to `walk.per_mm`: the estimator runs one filter per
    /// hypothesis and weighs them by the likelihood of the headings
    /// (multiple-model estimation), so the level is learnt from the data.
    /// Equal values make it one filter.
    pub walk_grid_per_mm: [f32; WALK_HYPOTHESES],
    /// Whether the white heading noise's scale is learnt from the
    /// innovations (module docs, *The heading noise*): each heading's
    /// reported variance is multiplied by the scale `κ` the innovations
    /// support, so a source whose reported std is 3× too large or too
    /// small neither biases the estimate nor makes its std dishonest.
    /// `false` takes every reported std at its word (`κ = 1`).
    pub learn_heading_noise: bool,
    /// Largest heading standard deviation used, rad, `> 0`.
    pub max_heading_std_rad: f32,
    /// An innovation beyond this many of its standard deviations is a glitch
    /// and is rejected, `> 0`.
    pub gate_sigma: f32,
    /// After this many rejections in a row the heading reference is dropped
    /// and the next heading anchors (`>= 1`).
    pub max_consecutive_rejects: u8,
}

impl EstimatorConfig {
    /// Defaults for a robot of nominal gauge `nominal_gauge_mm` (mm): prior
    /// `C_R = 1 ± 0.05` and the nominal gauge ± 50 % (skid steering expands
    /// it by up to about 1.6), the heading's random walk learnt among
    /// [`WALK_GRID_PER_MM`], the heading noise's scale learnt, headings up
    /// to 0.05 rad (≈ 3°) of standard deviation, a 6-sigma glitch gate,
    /// re-anchoring after 5 glitches in a row.
    #[must_use]
    pub const fn new(nominal_gauge_mm: f32) -> Self {
        Self {
            nominal_gauge_mm,
            prior: Prior {
                mean: Geometry::nominal(nominal_gauge_mm),
                c_r_std: 0.05,
                gauge_rel_std: 0.5,
            },
            walk: HeadingWalk::NONE,
            walk_grid_per_mm: WALK_GRID_PER_MM,
            learn_heading_noise: true,
            max_heading_std_rad: 0.05,
            gate_sigma: 6.0,
            max_consecutive_rejects: 5,
        }
    }

    /// As [`EstimatorConfig::new`], with the walk known to be
    /// `walk` (a single filter, no learnt level).
    #[must_use]
    pub const fn with_known_walk(nominal_gauge_mm: f32, walk: HeadingWalk) -> Self {
        let mut c = Self::new(nominal_gauge_mm);
        c.walk = walk;
        c.walk_grid_per_mm = [0.0; WALK_HYPOTHESES];
        c
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the first bad field.
    pub fn validate(&self) -> Result<()> {
        positive_param(self.nominal_gauge_mm, "nominal_gauge_mm")?;
        self.prior.mean.validate()?;
        positive_param(self.prior.c_r_std, "c_r_std")?;
        non_negative_param(self.prior.gauge_rel_std, "gauge_rel_std")?;
        if self.prior.gauge_rel_std >= 1.0 {
            return Err(Error::InvalidParameter("gauge_rel_std"));
        }
        self.walk.validate()?;
        for &q in &self.walk_grid_per_mm {
            non_negative_param(q, "walk_grid_per_mm")?;
        }
        positive_param(self.max_heading_std_rad, "max_heading_std_rad")?;
        positive_param(self.gate_sigma, "gate_sigma")?;
        if self.max_consecutive_rejects == 0 {
            return Err(Error::InvalidParameter("max_consecutive_rejects"));
        }
        Ok(())
    }

    /// The prior covariance of `(g, h)`: `[var g, cov, var h]`.
    fn prior_covariance(&self) -> [f32; 3] {
        let Gains { g, .. } = self.prior.mean.gains(self.nominal_gauge_mm);
        // g = b_n/b: a relative gauge std is the same relative std of g.
        let sg = g * self.prior.gauge_rel_std;
        // h ≈ g·(C_R − 1)/2 near C_R = 1: dh/dC_R = 2g/(1 + C_R)².
        let c = self.prior.mean.c_r;
        let sh = 2.0 * g / ((1.0 + c) * (1.0 + c)) * self.prior.c_r_std;
        [sg * sg, 0.0, sh * sh]
    }
}

/// What a heading did.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum Measurement {
    /// The first heading after a start, a reset or a re-anchoring: the new
    /// heading reference; the estimate of `(g, h)` is unchanged.
    Anchored,
    /// The estimate was updated.
    Updated {
        /// Innovation (measured minus predicted heading, wrapped), rad.
        innovation_rad: f32,
        /// Its normalised square `ν²/S` (1 on average when the noise model
        /// is right).
        nis: f32,
    },
    /// The heading was not used.
    Rejected(Rejection),
}

/// Why a heading was not used.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Rejection {
    /// Not finite, or its standard deviation not in `(0, max_heading_std_rad]`.
    Invalid,
    /// Beyond the glitch gate.
    Glitch,
    /// Beyond the glitch gate for `max_consecutive_rejects` headings in a
    /// row: the reference was dropped; the next heading anchors.
    Reanchored,
}

/// The estimator's view of the geometry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GeometryEstimate {
    /// The estimated geometry (gauge at the nominal mean diameter).
    pub geometry: Geometry,
    /// The estimated model gains.
    pub gains: Gains,
    /// Covariance of `(g, h)`: `[var g, cov, var h]` (dimensionless).
    pub gains_covariance: [f32; 3],
    /// Standard deviation of `C_R` by the filter's covariance: the
    /// Cramér–Rao bound of the headings used, if the noise model is right.
    pub c_r_std_bound: f32,
    /// Standard deviation of the gauge by the filter's covariance, mm.
    pub gauge_std_bound_mm: f32,
    /// Mean normalised innovation square over the updates (1 when the noise
    /// model is right; `NaN` before any update).
    pub nis_mean: f32,
    /// Standard deviation of `C_R`: the bound scaled by `√nis_mean` when
    /// the innovations are larger than the noise model says.
    pub c_r_std: f32,
    /// Standard deviation of the gauge, scaled likewise, mm.
    pub gauge_std_mm: f32,
    /// Correlation of the `C_R` and gauge estimates (dimensionless).
    pub correlation: f32,
    /// The heading's random walk per mm driven that the headings support,
    /// rad²/mm (the likelihood-weighted mean of the hypotheses).
    pub walk_per_mm: f32,
    /// The scale `κ` on the reported heading variances that the
    /// innovations support (dimensionless; the likelihood-weighted mean of
    /// the hypotheses): 1 when the source's reported std is right, 9 when
    /// it is 3× too small. 1 when [`EstimatorConfig::learn_heading_noise`]
    /// is off.
    pub heading_noise_scale: f32,
    /// The heading noise the estimator uses: `√(κ·mean reported
    /// variance)` over the updates, rad (`NaN` before any update).
    pub heading_std_rad: f32,
    /// Headings that updated the estimate.
    pub updates: u32,
    /// Headings rejected as glitches.
    pub glitches: u32,
    /// Headings rejected as invalid.
    pub invalid: u32,
}

/// One hypothesis of the walk's level: its filter and how well it has
/// predicted the headings.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Hypothesis {
    /// Walk level added per mm driven, rad²/mm.
    per_mm: f32,
    theta: f32,
    gains: Gains,
    /// Covariance of `(θ, g, h)`: `[θθ, θg, θh, gg, gh, hh]`.
    p: [f32; 6],
    /// Log-likelihood of the headings so far, relative to the best
    /// hypothesis (so `<= 0`, and 0 for the best).
    log_lik: f32,
    /// The heading noise's scale: `Σ w·(ν² − P)/r` and `Σ w` over the
    /// updates, `w` each innovation's relative information (module docs).
    noise_sum: f32,
    noise_weight: f32,
}

impl Hypothesis {
    /// The scale `κ` on the reported heading variances (dimensionless):
    /// the prior's [`NOISE_PRIOR_HEADINGS`] at 1 and the weighted
    /// innovations, inside [`NOISE_SCALE_RANGE`].
    fn noise_scale(&self) -> f32 {
        let (lo, hi) = NOISE_SCALE_RANGE;
        let k =
            (NOISE_PRIOR_HEADINGS + self.noise_sum) / (NOISE_PRIOR_HEADINGS + self.noise_weight);
        // NaN (never: both sums are finite and the weight >= 0) is the prior.
        if k.is_nan() {
            1.0
        } else {
            crate::num::clamp(k, lo, hi)
        }
    }

    /// Learns the noise scale from innovation `nu` (rad) of a heading of
    /// reported variance `r` (rad²) with predicted heading variance `p_tt`
    /// (rad²) and innovation variance `s = p_tt + κ·r`.
    fn learn_noise(&mut self, nu: f32, p_tt: f32, r: f32, s: f32) {
        // (ν² − P)/r is an unbiased estimate of κ whose variance is
        // 2·(S/r)²; weighted by its information relative to a heading
        // that is all sensor noise, (κ·r/S)², so that an innovation the
        // prediction dominates (a closure) teaches nothing.
        let relative = self.noise_scale() * r / s;
        let w = relative * relative;
        self.noise_sum += w * (nu * nu - p_tt) / r;
        self.noise_weight += w;
    }

    /// The heading and covariance propagated over the pending interval:
    /// `θ + g·A + h·C`, `F·P·Fᵀ + Q` with `F = [[1, A, C], [0, 1, 0], [0, 0, 1]]`.
    fn predicted(&self, pending: Regressors, walk: f32) -> (f32, [f32; 6]) {
        let Regressors { a, c } = pending;
        let [tt, tg, th, gg, gh, hh] = self.p;
        let theta = self.theta + self.gains.heading_increment_rad(pending);
        let tg2 = tg + a * gg + c * gh;
        let th2 = th + a * gh + c * hh;
        let tt2 = tt + 2.0 * (a * tg + c * th) + a * a * gg + 2.0 * a * c * gh + c * c * hh + walk;
        (theta, [tt2, tg2, th2, gg, gh, hh])
    }

    /// Measurement update with innovation `nu` of variance `s` (for
    /// `H = (1, 0, 0)`: `P − P₀P₀ᵀ/s`, then symmetric positive).
    fn update(&mut self, theta: f32, p: [f32; 6], nu: f32, s: f32) {
        let [tt, tg, th, gg, gh, hh] = p;
        let (kt, kg, kh) = (tt / s, tg / s, th / s);
        self.theta = theta + kt * nu;
        self.gains.g += kg * nu;
        self.gains.h += kh * nu;
        self.p = positive([
            tt - kt * tt,
            tg - kt * tg,
            th - kt * th,
            gg - kg * tg,
            gh - kg * th,
            hh - kh * th,
        ]);
    }

    fn forget_heading(&mut self) {
        let [_, _, _, gg, gh, hh] = self.p;
        self.theta = 0.0;
        self.p = [UNKNOWN_VARIANCE, 0.0, 0.0, gg, gh, hh];
    }

    fn is_finite(&self) -> bool {
        self.theta.is_finite()
            && self.gains.g.is_finite()
            && self.gains.h.is_finite()
            && self.log_lik.is_finite()
            && self.noise_sum.is_finite()
            && self.noise_weight.is_finite()
            && self.p.iter().all(|x| x.is_finite())
    }
}

/// The joint estimator of `C_R` and the effective gauge (module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct GeometryEstimator {
    config: EstimatorConfig,
    hypotheses: [Hypothesis; WALK_HYPOTHESES],
    anchored: bool,
    /// Regressors accumulated since the last heading.
    pending: Regressors,
    /// The walk variance every hypothesis adds over the pending interval
    /// (rad²), and the distance driven in it (mm), which each hypothesis
    /// multiplies by its own level.
    pending_walk: f32,
    pending_mm: f32,
    consecutive_rejects: u8,
    updates: u32,
    glitches: u32,
    invalid: u32,
    nis_sum: f32,
    /// Σ of the used headings' reported variances, rad².
    variance_sum: f32,
    last: Option<Measurement>,
}

/// A variance standing for "unknown" (rad²).
const UNKNOWN_VARIANCE: f32 = 1e6;

impl GeometryEstimator {
    /// An estimator at the prior, not yet anchored.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] if the configuration is invalid.
    pub fn new(config: EstimatorConfig) -> Result<Self> {
        config.validate()?;
        let [gg, gh, hh] = config.prior_covariance();
        let gains = config.prior.mean.gains(config.nominal_gauge_mm);
        let hypothesis = |per_mm: f32| Hypothesis {
            per_mm,
            theta: 0.0,
            gains,
            p: [UNKNOWN_VARIANCE, 0.0, 0.0, gg, gh, hh],
            log_lik: 0.0,
            noise_sum: 0.0,
            noise_weight: 0.0,
        };
        Ok(Self {
            config,
            hypotheses: config.walk_grid_per_mm.map(hypothesis),
            anchored: false,
            pending: Regressors::default(),
            pending_walk: 0.0,
            pending_mm: 0.0,
            consecutive_rejects: 0,
            updates: 0,
            glitches: 0,
            invalid: 0,
            nis_sum: 0.0,
            variance_sum: 0.0,
            last: None,
        })
    }

    /// The configuration.
    #[must_use]
    pub const fn config(&self) -> &EstimatorConfig {
        &self.config
    }

    /// `true` once a heading reference exists.
    #[must_use]
    pub const fn is_anchored(&self) -> bool {
        self.anchored
    }

    /// Accumulates the encoder distances `d` (mm, at the nominal diameter)
    /// the tracks travelled in `dt` since the previous call.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] (`distance`) for a distance that is not finite
    /// or beyond [`MAX_ADVANCE_MM`]; [`Error::InvalidTimeStep`] for `dt`
    /// beyond [`MAX_ADVANCE`]. The estimator is then unchanged.
    pub fn advance(&mut self, d: Tracks<f32>, dt: Duration) -> Result<()> {
        check_advance(d, dt)?;
        let r = Regressors::of(d, self.config.nominal_gauge_mm);
        let w = self.config.walk;
        let driven = 0.5 * libm::fabsf(d.sum());
        self.pending.a += r.a;
        self.pending.c += r.c;
        self.pending_mm += driven;
        self.pending_walk +=
            w.per_rad * libm::fabsf(r.a) + w.per_mm * driven + w.per_s * dt.as_secs_f32();
        Ok(())
    }

    /// Drops the heading reference, keeping everything learnt about the
    /// geometry and the walk: call it when the heading changed for reasons
    /// the model does not describe (a new run, the robot lifted, a new
    /// wall). The next heading anchors.
    pub fn reanchor(&mut self) {
        self.anchored = false;
        for h in &mut self.hypotheses {
            h.forget_heading();
        }
        self.clear_pending();
        self.consecutive_rejects = 0;
    }

    /// Anchors the heading reference at `heading_rad` (rad) *exactly* (no
    /// variance), dropping the distances accumulated so far: for a heading
    /// known by definition rather than measured — the start of a heading
    /// closure, where the loop has not turned yet
    /// ([`crate::out_and_back`]). The geometry and the walk's level are kept.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] (`heading`) when `heading_rad` is not finite;
    /// the estimator is then unchanged.
    pub fn anchor_exact(&mut self, heading_rad: f32) -> Result<()> {
        crate::num::finite_input(heading_rad, "heading")?;
        for h in &mut self.hypotheses {
            let [_, _, _, gg, gh, hh] = h.p;
            h.theta = heading_rad;
            h.p = [0.0, 0.0, 0.0, gg, gh, hh];
        }
        self.anchored = true;
        self.clear_pending();
        self.consecutive_rejects = 0;
        Ok(())
    }

    /// Back to the prior.
    pub fn reset(&mut self) {
        if let Ok(fresh) = Self::new(self.config) {
            *self = fresh;
        }
    }

    /// Uses a heading (rad, from any source; wrapped or not) measured at the
    /// end of the distances accumulated so far.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] (`heading`) when the update would leave the
    /// state non-finite (a heading standard deviation so small that the
    /// arithmetic overflows); the estimator is then unchanged. Unusable
    /// headings are not errors: they are [`Measurement::Rejected`].
    pub fn measure(&mut self, heading: Heading) -> Result<Measurement> {
        let std = heading.std_rad;
        let valid = heading.rad.is_finite()
            && std.is_finite()
            && std > 0.0
            && std <= self.config.max_heading_std_rad;
        if !valid {
            self.invalid = self.invalid.saturating_add(1);
            return Ok(Measurement::Rejected(Rejection::Invalid));
        }
        let r = std * std;
        if !self.anchored {
            for h in &mut self.hypotheses {
                let [_, _, _, gg, gh, hh] = h.p;
                h.theta = heading.rad;
                h.p = [h.noise_scale() * r, 0.0, 0.0, gg, gh, hh];
            }
            self.anchored = true;
            self.clear_pending();
            self.consecutive_rejects = 0;
            return Ok(Measurement::Anchored);
        }
        // The glitch gate judges the most likely hypothesis's prediction.
        let best = self.best();
        let walk = |h: &Hypothesis| self.pending_walk + h.per_mm * self.pending_mm;
        let (theta, p) = best.predicted(self.pending, walk(&best));
        let s = p[0] + best.noise_scale() * r;
        let innovation = wrap_angle(heading.rad - theta);
        let nis = innovation * innovation / s;
        // A NaN NIS (an infinite innovation variance) is a glitch too.
        let within = nis <= self.config.gate_sigma * self.config.gate_sigma;
        if !within {
            self.glitches = self.glitches.saturating_add(1);
            self.consecutive_rejects = self.consecutive_rejects.saturating_add(1);
            if self.consecutive_rejects >= self.config.max_consecutive_rejects {
                self.reanchor();
                return Ok(Measurement::Rejected(Rejection::Reanchored));
            }
            return Ok(Measurement::Rejected(Rejection::Glitch));
        }
        let before = self.clone();
        let mut top = f32::NEG_INFINITY;
        let (pending, walks) = (self.pending, self.hypotheses.map(|h| walk(&h)));
        let learn = self.config.learn_heading_noise;
        for (h, w) in self.hypotheses.iter_mut().zip(walks) {
            let (theta, p) = h.predicted(pending, w);
            let s = p[0] + h.noise_scale() * r;
            let nu = wrap_angle(heading.rad - theta);
            h.log_lik -= 0.5 * (libm::logf(s) + nu * nu / s);
            h.update(theta, p, nu, s);
            if learn {
                h.learn_noise(nu, p[0], r, s);
            }
            top = top.max(h.log_lik);
        }
        for h in &mut self.hypotheses {
            h.log_lik -= top;
        }
        self.nis_sum += nis;
        self.variance_sum += r;
        self.updates = self.updates.saturating_add(1);
        self.consecutive_rejects = 0;
        self.clear_pending();
        if !self.hypotheses.iter().all(Hypothesis::is_finite) || !self.nis_sum.is_finite() {
            *self = before;
            return Err(Error::InvalidInput("heading"));
        }
        Ok(Measurement::Updated {
            innovation_rad: innovation,
            nis,
        })
    }

    /// The current estimate: the hypotheses' mixture, each weighted by its
    /// likelihood.
    #[must_use]
    pub fn estimate(&self) -> GeometryEstimate {
        let b_n = self.config.nominal_gauge_mm;
        let (mut total, mut g, mut h, mut walk) = (0.0_f32, 0.0_f32, 0.0_f32, 0.0_f32);
        let mut kappa = 0.0_f32;
        for x in &self.hypotheses {
            let w = libm::expf(x.log_lik);
            total += w;
            g += w * x.gains.g;
            h += w * x.gains.h;
            walk += w * x.per_mm;
            kappa += w * x.noise_scale();
        }
        // The best hypothesis has weight 1, so total >= 1.
        let (g, h, walk, kappa) = (g / total, h / total, walk / total, kappa / total);
        let (mut gg, mut gh, mut hh) = (0.0_f32, 0.0_f32, 0.0_f32);
        for x in &self.hypotheses {
            let w = libm::expf(x.log_lik) / total;
            let [_, _, _, pgg, pgh, phh] = x.p;
            let (dg, dh) = (x.gains.g - g, x.gains.h - h);
            gg += w * (pgg + dg * dg);
            gh += w * (pgh + dg * dh);
            hh += w * (phh + dh * dh);
        }
        // C_R = (g + h)/(g − h), b = b_n/g: first-order propagation.
        let den = (g - h) * (g - h);
        let (dc_dg, dc_dh) = (-2.0 * h / den, 2.0 * g / den);
        let db_dg = -b_n / (g * g);
        let var_c = dc_dg * dc_dg * gg + 2.0 * dc_dg * dc_dh * gh + dc_dh * dc_dh * hh;
        let var_b = db_dg * db_dg * gg;
        let cov_cb = db_dg * (dc_dg * gg + dc_dh * gh);
        let (c_r_std_bound, gauge_std_bound_mm) =
            (libm::sqrtf(var_c.max(0.0)), libm::sqrtf(var_b.max(0.0)));
        let (nis_mean, heading_std_rad) = if self.updates == 0 {
            (f32::NAN, f32::NAN)
        } else {
            #[allow(clippy::cast_precision_loss)]
            let n = self.updates as f32;
            (self.nis_sum / n, libm::sqrtf(kappa * self.variance_sum / n))
        };
        let scale = if nis_mean > 1.0 {
            libm::sqrtf(nis_mean)
        } else {
            1.0
        };
        let den_corr = c_r_std_bound * gauge_std_bound_mm;
        let correlation = if den_corr > 0.0 {
            crate::num::clamp(cov_cb / den_corr, -1.0, 1.0)
        } else {
            0.0
        };
        let gains = Gains { g, h };
        let geometry = Geometry::from_gains(gains, b_n).unwrap_or(self.config.prior.mean);
        GeometryEstimate {
            geometry,
            gains,
            gains_covariance: [gg, gh, hh],
            c_r_std_bound,
            gauge_std_bound_mm,
            nis_mean,
            c_r_std: c_r_std_bound * scale,
            gauge_std_mm: gauge_std_bound_mm * scale,
            correlation,
            walk_per_mm: self.config.walk.per_mm + walk,
            heading_noise_scale: kappa,
            heading_std_rad,
            updates: self.updates,
            glitches: self.glitches,
            invalid: self.invalid,
        }
    }

    /// The heading reference, once anchored, predicted to the end of the
    /// distances accumulated so far by the most likely hypothesis (rad).
    #[must_use]
    pub fn heading_rad(&self) -> Option<f32> {
        let b = self.best();
        self.anchored
            .then(|| b.theta + b.gains.heading_increment_rad(self.pending))
    }

    /// The most likely hypothesis.
    fn best(&self) -> Hypothesis {
        let mut best = self.hypotheses[0];
        for h in &self.hypotheses {
            if h.log_lik > best.log_lik {
                best = *h;
            }
        }
        best
    }

    fn clear_pending(&mut self) {
        self.pending = Regressors::default();
        self.pending_walk = 0.0;
        self.pending_mm = 0.0;
    }

    /// [`GeometryEstimator::measure`], remembering what it did for
    /// [`Identifier::estimate`]'s status.
    fn measure_noted(&mut self, heading: Heading) -> Result<Measurement> {
        let m = self.measure(heading)?;
        self.last = Some(m);
        Ok(m)
    }
}

/// A 3×3 covariance `[θθ, θg, θh, gg, gh, hh]` with its diagonal kept
/// positive and each correlation inside `(−1, 1)`, against rounding.
fn positive(p: [f32; 6]) -> [f32; 6] {
    let [tt, tg, th, gg, gh, hh] = p;
    let (tt, gg, hh) = (
        tt.max(f32::MIN_POSITIVE),
        gg.max(0.0),
        hh.max(f32::MIN_POSITIVE),
    );
    let lim = |a: f32, b: f32| 0.999_999 * libm::sqrtf(a * b);
    let c = crate::num::clamp;
    [
        tt,
        c(tg, -lim(tt, gg), lim(tt, gg)),
        c(th, -lim(tt, hh), lim(tt, hh)),
        gg,
        c(gh, -lim(gg, hh), lim(gg, hh)),
        hh,
    ]
}

/// The joint estimator behind the supervisor's [`Identifier`] interface: it
/// learns from [`Identifier::observe_motion`] and
/// [`Identifier::observe_heading`] (every control period, every heading);
/// [`Identifier::update`] only reports. Its [`Estimate`] speaks of the drift
/// gain `h` (the analogue of `B_p`: on a straight line with `C_R = 1` in
/// force, `θ̇ = h·(v_L + v_R)/b_n` as `θ̇ = B_p·u`); the geometry is in
/// [`Identifier::geometry`].
impl Identifier for GeometryEstimator {
    fn update(&mut self, _input: &IdentifierInput) -> Result<Estimate> {
        Ok(Identifier::estimate(self))
    }

    fn estimate(&self) -> Estimate {
        let e = GeometryEstimator::estimate(self);
        let [_, _, var_h] = e.gains_covariance;
        let status = match self.last {
            Some(Measurement::Updated { .. }) => Status::Adapted,
            Some(Measurement::Anchored) => Status::Anchored,
            Some(Measurement::Rejected(Rejection::Reanchored)) => Status::Frozen(Freeze::Gap),
            Some(Measurement::Rejected(_)) => Status::Frozen(Freeze::InvalidMeasurement),
            None => Status::Frozen(Freeze::NoMeasurement),
        };
        Estimate {
            b_p: e.gains.h,
            b_p_instant: e.gains.h,
            b_p_std: Some(libm::sqrtf(var_h.max(0.0))),
            updates: e.updates,
            status,
            at_bound: false,
        }
    }

    fn reanchor(&mut self) {
        GeometryEstimator::reanchor(self);
    }

    fn reset(&mut self) {
        GeometryEstimator::reset(self);
    }

    fn observe_motion(&mut self, distance: Tracks<f32>, dt: Duration) -> Result<()> {
        self.advance(distance, dt)
    }

    fn observe_heading(&mut self, heading: Heading) -> Result<()> {
        self.measure_noted(heading).map(|_| ())
    }

    fn geometry(&self) -> Option<GeometryEstimate> {
        Some(GeometryEstimator::estimate(self))
    }

    fn uses_motion(&self) -> bool {
        true
    }

    /// Along the wall only structure beyond the noise model shows: the
    /// innovations' mean normalised square against
    /// [`crate::wall_check::residual_limit`] (a curvature is the `C_R`
    /// signal itself and is not bounded).
    fn wall_check(&self) -> Option<crate::wall_check::WallCheck> {
        let e = GeometryEstimator::estimate(self);
        Some(crate::wall_check::along(
            e.nis_mean,
            e.updates,
            WALL_BIAS_FRACTION * e.c_r_std,
        ))
    }
}

/// The accuracy asked of an identification against the wall, as a fraction
/// of its own `std(C_R)` (dimensionless): a wall that can bias `C_R` by
/// more is flagged ([`crate::wall_check`]).
pub const WALL_BIAS_FRACTION: f32 = 0.3;

#[cfg(test)]
mod tests {
    use super::*;

    const B: f32 = 600.0;

    #[test]
    fn gains_and_geometry_round_trip() {
        let geo = Geometry {
            c_r: 1.003,
            gauge_mm: 780.0,
        };
        let back = Geometry::from_gains(geo.gains(B), B).unwrap();
        assert!((back.c_r - geo.c_r).abs() < 1e-6);
        assert!((back.gauge_mm - geo.gauge_mm).abs() < 1e-3);
        assert_eq!(
            Geometry::from_gains(Gains { g: 1.0, h: 1.0 }, B),
            Err(Error::InvalidInput("gains"))
        );
    }

    /// The model is the dead reckoning of the true geometry: the true track
    /// distances over the effective gauge.
    #[test]
    fn heading_increment_is_the_true_rotation() {
        let geo = Geometry {
            c_r: 1.01,
            gauge_mm: 700.0,
        };
        for d in [
            Tracks::new(100.0, 100.0),
            Tracks::new(-50.0, 50.0),
            Tracks::new(30.0, 80.0),
        ] {
            let t = geo.true_distances(d);
            let expected = (t.right - t.left) / geo.gauge_mm;
            let got = geo.heading_increment_rad(d, B);
            assert!((got - expected).abs() < 1e-6, "{d:?}: {got} vs {expected}");
        }
    }

    /// Straight driving keeps the nominal mean distance: the calibration
    /// redistributes it between the tracks (nominal mean diameter).
    #[test]
    fn straight_distances_keep_their_mean() {
        let geo = Geometry {
            c_r: 1.01,
            gauge_mm: 700.0,
        };
        let t = geo.true_distances(Tracks::both(100.0));
        assert!((t.sum() - 200.0).abs() < 1e-4, "{t:?}");
        assert!((t.right / t.left - 1.01).abs() < 1e-6);
    }

    #[test]
    fn a_glitch_is_rejected_and_counted_and_five_reanchor() {
        let mut est = GeometryEstimator::new(EstimatorConfig::new(B)).unwrap();
        let h = |rad| Heading { rad, std_rad: 1e-3 };
        assert_eq!(est.measure(h(0.1)).unwrap(), Measurement::Anchored);
        est.advance(Tracks::both(100.0), Duration::from_millis(100))
            .unwrap();
        assert!(matches!(
            est.measure(h(0.1)).unwrap(),
            Measurement::Updated { .. }
        ));
        let before = est.estimate();
        for n in 1..=4 {
            assert_eq!(
                est.measure(h(1.5)).unwrap(),
                Measurement::Rejected(Rejection::Glitch)
            );
            assert_eq!(est.estimate().glitches, n);
        }
        assert_eq!(est.estimate().gains, before.gains);
        assert_eq!(
            est.measure(h(1.5)).unwrap(),
            Measurement::Rejected(Rejection::Reanchored)
        );
        assert!(!est.is_anchored());
        assert_eq!(est.measure(h(1.5)).unwrap(), Measurement::Anchored);
    }

    #[test]
    fn invalid_headings_and_inputs_change_nothing() {
        let mut est = GeometryEstimator::new(EstimatorConfig::new(B)).unwrap();
        let fresh = est.clone();
        for bad in [
            Heading {
                rad: f32::NAN,
                std_rad: 1e-3,
            },
            Heading {
                rad: 0.0,
                std_rad: 0.0,
            },
            Heading {
                rad: 0.0,
                std_rad: 1.0,
            },
        ] {
            assert_eq!(
                est.measure(bad).unwrap(),
                Measurement::Rejected(Rejection::Invalid)
            );
        }
        assert_eq!(est.estimate().invalid, 3);
        let mut e2 = fresh.clone();
        assert_eq!(
            e2.advance(Tracks::new(f32::NAN, 0.0), Duration::ZERO),
            Err(Error::InvalidInput("distance"))
        );
        assert_eq!(
            e2.advance(Tracks::new(2e6, 0.0), Duration::ZERO),
            Err(Error::InvalidInput("distance"))
        );
        assert!(matches!(
            e2.advance(Tracks::both(0.0), Duration::from_secs(4000)),
            Err(Error::InvalidTimeStep { .. })
        ));
        assert_eq!(e2, fresh);
    }

    #[test]
    fn wrapped_headings_are_unwrapped_about_the_prediction() {
        let mut est = GeometryEstimator::new(EstimatorConfig::new(B)).unwrap();
        let h = |rad| Heading { rad, std_rad: 1e-3 };
        est.measure(h(3.1)).unwrap();
        // Turn left by 0.1 rad on the spot: the compass says -3.083.
        let d = 0.1 * B / 2.0;
        est.advance(Tracks::new(-d, d), Duration::from_secs(1))
            .unwrap();
        match est.measure(h(3.2 - core::f32::consts::TAU)).unwrap() {
            Measurement::Updated { innovation_rad, .. } => {
                assert!(innovation_rad.abs() < 1e-4, "{innovation_rad}");
            }
            other => panic!("{other:?}"),
        }
    }

    /// A weave along a wall (20 ± 8 mm/s, 60 s, a heading every 80 ms)
    /// of a robot whose heading random-walks by 1e-9 rad²/mm, seen by a
    /// heading source of 0.1° whose reported std is 3× too large or too
    /// small: the learnt scale is the truth's `1/9` or `9` within 30 %,
    /// and over 8 seeds `C_R` is within its reported std's expectations
    /// (rms z in [0.6, 1.6]). Taking the too-small std at its word (the
    /// scale not learnt), the filter explains the excess by the walk and
    /// its std is pessimistic: rms z below 0.6.
    #[test]
    fn a_wrong_heading_noise_belief_is_learnt_from_the_innovations() {
        let truth = Geometry {
            c_r: 1.004,
            gauge_mm: 720.0,
        };
        let sigma = 0.1_f32.to_radians();
        let run = |seed: u64, belief: f32, learn: bool| {
            let mut config = EstimatorConfig::new(B);
            config.learn_heading_noise = learn;
            let mut est = GeometryEstimator::new(config).unwrap();
            let mut rng = crate::rand::Rng::new(seed);
            let dt = Duration::from_millis(80);
            let mut theta = 0.0_f32;
            let heading = |theta: f32, rng: &mut crate::rand::Rng| Heading {
                rad: theta + sigma * rng.normal(),
                std_rad: belief * sigma,
            };
            est.measure(heading(theta, &mut rng)).unwrap();
            for k in 0..750 {
                #[allow(clippy::cast_precision_loss)]
                let t = k as f32 * 0.08;
                let w = 8.0 * libm::sinf(core::f32::consts::TAU * t / 16.0);
                let d = Tracks::new((20.0 - w) * 0.08, (20.0 + w) * 0.08);
                let driven = 0.5 * d.sum();
                theta +=
                    truth.heading_increment_rad(d, B) + libm::sqrtf(1e-9 * driven) * rng.normal();
                est.advance(d, dt).unwrap();
                est.measure(heading(theta, &mut rng)).unwrap();
            }
            est.estimate()
        };
        let rms_z = |belief: f32, learn: bool| {
            let mut sum = 0.0_f32;
            for seed in 1..=8 {
                let e = run(seed, belief, learn);
                if learn {
                    let expected = 1.0 / (belief * belief);
                    assert!(
                        (e.heading_noise_scale / expected - 1.0).abs() < 0.3,
                        "belief {belief}x, seed {seed}: scale {} vs {expected}",
                        e.heading_noise_scale
                    );
                    assert!((e.heading_std_rad / sigma - 1.0).abs() < 0.15, "{e:?}");
                }
                let z = (e.geometry.c_r - truth.c_r) / e.c_r_std;
                sum += z * z;
            }
            libm::sqrtf(sum / 8.0)
        };
        for belief in [3.0, 1.0 / 3.0] {
            let z = rms_z(belief, true);
            assert!((0.6..=1.6).contains(&z), "belief {belief}x: rms z {z}");
        }
        let z = rms_z(1.0 / 3.0, false);
        assert!(z < 0.6, "the belief taken at its word: rms z {z}");
    }

    #[test]
    fn the_gauge_held_known_is_the_straight_line_identification() {
        let mut config = EstimatorConfig::new(B);
        config.prior.gauge_rel_std = 0.0;
        let truth = Geometry {
            c_r: 1.003,
            gauge_mm: B,
        };
        let mut est = GeometryEstimator::new(config).unwrap();
        let mut theta = 0.0;
        est.measure(Heading {
            rad: theta,
            std_rad: 1e-3,
        })
        .unwrap();
        for _ in 0..100 {
            let d = Tracks::both(50.0);
            theta += truth.heading_increment_rad(d, B);
            est.advance(d, Duration::from_millis(500)).unwrap();
            est.measure(Heading {
                rad: theta,
                std_rad: 1e-3,
            })
            .unwrap();
        }
        let e = est.estimate();
        assert_eq!(e.gains.g.to_bits(), 1.0_f32.to_bits(), "the gauge is held");
        assert!((e.geometry.c_r - 1.003).abs() < 1e-5, "{}", e.geometry.c_r);
        assert!(e.gauge_std_bound_mm.abs() < 1e-6);
    }
}
