//! Configuration of the estimator, its validation, and the odometry input.
//!
//! Every default is the paper's value where the paper gives one (§4.4:
//! 840 mm baseline, 450–2000 mm effective range, each sensor fired at least
//! every 80 ms, 0.1° heading accuracy) and otherwise an **assumption**,
//! marked as such on the field.

use crosstrack_core::time::Duration;

use crate::geometry::{MAX_LENGTH_MM, Mounting};
use crate::num::within;

/// Why a configuration was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, thiserror::Error)]
#[non_exhaustive]
pub enum ConfigError {
    /// The named field is NaN, infinite, zero where it must not be, or
    /// outside its documented range.
    #[error("invalid parameter `{0}`: not finite or out of its documented range")]
    InvalidParameter(&'static str),
    /// `min_range_mm` is not below `max_range_mm`.
    #[error("min_range_mm must be below max_range_mm")]
    RangeOrder,
}

/// The robot's motion from odometry, held constant between two pings.
///
/// `speed_mm_s` is the forward speed of the body centre (the mean of the
/// two track speeds), `yaw_rate_rad_s` the turn rate (the track-speed
/// difference over the gauge), positive counter-clockwise.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Motion {
    /// Forward speed of the body centre, mm/s (negative when reversing).
    pub speed_mm_s: f32,
    /// Yaw rate, rad/s, positive counter-clockwise.
    pub yaw_rate_rad_s: f32,
}

impl Motion {
    /// Standing still (0 mm/s, 0 rad/s). Feeding it to a moving robot's
    /// pings disables the motion compensation.
    pub const STILL: Self = Self {
        speed_mm_s: 0.0,
        yaw_rate_rad_s: 0.0,
    };

    /// A motion of `speed_mm_s` (mm/s) and `yaw_rate_rad_s` (rad/s, CCW).
    #[must_use]
    pub const fn new(speed_mm_s: f32, yaw_rate_rad_s: f32) -> Self {
        Self {
            speed_mm_s,
            yaw_rate_rad_s,
        }
    }
}

/// The estimator's configuration; see [`SonarConfig::default`] for the
/// values and `crate::estimator` for what each rule does.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SonarConfig {
    /// Where the sensors sit on the body.
    pub mounting: Mounting,
    /// Shortest usable echo, mm, `>= 0` (the effective range starts here,
    /// inclusive).
    pub min_range_mm: f32,
    /// Longest usable echo, mm, `> min_range_mm`, `<= 1e5` (inclusive).
    pub max_range_mm: f32,
    /// Range noise `σ_r`, 1-σ, mm, in `[1e-3, 1e3]`; sets the reported
    /// heading std by (B6).
    pub range_std_mm: f32,
    /// Odometry speed error `σ_v`, 1-σ, mm/s, in `[0, 1e5]`: the uncertainty
    /// of the propagation over a pair's span (B7).
    pub speed_std_mm_s: f32,
    /// Odometry yaw-rate error `σ_ω`, 1-σ, rad/s, in `[0, 100]` (B7).
    pub yaw_rate_std_rad_s: f32,
    /// Longest time between the two pings of a pair, µs; non-zero,
    /// `<= 60 s`.
    pub max_pair_span: Duration,
    /// Longest time after its newer ping that an orientation is reported as
    /// current, µs; non-zero.
    pub max_age: Duration,
    /// Longest time a sensor's last accepted range serves as the prediction
    /// for its next echo, µs; after it the sensor re-acquires. Non-zero,
    /// `<= 60 s`.
    pub track_timeout: Duration,
    /// Smallest half-width of the outlier gate, mm, in `[0, 1e5]`.
    pub gate_mm: f32,
    /// Half-width of the outlier gate in standard deviations of the
    /// innovation (dimensionless), in `[0, 1e3]`; the gate is
    /// `max(gate_mm, gate_sigmas·σ_innovation)`, and at least one of the
    /// two must be positive.
    pub gate_sigmas: f32,
    /// `N`: a sensor re-locks after this many consecutive rejected echoes
    /// that agree with each other, `>= 1`.
    pub relock_after: u8,
    /// Consecutive consistent echoes before a new or re-locked track is
    /// trusted, `>= 1` (1: trusted at once).
    pub confirm_after: u8,
    /// Largest plausible `|θ|`, rad, in `(0, 1.4]`; a pair beyond it is
    /// [`Quality::Implausible`](crate::Quality::Implausible).
    pub max_heading_rad: f32,
    /// Largest plausible `|speed|` from odometry, mm/s, in `(0, 1e5]`;
    /// beyond it a ping is rejected.
    pub max_speed_mm_s: f32,
    /// Largest plausible `|yaw rate|` from odometry, rad/s, in `(0, 100]`.
    pub max_yaw_rate_rad_s: f32,
    /// Consecutive pings with timestamps before the newest one seen after
    /// which the estimator accepts the new time line (resynchronises), `>= 1`.
    pub resync_after: u8,
    /// Smallest disagreement, rad, in `(0, 1.4]`, between a pair's heading
    /// and the pre-re-lock heading carried forward by odometry that marks
    /// a step in the wall between the sensors.
    pub step_tolerance_rad: f32,
    /// Distance travelled, mm, in `[0, 1e6]`, after which a wall-step hold is
    /// released even if the heading still disagrees.
    pub step_hold_travel_mm: f32,
    /// Oldest good heading, relative to a re-lock, that may serve as the
    /// wall-step reference (and as the heading for predictions), µs.
    pub step_reference_max_age: Duration,
}

