//! Time as integer microseconds.
//!
//! Every controller in this crate takes the current [`Instant`] or the elapsed
//! [`Duration`] as an argument; none of them reads a clock. The same code
//! therefore runs against a hardware timer, a simulator's virtual clock, or a
//! test that advances time by hand.
//!
//! Both types count **microseconds** in a `u64` (an `Instant` since an
//! arbitrary epoch, usually boot): 584 000 years of range, exact arithmetic,
//! and no float rounding in the schedule. Arithmetic is explicit (`checked_*`
//! or `saturating_*`) so that nothing here can overflow or panic. Conversions
//! to seconds as `f32` are for the control laws, which work in SI-ish units.

use core::fmt;

/// A span of time, in whole microseconds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
pub struct Duration {
    micros: u64,
}

impl Duration {
    /// No time at all.
    pub const ZERO: Self = Self { micros: 0 };
    /// The longest representable span.
    pub const MAX: Self = Self { micros: u64::MAX };

    /// A span of `micros` microseconds.
    #[must_use]
    pub const fn from_micros(micros: u64) -> Self {
        Self { micros }
    }

    /// A span of `millis` milliseconds (saturates at [`Duration::MAX`]).
    #[must_use]
    pub const fn from_millis(millis: u64) -> Self {
        Self {
            micros: millis.saturating_mul(1_000),
        }
    }

    /// A span of `secs` seconds (saturates at [`Duration::MAX`]).
    #[must_use]
    pub const fn from_secs(secs: u64) -> Self {
        Self {
            micros: secs.saturating_mul(1_000_000),
        }
    }

    /// The span closest to `secs` seconds, or `None` when `secs` is negative,
    /// NaN or too large. Unlike `core::time::Duration::from_secs_f32` this
    /// never panics.
    #[must_use]
    pub fn from_secs_f32(secs: f32) -> Option<Self> {
        if secs.is_nan() || secs < 0.0 || !secs.is_finite() {
            return None;
        }
        let micros = libm::round(f64::from(secs) * 1e6);
        // u64::MAX is not exactly representable in f64; stay below 2^64.
        if micros >= 18_446_744_073_709_549_568.0 {
            return None;
        }
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let micros = micros as u64; // in range and non-negative: checked above
        Some(Self { micros })
    }

    /// The span in microseconds.
    #[must_use]
    pub const fn as_micros(self) -> u64 {
        self.micros
    }

    /// The span in whole milliseconds, rounded down.
    #[must_use]
    pub const fn as_millis(self) -> u64 {
        self.micros / 1_000
    }

    /// The span in seconds, as `f32` (exact below 16.7 s, then rounded to
    /// 24 significant bits).
    ///
    /// Whole seconds and microseconds are converted separately (so that
    /// spans of hours keep microsecond-level resolution in the fractional
    /// part before the final rounding) without any 64-bit division or
    /// 64-bit conversion: a 32-bit target does those in software (about
    /// 1 KB of code and 40–80 instructions a call on a Cortex-M4). The
    /// result is the same as `(µs / 10⁶) as f32 + (µs % 10⁶) as f32 · 10⁻⁶`
    /// computed in `u64`, bit for bit (the tests compare them).
    #[must_use]
    #[cfg_attr(target_os = "none", inline)]
    #[allow(clippy::cast_precision_loss)]
    pub fn as_secs_f32(self) -> f32 {
        // Below a second the whole part is 0 and `0.0 + f` is `f`: the
        // control periods take one conversion and one multiplication. On
        // bare metal (the Cortex-M4F) that is inlined and the rest is out of
        // line: the call and the registers the longer spans need cost more
        // than the conversion. On the host one function is shorter for its
        // callers (x86-64: the inlined path made the RLS and MRAC updates
        // 8 and 14 instructions longer).
        match u32::try_from(self.micros) {
            Ok(us) if us < 1_000_000 => us as f32 * 1e-6,
            _ => self.long_as_secs_f32(),
        }
    }

    /// [`Duration::as_secs_f32`] from a second on (s).
    #[cfg_attr(target_os = "none", inline(never))]
    #[cfg_attr(not(target_os = "none"), inline(always))]
    #[allow(clippy::cast_precision_loss)]
    fn long_as_secs_f32(self) -> f32 {
        let (whole, frac) = match u32::try_from(self.micros) {
            // Below 2³² µs (71 minutes) the hardware divider does it.
            Ok(us) => ((us / 1_000_000) as f32, us % 1_000_000),
            Err(_) => {
                let (whole, frac) = split_secs(self.micros);
                (u64_to_f32(whole), frac)
            }
        };
        whole + frac as f32 * 1e-6
    }

