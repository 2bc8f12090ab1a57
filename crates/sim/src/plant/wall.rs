//! The walls the sonars look at, and the exact range along a sonar beam.
//!
//! # A wall's frame and shape
//!
//! Each wall runs along the world's `x` axis on one side of the robot's
//! start line (the body centre line at the start, `y = 0`). It is
//! described in its own frame: `x` along the wall (the world's `x`), `y`
//! from the start line *towards* the wall (the world's `y` for a wall on
//! the left, `−y` for a wall on the right), so that a wall and its mirror
//! image on the other side have the same description. The wall is the graph
//!
//! ```text
//! y_w(x) = D + f(x),   f = f_arc + f_kinks + f_waves + f_rough
//! ```
//!
//! with `D` its distance from the start line at the start (mm), and the
//! shape's terms ([`WallShape`]), each zero at `x = 0`:
//!
//! * **constant curvature** (`radius_mm = R`, signed; 0 = straight): the
//!   circle through `(0, D)` tangent to the start line there,
//!   `f_arc = sgn(R)·(|R| − √(R² − x²))`, computed as
//!   `sgn(R)·x²/(|R| + √(R² − x²))` (no cancellation when `R ≫ x`). **`R > 0`
//!   bends away from the robot** (the centre of curvature lies beyond the
//!   wall: a convex wall, the outside of a round pillar); `R < 0` bends
//!   towards it (the inside of a round room). Over a chord `L` centred on
//!   the tangent point the sag is `|R| − √(R² − L²/4) ≈ L²/(8|R|)`. The wall
//!   exists for `|x| < |R|`.
//! * **kinks** (a piecewise-straight wall): at each `x_k` (ascending) the
//!   wall turns by `δ_k` (rad, positive away from the robot), so after it the
//!   direction is `ψ_k = Σ_{j ≤ k} δ_j` and `f'` is `tan ψ_k`; before the
//!   first kink the wall is parallel to the start line.
//! * **waves**: `A·sin(2π·x/λ)`.
//! * **roughness**: a random profile of RMS `σ` and Gaussian correlation
//!   `σ²·exp(−Δx²/(2ℓ²))`, as a sum of [`ROUGHNESS_MODES`] sinusoids
//!   `σ·√(2/N)·sin(u_k·x/ℓ + φ_k)`: the `u_k` are the quantiles of a
//!   half-normal distribution at `(k − ½)/N` (fixed, so the long-run RMS is
//!   exactly `σ` and the correlation is the quadrature
//!   `σ²·(1/N)·Σ cos(u_k·Δx/ℓ)` of the Gaussian), the phases `φ_k` uniform,
//!   drawn from the shape's own seed (the wall is part of the world: every
//!   run of a scenario meets the same wall).
//!
//! # The range along a beam
//!
//! A beam from `p` in the unit direction `d` meets the wall at the
//! smallest `t > 0` with `g(t) = p_y + t·d_y − D − f(p_x + t·d_x) = 0`
//! (`g < 0` on the robot's side). A straight wall has the closed form
//! `t = (D − p_y)/d_y`. Otherwise the beam is marched from its origin in
//! steps short enough that the wall cannot be crossed twice within one
//! (the beam advances at most a quarter of the shape's shortest feature
//! along the wall per step, and takes at most [`MAX_MARCH`] steps) until `g`
//! changes sign, and the crossing is
//! then refined by the Illinois variant of regula falsi to 1 µm. The
//! incidence angle `α` is the angle between the beam and the wall's
//! normal `(−f', 1)/√(1 + f'²)` at the hit:
//! `α = atan2(|d_x + d_y·f'|, d_y − d_x·f')`; a straight wall gives the
//! body's angle to the wall. Whether that echo returns (the beam
//! half-angle, specular loss) is the sonar's business ([`super::sonar`]).

use crosstrack_core::rand::Rng;
use crosstrack_sonar::WallSide;

/// Most kinks a piecewise wall has.
pub const MAX_KINKS: usize = 4;

/// Smallest accepted `|radius_mm|` of a curved wall, mm: the beam search
/// assumes the wall is a gentle curve over a sonar's range.
pub const MIN_RADIUS_MM: f32 = 1000.0;

/// Largest accepted `|δ|` of one kink and `|ψ|` of the wall's direction
/// after any kink, rad (45°).
pub const MAX_KINK_RAD: f32 = core::f32::consts::FRAC_PI_4;

