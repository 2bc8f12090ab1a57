//! Recursive least squares on the integrated orientation model, the
//! efficient identifier of `B_p` (math.md §5).
//!
//! # The regression
//!
//! Integrating `θ̇ = B_p·u` gives, for each heading measurement `θ_n` with
//! noise of standard deviation `σ_n`,
//!
//! ```text
//! θ_n = θ₀ + B_p·U_n + noise,     U_n = ∫₀^{t_n} u dt
//! ```
//!
//! linear in the unknowns `(θ₀, B_p)`. Weighted least squares on it is the
//! minimum-variance unbiased estimator for Gaussian noise, and its covariance
//! `(Σ φ_n φ_nᵀ/σ_n²)⁻¹`, `φ_n = (1, U_n)`, *is* the Cramér–Rao bound. For
//! nearly constant `u = a` over a window `D` sampled every `T`:
//! `std(B_p) ≈ σ·√(12·T)/(a·D^1.5)`.
//!
//! # The recursion, in state form
//!
//! `U_n` grows without bound, which costs precision in `f32`. The code
//! therefore re-parametrises by the *current* heading `θ = θ₀ + B_p·U`, an
//! exact linear change of variables: between measurements
//! `(θ, B_p) ← (θ + B_p·u·dt, B_p)`, covariance `P ← F·P·Fᵀ` with
//! `F = [[1, u·dt], [0, 1]]`; at a measurement, the usual RLS gain
//! `K = P·h/(hᵀ·P·h + σ²)`, `h = (1, 0)`, with the Joseph-form covariance
//! update (symmetric and positive by construction). With no forgetting this
//! is algebraically the batch weighted least-squares estimate of the
//! regression above, with the prior `B_p ~ (prior_b_p, prior_b_p_std²)`.
//!
//! # Rules shared with the MRAC
//!
//! The [`Validity`] rules decide what is used. When `u` is not exciting the
//! heading is still tracked but `B_p` is held (a Schmidt "consider" update:
//! gain zero on `B_p`, covariance updated consistently). A gap beyond
//! `max_gap`, or [`Identifier::reanchor`], forgets the heading — its
//! variance becomes unknown and its correlation with `B_p` is dropped, the
//! exact marginal — while keeping everything learnt about `B_p`.
//! The reported estimate is projected onto [`Bounds`]; the internal
//! least-squares estimate is not, so that projection introduces no bias.

use crate::error::{Error, Result};
use crate::identifier::{
    Bounds, Estimate, Freeze, Gate, Heading, Identifier, IdentifierInput, Status, Validity,
};
use crate::num::{finite_param, positive_param};
use crate::time::Duration;

/// Tuning of the RLS identifier.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RlsConfig {
    /// Projection interval of the reported estimate.
    pub bounds: Bounds,
    /// Prior mean of `B_p`, dimensionless, inside `bounds`.
    pub prior_b_p: f32,
    /// Prior standard deviation of `B_p`, dimensionless, `> 0`. Large
    /// compared with the final spread, so that the estimate is
    /// data-dominated (unbiased to well below its own spread).
    pub prior_b_p_std: f32,
    /// Forgetting factor `λ` in `(0, 1]`; `1` is exact least squares (the
    /// Cramér–Rao bound applies only then). `λ < 1` tracks a slowly changing
    /// `B_p` (terrain) over about `T/(1 − λ)` seconds.
    pub forgetting: f32,
    /// Heading random walk the terrain adds between measurements, rad²/s,
    /// `>= 0` (`0`: the regression's white measurement noise only — the
    /// Cramér–Rao setting). Slip that varies with load turns the robot a
    /// little, unseen by the encoders; with this term the recursion is the
    /// Kalman filter of `θ̇ = B_p·u + w`, and the variance it reports
    /// includes that wander instead of understating the spread.
    pub heading_diffusion_rad2_per_s: f32,
    /// Validity and freeze rules.
    pub validity: Validity,
}

