//! Track–terrain interaction: longitudinal slip from tractive force, and the
//! instantaneous-centre-of-rotation (ICR) parameters of skid steering.
//!
//! # Longitudinal slip
//!
//! A track that pushes with force `F` on ground that carries its share `N`
//! of the weight slips by the ratio `i = (r·ω − v)/(r·ω)`. The shear-stress /
//! shear-displacement relation of Janosi and Hanamoto, as used throughout
//! Wong's *Theory of Ground Vehicles*, gives locally
//!
//! ```text
//! F/N = μ·(1 − e^{−i/i₀})      ⇔      i = −i₀·ln(1 − |F|/(μ·N))·sign(F)
//! ```
//!
//! with `μ` the adhesion coefficient and `i₀` the slip at which the shear
//! stress develops (here a slip, not a shear length: the model is used per
//! track, not integrated along the contact patch). Slip is capped at 0.95
//! (a spinning track). The slip has the sign of `F·ω`: positive while the
//! track drives (its force along its motion, forward or in reverse),
//! negative while it brakes (the ground drags the track ahead of its
//! sprocket).
//!
//! # Slip that depends on speed and acceleration
//!
//! On a real floor the effective radius also changes with speed (the
//! treads' grousers bite less, a film of dust shears) and during
//! acceleration (the track belt stretches between sprocket and ground),
//! and not equally on both sides, so the `C_R` a robot needs at 100 mm/s is
//! not the one it needs at 20 mm/s. [`SpeedSlip`] adds to each track's
//! force slip a term linear in its tread speed `v = r·ω` and one in its
//! tread acceleration along its motion:
//!
//! ```text
//! i = sgn(ω)·i_F(F) + c_v·|v| + c_a·sgn(ω)·v̇        (capped at ±0.95)
//! ```
//!
//! with `c_v` (s/mm) and `c_a` (s²/mm) per side; all zero (the default) is
//! the force-only model. In steady straight driving with the sprocket
//! speeds equal (`ω = V/r` for a commanded `V`), the ground-speed ratio is
//!
//! ```text
//! C_R(V) = r_R·(1 − i_F,R − c_v,R·r_R·ω) / (r_L·(1 − i_F,L − c_v,L·r_L·ω))
//! ```
//!
//! ([`super::PlantConfig::c_r_at`]), so between two speeds it moves by
//! `≈ −C_R·(c_v,R − c_v,L)·ΔV/(1 − i_F)` (with `r ≈ r_L ≈ r_R`): with
//! `c_v,R − c_v,L = 1e-5 s/mm`, `−8.1e-4` from 20 to 100 mm/s, a quarter of
//! the paper's `C_R − 1 = 0.003`.
//!
//! # Skid steering
//!
//! Following Martínez, Mandow et al. (*Approximating kinematics for tracked
//! mobile robots*, IJRR 2005), the treads' instantaneous centres of rotation
//! lie at `y = ±χ·b/2` (χ ≥ 1, the ICR expansion factor: the treads skid
//! sideways in a turn, so the robot turns more slowly than `(v_R − v_L)/b`),
//! and the body's ICR lies at a longitudinal offset `x_v` (lateral skid of
//! the body, `v_y = −ω·x_v`). Turning resistance is represented by χ alone;
//! adding its longitudinal slip as well would count it twice.
//!
//! # Presets
//!
//! Approximate, for relative comparisons (values of the order Wong reports
//! for tracked vehicles): rolling resistance `f_r` (fraction of the weight),
//! adhesion `μ`, `i₀` chosen so that rolling resistance alone slips by 0.5 %
//! (concrete) to 8 % (sand), and χ from 1.1 to 1.6.

use crosstrack_core::tracks::Tracks;

/// The parameters of one kind of ground.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Terrain {
    /// Rolling (motion) resistance, fraction of the normal load (dimensionless).
    pub rolling_resistance: f32,
    /// Adhesion coefficient `μ`: the largest tractive force per normal load.
    pub adhesion: f32,
    /// Shear slip `i₀` of the exponential model (dimensionless, `> 0`).
    pub shear_slip: f32,
    /// ICR expansion factor χ (dimensionless, `>= 1`).
    pub icr_expansion: f32,
    /// Longitudinal offset of the body's ICR `x_v`, mm (positive forward).
    pub icr_offset_mm: f32,
}

/// The speed- and acceleration-dependent part of each track's slip (see
/// the [module docs](self)). The default (all zero) is the force-only
/// model.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SpeedSlip {
    /// `c_v` of each track: slip ratio added per mm/s of tread speed
    /// `|r·ω|`, s/mm.
    pub per_mm_s: Tracks<f32>,
    /// `c_a` of each track: slip ratio added per mm/s² of tread
    /// acceleration along its motion, s²/mm.
    pub per_mm_s2: Tracks<f32>,
}

impl SpeedSlip {
    /// Checks the fields.
    ///
    /// # Errors
    /// `"speed_slip"` or `"accel_slip"` when a coefficient is not finite.
    pub fn validate(&self) -> Result<(), &'static str> {
        if !self.per_mm_s.is_finite() {
            return Err("speed_slip");
        }
        if !self.per_mm_s2.is_finite() {
            return Err("accel_slip");
        }
        Ok(())
    }
}

