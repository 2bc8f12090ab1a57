//! `crosstrack`: the laptop side of crosstrack.
//!
//! * `crosstrack run SCENARIO.toml --out DIR` — one scenario: `metrics.json`,
//!   `trace.csv`, plots;
//! * `crosstrack run SCENARIO.toml --port DEVICE --out DIR` — the same, with
//!   the robot behind a serial bridge;
//! * `crosstrack emulate SCENARIO.toml --link PATH` — serves the emulated
//!   robot on a pseudo-terminal linked at PATH;
//! * `crosstrack soak --hours H` — hours of robot time under random faults;
//! * `crosstrack paper [--out DIR]` — the paper's experiments, figures and a
//!   report beside the paper's numbers;
//! * `crosstrack calibrate INPUT... --out DIR [--format optiodom|csv]
//!   [--robot ROBOT.toml]` — odometry calibration (`C_R`, effective gauge,
//!   diameters) from logs;
//! * `crosstrack scenario --defaults` — the complete default scenario, with
//!   units, ranges and meanings;
//! * `crosstrack export --ros FILE` — a calibration as ROS 2
//!   `diff_drive_controller` parameters.
//!
//! Exit status: 0 success, 1 a job that failed or whose checks failed,
//! 2 bad usage or bad input ([`exit`]; `docs/outputs.md`).

mod calibrate;
mod emulate;
mod exit;
mod export;
mod interrupt;
mod output;
mod paper;
mod plot;
mod progress;
mod run;
mod soak;

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};
use crosstrack_sim::budget::Limits;
use crosstrack_sim::scenario::Scenario;

use exit::Error;

#[derive(Parser)]
#[command(
    name = "crosstrack",
    version,
    about = "Hybrid cross-coupled / adaptive control of tracked robots: simulate, reproduce, emulate",
    after_help = "Exit status: 0 success; 1 the job failed or its checks failed (outputs are written); \
                  2 bad usage or bad input (nothing ran).\nLogging: -v, -vv, or RUST_LOG (e.g. RUST_LOG=debug)."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// No progress display, and only warnings and errors on standard error.
    #[arg(short, long, global = true)]
    quiet: bool,
    /// More log output on standard error: -v progress notes, -vv details
    /// (RUST_LOG, when set, takes precedence).
    #[arg(short, long, global = true, action = clap::ArgAction::Count)]
    verbose: u8,
    /// Print the result summary as one JSON object on standard output.
    #[arg(long, global = true)]
    json: bool,
}

/// The limits a job must stay within (`docs/outputs.md`).
#[derive(Args)]
struct LimitArgs {
    /// Largest job, hours of robot time (and physics steps: this many hours
    /// at the default 1 ms step).
    #[arg(long, value_name = "H", default_value_t = Limits::default().robot_hours)]
    max_robot_hours: f64,
    /// Largest trace.csv, MB.
    #[arg(long, value_name = "MB", default_value_t = Limits::default().trace_mb)]
    max_trace_mb: f64,
    /// Most memory a job may hold, MB.
    #[arg(long, value_name = "MB", default_value_t = Limits::default().memory_mb)]
    max_memory_mb: f64,
}

impl LimitArgs {
    fn limits(&self) -> Limits {
        Limits {
            robot_hours: self.max_robot_hours,
            trace_mb: self.max_trace_mb,
            memory_mb: self.max_memory_mb,
        }
    }
}

