//! `crosstrack calibrate`: odometry calibration from logs
//! (`crosstrack-calibrate`), written as `calibration.json`, `report.md` and
//! plots.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crosstrack_calibrate::calibration::prepare_log;
use crosstrack_calibrate::clean::{PreparedRun, wrap_pi};
use crosstrack_calibrate::evaluation::Odometry;
use crosstrack_calibrate::{Calibration, Config, Log, calibrate, csv_log, optiodom};

use crate::exit::Error;
use crate::output::Staging;
use crate::plot::{Chart, Series};

/// The log formats `--format` names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum Format {
    /// OptiOdom dataset folders (metadata + run files), as published.
    Optiodom,
    /// The generic CSV log (one file per run) with a `--robot` TOML.
    Csv,
}

/// Reads the inputs: several OptiOdom folders are pooled into one log with
/// the first one's nominal robot (the ticks do not depend on it).
fn read(inputs: &[PathBuf], format: Format, robot: Option<&Path>) -> Result<Log, Error> {
    match format {
        Format::Optiodom => {
            let mut logs = inputs
                .iter()
                .map(|p| optiodom::read(p).map_err(Error::input));
            let mut log = logs.next().ok_or_else(|| Error::input("no input"))??;
            for other in logs {
                log.runs.extend(other?.runs);
            }
            if inputs.len() > 1 {
                log.source = inputs
                    .iter()
                    .map(|p| p.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", ");
            }
            Ok(log)
        }
        Format::Csv => {
            let robot =
                robot.ok_or_else(|| Error::input("--format csv needs --robot ROBOT.toml"))?;
            let files: Vec<&Path> = inputs.iter().map(PathBuf::as_path).collect();
            csv_log::read(&files, robot).map_err(Error::input)
        }
    }
}

/// Runs the calibration and writes everything into `out`.
///
/// # Errors
/// Bad input (status 2) for an unreadable input, a non-empty `--out`
/// without `force`, or data that cannot be calibrated (the reason named);
/// a failed job (status 1) when the outputs cannot be written.
pub(crate) fn calibrate_to(
    inputs: &[PathBuf],
    format: Format,
    robot: Option<&Path>,
    out: &Path,
    force: bool,
    progress: bool,
) -> Result<Calibration, Error> {
    // --out is checked before any work.
    let staging = Staging::new(out, force)?;
    let bar = crate::progress::bar(progress, 4, "steps", "calibrate");
    bar.set_message("reading");
    let log = read(inputs, format, robot)?;
    bar.inc(1);
    bar.set_message(format!("fitting {} runs and the jackknife", log.runs.len()));
    let config = Config::default();
    let calibration =
        calibrate(&log, &config).map_err(|e| Error::input(format!("{}: {e}", log.source)))?;
    bar.inc(1);
    bar.set_message("plots");
    let (runs, _) = prepare_log(&log, &config.clean);
    let plots = plots(&log, &runs, &calibration, staging.path()).map_err(Error::failed)?;
    bar.inc(1);
    bar.set_message("report");
    let json = serde_json::to_string_pretty(&calibration).map_err(Error::failed)?;
    let write = |name: &str, text: &str| {
        let path = staging.path().join(name);
        std::fs::write(&path, text).map_err(|e| Error::failed(format!("{}: {e}", path.display())))
    };
    write("calibration.json", &json)?;
    write("report.md", &report(&calibration, &plots))?;
    staging.commit()?;
    bar.inc(1);
    bar.finish_and_clear();
    Ok(calibration)
}

/// Draws each run's trajectory before and after calibration against ground
/// truth, and the heading residuals; returns the file stems.
fn plots(
    log: &Log,
    runs: &[PreparedRun],
    cal: &Calibration,
    dir: &Path,
) -> Result<Vec<String>, String> {
    let mut stems = Vec::new();
    let nominal = Odometry::nominal(&log.robot);
    let calibrated = cal.odometry();
    let mut before = Vec::new();
    let mut after = Vec::new();
    for (i, run) in runs.iter().enumerate() {
        let (Some((start, raw)), Some((_, fixed))) = (
            nominal.dead_reckon(run, &log.robot),
            calibrated.dead_reckon(run, &log.robot),
        ) else {
            continue;
        };
        let steps = run.steps.get(start..).unwrap_or_default();
        let truth: Vec<(f64, f64)> = steps
            .iter()
            .map(|s| s.position_mm.map_or((f64::NAN, f64::NAN), |[x, y]| (x, y)))
            .collect();
        let xy = |t: &[[f64; 3]]| t.iter().map(|p| (p[0], p[1])).collect::<Vec<_>>();
        if truth.iter().any(|p| p.0.is_finite()) {
            let title = format!("{}: trajectory", run.name);
            let stem = format!("trajectory_{}", run.name);
            Chart {
                title: &title,
                x_label: "x (mm)",
                y_label: "y (mm)",
                series: vec![
                    Series {
                        label: "ground truth",
                        points: truth,
                        color: 5,
                        dashed: false,
                    },
                    Series {
                        label: "uncalibrated",
                        points: xy(&raw),
                        color: 1,
                        dashed: true,
                    },
                    Series {
                        label: "calibrated",
                        points: xy(&fixed),
                        color: 0,
                        dashed: false,
                    },
                ],
                bands: vec![],
            }
            .save(&dir.join(&stem))?;
            stems.push(stem);
        }
        // Time from the run's first pose; the first step's dt precedes it.
        let residual = |track: &[[f64; 3]]| {
            let mut t = 0.0;
            steps
                .iter()
                .zip(track)
                .enumerate()
                .map(|(k, (s, p))| {
                    if k > 0 {
                        t += s.dt_s;
                    }
                    s.heading_rad
                        .map_or((t, f64::NAN), |h| (t, wrap_pi(h - p[2]).to_degrees()))
                })
                .collect::<Vec<_>>()
        };
        before.push((run.name.clone(), residual(&raw), i));
        after.push((run.name.clone(), residual(&fixed), i));
    }
    for (name, set) in [
        ("heading_residuals_uncalibrated", &before),
        ("heading_residuals", &after),
    ] {
        if set.is_empty() {
            continue;
        }
        let title = if name == "heading_residuals" {
            "Heading error (reference minus odometry), calibrated".to_string()
        } else {
            "Heading error (reference minus odometry), uncalibrated".to_string()
        };
        Chart {
            title: &title,
            x_label: "time since the run's first pose (s)",
            y_label: "heading error (deg)",
            series: set
                .iter()
                .map(|(label, points, i)| Series {
                    label,
                    points: points.clone(),
                    color: *i,
                    dashed: false,
                })
                .collect(),
            bands: vec![],
        }
        .save(&dir.join(name))?;
        stems.push(name.to_string());
    }
    Ok(stems)
}

