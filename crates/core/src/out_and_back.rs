//! The out-and-back identification: heading *closures* along one wall that
//! cancel the wall's shape.
//!
//! # The protocol
//!
//! Drive out along the wall ([`Leg::Out`]), turn on the spot by about π
//! ([`Leg::Turn`]), and drive back along the *same* wall with the sonar
//! pair facing the other side of the body ([`Leg::Back`]: the wall is now on
//! the robot's other side). The sonars measure the heading relative to the
//! local wall tangent `α(x)` (see [`crate::wall_check`]), at the same wall
//! points on both legs:
//!
//! ```text
//! out:   r_o(x) = ψ(s_o(x)) − α(x)
//! back:  r_b(x) = ψ(s_b(x)) − π − α(x)
//! z(x) = r_b(x) + π − r_o(x) = ψ(s_b(x)) − ψ(s_o(x))
//!      = g·ΔA(x) + h·ΔC(x) + walk + noise
//! ```
//!
//! with `s` the distance driven and `ΔA`, `ΔC` the encoders' regressors
//! ([`crate::track_geometry::Regressors`]) summed over the loop from `x` out
//! to the turn and back to `x`. `α` cancels exactly: `z` is a **heading
//! closure**, the robot's heading change over the loop, which the joint
//! estimator's model predicts from the encoders — the same measurement the
//! offline calibration's closures are. The turn between the legs puts about
//! π of rotation into every closure, so the gauge is very observable
//! without a weave. The sum `r_o + r_b` is `−2α(x)` plus terms linear in
//! `x`: the wall's profile, from which [`OutAndBack::wall_check`] bounds
//! what the cancellation leaves.
//!
//! **Reversing without turning** (driving back backwards) retraces `ψ(s)`
//! with the wall on the same side: `r_b − r_o` then holds the heading change
//! the reversal undid, not the loop's, and nothing cancels. The protocol
//! needs the turn.
//!
//! # Geometry requirements
//!
//! * One wall, seen from both sides of the body at the same points: the
//!   sonar pair faces the wall on the outbound leg and the opposite side of
//!   the body on the return (a second pair, or the same pair turned).
//! * The return retraces the outbound line within the beam footprint:
//!   closures are matched by the sonar pair's position along the wall,
//!   measured by the encoders from the start (`±` the mean distance per
//!   leg, the pair `pair_offset_mm` ahead of the body centre).
//! * The turn keeps the sonars blind only while turning; the outbound leg
//!   fits in [`BINS`] bins of `bin_mm` (2.56 m at the default 20 mm).
//!
//! # Matching and noise
//!
//! The outbound headings are averaged in bins of `bin_mm` along the wall
//! (weights `1/σ²`; each bin keeps the weighted means of the heading, the
//! position and the cumulative regressors and time); the return's
//! headings likewise. When the return leaves a bin that has both legs, the
//! bin's closure is one measurement of the estimator: `z` with variance
//! `1/Σw_o + 1/Σw_b`. Each bin is used once, and successive closures nest
//! (each loop contains the previous one), so the estimator carries the
//! closure as its heading state: the first is predicted from an exact zero
//! ([`GeometryEstimator::anchor_exact`]) over the whole loop, each next one
//! from the previous over the two new segments, with the heading's random
//! walk over both. The estimator then weighs the closures by the
//! Cramér–Rao bound of that data, as it weighs headings along the wall.
//!
//! No heading of either leg enters the estimator on its own: an absolute
//! heading carries `α(x)`.
//!
//! # Memory
//!
//! [`BINS`] bins of two legs' weighted sums (16 `f32` each): about 8 KiB,
//! allocation-free.

use crate::error::{Error, Result};
use crate::identifier::{Estimate, Heading, Identifier, IdentifierInput};
use crate::num::{bounded_input, non_negative_param, positive_param};
use crate::time::Duration;
use crate::track_geometry::{
    EstimatorConfig, GeometryEstimate, GeometryEstimator, MAX_ADVANCE, MAX_ADVANCE_MM,
};
use crate::tracks::Tracks;
use crate::wall_check::{WallCheck, residual_limit};

