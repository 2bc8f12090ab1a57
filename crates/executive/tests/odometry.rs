//! The odometry after identification and after a reboot: an executive
//! booted from a version 2 record dead-reckons with the stored `C_R` split
//! and gauge, one booted from a version 1 record (earlier firmware) keeps
//! the configured gauge, and one whose supervisor fixes a joint
//! identification takes its geometry up. Against scripted encoders, so
//! that every pose has a closed form.

mod common;

use std::cell::Cell;
use std::rc::Rc;

use common::Silent;
use crosstrack_core::cross_coupling::{Compensation, CrossCoupledPi, CrossCouplingConfig};
use crosstrack_core::dead_reckoning::Pose;
use crosstrack_core::identifier::AnyIdentifier;
use crosstrack_core::mrac::{Mrac, MracConfig};
use crosstrack_core::orientation_model::{Calibration, OrientationModel};
use crosstrack_core::supervisor::{Mode, Supervisor, SupervisorConfig};
use crosstrack_core::time::{Duration, Instant};
use crosstrack_core::track_geometry::{EstimatorConfig, Geometry, GeometryEstimator};
use crosstrack_core::tracks::Tracks;
use crosstrack_executive::calibration::{self, Boot};
use crosstrack_executive::{Control, ExecError, Executive, ExecutiveConfig, HeadingSource};
use crosstrack_hal::calibration::{CalibrationStore, Plausibility};
use crosstrack_hal::flash::Flash as _;
use crosstrack_hal::orientation::{self, HeadingSample, HeadingSensor};
use crosstrack_hal::track_drive::{self, Mode as DriveMode, TrackDrive};
use crosstrack_sonar::{SonarConfig, TwinSonar};
use crosstrack_storage::mock::MockFlash;
use crosstrack_storage::{Config, TwoSlotStore};

/// Fine enough that a scripted distance is exact in counts.
const COUNTS_PER_MM: f32 = 1_000.0;
const PERIOD_MS: u64 = 30;
const NOMINAL_GAUGE_MM: f32 = 600.0;

/// An encoder whose count the test sets; commands are ignored.
#[derive(Debug, Clone, Default)]
struct Scripted(Rc<Cell<i64>>);

impl track_drive::ErrorType for Scripted {
    type Error = track_drive::ErrorKind;
}

impl TrackDrive for Scripted {
    fn initialise(&mut self) -> Result<(), track_drive::ErrorKind> {
        Ok(())
    }
    fn set_mode(&mut self, _: DriveMode) -> Result<(), track_drive::ErrorKind> {
        Ok(())
    }
    fn set_velocity(&mut self, _: f32) -> Result<(), track_drive::ErrorKind> {
        Ok(())
    }
    fn position(&mut self) -> Result<i64, track_drive::ErrorKind> {
        Ok(self.0.get())
    }
    fn velocity(&mut self) -> Result<f32, track_drive::ErrorKind> {
        Ok(0.0)
    }
    fn counts_per_mm(&self) -> f32 {
        COUNTS_PER_MM
    }
    fn stop(&mut self) -> Result<(), track_drive::ErrorKind> {
        Ok(())
    }
}

/// A heading sensor that reports the scripted true heading with a 1 mrad
/// white-noise figure (an ideal IMU).
#[derive(Debug, Clone, Default)]
struct Gyro(Rc<Cell<f32>>);

impl orientation::ErrorType for Gyro {
    type Error = orientation::ErrorKind;
}

impl HeadingSensor for Gyro {
    fn heading(
        &mut self,
        now: Instant,
        _: bool,
    ) -> Result<Option<HeadingSample>, orientation::ErrorKind> {
        Ok(Some(HeadingSample {
            at: now,
            since: Instant::ZERO,
            rad: self.0.get(),
            noise_std_rad: 1e-3,
            random_walk_rad2_s: 0.0,
            bias_std_rad_s: 0.0,
        }))
    }
}

type Exec = Executive<Scripted, Scripted, Silent, AnyIdentifier, Gyro>;

/// The robot the tests drive: its encoders, its true heading, and the
/// executive over them at the test's time.
struct Robot {
    left: Scripted,
    right: Scripted,
    heading: Gyro,
    exec: Exec,
    now_ms: u64,
}

