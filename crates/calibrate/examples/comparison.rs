//! Regenerates the comparison table of `docs/calibration.md`: crosstrack's
//! calibration of each vendored OptiOdom set beside the published methods,
//! by the same evaluation protocol, and the cross-validation between sets.
//!
//! ```sh
//! cargo run --release -p crosstrack-calibrate --example comparison -- docs/calibration.md
//! ```
//!
//! Without an argument the table is printed; with a file, the part between
//! its `<!-- comparison:begin -->` and `<!-- comparison:end -->` lines is
//! replaced.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use crosstrack_calibrate::calibration::prepare_log;
use crosstrack_calibrate::evaluation::{Odometry, evaluate};
use crosstrack_calibrate::published::{self, SETS};
use crosstrack_calibrate::{Calibration, Config, Log, calibrate, optiodom};

const BEGIN: &str = "<!-- comparison:begin -->";
const END: &str = "<!-- comparison:end -->";

fn figures(log: &Log, o: &Odometry) -> [f64; 4] {
    let (runs, _) = prepare_log(log, &Config::default().clean);
    evaluate(o, &runs, &log.robot).map_or([f64::NAN; 4], |e| {
        [
            e.max_final_position_error_mm,
            e.max_final_heading_error_deg,
            e.max_position_error_mm,
            e.max_heading_error_deg,
        ]
    })
}

fn table() -> Result<String, String> {
    let root =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/optiodom/diff/square");
    let mut sets: Vec<(Log, Calibration)> = Vec::new();
    for s in SETS {
        let log = optiodom::read(&root.join(s)).map_err(|e| e.to_string())?;
        let cal = calibrate(&log, &Config::default()).map_err(|e| e.to_string())?;
        sets.push((log, cal));
    }
    let mut t = String::new();
    let _ = writeln!(
        t,
        "| set | method | D_R (mm) | D_L (mm) | b (mm) | max final position (mm) | max final heading (deg) | max position (mm) | max heading (deg) |\n|---|---|---|---|---|---|---|---|---|"
    );
    for (log, cal) in &sets {
        let set = log.source.rsplit('/').next().unwrap_or_default();
        let nominal = Odometry::nominal(&log.robot);
        let mut rows: Vec<(String, Odometry, [f64; 4])> =
            vec![("uncalibrated".into(), nominal, figures(log, &nominal))];
        for p in published::methods(set) {
            rows.push((format!("{} (published)", p.method), p.odometry(), p.figures));
        }
        rows.push((
            "**crosstrack**".into(),
            cal.odometry(),
            figures(log, &cal.odometry()),
        ));
        for (name, o, f) in rows {
            let _ = writeln!(
                t,
                "| {set} | {name} | {:.3} | {:.3} | {:.3} | {:.2} | {:.3} | {:.2} | {:.3} |",
                o.d_r_mm, o.d_l_mm, o.gauge_mm, f[0], f[1], f[2], f[3]
            );
        }
        let ours = figures(log, &cal.odometry());
        let _ = writeln!(
            t,
            "| {set} | crosstrack / best published | | | | {:.2}x | {:.2}x | {:.2}x | {:.2}x |",
            ours[0] / published::best(set, 0),
            ours[1] / published::best(set, 1),
            ours[2] / published::best(set, 2),
            ours[3] / published::best(set, 3)
        );
    }
    let _ = writeln!(
        t,
        "\nCross-validation: calibrated on one set, evaluated on the other two (mean over the 6 pairs of the max final errors):\n\n| parameters | max final position (mm) | max final heading (deg) |\n|---|---|---|"
    );
    let mut ours = [0.0; 2];
    let mut opti = [0.0; 2];
    for (i, (_, cal)) in sets.iter().enumerate() {
        let theirs = published::methods(SETS[i])
            .find(|p| p.method == "OptiOdom")
            .map(|p| p.odometry())
            .ok_or("no OptiOdom row")?;
        for (j, (log, _)) in sets.iter().enumerate() {
            if i != j {
                let (a, b) = (figures(log, &cal.odometry()), figures(log, &theirs));
                for k in 0..2 {
                    ours[k] += a[k] / 6.0;
                    opti[k] += b[k] / 6.0;
                }
            }
        }
    }
    let _ = writeln!(
        t,
        "| OptiOdom (published) | {:.2} | {:.3} |",
        opti[0], opti[1]
    );
    let _ = writeln!(t, "| **crosstrack** | {:.2} | {:.3} |", ours[0], ours[1]);
    let _ = writeln!(
        t,
        "\nThe estimates and their standard deviations (delete-one-run jackknife):\n\n| set | C_R | std | gauge (mm) | std | mean diameter (mm) | gauge / mean diameter |\n|---|---|---|---|---|---|---|"
    );
    for (log, c) in &sets {
        let set = log.source.rsplit('/').next().unwrap_or_default();
        let _ = writeln!(
            t,
            "| {set} | {:.5} | {:.5} | {:.2} | {:.2} | {:.3} | {:.5} ± {:.5} |",
            c.c_r,
            c.c_r_std,
            c.gauge_mm,
            c.gauge_std_mm,
            c.mean_diameter_mm,
            c.gauge_mm / c.mean_diameter_mm,
            c.gauge_std_mm / c.mean_diameter_mm
        );
    }
    Ok(t)
}

fn splice(path: &Path, table: &str) -> Result<(), String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let (Some(a), Some(b)) = (text.find(BEGIN), text.find(END)) else {
        return Err(format!("{}: no {BEGIN} … {END} markers", path.display()));
    };
    let new = format!("{}{BEGIN}\n{table}{}", &text[..a], &text[b..]);
    std::fs::write(path, new).map_err(|e| format!("{}: {e}", path.display()))
}

fn main() -> ExitCode {
    let result = table().and_then(|t| match std::env::args().nth(1) {
        Some(file) => splice(Path::new(&file), &t),
        None => {
            print!("{t}");
            Ok(())
        }
    });
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
