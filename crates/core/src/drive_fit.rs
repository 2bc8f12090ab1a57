//! Drive-loop identification by least squares (paper §3.1, math.md §7).
//!
//! The paper used "least square estimation to get the left and right drive
//! loop DC gains", `K_L = 7.608e-3` and `K_R = 7.458e-3` rad/s per mm/s. This
//! module does that fit for one track from a recorded run: commands `u`
//! (mm/s) sent to the drive loop and sprocket speeds `ω` (rad/s) read from
//! its encoder, sampled every `T`.
//!
//! # The model
//!
//! Each drive loop is taken as first order with DC gain `K` (rad/s per mm/s)
//! and time constant `τ` (s), its command held constant between samples
//! (zero-order hold). Sampled exactly, that is
//!
//! ```text
//! ω[k+1] = a·ω[k] + β·u[k],      a = exp(−T/τ),   β = K·(1 − a)
//! ```
//!
//! linear in `(a, β)`, and conversely `τ = −T/ln a`, `K = β/(1 − a)`.
//! Sample `k` pairs the speed measured at `t_k` with the command that was
//! applied from `t_k` to `t_{k+1}`; the command of the last sample is
//! therefore not used. `n` samples give `n − 1` regression rows
//! `φ_k = (ω[k], u[k])`, `y_k = ω[k+1]`.
//!
//! # The computation
//!
//! * **Validation** (one scan): every value must be finite, and the largest
//!   magnitudes of the speeds and commands are recorded.
//! * **Normal equations** (second scan): each column is first divided by its
//!   largest magnitude, so that no product can overflow or underflow
//!   whatever the units, and the sums are accumulated with compensated
//!   (Neumaier) summation. The normal equations are then scaled so that each
//!   regressor column has unit RMS: the matrix that is factorised, `N`, has
//!   `N11 = N22 = rows`, and its conditioning no longer depends on the
//!   relative size of rad/s and mm/s. `N` is solved by Cholesky (nalgebra,
//!   static 2×2, no heap).
//! * **Excitation**: `det(N)/(N11·N22) = 1 − ρ²`, with `ρ` the (uncentred)
//!   correlation of the two regressors, is scale-free. Below
//!   [`MIN_EXCITATION`] the two columns are too nearly parallel for the
//!   data to separate `a` from `β` (constant command at steady state:
//!   `ω = K·u` on every row), and the fit is refused with
//!   [`FitError::NotExciting`]. A constant command with a transient (a step
//!   recorded from rest) *is* exciting and is accepted.
//! * **Residuals** (third scan): `RSS = Σ (y_k − a·ω[k] − β·u[k])²`, computed
//!   from the data rather than from the normal equations (which would cancel
//!   catastrophically in `f32`).
//!
//! # Standard errors
//!
//! The parameter covariance is the least-squares one,
//! `σ̂²·(ΦᵀΦ)⁻¹` with `σ̂² = RSS/(rows − 2)`, propagated to `K` and `τ` to
//! first order (the delta method):
//!
//! ```text
//! ∂K/∂a = K/(1 − a),   ∂K/∂β = 1/(1 − a),   ∂τ/∂a = T/(a·ln²a)
//! ```
//!
//! They are right for *equation* noise (a white disturbance added to
//! `ω[k+1]`, e.g. load-torque noise): in the tests, over 50 records, the
//! actual spread is within 10% of the reported one. Noise on the *measured*
//! speed also enters the regressor `ω[k]` (errors in variables), which
//! biases `a` low, by roughly `σ_ω²` over the part of the speed variance
//! that the command does not explain, and makes the residuals correlated
//! (`v[k+1] − a·v[k]`), so that the i.i.d. formula no longer applies. For
//! encoder-grade noise it errs on the safe side: with 0.01 rad/s on a
//! 0–300 mm/s binary sequence the reported errors exceed the actual spread
//! about 4× for `K` and 2× for `τ`, and the bias is well inside one
//! reported standard error. A much noisier record should be filtered or
//! fitted with an instrumental-variable method instead.
//!
//! # Exciting the loop
//!
//! A sequence of command steps, or a pseudo-random binary sequence between
//! two speeds, held for a few time constants at a time, is ideal. Steps
//! around a large operating point (say 300 ± 30 mm/s) are weakly exciting
//! in this model, which has no offset term: `ρ` approaches 1 and the
//! standard errors grow accordingly.

