//! The velocity loop, one sample at a time, without I/O: a PI controller
//! from speed error to duty, with every limit a motor and its bridge need.
//!
//! ```text
//!              ┌──────── limits ────────┐
//! r ──(+)── e ─┤ kp·e + I ──▶ clamp to  ├──▶ through zero ──▶ duty
//!      ▲(−)    │   I += ki·e·T           │     (a zero sample
//!      │       │   (only when unclamped) │      before a reversal)
//!      v̂ ◀─ IIR ◀── Δcounts / T          └────────────────────────┘
//! ```
//!
//! The clamp window is the intersection of
//!
//! * the **duty limit** `±duty_limit`;
//! * the **current limit** (optional): with a negligible electrical time
//!   constant the armature current is `i = (V/R)·(d − v/v_free)` for a duty
//!   `d` at track speed `v`, `v_free` the no-load speed at full duty; so
//!   `|d − v̂/v_free| ≤ window` bounds `|i|` to `window·V/R` without a
//!   current sensor;
//! * the **slew limit** `±slew·T` around the last duty.
//!
//! **Anti-windup** is conditional integration: while the output is clamped
//! and the error pushes further into the clamp, the integral holds. The
//! integral itself never leaves `±duty_limit`. After a stall or a long
//! saturation the loop therefore resumes from an integral the unsaturated
//! loop could have had, and does not overshoot by what it would have
//! accumulated.
//!
//! **Through zero**: when the duty would change sign, the loop outputs
//! `reversal_samples` samples of exactly 0 first (the integral holds
//! meanwhile), so the bridge never switches from one diagonal to the other
//! within a sample.

/// PI gains from speed error to duty.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PiGains {
    /// Proportional gain, duty per mm/s.
    pub kp: f32,
    /// Integral gain, duty per mm (per mm/s of error per second).
    pub ki: f32,
}

impl PiGains {
    /// Gains for a first-order motor (track speed `v`, duty `d`:
    /// `τ_m·v̇ = b·d − v`) that make the closed loop first order with time
    /// constant `closed_loop_tau_s`, by cancelling the motor's pole with the
    /// PI zero: `T_i = τ_m`, `kp = τ_m/(b·τ_cl)`, `ki = kp/τ_m`.
    ///
    /// `gain_mm_s_per_duty` is `b` (mm/s at full duty, no load) and
    /// `motor_tau_s` is `τ_m`, s; from a drive-loop fit
    /// (`crosstrack_core::drive_fit::fit` on a duty record) `b = K·r` with
    /// `K` in rad/s per unit duty and `r` the sprocket radius, mm.
    /// `None` unless all three are finite and positive.
    ///
    /// ```
    /// use crosstrack_pwm_drive::velocity::PiGains;
    /// let g = PiGains::for_first_order_motor(546.0, 1.0, 0.1).unwrap();
    /// assert!((g.kp - 1.0 / 54.6).abs() < 1e-6);
    /// assert!((g.ki - g.kp).abs() < 1e-9); // T_i = τ_m = 1 s
    /// ```
    #[must_use]
    pub fn for_first_order_motor(
        gain_mm_s_per_duty: f32,
        motor_tau_s: f32,
        closed_loop_tau_s: f32,
    ) -> Option<Self> {
        let ok = |x: f32| x.is_finite() && x > 0.0;
        if !(ok(gain_mm_s_per_duty) && ok(motor_tau_s) && ok(closed_loop_tau_s)) {
            return None;
        }
        let kp = motor_tau_s / (gain_mm_s_per_duty * closed_loop_tau_s);
        let gains = Self {
            kp,
            ki: kp / motor_tau_s,
        };
        (gains.kp.is_finite() && gains.ki.is_finite()).then_some(gains)
    }
}

