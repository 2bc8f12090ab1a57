//! What a job will cost before it runs: robot time, control periods,
//! physics steps, the trace's size on disk and the memory held — and the
//! documented limits a job must stay within unless the user raises them.
//!
//! The estimate is the nominal job: the identification phase's
//! `identify.duration_s`, and per straight run the cruise
//! `drive.distance_mm / drive.speed_mm_s` plus the ramps
//! (`speed / accel`) and the stop. Faults, slip and a robot that never
//! arrives make runs longer (the runner gives each run at most twice its
//! nominal time plus 10 s).

use std::fmt;
use std::string::String;

use crate::metrics::TraceRow;
use crate::scenario::{DriveMode, Scenario, ScenarioError};

/// Bytes of one `trace.csv` line, as measured on the default scenario
/// (3 775 232 bytes for 14 544 rows: 260 B; rounded up).
pub const CSV_BYTES_PER_ROW: u64 = 270;

/// Plot summaries keep one value per run and distance bin of each of the
/// three drive plots; this many bins (see the CLI's summary plots).
pub const PLOT_BINS: u64 = 200;

/// The cost of a job.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// Simulated robot time, s.
    pub robot_s: f64,
    /// Of which the identification phase, s.
    pub identify_s: f64,
    /// Nominal time of one straight run, s.
    pub run_s: f64,
    /// Straight runs.
    pub runs: u32,
    /// Control periods (trace rows).
    pub periods: f64,
    /// Physics steps.
    pub physics_steps: f64,
    /// `trace.csv` on disk, bytes.
    pub trace_bytes: f64,
    /// Memory the runner and the plots hold at most, bytes.
    pub memory_bytes: f64,
}

/// The limits a job must stay within: documented in `docs/outputs.md`,
/// raised with the CLI's `--max-robot-hours`, `--max-trace-mb` and
/// `--max-memory-mb`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Robot time, hours (and physics steps: this many hours at the
    /// default 1 ms step).
    pub robot_hours: f64,
    /// `trace.csv`, MB (10⁶ bytes).
    pub trace_mb: f64,
    /// Memory held, MB.
    pub memory_mb: f64,
}

impl Default for Limits {
    /// 1 000 h of robot time (about 40 min on two cores), a 2 000 MB trace,
    /// 2 000 MB of memory.
    fn default() -> Self {
        Self {
            robot_hours: 1000.0,
            trace_mb: 2000.0,
            memory_mb: 2000.0,
        }
    }
}

/// What goes over a limit: the numbers and what to change.
#[derive(Debug, Clone, PartialEq)]
pub struct OverLimit(pub String);

impl fmt::Display for OverLimit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for OverLimit {}

/// `x` is at most `limit` (NaN never is).
fn within(x: f64, limit: f64) -> bool {
    x <= limit
}

fn hours(s: f64) -> String {
    if s < 3600.0 {
        format!("{s:.0} s")
    } else {
        format!("{:.1} h", s / 3600.0)
    }
}

fn mb(bytes: f64) -> String {
    format!("{:.0} MB", bytes / 1e6)
}

impl Estimate {
    /// The cost of running `scenario` with `crosstrack run`; `trace`: the
    /// trace is written (not `--no-trace`); `plots`: the plots are drawn.
    ///
    /// # Errors
    /// [`ScenarioError`] for an invalid scenario.
    pub fn of_run(scenario: &Scenario, trace: bool, plots: bool) -> Result<Self, ScenarioError> {
        scenario.validate()?;
        let period_s = f64::from(scenario.supervisor_config()?.control_period.as_secs_f32());
        let step_s = f64::from(scenario.plant_config()?.physics_step.as_secs_f32());
        let d = &scenario.drive;
        let identifies = scenario.drive_mode()? == DriveMode::Hybrid && d.c_r.is_none();
        let identify_s = if identifies {
            f64::from(scenario.identify.duration_s)
        } else {
            0.0
        };
        let v = f64::from(d.speed_mm_s);
        let run_s = f64::from(d.distance_mm) / v + v / f64::from(d.accel_mm_s2) + 1.0;
        let robot_s = identify_s + f64::from(d.runs) * run_s;
        let periods = robot_s / period_s;
        let row = std::mem::size_of::<TraceRow>() as f64;
        // The runner holds a batch of runs' rows at a time.
        let batch = rayon::current_num_threads().saturating_mul(crate::runner::RUN_BATCH) as f64;
        let held_runs = batch.min(f64::from(d.runs));
        let mut memory = held_runs * (run_s / period_s) * row;
        if plots {
            // Identification series (decimated to at most 4 000 points of
            // 8 signals) and the drive summaries.
            memory += 4000.0 * 8.0 * 16.0 + f64::from(d.runs) * PLOT_BINS as f64 * 3.0 * 4.0;
        }
        Ok(Self {
            robot_s,
            identify_s,
            run_s,
            runs: d.runs,
            periods,
            physics_steps: robot_s / step_s,
            trace_bytes: if trace {
                periods * CSV_BYTES_PER_ROW as f64
            } else {
                0.0
            },
            memory_bytes: memory,
        })
    }