use nalgebra::{Matrix2, Vector2};

use crate::time::Duration;

/// Fewest samples accepted by [`fit`]: 10 samples, i.e. 9 regression rows
/// and 7 degrees of freedom for the residual variance.
pub const MIN_SAMPLES: usize = 10;

/// Smallest accepted excitation `det(N)/(N11·N22) = 1 − ρ²` (dimensionless,
/// in `[0, 1]`), with `ρ` the uncentred correlation of the speed and command
/// regressors. At `1e-3` (`|ρ| > 0.9995`) the `f32` rounding of the normal
/// equations alone could move the estimate by some tenths of a percent.
pub const MIN_EXCITATION: f32 = 1e-3;

/// One sample of a drive-loop record.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DriveSample {
    /// Command sent to the drive loop at this sample and held until the
    /// next one, mm/s.
    pub command_mm_s: f32,
    /// Sprocket speed measured at this sample, rad/s.
    pub speed_rad_s: f32,
}

impl DriveSample {
    /// A sample from its command (mm/s) and measured speed (rad/s).
    #[must_use]
    pub const fn new(command_mm_s: f32, speed_rad_s: f32) -> Self {
        Self {
            command_mm_s,
            speed_rad_s,
        }
    }
}

/// A fitted first-order drive loop `ω[k+1] = a·ω[k] + β·u[k]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveLoopFit {
    /// DC gain `K = β/(1 − a)`, rad/s per mm/s (the paper's `K_L`, `K_R`).
    pub gain_rad_s_per_mm_s: f32,
    /// Time constant `τ = −T/ln a`, s.
    pub time_constant_s: f32,
    /// Discrete pole `a = exp(−T/τ)`, dimensionless, in `(0, 1)`.
    pub a: f32,
    /// Discrete input gain `β = K·(1 − a)`, rad/s per mm/s (speed gained in
    /// one period per mm/s of command).
    pub beta: f32,
    /// RMS of the one-step prediction residuals, `√(RSS/rows)`, rad/s.
    pub residual_rms_rad_s: f32,
    /// Standard error of [`Self::gain_rad_s_per_mm_s`], rad/s per mm/s.
    pub gain_std: f32,
    /// Standard error of [`Self::time_constant_s`], s.
    pub time_constant_std: f32,
    /// Excitation `det(N)/(N11·N22) = 1 − ρ²` of the data, dimensionless in
    /// `[MIN_EXCITATION, 1]`: near 1 for rich data, near
    /// [`MIN_EXCITATION`] for barely acceptable data.
    pub excitation: f32,
    /// Number of regression rows used (samples − 1).
    pub rows: usize,
}

