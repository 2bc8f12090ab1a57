//! The software drive (`crosstrack-pwm-drive`) closing the loop around the
//! plant's bare motors (the pwm-level stack): step responses, steady state
//! under load, no windup after a stall, reversals, and the match with the
//! functional drive loops.

mod common;
use common::{proportional_velocity, quiet};

use crosstrack_core::dead_reckoning::Pose;
use crosstrack_core::time::Instant;
use crosstrack_core::tracks::Tracks;
use crosstrack_hal::track_drive::{Mode, TrackDrive};
use crosstrack_pwm_drive::{DriveConfig, Fault, StallConfig};
use crosstrack_sim::plant::{LoadConfig, PlantConfig};
use crosstrack_sim::pwm::{ImuModel, PwmStack};

/// The left track's true speed, mm/s at the nominal radius.
fn speed(stack: &PwmStack) -> f32 {
    let p = stack.plant().borrow();
    p.sprocket_speed().left * p.config().nominal_radius_mm
}

/// A pwm stack with both drives in proportional velocity mode at 1 ms.
fn started(config: &PlantConfig) -> PwmStack {
    let stack = PwmStack::new(config, 1).unwrap();
    stack.advance_to(Instant::from_millis(1)).unwrap();
    proportional_velocity(stack.drives());
    stack
}

fn command(stack: &PwmStack, mm_s: f32) {
    let Tracks {
        left: mut l,
        right: mut r,
    } = stack.drives();
    l.set_velocity(mm_s).unwrap();
    r.set_velocity(mm_s).unwrap();
}

/// Left speeds every ms for `ms` ms, from the stack's present time.
fn record(stack: &PwmStack, ms: u64) -> Vec<f32> {
    let t0 = stack.plant().borrow().now();
    (1..=ms)
        .map(|k| {
            stack
                .advance_to(t0.saturating_add(crosstrack_core::time::Duration::from_millis(k)))
                .unwrap();
            speed(stack)
        })
        .collect()
}

/// The scale the left loop follows (`K_L·r`: the functional DC gain).
fn scale(stack: &PwmStack) -> f32 {
    stack.drive_configs().left.command_scale
}

#[test]
fn a_step_is_first_order_with_the_functional_time_constant_and_no_overshoot() {
    let config = quiet();
    let stack = started(&config);
    command(&stack, 50.0);
    record(&stack, 3000);
    // A step of 20 mm/s from a steady 50 mm/s: linear (the PI's kick,
    // 0.0183 × 20 × 1.11 = 0.4 duty, is inside the limits).
    command(&stack, 70.0);
    let v = record(&stack, 3000);
    let (from, to) = (50.0 * scale(&stack), 70.0 * scale(&stack));
    let at = |fraction: f32| {
        v.iter()
            .position(|&s| s >= from + fraction * (to - from))
            .unwrap() as f32
            * 1e-3
    };
    let rise = at(0.9) - at(0.1);
    // First order with τ = 0.1 s: 10–90 % in τ·ln 9 = 0.220 s.
    let tau = config.drive.left.tau_s;
    assert!(
        (rise - tau * 9_f32.ln()).abs() < 0.015,
        "rise time {rise} s"
    );
    // 63 % at one time constant.
    let covered = (v[99] - from) / (to - from);
    assert!((covered - 0.632).abs() < 0.03, "{covered}");
    let peak = v.iter().copied().fold(f32::MIN, f32::max);
    assert!(
        peak < to + 0.01 * (to - from) + 0.2,
        "overshoot: {peak} for {to}"
    );
}

#[test]
fn no_steady_state_error_under_load() {
    // 400 N against the left track: the bare motor alone droops by
    // droop_m·F = 1e-3 × 400 rad/s (58 mm/s); the PI's integral removes it,
    // with the motor's 1 s time constant (the PI zero cancels the motor
    // pole, so a load is rejected at the open loop's pace): 8 s is e⁻⁸.
    let config = PlantConfig {
        load: LoadConfig {
            constant_n: Tracks::new(400.0, 0.0),
            random_std_n: 0.0,
            ..LoadConfig::default()
        },
        ..quiet()
    };
    let stack = started(&config);
    command(&stack, 80.0);
    let v = record(&stack, 8000);
    let last_second = &v[7000..];
    let mean = last_second.iter().sum::<f32>() / last_second.len() as f32;
    let target = 80.0 * scale(&stack);
    assert!((mean - target).abs() < 0.05, "{mean} mm/s for {target}");
    let ripple = last_second
        .iter()
        .map(|s| (s - mean).abs())
        .fold(0.0, f32::max);
    assert!(ripple < 0.5, "ripple {ripple} mm/s");
}

/// Holds both tracks still for `ms` ms (a blocked track), a ms at a time.
fn hold(stack: &PwmStack, ms: u64) {
    for _ in 0..ms {
        stack.plant().borrow_mut().place(Pose::default());
        let now = stack.plant().borrow().now();
        stack
            .advance_to(now.saturating_add(crosstrack_core::time::Duration::from_millis(1)))
            .unwrap();
    }
}

