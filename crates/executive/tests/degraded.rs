//! The executive's degraded modes against ideal fake tracks with injected
//! faults: each fault class, its detection bound, its action, and its end.

mod common;

use std::cell::Cell;

use common::Silent;
use crosstrack_core::degraded::{Action, Fault};
use crosstrack_core::identifier::AnyIdentifier;
use crosstrack_core::independent::{IndependentConfig, IndependentP};
use crosstrack_core::time::{Duration, Instant};
use crosstrack_core::tracks::Tracks;
use crosstrack_executive::{Control, Executive, ExecutiveConfig, Report};
use crosstrack_faults::{DriveFaults, FaultyDrive, SonarFaults};
use crosstrack_hal::track_drive::{self, Mode, TrackDrive};
use crosstrack_sonar::{SonarConfig, TwinSonar};
use proptest::prelude::*;

const COUNTS_PER_MM: f32 = 100.0;
const PERIOD_MS: u64 = 30;

thread_local! {
    /// The test's time, ms: the fake tracks integrate their speed over it.
    static NOW_MS: Cell<u64> = const { Cell::new(0) };
}

/// A track whose speed follows the command to first order with the
/// paper's 0.1 s time constant (optionally blocked: a stalled track),
/// integrated over the test's time.
#[derive(Debug, Default)]
struct Track {
    command_mm_s: f32,
    speed_mm_s: f64,
    position: f64,
    last_ms: u64,
    blocked: bool,
    idle: bool,
}

impl track_drive::ErrorType for Track {
    type Error = track_drive::ErrorKind;
}

impl TrackDrive for Track {
    fn initialise(&mut self) -> Result<(), track_drive::ErrorKind> {
        self.idle = true;
        Ok(())
    }
    fn set_mode(&mut self, _: Mode) -> Result<(), track_drive::ErrorKind> {
        self.idle = false;
        Ok(())
    }
    fn set_velocity(&mut self, mm_s: f32) -> Result<(), track_drive::ErrorKind> {
        self.command_mm_s = mm_s;
        Ok(())
    }
    fn position(&mut self) -> Result<i64, track_drive::ErrorKind> {
        let now = NOW_MS.with(Cell::get);
        let dt_s = now.saturating_sub(self.last_ms) as f64 / 1000.0;
        self.last_ms = now;
        let target = if self.blocked || self.idle {
            0.0
        } else {
            f64::from(self.command_mm_s)
        };
        let v0 = self.speed_mm_s;
        let a = (-dt_s / 0.1).exp();
        self.speed_mm_s = target + (v0 - target) * a;
        // The exact integral of the first-order response over dt.
        let travelled = target * dt_s + (v0 - target) * 0.1 * (1.0 - a);
        if !self.blocked {
            self.position += travelled * f64::from(COUNTS_PER_MM);
        }
        #[allow(clippy::cast_possible_truncation)]
        Ok(self.position as i64)
    }
    fn velocity(&mut self) -> Result<f32, track_drive::ErrorKind> {
        Ok(self.command_mm_s)
    }
    fn counts_per_mm(&self) -> f32 {
        COUNTS_PER_MM
    }
    fn stop(&mut self) -> Result<(), track_drive::ErrorKind> {
        self.command_mm_s = 0.0;
        self.idle = true;
        Ok(())
    }
}

type Exec = Executive<
    FaultyDrive<Track>,
    FaultyDrive<Track>,
    crosstrack_faults::FaultySonar<Silent>,
    AnyIdentifier,
>;

fn executive(left: DriveFaults, right: DriveFaults, right_track: Track) -> Exec {
    let control = Control::Independent(IndependentP::new(IndependentConfig::default()).unwrap());
    let mut e = Executive::new(
        ExecutiveConfig::default(),
        FaultyDrive::new(Track::default(), left, 1),
        FaultyDrive::new(right_track, right, 2),
        crosstrack_faults::FaultySonar::new(Silent, SonarFaults::default(), 3),
        TwinSonar::new(SonarConfig::default()).unwrap(),
        control,
    )
    .unwrap();
    e.start().unwrap();
    e
}

/// The instant `ms`, which also becomes the fake tracks' time.
fn at(ms: u64) -> Instant {
    NOW_MS.with(|t| t.set(ms));
    Instant::from_millis(ms)
}

/// Ticks every 30 ms from `from` for `n` periods, commanding `speed`.
fn drive(e: &mut Exec, from: u64, n: u64, speed: f32) -> Vec<Report> {
    (0..n)
        .map(|k| {
            let now = at(from + k * PERIOD_MS);
            e.set_target(now, Tracks::both(speed)).unwrap();
            e.tick(now).unwrap()
        })
        .collect()
}

