//! Cross-coupled PI control of the two drive loops (paper §3, Fig. 4; 30 ms).
//!
//! The two tracks each have their own drive loop (on the ANDROS, an HCTL-1100
//! in proportional-velocity mode) that turns a speed command `u` (mm/s) into a
//! sprocket speed `ω = K·u` (rad/s) in steady state. The loops differ (the
//! paper measured `K_L = 7.608e-3`, `K_R = 7.458e-3` rad/s per mm/s) and see
//! different load torques, so two independent loops do not drive straight.
//! The cross-coupled loop shares their error information: it measures how far
//! the pair of track speeds is from the commanded *ratio* and corrects both
//! commands in opposite directions.
//!
//! # Units
//!
//! Every speed here is in **mm/s**. Measured speeds are the encoder speeds at
//! the *nominal* radius, `v = r·ω` with `r = 146 mm`, so `ε`, `P`, `I` and
//! the correction are mm/s, `K_p` is dimensionless and `K_i` is 1/s. (The
//! paper's Fig. 4 couples `ω` in rad/s; scaling by the constant `r` changes
//! nothing in the steady state, and makes the gains independent of the
//! encoder resolution and wheel size.)
//!
//! # The law, straight line (math.md §2)
//!
//! ```text
//! ε   = C_L·v_L − C_R·v_R                  cross-coupled error
//! x   = K_p·ε + K_i·∫ε dt                  PI on ε
//! u_L = R_L − x,   u_R = R_R + x           commands to the two drive loops
//! ```
//!
//! With drive loops `ω_i = K_i·u_i` the integrator rests only where `ε = 0`,
//! so `ω_L/ω_R = C_R/C_L` (Eq. 6) whatever `K_L`, `K_R` and constant load
//! torques are. The correction only redistributes: `u_L + u_R = R_L + R_R`,
//! so `ω_L/K_L + ω_R/K_R = R_L + R_R`, and together these give the paper's
//! Eqs. 4 and 5:
//!
//! ```text
//! ω_R = C_L·K_L·K_R·(R_L+R_R)/(K_L·C_L + K_R·C_R)
//! ω_L = C_R·K_L·K_R·(R_L+R_R)/(K_L·C_L + K_R·C_R)
//! ```
//!
//! and with `V_i = r_i·ω_i`, Eq. 7: `V_L/V_R = (C_R·r_L)/(C_L·r_R)`. Choosing
//! `C_R = C_L·r_R/r_L` (Eq. 12, see [`crate::orientation_model`]) makes the
//! ground speeds equal.
//!
//! # Arcs and turning on the spot (the generalisation)
//!
//! On an arc (`R_L ≠ R_R`) the straight-line `ε` fights the commanded
//! curvature. Think of the pair of compensated speeds `c = (C_L·v_L, C_R·v_R)`
//! and of the command `R = (R_L, R_R)` as vectors in the plane of track
//! speeds. The robot follows the commanded curvature exactly when `c` is
//! parallel to `R`, so the natural error is the component of `c`
//! perpendicular to `R`. With the unit normal `n = (R_R, −R_L)/‖R‖`, define
//!
//! ```text
//! s   = ‖R‖/√2 = √((R_L² + R_R²)/2)         (= R on a straight line at speed R)
//! W_L = R_R/s,  W_R = R_L/s                  (direction weights, W_L² + W_R² = 2)
//! ε   = W_L·C_L·v_L − W_R·C_R·v_R  = √2·(n·c)
//! u_L = R_L − W_L·x,  u_R = R_R + W_R·x      (u = R − √2·x·n)
//! ```
//!
//! * **Straight ahead** (`R_L = R_R = R > 0`): `W = (1, 1)`, the paper's law
//!   exactly; Eqs. 4–7 hold unchanged.
//! * **Arc**: the integrator rests where `c ∥ R`, i.e.
//!   `C_L·v_L / (C_R·v_R) = R_L/R_R`: the commanded ratio, compensated.
//!   The correction is perpendicular to `R`, so the component of `u` along
//!   `R` (the commanded speed) is untouched — the generalisation of
//!   "the coupling only redistributes".
//! * **Turning on the spot** (`R_L = −R_R`): `W = (1, −1)·sign(R_R)`,
//!   `ε = C_L·v_L + C_R·v_R` (zero when the compensated speeds are equal and
//!   opposite), and `u = (R_L − x, R_R − x)`. Nothing is divided by
//!   `R_L + R_R`, so the law has no singularity there.
//! * **Loop gain**: with drive loops of gain `G_i = r·K_i·C_i`,
//!   `∂ε/∂x = −(W_L²·G_L + W_R²·G_R)`, always negative and between
//!   `−2·min G` and `−2·max G`: the same PI tuning is stable for every
//!   direction of motion.
//! * **Standing still** (`s` below [`CrossCouplingConfig::min_coupling_speed_mm_s`]):
//!   the direction is undefined, so the last direction is held (straight
//!   ahead before the first motion). With `R = 0` and both tracks stopped,
//!   `ε = 0`; the correction stays perpendicular to the held direction and the
//!   loop settles at `u = 0`.
//!
//! This is Koren's variable-gain cross-coupling (the contour-error gains of
//! his biaxial CNC controller) transposed from the (X, Y) axes of a machine
//! tool to the (left, right) track-speed plane.
//!
//! # Limits and anti-windup
//!
//! * A reference beyond [`CrossCouplingConfig::command_limit_mm_s`] is scaled
//!   down, keeping its ratio (a documented saturation, not an error).
//! * The correction `x` is limited to ±[`CrossCouplingConfig::correction_limit_mm_s`].
//!   The integrator is *clamped*: it integrates until `P + I` reaches the
//!   limit and no further in that direction, and the integral itself never
//!   exceeds the limit. A drive that cannot follow for seconds (a stalled
//!   track while the other needs more correction than the limit allows)
//!   therefore leaves no wound-up integral behind.
//! * The commands are finally scaled together so that neither exceeds the
//!   command limit. Scaling both keeps the ratio (and so the curvature) and
//!   gives up speed instead; because the ratio survives, this saturation does
//!   not wind the integrator up.
//!
//! # Changing gains at run time
//!
//! [`CrossCoupledPi::set_compensation`] and [`CrossCoupledPi::set_gains`] are
//! bumpless: the integral is adjusted so that, for the last measurement, the
//! correction is the same before and after the change. The loop then moves to
//! the new ratio at its own bandwidth instead of with a jump of
//! `K_p·Δε`.

