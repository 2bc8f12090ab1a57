//! Command shaping: speed limit, acceleration ramp and command timeout, as
//! users of ROS's `diff_drive_controller` expect them.
//!
//! A [`CommandShaper`] sits between whatever produces track-speed setpoints
//! (a teleoperation link, a path follower) and the cross-coupled loop of
//! [`crate::cross_coupling`]. Each control period it turns the latest target
//! into a command that
//!
//! * never exceeds [`CommandLimits::max_speed_mm_s`] on either track: a
//!   target beyond it is scaled down, keeping its left/right ratio (a
//!   documented saturation, not an error);
//! * changes by at most [`CommandLimits::max_accel_mm_s2`]`·dt` per step on
//!   either track, ratio-preservingly (below);
//! * ramps to a stop at [`CommandLimits::timeout_decel_mm_s2`] when no
//!   target has been received for longer than [`CommandLimits::timeout`]
//!   (a dead link must not leave the robot driving), or when none was ever
//!   set;
//! * drops to zero at once on [`CommandShaper::halt`] (emergency stop).
//!
//! # Units
//!
//! Speeds in mm/s, accelerations in mm/s², time as [`Instant`] /
//! [`Duration`] in microseconds.
//!
//! # Why the ramp is ratio-preserving
//!
//! A differential-drive robot's path curvature depends only on the *ratio*
//! of its track speeds: `κ = 2·(v_R − v_L)/(b·(v_R + v_L))`. Limiting each
//! track's rate of change on its own (what a per-wheel rate limiter does)
//! changes that ratio during every ramp in which the two tracks must change
//! by different amounts. Starting from rest towards an arc `(100, 300)` mm/s
//! at 500 mm/s², both tracks would rise together for 0.2 s — the robot
//! drives *straight* — then only the right one would keep rising until
//! 0.6 s, sweeping the curvature from zero to its commanded value: the robot
//! ends up on a different path from the one asked for.
//!
//! Here the change is instead limited as a vector. With
//! `Δ = target − current` and the rate `a`,
//!
//! ```text
//! s = min(1, a·dt / max(|Δ_L|, |Δ_R|)),     current ← current + s·Δ
//! ```
//!
//! so the larger of the two changes proceeds at exactly `a`, the other in
//! proportion, and both tracks arrive together. The command moves on the
//! straight line from the old command to the target in the `(v_L, v_R)`
//! plane. From rest (or when stopping) that line goes through the origin:
//! the ratio, hence the curvature, is the target's throughout, and only the
//! speed along the arc ramps. The timeout stop likewise keeps the curvature
//! of the last command, so the robot stops *on* its path.
//!
//! # Timing
//!
//! [`CommandShaper::step`] takes the current time and uses the time since
//! the previous step; the state at `now` decides (a target that expired
//! during a long gap counts as expired for the whole gap). A long gap lets
//! the command move by `a·dt` at once: call `step` every control period.

use crate::cross_coupling::limit_ratio;
use crate::error::{Error, Result};
use crate::num::{clamp, positive_param};
use crate::time::{Duration, Instant};
use crate::tracks::Tracks;

/// The limits of a [`CommandShaper`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommandLimits {
    /// Largest command on either track, mm/s, `> 0`.
    pub max_speed_mm_s: f32,
    /// Largest rate of change of the command while following a target,
    /// mm/s², `> 0` (applied to the track that changes most).
    pub max_accel_mm_s2: f32,
    /// Rate at which the command ramps to zero when there is no live target,
    /// mm/s², `> 0`.
    pub timeout_decel_mm_s2: f32,
    /// A target older than this is dead, `> 0` (microseconds).
    pub timeout: Duration,
}

impl Default for CommandLimits {
    /// 600 mm/s (the command limit of
    /// [`crate::cross_coupling::CrossCouplingConfig`]), 500 mm/s² (0 to
    /// full speed in 1.2 s), a timeout stop at 1000 mm/s² (from full speed
    /// in 0.6 s), and a 500 ms timeout (about 16 periods of 30 ms; ROS's
    /// `cmd_vel_timeout` is 0.5 s too).
    fn default() -> Self {
        Self {
            max_speed_mm_s: 600.0,
            max_accel_mm_s2: 500.0,
            timeout_decel_mm_s2: 1000.0,
            timeout: Duration::from_millis(500),
        }
    }
}