/// Shortest accepted wavelength and roughness correlation length, mm
/// (a sonar's own wavelength is 8.6 mm at 40 kHz).
pub const MIN_FEATURE_MM: f32 = 1.0;

/// Most steps of the beam search: a beam that needs more (one grazing a
/// finely rough wall) is taken to meet no wall.
pub const MAX_MARCH: u32 = 1024;

/// Sinusoids in a roughness profile.
pub const ROUGHNESS_MODES: usize = 16;

/// Half-normal quantiles `Φ⁻¹(½ + ½·(k − ½)/16)`, `k = 1…16`: the roughness
/// profile's wavenumbers in units of `1/ℓ`.
const HALF_NORMAL_QUANTILES: [f32; ROUGHNESS_MODES] = [
    0.039_176_1,
    0.117_769_9,
    0.197_099_1,
    0.277_690_4,
    0.360_129_9,
    0.445_096_5,
    0.533_409_7,
    0.626_099,
    0.724_514_4,
    0.830_510_9,
    0.946_781_8,
    1.077_515_6,
    1.229_858_8,
    1.417_797_1,
    1.675_939_7,
    2.153_874_7,
];

/// Longest step of the beam search along the wall, mm, whatever the shape.
const MAX_STEP_MM: f32 = 250.0;

/// Refinement stops when the bracket is this narrow, mm (1 µm).
const RESOLUTION_MM: f32 = 1e-3;

/// Most refinement iterations (the Illinois method needs about ten).
const MAX_REFINE: u32 = 60;

/// A corner of a piecewise-straight wall.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Kink {
    /// Where along the wall it is, mm from the start (world `x`).
    pub at_mm: f32,
    /// How much the wall turns there, rad, positive away from the robot.
    pub angle_rad: f32,
}

/// The shape of one wall relative to its straight line through the start
/// (see the [module docs](self) for each term and its sign). The default is
/// straight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallShape {
    /// Signed radius of curvature, mm; 0 = straight, positive bends away from
    /// the robot (convex), negative towards it (concave); else `|R| >=`
    /// [`MIN_RADIUS_MM`].
    pub radius_mm: f32,
    /// Corners, ascending in `at_mm` (`None` entries are absent; at most
    /// [`MAX_KINKS`]).
    pub kinks: [Option<Kink>; MAX_KINKS],
    /// Amplitude `A` of the sinusoidal waviness, mm (0 = none).
    pub wave_amplitude_mm: f32,
    /// Wavelength `λ` of the waviness, mm, at least [`MIN_FEATURE_MM`].
    pub wave_length_mm: f32,
    /// RMS `σ` of the roughness, mm (0 = smooth).
    pub roughness_mm: f32,
    /// Correlation length `ℓ` of the roughness, mm, at least
    /// [`MIN_FEATURE_MM`].
    pub roughness_length_mm: f32,
    /// Seed of the roughness profile's phases.
    pub roughness_seed: u64,
}

impl WallShape {
    /// A straight, smooth wall.
    pub const STRAIGHT: Self = Self {
        radius_mm: 0.0,
        kinks: [None; MAX_KINKS],
        wave_amplitude_mm: 0.0,
        wave_length_mm: 2000.0,
        roughness_mm: 0.0,
        roughness_length_mm: 200.0,
        roughness_seed: 0,
    };

    /// `true` when every term is zero (the closed-form range applies).
    #[must_use]
    pub fn is_straight(&self) -> bool {
        self.radius_mm == 0.0
            && self.kinks.iter().all(Option::is_none)
            && self.wave_amplitude_mm == 0.0
            && self.roughness_mm == 0.0
    }