/// Bins along the wall the outbound leg is stored in.
pub const BINS: usize = 128;

/// Which part of the protocol the robot is in (the mission says:
/// [`OutAndBack::set_leg`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Leg {
    /// Along the wall, away from the start; headings are stored.
    Out,
    /// Turning on the spot between the legs; headings are ignored.
    Turn,
    /// Back along the same wall, the sonars facing the body's other side;
    /// headings close loops.
    Back,
}

/// Tuning of the out-and-back identification.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutAndBackConfig {
    /// The joint estimator the closures feed.
    pub estimator: EstimatorConfig,
    /// Width of a bin along the wall, mm, `> 0`.
    pub bin_mm: f32,
    /// Distance of the sonar pair's midpoint ahead of the body centre, mm
    /// (the pair looks at `x + offset` going out and `x − offset` coming
    /// back).
    pub pair_offset_mm: f32,
    /// How far the return leg as a whole may be shifted along the wall from
    /// the outbound one, unmeasured, mm, `>= 0`: the spot turn's
    /// translation, the pair's mounting. (The encoders' distance scale
    /// error does not count: both legs' positions carry it alike.)
    pub offset_uncertainty_mm: f32,
    /// How far the two legs' sample points along the wall may differ
    /// beyond that and their measured means, point by point, mm, `>= 0`:
    /// the beams' wall points move by the wall distance times the heading,
    /// which drifts along the leg.
    pub position_uncertainty_mm: f32,
    /// Window of the local slope of the wall's profile, mm, `> 0`.
    pub slope_window_mm: f32,
    /// The accuracy asked for, relative to the estimate's own `std(C_R)`
    /// (dimensionless, `> 0`): the wall is flagged when its bias bound
    /// exceeds this fraction of the std (unless `max_bias_c_r` is set).
    pub bias_fraction: f32,
    /// The accuracy asked for as an absolute `C_R` tolerance
    /// (dimensionless, `> 0`), instead of `bias_fraction`.
    pub max_bias_c_r: Option<f32>,
}

impl OutAndBackConfig {
    /// Defaults for a robot of nominal gauge `nominal_gauge_mm` (mm): the
    /// joint estimator's defaults, 20 mm bins (2.56 m of wall), the pair
    /// centred on the body, the legs 20 mm apart as a whole and 5 mm point
    /// by point, a 200 mm slope window, and a wall bias at most 0.3 of the
    /// estimate's own std.
    #[must_use]
    pub const fn new(nominal_gauge_mm: f32) -> Self {
        Self {
            estimator: EstimatorConfig::new(nominal_gauge_mm),
            bin_mm: 20.0,
            pair_offset_mm: 0.0,
            offset_uncertainty_mm: 20.0,
            position_uncertainty_mm: 5.0,
            slope_window_mm: 200.0,
            bias_fraction: crate::track_geometry::WALL_BIAS_FRACTION,
            max_bias_c_r: None,
        }
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the first bad field.
    pub fn validate(&self) -> Result<()> {
        self.estimator.validate()?;
        positive_param(self.bin_mm, "bin_mm")?;
        bounded_input(self.pair_offset_mm, MAX_ADVANCE_MM, "pair_offset_mm")
            .map_err(|_| Error::InvalidParameter("pair_offset_mm"))?;
        non_negative_param(self.offset_uncertainty_mm, "offset_uncertainty_mm")?;
        non_negative_param(self.position_uncertainty_mm, "position_uncertainty_mm")?;
        positive_param(self.slope_window_mm, "slope_window_mm")?;
        positive_param(self.bias_fraction, "bias_fraction")?;
        if let Some(t) = self.max_bias_c_r {
            positive_param(t, "max_bias_c_r")?;
        }
        Ok(())
    }
}

/// The encoders' regressors summed since the start, and the time, at a
/// point of the run.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Cumulative {
    /// `Σ(d_R − d_L)/b_n`, rad.
    a: f32,
    /// `Σ(d_R + d_L)/b_n`, dimensionless.
    c: f32,
    /// Time, s.
    secs: f32,
}

