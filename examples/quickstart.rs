//! The hybrid controller end to end, on a deliberately small robot model.
//!
//! Phase 1 drives along a wall with the paper's identification command
//! (each track at 20 + 5·sin(πt/8) mm/s) while the supervisor identifies
//! `C_R` from noisy sonar headings; phase 2 drives 4 m straight without the
//! sonars, once with `C_R = 1` (cross-coupling only) and once with the
//! identified `C_R`, and reports the errors of Fig. 1.
//!
//! The robot here is the smallest model that shows the effect: two
//! first-order drive loops with the paper's DC gains and effective radii
//! whose ratio the identification must find. The full plant (slip, encoders,
//! sonar geometry) is the simulator's.
//!
//! Run: `cargo run --release --example quickstart`

use crosstrack::command_limits::{CommandLimits, CommandShaper};
use crosstrack::cross_coupling::{Compensation, CrossCoupledPi, CrossCouplingConfig};
use crosstrack::dead_reckoning::{Pose, integrate};
use crosstrack::identifier::Heading;
use crosstrack::motion_error::{Path, decompose};
use crosstrack::orientation_model::OrientationModel;
use crosstrack::rand::Rng;
use crosstrack::rls::{Rls, RlsConfig};
use crosstrack::supervisor::{
    Event, Mode, Supervisor, SupervisorConfig, SupervisorInput, TimedHeading,
};
use crosstrack::time::{Duration, Instant};
use crosstrack::tracks::Tracks;

const PERIOD: Duration = Duration::from_millis(30);
/// True effective radii: the right one 0.3 % larger (the paper found 1.003).
const RADIUS_MM: Tracks<f32> = Tracks::new(146.0, 146.438);
const NOMINAL_RADIUS_MM: f32 = 146.0;
const GAUGE_MM: f32 = 600.0;
/// The drive loops: DC gains (rad/s per mm/s) and a 0.1 s time constant.
const K: Tracks<f32> = Tracks::new(7.608e-3, 7.458e-3);
const TAU_S: f32 = 0.1;
/// Heading noise of the sonar pair, rad (0.1°).
const SONAR_SIGMA_RAD: f32 = 1.745e-3;

/// The robot: sprocket speeds and the true pose.
struct Robot {
    omega: Tracks<f32>,
    pose: Pose,
}

impl Robot {
    fn new() -> Self {
        Self {
            omega: Tracks::both(0.0),
            pose: Pose::default(),
        }
    }

    /// Encoder speeds at the nominal radius, mm/s.
    fn measured(&self) -> Tracks<f32> {
        self.omega.scale(NOMINAL_RADIUS_MM)
    }

    /// Commands (mm/s) held for one period.
    fn step(&mut self, u: Tracks<f32>) {
        let dt = PERIOD.as_secs_f32();
        let a = libm::expf(-dt / TAU_S);
        let before = self.omega;
        self.omega = Tracks::new(
            a * before.left + (1.0 - a) * K.left * u.left,
            a * before.right + (1.0 - a) * K.right * u.right,
        );
        let travelled = Tracks::new(
            RADIUS_MM.left * 0.5 * (before.left + self.omega.left) * dt,
            RADIUS_MM.right * 0.5 * (before.right + self.omega.right) * dt,
        );
        self.pose = integrate(self.pose, travelled, GAUGE_MM);
    }
}

fn supervisor() -> Supervisor<Rls> {
    let pi = CrossCoupledPi::new(CrossCouplingConfig::default(), Compensation::UNITY)
        .expect("default gains");
    Supervisor::identifying(
        SupervisorConfig::default(),
        OrientationModel::PAPER,
        pi,
        Rls::new(RlsConfig::default()).expect("default identifier"),
    )
    .expect("default supervisor")
}

/// Phase 1: identification along the wall; returns the gains it fixed.
fn identify(seconds: u64, rng: &mut Rng) -> Compensation {
    let mut sup = supervisor();
    let mut robot = Robot::new();
    let mut heading = None;
    let periods = seconds * 1_000_000 / PERIOD.as_micros();
    for n in 0..periods {
        let now = Instant::from_micros(n * PERIOD.as_micros());
        let t = now.since_epoch().as_secs_f32();
        if n % 3 == 0 {
            // The sonar pair measures every 90 ms.
            heading = Some(TimedHeading {
                at: now,
                heading: Heading {
                    rad: robot.pose.theta_rad + SONAR_SIGMA_RAD * rng.normal(),
                    std_rad: SONAR_SIGMA_RAD,
                },
            });
        }
        let speed = 20.0 + 5.0 * libm::sinf(core::f32::consts::PI * t / 8.0);
        let step = sup
            .step(&SupervisorInput {
                now,
                reference: Tracks::both(speed),
                measured: robot.measured(),
                heading,
            })
            .expect("valid inputs");
        if let Some(event) = step.event {
            println!("  t = {t:5.1} s  {}", describe(&event));
        }
        robot.step(step.coupling.command_mm_s);
    }
    if sup.mode() != Mode::Fixed {
        println!("  end of run: {}", describe(&sup.fix()));
    }
    sup.compensation()
}

