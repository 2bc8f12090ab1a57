//! Dead reckoning from the two track distances (paper Eqs. 1–3, Fig. 2).
//!
//! The paper's kinematics of the tracked robot, with `V_L`, `V_R` the
//! measured track speeds (mm/s) and `b` the distance between the track centre
//! lines (mm):
//!
//! ```text
//! Ẋ = (V_L + V_R)/2 · cos θ        (1)
//! Ẏ = (V_L + V_R)/2 · sin θ        (2)
//! θ̇ = (V_R − V_L)/b                (3)
//! ```
//!
//! `X`, `Y` in mm, `θ` in rad, positive counter-clockwise (a faster right
//! track turns the robot left).
//!
//! # Exact integration over one step (math.md §6)
//!
//! Encoders give the distance each track travelled during a step, `d_L` and
//! `d_R` (mm). If the *curvature* was constant during the step (the ratio
//! `V_L : V_R` did not change; the speed itself may vary) the robot moved on
//! a circular arc, and Eqs. 1–3 integrate exactly. With
//!
//! ```text
//! d  = (d_L + d_R)/2               distance of the centre, mm
//! Δθ = (d_R − d_L)/b               change of heading, rad
//! ```
//!
//! the arc has radius `R = d/Δθ` and the robot ends on the chord of that arc.
//! Integrating Eq. 1 over the step with `θ(σ) = θ₀ + Δθ·σ/d` (σ the distance
//! travelled),
//!
//! ```text
//! ΔX = ∫₀^d cos θ dσ = (d/Δθ)·(sin(θ₀+Δθ) − sin θ₀)
//!    = (2d/Δθ)·sin(Δθ/2)·cos(θ₀ + Δθ/2)
//!    = d·sinc(Δθ/2)·cos(θ₀ + Δθ/2)
//! ```
//!
//! and likewise `ΔY = d·sinc(Δθ/2)·sin(θ₀ + Δθ/2)`: the chord, of length
//! `2R·sin(Δθ/2) = d·sinc(Δθ/2)`, points along the *mid-step* heading
//! `θ₀ + Δθ/2`. Because `sinc(x) = sin(x)/x` is evaluated by its Taylor series
//! near 0, the straight-line limit (`Δθ → 0`: `ΔX = d·cos θ₀`) is built in
//! with no case split and no division by a small `Δθ`: the formula is smooth
//! for every curvature, including turning on the spot (`d = 0`) and the
//! straight line (`Δθ = 0`). Unlike Euler integration it has no
//! step-size error at all on an arc, so one big step equals many small ones
//! (up to f32 rounding).
//!
//! # Evaluation
//!
//! [`DeadReckoning`] keeps a reference heading with `libm`'s sine and
//! cosine of it; a mid-step heading within 1/8 rad of it gets its sine and
//! cosine by the angle-addition formulas with `sin δ` and `1 − cos δ` from
//! their Taylor series (within 1 `f32::EPSILON` of `f64`, tested), and a
//! farther one becomes the new reference through `sincosf`. The turn is
//! always from a `libm` value, so no rounding accumulates, and `δ` carries
//! the compensated part of the heading that `hi + lo` would round away.
//! [`integrate`] evaluates `sincosf` every time.
//!
//! # Heading
//!
//! `θ` is kept **continuous** (unwrapped): it counts whole turns, so the
//! heading rate can be recovered from differences of `θ`. Use
//! [`Pose::heading_wrapped_rad`] for the heading in `(−π, π]`. Over very many
//! turns the resolution of `θ` falls (f32 has 24 bits: about 1e-6 rad at
//! 10 rad, 1e-4 rad at 1000 rad); reset the pose from an external fix long
//! before that matters.
//!
//! ```
//! use crosstrack_core::dead_reckoning::{DeadReckoning, Pose};
//! use crosstrack_core::tracks::Tracks;
//!
//! // 600 mm gauge; the right track travels further: a left (CCW) arc.
//! let mut odo = DeadReckoning::new(600.0, Pose::default())?;
//! let diff = core::f32::consts::FRAC_PI_2 * 600.0; // d_R − d_L = b·Δθ for 90°
//! let pose = odo.advance(Tracks::new(1000.0 - diff / 2.0, 1000.0 + diff / 2.0))?;
//! assert!((pose.theta_rad - core::f32::consts::FRAC_PI_2).abs() < 1e-6);
//! assert!(pose.x_mm > 0.0 && pose.y_mm > 0.0); // ended up ahead and to the left
//! # Ok::<(), crosstrack_core::Error>(())
//! ```

