//! The drive's parameters: units, defaults and the accepted ranges.

use crosstrack_core::time::Duration;

use crate::velocity::{CurrentLimit, Limits, PiGains};

/// Stall detection: the loop saturated while the track barely moves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StallConfig {
    /// Below this measured speed, mm/s (`≥ 0`), a saturated track counts as
    /// stalled…
    pub speed_mm_s: f32,
    /// …for this long; `None` disables the detector.
    pub after: Option<Duration>,
}

/// Everything a [`crate::PwmDrive`] needs. [`DriveConfig::default`]
/// documents the defaults, [`DriveConfig::validate`] the ranges.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveConfig {
    /// The loop's sample period (the rate [`crate::PwmDrive::sample`] is
    /// called at), `1 µs … 100 ms`.
    pub sample_period: Duration,
    /// Encoder quadrature counts per mm of track at the nominal radius,
    /// `> 0`.
    pub counts_per_mm: f32,
    /// Dimensionless scale of the commanded speed, `> 0`: the loop follows
    /// `command_scale × mm/s` (as the HCTL-1100 driver's `command_scale`,
    /// for a drive loop whose DC gain must match a model's).
    pub command_scale: f32,
    /// PI gains, duty per mm/s and per mm, `≥ 0` (see
    /// [`PiGains::for_first_order_motor`]).
    pub gains: PiGains,
    /// Largest |duty|, `(0, 1]`.
    pub duty_limit: f32,
    /// Largest duty change per second, `> 0`.
    pub slew_per_s: f32,
    /// The sensorless current limit, if any.
    pub current: Option<CurrentLimit>,
    /// Samples at zero duty before a reversal, `≥ 1`.
    pub reversal_samples: u8,
    /// Time constant of the measured speed's low-pass filter, s (`≥ 0`; 0
    /// is none): a count's quantisation is `1/(counts_per_mm·T)`, 7.6 mm/s
    /// at 131 counts/mm and 1 ms.
    pub speed_filter_s: f32,
    /// [`crosstrack_hal::track_drive::Mode::IntegralVelocity`]'s
    /// acceleration limit on the reference, mm/s² (`> 0`).
    pub acceleration_mm_s2: f32,
    /// Position modes: speed reference per mm of position error, 1/s
    /// (`> 0`).
    pub position_gain_per_s: f32,
    /// Largest |command| accepted, mm/s (`> 0`); beyond it
    /// [`crate::Error::OutOfRange`].
    pub max_speed_mm_s: f32,
    /// Stall detection.
    pub stall: StallConfig,
    /// A counter step larger than this between two samples, counts, is an
    /// encoder fault (a glitch or a lost counter; `≥ 1`).
    pub encoder_jump_counts: u32,
}

impl Default for DriveConfig {
    /// Tuned for the simulated ANDROS's bare motors (`crosstrack-sim`'s
    /// pwm stack: 546 mm/s of track at full duty, a 1 s mechanical time
    /// constant) to a 0.1 s closed loop, the functional drive loop's:
    /// 1 ms; 130.8 counts/mm (120 000 counts per revolution of a 146 mm
    /// sprocket); command scale 1; `kp = ki = 0.0183`; duty limit 0.95;
    /// slew 50/s; no current limit; 1 zero sample per reversal; a 4 ms
    /// speed filter; 500 mm/s²; position gain 5/s; commands up to
    /// 1000 mm/s; a stall below 5 mm/s for 0.5 s; encoder jumps above
    /// 2000 counts per sample. Placeholders for a real robot: fit its
    /// motors and tune (docs/hardware.md, "Building it today").
    fn default() -> Self {
        Self {
            sample_period: Duration::from_millis(1),
            counts_per_mm: 130.8,
            command_scale: 1.0,
            gains: PiGains {
                kp: 0.0183,
                ki: 0.0183,
            },
            duty_limit: 0.95,
            slew_per_s: 50.0,
            current: None,
            reversal_samples: 1,
            speed_filter_s: 0.004,
            acceleration_mm_s2: 500.0,
            position_gain_per_s: 5.0,
            max_speed_mm_s: 1000.0,
            stall: StallConfig {
                speed_mm_s: 5.0,
                after: Some(Duration::from_millis(500)),
            },
            encoder_jump_counts: 2000,
        }
    }
}