impl CommandLimits {
    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the first field that is not
    /// finite and positive (or, for `timeout`, zero).
    pub fn validate(&self) -> Result<()> {
        positive_param(self.max_speed_mm_s, "max_speed_mm_s")?;
        positive_param(self.max_accel_mm_s2, "max_accel_mm_s2")?;
        positive_param(self.timeout_decel_mm_s2, "timeout_decel_mm_s2")?;
        if self.timeout.is_zero() {
            return Err(Error::InvalidParameter("timeout"));
        }
        Ok(())
    }
}

/// What one [`CommandShaper::step`] produced.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Shaped {
    /// The command for the drive loops (or the cross-coupled loop), mm/s;
    /// `max_abs() <= max_speed_mm_s`.
    pub command_mm_s: Tracks<f32>,
    /// `true` when there was no live target — none set since start or the
    /// last [`CommandShaper::halt`], or the last one older than the timeout —
    /// so the command is ramping to (or resting at) zero.
    pub timed_out: bool,
    /// `true` when the live target exceeded the speed limit and was scaled
    /// down, keeping its ratio.
    pub speed_limited: bool,
    /// `true` when the ramp limit stopped the command short of the
    /// effective target in this step.
    pub accel_limited: bool,
}

/// The latest accepted target, after the speed limit.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Target {
    mm_s: Tracks<f32>,
    at: Instant,
    speed_limited: bool,
}

/// Speed limit, ratio-preserving ramp and timeout for track-speed commands.
///
/// ```
/// use crosstrack_core::command_limits::{CommandLimits, CommandShaper};
/// use crosstrack_core::{time::Instant, tracks::Tracks};
///
/// let mut shaper = CommandShaper::new(CommandLimits::default())?;
/// shaper.step(Instant::ZERO)?; // starts the clock; the command is zero
/// shaper.set_target(Instant::ZERO, Tracks::new(150.0, 300.0))?;
/// // 30 ms at 500 mm/s²: the right track (the larger change) gains 15 mm/s,
/// // the left half as much, so the ratio is the target's.
/// let out = shaper.step(Instant::from_millis(30))?;
/// assert!((out.command_mm_s.right - 15.0).abs() < 1e-3);
/// assert!((out.command_mm_s.left - 7.5).abs() < 1e-3);
/// assert!(out.accel_limited && !out.timed_out);
/// # Ok::<(), crosstrack_core::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct CommandShaper {
    limits: CommandLimits,
    current: Tracks<f32>,
    target: Option<Target>,
    last_step: Option<Instant>,
    /// The latest instant seen by `step` or `set_target`.
    clock: Option<Instant>,
}

impl CommandShaper {
    /// A shaper at rest: zero command, no target.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] if the limits are invalid.
    pub fn new(limits: CommandLimits) -> Result<Self> {
        limits.validate()?;
        Ok(Self {
            limits,
            current: Tracks::both(0.0),
            target: None,
            last_step: None,
            clock: None,
        })
    }

    /// The limits.
    #[must_use]
    pub const fn limits(&self) -> &CommandLimits {
        &self.limits
    }

    /// The command last produced (or zeroed by [`Self::halt`]), mm/s.
    #[must_use]
    pub const fn command_mm_s(&self) -> Tracks<f32> {
        self.current
    }

    /// The latest accepted target after the speed limit, mm/s, and when it
    /// was set; `None` before the first [`Self::set_target`] and after
    /// [`Self::halt`]. It may have expired: see [`Shaped::timed_out`].
    #[must_use]
    pub fn target_mm_s(&self) -> Option<(Tracks<f32>, Instant)> {
        self.target.map(|t| (t.mm_s, t.at))
    }

    /// Sets the target track speeds, mm/s, received at `now`. A target
    /// beyond the speed limit is scaled down keeping its left/right ratio
    /// (reported by [`Shaped::speed_limited`]). Each call restarts the
    /// timeout.
    ///
    /// # Errors
    /// * [`Error::InvalidInput`] (`target`) if either side is NaN or
    ///   infinite;
    /// * [`Error::TimeWentBackwards`] if `now` is earlier than a time
    ///   already given to `step` or `set_target`.
    ///
    /// On error nothing is changed: the previous target and its timeout
    /// stay in force.
    pub fn set_target(&mut self, now: Instant, target: Tracks<f32>) -> Result<()> {
        if !target.is_finite() {
            return Err(Error::InvalidInput("target"));
        }
        self.check_clock(now)?;
        let max = self.limits.max_speed_mm_s;
        // `limit_ratio` can land an ulp beyond the limit; the clamp only
        // trims that rounding. An unscaled target is within the limit
        // already, and a scaled one differs from the target (its larger
        // side ends at most at the limit, below the target's).
        let (scaled, speed_limited) = limit_ratio(target, max);
        let limited = if speed_limited {
            scaled.map(|v| clamp(v, -max, max))
        } else {
            target
        };
        self.target = Some(Target {
            mm_s: limited,
            at: now,
            speed_limited,
        });
        self.clock = Some(now);
        Ok(())
    }

