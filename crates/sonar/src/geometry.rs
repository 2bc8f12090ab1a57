//! Twin-sonar geometry: heading and wall distance from two beam ranges, the
//! exact propagation of a range through the robot's motion, and the noise of
//! both (paper §4.4, Fig. 9; math.md §8).
//!
//! # Frames and conventions
//!
//! The body frame has `x` forward and `y` to the left; its origin, the
//! *body centre*, is the point whose speed odometry reports (the midpoint
//! between the track centre lines), so that [`Motion`] applies to it. The
//! heading `θ` is the angle from the wall's direction to the body's `x` axis,
//! **positive counter-clockwise** (the core's convention), in rad.
//!
//! The two sensors are mounted on the side facing the wall, `L`
//! ([`Mounting::baseline_mm`]) apart along the body, both beams
//! perpendicular to the body:
//!
//! ```text
//!   ══════════════════════════════════════════  wall (left side)
//!          ▲ r_R                  ▲ r_F          beams ⟂ body
//!          │                      │
//!        [REAR]──────── L ──────[FRONT]   ← y_s from the centre line
//!          ·    x_R      ·(x_m)      x_F
//!     ─────·───────────────+──────────────▶ x (forward)
//!                       centre
//! ```
//!
//! with `x_F = x_m + L/2`, `x_R = x_m − L/2` ([`Mounting::longitudinal_offset_mm`]
//! is `x_m`, the pair's midpoint ahead of the body centre) and `y_s`
//! ([`Mounting::lateral_offset_mm`]) the distance of the transducer faces
//! from the centre line, toward the wall. A wall on the right is the mirror
//! image of a wall on the left, and mirroring turns `θ` into `−θ`. So every
//! formula below is written with the *toward-wall angle*
//!
//! ```text
//! φ = s·θ,   s = +1 for WallSide::Left, −1 for WallSide::Right
//! ```
//!
//! which is positive when the front is turned toward the wall: turning toward
//! a wall on the left is counter-clockwise (`θ > 0`), toward a wall on the
//! right clockwise (`θ < 0`).
//!
//! # Heading and distance (exact, straight wall)
//!
//! Let `h` be the perpendicular distance from the body centre to the wall.
//! Sensor `i` at `(x_i, y_s)` is at the perpendicular distance
//! `d_i = h − x_i·sin φ − y_s·cos φ`; its beam meets the wall at the angle
//! `φ` to the wall's normal, so the range it measures *along the beam* is
//!
//! ```text
//! (B1)  r_i = d_i / cos φ = (h − x_i·sin φ)/cos φ − y_s
//! ```
//!
//! The difference of the two is independent of `h`, `y_s` and `x_m`:
//!
//! ```text
//! (B2)  r_R − r_F = (x_F − x_R)·tan φ = L·tan φ   ⇒   φ = atan((r_R − r_F)/L)
//! ```
//!
//! and the mean `r̄ = (r_F + r_R)/2` gives the perpendicular distance of the
//! midpoint between the transducers, `d_mid = r̄·cos φ`, and of the body
//! centre
//!
//! ```text
//! (B3)  h = (r̄ + y_s)·cos φ + x_m·sin φ
//! ```
//!
//! **Why not `asin`.** math.md writes `θ = asin((d_rear − d_front)/L)`; that
//! is exact for the *perpendicular* distances `d_i` (`d_R − d_F = L·sin φ`).
//! A sonar measures along its beam, `r_i = d_i/cos φ`, and then the exact form
//! is `atan` (B2). Applying `asin` to beam ranges gives
//! `asin(tan φ) = φ + φ³/2 + …`: 0.02° too much at 5°, 0.16° at 10° —
//! beyond the paper's 0.1° accuracy. (Caveat: a wide-beam sonar facing a
//! smooth wall at a small angle may return its first echo from the foot of
//! the perpendicular, i.e. measure `d_i`; for such a sensor `asin` would be
//! right. The two models agree to second order, `r − d ≈ d·φ²/2`; this crate
//! models the beam range, as the hal's [`Echo::Range`] documents.)
//!
//! [`Echo::Range`]: crosstrack_hal::orientation::Echo::Range
//!
//! # Motion between two pings
//!
//! The sensors fire alternately, so the two ranges of a pair are taken at
//! different instants. With the body moving at `v` (mm/s, forward) and
//! turning at `ω` (rad/s, CCW), `φ̇ = s·ω` and `ḣ = −v·sin φ` (moving forward
//! with the front turned toward the wall closes the distance). Differentiating
//! (B1):
//!
//! ```text
//! (B4)  ṙ_i = −v·tan φ + φ̇·((r_i + y_s)·tan φ − x_i)
//! ```
//!
//! — equivalently, the sensor's perpendicular distance changes at
//! `ḋ_i = −v·sin φ − φ̇·(x_i·cos φ − y_s·sin φ)`: the `v·sin θ ± ω·x_i·cos θ`
//! of the brief, with the signs fixed by these conventions, plus the small
//! lateral-offset term. Rather than integrating (B4) with a step, a range is
//! propagated *exactly* for constant `(v, ω)` over the step `τ`: invert (B1)
//! for `h₀ = (r_i + y_s)·cos φ₀ + x_i·sin φ₀`, move the body along its arc,
//!
//! ```text
//! (B5)  φ₁ = φ₀ + s·ω·τ,   h₁ = h₀ − v·τ·sinc(s·ω·τ/2)·sin(φ₀ + s·ω·τ/2)
//! ```
//!
//! and apply (B1) again. The only approximation is `φ₀`, which comes from the
//! current heading estimate; the result depends on it weakly
//! (`∂r₁/∂φ₀ ≈ −v·τ/cos²φ`: 0.08 mm for a 0.01 rad error at 100 mm/s over
//! 80 ms). [`Mounting::propagate_range_mm`] is this propagation.
//!
//! # Noise (first order, exact derivatives)
//!
//! From (B2), `θ = s·atan(Δ/L)` with `Δ = r_R − r_F`, and
//! `dθ/dΔ = s·L/(L² + Δ²) = s·cos²φ/L`. With independent range errors of
//! variances `σ_F²`, `σ_R²` (mm²):
//!
//! ```text
//! (B6)  σ_θ = cos²φ·√(σ_F² + σ_R²)/L        (= √2·σ_r·cos²φ/L for equal σ_r)
//! ```
//!
//! At the paper's `L = 840 mm` and `φ = 0`, a heading std of 0.1°
//! (1.745e-3 rad) means `σ_r = 1.037 mm` per range (math.md's "0.1° ≈ 1.5 mm
//! of range difference" is `σ_Δ = √2·σ_r`); see
//! [`Mounting::range_std_for_heading_std_mm`]. The older range of a pair also
//! carries the error of its propagation over the pair's span `τ`, from the
//! odometry errors `σ_v` (mm/s) and `σ_ω` (rad/s), by (B4):
//!
//! ```text
//! (B7)  σ_old² = σ_r² + τ²·(tan²φ·σ_v² + ((r_old + y_s)·tan φ − x_old)²·σ_ω²),   σ_new² = σ_r²
//! ```
//!
//! For the wall distance (B3), with `∂h/∂φ = x_m·cos φ − (r̄ + y_s)·sin φ`:
//!
//! ```text
//! (B8)  ∂h/∂r_F = cos φ/2 − (∂h/∂φ)·cos²φ/L,   ∂h/∂r_R = cos φ/2 + (∂h/∂φ)·cos²φ/L
//!       σ_h² = (∂h/∂r_F)²·σ_F² + (∂h/∂r_R)²·σ_R²
//! ```
//!
//! # Evaluation without trigonometry
//!
//! The estimator evaluates all of the above without `sin`, `cos` or `tan`
//! (which `libm` computes in `f64`, soft double on a single-precision FPU):
//! a pair's `φ = atan(t)`, `t = (r_R − r_F)/L`, has `tan φ = t`,
//! `cos φ = 1/√(1 + t²)` and `sin φ = t·cos φ`, which give (B3), (B6)–(B8)
//! directly; the other end of a propagation, `φ₀ = φ₁ − δ`, follows from the
//! angle-addition formulas, and (B5)'s
//! `sinc(δ/2)·sin(φ₀ + δ/2) = sin φ₀·(sin δ/δ) + cos φ₀·(1 − cos δ)/δ`, with
//! `sin δ/δ` and `(1 − cos δ)/δ` from their series (`crate::angle`). Only
//! the heading itself goes through `atan2f` (pure `f32` in `libm`). The
//! public functions that take an arbitrary heading
//! ([`Mounting::beam_ranges_mm`], [`Mounting::propagate_range_mm`],
//! [`Mounting::stds`], [`Mounting::propagation_var_mm2`]) still call
//! `libm::sincosf`/`tanf` for it; the estimator does not use them.