impl DriveConfig {
    /// Checks every field.
    ///
    /// # Errors
    /// The name of the first field outside its range (see the field docs).
    pub fn validate(&self) -> Result<(), &'static str> {
        let positive = |x: f32| x.is_finite() && x > 0.0;
        let non_negative = |x: f32| x.is_finite() && x >= 0.0;
        let period_us = self.sample_period.as_micros();
        if !(1..=100_000).contains(&period_us) {
            return Err("sample_period");
        }
        if !positive(self.counts_per_mm) {
            return Err("counts_per_mm");
        }
        if !positive(self.command_scale) {
            return Err("command_scale");
        }
        if !(non_negative(self.gains.kp) && non_negative(self.gains.ki)) {
            return Err("gains");
        }
        if !(positive(self.duty_limit) && self.duty_limit <= 1.0) {
            return Err("duty_limit");
        }
        if !positive(self.slew_per_s) {
            return Err("slew_per_s");
        }
        if let Some(c) = self.current
            && !(positive(c.free_speed_mm_s) && positive(c.window) && c.window <= 2.0)
        {
            return Err("current");
        }
        if self.reversal_samples == 0 {
            return Err("reversal_samples");
        }
        if !non_negative(self.speed_filter_s) {
            return Err("speed_filter_s");
        }
        if !positive(self.acceleration_mm_s2) {
            return Err("acceleration_mm_s2");
        }
        if !positive(self.position_gain_per_s) {
            return Err("position_gain_per_s");
        }
        if !positive(self.max_speed_mm_s) {
            return Err("max_speed_mm_s");
        }
        if !non_negative(self.stall.speed_mm_s) || self.stall.after.is_some_and(|d| d.is_zero()) {
            return Err("stall");
        }
        if self.encoder_jump_counts == 0 {
            return Err("encoder_jump_counts");
        }
        Ok(())
    }

    /// The sample period, s.
    #[must_use]
    pub fn period_s(&self) -> f32 {
        self.sample_period.as_secs_f32()
    }

    /// The loop's limits.
    #[must_use]
    pub const fn limits(&self) -> Limits {
        Limits {
            duty_limit: self.duty_limit,
            slew_per_s: self.slew_per_s,
            current: self.current,
            reversal_samples: self.reversal_samples,
        }
    }

    /// The stall time in samples (`None`: no detector).
    #[must_use]
    pub fn stall_samples(&self) -> Option<u32> {
        let period = self.sample_period.as_micros().max(1);
        self.stall.after.map(|d| {
            u32::try_from(d.as_micros().div_ceil(period))
                .unwrap_or(u32::MAX)
                .max(1)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_is_valid_and_each_bad_field_is_named() {
        assert_eq!(DriveConfig::default().validate(), Ok(()));
        let bad = [
            (
                DriveConfig {
                    sample_period: Duration::ZERO,
                    ..DriveConfig::default()
                },
                "sample_period",
            ),
            (
                DriveConfig {
                    counts_per_mm: f32::NAN,
                    ..DriveConfig::default()
                },
                "counts_per_mm",
            ),
            (
                DriveConfig {
                    duty_limit: 1.5,
                    ..DriveConfig::default()
                },
                "duty_limit",
            ),
            (
                DriveConfig {
                    gains: PiGains { kp: -1.0, ki: 0.0 },
                    ..DriveConfig::default()
                },
                "gains",
            ),
            (
                DriveConfig {
                    current: Some(CurrentLimit {
                        free_speed_mm_s: 500.0,
                        window: 0.0,
                    }),
                    ..DriveConfig::default()
                },
                "current",
            ),
            (
                DriveConfig {
                    reversal_samples: 0,
                    ..DriveConfig::default()
                },
                "reversal_samples",
            ),
            (
                DriveConfig {
                    stall: StallConfig {
                        speed_mm_s: 5.0,
                        after: Some(Duration::ZERO),
                    },
                    ..DriveConfig::default()
                },
                "stall",
            ),
        ];
        for (config, name) in bad {
            assert_eq!(config.validate(), Err(name));
        }
        assert_eq!(DriveConfig::default().stall_samples(), Some(500));
    }
}
