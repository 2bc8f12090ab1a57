//! Small numeric helpers shared by the modules: input checks that name what
//! they reject, a clamp that cannot panic, angle wrapping, and `sinc`.

use crate::error::{Error, Result};
use crate::time::Duration;

/// `x` if it is finite, else `Err(InvalidInput(name))`.
pub(crate) fn finite_input(x: f32, name: &'static str) -> Result<f32> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(Error::InvalidInput(name))
    }
}

/// `x` if it is finite and `|x| <= limit`, else `Err(InvalidInput(name))`;
/// `limit` finite (a constant or a validated parameter), so that the one
/// comparison rejects infinities, and NaN by failing.
pub(crate) fn bounded_input(x: f32, limit: f32, name: &'static str) -> Result<f32> {
    if libm::fabsf(x) <= limit {
        Ok(x)
    } else {
        Err(Error::InvalidInput(name))
    }
}

/// `x` if it is finite, else `Err(InvalidParameter(name))`.
pub(crate) fn finite_param(x: f32, name: &'static str) -> Result<f32> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(Error::InvalidParameter(name))
    }
}

/// `x` if it is finite and `> 0`, else `Err(InvalidParameter(name))`.
pub(crate) fn positive_param(x: f32, name: &'static str) -> Result<f32> {
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        Err(Error::InvalidParameter(name))
    }
}

/// `x` if it is finite and `>= 0`, else `Err(InvalidParameter(name))`.
pub(crate) fn non_negative_param(x: f32, name: &'static str) -> Result<f32> {
    if x.is_finite() && x >= 0.0 {
        Ok(x)
    } else {
        Err(Error::InvalidParameter(name))
    }
}

/// `true` when every `x` is finite: `x·0` is `±0` for a finite `x` and NaN
/// for an infinity or a NaN, and a sum with a NaN is NaN (one
/// multiplication and one addition per value, no branch).
pub(crate) fn all_finite<const N: usize>(xs: [f32; N]) -> bool {
    xs.iter().fold(0.0_f32, |acc, &x| acc + x * 0.0) == 0.0
}

/// `x` limited to `[lo, hi]`. Unlike `f32::clamp` it never panics: with
/// `lo > hi` it returns `lo`-or-`hi` by the comparisons below, and a NaN `x`
/// comes back as NaN (callers check finiteness first).
pub(crate) fn clamp(x: f32, lo: f32, hi: f32) -> f32 {
    if x < lo {
        lo
    } else if x > hi {
        hi
    } else {
        x
    }
}

/// `a` wrapped to `(-pi, pi]`, radians.
pub(crate) fn wrap_angle(a: f32) -> f32 {
    let w = libm::remainderf(a, core::f32::consts::TAU);
    if w <= -core::f32::consts::PI {
        w + core::f32::consts::TAU
    } else {
        w
    }
}

/// `sin(x)/x`, exact to f32 rounding and smooth through `x = 0`.
pub(crate) fn sinc(x: f32) -> f32 {
    let x2 = x * x;
    if x2 < 1e-4 {
        // Taylor series: the next term, x^6/5040, is below 2e-16 here.
        1.0 - x2 / 6.0 + x2 * x2 / 120.0
    } else {
        libm::sinf(x) / x
    }
}

/// A time step in seconds, rejecting zero and steps longer than `max`.
pub(crate) fn step_secs(dt: Duration, max: Duration) -> Result<f32> {
    if dt.is_zero() || dt > max {
        Err(Error::InvalidTimeStep {
            dt_us: dt.as_micros(),
            max_us: max.as_micros(),
        })
    } else {
        Ok(dt.as_secs_f32())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f32::consts::PI;

    #[test]
    fn all_finite_rejects_any_nan_or_infinity() {
        let finite = [
            0.0,
            -0.0,
            f32::MAX,
            -f32::MAX,
            f32::MIN_POSITIVE,
            1e-45,
            -3.5,
        ];
        assert!(all_finite(finite));
        assert!(all_finite::<0>([]));
        for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            for i in 0..finite.len() {
                let mut xs = finite;
                xs[i] = bad;
                assert!(!all_finite(xs), "{xs:?}");
            }
        }
    }

    /// Each check passes its value through unchanged and names what it
    /// rejects, with the right kind of error.
    #[test]
    fn checks_pass_values_through_and_name_rejects() {
        let pass = [-2.5_f32, 0.0, 3.25];
        for x in pass {
            assert_eq!(finite_input(x, "x").map(f32::to_bits), Ok(x.to_bits()));
            assert_eq!(finite_param(x, "x").map(f32::to_bits), Ok(x.to_bits()));
            assert_eq!(
                bounded_input(x, 4.0, "x").map(f32::to_bits),
                Ok(x.to_bits())
            );
        }
        assert_eq!(
            positive_param(3.25, "p").map(f32::to_bits),
            Ok(3.25_f32.to_bits())
        );
        assert_eq!(
            non_negative_param(0.0, "n").map(f32::to_bits),
            Ok(0.0_f32.to_bits())
        );
        assert_eq!(
            bounded_input(4.0, 4.0, "b").map(f32::to_bits),
            Ok(4.0_f32.to_bits())
        );
        assert_eq!(bounded_input(-4.5, 4.0, "b"), Err(Error::InvalidInput("b")));
        assert_eq!(finite_input(f32::NAN, "i"), Err(Error::InvalidInput("i")));
        assert_eq!(
            finite_param(f32::INFINITY, "q"),
            Err(Error::InvalidParameter("q"))
        );
        assert_eq!(positive_param(0.0, "p"), Err(Error::InvalidParameter("p")));
        assert_eq!(
            non_negative_param(-1e-30, "n"),
            Err(Error::InvalidParameter("n"))
        );
        assert_eq!(
            non_negative_param(f32::NAN, "n"),
            Err(Error::InvalidParameter("n"))
        );
    }

    #[test]
    fn wrap_is_half_open() {
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-5);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-6);
        assert!((wrap_angle(0.5) - 0.5).abs() < 1e-7);
        assert!((wrap_angle(-0.5 - 4.0 * PI) + 0.5).abs() < 1e-5);
        assert!(wrap_angle(f32::NAN).is_nan());
    }

    #[test]
    fn sinc_is_continuous() {
        for &x in &[1e-3_f32, 9.9e-3, 1.01e-2, 0.1, 1.0] {
            let xd = f64::from(x);
            assert!(
                (f64::from(sinc(x)) - libm::sin(xd) / xd).abs() < 1e-6,
                "{x}"
            );
        }
        assert!((sinc(0.0) - 1.0).abs() < f32::EPSILON);
    }

    #[test]
    fn clamp_never_panics() {
        assert!((clamp(5.0, 0.0, 1.0) - 1.0).abs() < f32::EPSILON);
        assert!((clamp(-5.0, 0.0, 1.0)).abs() < f32::EPSILON);
        assert!(clamp(f32::NAN, 0.0, 1.0).is_nan());
        let _ = clamp(0.5, 1.0, 0.0);
    }
}