/// 0.1° in rad.
const TENTH_DEGREE_RAD: f32 = 0.1 * core::f32::consts::PI / 180.0;

impl Default for SonarConfig {
    /// * Mounting [`Mounting::PAPER`]; effective range 450–2000 mm (paper).
    /// * `σ_r = 1.0367 mm`: 0.1° of heading at 840 mm (paper, via (B6)).
    /// * Odometry errors 10 mm/s and 0.01 rad/s (**assumption**: a few mm/s
    ///   per track over a ~600 mm gauge).
    /// * Pairs span at most 120 ms (each sensor fires at least every 80 ms,
    ///   alternately: a normal pair spans ~40 ms, one lost echo ~120 ms);
    ///   orientations are current for 200 ms; tracks predict for 400 ms
    ///   (five firing periods) (**assumption**).
    /// * Gate `max(15 mm, 5σ)`, re-lock after 3 consistent rejections,
    ///   confirm after 2 echoes (**assumption**; trade-offs in
    ///   `crate::estimator`).
    /// * `|θ| <= 0.35 rad` (20°, **assumption**: a sonar sees a smooth wall
    ///   only within its beam's half-angle), odometry plausible up to
    ///   2000 mm/s and 5 rad/s, resynchronise after 4 pings back in time.
    /// * Wall step: 0.01 rad tolerance, released after 1260 mm of travel
    ///   (1.5·L), reference at most 2 s old (**assumption**).
    fn default() -> Self {
        Self {
            mounting: Mounting::PAPER,
            min_range_mm: 450.0,
            max_range_mm: 2000.0,
            range_std_mm: TENTH_DEGREE_RAD * 840.0 / core::f32::consts::SQRT_2,
            speed_std_mm_s: 10.0,
            yaw_rate_std_rad_s: 0.01,
            max_pair_span: Duration::from_millis(120),
            max_age: Duration::from_millis(200),
            track_timeout: Duration::from_millis(400),
            gate_mm: 15.0,
            gate_sigmas: 5.0,
            relock_after: 3,
            confirm_after: 2,
            max_heading_rad: 0.35,
            max_speed_mm_s: 2000.0,
            max_yaw_rate_rad_s: 5.0,
            resync_after: 4,
            step_tolerance_rad: 0.01,
            step_hold_travel_mm: 1260.0,
            step_reference_max_age: Duration::from_secs(2),
        }
    }
}

impl SonarConfig {
    /// Checks every field.
    ///
    /// # Errors
    /// [`ConfigError::InvalidParameter`] naming the first bad field, or
    /// [`ConfigError::RangeOrder`].
    pub fn validate(&self) -> Result<(), ConfigError> {
        use ConfigError::InvalidParameter as Bad;
        let check = |ok: bool, name| if ok { Ok(()) } else { Err(Bad(name)) };
        let max_span = Duration::from_secs(60);
        self.mounting.validate()?;
        check(
            within(self.min_range_mm, 0.0, MAX_LENGTH_MM),
            "min_range_mm",
        )?;
        check(
            within(self.max_range_mm, 0.0, MAX_LENGTH_MM),
            "max_range_mm",
        )?;
        if self.min_range_mm >= self.max_range_mm {
            return Err(ConfigError::RangeOrder);
        }
        check(within(self.range_std_mm, 1e-3, 1e3), "range_std_mm")?;
        check(within(self.speed_std_mm_s, 0.0, 1e5), "speed_std_mm_s")?;
        check(
            within(self.yaw_rate_std_rad_s, 0.0, 100.0),
            "yaw_rate_std_rad_s",
        )?;
        check(
            !self.max_pair_span.is_zero() && self.max_pair_span <= max_span,
            "max_pair_span",
        )?;
        check(!self.max_age.is_zero(), "max_age")?;
        check(
            !self.track_timeout.is_zero() && self.track_timeout <= max_span,
            "track_timeout",
        )?;
        check(within(self.gate_mm, 0.0, MAX_LENGTH_MM), "gate_mm")?;
        check(within(self.gate_sigmas, 0.0, 1e3), "gate_sigmas")?;
        check(self.gate_mm > 0.0 || self.gate_sigmas > 0.0, "gate_mm")?;
        check(self.relock_after >= 1, "relock_after")?;
        check(self.confirm_after >= 1, "confirm_after")?;
        check(
            within(self.max_heading_rad, 0.0, 1.4) && self.max_heading_rad > 0.0,
            "max_heading_rad",
        )?;
        check(
            within(self.max_speed_mm_s, 0.0, 1e5) && self.max_speed_mm_s > 0.0,
            "max_speed_mm_s",
        )?;
        check(
            within(self.max_yaw_rate_rad_s, 0.0, 100.0) && self.max_yaw_rate_rad_s > 0.0,
            "max_yaw_rate_rad_s",
        )?;
        check(self.resync_after >= 1, "resync_after")?;
        check(
            within(self.step_tolerance_rad, 0.0, 1.4) && self.step_tolerance_rad > 0.0,
            "step_tolerance_rad",
        )?;
        check(
            within(self.step_hold_travel_mm, 0.0, 1e6),
            "step_hold_travel_mm",
        )?;
        Ok(())
    }

