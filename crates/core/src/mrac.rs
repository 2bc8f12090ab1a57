//! The hyperstable MRAC parallel identifier of `B_p` (paper §4, Appendix B;
//! math.md §4; 500 ms).
//!
//! # The continuous law
//!
//! ```text
//! e   = θ_p − θ_s          θ_p measured by the sonars, θ_s the model's heading
//! θ̇_s = B_s·u + k·e        estimation model with the paper's k_e term, k > 0
//! Ḃ_s = k_1·e·u            adaptation, k_1 > 0
//! ```
//!
//! so `ė = −k·e + (B_p − B_s)·u`: the error path `1/(s + k)` is strictly
//! positive real and the adaptation satisfies the Popov inequality
//! `∫ w·e dt ≥ −γ₀²` with `w = (B_s − B_p)·u`, `γ₀² = (B_s(0) − B_p)²/(2k_1)`
//! (Eqs. 25–28). Hence asymptotic hyperstability: `e → 0`, and with `u ≠ 0`
//! persistently, `B_s → B_p`.
//!
//! # Exact discretisation (trap 1 of math.md §4)
//!
//! The paper runs the law at `T = 0.5 s` with `k = 10`, i.e. `k·T = 5`;
//! forward Euler of the model is unstable beyond `k·T = 2`. Here each update
//! solves the continuous law *exactly* over the step, assuming what the data
//! say: `u` is its average over the step and `θ_p` moves linearly between
//! the two measurements (slope `g = Δθ_p/T`). With `z = (e, B_s)`:
//!
//! ```text
//! ż = A·z + b,   A = [[−k, −u], [k_1·u, 0]],   b = (g, 0)
//! ```
//!
//! The eigenvalues of `A` solve `λ² + k·λ + k_1·u² = 0`, so `Re λ < 0` for
//! every `k > 0`, `k_1 > 0`, `u ≠ 0`: the sampled map `z ↦ e^{AT}·z + …` is a
//! contraction for every `T > 0`. The step is computed as `e^{NT} − I` of
//! the augmented matrix `N = [[A, b], [0, 0]]` by Taylor series and scaling
//! and squaring in the "minus identity" form (`F ← 2F + F²`), which keeps
//! tiny adaptation rates (the paper's raw `k_1 = 1` needs 30 minutes) to full
//! relative precision instead of rounding them into `1 ± ε`. By
//! Cayley–Hamilton every power series of the 2×2 `X = A·h` is `α·X + β·I`,
//! so the series and the squarings run on the scalar pairs `(α, β)` (about
//! 15 operations a level instead of a 2×2 product), scaled by a bound on
//! the eigenvalues; the exponential is within 1e-6 of its terms' scale of
//! the `f64` matrix exponential (tested).
//! [`propagate`] exposes the exact solution at any time into a step.
//!
//! # The adaptation gain (trap 2)
//!
//! The slow eigenvalue is about `−k_1·u²/k`: the adaptation time constant
//! depends on the units and the amplitude of `u`. In the paper's units
//! (`u ≈ 0.073 rad/s` in the identification run) its `k_1 = 1`, `k = 10`
//! gives about 31 minutes, so its "converged after 1 s" cannot hold in these
//! units. [`AdaptationGain::Normalised`] instead sets
//!
//! ```text
//! k_1 = γ·k / ū²,    ū² = running mean square of u (time constant `normalisation_time`)
//! ```
//!
//! so that the estimate's error decays at about `γ` (1/s) whatever the units
//! and amplitude of `u`, with informative (large-`u`) steps weighted more.
//! [`AdaptationGain::Raw`] keeps the paper's `k_1` (1/rad²) for comparison.
//!
//! # Noise (trap 3)
//!
//! A fixed-gain gradient law trades speed for noise. The estimate is
//! projected onto [`Bounds`], adaptation freezes by the shared
//! [`Validity`] rules, and the reported estimate is the time average of
//! `B_s` after a burn-in (the paper's "processing the data for `C_R` after
//! 1 second"). The burn-in must cover the adaptation transient (about three
//! time constants `1/γ`), or the average is biased towards `B_s(0)`.
//!
//! With the normalised gain, `B_s` is close to an exponential average of the
//! measured slope `Δθ_p/(T·u)`; its instantaneous spread is about `γ·σ/u`
//! for heading noise `σ` (Fig. 10's "variation about the average"), and its
//! time average over a span `D` telescopes to an estimator of error about
//! `√3·σ/(u·D)` whatever `γ` — some `√(D/4T)` times the Cramér–Rao bound
//! that [`crate::rls`] reaches. The standard deviation the identifier reports
//! for its average is the standard error of *batch means* (batches of
//! `batch` seconds): a data-driven estimate that needs no noise model, and
//! errs on the conservative side because adjacent batch means are
//! negatively correlated.

