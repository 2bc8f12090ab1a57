//! `crosstrack soak [SCENARIO.toml] --hours H --out DIR`: hours of robot
//! time under a random fault schedule; `DIR/soak.json` and a summary. A
//! broken invariant (a non-finite signal, a command over the limit, `C_R`
//! outside its bounds) fails the soak with exit status 1, after
//! `soak.json` is written.

use std::fs;
use std::path::Path;

use crosstrack_sim::budget::{Estimate, Limits};
use crosstrack_sim::scenario::Scenario;
use crosstrack_sim::soak::{SoakReport, soak};

use crate::exit::Error;
use crate::output::Staging;

/// How a soak is run.
pub(crate) struct Options<'a> {
    /// Robot time, h.
    pub(crate) hours: f64,
    /// Output directory.
    pub(crate) out: &'a Path,
    /// Replace a non-empty `out`.
    pub(crate) force: bool,
    /// The job's limits.
    pub(crate) limits: Limits,
    /// Show a progress bar.
    pub(crate) progress: bool,
}

/// The invariants a soak checks that `report` broke, as one sentence.
pub(crate) fn broken(report: &SoakReport) -> Option<String> {
    let counts = [
        (report.non_finite, "non-finite signals"),
        (report.over_limit, "commands over the limit"),
        (report.c_r_out_of_bounds, "periods with C_R out of bounds"),
    ];
    let broken: Vec<String> = counts
        .iter()
        .filter(|(n, _)| *n > 0)
        .map(|(n, what)| format!("{n} {what}"))
        .collect();
    (!broken.is_empty()).then(|| format!("soak invariants broken: {}", broken.join(", ")))
}

/// Runs the soak and writes `soak.json` into `out`, all or nothing.
///
/// # Errors
/// Status 2 for bad input (checked before the soak); status 1 for a
/// failed soak or write.
pub(crate) fn soak_to(scenario: &Scenario, options: &Options<'_>) -> Result<SoakReport, Error> {
    let hours = options.hours;
    if !(hours.is_finite() && hours > 0.0) {
        return Err(Error::input(format!(
            "--hours must be a positive number (got {hours})"
        )));
    }
    Estimate::of_soak(scenario, hours)
        .map_err(Error::input)?
        .check(&options.limits)
        .map_err(|e| Error::input(format!("--hours {hours}: {e}")))?;
    let staging = Staging::new(options.out, options.force)?;
    let bar = crate::progress::bar(options.progress, (hours * 3600.0) as u64, "robot s", "soak");
    let report = soak(scenario, hours, |s| bar.set_position(s as u64))?;
    bar.finish_and_clear();
    let path = staging.path().join("soak.json");
    let json = serde_json::to_string_pretty(&report).map_err(Error::failed)?;
    fs::write(&path, json + "\n").map_err(|e| Error::failed(format!("{}: {e}", path.display())))?;
    staging.commit()?;
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn clean() -> SoakReport {
        SoakReport {
            simulated_s: 3600.0,
            missions: 10,
            periods: 120_000,
            non_finite: 0,
            over_limit: 0,
            max_abs_command_mm_s: 120.0,
            c_r_out_of_bounds: 0,
            c_r_true: 1.003,
            c_r_identified: vec![1.003],
            c_r_not_stored: 0,
            c_r_mean: 1.003,
            c_r_std: 0.0,
            c_r_drift: 0.0,
            flash_writes: 1,
            max_page_erases: 1,
            faults: crosstrack_sim::metrics::FaultMetrics::default(),
        }
    }

    /// Each broken invariant alone makes the soak a failure (exit status 1)
    /// naming it with its count; a clean report passes.
    #[test]
    fn every_broken_invariant_fails_the_soak_with_its_count() {
        assert_eq!(broken(&clean()), None);
        let cases: [(fn(&mut SoakReport), &str); 3] = [
            (|r| r.non_finite = 2, "2 non-finite signals"),
            (|r| r.over_limit = 1, "1 commands over the limit"),
            (
                |r| r.c_r_out_of_bounds = 5,
                "5 periods with C_R out of bounds",
            ),
        ];
        for (set, says) in cases {
            let mut r = clean();
            set(&mut r);
            let message = broken(&r).expect("a broken invariant fails");
            assert!(message.contains(says), "{message}");
        }
        let mut all = clean();
        all.non_finite = 1;
        all.over_limit = 1;
        all.c_r_out_of_bounds = 1;
        let message = broken(&all).unwrap();
        assert_eq!(message.matches(", ").count(), 2, "{message}");
    }
}
