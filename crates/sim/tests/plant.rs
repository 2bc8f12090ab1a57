//! The plant's physics: determinism, the effect of the radii and of slip on
//! straight driving (`c_r_true`), step-size independence, the devices.

use std::cell::RefCell;

use crosstrack_core::dead_reckoning::Pose;
use crosstrack_core::time::{Duration, Instant};
use crosstrack_core::tracks::Tracks;
use crosstrack_hal::orientation::{Echo, OrientationSensor, SonarId};
use crosstrack_hal::track_drive::{Mode, TrackDrive};
use crosstrack_sim::devices::{Side, SimDrive, SimSonar};
use crosstrack_sim::plant::{LoadConfig, Plant, PlantConfig, SpeedSlip, Terrain};

/// Commands that make the steady sprocket speeds stand in the ratio `ratio`
/// (`ω_L/ω_R`) at a ground speed of about `v` mm/s, allowing for the droop
/// of the velocity loops under each track's steady load.
fn commands(c: &PlantConfig, v: f32, ratio: f32) -> Tracks<f32> {
    let w_r = v / c.radius_mm.right;
    let rolling = c.terrain.rolling_resistance * c.normal_load_n();
    let droop = |extra: f32| c.drive.left.droop_rad_s_per_n * (rolling + extra);
    Tracks::new(
        (ratio * w_r + droop(c.load.constant_n.left)) / c.drive.left.k_rad_s_per_mm_s,
        (w_r + droop(c.load.constant_n.right)) / c.drive.right.k_rad_s_per_mm_s,
    )
}

fn quiet() -> PlantConfig {
    PlantConfig {
        load: LoadConfig {
            random_std_n: 0.0,
            ..LoadConfig::default()
        },
        ..PlantConfig::default()
    }
}

/// Heading change over `secs` of driving with sprocket-speed ratio `ratio`.
fn drift(config: PlantConfig, ratio: f32, secs: u64) -> f32 {
    let mut p = Plant::new(config, 1).unwrap();
    p.set_command(commands(&config, 100.0, ratio));
    p.advance_to(Instant::from_millis(secs * 1000));
    p.pose().theta_rad
}

#[test]
fn the_same_seed_gives_the_same_run() {
    let run = |seed| {
        let mut p = Plant::new(PlantConfig::default(), seed).unwrap();
        p.set_command(Tracks::new(100.0, 110.0));
        p.advance_to(Instant::from_millis(5_000));
        let mut pings = Vec::new();
        while let Some(ping) = p.pop_ping() {
            pings.push(ping);
        }
        (p, pings)
    };
    assert_eq!(run(7), run(7));
    assert_ne!(run(7).0.pose(), run(8).0.pose());
}

#[test]
fn the_ratio_c_r_true_calls_for_drives_straight() {
    for config in [
        quiet(),
        PlantConfig {
            radius_mm: Tracks::new(146.0, 146.0 * 1.01),
            ..quiet()
        },
        // One track dragging on sand: slip now differs between the sides.
        PlantConfig {
            terrain: Terrain::SAND,
            load: LoadConfig {
                constant_n: Tracks::new(150.0, 0.0),
                random_std_n: 0.0,
                ..LoadConfig::default()
            },
            ..PlantConfig::default()
        },
    ] {
        let c_r = config.c_r_true();
        let unity = drift(config, 1.0, 40);
        let compensated = drift(config, c_r, 40);
        assert!(
            unity.abs() > 1e-3,
            "{config:?}: the mismatch must show: {unity}"
        );
        assert!(
            compensated.abs() < 2e-3 * unity.abs() + 1e-4,
            "{c_r}: {compensated} vs {unity}"
        );
    }
}

#[test]
fn slip_on_a_dragging_track_moves_c_r_true() {
    let base = quiet();
    let dragging = PlantConfig {
        load: LoadConfig {
            constant_n: Tracks::new(0.0, 200.0),
            random_std_n: 0.0,
            ..LoadConfig::default()
        },
        ..base
    };
    // More force on the right: more slip there, so it needs more sprocket
    // speed, i.e. a smaller ω_L/ω_R = C_R/C_L.
    assert!(
        dragging.c_r_true() < base.c_r_true() - 1e-3,
        "{}",
        dragging.c_r_true()
    );
    assert!(
        (base.c_r_true() - 146.438 / 146.0).abs() < 1e-6,
        "equal slip cancels"
    );
}