#[test]
fn fault_free_driving_stays_normal() {
    let mut e = executive(
        DriveFaults::default(),
        DriveFaults::default(),
        Track::default(),
    );
    let reports = drive(&mut e, 0, 200, 100.0);
    assert!(
        reports
            .iter()
            .all(|r| r.action == Action::Normal && r.faults.is_empty())
    );
    assert!((reports[199].measured_mm_s.left - 100.0).abs() < 1.0);
}

#[test]
fn a_dead_drive_holds_then_stops_within_three_periods() {
    // The right chip stops answering at its 40th call.
    let dead = DriveFaults {
        dead_after_calls: Some(40),
        ..DriveFaults::default()
    };
    let mut e = executive(DriveFaults::default(), dead, Track::default());
    let reports = drive(&mut e, 0, 60, 100.0);
    let first = reports
        .iter()
        .position(|r| r.faults.contains(Fault::DriveError))
        .unwrap();
    assert_eq!(reports[first].action, Action::HoldSpeed);
    let stop = reports
        .iter()
        .position(|r| r.action == Action::Stop)
        .unwrap();
    assert!(
        stop - first <= 3,
        "stopped {} periods after the first error",
        stop - first
    );
    assert_eq!(reports[stop].command_mm_s, Tracks::both(0.0));
    // Every later period keeps the stop (the chip stays dead).
    assert!(reports[stop..].iter().all(|r| r.action == Action::Stop));
    // The held command is the last good one, never a new or corrupt one.
    for r in &reports[first..stop] {
        assert_eq!(r.command_mm_s, reports[first - 1].command_mm_s);
    }
}

#[test]
fn transient_drive_errors_hold_briefly_and_never_stop() {
    // 2 % of the calls fail: holds of a period or two, never three failing
    // periods in a row within 60 s at this rate.
    let mut e = executive(
        DriveFaults {
            error_rate: 0.02,
            ..DriveFaults::default()
        },
        DriveFaults::default(),
        Track::default(),
    );
    let reports = drive(&mut e, 0, 2_000, 100.0);
    let holds = reports
        .iter()
        .filter(|r| r.action == Action::HoldSpeed)
        .count();
    assert!(holds > 10, "{holds}");
    assert!(reports.iter().all(|r| !r.action.stops()));
    assert!(e.monitor().record(Fault::DriveError).episodes > 10);
}

#[test]
fn frozen_counts_at_speed_latch_a_stop_in_one_period() {
    let frozen = DriveFaults {
        freeze_after_reads: Some(100),
        ..DriveFaults::default()
    };
    let mut e = executive(frozen, DriveFaults::default(), Track::default());
    let reports = drive(&mut e, 0, 130, 100.0);
    // Read 100 is the tick with index 100: flagged there.
    let flagged = reports
        .iter()
        .position(|r| r.faults.contains(Fault::EncoderImplausible))
        .unwrap();
    assert_eq!(flagged, 100);
    assert_eq!(reports[flagged].action, Action::LatchedStop);
    assert!(
        reports[flagged..]
            .iter()
            .all(|r| r.action == Action::LatchedStop)
    );
    assert!(e.monitor().latched());
}

#[test]
fn an_encoder_glitch_is_flagged_and_does_not_reach_the_odometry() {
    let glitchy = DriveFaults {
        encoder_glitch_rate: 0.01,
        ..DriveFaults::default()
    };
    let mut e = executive(glitchy, DriveFaults::default(), Track::default());
    let reports = drive(&mut e, 0, 400, 100.0);
    let glitch = reports
        .iter()
        .position(|r| r.faults.contains(Fault::EncoderImplausible))
        .unwrap();
    // The odometry never saw a 2²³-count jump (84 m).
    assert!(reports.iter().all(|r| r.pose.x_mm.abs() < 2_000.0));
    assert_eq!(reports[glitch].action, Action::LatchedStop);
}

#[test]
fn a_stalled_track_is_cut_after_one_second() {
    let blocked = Track {
        blocked: true,
        ..Track::default()
    };
    let mut e = executive(DriveFaults::default(), DriveFaults::default(), blocked);
    // The independent loop saturates the blocked track's command.
    let reports = drive(&mut e, 0, 100, 590.0);
    let stall = reports
        .iter()
        .position(|r| r.faults.contains(Fault::Stall))
        .unwrap();
    let saturated = reports
        .iter()
        .position(|r| r.command_mm_s.right.abs() >= 570.0)
        .unwrap();
    let after_ms = (stall - saturated) as u64 * PERIOD_MS;
    assert!((1_000..=1_030).contains(&after_ms), "{after_ms}");
    assert_eq!(reports[stall].action, Action::LatchedStop);
    assert_eq!(reports[stall].command_mm_s, Tracks::both(0.0));
}