    /// Checks the fields.
    ///
    /// # Errors
    /// The name of the first field that is not physical: `radius_mm` (not
    /// finite, or nonzero below [`MIN_RADIUS_MM`]), `kinks` (not finite, not
    /// ascending, or turning beyond [`MAX_KINK_RAD`]), `wave_amplitude_mm`,
    /// `wave_length_mm`, `roughness_mm`, `roughness_length_mm` (the lengths
    /// below [`MIN_FEATURE_MM`]).
    pub fn validate(&self) -> Result<(), &'static str> {
        let r = self.radius_mm;
        if !r.is_finite() || (r != 0.0 && libm::fabsf(r) < MIN_RADIUS_MM) {
            return Err("radius_mm");
        }
        let mut last = f32::NEG_INFINITY;
        let mut direction = 0.0_f32;
        for k in self.kinks.iter().flatten() {
            direction += k.angle_rad;
            let turns = |a: f32| a.is_finite() && libm::fabsf(a) <= MAX_KINK_RAD;
            if !(k.at_mm.is_finite() && k.at_mm > last && turns(k.angle_rad) && turns(direction)) {
                return Err("kinks");
            }
            last = k.at_mm;
        }
        let non_negative = |x: f32| x.is_finite() && x >= 0.0;
        let positive = |x: f32| x.is_finite() && x >= MIN_FEATURE_MM;
        if !non_negative(self.wave_amplitude_mm) {
            return Err("wave_amplitude_mm");
        }
        if !positive(self.wave_length_mm) {
            return Err("wave_length_mm");
        }
        if !non_negative(self.roughness_mm) {
            return Err("roughness_mm");
        }
        if !positive(self.roughness_length_mm) {
            return Err("roughness_length_mm");
        }
        Ok(())
    }
}

impl Default for WallShape {
    fn default() -> Self {
        Self::STRAIGHT
    }
}

/// Where a beam meets a wall.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Distance along the beam, mm.
    pub range_mm: f32,
    /// Angle between the beam and the wall's normal at the hit, rad, in
    /// `[0, π/2)`.
    pub incidence_rad: f32,
}

/// A kink with what the search needs precomputed.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Corner {
    at_mm: f32,
    /// `f_kinks` at the corner, mm.
    offset_mm: f32,
    /// `tan ψ` after the corner.
    slope: f32,
}

/// One sinusoid of the roughness profile.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Mode {
    /// Wavenumber, rad/mm.
    q: f32,
    /// Phase, rad.
    phase: f32,
}

/// One wall, placed, its roughness drawn: what the sonars see.
#[derive(Debug, Clone, PartialEq)]
pub struct Wall {
    side: WallSide,
    line_mm: f32,
    shape: WallShape,
    straight: bool,
    corners: [Option<Corner>; MAX_KINKS],
    modes: [Mode; ROUGHNESS_MODES],
    mode_amplitude_mm: f32,
    /// Shortest feature along the wall, mm (the search's step along `x`).
    feature_mm: f32,
}

impl Wall {
    /// A wall on `side` of the start line, `line_mm` from it at the start,
    /// of the given (validated) shape.
    #[must_use]
    pub fn new(side: WallSide, line_mm: f32, shape: WallShape) -> Self {
        let mut corners = [None; MAX_KINKS];
        // Parallel to the start line before the first corner.
        let (mut offset, mut slope, mut from) = (0.0_f32, 0.0_f32, 0.0_f32);
        let mut direction = 0.0_f32;
        for (slot, k) in corners.iter_mut().zip(shape.kinks.iter().flatten()) {
            offset += (k.at_mm - from) * slope;
            direction += k.angle_rad;
            slope = libm::tanf(direction);
            from = k.at_mm;
            *slot = Some(Corner {
                at_mm: k.at_mm,
                offset_mm: offset,
                slope,
            });
        }
        let mut modes = [Mode::default(); ROUGHNESS_MODES];
        let rough = shape.roughness_mm > 0.0;
        if rough {
            let mut rng = Rng::new(shape.roughness_seed);
            for (m, u) in modes.iter_mut().zip(HALF_NORMAL_QUANTILES) {
                *m = Mode {
                    q: u / shape.roughness_length_mm,
                    phase: rng.uniform_in(0.0, core::f32::consts::TAU),
                };
            }
        }
        #[allow(clippy::cast_precision_loss)]
        let n = ROUGHNESS_MODES as f32;
        let mut feature = MAX_STEP_MM;
        if rough {
            feature = feature.min(shape.roughness_length_mm);
        }
        if shape.wave_amplitude_mm > 0.0 {
            feature = feature.min(0.25 * shape.wave_length_mm);
        }
        if shape.radius_mm != 0.0 {
            feature = feature.min(0.125 * libm::fabsf(shape.radius_mm));
        }
        Self {
            side,
            line_mm,
            shape,
            straight: shape.is_straight(),
            corners,
            modes,
            mode_amplitude_mm: shape.roughness_mm * libm::sqrtf(2.0 / n),
            feature_mm: feature,
        }
    }

