//! The register-level stack reproduces the functional drive loops.

mod common;
use common::quiet;

use std::cell::RefCell;

use crosstrack_core::time::Instant;
use crosstrack_core::tracks::Tracks;
use crosstrack_hal::track_drive::{Mode, TrackDrive};
use crosstrack_sim::devices::{Side, SimDrive};
use crosstrack_sim::plant::Plant;
use crosstrack_sim::register::{HctlLoop, RegisterStack};

/// Sprocket speeds (rad/s) every 10 ms of a 100 mm/s command on both tracks
/// for 3 s, then 110 mm/s for 3 s, through the hal drives of each stack. (A
/// step from rest saturates the chip's motor command, which the functional
/// model does not have; the second step stays in the linear range.)
fn response(register: bool) -> Vec<Tracks<f32>> {
    let config = quiet();
    let mut out = Vec::new();
    if register {
        let stack = RegisterStack::new(&config, &HctlLoop::default(), 1).unwrap();
        let Tracks {
            left: mut l,
            right: mut r,
        } = stack.drives();
        stack.advance_to(Instant::from_millis(5)).unwrap();
        for d in [&mut l, &mut r] {
            d.initialise().unwrap();
            d.set_mode(Mode::ProportionalVelocity).unwrap();
            d.set_velocity(100.0).unwrap();
        }
        for k in 1..=600 {
            if k == 301 {
                l.set_velocity(110.0).unwrap();
                r.set_velocity(110.0).unwrap();
            }
            stack.advance_to(Instant::from_millis(5 + 10 * k)).unwrap();
            out.push(stack.plant().borrow().sprocket_speed());
        }
    } else {
        let plant = RefCell::new(Plant::new(config, 1).unwrap());
        let (mut l, mut r) = (
            SimDrive::new(&plant, Side::Left),
            SimDrive::new(&plant, Side::Right),
        );
        plant.borrow_mut().advance_to(Instant::from_millis(5));
        for d in [&mut l, &mut r] {
            d.initialise().unwrap();
            d.set_mode(Mode::ProportionalVelocity).unwrap();
            d.set_velocity(100.0).unwrap();
        }
        for k in 1..=600 {
            if k == 301 {
                l.set_velocity(110.0).unwrap();
                r.set_velocity(110.0).unwrap();
            }
            plant
                .borrow_mut()
                .advance_to(Instant::from_millis(5 + 10 * k));
            out.push(plant.borrow().sprocket_speed());
        }
    }
    out
}

#[test]
fn register_level_drive_loops_match_the_functional_ones() {
    let (f, r) = (response(false), response(true));
    let last = |v: &[Tracks<f32>]| *v.last().unwrap();
    for (a, b, side) in [
        (last(&f).left, last(&r).left, "left"),
        (last(&f).right, last(&r).right, "right"),
    ] {
        assert!(
            (a - b).abs() < 0.01 * a,
            "{side}: functional {a} rad/s, register {b} rad/s"
        );
    }
    // Same time constant: 0.1 s after the second step both have covered
    // 1 − e⁻¹ = 63 % of it.
    let covered = |v: &[Tracks<f32>]| {
        let (before, after) = (v[299].left, last(v).left);
        (v[309].left - before) / (after - before)
    };
    let (cf, cr) = (covered(&f), covered(&r));
    assert!((cf - 0.632).abs() < 0.03, "functional {cf}");
    assert!((cr - cf).abs() < 0.05, "register {cr} vs functional {cf}");
}