use crosstrack_hal::orientation::SonarId;

use crate::angle::{SinCos, Turn};
use crate::config::{ConfigError, Motion};
use crate::num::within;

/// Largest `|φ|` (rad) through which a range is propagated: beyond about 80°
/// the beams run nearly parallel to the wall and (B1) is meaningless.
const MAX_PROPAGATION_RAD: f32 = 1.4;

/// Largest magnitude of any length in a [`Mounting`], mm (100 m).
pub const MAX_LENGTH_MM: f32 = 1e5;

/// Which side of the robot the wall is on (the sensors face it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum WallSide {
    /// The wall is on the robot's left: turning toward it is counter-clockwise
    /// (`θ > 0`). The paper's Fig. 9 arrangement.
    #[default]
    Left,
    /// The wall is on the robot's right: turning toward it is clockwise
    /// (`θ < 0`).
    Right,
}

impl WallSide {
    /// `s` (dimensionless): `+1` for [`WallSide::Left`], `−1` for
    /// [`WallSide::Right`]; the toward-wall angle is `φ = s·θ`.
    #[must_use]
    pub const fn sign(self) -> f32 {
        match self {
            Self::Left => 1.0,
            Self::Right => -1.0,
        }
    }
}

/// Where the two sensors sit on the body (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mounting {
    /// `L`: distance between the two sensors along the body, mm, in
    /// `[1, 1e5]` (840 on the paper's robot).
    pub baseline_mm: f32,
    /// The side the wall (and the beams) are on.
    pub wall_side: WallSide,
    /// `y_s`: distance of the transducer faces from the body's centre line,
    /// toward the wall, mm, `|y_s| <= 1e5`. With it the wall distance is
    /// reported for the body centre rather than for the sensors.
    pub lateral_offset_mm: f32,
    /// `x_m`: distance of the pair's midpoint ahead of the body centre, mm,
    /// `|x_m| <= 1e5` (negative when the pair is centred behind it).
    pub longitudinal_offset_mm: f32,
}

