//! The soak: hours of robot time under a random fault schedule
//! (`crosstrack soak --hours 24`).
//!
//! One plant runs for the whole soak (its time and noise streams never
//! restart) and one flash keeps the calibration. The robot does missions
//! back to back; each mission is a boot from flash, an identification
//! along the wall (stored once, rate-limited by the store), and straight
//! runs, under faults drawn afresh for the mission from the soak's seed:
//! sonar spikes, dropouts and stuck sensors, encoder glitches, drive-call
//! errors, deadline jitter and missed ticks, brown-outs.
//!
//! Every control period of every mission is checked: every signal finite,
//! every command within the limit, the odometry and the identifier's state
//! finite, `C_R` within its projection bounds. At the end the identified
//! `C_R`s are compared with the truth: no drift beyond their spread.

use std::vec::Vec;

use crosstrack_core::rand::Rng;
use serde::Serialize;

use crate::memory::Memory;
use crate::metrics::{FaultMetrics, TraceRow};
use crate::runner::{Functional, RunError, Stack as _, drive_phase, identification_phase};
use crate::scenario::{FaultsSection, Scenario};

/// What a soak measured.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SoakReport {
    /// Simulated robot time, s.
    pub simulated_s: f64,
    /// Missions flown.
    pub missions: u32,
    /// Control periods checked.
    pub periods: u64,
    /// Signals that were not finite (must be 0).
    pub non_finite: u64,
    /// Commands beyond the limit (must be 0).
    pub over_limit: u64,
    /// Largest |command| seen, mm/s.
    pub max_abs_command_mm_s: f64,
    /// `C_R` in force outside its projection bounds (must be 0).
    pub c_r_out_of_bounds: u64,
    /// The compensation gain the plant calls for.
    pub c_r_true: f64,
    /// The identified `C_R` of every mission whose calibration was good
    /// enough to store (a spread estimate within
    /// `crosstrack_executive::calibration::STORE_MAX_C_R_STD`).
    pub c_r_identified: Vec<f64>,
    /// Missions that fixed a calibration too uncertain to store.
    pub c_r_not_stored: u32,
    /// Mean and standard deviation of `c_r_identified`.
    pub c_r_mean: f64,
    /// Standard deviation of the identified `C_R`s (their spread).
    pub c_r_std: f64,
    /// Difference of the mean `C_R` of the second half of the missions and
    /// of the first half (drift).
    pub c_r_drift: f64,
    /// Flash writes of the calibration (rate-limited).
    pub flash_writes: u32,
    /// Largest erase count of a flash page.
    pub max_page_erases: u32,
    /// Everything injected and detected, all missions.
    pub faults: FaultMetrics,
}

/// A random fault schedule for one mission.
fn mission_faults(rng: &mut Rng, identify_s: f32, run_s: f32) -> FaultsSection {
    let pick = |rng: &mut Rng, p: f32, hi: f32| {
        if rng.chance(p) {
            rng.uniform_in(0.0, hi)
        } else {
            0.0
        }
    };
    FaultsSection {
        sonar_dropout: pick(rng, 0.5, 0.2),
        sonar_spike_rate: pick(rng, 0.5, 0.1),
        sonar_stuck_after_s: rng.chance(0.1).then(|| rng.uniform_in(0.0, identify_s)),
        sonar_crosstalk_rate: pick(rng, 0.2, 0.05),
        encoder_glitch_rate: pick(rng, 0.05, 1e-3),
        deadline_jitter: pick(rng, 0.5, 0.3),
        missed_tick_rate: pick(rng, 0.3, 0.02),
        power_cut_at_s: rng.chance(0.1).then(|| rng.uniform_in(0.0, run_s)),
        ..FaultsSection::default()
    }
}

/// Checks one mission's trace rows into `report`.
fn check(rows: &[TraceRow], limit_mm_s: f32, c_r_bounds: (f32, f32), report: &mut SoakReport) {
    for r in rows {
        report.periods = report.periods.saturating_add(1);
        let signals = [
            r.ref_l_mm_s,
            r.ref_r_mm_s,
            r.cmd_l_mm_s,
            r.cmd_r_mm_s,
            r.meas_l_mm_s,
            r.meas_r_mm_s,
            r.x_mm,
            r.y_mm,
            r.heading_deg,
            r.odo_x_mm,
            r.odo_y_mm,
            r.odo_heading_deg,
        ];
        let bad = signals.iter().filter(|v| !v.is_finite()).count();
        report.non_finite = report.non_finite.saturating_add(bad as u64);
        for c in [r.cmd_l_mm_s, r.cmd_r_mm_s] {
            let c = f64::from(c.abs());
            report.max_abs_command_mm_s = report.max_abs_command_mm_s.max(c);
            if c > f64::from(limit_mm_s) * 1.000_01 {
                report.over_limit = report.over_limit.saturating_add(1);
            }
        }
        // The coupling terms are finite whenever the cross-coupled loop ran.
        if r.mode >= 0 {
            let terms = [r.epsilon_mm_s, r.p_mm_s, r.i_mm_s];
            let bad = terms.iter().filter(|v| !v.is_finite()).count();
            report.non_finite = report.non_finite.saturating_add(bad as u64);
            if !(r.c_r_in_force >= c_r_bounds.0 && r.c_r_in_force <= c_r_bounds.1) {
                report.c_r_out_of_bounds = report.c_r_out_of_bounds.saturating_add(1);
            }
        }
    }
}

