//! The hybrid supervisor, row by row through its transition table, on the
//! test robot in virtual time.

use crate::common::{NOMINAL_R_MM, TestRobot};
use crosstrack_core::Error;
use crosstrack_core::cross_coupling::{Compensation, CrossCoupledPi, CrossCouplingConfig};
use crosstrack_core::identifier::{Bounds, Heading, Identifier};
use crosstrack_core::mrac::{Mrac, MracConfig};
use crosstrack_core::orientation_model::OrientationModel;
use crosstrack_core::rand::Rng;
use crosstrack_core::rls::{Rls, RlsConfig};
use crosstrack_core::supervisor::{
    CrRange, DegradedReason, Event, Mode, Refusal, Supervisor, SupervisorConfig, SupervisorInput,
    SupervisorStep, TimedHeading,
};
use crosstrack_core::time::{Duration, Instant};
use crosstrack_core::tracks::Tracks;
use proptest::prelude::*;

const PERIOD_US: u64 = 30_000;
const SIGMA: f64 = 0.1 * std::f64::consts::PI / 180.0;

/// A robot, its supervisor, virtual time and a sonar that measures the
/// heading every third period (90 ms) with 0.1° noise.
struct Harness<I> {
    robot: TestRobot,
    sup: Supervisor<I>,
    now_us: u64,
    rng: Rng,
    last_heading: Option<TimedHeading>,
    sonar_on: bool,
    events: Vec<(f64, Event)>,
    modes: Vec<Mode>,
}

impl<I: Identifier> Harness<I> {
    fn new(rho: f64, identifier: I, config: SupervisorConfig) -> Self {
        let pi = CrossCoupledPi::new(CrossCouplingConfig::default(), Compensation::UNITY).unwrap();
        let sup = Supervisor::identifying(config, OrientationModel::PAPER, pi, identifier).unwrap();
        Self {
            robot: TestRobot::paper(rho),
            sup,
            now_us: 0,
            rng: Rng::new(11),
            last_heading: None,
            sonar_on: true,
            events: Vec::new(),
            modes: vec![Mode::Identifying],
        }
    }

    fn secs(&self) -> f64 {
        self.now_us as f64 * 1e-6
    }

    /// One period with the given reference.
    fn tick(&mut self, reference: Tracks<f32>) -> SupervisorStep {
        let now = Instant::from_micros(self.now_us);
        if self.sonar_on && (self.now_us / PERIOD_US).is_multiple_of(3) {
            let rad = self.robot.theta_rad + SIGMA * f64::from(self.rng.normal());
            self.last_heading = Some(TimedHeading {
                at: now,
                heading: Heading {
                    rad: rad as f32,
                    std_rad: SIGMA as f32,
                },
            });
        }
        let heading = if self.sonar_on {
            self.last_heading
        } else {
            None
        };
        let step = self
            .sup
            .step(&SupervisorInput {
                now,
                reference,
                measured: self.robot.measured(),
                heading,
            })
            .unwrap();
        if let Some(e) = step.event {
            self.events.push((self.secs(), e));
        }
        if self.modes.last() != Some(&step.mode) {
            self.modes.push(step.mode);
        }
        self.robot
            .step(step.coupling.command_mm_s, PERIOD_US as f64 * 1e-6);
        self.now_us += PERIOD_US;
        step
    }

    /// The paper's identification run: each track at 20 + 5·sin(πt/8) mm/s.
    fn identification_run(&mut self, seconds: f64) {
        let end = self.now_us + (seconds * 1e6) as u64;
        while self.now_us < end {
            let v = 20.0 + 5.0 * (std::f64::consts::PI * self.secs() / 8.0).sin();
            self.tick(Tracks::both(v as f32));
        }
    }

    fn straight(&mut self, speed: f32, seconds: f64) {
        let end = self.now_us + (seconds * 1e6) as u64;
        while self.now_us < end {
            self.tick(Tracks::both(speed));
        }
    }

