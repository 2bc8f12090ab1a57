//! The pwm-level stack as a whole: the scenario runs as on the functional
//! stack, and the IMU heading identifies `C_R` as its bias allows.

use crosstrack_sim::runner::run;
use crosstrack_sim::scenario::{Scenario, ScenarioError};

/// The whole scenario (identification along the wall, then the ten 4 m
/// runs) on the pwm-level stack gives what the functional stack gives: the
/// same identified `C_R` within its reported standard deviation, and the
/// final position error within 10 %.
#[test]
fn the_pwm_stack_identifies_and_drives_as_the_functional_one() {
    let at = |level: &str| {
        let s = Scenario::from_toml(&format!("seed = 1\n[stack]\nlevel = \"{level}\"\n")).unwrap();
        run(&s).unwrap().metrics
    };
    let (functional, pwm) = (at("functional"), at("pwm"));
    let (c_f, c_p) = (
        functional.c_r_identified.unwrap(),
        pwm.c_r_identified.unwrap(),
    );
    let std = functional.c_r_identified_std.unwrap();
    assert!((c_p - c_f).abs() < std, "C_R {c_p} (pwm) vs {c_f} ± {std}");
    let (e_f, e_p) = (
        functional.summary.max_final_position_error_mm,
        pwm.summary.max_final_position_error_mm,
    );
    assert!(
        (e_p - e_f).abs() < 0.1 * e_f,
        "final error {e_p} mm (pwm) vs {e_f} mm"
    );
}

/// With `heading = "imu"` the identifier sees the integrated gyro instead
/// of the wall. What limits it is the bias left after the standstill: the
/// mean of `f·T` samples of noise `N·√f` is off by `σ_b = N/√T` rad/s, a
/// yaw rate the identifier cannot tell from a radius mismatch, worth
/// `σ_b·b/v` in `C_R` at speed `v` on gauge `b`.
#[test]
fn the_imu_heading_identifies_c_r_to_its_bias_error() {
    let s = Scenario::from_toml(
        "seed = 1\n[drive]\nruns = 1\n[stack]\nlevel = \"pwm\"\nheading = \"imu\"\nimu_standstill_s = 10.0\n",
    )
    .unwrap();
    let m = run(&s).unwrap().metrics;
    let n = (s.stack.imu_noise_mdps_rt_hz * 1e-3).to_radians();
    let sigma_b = n / s.stack.imu_standstill_s.sqrt();
    let sigma_c = f64::from(sigma_b * s.plant.gauge_mm / s.identify.base_mm_s);
    let error = m.c_r_identified.unwrap() - m.c_r_true;
    assert!(
        error.abs() < 3.0 * sigma_c,
        "C_R error {error} with the IMU, bias-limited σ {sigma_c}"
    );
    // And the straight run with that C_R ends as close as the sonar's do.
    assert!(
        m.summary.max_final_position_error_mm < 20.0,
        "{:?}",
        m.summary
    );
}

#[test]
fn the_imu_heading_needs_the_pwm_stack_and_a_long_enough_standstill() {
    for (toml, key) in [
        ("[stack]\nheading = \"imu\"\n", "stack.heading"),
        (
            "[stack]\nlevel = \"pwm\"\nheading = \"gps\"\n",
            "stack.heading",
        ),
        (
            "[stack]\nlevel = \"pwm\"\nimu_standstill_s = 0.5\n",
            "stack.imu_standstill_s",
        ),
        (
            "[stack]\nlevel = \"pwm\"\nimu_noise_mdps_rt_hz = 0.0\n",
            "stack.imu_noise_mdps_rt_hz",
        ),
    ] {
        match Scenario::from_toml(toml) {
            Err(ScenarioError::Invalid { key: k, .. }) => assert_eq!(k, key, "{toml}"),
            other => panic!("{toml}: {other:?}"),
        }
    }
}
