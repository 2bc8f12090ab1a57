//! The wall's shape against the identification of `C_R`: the straight
//! protocol's bias on a curved wall, the out-and-back protocol's
//! cancellation, and the wall check (`crosstrack_core::wall_check`).

use crosstrack_core::orientation_model::Calibration;
use crosstrack_sim::metrics::IdentificationMetrics;
use crosstrack_sim::runner::identify_only;
use crosstrack_sim::scenario::Scenario;

fn scenario(seed: u64, protocol: &str, sonar: &str) -> Scenario {
    Scenario::from_toml(&format!(
        "seed = {seed}\n[identify]\nidentifier = \"joint\"\nrequired = false\n\
         protocol = \"{protocol}\"\n[sonar]\n{sonar}\n"
    ))
    .unwrap()
}

/// The identification's `C_R` error against the plant's at the
/// identification speed, with the metrics and the calibration.
fn identify(s: &Scenario) -> (Option<f32>, IdentificationMetrics, Option<Calibration>) {
    let truth = s.plant_config().unwrap().c_r_at(s.identify.base_mm_s);
    let (m, c) = identify_only(s).unwrap();
    (c.map(|c| c.c_r() - truth), m, c)
}

/// Along a wall of radius `R` on the robot's left the sonars see the
/// robot turn by `x/R` more than it does, which is the drift of a `C_R`
/// error `−b/R` (b the effective gauge the estimator found): the same seed
/// on a straight wall and on curved walls of either sign differs by that,
/// to 10 %. No check along the wall can tell: the wall is not flagged.
#[test]
fn along_a_curved_wall_c_r_is_biased_by_the_gauge_over_the_radius() {
    let seed = 1;
    let (straight, _, _) = identify(&scenario(seed, "along", ""));
    let straight = straight.expect("a straight wall identifies");
    for radius in [2.0e5_f32, -2.0e5] {
        let s = scenario(seed, "along", &format!("wall_radius_mm = {radius}"));
        let (err, m, c) = identify(&s);
        let c = c.expect("a sag is invisible along the wall: applied");
        let predicted = -c.gauge_mm.unwrap() / radius;
        let bias = err.unwrap() - straight;
        assert!(
            (bias - predicted).abs() < 0.1 * predicted.abs(),
            "R = {radius}: bias {bias} vs -b/R = {predicted}"
        );
        assert!(!m.wall.unwrap().flagged, "{m:?}");
    }
}

/// Out and back along the same wall, the closures cancel its shape: on
/// walls with 1 mm of sag either way over the 1.2 m driven — where the
/// straight protocol is off by 3.3e-3 — the identified `C_R` is within
/// three of its own standard deviations of the plant's, its error moves by
/// less than half that std from the straight wall's of the same seed,
/// and the measured profile has the wall's curvature `1/R` (to 20 %).
#[test]
fn out_and_back_cancels_a_curved_wall() {
    for seed in 1..=3 {
        let (straight, _, _) = identify(&scenario(seed, "out_and_back", ""));
        let straight = straight.expect("a straight wall identifies");
        for radius in [2.0e5_f32, -2.0e5] {
            let s = scenario(seed, "out_and_back", &format!("wall_radius_mm = {radius}"));
            let (err, m, c) = identify(&s);
            let w = m.wall.unwrap();
            let curvature = w.curvature_per_mm.unwrap() as f32;
            assert!(
                (curvature * radius - 1.0).abs() < 0.2,
                "seed {seed}, R = {radius}: curvature {curvature}"
            );
            let (Some(err), Some(c)) = (err, c) else {
                panic!("seed {seed}, R = {radius}: nothing identified: {m:?}");
            };
            let std = c.c_r_std.unwrap();
            assert!(
                err.abs() < 3.0 * std,
                "seed {seed}, R = {radius}: {err} ± {std}"
            );
            assert!(
                (err - straight).abs() < 0.5 * std,
                "seed {seed}, R = {radius}: {err} vs {straight} on the straight wall (std {std})"
            );
        }
    }
}

/// A straight wall is not flagged, whichever the protocol.
#[test]
fn a_straight_wall_is_not_flagged() {
    for seed in 1..=3 {
        for protocol in ["along", "out_and_back"] {
            let (_, m, c) = identify(&scenario(seed, protocol, ""));
            let w = m.wall.unwrap();
            assert!(!w.flagged && c.is_some(), "seed {seed}, {protocol}: {m:?}");
        }
    }
}

/// A wall whose shape the out-and-back cancellation cannot be shown to
/// leave within the accuracy asked (here a tolerance of 1e-5 on `C_R`
/// against 20 m of radius: 9 mm of sag) is reported, and nothing is
/// stored: `wall_flagged` is true and the runs drive with `C_R = 1`.
#[test]
fn a_wall_beyond_the_threshold_is_flagged_and_nothing_is_stored() {
    use crosstrack_sim::runner::run;
    let s = Scenario::from_toml(
        "seed = 1\n[identify]\nidentifier = \"joint\"\nrequired = false\n\
         protocol = \"out_and_back\"\nwall_tolerance_c_r = 1e-5\n\
         [sonar]\nwall_radius_mm = 2e4\n[drive]\nruns = 1\ndistance_mm = 100.0\n",
    )
    .unwrap();
    let m = run(&s).unwrap().metrics;
    let id = m.identification.as_ref().unwrap();
    let w = id.wall.unwrap();
    assert!(m.wall_flagged && w.flagged, "{w:?}");
    assert!(w.bias_bound_c_r.unwrap() > w.tolerance_c_r);
    assert_eq!(id.refused, Some("wall_not_straight"));
    assert!(!id.usable);
    assert_eq!(m.c_r_identified, None);
    assert_eq!(
        m.c_r_used.to_bits(),
        1.0_f64.to_bits(),
        "C_R = 1 in the runs"
    );
}

/// Out and back needs the joint estimator, and an unknown protocol is
/// refused naming the key.
#[test]
fn the_protocol_is_checked_when_the_scenario_is_read() {
    for toml in [
        "[identify]\nidentifier = \"mrac\"\nprotocol = \"out_and_back\"\n",
        "[identify]\nidentifier = \"joint\"\nprotocol = \"sideways\"\n",
    ] {
        let e = Scenario::from_toml(toml).unwrap_err().to_string();
        assert!(e.contains("identify.protocol"), "{e}");
    }
    let s = scenario(1, "out_and_back", "");
    assert_eq!(s.weave_mm_s(), Ok(0.0), "the turn excites the gauge");
}