use crate::error::{Error, Result};
use crate::num::{clamp, non_negative_param, positive_param, step_secs};
use crate::time::Duration;
use crate::tracks::Tracks;

/// The compensation gains `C_L`, `C_R` (dimensionless, both `> 0`).
///
/// In steady state the loop holds `ω_L/ω_R = C_R/C_L`; only the ratio
/// matters, and the paper fixes `C_L = 1`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Compensation {
    c_l: f32,
    c_r: f32,
}

impl Compensation {
    /// `C_L = C_R = 1`: equal sprocket speeds (the paper's "cross-coupling
    /// only" configuration).
    pub const UNITY: Self = Self { c_l: 1.0, c_r: 1.0 };

    /// Largest accepted gain (and `1/MAX` the smallest): a ratio beyond
    /// 1000:1 is a configuration error, not a wheel mismatch.
    pub const MAX: f32 = 1e3;

    /// Gains `C_L`, `C_R`; each must be finite and in `[1/MAX, MAX]`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming `c_l` or `c_r`.
    pub fn new(c_l: f32, c_r: f32) -> Result<Self> {
        let check = |c: f32, name| {
            if c.is_finite() && (1.0 / Self::MAX..=Self::MAX).contains(&c) {
                Ok(c)
            } else {
                Err(Error::InvalidParameter(name))
            }
        };
        Ok(Self {
            c_l: check(c_l, "c_l")?,
            c_r: check(c_r, "c_r")?,
        })
    }

    /// `C_L = 1` and the given `C_R`, the paper's convention.
    ///
    /// # Errors
    /// As [`Compensation::new`].
    pub fn with_c_r(c_r: f32) -> Result<Self> {
        Self::new(1.0, c_r)
    }