use crate::error::{Error, Result};
use crate::identifier::{
    Bounds, Estimate, Freeze, Gate, Identifier, IdentifierInput, Status, Validity,
};
use crate::num::{finite_param, positive_param};
use crate::time::Duration;

/// How `k_1` is set.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AdaptationGain {
    /// The paper's constant `k_1`, 1/rad² (the paper's value is 1), `> 0`.
    Raw {
        /// `k_1`, 1/rad².
        k1: f32,
    },
    /// `k_1 = γ·k/ū²`: the estimate's error decays at about `γ`, 1/s, `> 0`.
    Normalised {
        /// `γ`, 1/s.
        gamma_per_s: f32,
    },
}

/// Tuning of the MRAC identifier.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MracConfig {
    /// `k` of the estimation model's `k_e` term, 1/s, `> 0` (paper: 10).
    pub k_per_s: f32,
    /// The adaptation gain.
    pub gain: AdaptationGain,
    /// Projection interval of `B_s`.
    pub bounds: Bounds,
    /// `B_s(0)`, dimensionless, inside `bounds` (0: the gains in force are
    /// assumed right).
    pub initial_b_p: f32,
    /// Validity and freeze rules.
    pub validity: Validity,
    /// Time constant of the running mean square `ū²` of the normalised gain.
    pub normalisation_time: Duration,
    /// Adaptation time after which `B_s` enters the reported average
    /// (about `3/γ` for the normalised gain).
    pub burn_in: Duration,
    /// Batch length for the standard error of the average (`> 0`; several
    /// adaptation time constants).
    pub batch: Duration,
}

impl Default for MracConfig {
    /// `k = 10 /s` (the paper's), normalised gain `γ = 0.2 /s` (a 5 s
    /// adaptation time constant), `B_s(0) = 0`, bounds ±0.05, `ū²` over
    /// 10 s, burn-in 15 s (three time constants), batches of 10 s.
    fn default() -> Self {
        Self {
            k_per_s: 10.0,
            gain: AdaptationGain::Normalised { gamma_per_s: 0.2 },
            bounds: Bounds::DEFAULT,
            initial_b_p: 0.0,
            validity: Validity::default(),
            normalisation_time: Duration::from_secs(10),
            burn_in: Duration::from_secs(15),
            batch: Duration::from_secs(10),
        }
    }
}

impl MracConfig {
    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the first bad field.
    pub fn validate(&self) -> Result<()> {
        positive_param(self.k_per_s, "k_per_s")?;
        match self.gain {
            AdaptationGain::Raw { k1 } => positive_param(k1, "k1")?,
            AdaptationGain::Normalised { gamma_per_s } => {
                positive_param(gamma_per_s, "gamma_per_s")?
            }
        };
        self.bounds.validate()?;
        finite_param(self.initial_b_p, "initial_b_p")?;
        if self.bounds.project(self.initial_b_p).1 {
            return Err(Error::InvalidParameter("initial_b_p"));
        }
        self.validity.validate()?;
        if self.normalisation_time.is_zero() {
            return Err(Error::InvalidParameter("normalisation_time"));
        }
        if self.batch.is_zero() {
            return Err(Error::InvalidParameter("batch"));
        }
        Ok(())
    }
}

/// Everything the identifier remembers, for saving and restoring it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MracState {
    /// `B_s`, dimensionless.
    pub b_s: f32,
    /// `e = θ_p − θ_s` at the last used heading, rad.
    pub e_rad: f32,
    /// The last used heading `θ_p`, rad, or `None` when not anchored.
    pub anchor_rad: Option<f32>,
    /// Time since the last used heading.
    pub pending: Duration,
    /// `∫u dt` since the last used heading, rad.
    pub pending_u_rad: f32,
    /// Running mean square of `u`, rad²/s² (0 before the first exciting step).
    pub u2_mean: f32,
    /// Total time spent adapting.
    pub adapted_for: Duration,
    /// The average of `B_s` after the burn-in.
    pub average: Average,
    /// Number of adapting updates.
    pub updates: u32,
    /// What the last update did.
    pub status: Status,
}