#[derive(Subcommand)]
enum Command {
    /// Run one scenario and write metrics.json, trace.csv and plots.
    Run {
        /// The scenario file (TOML; every key optional: `crosstrack scenario --defaults`).
        scenario: PathBuf,
        /// Output directory (default: `out/<scenario name>`); refused if it
        /// exists and is not empty, unless --force.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Replace a non-empty --out (its old contents are removed).
        #[arg(long)]
        force: bool,
        /// Override the scenario's seed.
        #[arg(long)]
        seed: Option<u64>,
        /// Override the number of straight runs.
        #[arg(long)]
        runs: Option<u32>,
        /// Write no trace.csv (Monte Carlo work).
        #[arg(long)]
        no_trace: bool,
        /// Draw no plots.
        #[arg(long)]
        no_plots: bool,
        #[command(flatten)]
        limits: LimitArgs,
        /// Run the controller here against the emulated robot behind the serial
        /// bridge on this device (`crosstrack emulate`'s link; the runs are
        /// scored against its truth, so a real robot is refused: see
        /// examples/bridge.rs for one).
        #[arg(long, value_name = "DEVICE")]
        port: Option<String>,
        /// Baud rate of --port.
        #[arg(long, default_value_t = 115_200, requires = "port",
              value_parser = clap::value_parser!(u32).range(50..=4_000_000))]
        baud: u32,
    },
    /// Serve the emulated robot (bridge, DG96, two HCTL-1100s, the plant and
    /// sonars of the scenario's `[plant]` and `[sonar]`) on a pseudo-terminal,
    /// until interrupted (Ctrl-C or SIGTERM remove the link).
    Emulate {
        /// The scenario file (its `[plant]` and `[sonar]` sections are used;
        /// `[faults]` must be empty: faults are injected on the controller's side).
        scenario: PathBuf,
        /// Where to put the symlink to the pseudo-terminal (refused if the
        /// path exists, unless it is a stale link of a killed emulator).
        #[arg(long, value_name = "PATH")]
        link: PathBuf,
        /// Override the scenario's seed (the world before the first Reset).
        #[arg(long)]
        seed: Option<u64>,
    },
    /// Hours of robot time under a random fault schedule: missions of
    /// identification and straight runs, every period checked (exit status 1
    /// if an invariant is broken).
    Soak {
        /// A scenario for the robot and the missions (default: the paper's
        /// robot, two straight runs per mission).
        scenario: Option<PathBuf>,
        /// Robot time to simulate, hours.
        #[arg(long, default_value_t = 24.0)]
        hours: f64,
        /// Output directory.
        #[arg(long, default_value = "out/soak")]
        out: PathBuf,
        /// Replace a non-empty --out.
        #[arg(long)]
        force: bool,
        /// Override the scenario's seed.
        #[arg(long)]
        seed: Option<u64>,
        #[command(flatten)]
        limits: LimitArgs,
    },
    /// Run all of the paper's experiments and write figures and a report.
    Paper {
        /// Output directory.
        #[arg(long, default_value = "out/paper")]
        out: PathBuf,
        /// Replace a non-empty --out.
        #[arg(long)]
        force: bool,
        /// Seeds of every study over seeds: identifier efficiency, bias,
        /// Table 1 with its floor, UMBmark (at least 2; the report uses 100).
        #[arg(long, default_value_t = 100)]
        seeds: u64,
    },
    /// Calibrate a robot's odometry from its logs (C_R, effective gauge,
    /// wheel diameters): calibration.json, report.md and plots.
    Calibrate {
        /// OptiOdom set folders (`--format optiodom`; several are pooled), or
        /// CSV run files (`--format csv`).
        #[arg(required = true)]
        inputs: Vec<PathBuf>,
        /// Output directory; refused if it exists and is not empty, unless
        /// --force.
        #[arg(long)]
        out: PathBuf,
        /// Replace a non-empty --out.
        #[arg(long)]
        force: bool,
        /// The log format.
        #[arg(long, value_enum, default_value = "optiodom")]
        format: calibrate::Format,
        /// The robot description (TOML) for `--format csv`.
        #[arg(long, value_name = "ROBOT.toml")]
        robot: Option<PathBuf>,
    },
    /// Scenario files: print the complete default scenario.
    Scenario {
        /// Print the default scenario, every key with its unit, allowed range
        /// and meaning (redirect it to a file to start a scenario).
        #[arg(long, required = true)]
        defaults: bool,
    },
    /// Convert an identified calibration for another tool.
    Export {
        /// Write ROS 2 `diff_drive_controller` parameters (YAML, SI units)
        /// from a calibration.json (`crosstrack calibrate`) or a metrics.json
        /// (`crosstrack run`).
        #[arg(long, value_name = "FILE", required = true)]
        ros: PathBuf,
        /// The scenario of the robot (its nominal radius and gauge; default:
        /// the paper's robot).
        #[arg(long)]
        scenario: Option<PathBuf>,
        /// The controller's name in the parameter file.
        #[arg(long, default_value = "diff_drive_controller")]
        controller: String,
        /// Write here instead of standard output.
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

/// The log level from -q/-v, unless RUST_LOG says otherwise.
fn init_logging(quiet: bool, verbose: u8) {
    let level = match (quiet, verbose) {
        (true, _) => log::LevelFilter::Warn,
        (false, 0) => log::LevelFilter::Warn,
        (false, 1) => log::LevelFilter::Info,
        (false, _) => log::LevelFilter::Debug,
    };
    let mut b = env_logger::Builder::new();
    b.filter_level(level)
        .format_timestamp(None)
        .format_target(false);
    if let Ok(spec) = std::env::var("RUST_LOG") {
        b.parse_filters(&spec);
    }
    let _ = b.try_init();
}

/// Prints a summary: one line of text, or one JSON object with `--json`.
fn summary(json: bool, value: &serde_json::Value, text: &str) {
    if json {
        println!("{value}");
    } else {
        println!("{text}");
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    init_logging(cli.quiet, cli.verbose);
    if let Err(e) = interrupt::install() {
        log::warn!("{e}");
    }
    let progress = !cli.quiet && std::io::stderr().is_terminal();
    match command(cli.command, progress, cli.quiet, cli.json) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            e.code()
        }
    }
}