use crate::error::{Error, Result};
use crate::num::{all_finite, bounded_input, positive_param, sinc, step_secs, wrap_angle};
use crate::time::Duration;
use crate::tracks::Tracks;

/// Largest plausible distance of either track in one step, mm (1 km): a
/// larger increment is an encoder fault or a counter wrap, not motion.
pub const MAX_STEP_DISTANCE_MM: f32 = 1e6;

/// Longest time step [`DeadReckoning::advance_speeds`] accepts (10 s). A
/// longer gap in the speed samples means the constant-curvature assumption
/// of one step no longer describes the motion.
pub const MAX_STEP: Duration = Duration::from_secs(10);

/// A planar pose: position in mm, heading in rad.
///
/// The heading `theta_rad` is measured from the +x axis, positive
/// counter-clockwise, and is continuous (unwrapped: it may leave `(−π, π]`
/// and counts whole turns).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pose {
    /// x coordinate, mm.
    pub x_mm: f32,
    /// y coordinate, mm.
    pub y_mm: f32,
    /// Heading from the +x axis, rad, positive counter-clockwise, unwrapped.
    pub theta_rad: f32,
}

impl Pose {
    /// The pose at (`x_mm`, `y_mm`) mm with heading `theta_rad` rad.
    #[must_use]
    pub const fn new(x_mm: f32, y_mm: f32, theta_rad: f32) -> Self {
        Self {
            x_mm,
            y_mm,
            theta_rad,
        }
    }

    /// The heading wrapped into `(−π, π]`, rad (NaN for a non-finite
    /// heading).
    #[must_use]
    pub fn heading_wrapped_rad(self) -> f32 {
        wrap_angle(self.theta_rad)
    }

    /// `true` when all three components are finite.
    #[must_use]
    pub fn is_finite(self) -> bool {
        self.x_mm.is_finite() && self.y_mm.is_finite() && self.theta_rad.is_finite()
    }
}

/// The pose after the tracks travelled `distance` (mm, `left` and `right`;
/// negative backwards) from `pose`, for a gauge (track centre-line distance)
/// of `gauge_mm` mm: the exact constant-curvature arc of Eqs. 1–3 (see the
/// [module docs](self)).
///
/// ```text
/// d = (d_L + d_R)/2,  Δθ = (d_R − d_L)/b
/// x += d·sinc(Δθ/2)·cos(θ + Δθ/2),  y += d·sinc(Δθ/2)·sin(θ + Δθ/2),  θ += Δθ
/// ```
///
/// This is the unchecked kernel: a non-finite input, a gauge that is not
/// positive, or a result beyond the f32 range gives a non-finite pose (it
/// never panics). [`DeadReckoning::advance`] checks its inputs and its
/// result.
#[must_use]
pub fn integrate(pose: Pose, distance: Tracks<f32>, gauge_mm: f32) -> Pose {
    let step = arc_step(pose.theta_rad, 0.0, distance, gauge_mm, sin_cos_exact);
    Pose {
        x_mm: pose.x_mm + step.x_mm,
        y_mm: pose.y_mm + step.y_mm,
        theta_rad: pose.theta_rad + step.theta_rad,
    }
}

/// The increments `(Δx, Δy, Δθ)` (mm, mm, rad) of one arc step from heading
/// `theta + theta_lo` (rad; `theta_lo` a small correction), the mid-step
/// heading's sine and cosine from `sin_cos(theta, theta_lo + Δθ/2)`.
fn arc_step(
    theta: f32,
    theta_lo: f32,
    distance: Tracks<f32>,
    gauge_mm: f32,
    sin_cos: impl FnOnce(f32, f32) -> (f32, f32),
) -> Pose {
    let d = distance.mean();
    let dtheta = distance.difference() / gauge_mm;
    let half = 0.5 * dtheta;
    let chord = d * sinc(half);
    let (sin, cos) = sin_cos(theta, theta_lo + half);
    Pose {
        x_mm: chord * cos,
        y_mm: chord * sin,
        theta_rad: dtheta,
    }
}

