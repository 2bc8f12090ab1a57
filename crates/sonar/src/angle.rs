//! Angles without trigonometric functions: the estimator's per-ping path
//! carries the sine and cosine it needs instead of calling `sinf`, `cosf`,
//! `sincosf` or `tanf`.
//!
//! `libm`'s single-precision trigonometry evaluates its kernels in `f64`
//! (musl's design); on a single-precision FPU (Cortex-M4F) that is soft
//! double arithmetic, about 27 000 instructions and 9.6 KB of flash for the
//! estimator (`docs/firmware.md`). Two facts make it unnecessary here:
//!
//! * **Pair angles are algebraic.** A pair of ranges gives `φ = atan(t)` with
//!   the slope `t = (r_R − r_F)/L` (geometry, B2), so
//!   `cos φ = 1/√(1 + t²)` and `sin φ = t/√(1 + t²)` exactly
//!   ([`SinCos::of_slope`]); `tan φ` is `t` itself.
//! * **Every other angle is such an angle turned by odometry**, `φ ± δ` with
//!   `δ = ω·τ` the yaw over a ping interval or since the last good pair.
//!   The angle-addition formulas need only `sin δ` and `1 − cos δ`, and the
//!   propagation (B5) needs `sin δ/δ` and `(1 − cos δ)/δ`; all four come from
//!   the Taylor series of `sin` and `cos` at `δ/2` ([`Turn::new`]), which
//!   are exact to f32 rounding for `|δ| ≤ π` (the propagation rejects
//!   `|δ| > 2.8` anyway: both ends of a propagation lie within ±1.4 rad).
//!
//! Everything is plain `f32` arithmetic and `crosstrack_fpu::sqrtf`
//! (correctly rounded: the FPU's instruction on the target, `libm` on the
//! host), so the host and the target compute the same bits. The tests
//! below check each function against `libm`'s trigonometry over its range.

/// An angle carried as its sine and cosine (dimensionless).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct SinCos {
    pub(crate) sin: f32,
    pub(crate) cos: f32,
}

impl SinCos {
    /// The angle 0.
    pub(crate) const ZERO: Self = Self { sin: 0.0, cos: 1.0 };

    /// `(sin φ, cos φ)` of `φ = atan(t)` (in `(−π/2, π/2)`) for the slope
    /// `t` (dimensionless): `t/√(1 + t²)` and `1/√(1 + t²)`, within 2 ulp of
    /// the exact values. For `|t| > 1.8e19` (`t²` overflows) the limits
    /// `(±1, 1/|t|)`; NaN gives NaN.
    pub(crate) fn of_slope(t: f32) -> Self {
        let t2 = t * t;
        if t2.is_infinite() {
            return Self {
                sin: 1.0_f32.copysign(t),
                cos: 1.0 / t.abs(),
            };
        }
        let r = crosstrack_fpu::sqrtf(1.0 + t2);
        Self {
            sin: t / r,
            cos: 1.0 / r,
        }
    }

    /// The angle turned by `turn`: `φ + δ`, by the angle-addition formulas
    /// written as increments (`sin φ + (cos φ·sin δ − sin φ·(1 − cos δ))`),
    /// so that a small turn only perturbs the last bits.
    pub(crate) fn turned(self, turn: &Turn) -> Self {
        let (s, v) = (turn.sin(), turn.versine());
        Self {
            sin: self.sin + (self.cos * s - self.sin * v),
            cos: self.cos - (self.sin * s + self.cos * v),
        }
    }
}

/// A turn by `δ` (rad), through `sin δ/δ` and `(1 − cos δ)/δ`, which are
/// smooth through `δ = 0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Turn {
    /// `δ`, rad.
    pub(crate) rad: f32,
    /// `sin δ/δ` (1 at `δ = 0`).
    pub(crate) sinc: f32,
    /// `(1 − cos δ)/δ` (0 at `δ = 0`; odd in `δ`).
    pub(crate) versc: f32,
}

