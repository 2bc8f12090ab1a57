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
//! `K = P·h/(hᵀ·P·h + σ²)`, `h = (1, 0)`. For this optimal gain the
//! Joseph-form covariance update equals `(I − K·h)·P`, which the code
//! evaluates on the three entries of the symmetric `P` with one reciprocal
//! (`p11·r/v`, `p12·r/v`, `p22 − K_b·p12`, `v = p11 + r`); a repair step
//! keeps the variances positive and the correlation inside `(−1, 1)`
//! against rounding (its square root only runs near the limit). With no forgetting this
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
    /// `1/λ`, or `None` for `λ = 1` (no forgetting).
    inv_forgetting: Option<f32>,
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
        #[allow(clippy::float_cmp)] // exactly 1: no forgetting
        let inv_forgetting = (config.forgetting != 1.0).then(|| 1.0 / config.forgetting);
        Ok(Self {
            config,
            inv_forgetting,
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

// The covariance algebra below is the recursion's 2×2 algebra specialised
// to the three entries of the symmetric `P = [[p11, p12], [p12, p22]]` and
// to the optimal gain of `h = (1, 0)`, for which the Joseph form
// `(I − K·h)·P·(I − K·h)ᵀ + K·Kᵀ·r` equals `(I − K·h)·P` exactly:
// `p11·r/v`, `p12·r/v`, `p22 − k_b·p12` with `v = p11 + r`, one reciprocal.
// (Before, the general Joseph products; the results differ in the last
// bits, the tests bound the difference against an `f64` reference.) With
// `P` positive definite the exact result is too (`p22 − p12²/v >
// p22·r/v`); [`positive`] catches what rounding can still do.

/// Prediction over `a = u·dt`: `P ← F·P·Fᵀ`, `F = [[1, a], [0, 1]]`, plus
/// the heading's diffusion `q` (rad²) on `p11`.
fn predicted(p: [f32; 3], a: f32, q: f32) -> [f32; 3] {
    let [p11, p12, p22] = p;
    let p12 = p12 + a * p22;
    // `p11 + 2a·p12 + a²·p22` as `p11 + a·(p12 + (p12 + a·p22))`.
    [(p11 + a * (p[1] + p12)) + q, p12, p22]
}

/// `p` with its variances at least `f32::MIN_POSITIVE` and, if rounding
/// made it so, its correlation pulled back inside `(−1, 1)`.
fn positive(p: [f32; 3]) -> [f32; 3] {
    let [p11, p12, p22] = p;
    let p11 = p11.max(f32::MIN_POSITIVE);
    let p22 = p22.max(f32::MIN_POSITIVE);
    let det = p11 * p22;
    // Well inside (correlation² below 0.99999, a margin far above the
    // rounding of the products): no square root needed. False for NaN.
    if p12 * p12 < 0.999_99 * det {
        return [p11, p12, p22];
    }
    let lim = 0.999_999 * crosstrack_fpu::sqrtf(det);
    [p11, crate::num::clamp(p12, -lim, lim), p22]
}

impl Rls {
    /// Measurement update with gain on `B_p` only if `adapt` (else a
    /// Schmidt "consider" update: `B_p` and its variance held).
    fn measure(&self, s: &mut RlsState, h: Heading, adapt: bool) {
        let r = h.std_rad * h.std_rad;
        let [p11, p12, p22] = s.covariance;
        let inv_v = 1.0 / (p11 + r);
        let kx = p11 * inv_v;
        let innovation = h.rad - s.theta_rad;
        s.theta_rad += kx * innovation;
        let r_v = r * inv_v;
        let (p11, p12) = (p11 * r_v, p12 * r_v);
        s.covariance = if adapt {
            let ky = s.covariance[1] * inv_v;
            s.b_p += ky * innovation;
            let p = [p11, p12, p22 - ky * s.covariance[1]];
            // Without forgetting (λ = 1) there is nothing to scale.
            match self.inv_forgetting {
                Some(inv) => p.map(|x| x * inv),
                None => p,
            }
        } else {
            [p11, p12, p22]
        };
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
            let q = self.config.heading_diffusion_rad2_per_s * dt_s;
            s.covariance = predicted(s.covariance, input.u_rad_s * dt_s, q);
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
        // Before `positive`, whose floor would hide a NaN variance.
        let [p11, p12, p22] = s.covariance;
        if !crate::num::all_finite([s.theta_rad, s.b_p, p11, p12, p22]) {
            return Err(Error::InvalidInput("heading"));
        }
        s.covariance = positive(s.covariance);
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

    /// One update of the recursion in `f64`, with the general 2×2 Joseph
    /// products (nalgebra) and the division by `λ`: the reference the
    /// specialised `f32` algebra is measured against. It returns the state
    /// after the update (`None` where the `f32` code must refuse it) and
    /// each entry's scale: the sum of the magnitudes of the terms that make
    /// it, which bounds what rounding in `f32` can move it by.
    fn reference(
        config: &RlsConfig,
        st: RlsState,
        input: &IdentifierInput,
    ) -> Result<(RlsState64, RlsState64)> {
        use nalgebra::{Matrix2, Vector2};
        let since = st
            .anchored
            .then(|| st.since_heading.saturating_add(input.dt));
        let mut gate = config.validity.gate(input, since)?;
        let c = st.covariance.map(f64::from);
        let mut x = RlsState64 {
            theta: f64::from(st.theta_rad),
            b: f64::from(st.b_p),
            p: Matrix2::new(c[0], c[1], c[1], c[2]),
            anchored: st.anchored,
            status: st.status,
        };
        let mut scale = RlsState64 {
            theta: x.theta.abs(),
            b: x.b.abs(),
            p: x.p.abs(),
            ..x
        };
        let mut gap = false;
        if gate == Gate::Freeze(Freeze::Gap) {
            x.p.m11 = f64::from(UNKNOWN_VARIANCE);
            (x.p.m12, x.p.m21) = (0.0, 0.0);
            x.anchored = false;
            scale.p = x.p;
            gap = true;
            gate = config.validity.gate(input, None)?;
        }
        // The period as the `f32` code has it: the algebra is what is compared.
        let dt = f64::from(input.dt.as_secs_f32());
        let u = f64::from(input.u_rad_s);
        if x.anchored {
            let a = u * dt;
            let f = Matrix2::new(1.0, a, 0.0, 1.0);
            let fa = f.abs();
            x.theta += x.b * a;
            scale.theta += (x.b * a).abs();
            let q = f64::from(config.heading_diffusion_rad2_per_s) * dt;
            x.p = f * x.p * f.transpose();
            x.p.m11 += q;
            scale.p = fa * scale.p * fa.transpose();
            scale.p.m11 += q;
        }
        x.status = match gate {
            Gate::Freeze(reason) => Status::Frozen(if gap { Freeze::Gap } else { reason }),
            Gate::Use(h) | Gate::Track(h) if !x.anchored => {
                x.theta = f64::from(h.rad);
                x.p.m11 = f64::from(h.std_rad) * f64::from(h.std_rad);
                scale.theta = x.theta.abs();
                scale.p.m11 = x.p.m11;
                x.anchored = true;
                Status::Anchored
            }
            Gate::Use(h) | Gate::Track(h) => {
                let adapt = matches!(gate, Gate::Use(_));
                let r = f64::from(h.std_rad) * f64::from(h.std_rad);
                let v = x.p.m11 + r;
                let k = Vector2::new(x.p.m11 / v, if adapt { x.p.m21 / v } else { 0.0 });
                let innovation = f64::from(h.rad) - x.theta;
                let inn_scale = f64::from(h.rad).abs() + scale.theta;
                x.theta += k.x * innovation;
                x.b += k.y * innovation;
                scale.theta += (k.x * inn_scale).abs();
                scale.b += (k.y * inn_scale).abs();
                let i_kh = Matrix2::new(1.0 - k.x, 0.0, -k.y, 1.0);
                // The specialised form's terms: `p·r/v` and `p22 + |k_b·p12|`.
                let r_v = r / v;
                scale.p = Matrix2::new(
                    scale.p.m11 * r_v,
                    scale.p.m12 * r_v,
                    scale.p.m21 * r_v,
                    scale.p.m22 + (k.y * scale.p.m12).abs(),
                );
                x.p = i_kh * x.p * i_kh.transpose() + k * k.transpose() * r;
                if adapt {
                    let lambda = f64::from(config.forgetting);
                    x.p /= lambda;
                    scale.p /= lambda;
                }
                Status::Adapted
            }
        };
        if matches!(gate, Gate::Track(_)) && x.status == Status::Adapted {
            x.status = Status::Frozen(Freeze::NotExciting);
        }
        Ok((x, scale))
    }

    /// The reference's state in `f64`.
    #[derive(Debug, Clone, Copy)]
    struct RlsState64 {
        theta: f64,
        b: f64,
        p: nalgebra::Matrix2<f64>,
        anchored: bool,
        status: Status,
    }

    fn sample(u: f32, rad: f32) -> IdentifierInput {
        IdentifierInput {
            dt: Duration::from_millis(500),
            u_rad_s: u,
            heading: Some(Heading { rad, std_rad: 1e-3 }),
        }
    }

    /// The specialised `f32` algebra against the general Joseph products in
    /// `f64`, one update at a time from the same state, over long
    /// pseudo-random sequences that take every path: anchoring, adapting,
    /// tracking without excitation, missing and invalid headings, gaps,
    /// re-anchoring, refused updates; with and without forgetting and
    /// heading diffusion, positive, negative and signed-zero inputs. Every
    /// update takes the same path (status, or error), and every value is
    /// within 8 `f32` roundings of its terms' magnitude (the rounding of
    /// about 5 operations in a row; the largest seen is printed).
    #[test]
    #[cfg_attr(miri, ignore = "heavy under Miri: 60 000 updates, plain arithmetic")]
    fn specialised_algebra_matches_the_general_products_in_f64() {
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
        let eps = f64::from(f32::EPSILON);
        let mut worst = 0.0_f64;
        let (mut adapted, mut tracked, mut refused) = (0, 0, 0);
        for config in configs {
            let mut rls = Rls::new(config).unwrap();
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
                    rls.reanchor();
                }
                let input = IdentifierInput {
                    dt,
                    u_rad_s: u,
                    heading,
                };
                let before = rls.state();
                let want = reference(&config, before, &input);
                let got = rls.update(&input);
                let (Ok((want, scale)), Ok(est)) = (want, got) else {
                    assert_eq!(want.err(), got.err(), "config {config:?}, update {n}");
                    assert_eq!(rls.state(), before, "a refused update changes nothing");
                    refused += 1;
                    continue;
                };
                let st = rls.state();
                assert_eq!(
                    (st.status, st.anchored, est.status),
                    (want.status, want.anchored, want.status),
                    "config {config:?}, update {n}"
                );
                match st.status {
                    Status::Adapted => adapted += 1,
                    Status::Frozen(Freeze::NotExciting) => tracked += 1,
                    _ => {}
                }
                let pairs = [
                    (st.theta_rad, want.theta, scale.theta),
                    (st.b_p, want.b, scale.b),
                    (st.covariance[0], want.p.m11, scale.p.m11),
                    (st.covariance[1], want.p.m12, scale.p.m12),
                    (st.covariance[2], want.p.m22, scale.p.m22),
                ];
                for (i, (got, want, scale)) in pairs.into_iter().enumerate() {
                    let err = (f64::from(got) - want).abs() / (eps * scale.max(1e-37));
                    worst = worst.max(err);
                    assert!(
                        err <= 8.0,
                        "config {config:?}, update {n}, entry {i}: {got} vs {want} \
                         ({err} roundings of {scale})"
                    );
                }
                assert_eq!(
                    est.b_p_std.map(f32::to_bits),
                    Some(crosstrack_fpu::sqrtf(st.covariance[2]).to_bits())
                );
            }
        }
        assert!(
            adapted > 10_000 && tracked > 1_000 && refused > 1_000 && worst > 1.0,
            "worst: {worst:.2} roundings; {adapted} adapted, {tracked} tracked, {refused} refused"
        );
    }

    /// A heading "exact" to 1e-30 rad (its variance underflows to 0 in
    /// `f32`) pins the heading; the variances stay positive, the
    /// correlation inside (−1, 1), and the next updates work as usual.
    #[test]
    fn an_exact_heading_keeps_the_covariance_positive() {
        let mut r = Rls::new(RlsConfig::default()).unwrap();
        r.update(&sample(0.1, 0.0)).unwrap();
        r.update(&sample(0.1, 1e-3)).unwrap();
        let exact = IdentifierInput {
            heading: Some(Heading {
                rad: 2e-3,
                std_rad: 1e-30,
            }),
            ..sample(0.1, 0.0)
        };
        assert_eq!(r.update(&exact).unwrap().status, Status::Adapted);
        let [p11, p12, p22] = r.state().covariance;
        assert_eq!(r.theta_rad().map(f32::to_bits), Some(2e-3_f32.to_bits()));
        assert!(p11 >= f32::MIN_POSITIVE && p22 > 0.0 && p12 * p12 < p11 * p22);
        for n in 4..10_u8 {
            let est = r.update(&sample(0.1, 1e-3 * f32::from(n))).unwrap();
            assert_eq!(est.status, Status::Adapted);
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