/// `libm`'s `sin` and `cos` of `hi + lo` (one argument reduction for both:
/// its `sincosf` evaluates the same kernels as its `sinf` and `cosf`, so
/// the bits are theirs; tested).
fn sin_cos_exact(hi: f32, lo: f32) -> (f32, f32) {
    libm::sincosf(hi + lo)
}

/// How far [`Bearing`] turns its heading by series, rad (1/8).
const TURN_LIMIT_RAD: f32 = 0.125;

/// A reference heading with its sine and cosine from `libm`: the headings
/// within [`TURN_LIMIT_RAD`] of it get theirs by turning it by the
/// difference `δ`, with `sin δ` and `1 − cos δ` from their Taylor series
/// (to `δ⁵` and `δ⁴`: truncation below 8e-10 relative and 6e-9 absolute
/// at the limit). The reference is always `libm`'s, never a turned one, so
/// the rounding does not accumulate; farther headings become the new
/// reference.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Bearing {
    theta_rad: f32,
    sin: f32,
    cos: f32,
}

impl Bearing {
    // Out of line: the steps that need it are the few that leave the
    // reference, and the call would otherwise cost every step its spills.
    #[cold]
    #[inline(never)]
    fn at(theta_rad: f32) -> Self {
        let (sin, cos) = libm::sincosf(theta_rad);
        Self {
            theta_rad,
            sin,
            cos,
        }
    }

    /// `sin` and `cos` of `hi + lo` (rad; `lo` small against `hi`).
    fn sin_cos(&mut self, hi: f32, lo: f32) -> (f32, f32) {
        // `hi − θ_ref` is exact for nearby headings (Sterbenz) and `lo`
        // tiny: δ carries the heading's compensated part.
        let delta = (hi - self.theta_rad) + lo;
        // False for NaN: the exact path, and then the error.
        if libm::fabsf(delta) <= TURN_LIMIT_RAD {
            let d2 = delta * delta;
            let sin_d = delta * (1.0 - d2 * (1.0 / 6.0) * (1.0 - d2 * (1.0 / 20.0)));
            let vers = d2 * 0.5 * (1.0 - d2 * (1.0 / 12.0));
            let (s, c) = (self.sin, self.cos);
            (s + (c * sin_d - s * vers), c - (c * vers + s * sin_d))
        } else {
            *self = Self::at(hi + lo);
            (self.sin, self.cos)
        }
    }
}

/// `hi + lo + add` as a new pair `(hi', lo')` with `hi' + lo' = hi + (lo +
/// add)` exactly and `|lo'| ≤ ulp(hi')/2` (Knuth's TwoSum; Rust does not
/// contract these operations into FMAs, which would break it).
fn compensated_add(hi: f32, lo: f32, add: f32) -> (f32, f32) {
    let b = add + lo;
    let s = hi + b;
    let bb = s - hi;
    (s, (hi - (s - bb)) + (b - bb))
}

/// Dead reckoning: the pose of the robot, advanced by track distances or
/// speeds with the exact arc of [`integrate`].
///
/// The three running sums are *compensated*: the rounding error of each
/// addition is kept in a hidden residual and added back on the next step
/// (compensated summation with Knuth's TwoSum). A plain f32 sum rounds every
/// increment to the resolution of the accumulated value, and with a constant
/// increment the rounding has the same sign every step: at `θ ≈ 1 rad` a
/// steady drift of 1e-6 rad per step would be summed 4.6 % too slow, and at
/// 100 m from the origin each 3 mm step would be rounded to a multiple of
/// 1/128 mm. With compensation the accumulated error stays at the rounding
/// of the *increments*, so the estimate does not drift from arithmetic alone
/// over long runs.
/// [`DeadReckoning::pose`] reports the rounded sum.
#[derive(Debug, Clone, PartialEq)]
pub struct DeadReckoning {
    pose: Pose,
    /// The parts of the sums that `pose` could not hold (mm, mm, rad).
    residual: Pose,
    gauge_mm: f32,
    /// The last heading whose sine and cosine came from `libm`.
    bearing: Bearing,
}