/// A track's total slip ratio (dimensionless, capped at ±[`MAX_SLIP`]): its
/// force slip `force_slip` (already signed as `F·ω`) plus the speed term
/// `c_v·|v|` and the acceleration term `c_a·a_along`, for a tread speed `v`
/// (mm/s) and a tread acceleration along the motion `a_along` (mm/s²).
#[must_use]
pub fn total_slip(
    force_slip: f32,
    c_v: f32,
    c_a: f32,
    speed_mm_s: f32,
    accel_along_mm_s2: f32,
) -> f32 {
    let i = force_slip + c_v * libm::fabsf(speed_mm_s) + c_a * accel_along_mm_s2;
    if i.is_nan() {
        force_slip
    } else {
        i.clamp(-MAX_SLIP, MAX_SLIP)
    }
}

/// Largest slip ratio (a spinning track).
pub const MAX_SLIP: f32 = 0.95;

impl Terrain {
    /// Smooth concrete.
    pub const CONCRETE: Self = Self {
        rolling_resistance: 0.03,
        adhesion: 0.8,
        shear_slip: 0.131,
        icr_expansion: 1.1,
        icr_offset_mm: 0.0,
    };
    /// Packed soil.
    pub const PACKED_SOIL: Self = Self {
        rolling_resistance: 0.06,
        adhesion: 0.6,
        shear_slip: 0.19,
        icr_expansion: 1.3,
        icr_offset_mm: 0.0,
    };
    /// Grass.
    pub const GRASS: Self = Self {
        rolling_resistance: 0.08,
        adhesion: 0.5,
        shear_slip: 0.17,
        icr_expansion: 1.4,
        icr_offset_mm: 0.0,
    };
    /// Loose sand.
    pub const SAND: Self = Self {
        rolling_resistance: 0.12,
        adhesion: 0.4,
        shear_slip: 0.224,
        icr_expansion: 1.6,
        icr_offset_mm: 0.0,
    };

    /// The preset called `name` (`"concrete"`, `"packed_soil"`, `"grass"`,
    /// `"sand"`).
    #[must_use]
    pub fn preset(name: &str) -> Option<Self> {
        match name {
            "concrete" => Some(Self::CONCRETE),
            "packed_soil" => Some(Self::PACKED_SOIL),
            "grass" => Some(Self::GRASS),
            "sand" => Some(Self::SAND),
            _ => None,
        }
    }

    /// The preset names, for error messages.
    pub const PRESETS: [&'static str; 4] = ["concrete", "packed_soil", "grass", "sand"];

    /// Slip ratio (dimensionless, signed like `force_n`) of a track pushing
    /// with `force_n` (N) on a normal load `normal_n` (N).
    #[must_use]
    pub fn slip(&self, force_n: f32, normal_n: f32) -> f32 {
        let x = libm::fabsf(force_n) / (self.adhesion * normal_n);
        let i = if x.is_nan() {
            0.0
        } else if x >= 1.0 {
            MAX_SLIP
        } else if x < 0.05 {
            // −ln(1 − x) by its series (rolling resistance is here, every
            // step): the next term, x⁶/6, is below 3e-9 of the result.
            self.shear_slip * x * (1.0 + x * (0.5 + x * (1.0 / 3.0 + x * (0.25 + x * 0.2))))
        } else {
            (-self.shear_slip * libm::log1pf(-x)).min(MAX_SLIP)
        };
        if force_n < 0.0 { -i } else { i }
    }

    /// Checks the fields.
    ///
    /// # Errors
    /// The name of the first field that is not physical.
    pub fn validate(&self) -> Result<(), &'static str> {
        let pos = |x: f32| x.is_finite() && x > 0.0;
        if !(self.rolling_resistance.is_finite() && self.rolling_resistance >= 0.0) {
            return Err("rolling_resistance");
        }
        if !pos(self.adhesion) || self.rolling_resistance >= self.adhesion {
            return Err("adhesion");
        }
        if !pos(self.shear_slip) {
            return Err("shear_slip");
        }
        if !(self.icr_expansion.is_finite() && self.icr_expansion >= 1.0) {
            return Err("icr_expansion");
        }
        if !self.icr_offset_mm.is_finite() {
            return Err("icr_offset_mm");
        }
        Ok(())
    }
}

impl Default for Terrain {
    fn default() -> Self {
        Self::CONCRETE
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_slip_as_documented_under_rolling_resistance() {
        for (t, expected) in [
            (Terrain::CONCRETE, 0.005),
            (Terrain::PACKED_SOIL, 0.02),
            (Terrain::GRASS, 0.03),
            (Terrain::SAND, 0.08),
        ] {
            t.validate().unwrap();
            let n = 1557.5;
            let i = t.slip(t.rolling_resistance * n, n);
            assert!((i - expected).abs() < 0.1 * expected, "{t:?}: {i}");
        }
    }

    #[test]
    fn slip_is_odd_monotone_and_capped() {
        let t = Terrain::CONCRETE;
        assert!(t.slip(0.0, 1000.0).abs() < f32::EPSILON);
        assert!((t.slip(-100.0, 1000.0) + t.slip(100.0, 1000.0)).abs() < 1e-7);
        assert!(t.slip(200.0, 1000.0) > t.slip(100.0, 1000.0));
        assert!((t.slip(1e6, 1000.0) - MAX_SLIP).abs() < f32::EPSILON);
        assert!(t.slip(f32::NAN, 1000.0).abs() < f32::EPSILON);
        // The series and the logarithm agree where they meet.
        let n = 1000.0 / 0.8;
        let below = t.slip(0.0499_9999 * 0.8 * n, n);
        let above = t.slip(0.05 * 0.8 * n, n);
        assert!((below - above).abs() < 1e-6 * above, "{below} {above}");
        assert_eq!(Terrain::preset("sand"), Some(Terrain::SAND));
        assert_eq!(Terrain::preset("ice"), None);
    }
}