/// Why a drive-loop fit was refused.
///
/// Separate from [`crate::Error`]: a fit fails for reasons (the data) that
/// the controllers never meet.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum FitError {
    /// Fewer samples than the fit needs ([`MIN_SAMPLES`]).
    #[error("too few samples for a drive-loop fit: got {got}, need at least {need}")]
    TooFewSamples {
        /// Number of samples given.
        got: usize,
        /// Number of samples needed.
        need: usize,
    },
    /// A command or a speed is NaN or infinite.
    #[error("drive sample {index} has a NaN or infinite value")]
    InvalidSample {
        /// Index of the first bad sample in the slice.
        index: usize,
    },
    /// The sampling period is zero.
    #[error("the sampling period must not be zero")]
    InvalidPeriod,
    /// The data cannot separate the pole from the gain: speed and command
    /// are (nearly) proportional on every row, e.g. a constant command at
    /// steady state, or one of them is zero throughout.
    #[error("the data is not exciting: speed and command are nearly proportional")]
    NotExciting,
    /// The fitted pole `a` (dimensionless) is outside `(0, 1)`: the data is
    /// not that of a stable, non-oscillating first-order loop.
    #[error("the fitted pole a = {a} is outside (0, 1): not a stable first-order loop")]
    Unphysical {
        /// The fitted pole.
        a: f32,
    },
    /// The gain, time constant or one of their standard errors is too large
    /// for `f32` (speeds and commands of wildly different magnitudes, such
    /// as a gain beyond 1e38 rad/s per mm/s).
    #[error("the fitted drive loop is not representable in f32")]
    Overflow,
}

/// Compensated (Neumaier) sum of `f32` terms.
#[derive(Clone, Copy, Default)]
struct Sum {
    sum: f32,
    carry: f32,
}

impl Sum {
    fn add(&mut self, x: f32) {
        let t = self.sum + x;
        if libm::fabsf(self.sum) >= libm::fabsf(x) {
            self.carry += (self.sum - t) + x;
        } else {
            self.carry += (x - t) + self.sum;
        }
        self.sum = t;
    }

    fn value(self) -> f32 {
        self.sum + self.carry
    }
}