impl Default for RlsConfig {
    /// Bounds ±0.05, prior `0 ± 0.05`, no forgetting, default validity.
    fn default() -> Self {
        Self {
            bounds: Bounds::DEFAULT,
            prior_b_p: 0.0,
            prior_b_p_std: 0.05,
            forgetting: 1.0,
            heading_diffusion_rad2_per_s: 0.0,
            validity: Validity::default(),
        }
    }
}

impl RlsConfig {
    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the first bad field.
    pub fn validate(&self) -> Result<()> {
        self.bounds.validate()?;
        finite_param(self.prior_b_p, "prior_b_p")?;
        if self.bounds.project(self.prior_b_p).1 {
            return Err(Error::InvalidParameter("prior_b_p"));
        }
        positive_param(self.prior_b_p_std, "prior_b_p_std")?;
        if !(self.forgetting > 0.0 && self.forgetting <= 1.0) {
            return Err(Error::InvalidParameter("forgetting"));
        }
        if !(self.heading_diffusion_rad2_per_s.is_finite()
            && self.heading_diffusion_rad2_per_s >= 0.0)
        {
            return Err(Error::InvalidParameter("heading_diffusion_rad2_per_s"));
        }
        self.validity.validate()
    }
}

/// Everything the identifier remembers, for saving and restoring it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RlsState {
    /// Current heading estimate, rad (meaningless while not anchored).
    pub theta_rad: f32,
    /// Least-squares estimate of `B_p`, unprojected.
    pub b_p: f32,
    /// Covariance of `(θ, B_p)`: `[var θ, cov, var B_p]` in rad², rad, 1.
    pub covariance: [f32; 3],
    /// `true` once a heading reference exists.
    pub anchored: bool,
    /// Time since the last used heading.
    pub since_heading: Duration,
    /// Number of adapting updates.
    pub updates: u32,
    /// What the last update did.
    pub status: Status,
}

/// The RLS identifier.
#[derive(Debug, Clone, PartialEq)]
pub struct Rls {
    config: RlsConfig,
    s: RlsState,
}

/// A variance standing for "unknown" (rad²): far above any heading
/// variance, far below `f32` overflow when multiplied by gains.
const UNKNOWN_VARIANCE: f32 = 1e6;

impl Rls {
    /// An identifier at the prior, not yet anchored.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] if the configuration is invalid.
    pub fn new(config: RlsConfig) -> Result<Self> {
        config.validate()?;
        let v = config.prior_b_p_std * config.prior_b_p_std;
        Ok(Self {
            config,
            s: RlsState {
                theta_rad: 0.0,
                b_p: config.prior_b_p,
                covariance: [UNKNOWN_VARIANCE, 0.0, v],
                anchored: false,
                since_heading: Duration::ZERO,
                updates: 0,
                status: Status::Frozen(Freeze::NoMeasurement),
            },
        })
    }

    /// An identifier resumed from a saved state.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] if the configuration is invalid, or
    /// (`state`) if the state is not finite or its covariance is not
    /// positive definite.
    pub fn restore(config: RlsConfig, state: RlsState) -> Result<Self> {
        let mut r = Self::new(config)?;
        let [p11, p12, p22] = state.covariance;
        let ok = state.theta_rad.is_finite()
            && state.b_p.is_finite()
            && [p11, p12, p22].iter().all(|x| x.is_finite())
            && p11 > 0.0
            && p22 > 0.0
            && p12 * p12 < p11 * p22;
        if !ok {
            return Err(Error::InvalidParameter("state"));
        }
        r.s = state;
        Ok(r)
    }

    /// The state, for saving.
    #[must_use]
    pub const fn state(&self) -> RlsState {
        self.s
    }

    /// The configuration.
    #[must_use]
    pub const fn config(&self) -> &RlsConfig {
        &self.config
    }

    /// The current heading estimate, rad, once anchored.
    #[must_use]
    pub fn theta_rad(&self) -> Option<f32> {
        self.s.anchored.then_some(self.s.theta_rad)
    }
}