impl Robot {
    fn new(control: Control<AnyIdentifier>, identify_with: HeadingSource) -> Self {
        let (left, right, heading) = (Scripted::default(), Scripted::default(), Gyro::default());
        let config = ExecutiveConfig {
            gauge_mm: NOMINAL_GAUGE_MM,
            identify_with,
            ..ExecutiveConfig::default()
        };
        let mut exec = Executive::with_heading(
            config,
            left.clone(),
            right.clone(),
            Silent,
            TwinSonar::new(SonarConfig::default()).unwrap(),
            heading.clone(),
            control,
        )
        .unwrap();
        exec.start().unwrap();
        let mut robot = Self {
            left,
            right,
            heading,
            exec,
            now_ms: 0,
        };
        robot.tick(); // the encoders' reference counts
        robot
    }

    fn tick(&mut self) {
        let now = Instant::from_millis(self.now_ms);
        let report = self.exec.tick(now).unwrap();
        assert!(report.faults.is_empty(), "{:?}", report.faults);
        self.now_ms += PERIOD_MS;
    }

    /// One period in which the encoders count `d` (mm at the nominal
    /// diameter) and the robot turns as `truth` says; the target is the
    /// same motion.
    fn step(&mut self, d: Tracks<f32>, truth: &Geometry) {
        let counts = |mm: f32| (mm * COUNTS_PER_MM).round() as i64;
        let (l, r) = (counts(d.left), counts(d.right));
        self.left.0.set(self.left.0.get() + l);
        self.right.0.set(self.right.0.get() + r);
        // What the encoders really report, as the executive reads it.
        let seen = Tracks::new(l as f32 / COUNTS_PER_MM, r as f32 / COUNTS_PER_MM);
        let turned = truth.heading_increment_rad(seen, NOMINAL_GAUGE_MM);
        self.heading.0.set(self.heading.0.get() + turned);
        let now = Instant::from_millis(self.now_ms);
        let speeds = d.scale(1_000.0 / PERIOD_MS as f32);
        self.exec.set_target(now, speeds).unwrap();
        self.tick();
    }
}

/// Where a robot of geometry `g` is after its encoders counted `total`
/// (mm at the nominal diameter) in equal steps from the origin: one arc
/// (every step has the same curvature), in closed form.
fn arc(g: &Geometry, total: Tracks<f64>) -> Pose {
    let c = f64::from(g.c_r);
    let (l, r) = (
        total.left * 2.0 / (1.0 + c),
        total.right * 2.0 * c / (1.0 + c),
    );
    let (s, theta) = (0.5 * (l + r), (r - l) / f64::from(g.gauge_mm));
    let (x, y) = if theta.abs() < 1e-12 {
        (s, 0.0)
    } else {
        (s * theta.sin() / theta, s * (1.0 - theta.cos()) / theta)
    };
    Pose::new(x as f32, y as f32, theta as f32)
}

fn assert_pose(got: Pose, want: Pose, what: &str) {
    let close = (got.x_mm - want.x_mm).abs() < 2e-3
        && (got.y_mm - want.y_mm).abs() < 2e-3
        && (got.theta_rad - want.theta_rad).abs() < 2e-6;
    assert!(close, "{what}: {got:?}, closed form {want:?}");
}

/// A spot turn (each track 300 mm) and a 1 m straight, each from the
/// origin in 1 mm steps, checked against the closed form for `g`.
fn spot_turn_and_straight(robot: &mut Robot, g: &Geometry) {
    robot.exec.reset_pose(Pose::default()).unwrap();
    for _ in 0..300 {
        robot.step(Tracks::new(-1.0, 1.0), g);
    }
    assert_pose(
        robot.exec.pose(),
        arc(g, Tracks::new(-300.0, 300.0)),
        "spot turn",
    );
    robot.exec.reset_pose(Pose::default()).unwrap();
    for _ in 0..1_000 {
        robot.step(Tracks::both(1.0), g);
    }
    assert_pose(robot.exec.pose(), arc(g, Tracks::both(1_000.0)), "straight");
    assert!((robot.exec.odometer_mm() - 1_000.0).abs() < 1e-2);
}

type Store = TwoSlotStore<MockFlash<1024, 4, 8>>;

fn store(flash: MockFlash<1024, 4, 8>) -> Store {
    let config = Config {
        min_interval: Duration::ZERO,
        ..Config::default()
    };
    TwoSlotStore::new(flash, config, Instant::ZERO).unwrap()
}

/// The robot of the tests: `C_R` 1.004 and an effective gauge of 690 mm
/// (1.15 times the nominal 600 mm), as the joint estimator identifies it.
const TRUTH: Geometry = Geometry {
    c_r: 1.004,
    gauge_mm: 690.0,
};

fn identified() -> Calibration {
    Calibration {
        compensation: Compensation::new(1.0, TRUTH.c_r).unwrap(),
        rho: 1.0 / TRUTH.c_r,
        c_r_std: Some(2e-4),
        b_p: 0.0,
        in_force: Compensation::UNITY,
        gauge_mm: Some(TRUTH.gauge_mm),
        gauge_std_mm: Some(1.0),
    }
}

