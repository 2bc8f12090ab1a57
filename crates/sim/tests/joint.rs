//! The joint identification of `C_R` and the effective gauge on the full
//! plant, the controller told only the nominal geometry.

use crosstrack_sim::runner::identify_only;
use crosstrack_sim::scenario::Scenario;

fn scenario(extra: &str) -> Scenario {
    Scenario::from_toml(&format!(
        "seed = 7\n[identify]\nidentifier = \"joint\"\nrequired = false\n{extra}"
    ))
    .unwrap()
}

/// A skid-steer robot the controller was not told about (ICR expansion 1.3,
/// `r_R/r_L` = 1.006): after the default 60 s weave along the wall, `C_R`
/// and the gauge are within three of their reported standard deviations of
/// the plant's (the gauge on the encoders' scale, what encoder increments
/// measure), and the estimate converged.
#[test]
fn an_unseen_skid_steer_robot_is_identified_with_its_gauge() {
    let s = scenario("[plant]\nicr_expansion = 1.3\nr_r_mm = 146.876\n");
    let plant = s.plant_config().unwrap();
    let (m, calibration) = identify_only(&s).unwrap();
    let c = calibration.expect("converged and applied");
    assert!(m.converged_at_s.is_some() && m.refused.is_none(), "{m:?}");
    let true_c_r = plant.c_r_at(s.identify.base_mm_s);
    let (c_r, c_std) = (c.c_r(), c.c_r_std.unwrap());
    assert!(
        (c_r - true_c_r).abs() < 3.0 * c_std,
        "C_R {c_r} ± {c_std} vs {true_c_r}"
    );
    let (gauge, g_std) = (c.gauge_mm.unwrap(), c.gauge_std_mm.unwrap());
    let true_gauge = plant.encoder_gauge_mm();
    assert!(
        (gauge - true_gauge).abs() < 3.0 * g_std,
        "gauge {gauge} ± {g_std} vs {true_gauge}"
    );
    // The nominal 600 mm is far outside: the gauge was learnt.
    assert!((gauge - 600.0).abs() > 50.0 * g_std);
}

/// Too short to converge: the estimate is refused with its reason, unless
/// the scenario asks for the unconverged estimate.
#[test]
fn an_unconverged_estimate_is_refused_unless_asked_for() {
    let (m, c) = identify_only(&scenario("duration_s = 8.0\n")).unwrap();
    assert!(c.is_none());
    assert_eq!(m.refused, Some("not_converged"));
    let (m, c) = identify_only(&scenario("duration_s = 8.0\napply_unconverged = true\n")).unwrap();
    assert!(c.is_some() && m.refused.is_none());
}

/// The weave's defaults follow the identifier, and a scenario giving a
/// weave to an identifier of `B_p` (which describes straight driving only)
/// is refused naming the key.
#[test]
fn the_weave_belongs_to_the_joint_estimator() {
    assert_eq!(scenario("").weave_mm_s(), Ok(8.0));
    let mrac = Scenario::from_toml("[identify]\nidentifier = \"mrac\"\n").unwrap();
    assert_eq!(mrac.weave_mm_s(), Ok(0.0));
    assert_eq!(mrac.apply_unconverged(), Ok(true));
    let e = Scenario::from_toml("[identify]\nidentifier = \"rls\"\nweave_mm_s = 5.0\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("identify.weave_mm_s"), "{e}");
}