/// The 24-bit position counter crossed in both directions with the
/// executive running: the chips are preset 100 mm before the counter's
/// sign boundary (0x7FFFFF → 0x800000) or 100 mm after its wrap
/// (0xFFFFFF → 0), then the robot drives 200 mm across and back. No period
/// may see an implausible reading, the measured speed must stay continuous
/// and the odometry must follow the true travel.
#[test]
fn the_24_bit_counter_wraps_both_ways_under_the_executive() {
    use crosstrack_core::degraded::Fault;
    use crosstrack_core::independent::{IndependentConfig, IndependentP};
    use crosstrack_core::time::Duration;
    use crosstrack_executive::{Control, Executive, ExecutiveConfig};
    use crosstrack_sim::devices::{SimSonar, sonar_estimator};
    use crosstrack_sim::scenario::Scenario;

    let config = quiet();
    let per_100_mm = (100.0 * config.counts_per_mm()) as i64;
    // (preset, first direction): up across 2^23, and down across 0.
    for (preset, first) in [
        ((1_i64 << 23) - 1 - per_100_mm, 1.0_f32),
        (per_100_mm, -1.0),
    ] {
        let stack = RegisterStack::new(&config, &HctlLoop::default(), 1).unwrap();
        let drives = stack.drives();
        let control: Control<crosstrack_core::identifier::AnyIdentifier> =
            Control::Independent(IndependentP::new(IndependentConfig::default()).unwrap());
        let mut exec = Executive::new(
            ExecutiveConfig::default(),
            drives.left,
            drives.right,
            SimSonar::new(stack.plant()),
            sonar_estimator(
                &config.sonar,
                Scenario::default().controller.sonar_range_std_mm,
            )
            .unwrap(),
            control,
        )
        .unwrap();
        stack.advance_to(Instant::from_millis(1)).unwrap();
        exec.start().unwrap();
        let (l, r) = exec.drives_mut();
        for d in [l, r] {
            d.set_mode(Mode::Idle).unwrap();
            d.preset_position(preset).unwrap();
            d.set_mode(Mode::ProportionalVelocity).unwrap();
        }
        let period = Duration::from_millis(30);
        let mut now = Instant::from_millis(2);
        stack.advance_to(now).unwrap();
        let x0 = stack.plant().borrow().pose().x_mm;
        let (mut max_step, mut last_speed, mut furthest) = (0.0_f32, 0.0_f32, 0.0_f32);
        for k in 0..200 {
            // 3 s out at 100 mm/s (200 mm past the boundary), 3 s back.
            let v = if k < 100 {
                100.0 * first
            } else {
                -100.0 * first
            };
            exec.set_target(now, Tracks::both(v)).unwrap();
            let rep = exec.tick(now).unwrap();
            assert!(
                !rep.faults.contains(Fault::EncoderImplausible) && !rep.action.stops(),
                "preset {preset:#x} period {k}: {rep:?}"
            );
            max_step = max_step.max((rep.measured_mm_s.left - last_speed).abs());
            last_speed = rep.measured_mm_s.left;
            let travelled = stack.plant().borrow().pose().x_mm - x0;
            furthest = furthest.max(travelled.abs());
            // Odometry counts at the nominal radius; the ground travel also
            // has slip and the right track's 0.3 % larger radius: 1.5 %.
            assert!(
                (exec.odometer_mm() - travelled).abs() < 0.015 * furthest + 1.0,
                "preset {preset:#x} period {k}: odometry {} vs {travelled}",
                exec.odometer_mm()
            );
            now = now.saturating_add(period);
            stack.advance_to(now).unwrap();
        }
        // Far enough to cross (100 mm), and continuous speed: no step beyond
        // what the command shaper's 500 mm/s² allows in a period (15 mm/s),
        // with margin for the loop's lag.
        assert!(furthest > 150.0, "{furthest}");
        assert!(max_step < 30.0, "{max_step}");
    }
}

/// The DG96's initialisation pulls RESET low (a mode-set write clears the
/// output latches) and then releases it. Chips initialised right after it,
/// before the world's time first advances, stay initialised: the reset
/// happened at the bus cycle that made it, and nothing is left pending to
/// undo the initialisation later (the bug a bridge client hit: both chips
/// back in Init/Idle at the first period, every command refused).
#[test]
fn chips_initialised_before_time_advances_stay_initialised() {
    let stack = RegisterStack::new(&quiet(), &HctlLoop::default(), 1).unwrap();
    let Tracks {
        left: mut l,
        right: mut r,
    } = stack.drives();
    for d in [&mut l, &mut r] {
        d.initialise().unwrap();
        d.set_mode(Mode::ProportionalVelocity).unwrap();
        d.set_velocity(100.0).unwrap();
    }
    stack.advance_to(Instant::from_millis(1000)).unwrap();
    for d in [&mut l, &mut r] {
        let status = d.check_status().unwrap();
        assert!(!status.init_idle());
        // 100 mm/s for most of a second, from rest.
        assert!(d.position().unwrap() > 0);
        d.set_velocity(50.0).unwrap();
    }
}
