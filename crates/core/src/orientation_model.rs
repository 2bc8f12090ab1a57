//! The simple orientation model (paper Eqs. 8–12) and the calibration math.
//!
//! With the cross-coupled loop in steady state (`ω_L/ω_R = C_R/C_L`), the
//! heading rate of a robot driven straight is proportional to the sum of the
//! track commands:
//!
//! ```text
//! θ̇ = B_p·u
//! B_p = (1 − c·ρ) / (1 + c·κ)          c = C_R/C_L,  κ = K_R/K_L,  ρ = r_L/r_R
//! u   = (R_L + R_R)·r·K_R / b          rad/s
//! ```
//!
//! (Eq. 8; from Eq. 4, `θ̇ = (V_R − V_L)/b` and `V_i = r_i·ω_i`.) Units:
//! `R` in mm/s, nominal radius `r` and gauge `b` in mm, `K` in rad/s per mm/s,
//! so `u` is in rad/s and `B_p` is dimensionless.
//!
//! # Calibration, and the slip in the paper's Eq. 9
//!
//! Eq. 9 sets `r_L = r_R` and so writes `B_p` as a function of `C_R` alone;
//! solving it for `C_R` returns the gain that *would produce* the observed
//! drift on a robot with equal wheels, which is `ρ`, the reciprocal of the
//! gain that cancels it. The correct procedure (math.md §3), implemented by
//! [`OrientationModel::calibrate`]:
//!
//! 1. identify `B_p` while known gains `c⁰ = C_R⁰/C_L⁰` are in force;
//! 2. solve the general Eq. 8 for the radius ratio:
//!    `ρ = (1 − B_p·(1 + κ·c⁰)) / c⁰`;
//! 3. apply `C_R = C_L/ρ = C_L·r_R/r_L` (Eqs. 11, 12), which makes
//!    `B_p = 0`: no drift.
//!
//! With the paper's numbers (`c⁰ = 1`, `κ = 0.98`, `C_R = 1.003`) the drift is
//! `B_p ≈ 1.51e-3`; Eq. 9 inverted would give `C_R ≈ 0.997` and double the
//! error instead of cancelling it.
//!
//! `u` uses the nominal radius `r` where Eq. 8 has the unknown `r_R`, so the
//! identified `B_p` carries a factor `r_R/r`; the resulting error in `ρ` is
//! `|B_p|·|r_R/r − 1|·(1 + κc⁰)/c⁰`, about 1e-5 of `ρ` for a 1 % radius
//! error — far below the estimate's noise, and the scale `r_R/r` is not
//! observable from heading alone anyway.

use crate::cross_coupling::Compensation;
use crate::error::{Error, Result};
use crate::num::{finite_input, positive_param};
use crate::tracks::Tracks;

/// `B_p = (1 − c·ρ)/(1 + c·κ)` (Eq. 8), dimensionless, for compensation
/// ratio `c = C_R/C_L`, drive-gain ratio `κ = K_R/K_L` and radius ratio
/// `ρ = r_L/r_R`.
#[must_use]
pub fn b_p(c: f32, kappa: f32, rho: f32) -> f32 {
    (1.0 - c * rho) / (1.0 + c * kappa)
}

/// The radius ratio `ρ = r_L/r_R` implied by a drift `B_p` observed while
/// compensation ratio `c⁰` was in force: `ρ = (1 − B_p·(1 + κ·c⁰))/c⁰`.
///
/// # Errors
/// [`Error::InvalidInput`] (`b_p`) if the result is not a positive finite
/// ratio (no physical wheel pair drifts that fast).
pub fn rho_from_b_p(b_p: f32, c0: f32, kappa: f32) -> Result<f32> {
    let rho = (1.0 - b_p * (1.0 + kappa * c0)) / c0;
    if rho.is_finite() && rho > 0.0 {
        Ok(rho)
    } else {
        Err(Error::InvalidInput("b_p"))
    }
}

/// The compensating gain of Eq. 12, `C_R = C_L/ρ = C_L·r_R/r_L`.
#[must_use]
pub fn compensating_c_r(c_l: f32, rho: f32) -> f32 {
    c_l / rho
}

/// The robot constants the model needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrientationModel {
    /// Left drive-loop DC gain `K_L`, rad/s per mm/s, `> 0`.
    pub k_l: f32,
    /// Right drive-loop DC gain `K_R`, rad/s per mm/s, `> 0`.
    pub k_r: f32,
    /// Nominal effective sprocket radius `r`, mm, `> 0`.
    pub nominal_radius_mm: f32,
    /// Gauge `b`, the distance between the track centre lines, mm, `> 0`.
    pub gauge_mm: f32,
}