    /// `C_L`.
    #[must_use]
    pub const fn c_l(self) -> f32 {
        self.c_l
    }

    /// `C_R`.
    #[must_use]
    pub const fn c_r(self) -> f32 {
        self.c_r
    }

    /// `C_R / C_L`, the steady-state ratio `ω_L/ω_R` on a straight line.
    #[must_use]
    pub fn ratio(self) -> f32 {
        self.c_r / self.c_l
    }
}

impl Default for Compensation {
    fn default() -> Self {
        Self::UNITY
    }
}

/// Tuning of the cross-coupled loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CrossCouplingConfig {
    /// Proportional gain `K_p` (dimensionless: mm/s of correction per mm/s
    /// of `ε`), `>= 0`.
    pub kp: f32,
    /// Integral gain `K_i`, 1/s, `>= 0`.
    pub ki_per_s: f32,
    /// Largest command to either drive loop, mm/s, `> 0`.
    pub command_limit_mm_s: f32,
    /// Largest correction `|x|`, mm/s, `> 0`; also bounds the integral.
    pub correction_limit_mm_s: f32,
    /// Largest plausible measured track speed, mm/s: a larger reading is
    /// rejected as a sensor fault, `> 0`.
    pub measurement_limit_mm_s: f32,
    /// Below this commanded speed `s = √((R_L²+R_R²)/2)`, mm/s, the direction
    /// of motion is held from the last faster command, `> 0`.
    pub min_coupling_speed_mm_s: f32,
    /// Longest accepted time step. A longer one is a missed deadline that the
    /// caller must handle (see `supervisor`).
    pub max_step: Duration,
}

impl Default for CrossCouplingConfig {
    /// `K_p = 0.3`, `K_i = 3 /s`: for the paper's drive loops (`r·K ≈ 1.1`)
    /// with an assumed 0.1 s time constant, the PI zero cancels the drive-loop
    /// pole and the coupling loop closes at about 6.6 rad/s, leaving some 70°
    /// of phase margin for the 30 ms sample-and-hold. Command limit 600 mm/s,
    /// correction limit 200 mm/s, measurement limit 3000 mm/s, direction
    /// held below 1 mm/s, steps up to 250 ms.
    fn default() -> Self {
        Self {
            kp: 0.3,
            ki_per_s: 3.0,
            command_limit_mm_s: 600.0,
            correction_limit_mm_s: 200.0,
            measurement_limit_mm_s: 3000.0,
            min_coupling_speed_mm_s: 1.0,
            max_step: Duration::from_millis(250),
        }
    }
}

impl CrossCouplingConfig {
    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the first bad field.
    pub fn validate(&self) -> Result<()> {
        non_negative_param(self.kp, "kp")?;
        non_negative_param(self.ki_per_s, "ki_per_s")?;
        positive_param(self.command_limit_mm_s, "command_limit_mm_s")?;
        positive_param(self.correction_limit_mm_s, "correction_limit_mm_s")?;
        positive_param(self.measurement_limit_mm_s, "measurement_limit_mm_s")?;
        positive_param(self.min_coupling_speed_mm_s, "min_coupling_speed_mm_s")?;
        if self.max_step.is_zero() {
            return Err(Error::InvalidParameter("max_step"));
        }
        Ok(())
    }
}

/// Everything one step computed, for telemetry and tuning. Speeds in mm/s.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CouplingStep {
    /// Cross-coupled error `ε = W_L·C_L·v_L − W_R·C_R·v_R`, mm/s.
    pub epsilon_mm_s: f32,
    /// Proportional term `K_p·ε`, mm/s.
    pub proportional_mm_s: f32,
    /// Integral term after this step, mm/s.
    pub integral_mm_s: f32,
    /// Correction `x` actually applied (P + I, limited), mm/s.
    pub correction_mm_s: f32,
    /// Direction weights `(W_L, W_R)` used (dimensionless; `(1, 1)` on a
    /// straight line forwards).
    pub weights: Tracks<f32>,
    /// Reference after limiting, mm/s.
    pub reference_mm_s: Tracks<f32>,
    /// Commands to the two drive loops, mm/s.
    pub command_mm_s: Tracks<f32>,
    /// `true` when the correction was at its limit.
    pub correction_limited: bool,
    /// `true` when the commands were scaled down to the command limit.
    pub command_scaled: bool,
    /// `true` when the integrator was held by the anti-windup rule.
    pub integrator_held: bool,
}

