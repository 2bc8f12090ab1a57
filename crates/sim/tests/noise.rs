//! The sonars' range noise the controller believes is a user's guess
//! (`[controller] sonar_range_std_mm`): 3× too large or too small, the
//! joint identification learns the heading noise from its innovations, and
//! `C_R` and its reported std stay honest.

use crosstrack_sim::experiments::unseen_plant;
use crosstrack_sim::runner::identify_only;
use crosstrack_sim::scenario::Scenario;

const SEEDS: u64 = 8;

/// Over 8 unseen plants (`experiments::unseen_plant`) with the controller's
/// range noise `factor` times the plant's: `(C_R − truth)/std` has an rms
/// in [0.6, 1.6] (a std that is honest, neither hiding the error nor 3×
/// pessimistic), and the heading noise the estimator learnt is the
/// plant's 0.1° within 30 % in variance — the learnt scale is the truth's
/// ratio of the plant's heading variance to the reported one.
fn honest_with_belief(factor: f32) {
    let mut sum = 0.0;
    for seed in 1..=SEEDS {
        let mut s = unseen_plant(&Scenario::default(), seed);
        // The excitation run is not what this is about.
        s.controller.drive_gains = "plant".to_string();
        s.identify.required = false;
        let plant = s.plant_config().unwrap();
        s.controller.sonar_range_std_mm = factor * plant.sonar.noise_mm;
        let (m, c) = identify_only(&s).unwrap();
        let c =
            c.unwrap_or_else(|| panic!("belief {factor}x, seed {seed}: nothing applied: {m:?}"));
        let truth = f64::from(plant.c_r_at(s.identify.base_mm_s));
        let z = (f64::from(c.c_r()) - truth) / f64::from(c.c_r_std.unwrap());
        sum += z * z;
        let joint = m.joint.unwrap();
        let heading_var = f64::from(s.sonar.noise_deg).to_radians().powi(2);
        let ratio = joint.heading_std_rad.powi(2) / heading_var;
        assert!(
            (ratio - 1.0).abs() < 0.3,
            "belief {factor}x, seed {seed}: learnt scale {} is {ratio} of the truth's",
            joint.heading_noise_scale
        );
    }
    #[allow(clippy::cast_precision_loss)]
    let rms = (sum / SEEDS as f64).sqrt();
    assert!((0.6..=1.6).contains(&rms), "belief {factor}x: rms z {rms}");
}

#[test]
fn a_range_noise_believed_3x_too_large_is_learnt() {
    honest_with_belief(3.0);
}

#[test]
fn a_range_noise_believed_3x_too_small_is_learnt() {
    honest_with_belief(1.0 / 3.0);
}