#[test]
fn physics_step_does_not_change_the_result() {
    let run = |step_us| {
        let config = PlantConfig {
            physics_step: Duration::from_micros(step_us),
            ..quiet()
        };
        let mut p = Plant::new(config, 1).unwrap();
        p.set_command(Tracks::new(100.0, 120.0));
        p.advance_to(Instant::from_millis(10_000));
        p.pose()
    };
    let (fine, coarse) = (run(250), run(1_000));
    assert!((fine.x_mm - coarse.x_mm).abs() < 1.0, "{fine:?} {coarse:?}");
    assert!((fine.y_mm - coarse.y_mm).abs() < 1.0);
    assert!((fine.theta_rad - coarse.theta_rad).abs() < 1e-3);
}

#[test]
fn devices_drive_the_plant() {
    let plant = RefCell::new(Plant::new(PlantConfig::default(), 3).unwrap());
    let mut left = SimDrive::new(&plant, Side::Left);
    let mut right = SimDrive::new(&plant, Side::Right);
    let mut sonar = SimSonar::new(&plant);
    assert!(left.set_velocity(100.0).is_err(), "not initialised");
    for d in [&mut left, &mut right] {
        d.initialise().unwrap();
        d.set_mode(Mode::ProportionalVelocity).unwrap();
        d.set_velocity(100.0).unwrap();
    }
    let mut pings = Vec::new();
    for ms in 1..=2_000 {
        plant.borrow_mut().advance_to(Instant::from_millis(ms));
        while let Some(p) = sonar.poll().unwrap() {
            pings.push(p);
        }
    }
    // r·K·100 mm/s at the nominal radius
    let v = left.velocity().unwrap();
    assert!((v - 146.0 * 7.608e-3 * 100.0).abs() < 1.5, "{v}");
    let expected = 2.0 * 146.0 * 7.608e-3 * 100.0 * left.counts_per_mm() * 0.98;
    assert!((left.position().unwrap() as f32 - expected).abs() < 0.05 * expected);
    // 25 pings per second, alternating, near 700 mm.
    assert!((48..=50).contains(&pings.len()), "{}", pings.len());
    let fronts = pings.iter().filter(|p| p.sensor == SonarId::Front).count();
    assert!((24..=25).contains(&fronts));
    let near = pings
        .iter()
        .filter(|p| matches!(p.echo, Echo::Range(r) if (r - 700.0).abs() < 10.0))
        .count();
    assert!(near >= 45, "{near}");
    left.stop().unwrap();
    assert!(plant.borrow().command().left.abs() < f32::EPSILON);
}

#[test]
fn a_new_run_starts_at_rest() {
    let mut p = Plant::new(PlantConfig::default(), 1).unwrap();
    p.set_command(Tracks::both(100.0));
    p.advance_to(Instant::from_millis(3_000));
    p.place(Pose::new(0.0, 0.0, 0.0));
    assert_eq!(p.sprocket_speed(), Tracks::both(0.0));
    assert_eq!(p.pose(), Pose::default());
}

#[test]
fn invalid_configurations_name_the_field() {
    let bad = PlantConfig {
        radius_mm: Tracks::new(-146.0, 146.0),
        ..PlantConfig::default()
    };
    assert_eq!(
        Plant::new(bad, 0).err(),
        Some(crosstrack_core::Error::InvalidParameter("r_l_mm"))
    );
    let bad = PlantConfig {
        physics_step: Duration::ZERO,
        ..PlantConfig::default()
    };
    assert!(Plant::new(bad, 0).is_err());
}