/// Runs missions of `base` (its `[faults]` ignored: each mission draws its
/// own) for `hours` of robot time, calling `progress` with the simulated
/// seconds done after each mission.
///
/// # Errors
/// [`RunError`] for an invalid scenario or a failed simulation.
pub fn soak(
    base: &Scenario,
    hours: f64,
    mut progress: impl FnMut(f64),
) -> Result<SoakReport, RunError> {
    base.validate()?;
    // The robot's drive loops are fitted once, before its first mission.
    let know = crate::runner::knowledge(base)?;
    let stack = Functional::new(base.plant_config()?, base.seed)?;
    let mut memory = Memory::new();
    let mut rng = Rng::substream(base.seed, 0x534F_414B);
    let limit = base.controller.command_limit_mm_s;
    let range = base.supervisor_config()?.c_r_range;
    let run_s = base.drive.distance_mm / base.drive.speed_mm_s;
    let mut report = SoakReport {
        simulated_s: 0.0,
        missions: 0,
        periods: 0,
        non_finite: 0,
        over_limit: 0,
        max_abs_command_mm_s: 0.0,
        c_r_out_of_bounds: 0,
        c_r_true: f64::from(base.plant_config()?.c_r_true()),
        c_r_identified: Vec::new(),
        c_r_not_stored: 0,
        c_r_mean: 0.0,
        c_r_std: 0.0,
        c_r_drift: 0.0,
        flash_writes: 0,
        max_page_erases: 0,
        faults: FaultMetrics::default(),
    };
    let mut rows = Vec::new();
    let end_s = hours * 3600.0;
    let mut mission = 0_u32;
    while report.simulated_s < end_s {
        let mut s = base.clone();
        s.seed = base
            .seed
            .wrapping_add(u64::from(mission).wrapping_mul(0x9E37_79B9));
        s.faults = mission_faults(&mut rng, base.identify.duration_s, run_s);
        s.validate()?;
        stack.place_at_origin()?;
        let erases_before = memory.flash().max_erase_count();
        let ((_, calibration), faults) =
            identification_phase(&s, &know, &stack, &mut rows, &mut memory)?;
        if memory.flash().max_erase_count() > erases_before {
            report.flash_writes = report.flash_writes.saturating_add(1);
        }
        match calibration {
            Some(c)
                if crosstrack_executive::calibration::worth_storing(
                    &c,
                    crosstrack_executive::calibration::STORE_MAX_C_R_STD,
                ) =>
            {
                report.c_r_identified.push(f64::from(c.c_r()));
            }
            Some(_) => report.c_r_not_stored = report.c_r_not_stored.saturating_add(1),
            None => {}
        }
        report.faults.add(&faults);
        check(&rows, limit, (range.min, range.max), &mut report);
        rows.clear();
        for run in 0..s.drive.runs {
            stack.place_at_origin()?;
            let (_, faults) = drive_phase(&s, &know, &stack, run, &memory, &mut rows)?;
            report.faults.add(&faults);
            check(&rows, limit, (range.min, range.max), &mut report);
            rows.clear();
        }
        mission = mission.saturating_add(1);
        report.missions = mission;
        // µs to s in f64: exact enough for days.
        #[allow(clippy::cast_precision_loss)]
        let now_s = stack.truth()?.at.as_micros() as f64 * 1e-6;
        report.simulated_s = now_s;
        progress(report.simulated_s);
    }
    let c = &report.c_r_identified;
    #[allow(clippy::cast_precision_loss)]
    let n = c.len().max(1) as f64;
    report.c_r_mean = c.iter().sum::<f64>() / n;
    report.c_r_std = (c.iter().map(|x| (x - report.c_r_mean).powi(2)).sum::<f64>() / n).sqrt();
    let (first, second) = c.split_at(c.len().div_euclid(2));
    if !first.is_empty() {
        #[allow(clippy::cast_precision_loss)]
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        report.c_r_drift = mean(second) - mean(first);
    }
    report.max_page_erases = memory.flash().max_erase_count();
    Ok(report)
}