impl DeadReckoning {
    /// Dead reckoning for a robot whose track centre lines are `gauge_mm` mm
    /// apart (`b` of Eq. 3), starting at `initial` (mm, rad).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming `gauge_mm` if it is not finite and
    /// `> 0`, or `initial` if a component of the pose is not finite.
    pub fn new(gauge_mm: f32, initial: Pose) -> Result<Self> {
        let gauge_mm = positive_param(gauge_mm, "gauge_mm")?;
        if !initial.is_finite() {
            return Err(Error::InvalidParameter("initial"));
        }
        Ok(Self {
            pose: initial,
            residual: Pose::default(),
            gauge_mm,
            bearing: Bearing::at(initial.theta_rad),
        })
    }

    /// The current pose (mm, rad; heading unwrapped).
    #[must_use]
    pub const fn pose(&self) -> Pose {
        self.pose
    }

    /// The gauge `b`, mm.
    #[must_use]
    pub const fn gauge_mm(&self) -> f32 {
        self.gauge_mm
    }

    /// Replaces the pose (mm, rad), for example with an external fix.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] (`pose`) if a component is not finite; the
    /// pose is then unchanged.
    pub fn reset(&mut self, pose: Pose) -> Result<()> {
        if !pose.is_finite() {
            return Err(Error::InvalidInput("pose"));
        }
        self.pose = pose;
        self.residual = Pose::default();
        self.bearing = Bearing::at(pose.theta_rad);
        Ok(())
    }

    /// Advances by the distances the tracks travelled since the last call
    /// (mm, negative backwards), as encoder increments give them, assuming
    /// constant curvature in between. Returns the new pose.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] (`distance`) if either distance is not finite
    /// or exceeds [`MAX_STEP_DISTANCE_MM`] in magnitude, or if the new pose
    /// would not be representable (overflow of f32). On error the pose is
    /// unchanged.
    pub fn advance(&mut self, distance: Tracks<f32>) -> Result<Pose> {
        bounded_input(distance.left, MAX_STEP_DISTANCE_MM, "distance")?;
        bounded_input(distance.right, MAX_STEP_DISTANCE_MM, "distance")?;
        self.apply(distance, "distance")
    }

    /// Advances by track speeds (mm/s, negative backwards) held for `dt`:
    /// the distances are `v·dt` and the step is an exact arc, as in
    /// [`DeadReckoning::advance`]. Returns the new pose.
    ///
    /// # Errors
    /// * [`Error::InvalidTimeStep`] for a zero `dt` or one beyond
    ///   [`MAX_STEP`];
    /// * [`Error::InvalidInput`] (`speeds`) if a speed is not finite, if
    ///   `|v·dt|` exceeds [`MAX_STEP_DISTANCE_MM`], or if the new pose would
    ///   not be representable.
    ///
    /// On error the pose is unchanged.
    pub fn advance_speeds(&mut self, speeds: Tracks<f32>, dt: Duration) -> Result<Pose> {
        let dt_s = step_secs(dt, MAX_STEP)?;
        if !speeds.is_finite() {
            return Err(Error::InvalidInput("speeds"));
        }
        let distance = speeds.scale(dt_s);
        bounded_input(distance.left, MAX_STEP_DISTANCE_MM, "speeds")?;
        bounded_input(distance.right, MAX_STEP_DISTANCE_MM, "speeds")?;
        self.apply(distance, "speeds")
    }