/// The sensorless current limit: `|d − v̂/v_free| ≤ window`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurrentLimit {
    /// Track speed at full duty without load, mm/s (`> 0`).
    pub free_speed_mm_s: f32,
    /// The largest duty in excess of the back-EMF's, `(0, 2]`:
    /// `I_max·R/V` for a current limit `I_max`, winding resistance `R` and
    /// supply `V`.
    pub window: f32,
}

/// The loop's limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Largest |duty|, `(0, 1]`.
    pub duty_limit: f32,
    /// Largest duty change, per second (`> 0`).
    pub slew_per_s: f32,
    /// The current limit, if any.
    pub current: Option<CurrentLimit>,
    /// Samples at zero duty before a reversal, ≥ 1.
    pub reversal_samples: u8,
}

/// What one sample of the loop decided.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopOutput {
    /// The duty to apply, `[−duty_limit, duty_limit]`.
    pub duty: f32,
    /// `true` when a limit held the output below what the PI asked for
    /// (the loop cannot deliver: a stall, a too-steep command).
    pub saturated: bool,
}

/// The PI state between samples.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct VelocityLoop {
    integral: f32,
    /// The duty applied since the last sample (what the bridge has).
    duty: f32,
    /// Samples in a row that output 0 (saturating).
    zeros: u8,
    /// The sign of the last non-zero duty (`0` before any).
    last_sign: i8,
}

fn sign(x: f32) -> i8 {
    if x > 0.0 {
        1
    } else if x < 0.0 {
        -1
    } else {
        0
    }
}

impl VelocityLoop {
    /// At rest, duty 0.
    #[must_use]
    pub const fn new() -> Self {
        Self {
            integral: 0.0,
            duty: 0.0,
            zeros: 0,
            last_sign: 0,
        }
    }

    /// The duty of the last sample.
    #[must_use]
    pub const fn duty(&self) -> f32 {
        self.duty
    }

    /// The integral term, duty.
    #[must_use]
    pub const fn integral(&self) -> f32 {
        self.integral
    }

    /// Clears the integral (a new mode); the duty the bridge has is kept,
    /// and the slew limit continues from it.
    pub fn reset_integral(&mut self) {
        self.integral = 0.0;
    }

    /// The bridge was released between samples: duty 0 from now on, and a
    /// reversal still waits for its zero samples.
    pub fn released(&mut self) {
        self.integral = 0.0;
        self.duty = 0.0;
        self.zeros = 0;
    }