    /// `true` for a zero-length span.
    #[must_use]
    pub const fn is_zero(self) -> bool {
        self.micros == 0
    }

    /// `self + rhs`, or `None` on overflow.
    #[must_use]
    pub const fn checked_add(self, rhs: Self) -> Option<Self> {
        match self.micros.checked_add(rhs.micros) {
            Some(micros) => Some(Self { micros }),
            None => None,
        }
    }

    /// `self - rhs`, or `None` when `rhs > self`.
    #[must_use]
    pub const fn checked_sub(self, rhs: Self) -> Option<Self> {
        match self.micros.checked_sub(rhs.micros) {
            Some(micros) => Some(Self { micros }),
            None => None,
        }
    }

    /// `self + rhs`, saturating at [`Duration::MAX`].
    #[must_use]
    pub const fn saturating_add(self, rhs: Self) -> Self {
        Self {
            micros: self.micros.saturating_add(rhs.micros),
        }
    }

    /// `self - rhs`, saturating at [`Duration::ZERO`].
    #[must_use]
    pub const fn saturating_sub(self, rhs: Self) -> Self {
        Self {
            micros: self.micros.saturating_sub(rhs.micros),
        }
    }

    /// `self * n`, saturating at [`Duration::MAX`].
    #[must_use]
    pub const fn saturating_mul(self, n: u32) -> Self {
        Self {
            micros: self.micros.saturating_mul(n as u64),
        }
    }

    /// The smaller of the two spans.
    #[must_use]
    #[inline]
    pub fn min(self, other: Self) -> Self {
        core::cmp::min(self, other)
    }
}

impl fmt::Display for Duration {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} us", self.micros)
    }
}

/// A point in time: microseconds since an arbitrary epoch (usually boot).
///
/// Instants from different clocks must not be compared; the controllers only
/// ever subtract instants that came from the same source.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
pub struct Instant {
    micros: u64,
}

impl Instant {
    /// The epoch.
    pub const ZERO: Self = Self { micros: 0 };

    /// The instant `micros` microseconds after the epoch.
    #[must_use]
    pub const fn from_micros(micros: u64) -> Self {
        Self { micros }
    }

    /// The instant `millis` milliseconds after the epoch (saturating).
    #[must_use]
    pub const fn from_millis(millis: u64) -> Self {
        Self::ZERO.saturating_add(Duration::from_millis(millis))
    }

    /// Microseconds since the epoch.
    #[must_use]
    pub const fn as_micros(self) -> u64 {
        self.micros
    }

    /// Time since the epoch.
    #[must_use]
    pub const fn since_epoch(self) -> Duration {
        Duration::from_micros(self.micros)
    }

    /// `self + d`, or `None` on overflow.
    #[must_use]
    pub const fn checked_add(self, d: Duration) -> Option<Self> {
        match self.micros.checked_add(d.as_micros()) {
            Some(micros) => Some(Self { micros }),
            None => None,
        }
    }

    /// `self + d`, saturating at the last representable instant.
    #[must_use]
    pub const fn saturating_add(self, d: Duration) -> Self {
        Self {
            micros: self.micros.saturating_add(d.as_micros()),
        }
    }

    /// Time from `earlier` to `self`, or `None` if `earlier` is later.
    #[must_use]
    pub const fn checked_duration_since(self, earlier: Self) -> Option<Duration> {
        match self.micros.checked_sub(earlier.micros) {
            Some(micros) => Some(Duration::from_micros(micros)),
            None => None,
        }
    }

    /// Time from `earlier` to `self`, or zero if `earlier` is later.
    #[must_use]
    pub const fn saturating_duration_since(self, earlier: Self) -> Duration {
        Duration::from_micros(self.micros.saturating_sub(earlier.micros))
    }
}

impl fmt::Display for Instant {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "t+{} us", self.micros)
    }
}

/// `(µs / 10⁶, µs % 10⁶)` with 32-bit divisions only: `10⁶ = 2⁶·15 625`,
/// and dividing by `15 625 < 2¹⁶` goes digit by digit in base `2¹⁶`
/// (each step divides a remainder below `15 625·2¹⁶ < 2³²`).
#[allow(clippy::cast_possible_truncation)]
fn split_secs(micros: u64) -> (u64, u32) {
    const D: u32 = 15_625;
    let m = micros >> 6; // < 2⁵⁸: four digits of 16 bits
    let (mut q, mut r) = (0_u64, 0_u32);
    for shift in [48_u32, 32, 16, 0] {
        let digit = ((m >> shift) & 0xffff) as u32;
        let n = (r << 16) | digit; // r < D, so n < 2³²
        q = (q << 16) | u64::from(n / D);
        r = n % D;
    }
    // µs = 64·m + low and m = D·q + r, so µs = 10⁶·q + (64·r + low).
    (q, (r << 6) | (micros & 63) as u32)
}