    /// Mean heading rate over a straight run at `speed`, rad/s.
    fn drift(&mut self, speed: f32, seconds: f64) -> f64 {
        self.straight(speed, 2.0);
        let theta0 = self.robot.theta_rad;
        self.straight(speed, seconds);
        (self.robot.theta_rad - theta0) / seconds
    }
}

/// Identifying → Converged → Fixed (after `refine_for`), and the applied
/// `C_R` removes the heading drift once the sonars are gone.
#[test]
fn identifies_converges_fixes_and_removes_the_drift() {
    let rho = 1.0 / 1.003;
    let mut h = Harness::new(
        rho,
        Rls::new(RlsConfig::default()).unwrap(),
        SupervisorConfig::default(),
    );
    let uncompensated = {
        let mut probe = Harness::new(
            rho,
            Rls::new(RlsConfig::default()).unwrap(),
            SupervisorConfig::default(),
        );
        probe.sup.fix();
        probe.drift(100.0, 20.0)
    };
    h.identification_run(90.0);
    assert_eq!(h.modes, [Mode::Identifying, Mode::Converged, Mode::Fixed]);
    let (t_conv, converged) = h.events[0];
    let Event::Converged(c) = converged else {
        panic!("{:?}", h.events)
    };
    assert!(t_conv >= 10.0, "not before min_identification: {t_conv}");
    assert!(c.c_r_std.unwrap() <= 5e-4);
    let (t_fix, fixed) = h.events[1];
    assert!(
        (t_fix - t_conv - 10.0).abs() < 0.6,
        "refine_for: {t_conv} → {t_fix}"
    );
    let Event::Fixed {
        compensation,
        calibration,
        refused: None,
    } = fixed
    else {
        panic!("{:?}", h.events)
    };
    let cal = calibration.unwrap();
    assert_eq!(compensation, h.sup.compensation());
    let c_r = f64::from(compensation.c_r());
    let std = f64::from(cal.c_r_std.unwrap());
    assert!((c_r - 1.003).abs() < 3.0 * std, "C_R {c_r} ± {std}");
    assert_eq!(h.events.len(), 2);

    h.sonar_on = false;
    let residual = h.drift(100.0, 20.0);
    assert_eq!(h.sup.mode(), Mode::Fixed);
    // The residual drift is what the remaining C_R error explains, far below
    // the uncompensated drift (a sign slip would double it instead).
    assert!(
        residual.abs() < 0.25 * uncompensated.abs(),
        "{residual} vs {uncompensated}"
    );
}

/// The paper's MRAC law (normalised gain) in the same loop, ended by `fix()`
/// after the paper's 60 s identification run.
#[test]
fn mrac_identification_run_then_fix() {
    let cfg = SupervisorConfig {
        refine_for: None,
        ..SupervisorConfig::default()
    };
    let mut h = Harness::new(1.0 / 1.003, Mrac::new(MracConfig::default()).unwrap(), cfg);
    h.identification_run(60.0);
    let Event::Fixed {
        compensation,
        calibration,
        refused: None,
    } = h.sup.fix()
    else {
        panic!()
    };
    // Over 40 seeds (measured): unbiased, spread 4.3e-4, reported std
    // (batch means, conservative) 7.8e-4.
    let std = calibration.unwrap().c_r_std.unwrap();
    assert!(std < 1.5e-3, "{std}");
    assert!(
        (compensation.c_r() - 1.003).abs() < 3.0 * std,
        "{} ± {std}",
        compensation.c_r()
    );
    assert_eq!(h.sup.mode(), Mode::Fixed);
}