impl OrientationModel {
    /// The paper's ANDROS: `K_L = 7.608e-3`, `K_R = 7.458e-3` rad/s per mm/s,
    /// `r = 146` mm, and an assumed gauge of 600 mm (the paper does not give
    /// it; the vehicle is 723.9 mm wide).
    pub const PAPER: Self = Self {
        k_l: 7.608e-3,
        k_r: 7.458e-3,
        nominal_radius_mm: 146.0,
        gauge_mm: 600.0,
    };

    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the first field that is not a
    /// positive finite number.
    pub fn validate(&self) -> Result<()> {
        positive_param(self.k_l, "k_l")?;
        positive_param(self.k_r, "k_r")?;
        positive_param(self.nominal_radius_mm, "nominal_radius_mm")?;
        positive_param(self.gauge_mm, "gauge_mm")?;
        Ok(())
    }

    /// `κ = K_R/K_L`, dimensionless (0.98 for the paper's robot).
    #[must_use]
    pub fn kappa(&self) -> f32 {
        self.k_r / self.k_l
    }

    /// The model input `u = (R_L + R_R)·r·K_R/b`, rad/s, for references in
    /// mm/s.
    #[must_use]
    pub fn input_rad_s(&self, reference: Tracks<f32>) -> f32 {
        reference.sum() * self.nominal_radius_mm * self.k_r / self.gauge_mm
    }

    /// The model input from *measured* track speeds `v` (mm/s, encoder speeds
    /// at the nominal radius): `u = (v_L/K_L + v_R/K_R)·K_R/b`, rad/s.
    ///
    /// In the cross-coupled steady state `ω_L/K_L + ω_R/K_R = R_L + R_R`
    /// (Eqs. 4–5), so this equals [`OrientationModel::input_rad_s`] of the
    /// reference when the drive loops reach exactly `K·u`. When they do not
    /// (a proportional velocity loop droops under load), the reference-based
    /// input over-states the speed and biases the identified `B_p` low by the
    /// droop; the measured input does not.
    #[must_use]
    pub fn input_from_speeds_rad_s(&self, measured: Tracks<f32>) -> f32 {
        (measured.left / self.k_l + measured.right / self.k_r) * self.k_r / self.gauge_mm
    }

    /// `B_p` (dimensionless) for the gains in force and a radius ratio
    /// `ρ = r_L/r_R`.
    #[must_use]
    pub fn b_p(&self, compensation: Compensation, rho: f32) -> f32 {
        b_p(compensation.ratio(), self.kappa(), rho)
    }

    /// Predicted heading rate `θ̇ = B_p·u`, rad/s (positive counter-clockwise),
    /// for a straight reference in mm/s.
    #[must_use]
    pub fn heading_rate(
        &self,
        compensation: Compensation,
        rho: f32,
        reference: Tracks<f32>,
    ) -> f32 {
        self.b_p(compensation, rho) * self.input_rad_s(reference)
    }

    /// The calibration implied by an identified drift `b_p` (with standard
    /// deviation `b_p_std`, if known) observed while `in_force` was applied.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] (`b_p` or `b_p_std`) for a non-finite value,
    /// a negative standard deviation or one too large to propagate, or a
    /// drift that implies no positive radius ratio.
    pub fn calibrate(
        &self,
        b_p: f32,
        b_p_std: Option<f32>,
        in_force: Compensation,
    ) -> Result<Calibration> {
        finite_input(b_p, "b_p")?;
        if b_p_std.is_some_and(|s| !(s.is_finite() && s >= 0.0)) {
            return Err(Error::InvalidInput("b_p_std"));
        }
        let c0 = in_force.ratio();
        let kappa = self.kappa();
        let rho = rho_from_b_p(b_p, c0, kappa)?;
        let c_l = in_force.c_l();
        let compensation = Compensation::new(c_l, compensating_c_r(c_l, rho))
            .map_err(|_| Error::InvalidInput("b_p"))?;
        // dC_R/dB_p = C_L·(1 + κ·c⁰)/(c⁰·ρ²), first-order propagation.
        let gain = c_l * (1.0 + kappa * c0) / (c0 * rho * rho);
        let c_r_std = b_p_std.map(|s| gain * s);
        if c_r_std.is_some_and(|s| !s.is_finite()) {
            return Err(Error::InvalidInput("b_p_std"));
        }
        Ok(Calibration {
            compensation,
            rho,
            c_r_std,
            b_p,
            in_force,
            gauge_mm: None,
            gauge_std_mm: None,
        })
    }
}

impl Default for OrientationModel {
    fn default() -> Self {
        Self::PAPER
    }
}

/// The result of an identification, ready to apply.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Calibration {
    /// The compensating gains: `C_L` as in force during identification and
    /// `C_R = C_L/ρ`.
    pub compensation: Compensation,
    /// Identified radius ratio `ρ = r_L/r_R`, dimensionless.
    pub rho: f32,
    /// Standard deviation of `C_R` propagated from the identifier's own
    /// estimate of its spread, when it has one (dimensionless).
    pub c_r_std: Option<f32>,
    /// The identified drift `B_p` (dimensionless).
    pub b_p: f32,
    /// The gains that were in force while `B_p` was identified.
    pub in_force: Compensation,
    /// The effective gauge, mm, when the identification estimated it (the
    /// joint estimator, [`crate::track_geometry`]); `None` when only `B_p`
    /// was identified and the nominal gauge stands.
    pub gauge_mm: Option<f32>,
    /// Standard deviation of `gauge_mm`, mm.
    pub gauge_std_mm: Option<f32>,
}