    /// One control period at time `now`: moves the command towards the
    /// effective target and returns it.
    ///
    /// `dt` is the time since the previous step; the first step has
    /// `dt = 0` and returns the current command (zero after
    /// [`Self::new`]). With a live target the command approaches it at
    /// [`CommandLimits::max_accel_mm_s2`]; without one (see
    /// [`Shaped::timed_out`]) it approaches zero at
    /// [`CommandLimits::timeout_decel_mm_s2`]. Either way the larger of the
    /// two track changes proceeds at the rate and the other in proportion,
    /// so the command moves on a straight line in the `(v_L, v_R)` plane
    /// (see the [module docs](self)).
    ///
    /// # Errors
    /// [`Error::TimeWentBackwards`] if `now` is earlier than a time already
    /// given to `step` or `set_target`; the state is then unchanged.
    pub fn step(&mut self, now: Instant) -> Result<Shaped> {
        self.check_clock(now)?;
        let dt_s = self.last_step.map_or(0.0, |last| {
            now.saturating_duration_since(last).as_secs_f32()
        });
        let live = self
            .target
            .filter(|t| now.saturating_duration_since(t.at) <= self.limits.timeout);
        let (goal, rate, speed_limited) = match live {
            Some(t) => (t.mm_s, self.limits.max_accel_mm_s2, t.speed_limited),
            None => (Tracks::both(0.0), self.limits.timeout_decel_mm_s2, false),
        };

        let delta = Tracks::new(
            goal.left - self.current.left,
            goal.right - self.current.right,
        );
        let largest = delta.max_abs();
        let budget = rate * dt_s; // mm/s; may be +inf for absurd limits
        let accel_limited = largest > budget;
        let next = if accel_limited {
            // 0 <= s < 1; both operands finite and largest > 0 here.
            let s = budget / largest;
            let max = self.limits.max_speed_mm_s;
            Tracks::new(
                clamp(self.current.left + s * delta.left, -max, max),
                clamp(self.current.right + s * delta.right, -max, max),
            )
        } else {
            goal
        };

        self.current = next;
        self.last_step = Some(now);
        self.clock = Some(now);
        Ok(Shaped {
            command_mm_s: next,
            timed_out: live.is_none(),
            speed_limited,
            accel_limited,
        })
    }

    /// Emergency stop: the command is zero at once (no ramp), and the target
    /// is cleared, so the command stays zero until a fresh
    /// [`Self::set_target`].
    pub fn halt(&mut self) {
        self.current = Tracks::both(0.0);
        self.target = None;
    }

    /// `Err` if `now` is earlier than a time already seen.
    fn check_clock(&self, now: Instant) -> Result<()> {
        match self.clock {
            Some(seen) if now < seen => Err(Error::TimeWentBackwards {
                by_us: seen.saturating_duration_since(now).as_micros(),
            }),
            _ => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limits_are_validated() {
        assert!(CommandLimits::default().validate().is_ok());
        let bad = CommandLimits {
            max_accel_mm_s2: f32::NAN,
            ..CommandLimits::default()
        };
        assert_eq!(
            CommandShaper::new(bad),
            Err(Error::InvalidParameter("max_accel_mm_s2"))
        );
        let bad = CommandLimits {
            timeout: Duration::ZERO,
            ..CommandLimits::default()
        };
        assert_eq!(bad.validate(), Err(Error::InvalidParameter("timeout")));
    }

    #[test]
    fn first_step_holds_the_command() {
        let mut c = CommandShaper::new(CommandLimits::default()).unwrap();
        c.set_target(Instant::ZERO, Tracks::both(100.0)).unwrap();
        let out = c.step(Instant::from_millis(5)).unwrap();
        assert_eq!(out.command_mm_s, Tracks::both(0.0));
        assert!(out.accel_limited && !out.timed_out);
    }

    #[test]
    fn a_target_exactly_timeout_old_is_still_live() {
        let mut c = CommandShaper::new(CommandLimits::default()).unwrap();
        c.set_target(Instant::ZERO, Tracks::both(100.0)).unwrap();
        assert!(!c.step(Instant::from_millis(500)).unwrap().timed_out);
        assert!(c.step(Instant::from_micros(500_001)).unwrap().timed_out);
    }
}
