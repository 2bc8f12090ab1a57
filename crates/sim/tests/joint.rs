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

/// After a joint identification the straight runs' odometry uses the
/// stored geometry: on a 2 m run its heading follows the robot's (which the
/// identified `C_R` keeps straight) to within what the identification's
/// uncertainty and the heading's random walk allow (3σ of both), where the
/// nominal odometry of the paper's identifiers reads the unequal wheels as
/// a turn of about `(C_R − 1)·d/b`.
#[test]
fn the_stored_geometry_calibrates_the_runs_odometry() {
    use crosstrack_sim::metrics::Phase;
    use crosstrack_sim::runner::run;
    let d_mm = 2000.0;
    let end_error = |identifier: &str| {
        let s = Scenario::from_toml(&format!(
            "seed = 5\n[identify]\nidentifier = \"{identifier}\"\nrequired = false\n\
             [drive]\nruns = 1\ndistance_mm = {d_mm}\n"
        ))
        .unwrap();
        let out = run(&s).unwrap();
        let last = *out.trace.iter().rfind(|r| r.phase == Phase::Drive).unwrap();
        let error = f64::from(last.odo_heading_deg - last.heading_deg).to_radians();
        (error, out.metrics)
    };
    let nominal_reading = -0.003 * d_mm / 600.0;
    let ((joint, m), (mrac, _)) = (end_error("joint"), end_error("mrac"));
    assert!(
        (mrac / nominal_reading - 1.0).abs() < 0.3,
        "nominal odometry: {mrac} rad vs {nominal_reading}"
    );
    // The identification's C_R error over the run, and the plant's heading
    // walk (about 5.5e-10 rad²/mm on concrete, docs/reproduction.md).
    let from_c_r = m.c_r_identified_std.unwrap() * d_mm / m.gauge_identified_mm.unwrap();
    let allowed = 3.0 * from_c_r.hypot((5.5e-10 * d_mm).sqrt());
    assert!(
        joint.abs() < allowed,
        "calibrated {joint} vs allowed {allowed}"
    );
    assert!(
        joint.abs() < 0.5 * mrac.abs(),
        "calibrated {joint} vs nominal {mrac}"
    );
}