/// `1/n!` as f32 constants for the series below.
const INV_3F: f32 = 1.0 / 6.0;
const INV_5F: f32 = 1.0 / 120.0;
const INV_7F: f32 = 1.0 / 5_040.0;
const INV_9F: f32 = 1.0 / 362_880.0;
const INV_11F: f32 = 1.0 / 39_916_800.0;
const INV_13F: f32 = 1.0 / 6_227_020_800.0;
const INV_2F: f32 = 0.5;
const INV_4F: f32 = 1.0 / 24.0;
const INV_6F: f32 = 1.0 / 720.0;
const INV_8F: f32 = 1.0 / 40_320.0;
const INV_10F: f32 = 1.0 / 3_628_800.0;
const INV_12F: f32 = 1.0 / 479_001_600.0;
const INV_14F: f32 = 1.0 / 87_178_291_200.0;

/// Below this `z = h²` (`|δ| ≤ 2e-3` rad, the usual turn between two
/// pings) the Horner levels from `1/5!` and `1/4!` inwards round to their
/// constants exactly: `z·(1/7!)·(1 + 1e-4) < 2.0e-10` is below half an ulp
/// of `1/5!` (4.7e-10) and `z·(1/6!)·(1 + 1e-4) < 1.4e-9` below half an ulp
/// of `1/4!` (1.9e-9). [`series_small`] is then [`series`] bit for bit.
const SMALL_Z: f32 = 1e-6;

/// `(sin h/h, cos h)` from `z = h²`: the Taylor series to `h¹²` and `h¹⁴`,
/// by Horner in `z`.
fn series(z: f32) -> (f32, f32) {
    let sinc_h = 1.0
        - z * (INV_3F - z * (INV_5F - z * (INV_7F - z * (INV_9F - z * (INV_11F - z * INV_13F)))));
    let cos_h = 1.0
        - z * (INV_2F
            - z * (INV_4F
                - z * (INV_6F - z * (INV_8F - z * (INV_10F - z * (INV_12F - z * INV_14F))))));
    (sinc_h, cos_h)
}

/// [`series`] for `0 ≤ z ≤ SMALL_Z`, where its inner levels are constants.
fn series_small(z: f32) -> (f32, f32) {
    (
        1.0 - z * (INV_3F - z * INV_5F),
        1.0 - z * (INV_2F - z * INV_4F),
    )
}

impl Turn {
    /// No turn.
    #[cfg(test)]
    pub(crate) const NONE: Self = Self {
        rad: 0.0,
        sinc: 1.0,
        versc: 0.0,
    };

    /// The turn by `rad` (rad), for `|rad| ≤ π`; NaN fields beyond (and for
    /// NaN), which every caller turns into a rejected propagation.
    ///
    /// With `h = δ/2`: `sin δ/δ = (sin h/h)·cos h` and
    /// `(1 − cos δ)/δ = 2·sin²h/δ = h·(sin h/h)²`, where `sin h/h` and
    /// `cos h` are their Taylor series to `h¹²` and `h¹⁴`, evaluated by
    /// Horner in `h²`. For `|h| ≤ π/2` the first omitted terms are below
    /// `(π/2)¹⁴/15! = 4.3e-10` and `(π/2)¹⁶/16! = 6.6e-11`, far below f32
    /// rounding (`2⁻²⁴ = 6e-8`): the result is exact to a few ulp (the tests
    /// check it against `libm`).
    pub(crate) fn new(rad: f32) -> Self {
        let in_range = rad.abs() <= core::f32::consts::PI; // false for NaN
        if !in_range {
            return Self {
                rad,
                sinc: f32::NAN,
                versc: f32::NAN,
            };
        }
        let h = 0.5 * rad;
        let z = h * h;
        let (sinc_h, cos_h) = if z <= SMALL_Z {
            series_small(z)
        } else {
            series(z)
        };
        Self {
            rad,
            sinc: sinc_h * cos_h,
            versc: h * sinc_h * sinc_h,
        }
    }