/// Identifying → Degraded(NoOrientationData) after `degrade_after` without
/// headings, and → Identifying (Resumed) when they return.
#[test]
fn degrades_without_headings_and_resumes() {
    let mut h = Harness::new(
        1.0 / 1.003,
        Rls::new(RlsConfig::default()).unwrap(),
        SupervisorConfig::default(),
    );
    h.identification_run(3.0);
    h.sonar_on = false;
    h.identification_run(4.5);
    assert_eq!(h.sup.mode(), Mode::Identifying, "not before 5 s");
    h.identification_run(1.5);
    assert_eq!(
        h.sup.mode(),
        Mode::Degraded(DegradedReason::NoOrientationData)
    );
    let updates = h.sup.identifier().estimate().updates;
    h.identification_run(3.0);
    assert_eq!(
        h.sup.identifier().estimate().updates,
        updates,
        "nothing to identify from"
    );
    h.sonar_on = true;
    h.identification_run(1.0);
    assert_eq!(h.sup.mode(), Mode::Identifying);
    assert!(matches!(
        h.events[..],
        [
            (_, Event::Degraded(DegradedReason::NoOrientationData)),
            (_, Event::Resumed)
        ]
    ));
    h.identification_run(2.0);
    assert!(h.sup.identifier().estimate().updates > updates);
}

/// Identifying → Degraded(NotConverged) after `max_identification`.
#[test]
fn identification_that_takes_too_long_degrades() {
    let cfg = SupervisorConfig {
        max_identification: Some(Duration::from_secs(8)),
        ..SupervisorConfig::default()
    };
    let mut h = Harness::new(1.0 / 1.003, Rls::new(RlsConfig::default()).unwrap(), cfg);
    h.identification_run(9.0);
    assert_eq!(h.sup.mode(), Mode::Degraded(DegradedReason::NotConverged));
    // It may still converge later (the estimate keeps improving).
    h.identification_run(60.0);
    assert!(matches!(h.sup.mode(), Mode::Converged | Mode::Fixed));
}

/// `fix()` with nothing identified keeps `C⁰` and says so.
#[test]
fn fix_without_an_estimate_keeps_the_gains() {
    let mut h = Harness::new(
        1.0,
        Rls::new(RlsConfig::default()).unwrap(),
        SupervisorConfig::default(),
    );
    h.straight(100.0, 0.1);
    assert_eq!(
        h.sup.fix(),
        Event::Fixed {
            compensation: Compensation::UNITY,
            calibration: None,
            refused: Some(Refusal::NothingAcceptable),
        }
    );
    assert_eq!(h.sup.mode(), Mode::Fixed);
}

/// Converged → Fixed when the headings stop (the wall ended).
#[test]
fn converged_fixes_when_the_wall_ends() {
    let cfg = SupervisorConfig {
        refine_for: None,
        ..SupervisorConfig::default()
    };
    let mut h = Harness::new(1.0 / 1.003, Rls::new(RlsConfig::default()).unwrap(), cfg);
    h.identification_run(70.0);
    assert_eq!(h.sup.mode(), Mode::Converged);
    h.sonar_on = false;
    h.identification_run(6.0);
    assert_eq!(h.sup.mode(), Mode::Fixed);
    assert!((h.sup.compensation().c_r() - 1.003).abs() < 1.5e-3);
}

/// Fixed ignores the sonars; `restart_identification` starts again from the
/// gains in force.
#[test]
fn fixed_ignores_headings_until_restarted() {
    let pi = CrossCoupledPi::new(CrossCouplingConfig::default(), Compensation::UNITY).unwrap();
    let stored = Compensation::with_c_r(1.003).unwrap();
    let sup = Supervisor::fixed(
        SupervisorConfig::default(),
        OrientationModel::PAPER,
        pi,
        Rls::new(RlsConfig::default()).unwrap(),
        stored,
    )
    .unwrap();
    let mut h = Harness::new(
        1.0 / 1.003,
        Rls::new(RlsConfig::default()).unwrap(),
        SupervisorConfig::default(),
    );
    h.sup = sup;
    h.modes = vec![Mode::Fixed];
    h.identification_run(20.0);
    assert_eq!(h.sup.mode(), Mode::Fixed);
    assert_eq!(h.sup.compensation(), stored);
    assert_eq!(h.sup.identifier().estimate().updates, 0);
    assert!(h.events.is_empty());
    h.sup.restart_identification();
    h.identification_run(2.0);
    assert_eq!(h.sup.mode(), Mode::Identifying);
    assert!(h.sup.identifier().estimate().updates > 0);
    // Out-of-range stored gains are refused.
    let pi = CrossCoupledPi::new(CrossCouplingConfig::default(), Compensation::UNITY).unwrap();
    assert_eq!(
        Supervisor::fixed(
            SupervisorConfig::default(),
            OrientationModel::PAPER,
            pi,
            Rls::new(RlsConfig::default()).unwrap(),
            Compensation::with_c_r(1.5).unwrap(),
        )
        .err(),
        Some(Error::InvalidParameter("compensation"))
    );
}

