//! `[faults]`: every key is checked and named, and a faulted run injects
//! and counts what it says.

use crosstrack_sim::runner::run;
use crosstrack_sim::scenario::{Scenario, ScenarioError};

/// The paper's identifier (its 20 s identification converges; the joint
/// estimator's settling needs longer): these tests are about the faults.
fn scenario(extra: &str) -> Result<Scenario, ScenarioError> {
    Scenario::from_toml(&format!(
        "seed = 5\n[identify]\nduration_s = 20.0\nidentifier = \"mrac\"\n[drive]\ndistance_mm = 500.0\nruns = 1\n{extra}"
    ))
}

#[test]
fn bad_fault_values_name_their_key() {
    for (text, key) in [
        ("sonar_dropout = 1.5", "faults.sonar_dropout"),
        ("sonar_spike_rate = -0.1", "faults.sonar_spike_rate"),
        ("sonar_stuck_after_s = -1.0", "faults.sonar_stuck_after_s"),
        ("encoder_glitch_rate = nan", "faults.encoder_glitch_rate"),
        ("bus_error_rate = 2.0", "faults.bus_error_rate"),
        ("link_bit_error_rate = -1.0", "faults.link_bit_error_rate"),
        ("deadline_jitter = 0.5", "faults.deadline_jitter"),
        ("missed_tick_rate = inf", "faults.missed_tick_rate"),
        ("power_cut_at_s = nan", "faults.power_cut_at_s"),
        ("sonar_dropuot = 0.1", "faults.sonar_dropuot"),
    ] {
        let err = scenario(&format!("[faults]\n{text}\n")).unwrap_err();
        assert!(err.to_string().contains(key), "{text}: {err}");
    }
}

#[test]
fn no_faults_by_default_and_nothing_injected() {
    let s = scenario("").unwrap();
    assert!(s.faults_config().unwrap().none());
    let m = run(&s).unwrap().metrics;
    let i = m.faults.injected;
    assert_eq!(
        (
            i.sonar_dropouts,
            i.sonar_spikes,
            i.encoder_glitches,
            i.missed_ticks
        ),
        (0, 0, 0, 0)
    );
}

#[test]
fn a_faulted_run_injects_at_its_rates() {
    let s = scenario(
        "[faults]\nsonar_dropout = 0.1\nsonar_spike_rate = 0.05\ndeadline_jitter = 0.2\nmissed_tick_rate = 0.02\n",
    )
    .unwrap();
    let m = run(&s).unwrap().metrics;
    let i = m.faults.injected;
    // 20 s of pings every 40 ms: about 500 pings, 10 % dropped.
    assert!((25..=75).contains(&i.sonar_dropouts), "{i:?}");
    assert!(i.sonar_spikes > 5, "{i:?}");
    assert!(i.missed_ticks > 5 && i.jittered_ticks > 100, "{i:?}");
    // And the identification still ends with a plausible C_R.
    let c_r = m.c_r_identified.unwrap();
    assert!((c_r - m.c_r_true).abs() < 3e-3, "{c_r}");
}

#[test]
fn a_brown_out_reboots_to_the_stored_calibration_and_finishes_the_run() {
    let base = "[drive]\ndistance_mm = 2000.0\nruns = 1\n";
    let s = |extra: &str| {
        Scenario::from_toml(&format!(
            "seed = 5\n[identify]\nduration_s = 60.0\n{base}{extra}"
        ))
        .unwrap()
    };
    let clean = run(&s("")).unwrap();
    let cut = run(&s("[faults]\npower_cut_at_s = 8.0\n")).unwrap();
    let m = &cut.metrics;
    assert_eq!(m.faults.injected.power_cuts, 1);
    // The runs drive with the C_R read back from flash: the identified one
    // (60 s of identification give a spread small enough to store).
    let identified = m.c_r_identified.unwrap();
    assert!(m.c_r_identified_std.unwrap() < 2e-3);
    assert_eq!(m.c_r_used.to_bits(), identified.to_bits());
    assert_eq!(m.c_r_used.to_bits(), clean.metrics.c_r_used.to_bits());
    #[allow(clippy::cast_possible_truncation)]
    let identified_f32 = identified as f32;
    let after_cut: Vec<_> = cut
        .trace
        .iter()
        .filter(|r| r.t_s > 9.0 && matches!(r.phase, crosstrack_sim::metrics::Phase::Drive))
        .collect();
    assert!(!after_cut.is_empty());
    assert!(
        after_cut
            .iter()
            .all(|r| r.c_r_in_force.to_bits() == identified_f32.to_bits()),
        "rebooted with another C_R"
    );
    // The robot stopped (no command while the controller was down), then
    // finished the run: its end point is as good as without the cut,
    // within the extra heading wander of one stop and restart.
    let (a, b) = (
        clean.metrics.runs[0].final_position_error_mm,
        m.runs[0].final_position_error_mm,
    );
    assert!(b < a + 15.0, "clean {a:.1} mm, with a brown-out {b:.1} mm");
    assert!(m.runs[0].duration_s > clean.metrics.runs[0].duration_s);
}

#[test]
fn a_calibration_too_uncertain_to_store_is_not_the_robots_memory() {
    // 12 s of identification: an estimate, but no spread estimate yet (the
    // MRAC averages after a 15 s burn-in): it is not written to flash, so
    // the runs boot uncalibrated and drive with C_R = 1.
    let s = Scenario::from_toml(
        "seed = 2\n[identify]\nduration_s = 12.0\nidentifier = \"mrac\"\n[drive]\ndistance_mm = 300.0\nruns = 1\n",
    )
    .unwrap();
    let m = run(&s).unwrap().metrics;
    assert!(m.c_r_identified.is_some());
    assert!(m.c_r_identified_std.is_none());
    assert_eq!(m.c_r_used.to_bits(), 1.0_f64.to_bits());
}
