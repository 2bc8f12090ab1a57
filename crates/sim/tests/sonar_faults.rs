//! Sonar fault classes against the identification: the identifier freezes
//! or rejects, `C_R` never leaves its projection bounds, and the estimate
//! stays within a stated multiple of the fault-free spread.

use rayon::prelude::*;

use crosstrack_core::degraded::Fault;
use crosstrack_sim::runner::{identify_only, run};
use crosstrack_sim::scenario::Scenario;

const SEEDS: u64 = 8;

/// The paper's identifier, whose response to each sonar fault these tests
/// pin down.
fn scenario(seed: u64, faults: &str) -> Scenario {
    Scenario::from_toml(&format!(
        "seed = {seed}\n[identify]\nidentifier = \"mrac\"\n[drive]\nruns = 1\ndistance_mm = 200.0\n[faults]\n{faults}\n"
    ))
    .unwrap()
}

/// RMS of `C_R − c_r_true` over the seeds (None: an identification that
/// fixed nothing), and the worst absolute error.
fn errors(faults: &str) -> (f64, f64, usize) {
    let results: Vec<Option<f64>> = (1..=SEEDS)
        .into_par_iter()
        .map(|seed| {
            let s = scenario(seed, faults);
            let truth = f64::from(s.plant_config().unwrap().c_r_true());
            let range = s.supervisor_config().unwrap().c_r_range;
            let (_, calibration) = identify_only(&s).unwrap();
            calibration.map(|c| {
                let c_r = c.c_r();
                assert!(
                    c_r.is_finite() && (range.min..=range.max).contains(&c_r),
                    "{faults}: C_R {c_r} outside its bounds"
                );
                f64::from(c_r) - truth
            })
        })
        .collect();
    let fixed: Vec<f64> = results.iter().flatten().copied().collect();
    let rms = (fixed.iter().map(|e| e * e).sum::<f64>() / fixed.len().max(1) as f64).sqrt();
    let worst = fixed.iter().fold(0.0_f64, |w, e| w.max(e.abs()));
    (rms, worst, fixed.len())
}

/// The fault-free spread: the RMS error of the identified `C_R` over the
/// seeds (measured 4.0e-4 with the default MRAC).
fn clean() -> f64 {
    let (rms, _, n) = errors("");
    assert_eq!(n as u64, SEEDS);
    assert!(rms > 0.0 && rms < 1e-3, "{rms}");
    rms
}

#[test]
fn spikes_dropouts_and_crosstalk_stay_within_twice_the_fault_free_spread() {
    let clean = clean();
    // Measured: spikes 3.7e-4, dropouts 4.0e-4, crosstalk 5.2e-4.
    for faults in [
        "sonar_spike_rate = 0.10",
        "sonar_dropout = 0.20",
        "sonar_crosstalk_rate = 0.05",
    ] {
        let (rms, _, n) = errors(faults);
        assert_eq!(n as u64, SEEDS, "{faults}: every seed still identifies");
        assert!(rms <= 2.0 * clean, "{faults}: {rms:.2e} vs {clean:.2e}");
    }
}

#[test]
fn a_biased_sensor_is_absorbed_by_the_heading_offset() {
    // 50 mm on the front sensor is a constant 3.4° heading offset, which the
    // model's initial-heading term takes up (measured 4.02e-4 vs 4.00e-4).
    let clean = clean();
    let (rms, _, n) = errors("sonar_bias_mm = 50.0");
    assert_eq!(n as u64, SEEDS);
    assert!(rms <= 1.1 * clean, "{rms:.2e} vs {clean:.2e}");
}

#[test]
fn delayed_readings_are_used_while_fresh_and_frozen_when_stale() {
    let clean = clean();
    // 40 ms late: still within the supervisor's 250 ms heading age.
    let (rms, _, n) = errors("sonar_delay_ms = 40.0");
    assert_eq!(n as u64, SEEDS);
    assert!(rms <= 2.0 * clean, "{rms:.2e} vs {clean:.2e}");
    // 200 ms late, the pairs are older than 250 ms: the identifier takes
    // no data and fixes nothing — the robot stays uncalibrated rather than
    // learning from stale headings.
    let (_, _, n) = errors("sonar_delay_ms = 200.0");
    assert_eq!(n, 0);
}

#[test]
fn a_stuck_sensor_is_detected_within_a_second_and_freezes_the_identifier() {
    let s = scenario(3, "sonar_stuck_after_s = 30.0");
    let out = run(&s).unwrap();
    let detected = out
        .trace
        .iter()
        .find(|r| r.faults & (1 << Fault::SonarSuspect.index()) != 0)
        .map(|r| r.t_s)
        .unwrap();
    assert!(
        (30.0..=31.0).contains(&detected),
        "detected at {detected} s"
    );
    // Frozen from then on: the estimate is the first 30 s's, still within
    // four fault-free spreads (half the data: √2 the noise, plus the
    // shorter averaging; measured 1.1e-3 RMS over 8 seeds).
    let clean = clean();
    let (rms, _, n) = errors("sonar_stuck_after_s = 30.0");
    assert_eq!(n as u64, SEEDS);
    assert!(rms <= 4.0 * clean, "{rms:.2e} vs {clean:.2e}");
    let suspect = &out.metrics.faults.detected["sonar_suspect"];
    assert!(suspect.active_s > 25.0, "{suspect:?}");
}
