//! The paper's claims on the simulated ANDROS, on short runs (the 100-seed
//! sweeps are `crosstrack paper`, not tests).

use crosstrack_sim::metrics::{Phase, TraceRow};
use crosstrack_sim::runner::{identify_only, run};
use crosstrack_sim::scenario::Scenario;

fn straight(mode: &str, distance_mm: f32, runs: u32) -> Scenario {
    let mut s = Scenario::default();
    s.drive.mode = mode.to_string();
    s.drive.distance_mm = distance_mm;
    s.drive.runs = runs;
    s
}

/// `∫(v_R − v_L) dt` of one run from the encoders: the tracks' position
/// difference, mm (Fig. 6).
fn position_difference(trace: &[TraceRow]) -> f64 {
    let rows: Vec<&TraceRow> = trace
        .iter()
        .filter(|r| r.phase == Phase::Drive && r.run == 0)
        .collect();
    rows.windows(2)
        .map(|w| f64::from(w[1].meas_r_mm_s - w[1].meas_l_mm_s) * (w[1].t_s - w[0].t_s))
        .sum()
}

/// Fig. 5/6: independent loops leave a mean speed difference and a growing
/// track position difference; cross-coupling removes both.
#[test]
fn cross_coupling_removes_the_internal_error() {
    let ind = run(&straight("independent", 3000.0, 1)).unwrap();
    let cc = run(&straight("cross_coupled", 3000.0, 1)).unwrap();
    let (i, c) = (&ind.metrics.runs[0], &cc.metrics.runs[0]);
    // K_L ≠ K_R with P loops: v_R − v_L ≈ −1.4 mm/s at 100 mm/s.
    assert!(
        i.mean_track_speed_difference_mm_s < -1.0,
        "{}",
        i.mean_track_speed_difference_mm_s
    );
    assert!(
        c.mean_track_speed_difference_mm_s.abs() < 0.02,
        "{}",
        c.mean_track_speed_difference_mm_s
    );
    let (pi, pc) = (
        position_difference(&ind.trace),
        position_difference(&cc.trace),
    );
    assert!(pi < -30.0, "independent: {pi} mm");
    assert!(pc.abs() < 2.0, "cross-coupled: {pc} mm");
    // The independent robot turns away for real; cross-coupling with C_R = 1
    // still drifts with the radius mismatch, but far less.
    assert!(i.max_abs_contour_error_mm > 3.0 * c.max_abs_contour_error_mm);
}

/// Table 1: the hybrid controller's errors are far below cross-coupling only.
#[test]
fn hybrid_beats_cross_coupling_only() {
    let mut hybrid = straight("hybrid", 4000.0, 3);
    hybrid.identify.identifier = "rls".to_string();
    let hybrid = run(&hybrid).unwrap().metrics;
    let cc = run(&straight("cross_coupled", 4000.0, 3)).unwrap().metrics;
    let (h, c) = (&hybrid.summary, &cc.summary);
    assert!(hybrid.c_r_identified.is_some());
    assert!(
        h.max_abs_contour_error_mm < 0.4 * c.max_abs_contour_error_mm,
        "{h:?} vs {c:?}"
    );
    assert!(
        h.max_abs_orientation_error_deg < 0.4 * c.max_abs_orientation_error_deg,
        "{h:?} vs {c:?}"
    );
    // The paper's bounds for its robot: < 1.3 cm / 1° and < 6.7 cm / 3.2°.
    assert!(h.max_abs_orientation_error_deg < 1.0 && c.max_abs_orientation_error_deg < 3.2);
}

/// The identified C_R is within 3σ (the identifier's own σ) of the truth,
/// for several seeds and mismatches of both signs, when the controller knows
/// the effective gauge (χ·b on the encoders' scale); its drive gains are
/// its own fit's.
#[test]
fn identified_c_r_is_within_three_sigma() {
    for (ratio, identifier) in [
        (0.995_f32, "rls"),
        (1.003, "rls"),
        (1.01, "rls"),
        (1.003, "mrac"),
        (0.99, "mrac"),
    ] {
        for seed in [1, 2, 3] {
            let mut s = Scenario {
                seed,
                ..Scenario::default()
            };
            s.identify.identifier = identifier.to_string();
            s.plant.r_r_mm = s.plant.r_l_mm * ratio;
            s.controller.gauge_mm = Some(s.plant_config().unwrap().encoder_gauge_mm());
            let truth = f64::from(s.plant_config().unwrap().c_r_true());
            let (_, cal) = identify_only(&s).unwrap();
            let cal = cal.expect("an estimate after 60 s");
            let std = f64::from(cal.c_r_std.expect("a spread"));
            let err = f64::from(cal.c_r()) - truth;
            assert!(
                err.abs() <= 3.0 * std,
                "{identifier} ratio {ratio} seed {seed}: {err:+.5} vs σ {std:.5}"
            );
            assert!(std < 0.002, "{identifier}: σ {std}");
        }
    }
}

/// Skid steering the controller does not know about: the turn rate is
/// ΔV/(χ·b), so the identified C_R − 1 shrinks by 1/χ (a documented bias).
#[test]
fn an_unknown_effective_gauge_biases_by_chi() {
    let mut s = Scenario::default();
    s.identify.identifier = "rls".to_string();
    s.identify.duration_s = 120.0;
    s.plant.r_r_mm = s.plant.r_l_mm * 1.03;
    let truth = f64::from(s.plant_config().unwrap().c_r_true());
    let (_, cal) = identify_only(&s).unwrap();
    let cal = cal.unwrap();
    let expected = 1.0 + (truth - 1.0) / 1.1;
    let std = f64::from(cal.c_r_std.unwrap());
    assert!(
        (f64::from(cal.c_r()) - expected).abs() < 3.0 * std,
        "{} vs {expected}",
        cal.c_r()
    );
    assert!(
        (f64::from(cal.c_r()) - truth).abs() > 3.0 * std,
        "the bias must be visible"
    );
}

/// A bad scenario file is rejected and the message names the key.
#[test]
fn bad_scenarios_name_the_key() {
    for (text, key) in [
        ("[plant]\nr_l_mm = -146.0\n", "plant.r_l_mm"),
        ("[identify]\nduration_s = 0\n", "identify.duration_s"),
        ("[drive]\nspeed_mm_s = \"fast\"\n", "drive.speed_mm_s"),
        ("[sonar]\nnoise = 0.1\n", "sonar.noise"),
    ] {
        let err = Scenario::from_toml(text).unwrap_err().to_string();
        assert!(err.contains(key), "{text:?}: {err}");
    }
}