    /// The side of the start line the wall is on.
    #[must_use]
    pub const fn side(&self) -> WallSide {
        self.side
    }

    /// The shape's offset `f(x)` from the wall's start line (mm, towards
    /// positive away from the robot) and its slope `f'(x)`, at `x_mm` along
    /// the wall; `None` where the wall does not exist (`|x| >= |R|`).
    #[must_use]
    pub fn offset(&self, x_mm: f32) -> Option<(f32, f32)> {
        if self.straight {
            return Some((0.0, 0.0));
        }
        let s = &self.shape;
        let (mut f, mut slope) = (0.0_f32, 0.0_f32);
        let r = s.radius_mm;
        if r != 0.0 {
            let root2 = (r - x_mm) * (r + x_mm);
            if root2.is_nan() || root2 <= 0.0 {
                return None;
            }
            let root = libm::sqrtf(root2);
            let sign = if r > 0.0 { 1.0 } else { -1.0 };
            f += sign * x_mm * x_mm / (libm::fabsf(r) + root);
            slope += sign * x_mm / root;
        }
        if let Some(c) = self
            .corners
            .iter()
            .flatten()
            .take_while(|c| c.at_mm <= x_mm)
            .last()
        {
            f += c.offset_mm + (x_mm - c.at_mm) * c.slope;
            slope += c.slope;
        }
        if s.wave_amplitude_mm > 0.0 {
            let k = core::f32::consts::TAU / s.wave_length_mm;
            let (sn, cs) = libm::sincosf(k * x_mm);
            f += s.wave_amplitude_mm * sn;
            slope += s.wave_amplitude_mm * k * cs;
        }
        if self.mode_amplitude_mm > 0.0 {
            let (mut fr, mut sr) = (0.0_f32, 0.0_f32);
            for m in &self.modes {
                let (sn, cs) = libm::sincosf(m.q * x_mm + m.phase);
                fr += sn;
                sr += m.q * cs;
            }
            f += self.mode_amplitude_mm * fr;
            slope += self.mode_amplitude_mm * sr;
        }
        Some((f, slope))
    }

