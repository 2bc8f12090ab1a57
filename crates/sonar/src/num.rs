//! Small numeric helpers: signed time differences within a limit, a range check
//! and saturating counters.

use crosstrack_core::time::{Duration, Instant};

/// `later − earlier` in seconds, negative when `later` is earlier (s), or
/// `None` when `later` is more than `limit` after `earlier`.
pub(crate) fn secs_within(later: Instant, earlier: Instant, limit: Duration) -> Option<f32> {
    match later.checked_duration_since(earlier) {
        Some(d) => (d <= limit).then(|| d.as_secs_f32()),
        None => Some(-earlier.saturating_duration_since(later).as_secs_f32()),
    }
}

/// `true` when `x` is finite and `lo <= x <= hi`.
pub(crate) fn within(x: f32, lo: f32, hi: f32) -> bool {
    x.is_finite() && x >= lo && x <= hi
}

/// Adds one to a diagnostic counter, saturating at `u32::MAX`.
pub(crate) fn bump(c: &mut u32) {
    *c = c.saturating_add(1);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn secs_within_both_ways_and_the_limit() {
        let a = Instant::from_millis(100);
        let b = a.saturating_add(Duration::from_millis(40));
        let limit = Duration::from_millis(40);
        assert!((secs_within(b, a, limit).unwrap() - 0.04).abs() < 1e-7);
        assert!((secs_within(a, b, limit).unwrap() + 0.04).abs() < 1e-7);
        assert!(secs_within(a, a, Duration::ZERO).unwrap().abs() < f32::EPSILON);
        assert_eq!(secs_within(b, a, Duration::from_micros(39_999)), None);
    }

    #[test]
    fn bump_saturates() {
        let mut c = u32::MAX;
        bump(&mut c);
        assert_eq!(c, u32::MAX);
    }
}