/// `x as f32`, rounded to nearest (ties to even) like the `as` conversion,
/// through the 32-bit conversion: the top 32 bits of `x`, with a sticky bit
/// for the rest, rounded once, then scaled by a power of two (exact).
#[allow(clippy::cast_possible_truncation, clippy::cast_precision_loss)]
fn u64_to_f32(x: u64) -> f32 {
    if let Ok(small) = u32::try_from(x) {
        return small as f32;
    }
    let n = x.leading_zeros(); // < 32
    let top = x << n; // its top bit set
    let sticky = u32::from(top as u32 != 0); // below the rounding position
    let hi = (top >> 32) as u32 | sticky;
    // 2^(32 − n), between 2¹ and 2³², as an exact f32.
    let scale = f32::from_bits(159_u32.saturating_sub(n) << 23); // biased exponent 127 + 32 − n
    hi as f32 * scale
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constructors_agree() {
        assert_eq!(Duration::from_secs(2), Duration::from_millis(2_000));
        assert_eq!(Duration::from_millis(30), Duration::from_micros(30_000));
        assert_eq!(Duration::from_secs(u64::MAX), Duration::MAX);
        assert_eq!(Instant::from_millis(5).as_micros(), 5_000);
    }

    #[test]
    fn float_conversion_is_total() {
        assert_eq!(
            Duration::from_secs_f32(0.03),
            Some(Duration::from_millis(30))
        );
        assert_eq!(Duration::from_secs_f32(-1.0), None);
        assert_eq!(Duration::from_secs_f32(f32::NAN), None);
        assert_eq!(Duration::from_secs_f32(f32::INFINITY), None);
        assert_eq!(Duration::from_secs_f32(f32::MAX), None);
        assert_eq!(Duration::from_secs_f32(-0.0), Some(Duration::ZERO));
        assert!((Duration::from_millis(500).as_secs_f32() - 0.5).abs() < 1e-9);
        // Hours keep millisecond resolution.
        let long = Duration::from_micros(36_000_000_000 + 1_000);
        assert!((long.as_secs_f32() - 36_000.001).abs() < 4e-3);
    }

    #[test]
    fn arithmetic_never_overflows() {
        let t = Instant::from_micros(u64::MAX - 1);
        assert_eq!(t.checked_add(Duration::from_micros(2)), None);
        assert_eq!(t.saturating_add(Duration::MAX).as_micros(), u64::MAX);
        let a = Instant::from_millis(10);
        let b = Instant::from_millis(40);
        assert_eq!(b.checked_duration_since(a), Some(Duration::from_millis(30)));
        assert_eq!(a.checked_duration_since(b), None);
        assert_eq!(a.saturating_duration_since(b), Duration::ZERO);
        assert_eq!(
            Duration::MAX.saturating_add(Duration::from_micros(1)),
            Duration::MAX
        );
        assert_eq!(Duration::ZERO.checked_sub(Duration::from_micros(1)), None);
        assert_eq!(
            Duration::from_millis(30).saturating_mul(3),
            Duration::from_millis(90)
        );
    }

    /// Every operation at an ordinary value and at its edges, exactly.
    #[test]
    fn every_operation_has_its_exact_value() {
        let d = |us| Duration::from_micros(us);
        assert_eq!(Duration::from_millis(3).as_micros(), 3_000);
        assert_eq!(Duration::from_secs(3).as_micros(), 3_000_000);
        assert_eq!(d(2_999).as_millis(), 2, "whole milliseconds, rounded down");
        assert_eq!(d(3_000).as_millis(), 3);
        assert!(Duration::ZERO.is_zero() && !d(1).is_zero());
        assert_eq!(d(5).checked_add(d(7)), Some(d(12)));
        assert_eq!(Duration::MAX.checked_add(d(1)), None);
        assert_eq!(d(7).checked_sub(d(5)), Some(d(2)));
        assert_eq!(d(7).saturating_sub(d(5)), d(2));
        assert_eq!(d(5).saturating_sub(d(7)), Duration::ZERO);
        assert_eq!(d(5).saturating_add(d(7)), d(12));
        assert_eq!(Duration::MAX.saturating_mul(2), Duration::MAX);
        assert_eq!(d(4).min(d(9)), d(4));
        assert_eq!(d(9).min(d(4)), d(4));
        // 0.75 s is exact in f32 on both sides of the split at one second.
        assert_eq!(d(1_750_000).as_secs_f32().to_bits(), 1.75_f32.to_bits());
        assert_eq!(d(750_000).as_secs_f32().to_bits(), 0.75_f32.to_bits());
        assert_eq!(Duration::from_secs_f32(1.5), Some(d(1_500_000)));
        assert_eq!(
            Duration::from_secs_f32(2.6e-6),
            Some(d(3)),
            "to the nearest"
        );
        assert_eq!(
            Duration::from_secs_f32(2.4e-6),
            Some(d(2)),
            "to the nearest"
        );

        let t = Instant::from_micros(1_000);
        assert_eq!(Instant::from_millis(1), t);
        assert_eq!(t.since_epoch(), d(1_000));
        assert_eq!(t.checked_add(d(500)), Some(Instant::from_micros(1_500)));
        assert_eq!(t.saturating_add(d(500)), Instant::from_micros(1_500));
        assert_eq!(
            Instant::from_micros(1_500).saturating_duration_since(t),
            d(500)
        );
    }

    /// The Display forms, which telemetry and error messages print.
    #[test]
    fn display_names_the_unit() {
        use core::fmt::Write;
        struct Buf([u8; 32], usize);
        impl Write for Buf {
            fn write_str(&mut self, s: &str) -> fmt::Result {
                let end = self.1 + s.len();
                self.0
                    .get_mut(self.1..end)
                    .ok_or(fmt::Error)?
                    .copy_from_slice(s.as_bytes());
                self.1 = end;
                Ok(())
            }
        }
        let mut b = Buf([0; 32], 0);
        write!(
            b,
            "{} / {}",
            Duration::from_millis(30),
            Instant::from_micros(7)
        )
        .unwrap();
        assert_eq!(&b.0[..b.1], b"30000 us / t+7 us");
    }

    /// The u64 formula that `as_secs_f32` replaces.
    #[allow(clippy::cast_precision_loss)]
    fn secs_by_u64_division(micros: u64) -> f32 {
        (micros / 1_000_000) as f32 + (micros % 1_000_000) as f32 * 1e-6
    }

    #[test]
    fn secs_without_64_bit_division_are_bit_identical() {
        extern crate std;
        use std::{vec, vec::Vec};
        let mut edges = vec![0, 1, 999_999, 1_000_000, u64::from(u32::MAX), u64::MAX];
        for k in 0..64 {
            let p = 1_u64 << k;
            edges.extend([p - 1, p, p.saturating_add(1), p.saturating_mul(3) / 2]);
        }
        // Ties in the u64 → f32 conversion (halfway cases, to even, and
        // just above them), as whole seconds and alone.
        for (a, b) in [(1_u64 << 24, 1_u64), (1 << 40, 1 << 16), (1 << 40, 3 << 16)] {
            for extra in [0, 1] {
                edges.push((a + b + extra) * 1_000_000);
            }
        }
        for (a, b) in [
            (1_u64 << 50, 1_u64 << 26),
            (1 << 63, 1 << 39),
            (1 << 63, 3 << 39),
        ] {
            for extra in [0, 1] {
                let x = a + b + extra;
                assert_eq!(u64_to_f32(x).to_bits(), (x as f32).to_bits(), "{x}");
            }
        }
        assert_eq!(u64_to_f32(u64::MAX).to_bits(), (u64::MAX as f32).to_bits());
        let mut x = 0x9e37_79b9_7f4a_7c15_u64;
        let mut random = Vec::new();
        // Miri interprets every instruction: a sample of the values there.
        let draws = if cfg!(miri) { 500 } else { 200_000 };
        for _ in 0..draws {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            // Every magnitude, not only the (mostly huge) uniform values.
            random.push(x >> (x % 64));
        }
        for us in edges.into_iter().chain(random) {
            let d = Duration::from_micros(us);
            assert_eq!(
                d.as_secs_f32().to_bits(),
                secs_by_u64_division(us).to_bits(),
                "{us} us"
            );
            let (q, r) = split_secs(us);
            assert_eq!((q, u64::from(r)), (us / 1_000_000, us % 1_000_000));
            assert_eq!(u64_to_f32(us).to_bits(), (us as f32).to_bits(), "{us}");
        }
    }
}