    /// One sample: reference `r` and measured `v`, mm/s, period `dt_s`.
    /// Non-finite inputs give duty 0 (and leave the integral alone).
    pub fn step(
        &mut self,
        gains: PiGains,
        limits: &Limits,
        reference_mm_s: f32,
        measured_mm_s: f32,
        dt_s: f32,
    ) -> LoopOutput {
        let error = reference_mm_s - measured_mm_s;
        if !error.is_finite() || !dt_s.is_finite() {
            self.duty = 0.0;
            return LoopOutput {
                duty: 0.0,
                saturated: true,
            };
        }
        let limit = limits.duty_limit;
        let (mut lo, mut hi) = (-limit, limit);
        if let Some(c) = limits.current {
            let emf = measured_mm_s / c.free_speed_mm_s;
            lo = lo.max(emf - c.window);
            hi = hi.min(emf + c.window);
        }
        let slew = limits.slew_per_s * dt_s;
        lo = lo.max(self.duty - slew);
        hi = hi.min(self.duty + slew);
        if lo > hi {
            // Disjoint windows (a fast reversal under the current limit):
            // the slew limit wins, it is what the duty can do this sample.
            (lo, hi) = (self.duty - slew, self.duty + slew);
        }
        let wanted = gains.kp * error + self.integral;
        let mut duty = wanted.max(lo).min(hi);
        let clamped_high = wanted > hi;
        let clamped_low = wanted < lo;
        let mut saturated = clamped_high || clamped_low;
        // Conditional integration: hold the integral while the clamp is
        // pushed further.
        let pushes_further = (clamped_high && error > 0.0) || (clamped_low && error < 0.0);
        let integral = (self.integral + gains.ki * error * dt_s)
            .max(-limit)
            .min(limit);

        if !duty.is_finite() {
            duty = 0.0;
        }
        // Through zero: a sign change waits for its zero samples, which
        // hold the integral as a clamp does.
        let s = sign(duty);
        let waits = s != 0
            && self.last_sign != 0
            && s != self.last_sign
            && self.zeros < limits.reversal_samples.max(1);
        if waits {
            duty = 0.0;
            saturated = true;
        } else if !pushes_further {
            self.integral = integral;
        }
        if duty == 0.0 {
            self.zeros = self.zeros.saturating_add(1);
        } else {
            self.zeros = 0;
            self.last_sign = sign(duty);
        }
        self.duty = duty;
        LoopOutput { duty, saturated }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GAINS: PiGains = PiGains { kp: 0.02, ki: 0.02 };
    const LIMITS: Limits = Limits {
        duty_limit: 0.9,
        slew_per_s: 1000.0,
        current: None,
        reversal_samples: 2,
    };

    #[test]
    fn a_reversal_passes_through_the_configured_zero_samples() {
        let mut l = VelocityLoop::new();
        for _ in 0..50 {
            l.step(GAINS, &LIMITS, 100.0, 0.0, 1e-3);
        }
        assert!(l.duty() > 0.0);
        let duties: [f32; 5] =
            core::array::from_fn(|_| l.step(GAINS, &LIMITS, -100.0, 50.0, 1e-3).duty);
        // The slew allows the jump at once; the loop holds 0 twice first.
        assert!(duties[0] == 0.0);
        assert!(duties[1] == 0.0);
        assert!(duties[2] < 0.0, "{duties:?}");
        assert!(duties[3] < 0.0);
    }

    #[test]
    fn the_integral_holds_while_the_clamp_is_pushed() {
        let mut l = VelocityLoop::new();
        // A stalled track: the error stays, the output is clamped.
        for _ in 0..10_000 {
            let out = l.step(GAINS, &LIMITS, 200.0, 0.0, 1e-3);
            assert!(out.duty <= 0.9);
        }
        // kp·e = 4 alone exceeds the limit from the first sample: the
        // integral never grew.
        assert!(l.integral() == 0.0);
    }

    #[test]
    fn the_current_window_follows_the_back_emf() {
        let limits = Limits {
            current: Some(CurrentLimit {
                free_speed_mm_s: 500.0,
                window: 0.2,
            }),
            ..LIMITS
        };
        let mut l = VelocityLoop::new();
        // At standstill the duty is held to 0.2 …
        let out = l.step(GAINS, &limits, 300.0, 0.0, 1e-3);
        assert!((out.duty - 0.2).abs() < 1e-6 && out.saturated);
        // … at 250 mm/s (back-EMF 0.5) to 0.7.
        let out = l.step(GAINS, &limits, 300.0, 250.0, 1e-3);
        assert!((out.duty - 0.7).abs() < 1e-6, "{}", out.duty);
    }

    #[test]
    fn the_slew_limit_bounds_each_change() {
        let limits = Limits {
            slew_per_s: 10.0,
            ..LIMITS
        };
        let mut l = VelocityLoop::new();
        let mut last = 0.0;
        for _ in 0..200 {
            let d = l.step(GAINS, &limits, 100.0, 0.0, 1e-3).duty;
            assert!((d - last).abs() <= 0.010_001, "{last} -> {d}");
            last = d;
        }
        assert!((last - 0.9).abs() < 1e-6);
    }

    #[test]
    fn non_finite_inputs_give_zero_duty() {
        let mut l = VelocityLoop::new();
        l.step(GAINS, &LIMITS, 10.0, 0.0, 1e-3);
        let out = l.step(GAINS, &LIMITS, f32::NAN, 0.0, 1e-3);
        assert!(out.duty == 0.0);
        assert!(l.integral().is_finite());
    }
}