/// The MRAC parallel identifier.
#[derive(Debug, Clone, PartialEq)]
pub struct Mrac {
    config: MracConfig,
    s: MracState,
    /// `normalisation_time` and `batch` in seconds, converted once.
    normalisation_s: f32,
    batch_s: f32,
}

impl Mrac {
    /// An identifier at `B_s = initial_b_p`, not yet anchored.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] if the configuration is invalid.
    pub fn new(config: MracConfig) -> Result<Self> {
        config.validate()?;
        Ok(Self {
            config,
            s: Self::initial_state(&config),
            normalisation_s: config.normalisation_time.as_secs_f32(),
            batch_s: config.batch.as_secs_f32(),
        })
    }

    /// An identifier resumed from a saved state.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] if the configuration is invalid, or
    /// (`state`) if the state is not finite, has `B_s` outside the bounds or
    /// negative sums.
    pub fn restore(config: MracConfig, state: MracState) -> Result<Self> {
        config.validate()?;
        let finite = state.b_s.is_finite()
            && state.e_rad.is_finite()
            && state.anchor_rad.is_none_or(f32::is_finite)
            && state.pending_u_rad.is_finite()
            && state.u2_mean.is_finite()
            && state.average.is_valid();
        if !finite || config.bounds.project(state.b_s).1 || state.u2_mean < 0.0 {
            return Err(Error::InvalidParameter("state"));
        }
        Ok(Self {
            s: state,
            ..Self::new(config)?
        })
    }

    fn initial_state(config: &MracConfig) -> MracState {
        MracState {
            b_s: config.initial_b_p,
            e_rad: 0.0,
            anchor_rad: None,
            pending: Duration::ZERO,
            pending_u_rad: 0.0,
            u2_mean: 0.0,
            adapted_for: Duration::ZERO,
            average: Average::EMPTY,
            updates: 0,
            status: Status::Frozen(Freeze::NoMeasurement),
        }
    }

    /// The configuration.
    #[must_use]
    pub const fn config(&self) -> &MracConfig {
        &self.config
    }

    /// The state, for saving.
    #[must_use]
    pub const fn state(&self) -> MracState {
        self.s
    }

    /// `B_s`, the law's instantaneous parameter (dimensionless).
    #[must_use]
    pub const fn b_s(&self) -> f32 {
        self.s.b_s
    }

    /// The model heading `θ_s = θ_p − e` at the last used heading, rad.
    #[must_use]
    pub fn theta_s_rad(&self) -> Option<f32> {
        self.s.anchor_rad.map(|t| t - self.s.e_rad)
    }

    /// `k_1` (1/rad²) that a step with input `u` (rad/s) would use.
    fn k1_for(&self, u2_mean: f32) -> f32 {
        match self.config.gain {
            AdaptationGain::Raw { k1 } => k1,
            AdaptationGain::Normalised { gamma_per_s } => {
                let floor = self.config.validity.min_excitation_rad_s;
                let u2 = u2_mean.max(floor * floor).max(f32::MIN_POSITIVE);
                gamma_per_s * self.config.k_per_s / u2
            }
        }
    }
}

impl Identifier for Mrac {
    fn update(&mut self, input: &IdentifierInput) -> Result<Estimate> {
        let validity = &self.config.validity;
        let since = self
            .s
            .anchor_rad
            .map(|_| self.s.pending.saturating_add(input.dt));
        let mut s = self.s;
        let mut gate = validity.gate(input, since)?;
        if gate == Gate::Freeze(Freeze::Gap) {
            drop_anchor(&mut s);
            gate = validity.gate(input, None)?;
            if let Gate::Freeze(_) = gate {
                gate = Gate::Freeze(Freeze::Gap);
            }
        }
        let dt_s = input.dt.as_secs_f32();
        s.status = match gate {
            Gate::Freeze(reason) => {
                if s.anchor_rad.is_some() {
                    s.pending = s.pending.saturating_add(input.dt);
                    s.pending_u_rad += input.u_rad_s * dt_s;
                }
                Status::Frozen(reason)
            }
            Gate::Use(h) | Gate::Track(h) => match s.anchor_rad {
                None => {
                    drop_anchor(&mut s);
                    s.anchor_rad = Some(h.rad);
                    Status::Anchored
                }
                Some(anchor) => {
                    let adapt = matches!(gate, Gate::Use(_));
                    let span = s.pending.saturating_add(input.dt);
                    let t = span.as_secs_f32();
                    let u = (s.pending_u_rad + input.u_rad_s * dt_s) / t;
                    let k1 = if adapt {
                        let alpha = -libm::expm1f(-t / self.normalisation_s);
                        s.u2_mean = if s.u2_mean > 0.0 {
                            s.u2_mean + alpha * (u * u - s.u2_mean)
                        } else {
                            u * u
                        };
                        self.k1_for(s.u2_mean)
                    } else {
                        0.0
                    };
                    let g = (h.rad - anchor) / t;
                    let (e, b) = propagate(self.config.k_per_s, k1, u, g, s.e_rad, s.b_s, t);
                    s.e_rad = e;
                    s.b_s = self.config.bounds.project(b).0;
                    s.anchor_rad = Some(h.rad);
                    s.pending = Duration::ZERO;
                    s.pending_u_rad = 0.0;
                    if adapt {
                        s.updates = s.updates.saturating_add(1);
                        s.adapted_for = s.adapted_for.saturating_add(span);
                        if s.adapted_for > self.config.burn_in {
                            s.average.add(s.b_s, t, self.batch_s);
                        }
                        Status::Adapted
                    } else {
                        Status::Frozen(Freeze::NotExciting)
                    }
                }
            },
        };
        // Valid inputs cannot produce a non-finite state, but the state must
        // never be poisoned: such a step is refused and changes nothing.
        if !(crate::num::all_finite([s.b_s, s.e_rad]) && s.average.is_valid()) {
            return Err(Error::InvalidInput("u_rad_s"));
        }
        self.s = s;
        Ok(self.estimate())
    }