/// Fits the first-order model `ω[k+1] = a·ω[k] + β·u[k]` to a record sampled
/// every `period` (the paper's loops run at 30 ms), by least squares.
///
/// `samples` are consecutive and equally spaced; see the [module
/// docs](self) for the timing convention and the method.
///
/// ```
/// use crosstrack_core::drive_fit::{fit, DriveSample};
/// use crosstrack_core::time::Duration;
///
/// // The paper's left loop, K = 7.608e-3 rad/s per mm/s, with τ = 0.1 s,
/// // commanded in steps between 0 and 300 mm/s every 0.3 s.
/// let (k, a) = (7.608e-3_f32, (-0.3_f32).exp());
/// let mut w = 0.0_f32;
/// let samples: Vec<DriveSample> = (0..100)
///     .map(|i| {
///         let u = if (i / 10) % 2 == 0 { 300.0 } else { 0.0 };
///         let s = DriveSample::new(u, w);
///         w = a * w + k * (1.0 - a) * u;
///         s
///     })
///     .collect();
/// let f = fit(&samples, Duration::from_millis(30))?;
/// assert!((f.gain_rad_s_per_mm_s / k - 1.0).abs() < 1e-3);
/// assert!((f.time_constant_s / 0.1 - 1.0).abs() < 1e-3);
/// # Ok::<(), crosstrack_core::drive_fit::FitError>(())
/// ```
///
/// # Errors
/// * [`FitError::InvalidPeriod`] for a zero `period`;
/// * [`FitError::TooFewSamples`] for fewer than [`MIN_SAMPLES`] samples;
/// * [`FitError::InvalidSample`] naming the first sample with a NaN or
///   infinite value;
/// * [`FitError::NotExciting`] when the excitation is below
///   [`MIN_EXCITATION`] (or a column is zero throughout);
/// * [`FitError::Unphysical`] when the fitted pole is outside `(0, 1)`;
/// * [`FitError::Overflow`] when a result does not fit in `f32`.
pub fn fit(samples: &[DriveSample], period: Duration) -> Result<DriveLoopFit, FitError> {
    if period.is_zero() {
        return Err(FitError::InvalidPeriod);
    }
    if samples.len() < MIN_SAMPLES {
        return Err(FitError::TooFewSamples {
            got: samples.len(),
            need: MIN_SAMPLES,
        });
    }
    let t_s = period.as_secs_f32();

    // Scan 1: validate, and find each column's largest magnitude.
    let (mut w_max, mut u_max) = (0.0_f32, 0.0_f32);
    for (index, s) in samples.iter().enumerate() {
        if !(s.command_mm_s.is_finite() && s.speed_rad_s.is_finite()) {
            return Err(FitError::InvalidSample { index });
        }
        w_max = w_max.max(libm::fabsf(s.speed_rad_s));
        u_max = u_max.max(libm::fabsf(s.command_mm_s));
    }
    if !(w_max > 0.0 && u_max > 0.0) {
        return Err(FitError::NotExciting);
    }
    // Every row, with speeds divided by `w_max` and commands by `u_max`:
    // (ω[k], u[k], ω[k+1]), all in [−1, 1].
    let rows_of = || {
        samples.iter().zip(samples.iter().skip(1)).map(|(s, next)| {
            (
                s.speed_rad_s / w_max,
                s.command_mm_s / u_max,
                next.speed_rad_s / w_max,
            )
        })
    };
    // At least `MIN_SAMPLES - 1` (checked above): the saturation never bites.
    let rows = samples.len().saturating_sub(1);
    #[allow(clippy::cast_precision_loss)]
    let rows_f = rows as f32;

    // Scan 2: normal equations of the max-scaled columns.
    let (mut sww, mut swu, mut suu, mut swy, mut suy) = (
        Sum::default(),
        Sum::default(),
        Sum::default(),
        Sum::default(),
        Sum::default(),
    );
    for (w, u, y) in rows_of() {
        sww.add(w * w);
        swu.add(w * u);
        suu.add(u * u);
        swy.add(w * y);
        suy.add(u * y);
    }
    let (sww, swu, suu, swy, suy) = (
        sww.value(),
        swu.value(),
        suu.value(),
        swy.value(),
        suy.value(),
    );
    if !(sww > 0.0 && suu > 0.0) {
        return Err(FitError::NotExciting);
    }
    // RMS of each column; dividing the columns by them gives unit RMS.
    let d_w = crosstrack_fpu::sqrtf(sww / rows_f);
    let d_u = crosstrack_fpu::sqrtf(suu / rows_f);
    let n = Matrix2::new(
        sww / (d_w * d_w),
        swu / (d_w * d_u),
        swu / (d_w * d_u),
        suu / (d_u * d_u),
    );
    let b = Vector2::new(swy / d_w, suy / d_u);
    let excitation = n.determinant() / (n.m11 * n.m22);
    if excitation.is_nan() || excitation < MIN_EXCITATION {
        return Err(FitError::NotExciting);
    }
    let chol = Cholesky2::new(&n).ok_or(FitError::NotExciting)?;
    let theta = chol.solve(&b);
    // Back to the max-scaled columns: y = a·w + β'·u.
    let a = theta.x / d_w;
    let beta_scaled = theta.y / d_u;
    if !(a > 0.0 && a < 1.0) {
        return Err(FitError::Unphysical { a });
    }

    // Scan 3: residuals, in units of `w_max`.
    let mut rss = Sum::default();
    for (w, u, y) in rows_of() {
        let r = y - a * w - beta_scaled * u;
        rss.add(r * r);
    }
    let rss = rss.value().max(0.0);
    #[allow(clippy::cast_precision_loss)]
    let dof = rows.saturating_sub(2) as f32; // `rows >= MIN_SAMPLES - 1 > 2`
    let sigma = crosstrack_fpu::sqrtf(rss / dof);

    let ratio = w_max / u_max; // rad/s per mm/s
    let one_minus_a = 1.0 - a;
    let beta = beta_scaled * ratio;
    let gain = beta / one_minus_a;
    let ln_a = libm::logf(a);
    let tau = -t_s / ln_a;

    // Delta method on the unit-RMS parameters θ, Cov θ = σ²·N⁻¹ = σ²·L⁻ᵀL⁻¹:
    // std(f) = σ·‖L⁻¹·∂f/∂θ‖.
    let spread = |g: Vector2<f32>| -> f32 {
        let z = chol.solve_lower(&g);
        sigma * libm::hypotf(z.x, z.y)
    };
    let gain_std = spread(Vector2::new(
        gain / (one_minus_a * d_w),
        ratio / (one_minus_a * d_u),
    ));
    let time_constant_std = spread(Vector2::new(t_s / (a * ln_a * ln_a * d_w), 0.0));

    let result = DriveLoopFit {
        gain_rad_s_per_mm_s: gain,
        time_constant_s: tau,
        a,
        beta,
        residual_rms_rad_s: w_max * crosstrack_fpu::sqrtf(rss / rows_f),
        gain_std,
        time_constant_std,
        excitation,
        rows,
    };
    let finite = [
        result.gain_rad_s_per_mm_s,
        result.time_constant_s,
        result.beta,
        result.residual_rms_rad_s,
        result.gain_std,
        result.time_constant_std,
        result.excitation,
    ]
    .iter()
    .all(|x| x.is_finite());
    if finite {
        Ok(result)
    } else {
        Err(FitError::Overflow)
    }
}