/// A commanded turn during identification is not fed to the identifier: the
/// estimate is the same as if the turn had not happened.
#[test]
fn turns_do_not_corrupt_identification() {
    let run = |turn: bool| {
        let mut h = Harness::new(
            1.0 / 1.003,
            Rls::new(RlsConfig::default()).unwrap(),
            SupervisorConfig::default(),
        );
        h.identification_run(20.0);
        if turn {
            let end = h.now_us + 3_000_000;
            while h.now_us < end {
                h.tick(Tracks::new(10.0, 40.0));
            }
        } else {
            h.sonar_on = false;
            h.identification_run(3.0);
            h.sonar_on = true;
        }
        let before = h.sup.identifier().estimate();
        h.identification_run(1.0);
        (before, h.sup.identifier().estimate())
    };
    let (turned_before, turned) = run(true);
    let (_, straight) = run(false);
    // No adaptation during the turn (the heading moved by ~0.2 rad)...
    assert!((turned_before.b_p - turned.b_p).abs() < 1e-4);
    // ...and afterwards the estimate is in line with the no-turn run.
    assert!(
        (turned.b_p - straight.b_p).abs() < 3.0 * turned.b_p_std.unwrap(),
        "{turned:?} vs {straight:?}"
    );
}

#[test]
fn time_must_advance_and_long_gaps_are_clamped() {
    let mut h = Harness::new(
        1.0,
        Rls::new(RlsConfig::default()).unwrap(),
        SupervisorConfig::default(),
    );
    h.straight(100.0, 1.0);
    let at = Instant::from_micros(h.now_us - PERIOD_US);
    let before = h.sup.clone();
    let input = SupervisorInput {
        now: at,
        reference: Tracks::both(100.0),
        measured: h.robot.measured(),
        heading: None,
    };
    // The same instant as the previous step, then an earlier one.
    assert!(matches!(
        h.sup.step(&input),
        Err(Error::InvalidTimeStep { dt_us: 0, .. })
    ));
    let earlier = SupervisorInput {
        now: Instant::from_micros(h.now_us - PERIOD_US - 1_000),
        ..input
    };
    assert_eq!(
        h.sup.step(&earlier),
        Err(Error::TimeWentBackwards { by_us: 1_000 })
    );
    assert_eq!(h.sup, before);
    let bad = SupervisorInput {
        now: Instant::from_micros(h.now_us),
        reference: Tracks::new(f32::NAN, 0.0),
        ..input
    };
    assert_eq!(
        h.sup.step(&bad).err(),
        Some(Error::InvalidInput("reference"))
    );
    assert_eq!(h.sup, before);
    h.now_us += 1_000_000;
    let step = h.tick(Tracks::both(100.0));
    assert!(step.dt_clamped);
    assert_eq!(step.dt, Duration::from_millis(90));
}