    fn estimate(&self) -> Estimate {
        let s = &self.s;
        let b_p = s.average.mean().unwrap_or(s.b_s);
        let b_p_std = s.average.std_error();
        Estimate {
            b_p,
            b_p_instant: s.b_s,
            b_p_std,
            updates: s.updates,
            status: s.status,
            at_bound: self.config.bounds.touches(s.b_s),
        }
    }

    fn reanchor(&mut self) {
        drop_anchor(&mut self.s);
    }

    fn reset(&mut self) {
        self.s = Self::initial_state(&self.config);
    }
}

fn drop_anchor(s: &mut MracState) {
    s.anchor_rad = None;
    s.pending = Duration::ZERO;
    s.pending_u_rad = 0.0;
    s.e_rad = 0.0;
}

/// The time average of `B_s` after the burn-in, and the batch means that
/// give its standard error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Average {
    /// Time averaged so far, s.
    pub time_s: f32,
    /// `∫B_s dt` over that time, s.
    pub sum: f32,
    /// Time in the current batch, s.
    pub batch_time_s: f32,
    /// `∫B_s dt` over the current batch, s.
    pub batch_sum: f32,
    /// Completed batches.
    pub batches: u32,
    /// Mean of the completed batch means.
    pub batch_mean: f32,
    /// Sum of squared deviations of the batch means (Welford).
    pub batch_m2: f32,
}

impl Average {
    /// Nothing averaged yet.
    pub const EMPTY: Self = Self {
        time_s: 0.0,
        sum: 0.0,
        batch_time_s: 0.0,
        batch_sum: 0.0,
        batches: 0,
        batch_mean: 0.0,
        batch_m2: 0.0,
    };

    fn is_valid(&self) -> bool {
        crate::num::all_finite([
            self.time_s,
            self.sum,
            self.batch_time_s,
            self.batch_sum,
            self.batch_mean,
            self.batch_m2,
        ]) && self.time_s >= 0.0
            && self.batch_time_s >= 0.0
            && self.batch_m2 >= 0.0
    }

    /// Adds `b` held for `dt` seconds; batches close after `batch` seconds.
    fn add(&mut self, b: f32, dt: f32, batch: f32) {
        self.time_s += dt;
        self.sum += b * dt;
        self.batch_time_s += dt;
        self.batch_sum += b * dt;
        if self.batch_time_s >= batch {
            let m = self.batch_sum / self.batch_time_s;
            self.batches = self.batches.saturating_add(1);
            #[allow(clippy::cast_precision_loss)]
            let n = self.batches as f32;
            let d = m - self.batch_mean;
            self.batch_mean += d / n;
            self.batch_m2 += d * (m - self.batch_mean);
            self.batch_time_s = 0.0;
            self.batch_sum = 0.0;
        }
    }

    /// The time average, once anything was averaged.
    #[must_use]
    pub fn mean(&self) -> Option<f32> {
        (self.time_s > 0.0).then(|| self.sum / self.time_s)
    }