/// A supervisor fixed on the booted gains.
fn fixed_on(boot: &Boot) -> Control<AnyIdentifier> {
    let coupling =
        CrossCoupledPi::new(CrossCouplingConfig::default(), Compensation::UNITY).unwrap();
    let mrac = AnyIdentifier::Mrac(Mrac::new(MracConfig::default()).unwrap());
    Control::Hybrid(
        Supervisor::fixed(
            SupervisorConfig::default(),
            OrientationModel::PAPER,
            coupling,
            mrac,
            boot.compensation().unwrap(),
        )
        .unwrap(),
    )
}

#[test]
fn booted_from_a_version_2_record_the_odometry_uses_the_stored_geometry() {
    let record = calibration::record(&identified(), &OrientationModel::PAPER, (0.1, 0.1));
    assert_eq!(record.gauge_mm, Some(690.0));
    assert_eq!(record.gauge_std_mm, Some(1.0));
    let mut s = store(MockFlash::new());
    s.store(&record).unwrap();
    // Reboot: a new store on the same medium.
    let mut s = store(s.release());
    let boot = calibration::boot(&mut s, &Plausibility::default().with_nominal_gauge(600.0));
    let geometry = boot.geometry().unwrap();
    assert_eq!(geometry.c_r.to_bits(), TRUTH.c_r.to_bits());
    assert_eq!(geometry.gauge_mm.to_bits(), TRUTH.gauge_mm.to_bits());

    let mut robot = Robot::new(fixed_on(&boot), HeadingSource::Sonar);
    assert_eq!(
        robot.exec.odometry_geometry(),
        Geometry::nominal(NOMINAL_GAUGE_MM)
    );
    robot.exec.set_odometry_geometry(geometry).unwrap();
    assert_eq!(robot.exec.odometry_geometry(), geometry);
    spot_turn_and_straight(&mut robot, &geometry);
    // Not the nominal odometry: the spot turn is 600/690 rad, not 1 rad,
    // and the straight drifts left by 2.9 mm over the metre.
    let nominal = Geometry::nominal(NOMINAL_GAUGE_MM);
    let spot = arc(&geometry, Tracks::new(-300.0, 300.0));
    assert!((spot.theta_rad - arc(&nominal, Tracks::new(-300.0, 300.0)).theta_rad).abs() > 0.1);
    assert!(robot.exec.pose().y_mm > 2.8);
}

/// A version 1 record as earlier firmware's encoder wrote it (hal's golden
/// record: `C_R` 1.003 ± 2.5e-4, the paper's `K` and `τ`, generation 7),
/// padded to whole 8-byte words.
const GOLDEN_V1: [u8; 48] = [
    67, 84, 67, 82, 1, 0, 1, 0, 7, 0, 0, 0, 0, 0, 128, 63, 78, 98, 128, 63, 111, 18, 131, 57, 136,
    76, 249, 59, 61, 98, 244, 59, 205, 204, 204, 61, 205, 204, 204, 61, 89, 154, 216, 233, 255,
    255, 255, 255,
];

#[test]
fn booted_from_a_version_1_record_the_odometry_keeps_the_configured_gauge() {
    let mut flash = MockFlash::<1024, 4, 8>::new();
    flash.erase_page(0).unwrap();
    flash.program(0, &GOLDEN_V1).unwrap();
    let boot = calibration::boot(&mut store(flash), &Plausibility::default());
    // Calibrated with the stored C_R, without a gauge.
    let Boot::Calibrated { record: loaded, .. } = boot else {
        panic!("{boot:?}");
    };
    assert_eq!(
        (loaded.generation, loaded.c_r.to_bits()),
        (7, 1.003_f32.to_bits())
    );
    assert_eq!((loaded.gauge_mm, loaded.gauge_std_mm), (None, None));
    assert_eq!(boot.geometry(), None);

    let mut robot = Robot::new(fixed_on(&boot), HeadingSource::Sonar);
    let nominal = Geometry::nominal(NOMINAL_GAUGE_MM);
    assert_eq!(robot.exec.odometry_geometry(), nominal);
    spot_turn_and_straight(&mut robot, &nominal);
    // The nominal closed form: a spot turn of exactly 1 rad on the spot,
    // a straight along x.
    assert!(robot.exec.pose().y_mm.abs() < 1e-3);
}