/// Forgets the heading, keeping the marginal information about `B_p`.
fn forget_heading(s: &mut RlsState) {
    s.covariance[0] = UNKNOWN_VARIANCE;
    s.covariance[1] = 0.0;
    s.anchored = false;
    s.since_heading = Duration::ZERO;
}

// The covariance algebra below is the 2×2 matrix algebra of the recursion
// written out for the symmetric `P = [[p11, p12], [p12, p22]]` (`p11`, `p22`
// ≥ `f32::MIN_POSITIVE`): each entry is the same sum of the same products,
// in the same order, as the general 2×2 products computed it, so the bits
// are the same (the tests compare them with the general products). Only
// multiplications by 1 and additions of the products by 0 that cannot
// change a value are left out; a sum with such a product whose other term
// may be zero keeps it (`x + 0·y` is `+0` for `x = −0`).

/// Prediction over `a = u·dt`: `P ← F·P·Fᵀ`, `F = [[1, a], [0, 1]]`.
fn predicted(p: [f32; 3], a: f32) -> [f32; 4] {
    let [p11, p12, p22] = p;
    // F·P.
    let fp11 = p11 + a * p12;
    let fp12 = p12 + a * p22;
    let fp21 = 0.0 * p11 + p12;
    // (F·P)·Fᵀ; `fp22 = p22`, non-zero, absorbs its product by 0.
    [fp11 + fp12 * a, fp11 * 0.0 + fp12, fp21 + p22 * a, p22]
}

/// Measurement update with gains `(kx, ky)` and noise variance `r`, Joseph
/// form: `P ← (I − K·h)·P·(I − K·h)ᵀ + K·Kᵀ·r`, `h = (1, 0)`.
fn measured(p: [f32; 3], kx: f32, ky: f32, r: f32) -> [f32; 4] {
    let [p11, p12, p22] = p;
    let (d, e) = (1.0 - kx, -ky);
    // (I − K·h)·P, `I − K·h = [[d, 0], [e, 1]]`.
    let ip11 = d * p11 + 0.0 * p12;
    let ip12 = d * p12 + 0.0 * p22;
    let ip21 = e * p11 + p12;
    let ip22 = e * p12 + p22;
    // ·(I − K·h)ᵀ = ·[[d, e], [0, 1]], plus K·Kᵀ·r.
    [
        (ip11 * d + ip12 * 0.0) + (kx * kx) * r,
        (ip11 * e + ip12) + (kx * ky) * r,
        (ip21 * d + ip22 * 0.0) + (ky * kx) * r,
        (ip21 * e + ip22) + (ky * ky) * r,
    ]
}

/// `[m11, m12, m21, m22]` with its off-diagonal averaged and, if rounding
/// made it so, its correlation pulled back inside `(−1, 1)`, as
/// `[p11, p12, p22]`.
fn symmetric_positive(m: [f32; 4]) -> [f32; 3] {
    let p11 = m[0].max(f32::MIN_POSITIVE);
    let p22 = m[3].max(f32::MIN_POSITIVE);
    let lim = 0.999_999 * crosstrack_fpu::sqrtf(p11 * p22);
    let p12 = crate::num::clamp(0.5 * (m[1] + m[2]), -lim, lim);
    [p11, p12, p22]
}

impl Rls {
    /// Measurement update with gain on `B_p` only if `adapt`.
    fn measure(&self, s: &mut RlsState, h: Heading, adapt: bool) {
        let r = h.std_rad * h.std_rad;
        let p = s.covariance;
        let v = p[0] + r;
        let (kx, ky) = (p[0] / v, if adapt { p[1] / v } else { 0.0 });
        let innovation = h.rad - s.theta_rad;
        s.theta_rad += kx * innovation;
        s.b_p += ky * innovation;
        let mut m = measured(p, kx, ky, r);
        // Without forgetting (λ = 1) the division changes nothing.
        let lambda = self.config.forgetting;
        #[allow(clippy::float_cmp)] // exactly 1: x / 1 is x, bit for bit
        if adapt && lambda != 1.0 {
            m = m.map(|x| x / lambda);
        }
        s.covariance = symmetric_positive(m);
    }
}