impl Cumulative {
    fn minus(self, o: Self) -> Self {
        Self {
            a: self.a - o.a,
            c: self.c - o.c,
            secs: self.secs - o.secs,
        }
    }
}

/// One leg's weighted sums in a bin (weights `1/σ²`, rad⁻²).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Sums {
    w: f32,
    heading: f32,
    along: f32,
    a: f32,
    c: f32,
    secs: f32,
}

/// A bin's weighted means.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Sample {
    /// Heading relative to the wall, rad.
    heading: f32,
    /// Its variance, rad².
    var: f32,
    /// Position along the wall, mm.
    along: f32,
    at: Cumulative,
}

impl Sums {
    fn add(&mut self, h: Heading, along: f32, at: Cumulative) {
        let w = 1.0 / (h.std_rad * h.std_rad);
        self.w += w;
        self.heading += w * h.rad;
        self.along += w * along;
        self.a += w * at.a;
        self.c += w * at.c;
        self.secs += w * at.secs;
    }

    fn mean(&self) -> Option<Sample> {
        let w = self.w;
        (w > 0.0 && w.is_finite()).then(|| Sample {
            heading: self.heading / w,
            var: 1.0 / w,
            along: self.along / w,
            at: Cumulative {
                a: self.a / w,
                c: self.c / w,
                secs: self.secs / w,
            },
        })
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Bin {
    out: Sums,
    back: Sums,
    closed: bool,
}

/// One closure as the wall check sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Closure {
    /// Mean position along the wall, mm.
    along: f32,
    /// `r_o + r_b` (the profile, `−2α` plus a line), rad.
    sum: f32,
    /// Its variance, rad².
    var: f32,
    /// `ΔC` of the loop.
    c: f32,
    /// Outbound minus return mean position, mm.
    mismatch: f32,
}

/// The out-and-back identifier: the closure store and the joint estimator
/// it feeds (module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct OutAndBack {
    config: OutAndBackConfig,
    estimator: GeometryEstimator,
    leg: Leg,
    /// The body centre's position along the wall from the start, mm.
    along_mm: f32,
    at: Cumulative,
    bins: [Bin; BINS],
    /// The return's bin being filled.
    back_bin: Option<usize>,
    /// The last closed bin and its loop's regressors.
    last_closure: Option<(usize, Cumulative)>,
    closures: u32,
    ignored: u32,
}

impl OutAndBack {
    /// An identifier at the estimator's prior, on the outbound leg at the
    /// start of the wall.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] if the configuration is invalid.
    pub fn new(config: OutAndBackConfig) -> Result<Self> {
        config.validate()?;
        Ok(Self {
            config,
            estimator: GeometryEstimator::new(config.estimator)?,
            leg: Leg::Out,
            along_mm: 0.0,
            at: Cumulative::default(),
            bins: [Bin::default(); BINS],
            back_bin: None,
            last_closure: None,
            closures: 0,
            ignored: 0,
        })
    }

    /// The configuration.
    #[must_use]
    pub const fn config(&self) -> &OutAndBackConfig {
        &self.config
    }

    /// The joint estimator the closures feed.
    #[must_use]
    pub const fn estimator(&self) -> &GeometryEstimator {
        &self.estimator
    }

    /// The leg the robot is on.
    #[must_use]
    pub const fn leg(&self) -> Leg {
        self.leg
    }

    /// The body centre's position along the wall from the start, by the
    /// encoders, mm.
    #[must_use]
    pub const fn along_mm(&self) -> f32 {
        self.along_mm
    }

    /// Closures that reached the estimator.
    #[must_use]
    pub const fn closures(&self) -> u32 {
        self.closures
    }

    /// Headings that fell outside the bins or came during the turn.
    #[must_use]
    pub const fn ignored(&self) -> u32 {
        self.ignored
    }