    /// Standard error of the average from the batch means (two batches or more).
    #[must_use]
    pub fn std_error(&self) -> Option<f32> {
        #[allow(clippy::cast_precision_loss)]
        let n = self.batches as f32;
        (self.batches >= 2).then(|| crosstrack_fpu::sqrtf(self.batch_m2 / ((n - 1.0) * n)))
    }
}

/// The exact solution of the continuous MRAC law over `t` seconds.
///
/// From `e(0) = e0_rad` (rad) and `B_s(0) = b0`, with constant input `u`
/// (rad/s), constant process heading rate `g` (rad/s), model gain `k`
/// (1/s) and adaptation gain `k1` (1/rad²), returns `(e(t), B_s(t))`. No
/// projection is applied. For `k > 0`, `k1 >= 0`, `t >= 0` the result is
/// finite and, with `k1·u² > 0`, approaches the equilibrium `(0, g/u)`
/// monotonically in the sense of a contraction.
#[must_use]
pub fn propagate(k: f32, k1: f32, u: f32, g: f32, e0_rad: f32, b0: f32, t: f32) -> (f32, f32) {
    // X = A·h and y = b·h for h = t/2^j, with X's eigenvalues within 1/2:
    // |λ| ≤ |tr A| + √|det A| = k + |u|·√k_1 (λ = tr/2 ± √(tr²/4 − det)).
    // The series below depends on X through tr X and det X alone, so this
    // bound, not a norm of the unbalanced matrix, is what the truncation
    // needs.
    let norm = t * (k + libm::fabsf(u) * crosstrack_fpu::sqrtf(k1));
    let squarings = halvings_to_half(norm);
    // 2^−j, exactly (j ≤ 100).
    let h = t * f32::from_bits(127_u32.saturating_sub(squarings) << 23);
    // X = A·h = [[a, b], [c, 0]] and y = b·h for b = (g, 0): the forcing
    // enters the error equation only.
    let (a, b, c) = (-k * h, -u * h, k1 * u * h);
    let y = g * h;
    // Cayley–Hamilton: X² = τ·X − δ·I (τ = tr X = a, δ = det X = −b·c), so
    // every power series in X is α·X + β·I, and the products below are
    // products of those pairs, in scalars: (α·X + β·I)·X = (α·τ + β)·X −
    // α·δ·I. Each coefficient of I is δ times a series, so a tiny
    // adaptation rate (δ ∝ k_1) keeps its full relative precision.
    let delta = -(b * c);
    // Horner for Φ = I + X/2·(I + X/3·(… (I + X/8))) = Σ Xⁿ/(n + 1)!, n ≤ 7
    // (truncation below 6e-9 for eigenvalues within 1/2).
    let (mut alpha, mut beta) = (1.0 / 8.0, 1.0_f32);
    for inv in INV_7_TO_2 {
        let (xa, xb) = (alpha * a + beta, -(alpha * delta));
        alpha = xa * inv;
        beta = 1.0 + xb * inv;
    }
    // F = e^X − I = X·Φ = e1·X + e0·I, and the forcing's share Φ·y.
    let (mut e1, mut e0) = (alpha * a + beta, -(alpha * delta));
    let mut fv = ((alpha * a + beta) * y, (alpha * c) * y);
    // e^{2N} − I = 2F + F²: F² = (e1²·τ + 2·e1·e0)·X + (e0² − e1²·δ)·I, and
    // the forcing's 2·v + F·v.
    for _ in 0..squarings {
        let xv = (a * fv.0 + b * fv.1, c * fv.0);
        fv = (
            2.0 * fv.0 + (e1 * xv.0 + e0 * fv.0),
            2.0 * fv.1 + (e1 * xv.1 + e0 * fv.1),
        );
        let e1e1 = e1 * e1;
        let next_e1 = 2.0 * e1 + (e1e1 * a + 2.0 * (e1 * e0));
        e0 = 2.0 * e0 + (e0 * e0 - e1e1 * delta);
        e1 = next_e1;
    }
    let xz = (a * e0_rad + b * b0, c * e0_rad);
    let dz = (e1 * xz.0 + e0 * e0_rad, e1 * xz.1 + e0 * b0);
    (e0_rad + dz.0 + fv.0, b0 + dz.1 + fv.1)
}