    /// The opposite turn, `−δ` (`sinc` is even, `versc` odd).
    pub(crate) fn reversed(&self) -> Self {
        Self {
            rad: -self.rad,
            sinc: self.sinc,
            versc: -self.versc,
        }
    }

    /// `sin δ`.
    pub(crate) fn sin(&self) -> f32 {
        self.rad * self.sinc
    }

    /// `1 − cos δ` (small and accurate for small `δ`, unlike `1 − cos δ`
    /// computed from `cos δ`).
    pub(crate) fn versine(&self) -> f32 {
        self.rad * self.versc
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The short series is the full one, bit for bit, on `[0, SMALL_Z]`:
    /// every float from 0 to 1e-12, then a stride up to the bound.
    #[test]
    #[cfg_attr(miri, ignore = "heavy under Miri: 2 million series")]
    fn short_series_is_the_full_one_for_small_turns() {
        let tiny = 0..1e-12_f32.to_bits();
        let rest = (1e-12_f32.to_bits()..=SMALL_Z.to_bits()).step_by(97);
        for bits in tiny.step_by(509).chain(rest).chain([SMALL_Z.to_bits()]) {
            let z = f32::from_bits(bits);
            let (a, b) = (series_small(z), series(z));
            assert_eq!(
                (a.0.to_bits(), a.1.to_bits()),
                (b.0.to_bits(), b.1.to_bits()),
                "{z}"
            );
        }
    }

    const EPS: f64 = f32::EPSILON as f64;

    /// `|a − b|` in ulp: units of the spacing of f32 numbers at `scale`.
    fn ulps(a: f32, b: f64, scale: f64) -> f64 {
        let ulp = EPS * 2f64.powi(scale.abs().log2().floor() as i32);
        (f64::from(a) - b).abs() / ulp
    }

    /// `2n + 1` evenly spaced angles in `[−max, max]`.
    fn angles(max: f32, n: i32) -> impl Iterator<Item = f32> {
        (-n..=n).map(move |k| max * k as f32 / n as f32)
    }

    /// The worst errors of `sin δ`, `cos δ` (absolute, in units of
    /// `f32::EPSILON`, against f64 and against libm's `sinf`/`cosf`) and of
    /// `sin δ/δ`, `(1 − cos δ)/δ` (in ulp of their value) for `|δ| <= max`.
    fn worst_turn_errors(max: f32) -> [f64; 6] {
        let mut worst = [0.0_f64; 6];
        let tiny = [1e-30, -1e-30, 1e-10, f32::MIN_POSITIVE];
        for x in angles(max, 50_000).chain(angles(1e-3, 1_000)).chain(tiny) {
            let t = Turn::new(x);
            let (sin, cos) = (t.sin(), 1.0 - t.versine());
            let xd = f64::from(x);
            let (s, c) = (xd.sin(), xd.cos());
            let mut errors = [
                (f64::from(sin) - s).abs() / EPS,
                (f64::from(cos) - c).abs() / EPS,
                f64::from((sin - libm::sinf(x)).abs()) / EPS,
                f64::from((cos - libm::cosf(x)).abs()) / EPS,
                0.0,
                0.0,
            ];
            if x != 0.0 {
                // 1 − cos x loses its digits in f64 below 1e-4: the series there.
                let v = if xd.abs() < 1e-4 {
                    xd / 2.0 - xd.powi(3) / 24.0
                } else {
                    (1.0 - c) / xd
                };
                errors[4] = ulps(t.sinc, s / xd, s / xd);
                errors[5] = ulps(t.versc, v, v);
            }
            for (w, e) in worst.iter_mut().zip(errors) {
                *w = w.max(e);
            }
        }
        worst
    }

    #[test]
    fn turn_matches_libm_over_its_range() {
        // (max |δ|, bound on the four absolute errors, on sinc's and on
        // versc's relative error), each a little above the measured worst
        // case. Within ±1 rad (every practical turn: ω·τ is 0.4 rad at
        // 5 rad/s over 80 ms) sin δ and cos δ are within 1 EPSILON of exact
        // and of libm. Towards ±π sin δ/δ → 0 and loses its relative (not
        // its absolute) accuracy, and 1 − cos δ → 2 (5 EPSILON is 2.5 ulp
        // of 2); the propagation only uses |δ| <= 2.8.
        let bounds = [
            (0.5, 0.5, 1.5, 2.2),
            (1.0, 1.0, 1.5, 2.2),
            (2.8, 4.5, 7.5, 3.1),
            (core::f32::consts::PI, 5.0, f64::INFINITY, 3.2),
        ];
        for (max, abs, sinc, versc) in bounds {
            let w = worst_turn_errors(max);
            assert!(
                w[..4].iter().all(|&e| e <= abs) && w[4] <= sinc && w[5] <= versc,
                "|δ| <= {max}: {w:?}"
            );
        }
        assert_eq!(Turn::new(0.0), Turn::NONE);
    }

    #[test]
    fn turn_outside_its_range_is_nan() {
        for x in [3.2_f32, -3.2, 100.0, f32::INFINITY, f32::NAN] {
            let t = Turn::new(x);
            assert!(t.sinc.is_nan() && t.versc.is_nan(), "{x}");
        }
        assert_eq!(SinCos::ZERO.turned(&Turn::NONE), SinCos::ZERO);
    }

    #[test]
    fn slope_matches_libm() {
        let mut worst = 0.0_f64;
        for k in -20_000..=20_000 {
            // Slopes up to ±6 (±1.41 rad), denser near 0.
            let t = 6.0 * (k as f32 / 20_000.0).powi(3);
            let sc = SinCos::of_slope(t);
            let phi = f64::from(t).atan();
            if t != 0.0 {
                worst = worst.max(ulps(sc.sin, phi.sin(), phi.sin()));
            }
            worst = worst.max(ulps(sc.cos, phi.cos(), phi.cos()));
            // libm's sincosf(atanf(t)), the form this replaces, carries the
            // error of atanf as well: it is the less accurate of the two.
            let (s, c) = libm::sincosf(libm::atanf(t));
            assert!(f64::from((sc.sin - s).abs()) <= 2.0 * EPS, "{t}");
            assert!(f64::from((sc.cos - c).abs()) <= 2.0 * EPS, "{t}");
        }
        assert!(worst <= 2.0, "{worst} ulp");
        let big = SinCos::of_slope(-1e30);
        assert_eq!(big.sin.to_bits(), (-1.0_f32).to_bits());
        assert!((big.cos - 1e-30).abs() < 1e-36);
        assert!(SinCos::of_slope(f32::NAN).sin.is_nan());
        assert!(SinCos::of_slope(f32::NAN).cos.is_nan());
    }

    #[test]
    fn turning_matches_the_sum_formulas() {
        // Measured: 4.2 against f64 and 4 against libm for the extremes
        // (|φ| = 1.4 turned by 2.8); 6 for a turn and back.
        let mut worst = [0.0_f64; 3];
        for phi in angles(1.4, 200) {
            let t = libm::tanf(phi);
            let sc = SinCos::of_slope(t);
            for d in angles(2.8, 200).chain(angles(0.01, 50)) {
                let turn = Turn::new(d);
                let turned = sc.turned(&turn);
                let exact = f64::from(t).atan() + f64::from(d);
                let (s, c) = libm::sincosf(libm::atanf(t) + d);
                let back = turned.turned(&turn.reversed());
                let errors = [
                    (f64::from(turned.sin) - exact.sin())
                        .abs()
                        .max((f64::from(turned.cos) - exact.cos()).abs()),
                    f64::from((turned.sin - s).abs().max((turned.cos - c).abs())),
                    f64::from((back.sin - sc.sin).abs().max((back.cos - sc.cos).abs())),
                ];
                for (w, e) in worst.iter_mut().zip(errors) {
                    *w = w.max(e / EPS);
                }
            }
        }
        let [exact, libm, back] = worst;
        assert!(exact <= 4.5 && libm <= 4.5 && back <= 6.5, "{worst:?}");
    }
}