    /// The mission's next leg. Leaving the return closes its last bin.
    pub fn set_leg(&mut self, leg: Leg) {
        if self.leg == Leg::Back && leg != Leg::Back {
            self.close_back_bin();
        }
        self.leg = leg;
    }

    /// The bin of a sonar pair position along the wall, mm.
    fn bin_of(&self, pair_mm: f32) -> Option<usize> {
        let i = libm::floorf(pair_mm / self.config.bin_mm);
        #[allow(clippy::cast_precision_loss)]
        let inside = i >= 0.0 && i < BINS as f32;
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        inside.then_some(i as usize)
    }

    fn close_back_bin(&mut self) {
        if let Some(i) = self.back_bin.take() {
            self.close(i);
        }
    }

    /// The closure of bin `i`, if both legs saw it and it lies inside the
    /// previous one's loop (the return moves towards the start).
    fn close(&mut self, i: usize) {
        let Some(bin) = self.bins.get_mut(i) else {
            return;
        };
        let (Some(o), Some(b)) = (bin.out.mean(), bin.back.mean()) else {
            return;
        };
        if bin.closed || self.last_closure.is_some_and(|(last, _)| i >= last) {
            return;
        }
        bin.closed = true;
        let whole = b.at.minus(o.at);
        let fresh = !self.estimator.is_anchored();
        let step = match self.last_closure {
            Some((_, previous)) if !fresh => whole.minus(previous),
            _ => {
                if self.estimator.anchor_exact(0.0).is_err() {
                    return;
                }
                whole
            }
        };
        let b_n = self.config.estimator.nominal_gauge_mm;
        let d = Tracks::new(0.5 * (step.c - step.a) * b_n, 0.5 * (step.c + step.a) * b_n);
        let dt = Duration::from_secs_f32(step.secs.max(0.0)).unwrap_or(MAX_ADVANCE);
        if self.estimator.advance(d, dt).is_err() {
            return;
        }
        self.last_closure = Some((i, whole));
        let z = Heading {
            rad: b.heading + core::f32::consts::PI - o.heading,
            std_rad: libm::sqrtf(o.var + b.var),
        };
        if self.estimator.measure(z).is_ok() {
            self.closures = self.closures.saturating_add(1);
        }
    }