/// The cross-coupled PI controller.
///
/// ```
/// use crosstrack_core::cross_coupling::{Compensation, CrossCoupledPi, CrossCouplingConfig};
/// use crosstrack_core::{time::Duration, tracks::Tracks};
///
/// let mut pi = CrossCoupledPi::new(CrossCouplingConfig::default(), Compensation::UNITY)?;
/// // The right track is measured 2 mm/s slower than the left:
/// let step = pi.step(Tracks::both(100.0), Tracks::new(101.0, 99.0), Duration::from_millis(30))?;
/// assert!(step.epsilon_mm_s > 0.0);
/// assert!(step.command_mm_s.left < 100.0 && step.command_mm_s.right > 100.0);
/// // The sum of the commands is preserved on a straight line.
/// assert!((step.command_mm_s.sum() - 200.0).abs() < 1e-3);
/// # Ok::<(), crosstrack_core::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct CrossCoupledPi {
    config: CrossCouplingConfig,
    compensation: Compensation,
    integral: f32,
    weights: Tracks<f32>,
    last_measured: Tracks<f32>,
    /// The last step's reference as given (its bits) and after limiting:
    /// the direction weights are a function of the reference, so a step
    /// with the same reference (the usual case: the shaper holds its
    /// target) takes the limited reference and the weights in force
    /// instead of a square root and two divisions.
    reference_bits: [u32; 2],
    limited_reference: Tracks<f32>,
    /// `(W_L·C_L, W_R·C_R)`, the factors of `ε` (the products `ε` starts
    /// with, so the same bits).
    coupled_weights: Tracks<f32>,
    /// `true` when no correction within its limit can take a command
    /// beyond the command limit for this reference and these weights (with
    /// a margin for rounding): the commands then need no limiting.
    commands_fit: bool,
    /// `−correction_limit_mm_s`.
    neg_xmax: f32,
    /// The last step's `dt` and its length in seconds (already checked).
    dt: Duration,
    dt_s: f32,
}

impl CrossCoupledPi {
    /// A controller at rest (zero integral, direction straight ahead).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] if the configuration is invalid.
    pub fn new(config: CrossCouplingConfig, compensation: Compensation) -> Result<Self> {
        config.validate()?;
        Ok(Self {
            config,
            compensation,
            integral: 0.0,
            weights: Tracks::both(1.0),
            last_measured: Tracks::both(0.0),
            reference_bits: REST_BITS,
            limited_reference: Tracks::both(0.0),
            coupled_weights: Tracks::both(0.0),
            commands_fit: false,
            neg_xmax: -config.correction_limit_mm_s,
            dt: Duration::ZERO,
            dt_s: 0.0,
        }
        .with_derived())
    }

    /// The controller with its cached products of the weights recomputed.
    fn with_derived(mut self) -> Self {
        self.derive();
        self
    }

    /// Recomputes what follows from the weights, the compensation and the
    /// limited reference.
    fn derive(&mut self) {
        let (w, c) = (self.weights, self.compensation);
        self.coupled_weights = Tracks::new(w.left * c.c_l, w.right * c.c_r);
        // |u_i| ≤ (|R_i| + |W_i|·x_max)·(1 + 2⁻²⁴)² for |x| ≤ x_max; the
        // bound as computed here is low by at most (1 − 2⁻²⁴)², so a factor
        // 1 − 2⁻²⁰ covers both.
        let xmax = self.config.correction_limit_mm_s;
        let r = self.limited_reference;
        let reach = |r: f32, w: f32| libm::fabsf(r) + libm::fabsf(w) * xmax;
        let limit = self.config.command_limit_mm_s * (1.0 - 1.0 / 1_048_576.0);
        self.commands_fit = reach(r.left, w.left) <= limit && reach(r.right, w.right) <= limit;
    }