/// The number of halvings that take `norm` to at most 1/2 (0 for NaN and
/// for `norm ≤ 1/2`), at most 100: from the bits, as a loop of exact
/// halvings would find it. `norm = m·2^(e − 127)` with `m` in `[1, 2)` is
/// at most `2^(e − 126)`, with equality only for `m = 1`.
fn halvings_to_half(norm: f32) -> u32 {
    let small = !matches!(norm.partial_cmp(&0.5), Some(core::cmp::Ordering::Greater));
    if small {
        return 0;
    }
    let bits = norm.to_bits();
    let fraction = u32::from(bits & 0x007f_ffff != 0);
    // At most 129 + 1 (the exponent field is 8 bits): no overflow.
    (bits >> 23)
        .saturating_sub(126)
        .saturating_add(fraction)
        .min(100)
}

/// `1/i` for `i = 7, 6, …, 2`, the Horner factors below the innermost
/// `I + X/8` (the divisions done once at compile time).
const INV_7_TO_2: [f32; 6] = [
    1.0 / 7.0,
    1.0 / 6.0,
    1.0 / 5.0,
    1.0 / 4.0,
    1.0 / 3.0,
    1.0 / 2.0,
];

#[cfg(test)]
mod tests {
    use super::*;

    /// Time average and batch means by hand: `B = 1` for the first second,
    /// `3` for the second (in 0.5 s steps, batches of 1 s): mean 2, batch
    /// means 1 and 3, standard error `sqrt(Σ(mᵢ − m̄)²/((n−1)·n)) = 1`.
    #[test]
    fn average_and_batch_means_by_hand() {
        let mut a = Average::EMPTY;
        assert_eq!(a.mean(), None);
        for b in [1.0, 1.0, 3.0, 3.0] {
            a.add(b, 0.5, 1.0);
        }
        assert_eq!(a.batches, 2);
        assert_eq!(a.mean().map(f32::to_bits), Some(2.0_f32.to_bits()));
        assert_eq!(a.batch_mean.to_bits(), 2.0_f32.to_bits());
        assert_eq!(a.std_error().map(f32::to_bits), Some(1.0_f32.to_bits()));
        // Half a batch more moves the mean, not the batches.
        a.add(6.0, 0.5, 1.0);
        assert_eq!(a.batches, 2);
        assert_eq!(a.mean().map(f32::to_bits), Some(2.8_f32.to_bits()));
        assert!(a.is_valid());
    }
    use crate::identifier::Heading;

    /// Reference: forward Euler with a tiny step, in f64.
    fn euler(k: f64, k1: f64, u: f64, g: f64, e0: f64, b0: f64, t: f64) -> (f64, f64) {
        let n = 200_000;
        let h = t / f64::from(n);
        let (mut e, mut b) = (e0, b0);
        for _ in 0..n {
            let de = -k * e - u * b + g;
            let db = k1 * u * e;
            e += h * de;
            b += h * db;
        }
        (e, b)
    }