    /// The closures the wall check uses, in bin order.
    fn closure_records(&self) -> impl Iterator<Item = Closure> + '_ {
        self.bins.iter().filter(|b| b.closed).filter_map(|b| {
            let (o, r) = (b.out.mean()?, b.back.mean()?);
            Some(Closure {
                along: 0.5 * (o.along + r.along),
                sum: o.heading + r.heading,
                var: o.var + r.var,
                c: r.at.c - o.at.c,
                mismatch: o.along - r.along,
            })
        })
    }

    /// The wall check of this identification ([`crate::wall_check`]).
    ///
    /// # Error model
    ///
    /// A closure cancels `α` exactly when both legs sample the same wall
    /// point. They sample points `δ_k` apart, so closure `k` keeps
    /// `e_k = α'(x_k)·δ_k` (rad), with
    /// `δ_k = δ₀ + η_k + ε_k`: `δ₀` the return leg's unmeasured shift as a
    /// whole (`|δ₀| <= offset_uncertainty_mm`), `η_k` the bins' measured
    /// mismatch of mean positions, `ε_k` the unmeasured point-by-point part
    /// (`|ε_k| <= position_uncertainty_mm`). The profile `r_o + r_b = −2α
    /// +` (a line) gives `α'`: its weighted least-squares slope over
    /// `slope_window_mm` about each closure, halved. `h` moves by the
    /// closures' errors through its least-squares sensitivity
    /// `w_k = (ΔC_k − mean ΔC)/Σ(ΔC − mean ΔC)²` (the turn's `ΔA`, the
    /// same in every closure, takes what is common to all), so
    ///
    /// ```text
    /// |ΔC_R| <= dC_R/dh · ( |Σ w_k·α'_k|·δ₀ + Σ |w_k|·|α'_k|·(|η_k| + ε) )
    /// ```
    ///
    /// with `|α'_k|` the local slope's magnitude less its noise (sonar noise
    /// and the learnt heading walk) in quadrature. A constant curvature
    /// (sag) has `Σ w_k·α'_k = 0`: the shift moves only the gauge. The
    /// wall is flagged when the bound exceeds the accuracy asked for
    /// (`max_bias_c_r`, else `bias_fraction` of the estimate's `std(C_R)`),
    /// or when the closures' innovations are larger than their noise model
    /// ([`residual_limit`]): a wall the legs did not see alike.
    #[must_use]
    pub fn wall_check(&self) -> WallCheck {
        let e = self.estimator.estimate();
        let tolerance = self
            .config
            .max_bias_c_r
            .unwrap_or(self.config.bias_fraction * e.c_r_std);
        // Pass 1: the mean ΔC, and the profile's global slope.
        let (mut n, mut c_mean) = (0_u32, 0.0_f32);
        let mut fit = LineFit::default();
        for k in self.closure_records() {
            n = n.saturating_add(1);
            c_mean += k.c;
            fit.add(k.along, k.sum, 1.0 / k.var);
        }
        #[allow(clippy::cast_precision_loss)]
        let count = n as f32;
        if n > 0 {
            c_mean /= count;
        }
        let curvature = fit.slope().map(|(s, _)| -0.5 * s);
        let span = fit.span();
        // Pass 2: each closure's share of the bound.
        let (mut suu, mut shift, mut pointwise) = (0.0_f32, 0.0_f32, 0.0_f32);
        let half = 0.5 * self.config.slope_window_mm;
        let walk = e.walk_per_mm;
        for k in self.closure_records() {
            let u = k.c - c_mean;
            suu += u * u;
            let mut local = LineFit::default();
            for j in self.closure_records() {
                if libm::fabsf(j.along - k.along) <= half {
                    local.add(j.along, j.sum, 1.0 / j.var);
                }
            }
            let (slope, magnitude) = match local.slope() {
                Some((s, var)) => {
                    // The heading walk on both legs over the window, as a
                    // random walk's least-squares slope: 2q·(6/5)/l.
                    let l = local.span().max(self.config.bin_mm);
                    let var = var + 2.4 * walk / l;
                    (-0.5 * s, 0.5 * libm::sqrtf((s * s - var).max(0.0)))
                }
                None => {
                    let c = curvature.unwrap_or(0.0);
                    (c, libm::fabsf(c))
                }
            };
            shift += u * slope;
            let delta = libm::fabsf(k.mismatch) + self.config.position_uncertainty_mm;
            pointwise += libm::fabsf(u) * magnitude * delta;
        }
        let bound = libm::fabsf(shift) * self.config.offset_uncertainty_mm + pointwise;
        let g = e.gains;
        let den = (g.g - g.h) * (g.g - g.h);
        let dc_dh = if den > 0.0 { 2.0 * g.g / den } else { 2.0 };
        let bias = (suu > 0.0).then(|| dc_dh * bound / suu);
        let limit = residual_limit(e.updates);
        let nis = e.nis_mean;
        // A bound that is not a number is no proof of a straight wall.
        let flagged = bias.is_some_and(|b| b > tolerance || b.is_nan()) || nis > limit;
        WallCheck {
            flagged,
            bias_bound_c_r: bias,
            tolerance_c_r: tolerance,
            curvature_per_mm: curvature,
            sag_mm: curvature.map(|k| libm::fabsf(k) * span * span / 8.0),
            residual_nis: nis,
            residual_limit: limit,
            samples: self.closures,
        }
    }

    fn observe(&mut self, heading: Heading) {
        let valid = heading.rad.is_finite()
            && heading.std_rad.is_finite()
            && heading.std_rad > 0.0
            && heading.std_rad <= self.config.estimator.max_heading_std_rad;
        let offset = self.config.pair_offset_mm;
        let bin = match self.leg {
            Leg::Out => self.bin_of(self.along_mm + offset),
            Leg::Back => self.bin_of(self.along_mm - offset),
            Leg::Turn => None,
        };
        let (true, Some(i)) = (valid, bin) else {
            self.ignored = self.ignored.saturating_add(1);
            return;
        };
        let (along, at, leg) = (self.along_mm, self.at, self.leg);
        if leg == Leg::Back && self.back_bin != Some(i) {
            self.close_back_bin();
            self.back_bin = Some(i);
        }
        if let Some(bin) = self.bins.get_mut(i) {
            match leg {
                Leg::Out => bin.out.add(heading, along + offset, at),
                _ => bin.back.add(heading, along - offset, at),
            }
        }
    }
}