#[test]
fn an_invalid_geometry_is_refused_and_changes_nothing() {
    let boot = Boot::Calibrated {
        record: calibration::record(&identified(), &OrientationModel::PAPER, (0.1, 0.1)),
        compensation: Compensation::new(1.0, TRUTH.c_r).unwrap(),
    };
    let mut robot = Robot::new(fixed_on(&boot), HeadingSource::Sonar);
    robot.exec.set_odometry_geometry(TRUTH).unwrap();
    for (bad, field) in [
        (
            Geometry {
                gauge_mm: 0.0,
                ..TRUTH
            },
            "gauge_mm",
        ),
        (
            Geometry {
                gauge_mm: f32::NAN,
                ..TRUTH
            },
            "gauge_mm",
        ),
        (
            Geometry {
                c_r: f32::INFINITY,
                ..TRUTH
            },
            "c_r",
        ),
        (Geometry { c_r: 0.3, ..TRUTH }, "c_r"),
    ] {
        assert_eq!(
            robot.exec.set_odometry_geometry(bad),
            Err(ExecError::Control(
                crosstrack_core::Error::InvalidParameter(field)
            ))
        );
        assert_eq!(robot.exec.odometry_geometry(), TRUTH);
    }
    spot_turn_and_straight(&mut robot, &TRUTH);
}

/// The paper's weave at 20 mm/s, ±8 mm/s of turning (mm at the nominal
/// diameter per 30 ms period), at time `t` s.
fn weave(t: f32) -> Tracks<f32> {
    let v = 20.0 + 5.0 * (core::f32::consts::PI * t / 8.0).sin();
    let w = 8.0 * (core::f32::consts::TAU * t / 16.0).sin();
    Tracks::new(v - w, v + w).scale(PERIOD_MS as f32 / 1_000.0)
}

#[test]
fn a_joint_identification_fixed_by_the_supervisor_calibrates_the_odometry() {
    let coupling =
        CrossCoupledPi::new(CrossCouplingConfig::default(), Compensation::UNITY).unwrap();
    let joint = AnyIdentifier::Joint(
        GeometryEstimator::new(EstimatorConfig::new(NOMINAL_GAUGE_MM)).unwrap(),
    );
    let sup = Supervisor::identifying(
        SupervisorConfig::default(),
        OrientationModel::PAPER,
        coupling,
        joint,
    )
    .unwrap();
    let mut robot = Robot::new(Control::Hybrid(sup), HeadingSource::Sensor);
    let nominal = Geometry::nominal(NOMINAL_GAUGE_MM);
    // Until the supervisor fixes (it converges, then refines for 10 s),
    // the odometry is nominal.
    let mut ticks = 0;
    while !matches!(robot.exec.control(), Control::Hybrid(s) if s.mode() == Mode::Fixed) {
        assert_eq!(robot.exec.odometry_geometry(), nominal);
        robot.step(weave(ticks as f32 * 0.03), &TRUTH);
        ticks += 1;
        assert!(ticks < 4_000, "no fix within 120 s");
    }
    let Control::Hybrid(sup) = robot.exec.control() else {
        unreachable!()
    };
    let c = sup.calibration().unwrap();
    let g = calibration::geometry(&c).unwrap();
    eprintln!(
        "fixed after {:.1} s: C_R {} ± {:?}, gauge {} ± {:?} mm",
        ticks as f32 * 0.03,
        g.c_r,
        c.c_r_std,
        g.gauge_mm,
        c.gauge_std_mm
    );
    // Taken up in the tick that fixed it.
    assert_eq!(robot.exec.odometry_geometry(), g);
    let (c_r_std, gauge_std) = (c.c_r_std.unwrap(), c.gauge_std_mm.unwrap());
    assert!(
        (g.c_r - TRUTH.c_r).abs() < 3.0 * c_r_std,
        "{g:?} ± {c_r_std}"
    );
    assert!(
        (g.gauge_mm - TRUTH.gauge_mm).abs() < 3.0 * gauge_std,
        "{g:?} ± {gauge_std}"
    );
    // The odometry now follows the identified geometry's closed form, which
    // is the truth's within the identification's spread: the spot turn's
    // heading within 3 σ of the gauge (0.87 rad × σ/b).
    spot_turn_and_straight(&mut robot, &g);
    let spot = arc(&g, Tracks::new(-300.0, 300.0)).theta_rad;
    let true_spot = arc(&TRUTH, Tracks::new(-300.0, 300.0)).theta_rad;
    assert!((spot - true_spot).abs() < 3.0 * true_spot * gauge_std / TRUTH.gauge_mm);
    // And its record carries the gauge for the next boot.
    let record = calibration::record(&c, &OrientationModel::PAPER, (0.1, 0.1));
    assert_eq!(record.gauge_mm, Some(g.gauge_mm));
}