#[test]
fn no_windup_after_a_long_stall() {
    // The stall detector off: the loop sits saturated for 3 s.
    let stack = PwmStack::with_tuning(&quiet(), 1, ImuModel::default(), |c: DriveConfig| {
        DriveConfig {
            stall: StallConfig {
                after: None,
                ..c.stall
            },
            ..c
        }
    })
    .unwrap();
    stack.advance_to(Instant::from_millis(1)).unwrap();
    proportional_velocity(stack.drives());
    command(&stack, 60.0);
    hold(&stack, 3000);
    {
        let d = stack.drive_cells().left.borrow();
        assert!((d.duty() - d.config().duty_limit).abs() < 1e-6, "saturated");
    }
    let v = record(&stack, 3000);
    let target = 60.0 * scale(&stack);
    let peak = v.iter().copied().fold(f32::MIN, f32::max);
    // Without anti-windup the integral would sit at the duty limit and the
    // track overshoot to ~0.95 × 546 mm/s before unwinding.
    assert!(
        peak < 1.03 * target,
        "peak {peak} mm/s after the stall, target {target}"
    );
    assert!((v[2999] - target).abs() < 0.3, "{}", v[2999]);
}

#[test]
fn a_stall_trips_the_drive_which_resumes_cleanly_once_acknowledged() {
    let stack = started(&quiet());
    command(&stack, 60.0);
    // 0.5 s saturated below 5 mm/s: the default detector.
    hold(&stack, 600);
    {
        let d = stack.drive_cells().left.borrow();
        assert_eq!(d.fault(), Some(Fault::Stall));
        assert!(d.duty() == 0.0, "the bridge is released");
    }
    let mut left = stack.drives().left;
    assert!(
        left.set_velocity(60.0).is_err(),
        "latched until acknowledged"
    );
    for mut d in [stack.drives().left, stack.drives().right] {
        d.set_mode(Mode::ProportionalVelocity).unwrap();
        d.set_velocity(30.0).unwrap();
    }
    let v = record(&stack, 2000);
    let target = 30.0 * scale(&stack);
    let peak = v.iter().copied().fold(f32::MIN, f32::max);
    assert!(peak < 1.02 * target, "peak {peak}");
    assert!((v[1999] - target).abs() < 0.3);
}

#[test]
fn a_reversal_goes_through_zero_duty_and_settles_on_the_other_side() {
    let stack = started(&quiet());
    command(&stack, 40.0);
    record(&stack, 2000);
    command(&stack, -40.0);
    let (mut duties, mut speeds) = (Vec::new(), Vec::new());
    // Saturated on the way (80 mm/s × kp is beyond the duty limit), the
    // loop then settles with the motor's 1 s mode: 5 s.
    for _ in 0..5000 {
        let t = stack.plant().borrow().now();
        stack
            .advance_to(t.saturating_add(crosstrack_core::time::Duration::from_millis(1)))
            .unwrap();
        duties.push(stack.drive_cells().left.borrow().duty());
        speeds.push(speed(&stack));
    }
    // Never from one sign to the other without a zero sample between.
    for pair in duties.windows(2) {
        assert!(
            pair[0] * pair[1] >= 0.0,
            "duty {} then {}",
            pair[0],
            pair[1]
        );
    }
    assert!(duties.contains(&0.0), "the reversal passed through 0");
    let target = -40.0 * scale(&stack);
    assert!((speeds[4999] - target).abs() < 0.1, "{}", speeds[4999]);
    let trough = speeds.iter().copied().fold(f32::MAX, f32::min);
    assert!(trough > 1.02 * target, "undershoot {trough} for {target}");
}

#[test]
fn integral_velocity_ramps_at_the_acceleration_and_position_holds_its_entry() {
    let stack = started(&quiet());
    for mut d in [stack.drives().left, stack.drives().right] {
        d.set_mode(Mode::IntegralVelocity).unwrap();
        d.set_velocity(80.0).unwrap();
    }
    let target = 80.0 * scale(&stack);
    let mut references = Vec::new();
    let v = (0..2000)
        .map(|_| {
            let s = record(&stack, 1)[0];
            references.push(stack.drive_cells().left.borrow().reference_mm_s());
            s
        })
        .collect::<Vec<_>>();
    // 500 mm/s² is 0.5 mm/s per 1 ms sample, until the target.
    let ramp = (target / 0.5).ceil() as usize;
    for k in 1..ramp - 1 {
        let step = references[k] - references[k - 1];
        assert!((step - 0.5).abs() < 1e-3, "sample {k}: {step}");
    }
    assert!((references[ramp + 5] - target).abs() < 1e-3);
    assert!((v[1999] - target).abs() < 0.2, "{}", v[1999]);

    // Position: the count at the entry is held; the track, moving at
    // 88.8 mm/s, brakes, comes back and stays (position gain 5/s).
    // (The drive's own count: its last sample's, 1 ms before the plant's.)
    let mut left = stack.drives().left;
    let hold = left.position().unwrap();
    left.set_mode(Mode::Position).unwrap();
    stack.drives().right.set_mode(Mode::Position).unwrap();
    let v = record(&stack, 6000);
    let off = left.position().unwrap() - hold;
    assert!(v[5999].abs() < 0.2, "still moving at {}", v[5999]);
    assert!(off.abs() <= 3, "{off} counts from the held position");
}