/// A weighted least-squares line `y = c₀ + c₁·x`, from running sums.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct LineFit {
    w: f32,
    x: f32,
    y: f32,
    xx: f32,
    xy: f32,
    lo: Option<f32>,
    hi: Option<f32>,
}

impl LineFit {
    fn add(&mut self, x: f32, y: f32, w: f32) {
        if !(w > 0.0 && w.is_finite()) {
            return;
        }
        self.w += w;
        self.x += w * x;
        self.y += w * y;
        self.xx += w * x * x;
        self.xy += w * x * y;
        self.lo = Some(self.lo.map_or(x, |l| l.min(x)));
        self.hi = Some(self.hi.map_or(x, |h| h.max(x)));
    }

    fn span(&self) -> f32 {
        match (self.lo, self.hi) {
            (Some(l), Some(h)) => h - l,
            _ => 0.0,
        }
    }

    /// The slope and its variance, when the points are spread in `x`.
    fn slope(&self) -> Option<(f32, f32)> {
        if self.w <= 0.0 {
            return None;
        }
        let mx = self.x / self.w;
        let sxx = self.xx - self.w * mx * mx;
        let sxy = self.xy - mx * self.y;
        // Centred spread against rounding: at least a millimetre's worth.
        (sxx > 1e-3 * self.w).then(|| (sxy / sxx, 1.0 / sxx))
    }
}

/// The out-and-back identifier behind the supervisor's [`Identifier`]
/// interface: it learns from [`Identifier::observe_motion`] and
/// [`Identifier::observe_heading`]; its estimate is the joint
/// estimator's. Re-anchoring changes nothing: the closures need the
/// encoders' chain, not the headings' (the turn is blind by design).
impl Identifier for OutAndBack {
    fn update(&mut self, _input: &IdentifierInput) -> Result<Estimate> {
        Ok(Identifier::estimate(&self.estimator))
    }

    fn estimate(&self) -> Estimate {
        Identifier::estimate(&self.estimator)
    }

    fn reanchor(&mut self) {}

    fn reset(&mut self) {
        if let Ok(fresh) = Self::new(self.config) {
            *self = fresh;
        }
    }

    fn observe_motion(&mut self, distance: Tracks<f32>, dt: Duration) -> Result<()> {
        crate::track_geometry::check_advance(distance, dt)?;
        let b_n = self.config.estimator.nominal_gauge_mm;
        self.at.a += distance.difference() / b_n;
        self.at.c += distance.sum() / b_n;
        self.at.secs += dt.as_secs_f32();
        match self.leg {
            Leg::Out => self.along_mm += distance.mean(),
            Leg::Back => self.along_mm -= distance.mean(),
            Leg::Turn => {}
        }
        Ok(())
    }

    fn observe_heading(&mut self, heading: Heading) -> Result<()> {
        self.observe(heading);
        Ok(())
    }

    fn geometry(&self) -> Option<GeometryEstimate> {
        Some(self.estimator.estimate())
    }

    fn uses_motion(&self) -> bool {
        true
    }