fn describe(event: &Event) -> String {
    match event {
        Event::Converged(c) => format!(
            "converged: C_R = {:.5} ± {:.5}",
            c.c_r(),
            c.c_r_std.unwrap_or(f32::NAN)
        ),
        Event::Fixed {
            compensation,
            calibration,
            refused,
        } => match calibration {
            Some(_) => format!(
                "fixed C_R = {:.5}; the sonars are no longer used",
                compensation.c_r()
            ),
            None => format!("fixed without a calibration ({refused:?}): C_R unchanged"),
        },
        Event::Degraded(reason) => format!("degraded: {reason:?}"),
        Event::Resumed => "identification resumed".into(),
    }
}

/// Phase 2: a 4 m straight run at 100 mm/s without sonars.
/// Returns (final position error mm, max |contour| mm, max |orientation| deg).
fn drive_straight(compensation: Compensation) -> (f32, f32, f32) {
    let pi = CrossCoupledPi::new(CrossCouplingConfig::default(), Compensation::UNITY)
        .expect("default gains");
    let mut sup = Supervisor::fixed(
        SupervisorConfig::default(),
        OrientationModel::PAPER,
        pi,
        Rls::new(RlsConfig::default()).expect("default identifier"),
        compensation,
    )
    .expect("plausible gains");
    let mut shaper = CommandShaper::new(CommandLimits::default()).expect("default limits");
    let mut robot = Robot::new();
    let path = Path::line(0.0, 0.0, 0.0).expect("finite");
    let (distance, speed) = (4000.0_f32, 100.0_f32);
    let decel = CommandLimits::default().max_accel_mm_s2;
    let (mut max_contour, mut max_orientation) = (0.0_f32, 0.0_f32);
    // The run ends on the encoders: distance at the nominal radius.
    let mut odometer = 0.0_f32;
    for n in 0_u64.. {
        let now = Instant::from_micros(n * PERIOD.as_micros());
        let v = robot.measured().mean();
        let braking = v * v / (2.0 * decel);
        let go = odometer + braking < distance;
        if !go && v.abs() < 0.1 {
            break;
        }
        shaper
            .set_target(now, Tracks::both(if go { speed } else { 0.0 }))
            .expect("finite target");
        let reference = shaper.step(now).expect("time advances").command_mm_s;
        let step = sup
            .step(&SupervisorInput {
                now,
                reference,
                measured: robot.measured(),
                heading: None,
            })
            .expect("valid inputs");
        let before = robot.measured().mean();
        robot.step(step.coupling.command_mm_s);
        odometer += 0.5 * (before + robot.measured().mean()) * PERIOD.as_secs_f32();
        let e = decompose(&path, odometer.min(distance), robot.pose).expect("finite pose");
        max_contour = max_contour.max(e.contour_mm.abs());
        max_orientation = max_orientation.max(e.orientation_rad.abs());
    }
    let end = robot.pose;
    let position_error = libm::hypotf(end.x_mm - distance, end.y_mm);
    (position_error, max_contour, max_orientation.to_degrees())
}

fn main() {
    let truth = RADIUS_MM.right / RADIUS_MM.left;
    println!("crosstrack quickstart: true C_R = r_R/r_L = {truth:.5}\n");
    println!("phase 1: 60 s along the wall, identifying C_R (RLS) from 0.1° sonar headings");
    let identified = identify(60, &mut Rng::new(1));
    println!(
        "  identified C_R = {:.5} (error {:+.5})\n",
        identified.c_r(),
        identified.c_r() - truth
    );
    println!("phase 2: 4 m straight at 100 mm/s, no sonars");
    println!(
        "  {:<34} {:>10} {:>10} {:>10}",
        "", "end [mm]", "contour", "heading"
    );
    for (name, comp) in [
        ("cross-coupling only (C_R = 1)", Compensation::UNITY),
        ("hybrid (identified C_R)", identified),
    ] {
        let (end, contour, heading) = drive_straight(comp);
        println!("  {name:<34} {end:>10.1} {contour:>7.1} mm {heading:>7.3} deg");
    }
}
