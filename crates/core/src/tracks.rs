//! A value per track.

/// One value for the left track and one for the right, in the units the
/// using function documents (usually track speeds in mm/s).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Tracks<T> {
    /// Left track.
    pub left: T,
    /// Right track.
    pub right: T,
}

impl<T> Tracks<T> {
    /// A pair from its two sides.
    #[must_use]
    pub const fn new(left: T, right: T) -> Self {
        Self { left, right }
    }

    /// Applies `f` to both sides.
    #[must_use]
    pub fn map<U>(self, mut f: impl FnMut(T) -> U) -> Tracks<U> {
        Tracks {
            left: f(self.left),
            right: f(self.right),
        }
    }
}

impl<T: Copy> Tracks<T> {
    /// The same value on both sides.
    #[must_use]
    pub const fn both(value: T) -> Self {
        Self {
            left: value,
            right: value,
        }
    }
}

impl Tracks<f32> {
    /// `true` when both sides are finite.
    #[must_use]
    pub fn is_finite(self) -> bool {
        self.left.is_finite() && self.right.is_finite()
    }

    /// `left + right`.
    #[must_use]
    pub fn sum(self) -> f32 {
        self.left + self.right
    }

    /// `right - left`: positive when the right track is faster, which turns
    /// the robot to the left (counter-clockwise, positive heading rate).
    #[must_use]
    pub fn difference(self) -> f32 {
        self.right - self.left
    }

    /// `(left + right) / 2`.
    #[must_use]
    pub fn mean(self) -> f32 {
        0.5 * (self.left + self.right)
    }

    /// The larger of `|left|` and `|right|` (a NaN side gives the other,
    /// as `f32::max` does).
    #[must_use]
    pub fn max_abs(self) -> f32 {
        // `f32::max`'s NaN rule by comparisons: on a Cortex-M4F `max` is a
        // call of `fmaxf` (about 20 instructions).
        let (l, r) = (self.left.abs(), self.right.abs());
        if l > r || r.is_nan() { l } else { r }
    }

    /// Both sides multiplied by `k`.
    #[must_use]
    pub fn scale(self, k: f32) -> Self {
        Self::new(self.left * k, self.right * k)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `max_abs` is `|left|.max(|right|)` bit for bit, NaN rule included.
    #[test]
    fn max_abs_is_the_max_of_the_magnitudes() {
        let values = [
            0.0,
            -0.0,
            1.5,
            -1.5,
            -2.0,
            f32::MIN_POSITIVE,
            1e-45,
            f32::MAX,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
            -f32::NAN,
        ];
        for &l in &values {
            for &r in &values {
                let expected = l.abs().max(r.abs());
                let got = Tracks::new(l, r).max_abs();
                assert!(
                    got.to_bits() == expected.to_bits() || (got.is_nan() && expected.is_nan()),
                    "{l} {r}: {got} against {expected}"
                );
            }
        }
    }
}