/// The Cholesky factor `L = [[l11, 0], [l21, l22]]` of a symmetric positive
/// definite 2×2 `N = L·Lᵀ`. The arithmetic of nalgebra's `Cholesky` for this
/// size, written out: nalgebra 0.35's decompositions of stack matrices alias
/// two column views, which Miri reports as undefined behaviour (nalgebra
/// issue #1520), and the core's tests run under Miri.
struct Cholesky2 {
    l11: f32,
    l21: f32,
    l22: f32,
}

impl Cholesky2 {
    /// `None` when `N` is not positive definite to f32 precision.
    fn new(n: &Matrix2<f32>) -> Option<Self> {
        // `x > 0` is false for NaN too: a NaN pivot is not positive.
        let root = |x: f32| (x > 0.0).then(|| crosstrack_fpu::sqrtf(x));
        let l11 = root(n.m11)?;
        let l21 = n.m21 / l11;
        let l22 = root(n.m22 - l21 * l21)?;
        Some(Self { l11, l21, l22 })
    }

    /// `L⁻¹·g` (forward substitution).
    fn solve_lower(&self, g: &Vector2<f32>) -> Vector2<f32> {
        let z1 = g.x / self.l11;
        Vector2::new(z1, (g.y - self.l21 * z1) / self.l22)
    }

    /// `N⁻¹·b = L⁻ᵀ·L⁻¹·b`.
    fn solve(&self, b: &Vector2<f32>) -> Vector2<f32> {
        let z = self.solve_lower(b);
        let t2 = z.y / self.l22;
        Vector2::new((z.x - self.l21 * t2) / self.l11, t2)
    }
}
#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compensated_sum_keeps_small_terms() {
        let mut s = Sum::default();
        s.add(1.0);
        for _ in 0..1000 {
            s.add(1e-8);
        }
        assert!((s.value() - 1.000_01).abs() < 1e-7, "{}", s.value());
        // A small term first, then a large one that absorbs it: the carry
        // keeps it, and it is all that is left when the large one cancels.
        let mut s = Sum::default();
        for x in [1e-8, 1.0, -1.0] {
            s.add(x);
        }
        assert_eq!(s.value().to_bits(), 1e-8_f32.to_bits());
    }

    #[test]
    fn zero_columns_are_not_exciting() {
        let zero_u = [DriveSample::new(0.0, 1.0); 12];
        assert_eq!(
            fit(&zero_u, Duration::from_millis(30)),
            Err(FitError::NotExciting)
        );
        let zero_w = [DriveSample::new(100.0, 0.0); 12];
        assert_eq!(
            fit(&zero_w, Duration::from_millis(30)),
            Err(FitError::NotExciting)
        );
    }

    #[test]
    fn zero_period_is_rejected_first() {
        assert_eq!(fit(&[], Duration::ZERO), Err(FitError::InvalidPeriod));
    }
}