impl Mounting {
    /// The paper's pair: 840 mm apart, wall on the left, centred on the body
    /// centre, transducer faces on the centre line (offsets 0 mm), so the
    /// wall distance is that of the sensors.
    pub const PAPER: Self = Self {
        baseline_mm: 840.0,
        wall_side: WallSide::Left,
        lateral_offset_mm: 0.0,
        longitudinal_offset_mm: 0.0,
    };

    /// Checks every field.
    ///
    /// # Errors
    /// [`ConfigError::InvalidParameter`] naming the first field that is NaN,
    /// infinite or out of its documented range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if !within(self.baseline_mm, 1.0, MAX_LENGTH_MM) {
            return Err(ConfigError::InvalidParameter("mounting.baseline_mm"));
        }
        if !within(self.lateral_offset_mm, -MAX_LENGTH_MM, MAX_LENGTH_MM) {
            return Err(ConfigError::InvalidParameter("mounting.lateral_offset_mm"));
        }
        if !within(self.longitudinal_offset_mm, -MAX_LENGTH_MM, MAX_LENGTH_MM) {
            return Err(ConfigError::InvalidParameter(
                "mounting.longitudinal_offset_mm",
            ));
        }
        Ok(())
    }

    /// `x_i`: a sensor's position ahead of the body centre, mm
    /// (`x_m ± L/2`).
    #[must_use]
    pub const fn sensor_x_mm(&self, sensor: SonarId) -> f32 {
        let half = 0.5 * self.baseline_mm;
        match sensor {
            SonarId::Front => self.longitudinal_offset_mm + half,
            SonarId::Rear => self.longitudinal_offset_mm - half,
        }
    }

    /// The heading `θ` relative to the wall, rad, positive CCW, from two beam
    /// ranges (mm) taken at the same instant: `s·atan((r_R − r_F)/L)` (B2).
    /// Any finite input gives a heading in `(−π/2, π/2)`; NaN gives NaN.
    #[must_use]
    pub fn heading_rad(&self, front_mm: f32, rear_mm: f32) -> f32 {
        self.wall_side.sign() * self.phi(front_mm, rear_mm)
    }

    /// The perpendicular distance of the body centre from the wall, mm, from
    /// two beam ranges (mm) taken at the same instant (B3).
    #[must_use]
    pub fn wall_distance_mm(&self, front_mm: f32, rear_mm: f32) -> f32 {
        let sc = SinCos::of_slope(self.slope(front_mm, rear_mm));
        self.centre_distance(0.5 * (front_mm + rear_mm), sc)
    }

    /// The perpendicular distance of the midpoint between the transducers
    /// from the wall, mm: `mean(r)·cos θ`, from two beam ranges (mm).
    #[must_use]
    pub fn midpoint_distance_mm(&self, front_mm: f32, rear_mm: f32) -> f32 {
        let sc = SinCos::of_slope(self.slope(front_mm, rear_mm));
        0.5 * (front_mm + rear_mm) * sc.cos
    }

    /// The inverse of [`Mounting::heading_rad`] and
    /// [`Mounting::wall_distance_mm`]: the beam ranges `(front, rear)`, mm,
    /// that a straight wall at `wall_distance_mm` (mm, from the body centre)
    /// returns at heading `heading_rad` (rad, CCW) (B1). `None` when a beam
    /// misses the wall (`|θ| >= π/2`) or a range would not be positive and
    /// finite. For simulators and tests.
    #[must_use]
    pub fn beam_ranges_mm(&self, heading_rad: f32, wall_distance_mm: f32) -> Option<(f32, f32)> {
        let phi = self.wall_side.sign() * heading_rad;
        let (s, c) = libm::sincosf(phi);
        if c.is_nan() || c <= 1e-6 {
            return None;
        }
        let range = |sensor| {
            let r = (wall_distance_mm - self.sensor_x_mm(sensor) * s) / c - self.lateral_offset_mm;
            (r.is_finite() && r > 0.0).then_some(r)
        };
        Some((range(SonarId::Front)?, range(SonarId::Rear)?))
    }

    /// `sensor`'s beam range `range_mm` (mm), taken at heading `heading_rad`
    /// (rad, CCW), carried `dt_s` seconds forward (or back, when negative)
    /// through `motion` held constant (B5): exact for a straight wall. `None`
    /// when an input is not finite or the heading leaves ±1.4 rad.
    #[must_use]
    pub fn propagate_range_mm(
        &self,
        sensor: SonarId,
        range_mm: f32,
        heading_rad: f32,
        motion: Motion,
        dt_s: f32,
    ) -> Option<f32> {
        let phi0 = self.wall_side.sign() * heading_rad;
        let turn = self.turn(motion, dt_s);
        let phi1 = phi0 + turn.rad;
        if !(propagates(phi0) && propagates(phi1)) {
            return None;
        }
        let (s, c) = libm::sincosf(phi0);
        let start = SinCos { sin: s, cos: c };
        let x_i = self.sensor_x_mm(sensor);
        let travel_mm = motion.speed_mm_s * dt_s;
        self.carry(x_i, range_mm, start, start.turned(&turn), &turn, travel_mm)
    }

    /// The per-range noise `σ_r` (1-σ, mm) that gives the heading standard
    /// deviation `heading_std_rad` (rad) with the robot parallel to the wall:
    /// `σ_r = σ_θ·L/√2` (B6). 1.037 mm for 0.1° at `L = 840 mm`.
    #[must_use]
    pub fn range_std_for_heading_std_mm(&self, heading_std_rad: f32) -> f32 {
        heading_std_rad * self.baseline_mm / core::f32::consts::SQRT_2
    }

    /// The standard deviations of the heading (rad) and of the body centre's
    /// wall distance (mm) computed from ranges with independent errors of
    /// variances `front_var_mm2`, `rear_var_mm2` (mm²), at heading
    /// `heading_rad` (rad) and mean range `mean_range_mm` (mm) (B6, B8).
    #[must_use]
    pub fn stds(
        &self,
        heading_rad: f32,
        mean_range_mm: f32,
        front_var_mm2: f32,
        rear_var_mm2: f32,
    ) -> (f32, f32) {
        let (s, c) = libm::sincosf(self.wall_side.sign() * heading_rad);
        self.stds_at(
            SinCos { sin: s, cos: c },
            mean_range_mm,
            front_var_mm2,
            rear_var_mm2,
        )
    }

    /// [`Mounting::stds`] at the toward-wall angle `φ` given by its sine and
    /// cosine.
    pub(crate) fn stds_at(
        &self,
        phi: SinCos,
        mean_range_mm: f32,
        front_var_mm2: f32,
        rear_var_mm2: f32,
    ) -> (f32, f32) {
        let SinCos { sin: s, cos: c } = phi;
        let k = c * c / self.baseline_mm; // dφ/dΔ
        let std_theta = k * crosstrack_fpu::sqrtf(front_var_mm2 + rear_var_mm2);
        let dh_dphi =
            self.longitudinal_offset_mm * c - (mean_range_mm + self.lateral_offset_mm) * s;
        let dh_df = 0.5 * c - dh_dphi * k;
        let dh_dr = 0.5 * c + dh_dphi * k;
        let std_h =
            crosstrack_fpu::sqrtf(dh_df * dh_df * front_var_mm2 + dh_dr * dh_dr * rear_var_mm2);
        (std_theta, std_h)
    }

    /// The variance (mm²) that propagating `sensor`'s range `range_mm` (mm)
    /// over `dt_s` (s) at heading `heading_rad` (rad) adds, for odometry
    /// errors `speed_std_mm_s` (mm/s) and `yaw_rate_std_rad_s` (rad/s) (B7).
    #[must_use]
    pub fn propagation_var_mm2(
        &self,
        sensor: SonarId,
        range_mm: f32,
        heading_rad: f32,
        dt_s: f32,
        speed_std_mm_s: f32,
        yaw_rate_std_rad_s: f32,
    ) -> f32 {
        let t = libm::tanf(self.wall_side.sign() * heading_rad);
        self.propagation_var_at(
            self.sensor_x_mm(sensor),
            range_mm,
            t,
            dt_s,
            speed_std_mm_s,
            yaw_rate_std_rad_s,
        )
    }

    /// [`Mounting::propagation_var_mm2`] for the sensor at `x_i` (mm) at the
    /// toward-wall angle `φ` given by `tan φ` (dimensionless).
    pub(crate) fn propagation_var_at(
        &self,
        x_i: f32,
        range_mm: f32,
        t: f32,
        dt_s: f32,
        speed_std_mm_s: f32,
        yaw_rate_std_rad_s: f32,
    ) -> f32 {
        let lever = (range_mm + self.lateral_offset_mm) * t - x_i;
        let a = t * speed_std_mm_s;
        let b = lever * yaw_rate_std_rad_s;
        dt_s * dt_s * (a * a + b * b)
    }

    /// `φ` (rad, toward the wall) from two simultaneous beam ranges (mm).
    pub(crate) fn phi(&self, front_mm: f32, rear_mm: f32) -> f32 {
        self.phi_and_slope(front_mm, rear_mm).0
    }

    /// `φ` (rad) and `tan φ` (dimensionless) from two simultaneous beam
    /// ranges (mm): `atan2(r_R − r_F, L)` as `atan(t)` of the slope
    /// `t = (r_R − r_F)/L` the estimator needs anyway. For the positive
    /// baseline that is what `libm::atan2f` computes, bit for bit (the
    /// tests compare them): `atanf(|y/x|)` with the sign of `y`, and
    /// `±π/2` where `|y|` exceeds `x ≠ 1` by 26 binary orders (mirrored
    /// here).
    pub(crate) fn phi_and_slope(&self, front_mm: f32, rear_mm: f32) -> (f32, f32) {
        let y = rear_mm - front_mm;
        let slope = y / self.baseline_mm;
        let (ix, iy) = (self.baseline_mm.to_bits(), y.to_bits() & 0x7fff_ffff);
        // `atan2f` takes `atanf(y)` for `x = 1` before its `±π/2` branch.
        let beyond = ix != 0x3f80_0000 && (ix.wrapping_add(26 << 23) < iy || iy == 0x7f80_0000);
        let phi = if beyond {
            core::f32::consts::FRAC_PI_2.copysign(y)
        } else {
            libm::atanf(slope)
        };
        (phi, slope)
    }

    /// `tan φ = (r_R − r_F)/L` (dimensionless) from two simultaneous beam
    /// ranges (mm) (B2): with [`SinCos::of_slope`], `sin φ` and `cos φ`
    /// without trigonometry.
    pub(crate) fn slope(&self, front_mm: f32, rear_mm: f32) -> f32 {
        (rear_mm - front_mm) / self.baseline_mm
    }

    /// The turn of `φ` over `dt_s` (s) at the yaw rate of `motion`:
    /// `δ = s·ω·τ` (B5).
    pub(crate) fn turn(&self, motion: Motion, dt_s: f32) -> Turn {
        Turn::new(self.wall_side.sign() * motion.yaw_rate_rad_s * dt_s)
    }

    /// `h` (mm) from the mean range (mm) and `φ` (B3).
    pub(crate) fn centre_distance(&self, mean_range_mm: f32, phi: SinCos) -> f32 {
        (mean_range_mm + self.lateral_offset_mm) * phi.cos + self.longitudinal_offset_mm * phi.sin
    }

    /// (B5) for the sensor at `x_i` (mm): the range (mm) that was
    /// `range_mm` (mm) at `φ₀ = φ₁ − δ`, `dt_s` (s) earlier, carried to
    /// `φ₁` (`phi1_rad`, with its sine and cosine `phi1`) through `turn`
    /// (`δ`) while the body travels `travel_mm` (mm, `v·τ`). `None` when `φ₀`
    /// or `φ₁` leaves ±1.4 rad, or the result is not finite.
    pub(crate) fn propagate_to(
        &self,
        x_i: f32,
        range_mm: f32,
        phi1_rad: f32,
        phi1: SinCos,
        turn: &Turn,
        travel_mm: f32,
    ) -> Option<f32> {
        if !(propagates(phi1_rad - turn.rad) && propagates(phi1_rad)) {
            return None;
        }
        let phi0 = phi1.turned(&turn.reversed());
        self.carry(x_i, range_mm, phi0, phi1, turn, travel_mm)
    }

    /// [`Mounting::propagate_to`] for a pair's angle given by its slope
    /// `tan φ₁` (dimensionless): the same result, without the arctangent
    /// where the slope alone settles the range check (`|tan φ₁| ≤ 5`, so
    /// `|φ₁| ≤ 1.3734`, and a turn of at most 0.02 rad keep both ends
    /// within ±1.4 rad).
    pub(crate) fn propagate_pair(
        &self,
        x_i: f32,
        range_mm: f32,
        slope: f32,
        phi1: SinCos,
        turn: &Turn,
        travel_mm: f32,
    ) -> Option<f32> {
        let settled = slope.abs() <= 5.0 && turn.rad.abs() <= 0.02;
        if !settled {
            // `atanf` is `phi_and_slope`'s angle wherever the check can
            // pass (its `±π/2` branch is far beyond ±1.4 rad).
            let phi1_rad = libm::atanf(slope);
            if !(propagates(phi1_rad - turn.rad) && propagates(phi1_rad)) {
                return None;
            }
        }
        let phi0 = phi1.turned(&turn.reversed());
        self.carry(x_i, range_mm, phi0, phi1, turn, travel_mm)
    }

    /// (B5) between `φ₀` and `φ₁ = φ₀ + δ`, both given by their sines and
    /// cosines. The body's distance changes by
    /// `−v·τ·sinc(δ/2)·sin(φ₀ + δ/2) = −v·τ·(sin φ₀·(sin δ/δ) + cos φ₀·(1 − cos δ)/δ)`
    /// (the same product expanded by the angle-addition formula), with
    /// `v·τ = travel_mm` (mm).
    fn carry(
        &self,
        x_i: f32,
        range_mm: f32,
        phi0: SinCos,
        phi1: SinCos,
        turn: &Turn,
        travel_mm: f32,
    ) -> Option<f32> {
        let h0 = (range_mm + self.lateral_offset_mm) * phi0.cos + x_i * phi0.sin;
        let chord = phi0.sin * turn.sinc + phi0.cos * turn.versc;
        let h1 = h0 - travel_mm * chord;
        let r1 = (h1 - x_i * phi1.sin) / phi1.cos - self.lateral_offset_mm;
        r1.is_finite().then_some(r1)
    }
}