    /// The configuration.
    #[must_use]
    pub const fn config(&self) -> &CrossCouplingConfig {
        &self.config
    }

    /// The compensation gains in force.
    #[must_use]
    pub const fn compensation(&self) -> Compensation {
        self.compensation
    }

    /// The integral term, mm/s.
    #[must_use]
    pub const fn integral_mm_s(&self) -> f32 {
        self.integral
    }

    /// Clears the integral and the held direction, as after power-up.
    pub fn reset(&mut self) {
        self.integral = 0.0;
        self.weights = Tracks::both(1.0);
        self.last_measured = Tracks::both(0.0);
        self.reference_bits = REST_BITS;
        self.limited_reference = Tracks::both(0.0);
        self.dt = Duration::ZERO;
        self.dt_s = 0.0;
        self.derive();
    }

    /// Replaces `C_L`, `C_R` without a bump in the correction.
    pub fn set_compensation(&mut self, compensation: Compensation) {
        let before = self.config.kp * self.epsilon(self.compensation, self.last_measured);
        let after = self.config.kp * self.epsilon(compensation, self.last_measured);
        self.compensation = compensation;
        self.derive();
        self.absorb_into_integral(before - after);
    }

    /// Replaces `K_p` and `K_i` (same units as the configuration) without a
    /// bump in the correction.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] if either is negative or not finite; the
    /// gains are then unchanged.
    pub fn set_gains(&mut self, kp: f32, ki_per_s: f32) -> Result<()> {
        non_negative_param(kp, "kp")?;
        non_negative_param(ki_per_s, "ki_per_s")?;
        let eps = self.epsilon(self.compensation, self.last_measured);
        let delta = (self.config.kp - kp) * eps;
        self.config.kp = kp;
        self.config.ki_per_s = ki_per_s;
        self.absorb_into_integral(delta);
        Ok(())
    }

    /// One control period.
    ///
    /// * `reference`: commanded track speeds `R_L`, `R_R`, mm/s.
    /// * `measured`: encoder track speeds at the nominal radius, mm/s.
    /// * `dt`: time since the previous step (the nominal period is 30 ms).
    ///
    /// # Errors
    /// * [`Error::InvalidInput`] (`reference` or `measured`) for a NaN or
    ///   infinite value, or a measurement beyond the measurement limit;
    /// * [`Error::InvalidTimeStep`] for a zero step or one beyond `max_step`.
    ///
    /// On error the controller state is unchanged.
    #[inline(always)]
    pub fn step(
        &mut self,
        reference: Tracks<f32>,
        measured: Tracks<f32>,
        dt: Duration,
    ) -> Result<CouplingStep> {
        let bits = [reference.left.to_bits(), reference.right.to_bits()];
        // The usual step has the last step's `dt` (a fixed period) and
        // reference (the shaper holding its target), bit for bit: both were
        // checked, converted and turned into the limited reference and the
        // weights then; and with the commands out of reach of the limit.
        if dt == self.dt
            && bits == self.reference_bits
            && self.commands_fit
            && self.is_plausible(measured)
        {
            return Ok(self.correct(measured, false));
        }
        self.step_in_full(reference, bits, measured, dt)
    }

    /// [`CrossCoupledPi::step`] without its inlined shortcut for the usual
    /// step: the same result, in one out-of-line function (for callers
    /// where code size matters more than the shortcut).
    pub(crate) fn step_out_of_line(
        &mut self,
        reference: Tracks<f32>,
        measured: Tracks<f32>,
        dt: Duration,
    ) -> Result<CouplingStep> {
        let bits = [reference.left.to_bits(), reference.right.to_bits()];
        self.step_in_full(reference, bits, measured, dt)
    }