proptest! {
    #![proptest_config(crate::common::cases(128))]

    /// Arbitrary inputs never panic, and the commands stay finite and limited.
    #[test]
    fn arbitrary_inputs_are_safe(
        steps in proptest::collection::vec(
            (0_u64..2_000_000, proptest::num::f32::ANY, proptest::num::f32::ANY,
             proptest::num::f32::ANY, proptest::num::f32::ANY,
             proptest::option::of((proptest::num::f32::ANY, proptest::num::f32::ANY, 0_u64..1_000_000))),
            1..60),
    ) {
        let pi = CrossCoupledPi::new(CrossCouplingConfig::default(), Compensation::UNITY).unwrap();
        let mut sup = Supervisor::identifying(
            SupervisorConfig::default(), OrientationModel::PAPER, pi, Mrac::new(MracConfig::default()).unwrap(),
        ).unwrap();
        let mut now = 0_u64;
        for (dt, rl, rr, vl, vr, heading) in steps {
            now = now.saturating_add(dt);
            let input = SupervisorInput {
                now: Instant::from_micros(now),
                reference: Tracks::new(rl, rr),
                measured: Tracks::new(vl, vr),
                heading: heading.map(|(rad, std_rad, age)| TimedHeading {
                    at: Instant::from_micros(now.saturating_sub(age)),
                    heading: Heading { rad, std_rad },
                }),
            };
            let before = sup.clone();
            match sup.step(&input) {
                Ok(s) => {
                    prop_assert!(s.coupling.command_mm_s.is_finite());
                    prop_assert!(s.coupling.command_mm_s.max_abs() <= 600.0 * (1.0 + 1e-6));
                    let c = sup.compensation().c_r();
                    prop_assert!(c.is_finite() && (0.9..=1.1).contains(&c));
                }
                Err(_) => prop_assert_eq!(&sup, &before),
            }
        }
    }
}

/// Every configuration field is checked, one bad value at a time, with the
/// field's name in the error; the defaults and the edges that are allowed
/// pass.
#[test]
fn configuration_is_validated_field_by_field() {
    let ok = SupervisorConfig::default();
    assert_eq!(ok.validate(), Ok(()));
    let ms = Duration::from_millis;
    let range = |min, max| CrRange { min, max };
    let bad: [(SupervisorConfig, &str); 11] = [
        (
            SupervisorConfig {
                control_period: Duration::ZERO,
                ..ok
            },
            "control_period",
        ),
        (
            SupervisorConfig {
                identification_period: ms(29),
                ..ok
            },
            "identification_period",
        ),
        (
            SupervisorConfig {
                max_control_step: ms(29),
                ..ok
            },
            "max_control_step",
        ),
        (
            SupervisorConfig {
                c_r_tolerance: 0.0,
                ..ok
            },
            "c_r_tolerance",
        ),
        (
            SupervisorConfig {
                c_r_tolerance: f32::NAN,
                ..ok
            },
            "c_r_tolerance",
        ),
        (
            SupervisorConfig {
                c_r_range: range(0.9, f32::INFINITY),
                ..ok
            },
            "c_r_range",
        ),
        (
            SupervisorConfig {
                c_r_range: range(f32::NEG_INFINITY, 1.1),
                ..ok
            },
            "c_r_range",
        ),
        (
            SupervisorConfig {
                c_r_range: range(0.0, 1.1),
                ..ok
            },
            "c_r_range",
        ),
        (
            SupervisorConfig {
                c_r_range: range(1.1, 1.1),
                ..ok
            },
            "c_r_range",
        ),
        (
            SupervisorConfig {
                straight_tolerance: -0.01,
                ..ok
            },
            "straight_tolerance",
        ),
        (
            SupervisorConfig {
                straight_tolerance: f32::INFINITY,
                ..ok
            },
            "straight_tolerance",
        ),
    ];
    for (config, field) in bad {
        assert_eq!(
            config.validate(),
            Err(Error::InvalidParameter(field)),
            "{field}"
        );
    }
    // The edges that are allowed: periods equal to the control period, no
    // straightness tolerance at all.
    let edges = SupervisorConfig {
        identification_period: ms(30),
        max_control_step: ms(30),
        straight_tolerance: 0.0,
        ..ok
    };
    assert_eq!(edges.validate(), Ok(()));
}