fn command(command: Command, progress: bool, quiet: bool, json: bool) -> Result<(), Error> {
    match command {
        Command::Run {
            scenario,
            out,
            force,
            seed,
            runs,
            no_trace,
            no_plots,
            limits,
            port,
            baud,
        } => {
            let s = run::load(&scenario, seed, runs)?;
            let out = out.unwrap_or_else(|| run::default_out(&scenario));
            let options = run::Options {
                robot: port
                    .as_deref()
                    .map_or(run::Robot::InProcess, |p| run::Robot::Port(p, baud)),
                out: out.clone(),
                force,
                trace: !no_trace,
                plots: !no_plots,
                limits: limits.limits(),
                progress,
            };
            let m = run::run_to(&s, &options)?;
            let unusable = m.identification.as_ref().is_some_and(|i| !i.usable);
            summary(
                json,
                &serde_json::json!({
                    "out": out, "c_r_true": m.c_r_true, "c_r_identified": m.c_r_identified,
                    "c_r_used": m.c_r_used, "runs": m.runs.len(),
                    "max_final_position_error_mm": m.summary.max_final_position_error_mm,
                    "max_abs_orientation_error_deg": m.summary.max_abs_orientation_error_deg,
                    "identification_usable": m.identification.as_ref().map(|i| i.usable),
                }),
                &format!(
                    "wrote {}\nc_r_true {:.5}  c_r_identified {}  c_r_used {:.5}  runs {}  max final position error {:.1} mm  max |orientation| {:.2} deg",
                    out.display(),
                    m.c_r_true,
                    m.c_r_identified
                        .map_or("null".to_string(), |c| format!("{c:.5}")),
                    m.c_r_used,
                    m.runs.len(),
                    m.summary.max_final_position_error_mm,
                    m.summary.max_abs_orientation_error_deg,
                ),
            );
            if unusable && s.identify.required {
                return Err(Error::failed(format!(
                    "identification produced no usable C_R (identified {}, not certain enough to store), \
                     so the runs used C_R = 1; set [identify] required = false to accept that",
                    m.c_r_identified
                        .map_or("nothing".to_string(), |c| format!("{c:.5}"))
                )));
            }
            Ok(())
        }
        Command::Emulate {
            scenario,
            link,
            seed,
        } => {
            let s = run::load(&scenario, seed, None)?;
            emulate::serve(&s, &link, !quiet)
        }
        Command::Soak {
            scenario,
            hours,
            out,
            force,
            seed,
            limits,
        } => {
            let s = match &scenario {
                Some(path) => run::load(path, seed, None)?,
                None => {
                    let mut s = Scenario::default();
                    s.drive.runs = 2;
                    if let Some(seed) = seed {
                        s.seed = seed;
                    }
                    s
                }
            };
            let r = soak::soak_to(
                &s,
                &soak::Options {
                    hours,
                    out: &out,
                    force,
                    limits: limits.limits(),
                    progress,
                },
            )?;
            summary(
                json,
                &serde_json::json!({
                    "out": out, "simulated_s": r.simulated_s, "missions": r.missions, "periods": r.periods,
                    "non_finite": r.non_finite, "over_limit": r.over_limit, "c_r_out_of_bounds": r.c_r_out_of_bounds,
                    "c_r_mean": r.c_r_mean, "c_r_std": r.c_r_std, "c_r_true": r.c_r_true, "c_r_drift": r.c_r_drift,
                    "flash_writes": r.flash_writes,
                }),
                &format!(
                    "wrote {}/soak.json\n{:.1} h, {} missions, {} periods: non-finite {}, over the limit {}, C_R out of bounds {}; \
                     C_R {:.5} ± {:.5} (truth {:.5}, drift {:+.5}); flash writes {}",
                    out.display(),
                    r.simulated_s / 3600.0,
                    r.missions,
                    r.periods,
                    r.non_finite,
                    r.over_limit,
                    r.c_r_out_of_bounds,
                    r.c_r_mean,
                    r.c_r_std,
                    r.c_r_true,
                    r.c_r_drift,
                    r.flash_writes,
                ),
            );
            soak::broken(&r).map_or(Ok(()), |e| Err(Error::failed(e)))
        }
        Command::Paper { out, force, seeds } => {
            paper::paper(
                &out,
                &paper::Options {
                    seeds,
                    force,
                    progress,
                },
            )?;
            let report = out.join("report.md");
            summary(
                json,
                &serde_json::json!({ "out": out, "report": report }),
                &format!("wrote {}", report.display()),
            );
            Ok(())
        }
        Command::Calibrate {
            inputs,
            out,
            force,
            format,
            robot,
        } => {
            let c =
                calibrate::calibrate_to(&inputs, format, robot.as_deref(), &out, force, progress)?;
            let eval = c.evaluation.as_ref();
            summary(
                json,
                &serde_json::json!({
                    "out": out, "c_r": c.c_r, "c_r_std": c.c_r_std, "gauge_mm": c.gauge_mm,
                    "gauge_std_mm": c.gauge_std_mm, "d_r_mm": c.d_r_mm, "d_l_mm": c.d_l_mm,
                    "max_final_position_error_mm": eval.map(|e| e.max_final_position_error_mm),
                    "max_final_heading_error_deg": eval.map(|e| e.max_final_heading_error_deg),
                }),
                &format!(
                    "wrote {}\nc_r {:.6} ± {:.6}  gauge {:.3} ± {:.3} mm  d_r {:.4} mm  d_l {:.4} mm{}",
                    out.display(),
                    c.c_r,
                    c.c_r_std,
                    c.gauge_mm,
                    c.gauge_std_mm,
                    c.d_r_mm,
                    c.d_l_mm,
                    eval.map_or(String::new(), |e| format!(
                        "\nmax final position error {:.2} mm (uncalibrated {:.2})  max final heading error {:.3} deg (uncalibrated {:.3})",
                        e.max_final_position_error_mm,
                        e.uncalibrated.max_final_position_error_mm,
                        e.max_final_heading_error_deg,
                        e.uncalibrated.max_final_heading_error_deg
                    ))
                ),
            );
            Ok(())
        }
        Command::Scenario { defaults: _ } => {
            print!("{}", crosstrack_sim::scenario::keys::defaults_toml());
            Ok(())
        }
        Command::Export {
            ros,
            scenario,
            controller,
            out,
        } => {
            let s = match &scenario {
                Some(path) => run::load(path, None, None)?,
                None => Scenario::default(),
            };
            export::ros(&ros, &s, &controller, out.as_deref())
        }
    }
}