    /// `true` when `motion` is finite and within the plausible limits.
    #[must_use]
    pub fn motion_is_plausible(&self, motion: Motion) -> bool {
        motion.speed_mm_s.is_finite()
            && motion.yaw_rate_rad_s.is_finite()
            && self.motion_within_limits(motion)
    }

    /// [`SonarConfig::motion_is_plausible`] for a validated configuration:
    /// its limits are finite, so `|x| <= limit` is false for a NaN or an
    /// infinite `x` as well (the estimator's per-ping check).
    pub(crate) fn motion_within_limits(&self, motion: Motion) -> bool {
        motion.speed_mm_s.abs() <= self.max_speed_mm_s
            && motion.yaw_rate_rad_s.abs() <= self.max_yaw_rate_rad_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_valid_and_calibrated() {
        let c = SonarConfig::default();
        assert_eq!(c.validate(), Ok(()));
        let expected = c
            .mounting
            .range_std_for_heading_std_mm(0.1_f32.to_radians());
        assert!((c.range_std_mm - expected).abs() < 1e-5);
    }

    #[test]
    fn every_bad_field_is_named() {
        let base = SonarConfig::default();
        let cases: [(SonarConfig, ConfigError); 12] = [
            (
                SonarConfig {
                    min_range_mm: -1.0,
                    ..base
                },
                ConfigError::InvalidParameter("min_range_mm"),
            ),
            (
                SonarConfig {
                    max_range_mm: f32::INFINITY,
                    ..base
                },
                ConfigError::InvalidParameter("max_range_mm"),
            ),
            (
                SonarConfig {
                    min_range_mm: 2000.0,
                    ..base
                },
                ConfigError::RangeOrder,
            ),
            (
                SonarConfig {
                    range_std_mm: 0.0,
                    ..base
                },
                ConfigError::InvalidParameter("range_std_mm"),
            ),
            (
                SonarConfig {
                    yaw_rate_std_rad_s: f32::NAN,
                    ..base
                },
                ConfigError::InvalidParameter("yaw_rate_std_rad_s"),
            ),
            (
                SonarConfig {
                    max_pair_span: Duration::ZERO,
                    ..base
                },
                ConfigError::InvalidParameter("max_pair_span"),
            ),
            (
                SonarConfig {
                    max_age: Duration::ZERO,
                    ..base
                },
                ConfigError::InvalidParameter("max_age"),
            ),
            (
                SonarConfig {
                    gate_mm: 0.0,
                    gate_sigmas: 0.0,
                    ..base
                },
                ConfigError::InvalidParameter("gate_mm"),
            ),
            (
                SonarConfig {
                    relock_after: 0,
                    ..base
                },
                ConfigError::InvalidParameter("relock_after"),
            ),
            (
                SonarConfig {
                    max_heading_rad: 2.0,
                    ..base
                },
                ConfigError::InvalidParameter("max_heading_rad"),
            ),
            (
                SonarConfig {
                    max_speed_mm_s: 0.0,
                    ..base
                },
                ConfigError::InvalidParameter("max_speed_mm_s"),
            ),
            (
                SonarConfig {
                    mounting: Mounting {
                        baseline_mm: -840.0,
                        ..Mounting::PAPER
                    },
                    ..base
                },
                ConfigError::InvalidParameter("mounting.baseline_mm"),
            ),
        ];
        for (cfg, err) in cases {
            assert_eq!(cfg.validate(), Err(err));
        }
    }

    #[test]
    fn motion_plausibility() {
        let c = SonarConfig::default();
        assert!(c.motion_is_plausible(Motion::new(100.0, 0.1)));
        assert!(c.motion_is_plausible(Motion::STILL));
        assert!(!c.motion_is_plausible(Motion::new(f32::NAN, 0.0)));
        assert!(!c.motion_is_plausible(Motion::new(0.0, f32::INFINITY)));
        assert!(!c.motion_is_plausible(Motion::new(1e4, 0.0)));
        assert!(!c.motion_is_plausible(Motion::new(0.0, -6.0)));
    }
}
