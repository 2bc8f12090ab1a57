//! Whether the wall the sonars looked at was straight enough for the
//! accuracy asked of the identification.
//!
//! # Why the wall matters
//!
//! The twin sonars measure the heading relative to the *local wall
//! tangent*: `r = ψ − α(x)`, with `α(x)` the wall's direction at the
//! distance `x` along it (the chord direction under the 840 mm baseline).
//! Driving along the wall with a radius-ratio error, `ψ` drifts linearly
//! with the distance, `ψ = ψ₀ + k·x`, `k = 2h/b_n`. A wall of constant
//! curvature `1/R` (or any sag: an offset `4·s·x(L − x)/L²` has
//! `α' = −8s/L²`) has a tangent **linear** in `x` too, so along it the
//! identifier measures `k − α'` and
//!
//! ```text
//! C_R error = −b·α'          (b the effective gauge, mm; α' in 1/mm)
//! ```
//!
//! for a wall on the robot's left (the opposite sign on its right). On the
//! paper's robot 0.9 mm of sag over the 1.3 m driven (`R ≈ 235 m`) is as
//! large as the whole `C_R − 1 = 0.003`. No residual test on a run along
//! the wall can see it: it is the same signal. What such a run *can* see is
//! a shape that is not of that form — kinks, waves, roughness beyond the
//! noise model — as innovations larger than the filter expects
//! ([`along`]).
//!
//! The out-and-back protocol ([`crate::out_and_back`]) cancels `α` in each
//! heading closure and measures the wall's profile from the sum of the two
//! legs; from it [`crate::out_and_back::OutAndBack::wall_check`] bounds what
//! the cancellation leaves.
//!
//! # The verdict
//!
//! [`WallCheck::flagged`] is `true` when the wall may have moved `C_R` by
//! more than the accuracy asked for: the supervisor then refuses the
//! calibration ([`crate::supervisor::Refusal::WallNotStraight`]) instead of
//! storing a wrong `C_R`.

/// The verdict of a wall check.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallCheck {
    /// `true`: the wall is not straight enough for the accuracy asked; no
    /// calibration should be stored from this identification.
    pub flagged: bool,
    /// Bound on `|C_R error|` the wall's shape can have caused
    /// (dimensionless), when the protocol measures the shape (out and back);
    /// `None` along the wall, where a curvature cannot be seen.
    pub bias_bound_c_r: Option<f32>,
    /// What the bound was compared with: the accuracy asked for
    /// (dimensionless `C_R`).
    pub tolerance_c_r: f32,
    /// The wall's mean curvature `α'` measured from the profile, 1/mm
    /// (positive: turning counter-clockwise along the outbound direction);
    /// `None` along the wall.
    pub curvature_per_mm: Option<f32>,
    /// The sag that curvature gives over the span measured, mm
    /// (`|α'|·span²/8`); `None` along the wall.
    pub sag_mm: Option<f32>,
    /// Mean normalised square of the residuals the test judged (1 when the
    /// noise model is right).
    pub residual_nis: f32,
    /// What the residual mean square was compared with.
    pub residual_limit: f32,
    /// Observations the test used (heading updates along the wall,
    /// closures out and back).
    pub samples: u32,
}

/// How many standard deviations of its sampling spread the mean normalised
/// innovation square may exceed 1 before the residuals are called
/// structure (a one-sided test: about 3e-7 of false alarms for Gaussian
/// innovations).
pub const RESIDUAL_SIGMAS: f32 = 5.0;

/// The limit of a mean of `n` normalised squares of Gaussian residuals
/// (each `χ²(1)`: mean 1, variance 2): `1 + RESIDUAL_SIGMAS·√(2/n)`;
/// infinite for `n = 0`.
#[must_use]
pub fn residual_limit(n: u32) -> f32 {
    if n == 0 {
        return f32::INFINITY;
    }
    #[allow(clippy::cast_precision_loss)]
    let n = n as f32;
    1.0 + RESIDUAL_SIGMAS * libm::sqrtf(2.0 / n)
}

/// The check a run *along* the wall allows: its innovations' mean
/// normalised square `nis_mean` over `updates` heading updates against
/// [`residual_limit`]. Kinks and waves show; a constant curvature does not
/// (the module docs), so the bias is not bounded.
#[must_use]
pub fn along(nis_mean: f32, updates: u32, tolerance_c_r: f32) -> WallCheck {
    let limit = residual_limit(updates);
    WallCheck {
        // NaN (no update) is not a flag: nothing was seen.
        flagged: nis_mean > limit,
        bias_bound_c_r: None,
        tolerance_c_r,
        curvature_per_mm: None,
        sag_mm: None,
        residual_nis: nis_mean,
        residual_limit: limit,
        samples: updates,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_limit_shrinks_as_the_square_root_of_the_samples() {
        assert!(residual_limit(0).is_infinite());
        assert!((residual_limit(200) - 1.5).abs() < 1e-6);
        assert!((residual_limit(800) - 1.25).abs() < 1e-6);
    }

    #[test]
    fn along_the_wall_only_excess_residuals_flag() {
        assert!(!along(1.1, 800, 1e-4).flagged);
        assert!(along(1.3, 800, 1e-4).flagged);
        assert!(!along(f32::NAN, 0, 1e-4).flagged);
        assert_eq!(along(1.0, 10, 1e-4).bias_bound_c_r, None);
    }
}