    // Inlined into both callers: the call and the moves around it are a
    // sixth of a step.
    #[inline(always)]
    fn apply(&mut self, distance: Tracks<f32>, name: &'static str) -> Result<Pose> {
        let (p, r) = (self.pose, self.residual);
        let mut bearing = self.bearing;
        let step = arc_step(
            p.theta_rad,
            r.theta_rad,
            distance,
            self.gauge_mm,
            |hi, lo| bearing.sin_cos(hi, lo),
        );
        let (x_mm, x_lo) = compensated_add(p.x_mm, r.x_mm, step.x_mm);
        let (y_mm, y_lo) = compensated_add(p.y_mm, r.y_mm, step.y_mm);
        let (theta_rad, theta_lo) = compensated_add(p.theta_rad, r.theta_rad, step.theta_rad);
        // TwoSum of finite terms whose sum does not overflow has finite
        // intermediate results (Boldo, Graillat and Muller, 2017), and an
        // infinite or NaN increment makes its sum so: the sums decide.
        if !all_finite([x_mm, y_mm, theta_rad]) {
            return Err(Error::InvalidInput(name));
        }
        let next = Pose::new(x_mm, y_mm, theta_rad);
        self.pose = next;
        self.residual = Pose::new(x_lo, y_lo, theta_lo);
        self.bearing = bearing;
        Ok(next)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f32::consts::{FRAC_PI_2, PI};

    fn odo() -> DeadReckoning {
        DeadReckoning::new(600.0, Pose::default()).unwrap()
    }

    /// `sincosf` is bit for bit `(sinf, cosf)`: every float of
    /// `[−8π, 8π]` at a stride of 61 (about 400 000 values, every
    /// branch of the argument reduction up to its large-argument path),
    /// and the large-argument path at a sample up to 1e6 rad.
    #[test]
    #[cfg_attr(miri, ignore = "heavy under Miri: 500 000 trigonometric evaluations")]
    fn sincos_is_sin_and_cos() {
        let limit = (8.0 * PI).to_bits();
        let small = (0..limit).step_by(61).flat_map(|b| [b, b | 0x8000_0000]);
        let large = (limit..1e6_f32.to_bits()).step_by(24_571);
        for bits in small.chain(large) {
            let x = f32::from_bits(bits);
            let (s, c) = libm::sincosf(x);
            assert_eq!(s.to_bits(), libm::sinf(x).to_bits(), "sin {x}");
            assert_eq!(c.to_bits(), libm::cosf(x).to_bits(), "cos {x}");
        }
    }

    /// The turned reference's sine and cosine against `f64` over random
    /// references in ±60 rad and turns in ±0.2 rad (the series within
    /// ±1/8, `libm` beyond), with a compensation part `lo` as the sums
    /// carry it. The series is within 1 `f32::EPSILON` absolute: it keeps
    /// `lo`, which the exact path rounds away with `hi + lo` (half an ulp
    /// of the heading, as before the series), so that path is within
    /// `ε·(1 + |hi|/2)`.
    #[test]
    #[cfg_attr(miri, ignore = "heavy under Miri: a million evaluations")]
    fn turned_reference_is_within_one_epsilon() {
        let mut rng = crate::rand::Rng::new(0x9e37_79b9);
        let mut unit = move || rng.uniform_in(-1.0, 1.0);
        let eps = f64::from(f32::EPSILON);
        let (mut worst_series, mut worst_exact, mut series) = (0.0_f64, 0.0_f64, 0);
        let mut reference = Bearing::at(0.7);
        for n in 0..1_000_000_u32 {
            if n % 8 == 0 {
                reference = Bearing::at(60.0 * unit());
            }
            let hi = reference.theta_rad + 0.2 * unit();
            let lo = 1e-7 * unit() * libm::fabsf(hi).max(1e-3);
            let mut bearing = reference;
            let (s, c) = bearing.sin_cos(hi, lo);
            let exact = f64::from(hi) + f64::from(lo);
            let err = (f64::from(s) - exact.sin())
                .abs()
                .max((f64::from(c) - exact.cos()).abs())
                / eps;
            if bearing == reference {
                series += 1;
                worst_series = worst_series.max(err);
            } else {
                assert_eq!(bearing, Bearing::at(hi + lo), "the new reference");
                worst_exact = worst_exact.max(err / (1.0 + 0.5 * f64::from(libm::fabsf(hi))));
            }
        }
        assert!(
            worst_series <= 1.0 && worst_exact <= 1.0 && series > 500_000,
            "series {worst_series:.3} ({series}), exact {worst_exact:.3}"
        );
    }

    #[test]
    fn straight_ahead_along_the_heading() {
        let p = integrate(Pose::new(1.0, 2.0, FRAC_PI_2), Tracks::both(100.0), 600.0);
        assert!((p.x_mm - 1.0).abs() < 1e-5);
        assert!((p.y_mm - 102.0).abs() < 1e-4);
        assert_eq!(p.theta_rad.to_bits(), FRAC_PI_2.to_bits());
    }

    #[test]
    fn quarter_circle_lands_on_the_arc() {
        // Left arc of radius 1000 mm: d = 1000·π/2, Δθ = π/2 → (R, R).
        let r = 1000.0_f32;
        let b = 600.0_f32;
        let d = r * FRAC_PI_2;
        let half_diff = 0.5 * FRAC_PI_2 * b;
        let p = integrate(
            Pose::default(),
            Tracks::new(d - half_diff, d + half_diff),
            b,
        );
        assert!((p.x_mm - r).abs() < 1e-3, "{p:?}");
        assert!((p.y_mm - r).abs() < 1e-3, "{p:?}");
        assert!((p.theta_rad - FRAC_PI_2).abs() < 1e-6);
        // The mirror image: a right arc ends at (R, −R), heading −π/2.
        let q = integrate(
            Pose::default(),
            Tracks::new(d + half_diff, d - half_diff),
            b,
        );
        assert!((q.x_mm - r).abs() < 1e-3 && (q.y_mm + r).abs() < 1e-3);
        assert!((q.theta_rad + FRAC_PI_2).abs() < 1e-6);
    }

    #[test]
    fn spot_turn_keeps_position() {
        let start = Pose::new(10.0, -20.0, 0.3);
        let p = integrate(start, Tracks::new(-300.0, 300.0), 600.0);
        assert_eq!(p.x_mm.to_bits(), start.x_mm.to_bits());
        assert_eq!(p.y_mm.to_bits(), start.y_mm.to_bits());
        assert!((p.theta_rad - 1.3).abs() < 1e-6);
    }

    #[test]
    fn heading_is_unwrapped_but_can_be_wrapped() {
        let p = Pose::new(0.0, 0.0, 3.0 * PI);
        assert!((p.heading_wrapped_rad() - PI).abs() < 1e-5);
        assert!((Pose::new(0.0, 0.0, -PI).heading_wrapped_rad() - PI).abs() < 1e-6);
        let mut o = odo();
        // Two full left turns on the spot: θ counts them.
        let full = 2.0 * PI * 600.0 / 2.0;
        o.advance(Tracks::new(-full, full)).unwrap();
        o.advance(Tracks::new(-full, full)).unwrap();
        assert!((o.pose().theta_rad - 4.0 * PI).abs() < 1e-5);
        assert!(o.pose().heading_wrapped_rad().abs() < 1e-5);
    }

    #[test]
    #[cfg_attr(miri, ignore = "heavy under Miri: 110 000 odometry steps (~2 min)")]
    fn steady_small_increments_do_not_drift() {
        // 1e-6 rad per step at θ ≈ 1 rad: a plain f32 sum rounds each
        // increment to 8 ulps of 1.0 (−4.6 %); the compensated sum does not.
        let b = 600.0_f32;
        let step = Tracks::new(0.0, 6e-4);
        let dtheta = f64::from(step.difference() / b);
        let start = Pose::new(0.0, 0.0, 1.0);
        let mut o = DeadReckoning::new(b, start).unwrap();
        let mut naive = start;
        for _ in 0..10_000 {
            o.advance(step).unwrap();
            naive = integrate(naive, step, b);
        }
        let exact = 1.0 + 10_000.0 * dtheta;
        let err = (f64::from(o.pose().theta_rad) - exact).abs();
        let naive_err = (f64::from(naive.theta_rad) - exact).abs();
        assert!(err < 1.2e-7, "compensated: {err}");
        assert!(naive_err > 1e-4, "naive: {naive_err}"); // the effect is real
        // The position sums likewise: 1e5 steps of 0.3 mm far from the origin.
        let mut o = DeadReckoning::new(b, Pose::new(1e5, 0.0, 0.0)).unwrap();
        for _ in 0..100_000 {
            o.advance(Tracks::both(0.3)).unwrap();
        }
        let exact = 1e5 + 1e5 * f64::from(0.3_f32);
        assert!(
            (f64::from(o.pose().x_mm) - exact).abs() < 0.01,
            "{:?}",
            o.pose()
        );
    }

    #[test]
    fn speeds_times_dt_are_distances() {
        let mut a = odo();
        let mut b = odo();
        let pa = a
            .advance_speeds(Tracks::new(90.0, 110.0), Duration::from_millis(500))
            .unwrap();
        let pb = b.advance(Tracks::new(45.0, 55.0)).unwrap();
        assert!((pa.x_mm - pb.x_mm).abs() < 1e-4);
        assert!((pa.y_mm - pb.y_mm).abs() < 1e-4);
        assert!((pa.theta_rad - pb.theta_rad).abs() < 1e-7);
    }

    #[test]
    fn construction_is_validated() {
        assert_eq!(
            DeadReckoning::new(0.0, Pose::default()),
            Err(Error::InvalidParameter("gauge_mm"))
        );
        assert_eq!(
            DeadReckoning::new(-600.0, Pose::default()),
            Err(Error::InvalidParameter("gauge_mm"))
        );
        assert_eq!(
            DeadReckoning::new(f32::INFINITY, Pose::default()),
            Err(Error::InvalidParameter("gauge_mm"))
        );
        assert_eq!(
            DeadReckoning::new(600.0, Pose::new(0.0, f32::NAN, 0.0)),
            Err(Error::InvalidParameter("initial"))
        );
        let o = DeadReckoning::new(600.0, Pose::new(1.0, 2.0, 3.0)).unwrap();
        assert_eq!(o.pose(), Pose::new(1.0, 2.0, 3.0));
        assert!((o.gauge_mm() - 600.0).abs() < f32::EPSILON);
    }

    #[test]
    fn errors_leave_state_untouched() {
        let mut o = odo();
        o.advance(Tracks::new(10.0, 12.0)).unwrap();
        let before = o.clone();
        assert_eq!(
            o.advance(Tracks::new(f32::NAN, 0.0)),
            Err(Error::InvalidInput("distance"))
        );
        assert_eq!(
            o.advance(Tracks::new(0.0, f32::NEG_INFINITY)),
            Err(Error::InvalidInput("distance"))
        );
        assert_eq!(
            o.advance(Tracks::new(0.0, 1.5e6)),
            Err(Error::InvalidInput("distance"))
        );
        assert_eq!(
            o.advance_speeds(Tracks::new(f32::NAN, 0.0), Duration::from_millis(30)),
            Err(Error::InvalidInput("speeds"))
        );
        // 2e5 mm/s for 10 s is 2 km: beyond the plausibility limit.
        assert_eq!(
            o.advance_speeds(Tracks::both(2e5), Duration::from_secs(10)),
            Err(Error::InvalidInput("speeds"))
        );
        assert_eq!(
            o.advance_speeds(Tracks::both(1.0), Duration::ZERO),
            Err(Error::InvalidTimeStep {
                dt_us: 0,
                max_us: 10_000_000
            })
        );
        assert!(matches!(
            o.advance_speeds(Tracks::both(1.0), Duration::from_micros(10_000_001)),
            Err(Error::InvalidTimeStep { .. })
        ));
        assert_eq!(
            o.reset(Pose::new(f32::INFINITY, 0.0, 0.0)),
            Err(Error::InvalidInput("pose"))
        );
        assert_eq!(o, before);
        // Exactly at the limits is accepted.
        assert!(
            o.advance_speeds(Tracks::both(1e5), MAX_STEP).is_ok(),
            "1e5 mm/s · 10 s = 1e6 mm"
        );
    }

    #[test]
    fn overflow_is_an_error_not_an_infinite_pose() {
        // A tiny gauge turns a legal distance into an infinite heading change.
        let mut t = DeadReckoning::new(1e-38, Pose::default()).unwrap();
        let before = t.clone();
        assert_eq!(
            t.advance(Tracks::new(-1e6, 1e6)),
            Err(Error::InvalidInput("distance"))
        );
        assert_eq!(t, before);
        // A finite heading change that overflows the heading.
        let mut h = DeadReckoning::new(1e-30, Pose::new(0.0, 0.0, f32::MAX)).unwrap();
        let before = h.clone();
        assert_eq!(
            h.advance_speeds(Tracks::new(-1e3, 1e3), Duration::from_secs(1)),
            Err(Error::InvalidInput("speeds"))
        );
        assert_eq!(h, before);
    }
}