/// `true` when a range may be propagated at the toward-wall angle `phi`
/// (rad): `|φ| ≤ 1.4` (false for NaN).
fn propagates(phi: f32) -> bool {
    phi.abs() <= MAX_PROPAGATION_RAD
}

impl Default for Mounting {
    fn default() -> Self {
        Self::PAPER
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const EPS_MM: f32 = 1e-3;

    #[test]
    fn parallel_wall_gives_zero_heading_and_the_range() {
        let m = Mounting::PAPER;
        assert!(m.heading_rad(700.0, 700.0).abs() < 1e-9);
        assert!((m.wall_distance_mm(700.0, 700.0) - 700.0).abs() < EPS_MM);
        assert!((m.midpoint_distance_mm(700.0, 700.0) - 700.0).abs() < EPS_MM);
    }

    #[test]
    fn inverse_round_trip_both_sides_with_offsets() {
        for side in [WallSide::Left, WallSide::Right] {
            let m = Mounting {
                wall_side: side,
                lateral_offset_mm: 180.0,
                longitudinal_offset_mm: -60.0,
                ..Mounting::PAPER
            };
            for &theta in &[-0.3_f32, -0.05, 0.0, 0.02, 0.3] {
                let (f, r) = m.beam_ranges_mm(theta, 900.0).unwrap();
                assert!(
                    (m.heading_rad(f, r) - theta).abs() < 1e-6,
                    "{side:?} {theta}"
                );
                assert!((m.wall_distance_mm(f, r) - 900.0).abs() < 5e-3);
            }
        }
    }

    #[test]
    fn turning_toward_the_wall_sign() {
        // Front nearer the wall.
        let left = Mounting::PAPER;
        assert!(left.heading_rad(690.0, 710.0) > 0.0);
        let right = Mounting {
            wall_side: WallSide::Right,
            ..Mounting::PAPER
        };
        assert!(right.heading_rad(690.0, 710.0) < 0.0);
    }

    #[test]
    fn beams_that_miss_give_none() {
        let m = Mounting::PAPER;
        assert_eq!(m.beam_ranges_mm(1.6, 700.0), None);
        assert_eq!(m.beam_ranges_mm(f32::NAN, 700.0), None);
        assert_eq!(m.beam_ranges_mm(0.0, -10.0), None);
    }

    #[test]
    fn propagation_standing_still_is_identity() {
        let m = Mounting::PAPER;
        let r = m
            .propagate_range_mm(SonarId::Front, 700.0, 0.1, Motion::STILL, 0.08)
            .unwrap();
        assert!((r - 700.0).abs() < EPS_MM);
        assert_eq!(
            m.propagate_range_mm(SonarId::Front, 700.0, 1.5, Motion::STILL, 0.08),
            None
        );
        assert_eq!(
            m.propagate_range_mm(SonarId::Front, f32::NAN, 0.0, Motion::STILL, 0.08),
            None
        );
    }

    #[test]
    fn propagation_matches_the_rate_for_short_steps() {
        let m = Mounting {
            lateral_offset_mm: 100.0,
            longitudinal_offset_mm: 50.0,
            ..Mounting::PAPER
        };
        let motion = Motion {
            speed_mm_s: 150.0,
            yaw_rate_rad_s: 0.2,
        };
        let (theta, r) = (0.1_f32, 800.0_f32);
        for sensor in [SonarId::Front, SonarId::Rear] {
            let dt = 1e-3;
            let r1 = m.propagate_range_mm(sensor, r, theta, motion, dt).unwrap();
            let t = libm::tanf(theta);
            let rate = -motion.speed_mm_s * t
                + motion.yaw_rate_rad_s * ((r + 100.0) * t - m.sensor_x_mm(sensor));
            assert!(((r1 - r) / dt - rate).abs() < 0.5, "{sensor:?}");
        }
    }

    /// (B5) as it was written with libm's trigonometry (`sincosf` at both
    /// ends, `sinf` at the mid-angle, `sinc` from `sinf`).
    fn propagate_by_trigonometry(
        m: &Mounting,
        x_i: f32,
        range_mm: f32,
        phi0: f32,
        motion: Motion,
        dt_s: f32,
    ) -> f32 {
        let dphi = m.wall_side.sign() * motion.yaw_rate_rad_s * dt_s;
        let half = 0.5 * dphi;
        let sinc = if half == 0.0 {
            1.0
        } else {
            libm::sinf(half) / half
        };
        let (s0, c0) = libm::sincosf(phi0);
        let h0 = (range_mm + m.lateral_offset_mm) * c0 + x_i * s0;
        let h1 = h0 - motion.speed_mm_s * dt_s * sinc * libm::sinf(phi0 + half);
        let (s1, c1) = libm::sincosf(phi0 + dphi);
        (h1 - x_i * s1) / c1 - m.lateral_offset_mm
    }

    /// `φ` from the slope is `libm::atan2f(r_R − r_F, L)` bit for bit:
    /// ranges over the sonars' span and far beyond, baselines from 1 mm to
    /// 10 m (and exactly 1, `atan2f`'s own shortcut), equal ranges, and
    /// differences 2²⁵ and more times the baseline.
    #[test]
    #[cfg_attr(miri, ignore = "heavy under Miri: 400 000 arctangents")]
    fn phi_from_the_slope_is_atan2() {
        let mut x = 0x853c_49e6_748f_ea9b_u64;
        let mut draw = move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            #[allow(clippy::cast_precision_loss)]
            let unit = (x >> 40) as f32 / 16_777_216.0;
            unit
        };
        for n in 0..400_000_u32 {
            let baseline_mm = match n % 5 {
                0 => 1.0,
                1 => 840.0,
                _ => 1.0 + 1e4 * draw(),
            };
            let m = Mounting {
                baseline_mm,
                ..Mounting::PAPER
            };
            let (front, rear) = match n % 7 {
                0 => (5_000.0 * draw(), 5_000.0 * draw()),
                1 => (700.0, 700.0),
                2 => (0.0, 1e9 * baseline_mm * (1.0 + draw())),
                3 => (1e12 * draw(), 0.0),
                _ => (450.0 + 1_550.0 * draw(), 450.0 + 1_550.0 * draw()),
            };
            let (phi, slope) = m.phi_and_slope(front, rear);
            let reference = libm::atan2f(rear - front, baseline_mm);
            assert_eq!(
                phi.to_bits(),
                reference.to_bits(),
                "{front} {rear} {baseline_mm}"
            );
            assert_eq!(slope.to_bits(), m.slope(front, rear).to_bits());
        }
    }