    /// Where the beam from `origin` (world mm) along the unit `direction`
    /// (world) first meets the wall, searching out to `max_range_mm` along
    /// the beam (a straight wall is found at any distance); `None` when it
    /// does not (the beam points away, or runs past the wall's end).
    #[must_use]
    pub fn cast(
        &self,
        origin: (f32, f32),
        direction: (f32, f32),
        max_range_mm: f32,
    ) -> Option<Hit> {
        // Into the wall's frame: a wall on the right is the mirror image.
        let (px, py, dx, dy) = match self.side {
            WallSide::Left => (origin.0, origin.1, direction.0, direction.1),
            WallSide::Right => (origin.0, -origin.1, direction.0, -direction.1),
        };
        if self.straight {
            if dy.is_nan() || dy <= 0.0 {
                return None;
            }
            let t = (self.line_mm - py) / dy;
            return (t >= 0.0).then(|| Hit {
                range_mm: t,
                incidence_rad: libm::atan2f(libm::fabsf(dx), dy),
            });
        }
        let g = |t: f32| {
            self.offset(px + t * dx)
                .map(|(f, _)| py + t * dy - self.line_mm - f)
        };
        // At most a quarter of the shortest feature along the wall per step,
        // and at least eight steps out to the longest range.
        let step = (0.25 * self.feature_mm / libm::fabsf(dx).max(1e-6)).min(0.125 * max_range_mm);
        if step.is_nan() || step <= 0.0 {
            return None;
        }
        let (mut a, mut ga) = (0.0_f32, g(0.0)?);
        if ga >= 0.0 {
            // The beam starts on or beyond the wall.
            return None;
        }
        let mut bracket = None;
        let mut t = 0.0_f32;
        for _ in 0..MAX_MARCH {
            if t >= max_range_mm {
                break;
            }
            let next = (t + step).min(max_range_mm);
            if next <= t {
                // The step is below f32's resolution out here.
                return None;
            }
            t = next;
            match g(t) {
                Some(gt) if gt >= 0.0 => {
                    bracket = Some((t, gt));
                    break;
                }
                Some(gt) => (a, ga) = (t, gt),
                // Beyond the end of a curved wall: nothing to cross there.
                None => return None,
            }
        }
        let (mut b, mut gb) = bracket?;
        // Illinois: regula falsi that halves the weight of a stale end.
        let mut side = 0_i8;
        for _ in 0..MAX_REFINE {
            if b - a <= RESOLUTION_MM {
                break;
            }
            let c = (a * gb - b * ga) / (gb - ga);
            let c = if c > a && c < b { c } else { 0.5 * (a + b) };
            let gc = g(c)?;
            if gc >= 0.0 {
                (b, gb) = (c, gc);
                if side == 1 {
                    ga *= 0.5;
                }
                side = 1;
            } else {
                (a, ga) = (c, gc);
                if side == -1 {
                    gb *= 0.5;
                }
                side = -1;
            }
        }
        let t = if gb - ga > 0.0 {
            a - ga * (b - a) / (gb - ga)
        } else {
            0.5 * (a + b)
        };
        let (_, slope) = self.offset(px + t * dx)?;
        Some(Hit {
            range_mm: t,
            incidence_rad: libm::atan2f(libm::fabsf(dx + dy * slope), dy - dx * slope),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const D: f32 = 1062.0;

    fn wall(shape: WallShape) -> Wall {
        shape.validate().unwrap();
        Wall::new(WallSide::Left, D, shape)
    }

    fn arc(radius_mm: f32) -> WallShape {
        WallShape {
            radius_mm,
            ..WallShape::STRAIGHT
        }
    }

    /// The unit vector at `angle` (rad) from the wall's normal (+y),
    /// positive towards +x.
    fn beam(angle: f32) -> (f32, f32) {
        (angle.sin(), angle.cos())
    }

    #[test]
    fn a_straight_wall_is_met_at_d_over_cos() {
        let w = wall(WallShape::STRAIGHT);
        for angle in [0.0_f32, 0.05, -0.2, 1.0] {
            let hit = w.cast((30.0, 362.0), beam(angle), 4000.0).unwrap();
            let expected = (D - 362.0) / angle.cos();
            assert!((hit.range_mm - expected).abs() < 1e-3, "{angle}: {hit:?}");
            assert!((hit.incidence_rad - angle.abs()).abs() < 1e-6);
        }
        // Facing away, or along the wall: no hit.
        assert!(w.cast((0.0, 0.0), (0.0, -1.0), 4000.0).is_none());
        assert!(w.cast((0.0, 0.0), (1.0, 0.0), 4000.0).is_none());
        // The mirror image on the right.
        let right = Wall::new(WallSide::Right, D, WallShape::STRAIGHT);
        let hit = right.cast((0.0, -362.0), (0.0, -1.0), 4000.0).unwrap();
        assert!((hit.range_mm - (D - 362.0)).abs() < 1e-3);
    }

    /// The first intersection of the ray `p + t·d` with the circle of centre
    /// `c` and radius `r` (f64 closed form), and the angle between `d` and
    /// the circle's normal there.
    fn ray_circle(p: (f64, f64), d: (f64, f64), c: (f64, f64), r: f64) -> (f64, f64) {
        let (ox, oy) = (p.0 - c.0, p.1 - c.1);
        let b = ox * d.0 + oy * d.1;
        let q = ox * ox + oy * oy - r * r;
        let disc = (b * b - q).sqrt();
        // Outside the circle the near root, inside the far one.
        let t = if q > 0.0 { -b - disc } else { -b + disc };
        let (hx, hy) = (ox + t * d.0, oy + t * d.1);
        let cos = ((hx * d.0 + hy * d.1) / r).abs();
        (t, cos.min(1.0).acos())
    }

    #[test]
    fn a_curved_wall_is_the_circle_through_the_start() {
        for radius in [5_000.0_f32, -5_000.0, 235_000.0, -1_000.0] {
            let w = wall(arc(radius));
            let r = f64::from(radius);
            // Centre beyond the wall for R > 0, on the robot's side for R < 0.
            let centre = (0.0, f64::from(D) + r);
            for (x, angle) in [
                (0.0_f32, 0.0_f32),
                (300.0, 0.1),
                (-450.0, -0.15),
                (700.0, 0.2),
            ] {
                let p = (x, 300.0);
                let d = beam(angle);
                let (t, incidence) = ray_circle(
                    (f64::from(p.0), f64::from(p.1)),
                    (f64::from(d.0), f64::from(d.1)),
                    centre,
                    r.abs(),
                );
                let hit = w.cast(p, d, 4000.0).unwrap();
                assert!(
                    (f64::from(hit.range_mm) - t).abs() < 5e-3,
                    "R {radius}, x {x}, {angle}: {hit:?} vs {t}"
                );
                assert!(
                    (f64::from(hit.incidence_rad) - incidence).abs() < 1e-4,
                    "R {radius}, x {x}: {} vs {incidence}",
                    hit.incidence_rad
                );
            }
        }
    }

    #[test]
    fn the_sag_over_a_chord_is_l_squared_over_8r() {
        for radius in [235_000.0_f32, -235_000.0, 2_000.0] {
            let w = wall(arc(radius));
            let r = f64::from(radius.abs());
            for chord in [1300.0_f32, 400.0] {
                let (f, _) = w.offset(0.5 * chord).unwrap();
                let half = f64::from(chord) / 2.0;
                let exact = half * half / (r + (r * r - half * half).sqrt());
                let sign = f64::from(radius.signum());
                assert!(
                    (f64::from(f) - sign * exact).abs() < 1e-5 * exact + 1e-7,
                    "{radius} {chord}: {f} vs {exact}"
                );
                // L²/(8R), short by between L⁴/(128 R³) and that over
                // 1 − (L/2R)² (the series' terms are all positive).
                let approx = f64::from(chord).powi(2) / (8.0 * r);
                let next = f64::from(chord).powi(4) / (128.0 * r.powi(3));
                let rest = exact - approx;
                assert!(
                    rest >= 0.999 * next && rest <= next / (1.0 - (half / r).powi(2)),
                    "{rest} {next}"
                );
            }
        }
        // 0.9 mm over the 1.3 m of the identification run at 235 m.
        let (sag, _) = wall(arc(235_000.0)).offset(650.0).unwrap();
        assert!((sag - 0.899).abs() < 1e-3, "{sag}");
        // The wall ends where the circle turns back.
        assert!(wall(arc(1000.0)).offset(1000.0).is_none());
        assert!(
            wall(arc(1000.0))
                .cast((0.0, 0.0), beam(1.2), 4000.0)
                .is_none()
        );
    }

    #[test]
    fn corners_turn_the_wall() {
        let turn = 2.0_f32.to_radians();
        let w = wall(WallShape {
            kinks: [
                Some(Kink {
                    at_mm: 500.0,
                    angle_rad: turn,
                }),
                Some(Kink {
                    at_mm: 1500.0,
                    angle_rad: -2.0 * turn,
                }),
                None,
                None,
            ],
            ..WallShape::STRAIGHT
        });
        let up = |x: f32| w.cast((x, 0.0), (0.0, 1.0), 4000.0).unwrap();
        assert!((up(400.0).range_mm - D).abs() < 1e-3);
        assert!(up(400.0).incidence_rad.abs() < 1e-6);
        let at_1000 = D + 500.0 * turn.tan();
        assert!((up(1000.0).range_mm - at_1000).abs() < 1e-3);
        assert!((up(1000.0).incidence_rad - turn).abs() < 1e-5);
        let at_2000 = D + 1000.0 * turn.tan() - 500.0 * turn.tan();
        assert!(
            (up(2000.0).range_mm - at_2000).abs() < 1e-3,
            "{:?}",
            up(2000.0)
        );
        assert!((up(2000.0).incidence_rad - turn).abs() < 1e-5);
    }

    #[test]
    fn waves_are_a_sinusoid() {
        let (a, lambda) = (3.0_f32, 1600.0_f32);
        let w = wall(WallShape {
            wave_amplitude_mm: a,
            wave_length_mm: lambda,
            ..WallShape::STRAIGHT
        });
        for x in [0.0_f32, 200.0, 400.0, 1234.0] {
            let k = core::f32::consts::TAU / lambda;
            let hit = w.cast((x, 100.0), (0.0, 1.0), 4000.0).unwrap();
            let expected = D - 100.0 + a * (k * x).sin();
            assert!((hit.range_mm - expected).abs() < 2e-3, "{x}: {hit:?}");
            let slope = a * k * (k * x).cos();
            assert!((hit.incidence_rad - slope.abs().atan()).abs() < 1e-5);
        }
    }

    #[test]
    fn roughness_has_its_rms_and_correlation() {
        let (sigma, ell) = (2.0_f32, 150.0_f32);
        let shape = WallShape {
            roughness_mm: sigma,
            roughness_length_mm: ell,
            roughness_seed: 7,
            ..WallShape::STRAIGHT
        };
        let w = wall(shape);
        let n = 400_000;
        let step = 5.0_f64;
        let profile: Vec<f64> = (0..n)
            .map(|i| f64::from(w.offset((i as f64 * step) as f32 - 1.0e6).unwrap().0))
            .collect();
        let var = profile.iter().map(|f| f * f).sum::<f64>() / n as f64;
        // The long-run RMS is σ for every draw of the phases.
        assert!(
            (var.sqrt() - f64::from(sigma)).abs() < 0.03 * f64::from(sigma),
            "{}",
            var.sqrt()
        );
        // The correlation at a lag ℓ: the quadrature of exp(−1/2).
        let lag = (f64::from(ell) / step) as usize;
        let cov = profile
            .iter()
            .zip(&profile[lag..])
            .map(|(a, b)| a * b)
            .sum::<f64>()
            / (n - lag) as f64;
        let expected = HALF_NORMAL_QUANTILES
            .iter()
            .map(|u| f64::from(*u).cos())
            .sum::<f64>()
            / ROUGHNESS_MODES as f64;
        assert!((expected - (-0.5_f64).exp()).abs() < 5e-3);
        assert!(
            (cov / var - expected).abs() < 0.03,
            "{} vs {expected}",
            cov / var
        );
        // The wall is the seed's: the same seed, the same wall.
        assert_eq!(wall(shape).offset(321.0), w.offset(321.0));
        let other = wall(WallShape {
            roughness_seed: 8,
            ..shape
        });
        assert_ne!(other.offset(321.0), w.offset(321.0));
        // A beam meets the rough wall where the profile says.
        let hit = w.cast((250.0, 0.0), beam(0.1), 4000.0).unwrap();
        let x = 250.0 + hit.range_mm * 0.1_f32.sin();
        let (f, _) = w.offset(x).unwrap();
        assert!((hit.range_mm * 0.1_f32.cos() - (D + f)).abs() < 2e-3);
    }

    #[test]
    fn bad_shapes_name_the_field() {
        let bad = |s: WallShape| s.validate().unwrap_err();
        assert_eq!(bad(arc(500.0)), "radius_mm");
        assert_eq!(bad(arc(f32::NAN)), "radius_mm");
        let kink = |at_mm, angle_rad| Some(Kink { at_mm, angle_rad });
        let kinks = |k| WallShape {
            kinks: k,
            ..WallShape::STRAIGHT
        };
        assert_eq!(
            bad(kinks([kink(10.0, 0.1), kink(5.0, 0.1), None, None])),
            "kinks"
        );
        assert_eq!(
            bad(kinks([kink(10.0, 0.5), kink(20.0, 0.5), None, None])),
            "kinks"
        );
        assert!(
            kinks([kink(10.0, 0.5), kink(20.0, -0.5), None, None])
                .validate()
                .is_ok()
        );
        assert_eq!(
            bad(WallShape {
                wave_length_mm: 0.0,
                ..WallShape::STRAIGHT
            }),
            "wave_length_mm"
        );
        assert_eq!(
            bad(WallShape {
                roughness_length_mm: 0.5,
                ..WallShape::STRAIGHT
            }),
            "roughness_length_mm"
        );
        assert_eq!(
            bad(WallShape {
                roughness_mm: -1.0,
                ..WallShape::STRAIGHT
            }),
            "roughness_mm"
        );
    }

    /// However fine the wall and far the search, a beam's search ends: a
    /// grazing beam on a 1 mm-rough wall either finds it or gives up.
    #[test]
    fn every_search_ends() {
        let w = wall(WallShape {
            roughness_mm: 0.5,
            roughness_length_mm: MIN_FEATURE_MM,
            ..WallShape::STRAIGHT
        });
        for angle in [1.5_f32, 1.2, 0.3] {
            let _ = w.cast((0.0, 0.0), beam(angle), 1e30);
        }
        // Near the normal it is found as on any wall.
        let hit = w.cast((0.0, 0.0), beam(0.01), 4000.0).unwrap();
        assert!((hit.range_mm - D).abs() < 3.0, "{hit:?}");
    }
}