/// `fix()` before convergence (here after 6 s, under `min_identification`)
/// refuses the estimate, naming why; the explicit override applies it when
/// it is acceptable apart from its spread.
#[test]
fn fix_before_convergence_refuses_and_the_override_applies_the_estimate() {
    let mut h = Harness::new(
        1.0 / 1.003,
        Rls::new(RlsConfig::default()).unwrap(),
        SupervisorConfig::default(),
    );
    h.identification_run(6.0);
    assert_eq!(h.sup.mode(), Mode::Identifying);
    let mut refusing = h.sup.clone();
    assert_eq!(
        refusing.fix(),
        Event::Fixed {
            compensation: Compensation::UNITY,
            calibration: None,
            refused: Some(Refusal::NotConverged),
        }
    );
    let Event::Fixed {
        compensation,
        calibration: Some(c),
        refused: None,
    } = h.sup.fix_unconverged()
    else {
        panic!("an acceptable estimate after 6 s")
    };
    assert_eq!(compensation, c.compensation);
    assert!(
        (compensation.c_r() - 1.003).abs() < 0.01,
        "{}",
        compensation.c_r()
    );
}

/// An estimate outside `c_r_range` (on either side), or at the identifier's
/// projection bound, is never applied: no convergence, and `fix()` keeps
/// the gains in force.
#[test]
fn implausible_estimates_are_never_applied() {
    let unity = |min, max| SupervisorConfig {
        c_r_range: CrRange { min, max },
        ..SupervisorConfig::default()
    };
    let rls = Rls::new(RlsConfig::default()).unwrap();
    let bounded = Rls::new(RlsConfig {
        bounds: Bounds {
            min: -1e-4,
            max: 1e-4,
        },
        ..RlsConfig::default()
    })
    .unwrap();
    let cases = [
        // (true C_R, config, identifier)
        (1.003, unity(0.9, 1.002), rls.clone()),
        (0.997, unity(0.998, 1.1), rls),
        (1.003, SupervisorConfig::default(), bounded),
    ];
    for (c_r, config, id) in cases {
        let mut h = Harness::new(1.0 / c_r, id, config);
        h.identification_run(40.0);
        assert!(!h.modes.contains(&Mode::Converged), "{c_r}: {:?}", h.modes);
        assert_eq!(
            h.sup.fix(),
            Event::Fixed {
                compensation: Compensation::UNITY,
                calibration: None,
                refused: Some(Refusal::NothingAcceptable),
            },
            "{c_r}"
        );
    }
}

/// A supervisor identifying with the RLS from unity gains, without the
/// harness's robot (for tests that drive its inputs directly).
fn rls_supervisor(config: SupervisorConfig) -> Supervisor<Rls> {
    let pi = CrossCoupledPi::new(CrossCouplingConfig::default(), Compensation::UNITY).unwrap();
    Supervisor::identifying(
        config,
        OrientationModel::PAPER,
        pi,
        Rls::new(RlsConfig::default()).unwrap(),
    )
    .unwrap()
}

/// A heading older than `heading_max_age` is not used: a sonar whose
/// readings all arrive 300 ms late (each one new, but older than the 250 ms
/// allowed) leaves the supervisor without orientation data, and it degrades
/// after `degrade_after`.
#[test]
fn a_stale_heading_is_not_used() {
    let config = SupervisorConfig::default();
    let mut sup = rls_supervisor(config);
    let late_us = config.heading_max_age.as_micros() + 50_000;
    let periods = (config.degrade_after.as_micros() + 2_000_000) / PERIOD_US;
    for k in 10..periods {
        let now = k * PERIOD_US;
        let heading = TimedHeading {
            at: Instant::from_micros(now - late_us),
            heading: Heading {
                rad: 1e-4 * k as f32,
                std_rad: 0.002,
            },
        };
        sup.step(&SupervisorInput {
            now: Instant::from_micros(now),
            reference: Tracks::both(20.0),
            measured: Tracks::both(20.0),
            heading: Some(heading),
        })
        .unwrap();
    }
    assert_eq!(
        sup.mode(),
        Mode::Degraded(DegradedReason::NoOrientationData)
    );
}