    #[test]
    fn trigonometry_free_forms_match_libm() {
        for side in [WallSide::Left, WallSide::Right] {
            let m = Mounting {
                wall_side: side,
                lateral_offset_mm: 120.0,
                longitudinal_offset_mm: -80.0,
                ..Mounting::PAPER
            };
            let s = side.sign();
            for k in -30..=30 {
                // Pairs from parallel to ±1.3 rad, 700 mm from the wall.
                let theta = 1.3 * k as f32 / 30.0;
                let (f, r) = m.beam_ranges_mm(theta, 700.0).unwrap();
                let phi = m.phi(f, r);
                let (ls, lc) = libm::sincosf(phi);
                let sc = SinCos::of_slope(m.slope(f, r));
                assert!((sc.sin - ls).abs() < 3e-7 && (sc.cos - lc).abs() < 3e-7);
                let d = m.centre_distance(0.5 * (f + r), sc);
                assert!(
                    (d - 700.0).abs() < 1e-3 * (1.0 + r.max(f) / 700.0),
                    "{theta}: {d}"
                );
                assert_eq!(m.wall_distance_mm(f, r).to_bits(), d.to_bits());
                let (st, sh) = m.stds_at(sc, 700.0, 2.0, 3.0);
                let (lt, lh) = m.stds(s * phi, 700.0, 2.0, 3.0);
                assert!((st - lt).abs() <= 4e-7 * lt && (sh - lh).abs() <= 4e-7 * lh);
                let t = m.propagation_var_at(
                    m.sensor_x_mm(SonarId::Rear),
                    r,
                    m.slope(f, r),
                    0.08,
                    5.0,
                    0.01,
                );
                let lt = m.propagation_var_mm2(SonarId::Rear, r, s * phi, 0.08, 5.0, 0.01);
                assert!((t - lt).abs() <= 1e-5 * lt + 1e-12, "{theta}: {t} {lt}");
                // The propagation to this pair's angle from the angle δ
                // earlier, for turns up to 2 rad and speeds up to 600 mm/s.
                for (v, w, dt) in [(100.0, 0.0, 0.08), (600.0, 5.0, 0.4), (-300.0, -2.0, 0.12)] {
                    let motion = Motion::new(v, w);
                    let turn = m.turn(motion, dt);
                    let phi0 = phi - turn.rad;
                    if phi0.abs() > MAX_PROPAGATION_RAD {
                        assert_eq!(
                            m.propagate_to(
                                m.sensor_x_mm(SonarId::Front),
                                f,
                                phi,
                                sc,
                                &turn,
                                v * dt
                            ),
                            None
                        );
                        continue;
                    }
                    for sensor in [SonarId::Front, SonarId::Rear] {
                        let x = m.sensor_x_mm(sensor);
                        let p = m.propagate_to(x, f, phi, sc, &turn, v * dt).unwrap();
                        let l = propagate_by_trigonometry(&m, x, f, phi0, motion, dt);
                        // 1.3 rad: 1/cos φ magnifies the rounding of both.
                        assert!(
                            (p - l).abs() < 2e-3 * (1.0 + 1.0 / lc),
                            "{theta} {v} {w}: {p} vs {l}"
                        );
                        let public = m
                            .propagate_range_mm(sensor, f, s * phi0, motion, dt)
                            .unwrap();
                        assert!((public - l).abs() < 2e-3 * (1.0 + 1.0 / lc));
                    }
                }
            }
        }
    }

    #[test]
    fn calibration_of_the_range_noise() {
        let m = Mounting::PAPER;
        let sigma_r = m.range_std_for_heading_std_mm(0.1_f32.to_radians());
        assert!((sigma_r - 1.0366).abs() < 1e-3);
        let (st, sh) = m.stds(0.0, 700.0, sigma_r * sigma_r, sigma_r * sigma_r);
        assert!((st - 0.1_f32.to_radians()).abs() < 1e-7);
        assert!((sh - sigma_r / core::f32::consts::SQRT_2).abs() < 1e-5);
    }

    #[test]
    fn validation_names_the_field() {
        let bad = Mounting {
            baseline_mm: 0.0,
            ..Mounting::PAPER
        };
        assert_eq!(
            bad.validate(),
            Err(ConfigError::InvalidParameter("mounting.baseline_mm"))
        );
        let bad = Mounting {
            lateral_offset_mm: f32::NAN,
            ..Mounting::PAPER
        };
        assert!(bad.validate().is_err());
        assert!(Mounting::PAPER.validate().is_ok());
    }
}