    /// [`CrossCoupledPi::step`] with every check, for a new `dt` or
    /// reference, commands that may need limiting, or an error.
    #[inline(never)]
    fn step_in_full(
        &mut self,
        reference: Tracks<f32>,
        bits: [u32; 2],
        measured: Tracks<f32>,
        dt: Duration,
    ) -> Result<CouplingStep> {
        let dt_s = if dt == self.dt {
            self.dt_s
        } else {
            step_secs(dt, self.config.max_step)?
        };
        // A reference bit for bit the last step's was finite.
        let same_reference = bits == self.reference_bits;
        if !same_reference && !reference.is_finite() {
            return Err(Error::InvalidInput("reference"));
        }
        if !self.is_plausible(measured) {
            return Err(Error::InvalidInput("measured"));
        }
        self.dt = dt;
        self.dt_s = dt_s;
        if !same_reference {
            self.set_reference(reference, bits);
        }
        Ok(self.correct(measured, !self.commands_fit))
    }

    /// `|v| ≤ measurement_limit_mm_s` on both sides (the limit is finite, so
    /// NaN and infinities are rejected too).
    #[inline(always)]
    fn is_plausible(&self, measured: Tracks<f32>) -> bool {
        let limit = self.config.measurement_limit_mm_s;
        libm::fabsf(measured.left) <= limit && libm::fabsf(measured.right) <= limit
    }
    /// The PI law on checked inputs, with the cached `dt`, limited
    /// reference and weights; the commands are limited if `limit_commands`.
    // Inlined into both callers where code size is cheap; one out-of-line
    // copy on bare-metal targets, whose budget is flash (the same
    // arithmetic either way).
    #[cfg_attr(not(target_os = "none"), inline)]
    #[cfg_attr(target_os = "none", inline(never))]
    fn correct(&mut self, measured: Tracks<f32>, limit_commands: bool) -> CouplingStep {
        self.last_measured = measured;
        let dt_s = self.dt_s;
        let reference = self.limited_reference;
        let w = self.weights;
        let cw = self.coupled_weights;
        let eps = cw.left * measured.left - cw.right * measured.right;
        let p = self.config.kp * eps;
        let (xmax, neg_xmax) = (self.config.correction_limit_mm_s, self.neg_xmax);

        // Clamping anti-windup: the integral may grow until the correction
        // reaches its limit, never beyond, and never beyond the limit itself.
        let candidate = self.integral + self.config.ki_per_s * eps * dt_s;
        let (upper, lower) = (xmax - p, neg_xmax - p);
        let (integral, held) = if candidate > upper && candidate > self.integral {
            (self.integral.max(upper), true)
        } else if candidate < lower && candidate < self.integral {
            (self.integral.min(lower), true)
        } else {
            (candidate, false)
        };
        // Limited to ±x_max, and held if that moved it (`|I| > x_max`).
        let (integral, held) = if integral < neg_xmax {
            (neg_xmax, true)
        } else if integral > xmax {
            (xmax, true)
        } else {
            (integral, held)
        };
        let unlimited = p + integral;
        // At the limit counts as limited (`|P + I| ≥ x_max`).
        let (x, correction_limited) = if unlimited <= neg_xmax {
            (
                if unlimited < neg_xmax {
                    neg_xmax
                } else {
                    unlimited
                },
                true,
            )
        } else if unlimited >= xmax {
            (if unlimited > xmax { xmax } else { unlimited }, true)
        } else {
            (unlimited, false)
        };

        let unscaled = Tracks::new(reference.left - w.left * x, reference.right + w.right * x);
        let (command, command_scaled) = if limit_commands {
            limit_ratio(unscaled, self.config.command_limit_mm_s)
        } else {
            (unscaled, false)
        };

        self.integral = integral;
        CouplingStep {
            epsilon_mm_s: eps,
            proportional_mm_s: p,
            integral_mm_s: integral,
            correction_mm_s: x,
            weights: w,
            reference_mm_s: reference,
            command_mm_s: command,
            correction_limited,
            command_scaled,
            integrator_held: held,
        }
    }