/// A fresh heading with a NaN or non-positive standard deviation, or a
/// non-finite angle, is not used either.
#[test]
fn an_implausible_fresh_heading_is_not_used() {
    let config = SupervisorConfig::default();
    let bad = [
        Heading {
            rad: f32::NAN,
            std_rad: 0.002,
        },
        Heading {
            rad: 0.0,
            std_rad: f32::INFINITY,
        },
        Heading {
            rad: 0.0,
            std_rad: 0.0,
        },
    ];
    for heading in bad {
        let mut sup = rls_supervisor(config);
        let periods = (config.degrade_after.as_micros() + 2_000_000) / PERIOD_US;
        for k in 0..periods {
            let now = Instant::from_micros(k * PERIOD_US);
            sup.step(&SupervisorInput {
                now,
                reference: Tracks::both(20.0),
                measured: Tracks::both(20.0),
                heading: Some(TimedHeading { at: now, heading }),
            })
            .unwrap();
        }
        assert_eq!(
            sup.mode(),
            Mode::Degraded(DegradedReason::NoOrientationData),
            "{heading:?}"
        );
    }
}

/// The paper's identification run with a weave on top: the tracks at
/// `20 ± 8·sin(2πt/16)` mm/s about the paper's common speed, so that the
/// heading swings by about ±3° and the gauge is excited as well as `C_R`.
fn weave(h: &mut Harness<impl Identifier>, seconds: f64) {
    let end = h.now_us + (seconds * 1e6) as u64;
    while h.now_us < end {
        let t = h.secs();
        let v = 20.0 + 5.0 * (std::f64::consts::PI * t / 8.0).sin();
        let w = 8.0 * (std::f64::consts::TAU * t / 16.0).sin();
        h.tick(Tracks::new((v - w) as f32, (v + w) as f32));
    }
}

/// A skid-steer robot whose effective gauge is 1.3 times the nominal 600 mm
/// that the controller is told: the joint estimator, fed every heading and
/// every motion of a weave, converges on both `C_R` and the gauge within
/// three of its standard deviations, and the applied `C_R` removes the
/// drift; the RLS of `B_p` (which needs the gauge) on the same data is short
/// by the gauge's factor, as math.md says.
#[test]
fn the_joint_estimator_identifies_c_r_and_the_effective_gauge() {
    use crosstrack_core::identifier::AnyIdentifier;
    use crosstrack_core::track_geometry::{EstimatorConfig, GeometryEstimator};
    let rho = 1.0 / 1.003;
    let chi = 1.3;
    let cfg = SupervisorConfig {
        refine_for: None,
        ..SupervisorConfig::default()
    };
    let joint = AnyIdentifier::Joint(GeometryEstimator::new(EstimatorConfig::new(600.0)).unwrap());
    let mut h = Harness::new(rho, joint, cfg);
    h.robot.gauge_mm *= chi;
    weave(&mut h, 60.0);
    assert_eq!(h.sup.mode(), Mode::Converged, "{:?}", h.events);
    let Event::Fixed {
        calibration: Some(c),
        refused: None,
        ..
    } = h.sup.fix()
    else {
        panic!("{:?}", h.events)
    };
    // The truth: C_R = r_R/r_L, gauge 780 mm on the nominal-radius scale.
    let r = h.robot.radius_mm;
    let true_c_r = r[1] / r[0];
    let true_gauge = 780.0 * f64::from(NOMINAL_R_MM) / (0.5 * (r[0] + r[1]));
    let (c_r, c_std) = (f64::from(c.c_r()), f64::from(c.c_r_std.unwrap()));
    let (gauge, g_std) = (
        f64::from(c.gauge_mm.unwrap()),
        f64::from(c.gauge_std_mm.unwrap()),
    );
    eprintln!(
        "joint: C_R {c_r} ± {c_std} (truth {true_c_r}), gauge {gauge} ± {g_std} (truth {true_gauge})"
    );
    assert!(
        (c_r - true_c_r).abs() < 3.0 * c_std,
        "C_R {c_r} ± {c_std} vs {true_c_r}"
    );
    assert!(c_std < 5e-4);
    assert!(
        (gauge - true_gauge).abs() < 3.0 * g_std,
        "gauge {gauge} ± {g_std} vs {true_gauge}"
    );
    h.sonar_on = false;
    let residual = h.drift(100.0, 20.0);
    let mut probe = Harness::new(
        rho,
        Rls::new(RlsConfig::default()).unwrap(),
        SupervisorConfig::default(),
    );
    probe.robot.gauge_mm *= chi;
    let uncompensated = probe.drift(100.0, 20.0);
    assert!(
        residual.abs() < 0.25 * uncompensated.abs(),
        "{residual} vs {uncompensated}"
    );

    // The RLS of B_p on the paper's straight run, with the nominal gauge.
    let mut rls = Harness::new(
        rho,
        Rls::new(RlsConfig::default()).unwrap(),
        SupervisorConfig {
            refine_for: None,
            ..SupervisorConfig::default()
        },
    );
    rls.robot.gauge_mm *= chi;
    rls.identification_run(120.0);
    let Event::Fixed {
        calibration: Some(b),
        ..
    } = rls.sup.fix_unconverged()
    else {
        panic!()
    };
    let short = (f64::from(b.c_r()) - 1.0) / (true_c_r - 1.0);
    assert!((short - 1.0 / chi).abs() < 0.1, "(C_R − 1) ratio {short}");
    assert!((f64::from(b.c_r()) - true_c_r).abs() > 3.0 * f64::from(b.c_r_std.unwrap()));
}

