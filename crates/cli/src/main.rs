//! `crosstrack`: the laptop side of crosstrack.
//!
//! * `crosstrack run SCENARIO.toml --out DIR` — one scenario: `metrics.json`,
//!   `trace.csv`, plots;
//! * `crosstrack run SCENARIO.toml --port DEVICE --out DIR` — the same, with
//!   the robot behind a serial bridge;
//! * `crosstrack emulate SCENARIO.toml --link PATH` — serves the emulated
//!   robot on a pseudo-terminal linked at PATH;
//! * `crosstrack paper [--out DIR]` — the paper's experiments, figures and a
//!   report beside the paper's numbers;
//! * `crosstrack calibrate INPUT... --out DIR [--format optiodom|csv]
//!   [--robot ROBOT.toml]` — odometry calibration (`C_R`, effective gauge,
//!   diameters) from logs.

mod calibrate;
mod emulate;
mod output;
mod paper;
mod plot;
mod run;
mod soak;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "crosstrack",
    version,
    about = "Hybrid cross-coupled / adaptive control of tracked robots: simulate, reproduce, emulate"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run one scenario and write metrics.json, trace.csv and plots.
    Run {
        /// The scenario file (TOML; every key optional).
        scenario: PathBuf,
        /// Output directory (default: `out/<scenario name>`).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Override the scenario's seed.
        #[arg(long)]
        seed: Option<u64>,
        /// Override the number of straight runs.
        #[arg(long)]
        runs: Option<u32>,
        /// Run the controller here against the emulated robot behind the serial
        /// bridge on this device (`crosstrack emulate`'s link; the runs are
        /// scored against its truth, so a real robot is refused: see
        /// examples/bridge.rs for one).
        #[arg(long, value_name = "DEVICE")]
        port: Option<String>,
        /// Baud rate of --port.
        #[arg(long, default_value_t = 115_200, requires = "port")]
        baud: u32,
        /// No progress display.
        #[arg(long)]
        quiet: bool,
    },
    /// Serve the emulated robot (bridge, DG96, two HCTL-1100s, the plant and
    /// sonars of the scenario's `[plant]` and `[sonar]`) on a pseudo-terminal,
    /// until interrupted.
    Emulate {
        /// The scenario file (its `[plant]` and `[sonar]` sections are used).
        scenario: PathBuf,
        /// Where to put the symlink to the pseudo-terminal.
        #[arg(long, value_name = "PATH")]
        link: PathBuf,
        /// Override the scenario's seed (the world before the first Reset).
        #[arg(long)]
        seed: Option<u64>,
        /// No status display.
        #[arg(long)]
        quiet: bool,
    },
    /// Hours of robot time under a random fault schedule: missions of
    /// identification and straight runs, every period checked.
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
        /// Override the scenario's seed.
        #[arg(long)]
        seed: Option<u64>,
        /// No progress display.
        #[arg(long)]
        quiet: bool,
    },
    /// Calibrate a robot's odometry from its logs (C_R, effective gauge,
    /// wheel diameters): calibration.json, report.md and plots.
    Calibrate {
        /// OptiOdom set folders (`--format optiodom`; several are pooled), or
        /// CSV run files (`--format csv`).
        #[arg(required = true)]
        inputs: Vec<PathBuf>,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
        /// The log format.
        #[arg(long, value_enum, default_value = "optiodom")]
        format: calibrate::Format,
        /// The robot description (TOML) for `--format csv`.
        #[arg(long, value_name = "ROBOT.toml")]
        robot: Option<PathBuf>,
        /// No progress display.
        #[arg(long)]
        quiet: bool,
    },
    /// Run all of the paper's experiments and write figures and a report.
    Paper {
        /// Output directory.
        #[arg(long, default_value = "out/paper")]
        out: PathBuf,
        /// Seeds of the identifier-efficiency study.
        #[arg(long, default_value_t = 100)]
        seeds: u64,
        /// No progress display.
        #[arg(long)]
        quiet: bool,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run {
            scenario,
            out,
            seed,
            runs,
            port,
            baud,
            quiet,
        } => run::load(&scenario, seed, runs).and_then(|s| {
            let out = out.unwrap_or_else(|| run::default_out(&scenario));
            let robot = port
                .as_deref()
                .map_or(run::Robot::InProcess, |p| run::Robot::Port(p, baud));
            let outcome = run::run_to(&s, &robot, &out, !quiet)?;
            let m = &outcome.metrics;
            println!("wrote {}", out.display());
            println!(
                "c_r_true {:.5}  c_r_identified {}  runs {}  max final position error {:.1} mm  max |orientation| {:.2} deg",
                m.c_r_true,
                m.c_r_identified.map_or("null".to_string(), |c| format!("{c:.5}")),
                m.runs.len(),
                m.summary.max_final_position_error_mm,
                m.summary.max_abs_orientation_error_deg,
            );
            Ok(())
        }),
        Command::Emulate {
            scenario,
            link,
            seed,
            quiet,
        } => run::load(&scenario, seed, None).and_then(|s| emulate::serve(&s, &link, !quiet)),
        Command::Soak {
            scenario,
            hours,
            out,
            seed,
            quiet,
        } => {
            let loaded = match &scenario {
                Some(path) => run::load(path, seed, None),
                None => {
                    let mut s = crosstrack_sim::scenario::Scenario::default();
                    s.drive.runs = 2;
                    if let Some(seed) = seed {
                        s.seed = seed;
                    }
                    Ok(s)
                }
            };
            loaded.and_then(|s| soak::soak_to(&s, hours, &out, !quiet)).map(|r| {
                println!("wrote {}/soak.json", out.display());
                println!(
                    "{:.1} h, {} missions, {} periods: non-finite {}, over the limit {}, C_R out of bounds {}; \
                     C_R {:.5} ± {:.5} (truth {:.5}, drift {:+.5}); flash writes {}",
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
                );
            })
        }
        Command::Calibrate {
            inputs,
            out,
            format,
            robot,
            quiet,
        } => calibrate::calibrate_to(&inputs, format, robot.as_deref(), &out, !quiet).map(|c| {
            println!("wrote {}", out.display());
            let eval = c.evaluation.as_ref().map_or(String::new(), |e| {
                format!(
                    "  max final position error {:.2} mm (uncalibrated {:.2})  max final heading error {:.3} deg (uncalibrated {:.3})",
                    e.max_final_position_error_mm,
                    e.uncalibrated.max_final_position_error_mm,
                    e.max_final_heading_error_deg,
                    e.uncalibrated.max_final_heading_error_deg
                )
            });
            println!(
                "c_r {:.6} ± {:.6}  gauge {:.3} ± {:.3} mm  d_r {:.4} mm  d_l {:.4} mm{eval}",
                c.c_r, c.c_r_std, c.gauge_mm, c.gauge_std_mm, c.d_r_mm, c.d_l_mm
            );
        }),
        Command::Paper { out, seeds, quiet } => paper::paper(
            &out,
            &paper::Options {
                seeds,
                progress: !quiet,
            },
        )
        .map(|()| println!("wrote {}/report.md", out.display())),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::from(2)
        }
    }
}
