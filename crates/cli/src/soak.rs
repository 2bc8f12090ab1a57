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