/// The settled rule judges convergence against the estimator's own
/// uncertainty: a robot standing at the wall (headings, no motion) gives
/// the estimate nothing to learn and never converges, however still the
/// estimate sits; the weave converges once the estimate has stopped moving
/// relative to its std (at least `min_identification` plus one window
/// in), and the converged `C_R` is within three of its std of the truth.
#[test]
fn the_settled_rule_needs_information_and_a_still_estimate() {
    use crosstrack_core::identifier::AnyIdentifier;
    use crosstrack_core::supervisor::Convergence;
    use crosstrack_core::track_geometry::{EstimatorConfig, GeometryEstimator};
    let cfg = SupervisorConfig {
        refine_for: None,
        convergence: Convergence::SETTLED,
        ..SupervisorConfig::default()
    };
    let joint =
        || AnyIdentifier::Joint(GeometryEstimator::new(EstimatorConfig::new(600.0)).unwrap());
    let rho = 1.0 / 1.003;

    let mut still = Harness::new(rho, joint(), cfg);
    still.straight(0.0, 60.0);
    assert_eq!(still.sup.mode(), Mode::Identifying, "{:?}", still.events);

    let mut moving = Harness::new(rho, joint(), cfg);
    weave(&mut moving, 60.0);
    let converged_at = moving
        .events
        .iter()
        .find(|(_, e)| matches!(e, Event::Converged(_)))
        .map(|(t, _)| *t)
        .expect("the weave converges");
    assert!(converged_at >= 20.0, "converged at {converged_at} s");
    let Event::Fixed {
        calibration: Some(c),
        ..
    } = moving.sup.fix()
    else {
        panic!("{:?}", moving.events)
    };
    let r = moving.robot.radius_mm;
    let (c_r, std) = (f64::from(c.c_r()), f64::from(c.c_r_std.unwrap()));
    assert!((c_r - r[1] / r[0]).abs() < 3.0 * std, "{c_r} ± {std}");

    // A window shorter than an identification period is refused.
    let bad = SupervisorConfig {
        convergence: Convergence::Settled {
            window: Duration::from_millis(100),
            sigmas: 1.0,
            consistency: 1.5,
        },
        ..SupervisorConfig::default()
    };
    assert_eq!(
        bad.validate(),
        Err(crosstrack_core::Error::InvalidParameter(
            "convergence.window"
        ))
    );
}