/// `report.md`.
fn report(c: &Calibration, plots: &[String]) -> String {
    let mut s = String::new();
    let n = &c.nominal;
    let _ = writeln!(s, "# Odometry calibration\n\nSource: `{}`\n", c.source);
    let _ = writeln!(
        s,
        "| parameter | nominal | calibrated | std |\n|---|---|---|---|"
    );
    let _ = writeln!(
        s,
        "| C_R = D_R/D_L | {:.6} | {:.6} | {:.6} |",
        n.diameter_right_mm / n.diameter_left_mm,
        c.c_r,
        c.c_r_std
    );
    let _ = writeln!(
        s,
        "| effective gauge (mm) | {:.3} | {:.3} | {:.3} |",
        n.gauge_mm, c.gauge_mm, c.gauge_std_mm
    );
    let _ = writeln!(
        s,
        "| D_R (mm) | {:.4} | {:.4} | |",
        n.diameter_right_mm, c.d_r_mm
    );
    let _ = writeln!(
        s,
        "| D_L (mm) | {:.4} | {:.4} | |",
        n.diameter_left_mm, c.d_l_mm
    );
    let _ = writeln!(
        s,
        "| mean diameter (mm) | {:.4} | {:.4} | {} |\n",
        n.mean_diameter_mm(),
        c.mean_diameter_mm,
        if c.mean_diameter_measured {
            format!("measured on {} legs", c.diameter_legs)
        } else {
            "not measured (no positions): nominal".into()
        }
    );
    let _ = writeln!(
        s,
        "Uncertainty: {}. The model's own standard deviations (closure variances, \
         restricted maximum likelihood): C_R {:.6}, gauge {:.3} mm. A run's heading closure \
         scatters by {:.3}°{}.\n",
        c.uncertainty,
        c.c_r_std_model,
        c.gauge_std_model_mm,
        c.heading_closure_std_deg,
        c.position_closure_std_mm.map_or(String::new(), |p| format!(
            ", its end position by {p:.2} mm per axis"
        ))
    );
    if let Some(e) = &c.evaluation {
        let u = &e.uncalibrated;
        let _ = writeln!(
            s,
            "## Evaluation (OptiOdom protocol)\n\n| | max final position (mm) | max final heading (deg) | max position (mm) | max heading (deg) |\n|---|---|---|---|---|"
        );
        let _ = writeln!(
            s,
            "| uncalibrated | {:.2} | {:.3} | {:.2} | {:.3} |",
            u.max_final_position_error_mm,
            u.max_final_heading_error_deg,
            u.max_position_error_mm,
            u.max_heading_error_deg
        );
        let _ = writeln!(
            s,
            "| calibrated | {:.2} | {:.3} | {:.2} | {:.3} |\n",
            e.max_final_position_error_mm,
            e.max_final_heading_error_deg,
            e.max_position_error_mm,
            e.max_heading_error_deg
        );
    }
    let _ = writeln!(
        s,
        "## Runs\n\n| run | C_R (gauge held) | std | gauge, mm (C_R held) | std | final position error (mm) | final heading error (deg) |\n|---|---|---|---|---|---|---|"
    );
    for r in &c.runs {
        let opt = |v: Option<f64>, d: usize| v.map_or("–".into(), |v| format!("{v:.d$}"));
        let _ = writeln!(
            s,
            "| {} | {:.6} | {:.6} | {:.3} | {:.3} | {} | {} |",
            r.name,
            r.c_r,
            r.c_r_std,
            r.gauge_mm,
            r.gauge_std_mm,
            opt(r.final_position_error_mm, 2),
            opt(r.final_heading_error_deg, 3)
        );
    }
    let _ = writeln!(s, "\n## Samples excluded\n");
    if c.rejected.total() == 0 {
        let _ = writeln!(s, "None.");
    } else {
        for (reason, count) in &c.rejected.0 {
            let _ = writeln!(s, "- {reason}: {count}");
        }
    }
    if !plots.is_empty() {
        let _ = writeln!(s, "\n## Plots\n");
        for p in plots {
            let _ = writeln!(s, "![{p}]({p}.png)");
        }
    }
    let _ = writeln!(
        s,
        "\nMethod: closure calibration (docs/calibration.md): each run's heading change and \
         end position, the heading part through the robot's own online estimator."
    );
    s
}