    /// The cost of a soak of `hours` of robot time on `scenario`'s robot
    /// (no trace is kept).
    ///
    /// # Errors
    /// [`ScenarioError`] for an invalid scenario.
    pub fn of_soak(scenario: &Scenario, hours: f64) -> Result<Self, ScenarioError> {
        let mut e = Self::of_run(scenario, false, false)?;
        let robot_s = hours * 3600.0;
        let period_s = f64::from(scenario.supervisor_config()?.control_period.as_secs_f32());
        let step_s = f64::from(scenario.plant_config()?.physics_step.as_secs_f32());
        e.robot_s = robot_s;
        e.periods = robot_s / period_s;
        e.physics_steps = robot_s / step_s;
        Ok(e)
    }

    /// Refuses a job over `limits`, with the numbers, the scenario keys
    /// that make it big and the flag that raises the limit.
    ///
    /// # Errors
    /// [`OverLimit`].
    pub fn check(&self, limits: &Limits) -> Result<(), OverLimit> {
        let robot_limit_s = limits.robot_hours * 3600.0;
        let breakdown = format!(
            "identify.duration_s {} + drive.runs {} × {:.1} s per run (drive.distance_mm / drive.speed_mm_s and the ramps)",
            hours(self.identify_s),
            self.runs,
            self.run_s
        );
        if !within(self.robot_s, robot_limit_s) {
            return Err(OverLimit(format!(
                "the job is {} of robot time ({breakdown}), over the limit of {}: \
                 lower those keys, or raise the limit with --max-robot-hours",
                hours(self.robot_s),
                hours(robot_limit_s)
            )));
        }
        let step_limit = robot_limit_s * 1000.0;
        if !within(self.physics_steps, step_limit) {
            return Err(OverLimit(format!(
                "the job is {:.2e} physics steps ({} of robot time at plant.physics_step_ms), over the limit of \
                 {step_limit:.2e} ({} at the default 1 ms step): raise plant.physics_step_ms, shorten the job, \
                 or raise the limit with --max-robot-hours",
                self.physics_steps,
                hours(self.robot_s),
                hours(robot_limit_s)
            )));
        }
        if !within(self.trace_bytes, limits.trace_mb * 1e6) {
            return Err(OverLimit(format!(
                "trace.csv would be about {} ({:.2e} control periods of controller.period_ms over {}), over the \
                 limit of {}: pass --no-trace, shorten the job, or raise the limit with --max-trace-mb",
                mb(self.trace_bytes),
                self.periods,
                hours(self.robot_s),
                mb(limits.trace_mb * 1e6)
            )));
        }
        if !within(self.memory_bytes, limits.memory_mb * 1e6) {
            return Err(OverLimit(format!(
                "the job would hold about {} of memory (the trace of each run in flight: drive.distance_mm / \
                 drive.speed_mm_s over controller.period_ms), over the limit of {}: shorten the runs, pass \
                 --no-plots for many runs, or raise the limit with --max-memory-mb",
                mb(self.memory_bytes),
                mb(limits.memory_mb * 1e6)
            )));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_job_is_its_phases_and_fits() {
        let s = Scenario::default();
        let e = Estimate::of_run(&s, true, true).unwrap();
        // 60 s along the wall, then 10 runs of 40 s cruise + 0.5 s of ramps + 1 s.
        assert!((e.robot_s - (60.0 + 10.0 * 41.5)).abs() < 1e-9, "{e:?}");
        assert!((e.periods / (e.robot_s / 0.03) - 1.0).abs() < 1e-6);
        assert!((e.physics_steps / (e.robot_s / 0.001) - 1.0).abs() < 1e-6);
        assert!((e.trace_bytes - e.periods * 270.0).abs() < 1e-3);
        e.check(&Limits::default()).unwrap();
        // Without a trace nothing is written.
        assert!(Estimate::of_run(&s, false, true).unwrap().trace_bytes.abs() < f64::MIN_POSITIVE);
    }

    #[test]
    fn a_job_over_a_limit_is_refused_naming_what_to_change() {
        let mut s = Scenario::default();
        s.drive.runs = 1_000_000;
        let e = Estimate::of_run(&s, true, true).unwrap();
        let msg = e.check(&Limits::default()).unwrap_err().to_string();
        assert!(
            msg.contains("drive.runs 1000000") && msg.contains("--max-robot-hours"),
            "{msg}"
        );
        let raised = Limits {
            robot_hours: 1e6,
            ..Limits::default()
        };
        let msg = e.check(&raised).unwrap_err().to_string();
        assert!(
            msg.contains("trace.csv") && msg.contains("--no-trace"),
            "{msg}"
        );
        let no_trace = Estimate::of_run(&s, false, false).unwrap();
        no_trace.check(&raised).unwrap();

        let mut fine = Scenario::default();
        fine.plant.physics_step_ms = 0.001;
        fine.drive.runs = 20;
        let msg = Estimate::of_run(&fine, false, false)
            .unwrap()
            .check(&Limits {
                robot_hours: 1.0,
                ..Limits::default()
            })
            .unwrap_err()
            .to_string();
        assert!(msg.contains("plant.physics_step_ms"), "{msg}");
    }
}