/// Slip shortens the travel in reverse as it does forward: driving back on
/// sand mirrors driving ahead (the slip has the sign of `F·ω`).
#[test]
fn reversing_slips_like_driving_forward() {
    let run = |command: f32| {
        let config = PlantConfig {
            terrain: Terrain::SAND,
            radius_mm: Tracks::both(146.0),
            ..quiet()
        };
        let mut p = Plant::new(config, 1).unwrap();
        p.set_command(Tracks::both(command));
        p.advance_to(Instant::from_millis(10_000));
        (p.pose(), p.slip(), p.encoder_counts())
    };
    let (ahead, slip_ahead, counts_ahead) = run(100.0);
    let (back, slip_back, counts_back) = run(-100.0);
    // (The counter floors: one count apart at most.)
    assert!((counts_back.left + counts_ahead.left).abs() <= 1);
    assert!(slip_ahead.left > 0.05 && (slip_back.left - slip_ahead.left).abs() < 1e-6);
    assert!(
        (back.x_mm + ahead.x_mm).abs() < 1e-2,
        "{back:?} vs {ahead:?}"
    );
}

/// Turning on the spot, the heading follows the encoders' travel difference
/// over `χ·b/(1 − i)`: the gauge odometry needs on this ground.
#[test]
fn a_spot_turn_turns_by_the_encoder_gauge() {
    for terrain in [Terrain::CONCRETE, Terrain::SAND] {
        let config = PlantConfig {
            terrain,
            radius_mm: Tracks::both(146.0),
            ..quiet()
        };
        let mut p = Plant::new(config, 1).unwrap();
        p.set_command(Tracks::new(-50.0, 50.0));
        p.advance_to(Instant::from_millis(8_000));
        let counts = p.encoder_counts();
        #[allow(clippy::cast_precision_loss)]
        let travel = (counts.right - counts.left) as f32 / config.counts_per_mm();
        let expected = travel / config.encoder_gauge_mm();
        let theta = p.pose().theta_rad;
        assert!(
            (theta / expected - 1.0).abs() < 2e-3,
            "{terrain:?}: {theta} vs {expected}"
        );
        // And not over χ·b, which the slip would make 0.5 % to 8.7 % too fast.
        let naive = travel / config.gauge_true_mm();
        assert!((theta / naive - 1.0).abs() > 4e-3);
    }
}

/// The mean ground-speed ratio `v_R/v_L` and sprocket speed (rad/s) over
/// the last 5 s of 15 s at equal sprocket speeds near `v` mm/s.
fn ratio_at_equal_sprockets(config: PlantConfig, v: f32) -> (f64, f64) {
    let mut p = Plant::new(config, 1).unwrap();
    p.set_command(commands(&config, v, 1.0));
    p.advance_to(Instant::from_millis(10_000));
    let (mut l, mut r, mut w, mut n) = (0.0_f64, 0.0_f64, 0.0_f64, 0.0_f64);
    for _ in 0..5_000 {
        p.step();
        let g = p.ground_speed();
        l += f64::from(g.left);
        r += f64::from(g.right);
        w += f64::from(p.sprocket_speed().mean());
        n += 1.0;
    }
    (r / l, w / n)
}