    #[test]
    #[cfg_attr(
        miri,
        ignore = "heavy under Miri: fine integration of every case (~2 min); no unsafe or memory involved"
    )]
    fn propagate_matches_fine_integration() {
        for &(k, k1, u, g, e0, b0, t) in &[
            (10.0, 1.0, 0.073, 1.1e-4, 0.0, 0.0, 0.5),
            (10.0, 400.0, 0.073, 1.1e-4, 1e-3, 0.01, 0.5),
            (0.5, 50.0, 0.3, -2e-3, 0.01, 0.0, 2.0),
            (3.0, 1e4, 0.1, 1e-3, 0.0, -0.02, 1.0),
        ] {
            let (e, b) = propagate(k, k1, u, g, e0, b0, t);
            let (er, br) = euler(
                f64::from(k),
                f64::from(k1),
                f64::from(u),
                f64::from(g),
                f64::from(e0),
                f64::from(b0),
                f64::from(t),
            );
            assert!(
                (f64::from(e) - er).abs() < 1e-6 + 1e-4 * er.abs(),
                "e {e} vs {er}"
            );
            assert!(
                (f64::from(b) - br).abs() < 1e-7 + 1e-4 * br.abs(),
                "b {b} vs {br}"
            );
        }
    }

    /// The bit formula finds what halving until ≤ 1/2 finds.
    #[test]
    fn halvings_are_those_of_the_loop() {
        let looped = |norm: f32| {
            let (mut n, mut j) = (norm, 0_u32);
            while n > 0.5 && j < 100 {
                n *= 0.5;
                j += 1;
            }
            j
        };
        let special = [
            0.0,
            -0.0,
            0.5,
            0.500_000_06,
            1.0,
            1.5,
            2.0,
            13.7,
            1e30,
            f32::MAX,
        ];
        let odd = [f32::INFINITY, f32::NAN, -1.0, f32::MIN_POSITIVE];
        let sweep = (0..4_000_u32).map(|i| f32::from_bits(0x3e00_0000 + i * 0x0001_9999));
        for norm in special.into_iter().chain(odd).chain(sweep) {
            assert_eq!(halvings_to_half(norm), looped(norm), "{norm}");
        }
    }

    /// `e^{N·t}` of the augmented matrix in `f64` by the general 3×3 Taylor
    /// series to degree 30 with scaling and squaring (the form `propagate`
    /// used before its scalar algebra): the reference for the `f32` code.
    fn exact(k: f64, k1: f64, u: f64, g: f64, e0: f64, b0: f64, t: f64) -> (f64, f64) {
        use nalgebra::{Matrix3, Vector3};
        let n = Matrix3::new(-k, -u, g, k1 * u, 0.0, 0.0, 0.0, 0.0, 0.0) * t;
        let j = (n.abs().row_sum().max() / 0.25).log2().ceil().max(0.0);
        let x = n / 2f64.powf(j);
        let (mut term, mut sum) = (Matrix3::identity(), Matrix3::identity());
        for i in 1..=30 {
            term = term * x / f64::from(i);
            sum += term;
        }
        for _ in 0..j as u32 {
            sum = sum * sum;
        }
        let z = sum * Vector3::new(e0, b0, 1.0);
        (z.x, z.y)
    }

    /// Against the `f64` reference over random steps (the normalised and
    /// the raw gain, `k·T` up to 10, real and complex eigenvalues): `e` and
    /// the change of `B_s` within `1e-6` of their scale (the largest seen is
    /// 1.8e-7) (the terms' size:
    /// e.g. `|e0| + |g|·t`) beyond the result's own rounding to `f32`.
    #[test]
    #[cfg_attr(miri, ignore = "heavy under Miri: 20 000 exponentials in f64")]
    fn propagate_matches_the_exponential_in_f64() {
        let mut rng = crate::rand::Rng::new(0x853c_49e6);
        let mut unit = move || rng.uniform();
        let mut worst = 0.0_f64;
        for _ in 0..10_000 {
            let k = 0.5 + 19.5 * unit();
            let u = 0.3 * (unit() - 0.5);
            let k1 = if unit() < 0.5 {
                0.2 * k / (u * u).max(1e-4)
            } else {
                10f32.powf(4.0 * unit())
            };
            let t = 0.03 + 0.47 * unit();
            let b0 = 0.05 * (unit() - 0.5);
            let g = u * (b0 + 0.002 * (unit() - 0.5));
            let e0 = 2e-3 * (unit() - 0.5);
            let (e, b) = propagate(k, k1, u, g, e0, b0, t);
            let d = |x: f32| f64::from(x);
            let (er, br) = exact(d(k), d(k1), d(u), d(g), d(e0), d(b0), d(t));
            let e_scale = d(e0).abs() + d(g).abs() * d(t) + d(u).abs() * d(b0).abs() * d(t);
            let b_scale = d(k1) * d(u).abs() * d(t) * e_scale + (br - d(b0)).abs();
            // Less the final rounding to f32 of the result itself.
            let eps = f64::from(f32::EPSILON);
            let e_err = ((d(e) - er).abs() - eps * er.abs()).max(0.0) / e_scale;
            let b_err = ((d(b) - br).abs() - eps * br.abs()).max(0.0) / b_scale.max(1e-30);
            worst = worst.max(e_err).max(b_err);
            assert!(
                e_err < 1e-6 && b_err < 1e-6,
                "k {k} k1 {k1} u {u} g {g} e0 {e0} b0 {b0} t {t}: e {e} vs {er}, b {b} vs {br}"
            );
        }
        // The bound is not vacuous: rounding shows.
        assert!(worst > 1e-8, "worst {worst}");
    }

    #[test]
    #[cfg_attr(miri, ignore = "heavy under Miri: long adaptation run")]
    fn tiny_adaptation_keeps_relative_precision() {
        // The paper's raw gain: B moves by ~1e-8 per step; it must still move
        // the right way and by the right amount.
        let (k, k1, u) = (10.0_f32, 1.0_f32, 0.073_f32);
        let g = 1.5e-3 * u;
        let (_, b) = propagate(k, k1, u, g, g / k, 0.0, 0.5);
        let (_, br) = euler(10.0, 1.0, 0.073, f64::from(g), f64::from(g / k), 0.0, 0.5);
        assert!(b > 0.0);
        assert!((f64::from(b) - br).abs() < 1e-3 * br.abs(), "{b} vs {br}");
    }

    /// One 500 ms identification step with input `u_rad_s` and, if given,
    /// a heading of `rad` measured to 0.002 rad.
    fn step(u_rad_s: f32, heading: Option<f32>) -> IdentifierInput {
        IdentifierInput {
            dt: Duration::from_millis(500),
            u_rad_s,
            heading: heading.map(|rad| Heading {
                rad,
                std_rad: 0.002,
            }),
        }
    }

    #[test]
    fn anchors_then_adapts() {
        let mut m = Mrac::new(MracConfig::default()).unwrap();
        let h = |rad| step(0.07, Some(rad));
        assert_eq!(m.theta_s_rad(), None, "no heading yet");
        assert_eq!(m.update(&h(0.0)).unwrap().status, Status::Anchored);
        assert_eq!(m.theta_s_rad().map(f32::to_bits), Some(0.0_f32.to_bits()));
        let est = m.update(&h(0.001)).unwrap();
        assert_eq!(est.status, Status::Adapted);
        assert!(est.b_p_instant > 0.0);
        assert_eq!(est.updates, 1);
        // The first adapting step starts the running mean of u² at u².
        let u = (0.07_f32 * 0.5) / 0.5;
        assert_eq!(m.s.u2_mean.to_bits(), (u * u).to_bits());
        // θ_s = θ_p − e at the heading just used, with e ≠ 0 after adapting.
        assert!(m.s.e_rad != 0.0);
        let theta_s = 0.001 - m.s.e_rad;
        assert_eq!(m.theta_s_rad().map(f32::to_bits), Some(theta_s.to_bits()));
    }

    /// The time average starts strictly after the burn-in: with a 1 s
    /// burn-in and 0.5 s steps, the steps that end at 1.5 s and 2 s of
    /// adaptation are averaged, the one ending at exactly 1 s is not.
    #[test]
    fn the_average_starts_after_the_burn_in() {
        let config = MracConfig {
            burn_in: Duration::from_secs(1),
            ..MracConfig::default()
        };
        let mut m = Mrac::new(config).unwrap();
        for k in 0..5_u8 {
            m.update(&step(0.07, Some(1e-3 * f32::from(k)))).unwrap();
        }
        assert_eq!(m.s.adapted_for, Duration::from_secs(2));
        assert_eq!(m.s.average.time_s.to_bits(), 1.0_f32.to_bits());
    }

    /// A step without a heading is carried over: the next adapting step
    /// spans both, with their time-weighted mean input (u = 0.05 rad/s
    /// for 0.5 s then 0.09 for 0.5 s: 0.07 over 1 s).
    #[test]
    fn a_gap_is_spanned_with_its_mean_step() {
        let mut m = Mrac::new(MracConfig::default()).unwrap();
        assert_eq!(
            m.update(&step(0.07, Some(0.0))).unwrap().status,
            Status::Anchored
        );
        assert!(matches!(
            m.update(&step(0.05, None)).unwrap().status,
            Status::Frozen(_)
        ));
        assert_eq!(m.s.pending, Duration::from_millis(500));
        assert_eq!(
            m.update(&step(0.09, Some(1e-3))).unwrap().status,
            Status::Adapted
        );
        assert_eq!(m.s.adapted_for, Duration::from_secs(1));
        let u = (0.05_f32 * 0.5 + 0.09 * 0.5) / 1.0;
        assert_eq!(m.s.u2_mean.to_bits(), (u * u).to_bits());
        // The next step moves the mean of u² by the fraction
        // α = 1 − exp(−t/T_n) of the way to the new u².
        m.update(&step(0.03, Some(2e-3))).unwrap();
        let alpha = -libm::expm1f(-0.5 / m.config.normalisation_time.as_secs_f32());
        let expected = u * u + alpha * (0.03 * 0.03 - u * u);
        assert_eq!(m.s.u2_mean.to_bits(), expected.to_bits());
    }

    #[test]
    fn restore_validates() {
        let m = Mrac::new(MracConfig::default()).unwrap();
        let mut st = m.state();
        assert_eq!(Mrac::restore(MracConfig::default(), st).unwrap(), m);
        st.b_s = 1.0;
        assert_eq!(
            Mrac::restore(MracConfig::default(), st),
            Err(Error::InvalidParameter("state"))
        );
        st = m.state();
        st.average.sum = f32::NAN;
        assert!(Mrac::restore(MracConfig::default(), st).is_err());
    }
}