    fn wall_check(&self) -> Option<WallCheck> {
        Some(OutAndBack::wall_check(self))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rand::Rng;
    use crate::track_geometry::Geometry;

    const B: f32 = 600.0;

    /// A robot of `truth` drives 1.2 m out along a wall of radius `r_mm`
    /// (tangent `α = x/R`), turns on the spot by π and drives back; the
    /// sonars read `ψ − α(x)` (`− π` on the return) with 1e-3 rad of noise.
    fn drive(truth: Geometry, r_mm: f32, seed: u64) -> OutAndBack {
        let mut o = OutAndBack::new(OutAndBackConfig::new(B)).unwrap();
        let mut rng = Rng::new(seed);
        let dt = Duration::from_millis(80);
        let (mut psi, mut x) = (0.0_f32, 0.0_f32);
        let mut sense = |o: &mut OutAndBack, psi: f32, x: f32, back: bool| {
            let turn = if back { core::f32::consts::PI } else { 0.0 };
            let rad = psi - turn - x / r_mm + 1e-3 * rng.normal();
            o.observe_heading(Heading { rad, std_rad: 1e-3 }).unwrap();
        };
        for _ in 0..750 {
            let d = Tracks::both(1.6);
            psi += truth.heading_increment_rad(d, B);
            x += 1.6;
            o.observe_motion(d, dt).unwrap();
            sense(&mut o, psi, x, false);
        }
        o.set_leg(Leg::Turn);
        // π of nominal rotation per (gauge ratio), in 200 steps.
        let step = core::f32::consts::PI * truth.gauge_mm / B * B / 2.0 / 200.0;
        for _ in 0..200 {
            let d = Tracks::new(-step, step);
            psi += truth.heading_increment_rad(d, B);
            o.observe_motion(d, dt).unwrap();
        }
        o.set_leg(Leg::Back);
        for _ in 0..750 {
            let d = Tracks::both(1.6);
            psi += truth.heading_increment_rad(d, B);
            x -= 1.6;
            o.observe_motion(d, dt).unwrap();
            sense(&mut o, psi, x, true);
        }
        o.set_leg(Leg::Turn);
        o
    }

    /// On a wall of 60 m radius (3 mm of sag over the 1.2 m driven, which
    /// would bias a run along it by `−b/R` = −1.1e-2), the closures find
    /// `C_R` and the gauge within three of their standard deviations, the
    /// profile's curvature is `1/R`, and the estimate is the straight
    /// wall's to a tenth of its std (the same noise draws).
    #[test]
    fn closures_cancel_a_curved_wall() {
        let truth = Geometry {
            c_r: 1.003,
            gauge_mm: 660.0,
        };
        for seed in 1..4 {
            let curved = drive(truth, 6.0e4, seed);
            let straight = drive(truth, f32::INFINITY, seed);
            let (e, s) = (
                curved.estimator().estimate(),
                straight.estimator().estimate(),
            );
            assert!(curved.closures() > 50, "{}", curved.closures());
            assert!((e.geometry.c_r - 1.003).abs() < 3.0 * e.c_r_std, "{e:?}");
            assert!(
                (e.geometry.gauge_mm - 660.0).abs() < 3.0 * e.gauge_std_mm,
                "{e:?}"
            );
            assert!((e.geometry.c_r - s.geometry.c_r).abs() < 0.1 * e.c_r_std);
            let w = curved.wall_check();
            let k = w.curvature_per_mm.unwrap();
            assert!((k * 6.0e4 - 1.0).abs() < 0.1, "{w:?}");
            assert!(!straight.wall_check().flagged);
        }
    }

    #[test]
    fn bad_configurations_and_inputs_are_refused() {
        let mut c = OutAndBackConfig::new(B);
        c.bin_mm = 0.0;
        assert_eq!(
            OutAndBack::new(c).unwrap_err(),
            Error::InvalidParameter("bin_mm")
        );
        let mut o = OutAndBack::new(OutAndBackConfig::new(B)).unwrap();
        let fresh = o.clone();
        assert_eq!(
            o.observe_motion(Tracks::new(f32::NAN, 0.0), Duration::ZERO),
            Err(Error::InvalidInput("distance"))
        );
        o.observe_heading(Heading {
            rad: f32::NAN,
            std_rad: 1e-3,
        })
        .unwrap();
        assert_eq!(o.ignored(), 1);
        assert_eq!(o.estimator(), fresh.estimator());
    }
}