    /// A new (finite) reference: its limited form and direction weights,
    /// kept until the reference changes.
    fn set_reference(&mut self, reference: Tracks<f32>, bits: [u32; 2]) {
        let (limited, _) = limit_ratio(reference, self.config.command_limit_mm_s);
        let s = crosstrack_fpu::sqrtf(
            0.5 * (limited.left * limited.left + limited.right * limited.right),
        );
        if s >= self.config.min_coupling_speed_mm_s {
            self.weights = Tracks::new(limited.right / s, limited.left / s);
        }
        self.reference_bits = bits;
        self.limited_reference = limited;
        self.derive();
    }

    fn epsilon(&self, c: Compensation, measured: Tracks<f32>) -> f32 {
        self.weights.left * c.c_l * measured.left - self.weights.right * c.c_r * measured.right
    }

    fn absorb_into_integral(&mut self, delta: f32) {
        let xmax = self.config.correction_limit_mm_s;
        if delta.is_finite() {
            self.integral = clamp(self.integral + delta, -xmax, xmax);
        }
    }
}

/// The bits of the reference at rest, `(+0, +0)`: its weights are the
/// initial ones (below the coupling speed, the direction is held), so a
/// fresh or reset controller can treat it as already seen.
const REST_BITS: [u32; 2] = [0, 0];