/// Slip that grows with speed, more on one side: `C_R` at 100 mm/s is not
/// `C_R` at 20 mm/s, by the documented amount; without it (the default)
/// the force-only plant needs one `C_R` at every speed.
#[test]
fn c_r_depends_on_speed_as_documented() {
    let worn = PlantConfig {
        speed_slip: SpeedSlip {
            per_mm_s: Tracks::new(0.0, 1e-5),
            ..SpeedSlip::default()
        },
        ..quiet()
    };
    let mut measured = Vec::new();
    for v in [20.0_f32, 100.0] {
        let (ratio, omega) = ratio_at_equal_sprockets(worn, v);
        // The closed form at the sprocket speed reached.
        #[allow(clippy::cast_possible_truncation)]
        let speed = (omega * f64::from(worn.nominal_radius_mm)) as f32;
        let expected = f64::from(worn.c_r_at(speed));
        assert!(
            (ratio - expected).abs() < 1e-5,
            "{v}: {ratio} vs {expected}"
        );
        measured.push(ratio);
        // The old model is the special case: no speed terms, one C_R.
        let (plain, _) = ratio_at_equal_sprockets(quiet(), v);
        assert!(
            (plain - f64::from(quiet().c_r_true())).abs() < 1e-5,
            "{plain}"
        );
        assert!((plain - 146.438 / 146.0).abs() < 1e-5);
    }
    // −C_R·Δc_v·ΔV/(1 − i_F): −8.1e-4 from 20 to 100 mm/s (to first order
    // in the slip, and with the speeds the droop leaves).
    let n = worn.normal_load_n();
    let i_f = f64::from(worn.terrain.slip(worn.terrain.rolling_resistance * n, n));
    let documented = -(146.438 / 146.0) * 1e-5 * 80.0 * (146.438 / 146.0) / (1.0 - i_f);
    assert!((documented + 8.1e-4).abs() < 1e-5, "{documented}");
    let moved = measured[1] - measured[0];
    assert!(
        (moved / documented - 1.0).abs() < 0.02,
        "{moved} vs {documented}"
    );
    assert!((f64::from(worn.c_r_at(100.0) - worn.c_r_at(20.0)) - documented).abs() < 1e-5);
    assert_eq!(
        quiet().c_r_at(20.0).to_bits(),
        quiet().c_r_at(100.0).to_bits()
    );
}

/// Accelerating adds `c_a·v̇` to a track's slip, exactly, and nothing once
/// the speed is steady.
#[test]
fn acceleration_adds_its_slip() {
    let c_a = 1e-6;
    let stretchy = PlantConfig {
        speed_slip: SpeedSlip {
            per_mm_s2: Tracks::new(c_a, 0.0),
            ..SpeedSlip::default()
        },
        ..quiet()
    };
    let (mut plain, mut with) = (
        Plant::new(quiet(), 1).unwrap(),
        Plant::new(stretchy, 1).unwrap(),
    );
    for p in [&mut plain, &mut with] {
        p.set_command(Tracks::both(100.0));
    }
    let mut largest = 0.0_f32;
    for _ in 0..2_000 {
        let before = with.sprocket_speed().left;
        plain.step();
        with.step();
        let accel = stretchy.radius_mm.left * (with.sprocket_speed().left - before) / with.step_s();
        let extra = with.slip().left - plain.slip().left;
        assert!(
            (extra - c_a * accel).abs() < 2e-7,
            "{extra} vs {}",
            c_a * accel
        );
        assert!(with.slip().right.to_bits() == plain.slip().right.to_bits());
        largest = largest.max(extra);
    }
    // 100 mm/s through a 0.1 s loop: about 1.1e3 mm/s² at the start.
    assert!(largest > 1e-3, "{largest}");
    assert!((with.slip().left - plain.slip().left).abs() < 1e-7);
}

/// Along a curved wall the twin sonars' heading is relative to the wall
/// there: a robot driving dead straight past a wall of radius `R` sees its
/// heading move by `−Δx/R`, the same signal a radius mismatch gives
/// (`atan((r_rear − r_front)/L)` against `−asin(x/R)`, to the order of
/// `L²/R²`).
#[test]
fn a_curved_wall_turns_the_sonar_heading() {
    for radius in [50_000.0_f32, -50_000.0] {
        let mut config = quiet();
        config.sonar.wall.radius_mm = radius;
        let mut p = Plant::new(config, 1).unwrap();
        for x in [0.0_f32, 600.0, 1300.0] {
            p.place(Pose::new(x, 0.0, 0.0));
            let hits = p.sonar_truth();
            let (front, rear) = (hits.left.unwrap(), hits.right.unwrap());
            let heading = ((rear.range_mm - front.range_mm) / 840.0).atan();
            // The wall's tangent at the sensors' midpoint has turned by x/R
            // away from the robot for R > 0: against it the body is turned
            // away from the wall, by −x/R.
            let expected = -(x / radius).asin();
            assert!(
                (heading - expected).abs() < 2e-5 + 1e-3 * expected.abs(),
                "R {radius}, x {x}: {heading} vs {expected}"
            );
        }
    }
}