impl Calibration {
    /// The identified `C_R`.
    #[must_use]
    pub fn c_r(&self) -> f32 {
        self.compensation.c_r()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `ρ = (1 − B_p·(1 + κ·c⁰))/c⁰` must be strictly positive: a drift that
    /// makes it exactly zero is refused.
    #[test]
    fn a_zero_radius_ratio_is_refused() {
        assert_eq!(rho_from_b_p(0.5, 1.0, 1.0), Err(Error::InvalidInput("b_p")));
        assert_eq!(
            rho_from_b_p(0.25, 1.0, 1.0).map(f32::to_bits),
            Ok(0.5_f32.to_bits())
        );
    }

    /// The spread of `C_R` is the first-order propagation of the spread of
    /// `B_p`: it matches a central difference of `C_R(B_p)`.
    #[test]
    fn c_r_std_is_the_derivative_times_the_b_p_std() {
        let m = OrientationModel::PAPER;
        let in_force = Compensation::with_c_r(1.01).unwrap();
        let (b_p, h, s) = (2e-2_f32, 1e-3_f32, 1e-4_f32);
        let c_r = |b: f32| f64::from(m.calibrate(b, None, in_force).unwrap().c_r());
        let slope = (c_r(b_p + h) - c_r(b_p - h)) / f64::from(2.0 * h);
        let std = m
            .calibrate(b_p, Some(s), in_force)
            .unwrap()
            .c_r_std
            .unwrap();
        let expected = slope * f64::from(s);
        assert!(
            (f64::from(std) / expected - 1.0).abs() < 1e-3,
            "{std} vs {expected}"
        );
    }

    #[test]
    fn paper_numbers() {
        let m = OrientationModel::PAPER;
        assert!((m.kappa() - 0.980_284).abs() < 1e-5);
        let rho = 1.0 / 1.003;
        let bp = m.b_p(Compensation::UNITY, rho);
        assert!((bp - 1.5106e-3).abs() < 2e-6, "{bp}");
        let cal = m.calibrate(bp, Some(1e-4), Compensation::UNITY).unwrap();
        assert!((cal.c_r() - 1.003).abs() < 1e-5);
        // std(C_R) ≈ (1 + κ)·std(B_p) (math.md §5)
        assert!((cal.c_r_std.unwrap() - 1.98e-4).abs() < 2e-6);
        // The slip: inverting Eq. 9 would give ρ, the reciprocal.
        let eq9_c_r = (1.0 - bp) / (1.0 + m.kappa() * bp);
        assert!((eq9_c_r - rho).abs() < 1e-5);
    }

    #[test]
    fn applied_gain_cancels_drift_for_any_gains_in_force() {
        let m = OrientationModel::PAPER;
        for &c0 in &[0.9_f32, 1.0, 1.002, 1.1] {
            for &rho in &[0.98_f32, 0.997, 1.0, 1.01] {
                let in_force = Compensation::with_c_r(c0).unwrap();
                let cal = m.calibrate(m.b_p(in_force, rho), None, in_force).unwrap();
                assert!(
                    m.b_p(cal.compensation, rho).abs() < 1e-6,
                    "c0 {c0} rho {rho}"
                );
            }
        }
    }

    #[test]
    fn input_units() {
        // 100 mm/s on both tracks: u = 200·146·7.458e-3/600 rad/s
        let u = OrientationModel::PAPER.input_rad_s(Tracks::both(100.0));
        assert!((u - 0.362_95).abs() < 1e-4);
    }

    #[test]
    fn measured_input_equals_reference_input_in_the_ideal_steady_state() {
        let m = OrientationModel::PAPER;
        let reference = Tracks::both(20.0);
        // Ideal drive loops under cross-coupling with C_R = 1.003 (Eqs. 4, 5).
        let (c, sum) = (1.003_f32, reference.sum());
        let den = m.k_l + m.k_r * c;
        let omega = Tracks::new(c * sum * m.k_l * m.k_r / den, sum * m.k_l * m.k_r / den);
        let measured = omega.scale(m.nominal_radius_mm);
        let (a, b) = (
            m.input_rad_s(reference),
            m.input_from_speeds_rad_s(measured),
        );
        assert!((a - b).abs() < 1e-6 * a, "{a} vs {b}");
    }

    #[test]
    fn bad_inputs_are_rejected() {
        let m = OrientationModel::PAPER;
        assert_eq!(
            m.calibrate(f32::NAN, None, Compensation::UNITY),
            Err(Error::InvalidInput("b_p"))
        );
        assert_eq!(
            m.calibrate(0.9, None, Compensation::UNITY),
            Err(Error::InvalidInput("b_p"))
        );
        assert_eq!(
            m.calibrate(0.0, Some(-1.0), Compensation::UNITY),
            Err(Error::InvalidInput("b_p_std"))
        );
        let mut bad = m;
        bad.gauge_mm = 0.0;
        assert_eq!(bad.validate(), Err(Error::InvalidParameter("gauge_mm")));
    }
}