/// Finite `v` scaled down, if needed, so that neither side exceeds `limit`
/// (mm/s, `> 0`), keeping the ratio of the two sides; and whether it was
/// scaled. (A scaled `v` always differs from `v`: the factor `limit/m` is
/// at most `1 − 2⁻²⁴`, which moves the larger side by at least an ulp.)
#[must_use]
pub(crate) fn limit_ratio(v: Tracks<f32>, limit: f32) -> (Tracks<f32>, bool) {
    // Plain comparisons: the operands are finite (no NaN rule needed), and
    // both non-negative, so the larger is the same bits as `f32::max`'s.
    let (l, r) = (libm::fabsf(v.left), libm::fabsf(v.right));
    let m = if l > r { l } else { r };
    if m > limit {
        (v.scale(limit / m), true)
    } else {
        (v, false)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: Duration = Duration::from_millis(30);

    fn pi() -> CrossCoupledPi {
        CrossCoupledPi::new(CrossCouplingConfig::default(), Compensation::UNITY).unwrap()
    }

    #[test]
    fn straight_line_weights_are_the_papers_law() {
        let mut c = pi();
        let s = c
            .step(Tracks::both(100.0), Tracks::new(101.0, 99.0), DT)
            .unwrap();
        assert_eq!(s.weights, Tracks::both(1.0));
        assert!((s.epsilon_mm_s - 2.0).abs() < 1e-5);
        assert!((s.proportional_mm_s - 0.6).abs() < 1e-5);
        assert!((s.integral_mm_s - 3.0 * 2.0 * 0.03).abs() < 1e-5);
        let x = s.correction_mm_s;
        assert!((s.command_mm_s.left - (100.0 - x)).abs() < 1e-4);
        assert!((s.command_mm_s.right - (100.0 + x)).abs() < 1e-4);
    }

    #[test]
    fn spot_turn_error_is_the_sum() {
        let mut c = pi();
        let s = c
            .step(Tracks::new(-50.0, 50.0), Tracks::new(-49.0, 50.0), DT)
            .unwrap();
        assert!((s.weights.left - 1.0).abs() < 1e-6 && (s.weights.right + 1.0).abs() < 1e-6);
        // ε = C_L v_L + C_R v_R = 1
        assert!((s.epsilon_mm_s - 1.0).abs() < 1e-5);
        // both commands move the same way: u = (R_L − x, R_R − x)
        let x = s.correction_mm_s;
        assert!((s.command_mm_s.left - (-50.0 - x)).abs() < 1e-4);
        assert!((s.command_mm_s.right - (50.0 - x)).abs() < 1e-4);
    }

    #[test]
    fn direction_is_held_when_standing_still() {
        let mut c = pi();
        c.step(Tracks::new(-50.0, 50.0), Tracks::new(-50.0, 50.0), DT)
            .unwrap();
        let s = c.step(Tracks::both(0.0), Tracks::both(0.0), DT).unwrap();
        assert!((s.weights.left - 1.0).abs() < 1e-6 && (s.weights.right + 1.0).abs() < 1e-6);
        assert!(s.epsilon_mm_s.abs() < 1e-9);
    }

    #[test]
    fn errors_leave_state_untouched() {
        let mut c = pi();
        c.step(Tracks::both(100.0), Tracks::new(101.0, 99.0), DT)
            .unwrap();
        let before = c.clone();
        assert_eq!(
            c.step(Tracks::new(f32::NAN, 0.0), Tracks::both(0.0), DT),
            Err(Error::InvalidInput("reference"))
        );
        assert_eq!(
            c.step(Tracks::both(0.0), Tracks::new(0.0, 1e6), DT),
            Err(Error::InvalidInput("measured"))
        );
        assert!(matches!(
            c.step(Tracks::both(0.0), Tracks::both(0.0), Duration::ZERO),
            Err(Error::InvalidTimeStep { .. })
        ));
        assert!(matches!(
            c.step(Tracks::both(0.0), Tracks::both(0.0), Duration::from_secs(1)),
            Err(Error::InvalidTimeStep { .. })
        ));
        assert_eq!(c, before);
    }

    #[test]
    fn reference_beyond_limit_keeps_its_ratio() {
        let mut c = pi();
        let s = c
            .step(Tracks::new(1200.0, 600.0), Tracks::both(0.0), DT)
            .unwrap();
        assert!((s.reference_mm_s.left - 600.0).abs() < 1e-3);
        assert!((s.reference_mm_s.right - 300.0).abs() < 1e-3);
        assert!(s.command_mm_s.max_abs() <= 600.0 + 1e-3);
    }

    #[test]
    fn compensation_change_is_bumpless() {
        let mut c = pi();
        let meas = Tracks::new(100.5, 99.5);
        let mut last = c.step(Tracks::both(100.0), meas, DT).unwrap();
        for _ in 0..10 {
            last = c.step(Tracks::both(100.0), meas, DT).unwrap();
        }
        c.set_compensation(Compensation::with_c_r(1.01).unwrap());
        let next = c.step(Tracks::both(100.0), meas, DT).unwrap();
        // Only the one-step integral increment with the new ε separates them.
        let bound = 3.0 * 0.03 * next.epsilon_mm_s.abs() + 1e-4;
        assert!(
            (next.correction_mm_s - last.correction_mm_s).abs() <= bound,
            "{} vs {}",
            next.correction_mm_s,
            last.correction_mm_s
        );
        // Without the bumpless transfer the jump would have been K_p·Δε ≈ 0.3 mm/s.
        assert!(bound < 0.3 * 0.995);
    }

    #[test]
    fn gain_change_is_bumpless() {
        let mut c = pi();
        let meas = Tracks::new(100.5, 99.5);
        let last = c.step(Tracks::both(100.0), meas, DT).unwrap();
        c.set_gains(1.5, 3.0).unwrap();
        let next = c.step(Tracks::both(100.0), meas, DT).unwrap();
        assert!((next.correction_mm_s - last.correction_mm_s).abs() <= 3.0 * 0.03 * 1.0 + 1e-4);
        assert!(c.set_gains(f32::NAN, 1.0).is_err());
        assert!((c.config().kp - 1.5).abs() < f32::EPSILON);
    }

    #[test]
    fn config_is_validated() {
        let cfg = CrossCouplingConfig {
            kp: -1.0,
            ..Default::default()
        };
        assert_eq!(
            CrossCoupledPi::new(cfg, Compensation::UNITY),
            Err(Error::InvalidParameter("kp"))
        );
        let cfg = CrossCouplingConfig {
            command_limit_mm_s: f32::INFINITY,
            ..Default::default()
        };
        assert_eq!(
            CrossCoupledPi::new(cfg, Compensation::UNITY),
            Err(Error::InvalidParameter("command_limit_mm_s"))
        );
        assert_eq!(
            Compensation::new(0.0, 1.0),
            Err(Error::InvalidParameter("c_l"))
        );
        assert_eq!(
            Compensation::new(1.0, f32::NAN),
            Err(Error::InvalidParameter("c_r"))
        );
    }
}