impl Identifier for Rls {
    fn update(&mut self, input: &IdentifierInput) -> Result<Estimate> {
        let mut s = self.s;
        let since_now = s.since_heading.saturating_add(input.dt);
        let since = s.anchored.then_some(since_now);
        let mut gate = self.config.validity.gate(input, since)?;
        let mut gap = false;
        if gate == Gate::Freeze(Freeze::Gap) {
            forget_heading(&mut s);
            gap = true;
            gate = self.config.validity.gate(input, None)?;
        }
        if s.anchored {
            let dt_s = input.dt.as_secs_f32();
            s.theta_rad += s.b_p * input.u_rad_s * dt_s;
            let mut m = predicted(s.covariance, input.u_rad_s * dt_s);
            m[0] += self.config.heading_diffusion_rad2_per_s * dt_s;
            s.covariance = symmetric_positive(m);
            s.since_heading = since_now;
        }
        s.status = match gate {
            Gate::Freeze(reason) => Status::Frozen(if gap { Freeze::Gap } else { reason }),
            Gate::Use(h) | Gate::Track(h) if !s.anchored => {
                s.theta_rad = h.rad;
                s.covariance[0] = h.std_rad * h.std_rad;
                s.anchored = true;
                s.since_heading = Duration::ZERO;
                Status::Anchored
            }
            Gate::Use(h) => {
                self.measure(&mut s, h, true);
                s.since_heading = Duration::ZERO;
                s.updates = s.updates.saturating_add(1);
                Status::Adapted
            }
            Gate::Track(h) => {
                self.measure(&mut s, h, false);
                s.since_heading = Duration::ZERO;
                Status::Frozen(Freeze::NotExciting)
            }
        };
        let finite = s.theta_rad.is_finite()
            && s.b_p.is_finite()
            && s.covariance.iter().all(|x| x.is_finite());
        if !finite {
            return Err(Error::InvalidInput("heading"));
        }
        self.s = s;
        Ok(self.estimate())
    }

    fn estimate(&self) -> Estimate {
        let (b_p, at_bound) = self.config.bounds.project(self.s.b_p);
        Estimate {
            b_p,
            b_p_instant: b_p,
            b_p_std: Some(crosstrack_fpu::sqrtf(self.s.covariance[2])),
            updates: self.s.updates,
            status: self.s.status,
            at_bound,
        }
    }

    fn reanchor(&mut self) {
        forget_heading(&mut self.s);
    }