#[test]
fn jitter_of_30_percent_and_single_misses_are_tolerated_three_misses_stop() {
    let mut e = executive(
        DriveFaults::default(),
        DriveFaults::default(),
        Track::default(),
    );
    let mut t = 0;
    // ±30 % jitter on every period.
    for k in 0..300_u64 {
        t += [21, 39, 30, 25, 35][usize::try_from(k % 5).unwrap()];
        e.set_target(at(t), Tracks::both(100.0)).unwrap();
        let r = e.tick(at(t)).unwrap();
        assert_eq!(r.action, Action::Normal, "{k}");
    }
    // A single missed tick (a 60 ms period): a warning, no stop.
    t += 60;
    e.set_target(at(t), Tracks::both(100.0)).unwrap();
    let r = e.tick(at(t)).unwrap();
    assert!(r.faults.contains(Fault::LateTick));
    assert_eq!(r.action, Action::Warn);
    // Three missed in a row (a 120 ms period): stop.
    t += 120;
    e.set_target(at(t), Tracks::both(100.0)).unwrap();
    let r = e.tick(at(t)).unwrap();
    assert!(r.faults.contains(Fault::MissedTicks));
    assert_eq!(r.action, Action::Stop);
    assert_eq!(r.command_mm_s, Tracks::both(0.0));
    // Back on time: stopped until the fault clears (1 s), then a fresh
    // target moves the robot again.
    let reports = drive(&mut e, t + 30, 40, 100.0);
    let resumed = reports.iter().position(|r| !r.action.stops()).unwrap();
    assert!((30..=34).contains(&resumed), "{resumed}");
    assert!(reports.last().unwrap().command_mm_s.left > 0.0);
}

#[test]
fn a_latched_stop_needs_an_acknowledgement() {
    let blocked = Track {
        blocked: true,
        ..Track::default()
    };
    let mut e = executive(DriveFaults::default(), DriveFaults::default(), blocked);
    let reports = drive(&mut e, 0, 100, 590.0);
    assert_eq!(reports.last().unwrap().action, Action::LatchedStop);
    // Long after the stall, still latched.
    let later = drive(&mut e, 3_000, 100, 10.0);
    assert!(later.iter().all(|r| r.action == Action::LatchedStop));
    e.acknowledge(at(6_000)).unwrap();
    let after = drive(&mut e, 6_030, 10, 10.0);
    assert!(after.iter().all(|r| r.action == Action::Normal));
}

#[test]
fn time_going_backwards_is_refused_and_changes_nothing() {
    let mut e = executive(
        DriveFaults::default(),
        DriveFaults::default(),
        Track::default(),
    );
    drive(&mut e, 0, 10, 50.0);
    let before = e.odometer_mm();
    assert!(e.tick(at(100)).is_err());
    assert_eq!(e.odometer_mm().to_bits(), before.to_bits());
    assert!(e.tick(at(300)).is_ok());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Any target (NaN, ±inf, subnormal, huge) is refused or shaped: the
    /// commands written stay finite and within the limit, the state finite.
    #[test]
    fn any_target_leaves_finite_bounded_commands(
        targets in proptest::collection::vec(
            prop_oneof![
                Just(f32::NAN), Just(f32::INFINITY), Just(f32::NEG_INFINITY),
                Just(f32::MIN_POSITIVE / 2.0), Just(f32::MAX), Just(-f32::MAX),
                -1e6_f32..1e6,
            ],
            1..60,
        )
    ) {
        let mut e = executive(DriveFaults::default(), DriveFaults::default(), Track::default());
        for (k, v) in targets.iter().enumerate() {
            let now = at(k as u64 * PERIOD_MS);
            let _ = e.set_target(now, Tracks::new(*v, -*v));
            let r = e.tick(now).unwrap();
            for c in [r.command_mm_s.left, r.command_mm_s.right] {
                prop_assert!(c.is_finite() && c.abs() <= 600.0, "{c}");
            }
            prop_assert!(r.pose.x_mm.is_finite() && r.pose.y_mm.is_finite());
            prop_assert!(e.odometer_mm().is_finite());
        }
    }
}

#[test]
fn a_rebooted_executive_does_not_move_until_a_fresh_target() {
    let mut e = executive(
        DriveFaults::default(),
        DriveFaults::default(),
        Track::default(),
    );
    for k in 0..20 {
        let r = e.tick(at(k * PERIOD_MS)).unwrap();
        assert_eq!(r.command_mm_s, Tracks::both(0.0), "{k}");
    }
    let now = at(20 * PERIOD_MS);
    e.set_target(now, Tracks::both(50.0)).unwrap();
    assert!(e.tick(now).unwrap().command_mm_s.left > 0.0);
}

#[test]
fn durations_of_each_state_add_up() {
    let mut e = executive(
        DriveFaults::default(),
        DriveFaults::default(),
        Track::default(),
    );
    drive(&mut e, 0, 101, 100.0);
    let m = e.monitor();
    let total: Duration = Action::ALL
        .iter()
        .fold(Duration::ZERO, |t, a| t.saturating_add(m.time_in(*a)));
    assert_eq!(total, Duration::from_millis(3_000));
}
