//! What the controller knows: by default the nominal geometry and drive
//! gains fitted on an excitation run, never the plant's own; the truth
//! only when the scenario asks for it.

use crosstrack_sim::knowledge::{self, Knowledge};
use crosstrack_sim::runner::{RunError, knowledge as learn, run};
use crosstrack_sim::scenario::Scenario;

fn scenario(text: &str) -> Scenario {
    Scenario::from_toml(text).unwrap()
}

/// The fit finds each drive loop's DC gain within its own standard error
/// (three of them) and about 1 %: the plant's gain under the load it drives
/// against. It is a measurement, not a copy.
#[test]
fn the_excitation_run_measures_the_drive_gains() {
    for text in [
        "",
        // Unequal loops: the fit follows the robot, not the paper's values.
        "[plant]\nk_l = 7.0e-3\nk_r = 7.7e-3\ntau_l_s = 0.08\ntau_r_s = 0.15",
        "[stack]\nlevel = \"register\"",
    ] {
        let s = scenario(text);
        let know = learn(&s).unwrap();
        let fit = know.fit.expect("fitted by default");
        assert_eq!(know.source(), "fitted");
        for (got, truth, std) in [
            (know.model.k_l, s.plant.k_l, fit.left.gain_std),
            (know.model.k_r, s.plant.k_r, fit.right.gain_std),
        ] {
            assert!(
                (got - truth).abs() <= 3.0 * std,
                "{text:?}: {got} vs {truth} ± {std}"
            );
            assert!(
                (got / truth - 1.0).abs() < 0.01,
                "{text:?}: {got} vs {truth}"
            );
            assert!(got.to_bits() != truth.to_bits());
        }
        // κ = K_R/K_L within three of its propagated standard errors.
        let kappa = s.plant.k_r / s.plant.k_l;
        let rel = (fit.left.gain_std / know.model.k_l).hypot(fit.right.gain_std / know.model.k_r);
        assert!(
            (know.model.kappa() / kappa - 1.0).abs() <= 3.0 * rel,
            "{text:?}: {} vs {kappa} (± {rel} relative)",
            know.model.kappa()
        );
        // The nominal geometry, not the plant's effective gauge or radii.
        assert!((know.model.gauge_mm - s.plant.gauge_mm).abs() < f32::EPSILON);
        assert!((know.model.nominal_radius_mm - s.plant.nominal_radius_mm).abs() < f32::EPSILON);
        // The time constants are read long: the encoder speed is a mean over
        // the control period, and a first-order model without delay reads
        // that lag (and, at register level, the chip's sampling) as a slower
        // loop.
        let (tl, tr) = know.tau_s;
        assert!(tl > s.plant.tau_l_s && tr > s.plant.tau_r_s, "{tl} {tr}");
        if s.stack.level == "functional" {
            let period = 0.03;
            assert!(
                tl < s.plant.tau_l_s + period && tr < s.plant.tau_r_s + period,
                "{tl} {tr}"
            );
        }
    }
}

/// `drive_gains = "plant"` hands over the truth, bit for bit.
#[test]
fn the_truth_only_on_request() {
    let s = scenario("[controller]\ndrive_gains = \"plant\"\ngauge_mm = 660.0");
    let know = learn(&s).unwrap();
    assert_eq!(
        know,
        Knowledge {
            model: crosstrack_core::orientation_model::OrientationModel {
                k_l: s.plant.k_l,
                k_r: s.plant.k_r,
                nominal_radius_mm: s.plant.nominal_radius_mm,
                gauge_mm: 660.0,
            },
            tau_s: (s.plant.tau_l_s, s.plant.tau_r_s),
            fit: None,
        }
    );
    assert!(!knowledge::needs_excitation(&s).unwrap());
}

/// `metrics.json` says what the controller believed, beside the truth.
#[test]
fn metrics_carry_the_truth_and_the_belief() {
    let s = scenario("[drive]\nmode = \"cross_coupled\"\nruns = 1\ndistance_mm = 500.0");
    let m = run(&s).unwrap().metrics;
    let json = serde_json::to_value(&m).unwrap();
    let plant = s.plant_config().unwrap();
    // χ·b of concrete's 1.1 and the 600 mm gauge.
    assert!((json["gauge_true_mm"].as_f64().unwrap() - 660.0).abs() < 1e-3);
    assert!((m.c_r_true - f64::from(plant.c_r_true())).abs() < 1e-9);
    assert!((m.c_r_true_identify - m.c_r_true).abs() < 1e-9);
    let belief = &json["controller_model"];
    assert_eq!(belief["drive_gains"], "fitted");
    assert!((belief["gauge_mm"].as_f64().unwrap() - 600.0).abs() < 1e-9);
    assert!(belief["k_l_std"].as_f64().unwrap() > 0.0);
}

/// A robot whose encoders cannot be read gives no fit, and the run says
/// which loop and why instead of driving on invented gains.
#[test]
fn a_refused_fit_is_an_error() {
    let s = scenario("[faults]\nencoder_glitch_rate = 1.0");
    match run(&s) {
        Err(RunError::DriveFit(why)) => assert!(why.contains("left drive loop"), "{why}"),
        other => panic!("{other:?}"),
    }
}
