//! A quadrature counter: a timer in encoder mode (STM32 `TIMx` with
//! `SMS = 011`, an nRF `QDEC`, an RP2040 PIO program) or an external
//! counter chip, counting the 4× decoded edges of one track's encoder.
//!
//! # For driver implementers
//!
//! Return the hardware counter as it is, in the low
//! [`QuadratureCounter::width_bits`] bits (16 for most timers, 32 for
//! STM32 `TIM2`/`TIM5`); do not extend, filter or reset it. Counting up must
//! mean the track moving forward (swap the channels, or set the timer's
//! polarity bit, if it does not). Configure the input filter so that the
//! counter cannot count more than `2^(width−1) − 1` edges between two reads
//! of the loop that extends it (see [`Extension`]): that is what makes the
//! extension exact at *every* speed the timer can see, not only at the
//! speeds the robot reaches.
//!
//! # For controller code
//!
//! Read the counter at a fixed rate and feed each reading to an
//! [`Extension`], which keeps the unwrapped `i64` count that
//! [`crate::track_drive::TrackDrive::position`] reports. A 16-bit timer read
//! at 1 kHz follows up to 32 767 counts per ms (32.8 M counts/s, 273
//! sprocket revolutions per second at 120 000 counts per revolution).

/// What kind of failure a counter reported.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum ErrorKind {
    /// The bus to an external counter failed.
    Bus,
    /// The counter reports an encoder fault (a lost channel, an illegal
    /// transition its decoder saw).
    Fault,
    /// Anything else.
    Other,
}

impl core::fmt::Display for ErrorKind {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            Self::Bus => "counter bus error",
            Self::Fault => "encoder fault",
            Self::Other => "counter error",
        })
    }
}

impl core::error::Error for ErrorKind {}

crate::error_scaffold!("quadrature counter");

/// A hardware quadrature counter of [`QuadratureCounter::width_bits`] bits.
pub trait QuadratureCounter: ErrorType {
    /// The counter now, counts modulo `2^width` (bits above the width are
    /// ignored).
    ///
    /// # Errors
    /// `Bus` or `Fault`.
    fn count(&mut self) -> Result<u32, Self::Error>;

    /// The counter's width, bits, 2…32.
    fn width_bits(&self) -> u8;
}

impl<T: QuadratureCounter + ?Sized> QuadratureCounter for &mut T {
    fn count(&mut self) -> Result<u32, Self::Error> {
        T::count(self)
    }
    fn width_bits(&self) -> u8 {
        T::width_bits(self)
    }
}

/// A counter's readings extended to an unwrapped `i64` count.
///
/// Each reading is compared with the previous one modulo `2^width`, and the
/// difference taken as the signed value nearest zero: exact while the
/// counter moves **less than `2^(width−1)` counts between two readings**,
/// in either direction, across any number of wraps. The first reading only
/// sets the reference (the count starts at 0).
///
/// ```
/// use crosstrack_hal::encoder::Extension;
///
/// let mut e = Extension::new(16).unwrap();
/// assert_eq!(e.update(65_530), 0);      // the reference
/// assert_eq!(e.update(4), 10);          // across the wrap, forward
/// assert_eq!(e.update(65_000), -530);   // and back: 10 − 540
/// assert_eq!(e.max_step(), 32_767);     // counts per reading
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Extension {
    /// `32 − width`: a difference shifted up by this much is a signed
    /// 32-bit value, and shifted back down (arithmetically) the nearest one.
    shift: u32,
    last: Option<u32>,
    total: i64,
}

impl Extension {
    /// An extension for a `width_bits`-bit counter; `None` outside 2…32.
    #[must_use]
    pub const fn new(width_bits: u8) -> Option<Self> {
        if width_bits < 2 || width_bits > 32 {
            return None;
        }
        Some(Self {
            shift: 32_u32.wrapping_sub(width_bits as u32),
            last: None,
            total: 0,
        })
    }

    /// Adds a reading (low bits only); returns the unwrapped count.
    pub fn update(&mut self, raw: u32) -> i64 {
        let raw = raw.wrapping_shl(self.shift);
        if let Some(last) = self.last {
            // The difference in the counter's top bits, as a signed value:
            // its arithmetic shift back is the step nearest zero.
            let step = raw
                .wrapping_sub(last)
                .cast_signed()
                .wrapping_shr(self.shift);
            self.total = self.total.saturating_add(i64::from(step));
        }
        self.last = Some(raw);
        self.total
    }

    /// The unwrapped count of the last reading, counts.
    #[must_use]
    pub const fn count(&self) -> i64 {
        self.total
    }

    /// Forgets the reference: the next reading sets it and the count stays
    /// where it is (after the counter was reset or reprogrammed).
    pub fn rebase(&mut self) {
        self.last = None;
    }

    /// The largest move between two readings that is followed exactly,
    /// counts: `2^(width−1) − 1`.
    #[must_use]
    pub const fn max_step(&self) -> u32 {
        u32::MAX.wrapping_shr(self.shift.wrapping_add(1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A counter of `bits` bits at `true_count`, as the hardware shows it.
    fn raw(true_count: i64, bits: u8) -> u32 {
        (true_count.rem_euclid(1_i64 << bits)) as u32
    }

    #[test]
    fn follows_any_walk_of_steps_below_half_range() {
        for bits in [2_u8, 3, 8, 16, 24, 32] {
            let mut e = Extension::new(bits).unwrap();
            let max = i64::from(e.max_step());
            let mut truth = -3_i64 << bits.min(20);
            e.update(raw(truth, bits));
            let start = truth;
            let mut x = 0x2545_f491_u64;
            for _ in 0..10_000 {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                let step = (x % (2 * max as u64 + 1)) as i64 - max;
                truth += step;
                assert_eq!(e.update(raw(truth, bits)), truth - start, "{bits} bits");
            }
        }
    }

    #[test]
    fn a_step_of_half_the_range_or_more_is_ambiguous() {
        // 2^15 counts forward on 16 bits reads as 2^15 backward: the
        // documented limit is where the extension stops being exact.
        let mut e = Extension::new(16).unwrap();
        e.update(0);
        assert_eq!(e.update(1 << 15), -(1 << 15));
        let mut e = Extension::new(16).unwrap();
        e.update(0);
        assert_eq!(e.update((1 << 15) - 1), (1 << 15) - 1);
    }

    #[test]
    fn widths_outside_2_to_32_are_refused_and_high_bits_ignored() {
        assert!(Extension::new(1).is_none());
        assert!(Extension::new(33).is_none());
        let mut e = Extension::new(16).unwrap();
        e.update(0xABCD_0005);
        assert_eq!(e.update(0x0000_0007), 2);
        e.rebase();
        assert_eq!(e.update(100), 2, "a rebase keeps the count");
        assert_eq!(e.update(90), -8);
    }
}