    fn reset(&mut self) {
        if let Ok(fresh) = Self::new(self.config) {
            *self = fresh;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The implementation before the covariance algebra was written out:
    /// general 2×2 products (nalgebra), a division by λ = 1, and a copy of
    /// the whole identifier for the rollback. The differential test below
    /// checks that the two compute the same bits.
    #[allow(clippy::all, dead_code, unreachable_pub)]
    mod general {
        use nalgebra::{Matrix2, Vector2};

        use super::super::RlsConfig;
        use super::super::RlsState;
        use crate::error::{Error, Result};
        use crate::identifier::{
            Estimate, Freeze, Gate, Heading, Identifier, IdentifierInput, Status,
        };
        use crate::time::Duration;

        /// The RLS identifier.
        #[derive(Debug, Clone, PartialEq)]
        pub(super) struct Rls {
            config: RlsConfig,
            theta: f32,
            b: f32,
            p: Matrix2<f32>,
            anchored: bool,
            since_heading: Duration,
            updates: u32,
            status: Status,
        }

        /// A variance standing for "unknown" (rad²): far above any heading
        /// variance, far below `f32` overflow when multiplied by gains.
        const UNKNOWN_VARIANCE: f32 = 1e6;

        impl Rls {
            /// An identifier at the prior, not yet anchored.
            ///
            /// # Errors
            /// [`Error::InvalidParameter`] if the configuration is invalid.
            pub(super) fn new(config: RlsConfig) -> Result<Self> {
                config.validate()?;
                let v = config.prior_b_p_std * config.prior_b_p_std;
                Ok(Self {
                    config,
                    theta: 0.0,
                    b: config.prior_b_p,
                    p: Matrix2::new(UNKNOWN_VARIANCE, 0.0, 0.0, v),
                    anchored: false,
                    since_heading: Duration::ZERO,
                    updates: 0,
                    status: Status::Frozen(Freeze::NoMeasurement),
                })
            }

            /// The state, for saving.
            #[must_use]
            pub(super) fn state(&self) -> RlsState {
                RlsState {
                    theta_rad: self.theta,
                    b_p: self.b,
                    covariance: [self.p.m11, self.p.m12, self.p.m22],
                    anchored: self.anchored,
                    since_heading: self.since_heading,
                    updates: self.updates,
                    status: self.status,
                }
            }

            /// The configuration.
            #[must_use]
            pub const fn config(&self) -> &RlsConfig {
                &self.config
            }

            /// The current heading estimate, rad, once anchored.
            #[must_use]
            pub(super) fn theta_rad(&self) -> Option<f32> {
                self.anchored.then_some(self.theta)
            }

            /// Forgets the heading, keeping the marginal information about `B_p`.
            fn forget_heading(&mut self) {
                self.p.m11 = UNKNOWN_VARIANCE;
                self.p.m12 = 0.0;
                self.p.m21 = 0.0;
                self.anchored = false;
                self.since_heading = Duration::ZERO;
            }

            /// Measurement update with gain on `B_p` only if `adapt`.
            fn measure(&mut self, h: Heading, adapt: bool) {
                let r = h.std_rad * h.std_rad;
                let p = self.p;
                let s = p.m11 + r;
                let k = Vector2::new(p.m11 / s, if adapt { p.m21 / s } else { 0.0 });
                let innovation = h.rad - self.theta;
                self.theta += k.x * innovation;
                self.b += k.y * innovation;
                // Joseph form: valid for any gain, keeps P symmetric positive.
                let i_kh = Matrix2::new(1.0 - k.x, 0.0, -k.y, 1.0);
                let mut p = i_kh * p * i_kh.transpose() + k * k.transpose() * r;
                if adapt {
                    p /= self.config.forgetting;
                }
                self.p = symmetric_positive(p);
            }
        }

        /// `p` with its off-diagonal averaged and, if rounding made it so, its
        /// correlation pulled back inside `(−1, 1)`.
        fn symmetric_positive(p: Matrix2<f32>) -> Matrix2<f32> {
            let p11 = p.m11.max(f32::MIN_POSITIVE);
            let p22 = p.m22.max(f32::MIN_POSITIVE);
            let lim = 0.999_999 * libm::sqrtf(p11 * p22);
            let p12 = crate::num::clamp(0.5 * (p.m12 + p.m21), -lim, lim);
            Matrix2::new(p11, p12, p12, p22)
        }

        impl Identifier for Rls {
            fn update(&mut self, input: &IdentifierInput) -> Result<Estimate> {
                let since = self
                    .anchored
                    .then(|| self.since_heading.saturating_add(input.dt));
                let mut gate = self.config.validity.gate(input, since)?;
                let before = self.clone();
                let mut gap = false;
                if gate == Gate::Freeze(Freeze::Gap) {
                    self.forget_heading();
                    gap = true;
                    gate = self.config.validity.gate(input, None)?;
                }
                if self.anchored {
                    let f = Matrix2::new(1.0, input.u_rad_s * input.dt.as_secs_f32(), 0.0, 1.0);
                    self.theta += self.b * input.u_rad_s * input.dt.as_secs_f32();
                    let mut p = f * self.p * f.transpose();
                    p.m11 += self.config.heading_diffusion_rad2_per_s * input.dt.as_secs_f32();
                    self.p = symmetric_positive(p);
                    self.since_heading = self.since_heading.saturating_add(input.dt);
                }
                self.status = match gate {
                    Gate::Freeze(reason) => Status::Frozen(if gap { Freeze::Gap } else { reason }),
                    Gate::Use(h) | Gate::Track(h) if !self.anchored => {
                        self.theta = h.rad;
                        self.p.m11 = h.std_rad * h.std_rad;
                        self.anchored = true;
                        self.since_heading = Duration::ZERO;
                        Status::Anchored
                    }
                    Gate::Use(h) => {
                        self.measure(h, true);
                        self.since_heading = Duration::ZERO;
                        self.updates = self.updates.saturating_add(1);
                        Status::Adapted
                    }
                    Gate::Track(h) => {
                        self.measure(h, false);
                        self.since_heading = Duration::ZERO;
                        Status::Frozen(Freeze::NotExciting)
                    }
                };
                let finite = self.theta.is_finite()
                    && self.b.is_finite()
                    && self.p.iter().all(|x| x.is_finite());
                if !finite {
                    *self = before;
                    return Err(Error::InvalidInput("heading"));
                }
                Ok(self.estimate())
            }

            fn estimate(&self) -> Estimate {
                let (b_p, at_bound) = self.config.bounds.project(self.b);
                Estimate {
                    b_p,
                    b_p_instant: b_p,
                    b_p_std: Some(libm::sqrtf(self.p.m22)),
                    updates: self.updates,
                    status: self.status,
                    at_bound,
                }
            }

            fn reanchor(&mut self) {
                self.forget_heading();
            }

            fn reset(&mut self) {
                if let Ok(fresh) = Self::new(self.config) {
                    *self = fresh;
                }
            }
        }
    }

    fn sample(u: f32, rad: f32) -> IdentifierInput {
        IdentifierInput {
            dt: Duration::from_millis(500),
            u_rad_s: u,
            heading: Some(Heading { rad, std_rad: 1e-3 }),
        }
    }

    /// The written-out algebra computes the bits of the general 2×2
    /// products: the same state and estimate (or the same error) after every
    /// update of long pseudo-random sequences that take every path: anchoring,
    /// adapting, tracking without excitation, missing and invalid headings,
    /// gaps, re-anchoring, refused updates; with and without forgetting and
    /// heading diffusion, positive, negative and signed-zero inputs.
    #[test]
    #[cfg_attr(miri, ignore = "heavy under Miri: 60 000 updates, plain arithmetic")]
    fn written_out_algebra_is_bit_identical_to_general_products() {
        let configs = [
            RlsConfig::default(),
            RlsConfig {
                forgetting: 0.98,
                heading_diffusion_rad2_per_s: 1e-6,
                ..RlsConfig::default()
            },
            RlsConfig {
                prior_b_p: 0.01,
                prior_b_p_std: 0.2,
                forgetting: 0.999,
                ..RlsConfig::default()
            },
        ];
        let mut x = 0x2545_f491_4f6c_dd1d_u64;
        let mut next = move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        };
        for config in configs {
            let mut new = Rls::new(config).unwrap();
            let mut old = general::Rls::new(config).unwrap();
            for n in 0..20_000_u32 {
                let r = next();
                #[allow(clippy::cast_precision_loss)]
                let unit = |bits: u64| (bits & 0xffff) as f32 / 65_536.0;
                let u = match r % 11 {
                    0 => 0.0,
                    1 => -0.0,
                    2 => 0.004 * (unit(r >> 8) - 0.5),
                    3 => -0.3 * unit(r >> 8),
                    4 => f32::NAN,
                    _ => 0.02 + 0.2 * unit(r >> 8),
                };
                let heading = match (r >> 24) % 13 {
                    0 => None,
                    1 => Some(Heading {
                        rad: f32::NAN,
                        std_rad: 1e-3,
                    }),
                    2 => Some(Heading {
                        rad: 2.0,
                        std_rad: 1e-3,
                    }),
                    3 => Some(Heading {
                        rad: 0.0,
                        std_rad: 1e-30,
                    }),
                    _ => Some(Heading {
                        rad: 0.5 * (unit(r >> 32) - 0.5),
                        std_rad: 1e-4 + 0.02 * unit(r >> 40),
                    }),
                };
                let dt = match (r >> 48) % 17 {
                    0 => Duration::from_secs(7),
                    1 => Duration::ZERO,
                    2 => Duration::from_millis(30),
                    _ => Duration::from_millis(500),
                };
                if (r >> 56) % 97 == 0 {
                    new.reanchor();
                    old.reanchor();
                }
                let input = IdentifierInput {
                    dt,
                    u_rad_s: u,
                    heading,
                };
                let (a, b) = (new.update(&input), old.update(&input));
                let bits = |e: Result<Estimate>| {
                    e.map(|e| {
                        (
                            e.b_p.to_bits(),
                            e.b_p_std.map(f32::to_bits),
                            e.updates,
                            e.status,
                            e.at_bound,
                        )
                    })
                };
                assert_eq!(bits(a), bits(b), "config {config:?}, update {n}");
                let (sn, so) = (new.state(), old.state());
                let state_bits = |st: RlsState| {
                    (
                        st.theta_rad.to_bits(),
                        st.b_p.to_bits(),
                        st.covariance.map(f32::to_bits),
                        st.anchored,
                        st.since_heading,
                        st.updates,
                        st.status,
                    )
                };
                assert_eq!(
                    state_bits(sn),
                    state_bits(so),
                    "config {config:?}, update {n}"
                );
            }
        }
    }

    #[test]
    fn noise_free_line_is_recovered() {
        let mut r = Rls::new(RlsConfig::default()).unwrap();
        let (b_true, u) = (2e-3_f32, 0.1_f32);
        let mut est = r.update(&sample(u, 0.05)).unwrap();
        assert_eq!(est.status, Status::Anchored);
        for n in 1..=60 {
            #[allow(clippy::cast_precision_loss)]
            let theta = 0.05 + b_true * u * 0.5 * n as f32;
            est = r.update(&sample(u, theta)).unwrap();
        }
        assert_eq!(est.status, Status::Adapted);
        assert!((est.b_p - b_true).abs() < 2e-5, "{}", est.b_p);
        assert!(est.b_p_std.unwrap() < 1e-3);
    }

    #[test]
    fn not_exciting_holds_b() {
        let mut r = Rls::new(RlsConfig::default()).unwrap();
        r.update(&sample(0.1, 0.0)).unwrap();
        r.update(&sample(0.1, 0.001)).unwrap();
        let b = r.estimate().b_p;
        let est = r.update(&sample(0.0, 0.3)).unwrap();
        assert_eq!(est.status, Status::Frozen(Freeze::NotExciting));
        assert!((est.b_p - b).abs() < f32::EPSILON);
        // The heading itself is still tracked (two equally precise values: halfway).
        let theta = r.theta_rad().unwrap();
        assert!(theta > 0.1 && theta < 0.3, "{theta}");
    }

    #[test]
    fn restore_round_trips_and_validates() {
        let mut r = Rls::new(RlsConfig::default()).unwrap();
        r.update(&sample(0.1, 0.0)).unwrap();
        r.update(&sample(0.1, 0.001)).unwrap();
        let st = r.state();
        assert_eq!(Rls::restore(RlsConfig::default(), st).unwrap().state(), st);
        // reset: back to power-up, whatever was identified.
        let mut again = Rls::restore(RlsConfig::default(), st).unwrap();
        Identifier::reset(&mut again);
        assert_eq!(again, Rls::new(RlsConfig::default()).unwrap());
        let mut bad = st;
        bad.covariance = [1.0, 2.0, 1.0];
        assert_eq!(
            Rls::restore(RlsConfig::default(), bad),
            Err(Error::InvalidParameter("state"))
        );
        // Positive diagonal, but p12² = 2.25 > p11·p22 = 2: not a covariance.
        bad.covariance = [2.0, 1.5, 1.0];
        assert_eq!(
            Rls::restore(RlsConfig::default(), bad),
            Err(Error::InvalidParameter("state"))
        );
    }
}
