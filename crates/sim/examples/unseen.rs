//! The identification and the hybrid runs on robots the controller was not
//! told about, over seeds (`crosstrack_sim::experiments::unseen`):
//!
//! ```sh
//! cargo run --release -p crosstrack-sim --example unseen -- 100          # the default (joint) identification
//! cargo run --release -p crosstrack-sim --example unseen -- 100 mrac     # the paper's, told the nominal gauge
//! cargo run --release -p crosstrack-sim --example unseen -- 100 joint 3  # the sonar noise believed 3x the plant's
//! ```
//!
//! The third argument sets `[controller] sonar_range_std_mm` to that
//! multiple of the plant's range noise (default: the scenario's, the
//! sensor's published accuracy).
//!
//! Prints the bias of the identified `C_R` in its own reported std, the
//! spread against the reported std, the convergence times, and the hybrid
//! runs' errors against the same plants driven with the true `C_R` and
//! gauge (medians and 10th/90th percentiles).

use std::process::ExitCode;

use crosstrack_sim::experiments::seeded::{Moments, Percentiles};
use crosstrack_sim::experiments::{UnseenRow, unseen};
use crosstrack_sim::scenario::Scenario;

fn spread(v: &[f64]) -> String {
    let p = Percentiles::of(v);
    format!("{:.1} ({:.1}–{:.1})", p.median, p.p10, p.p90)
}

fn main() -> ExitCode {
    let mut args = std::env::args().skip(1);
    let seeds: u64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(100);
    let mut base = Scenario::default();
    if let Some(identifier) = args.next() {
        base.identify.identifier = identifier;
    }
    let belief: Option<f32> = args.next().and_then(|a| a.parse().ok());
    if let Some(factor) = belief {
        match base.plant_config() {
            Ok(p) => base.controller.sonar_range_std_mm = factor * p.sonar.noise_mm,
            Err(e) => {
                eprintln!("unseen: {e}");
                return ExitCode::FAILURE;
            }
        }
    }
    let max_sag_mm: f32 = args.next().and_then(|a| a.parse().ok()).unwrap_or(0.0);
    if let Some(protocol) = args.next() {
        base.identify.protocol = protocol;
    }
    let rows = match unseen(&base, seeds, max_sag_mm, &|| {}) {
        Ok(rows) => rows,
        Err(e) => {
            eprintln!("unseen: {e}");
            return ExitCode::FAILURE;
        }
    };
    let z: Vec<f64> = rows.iter().filter_map(UnseenRow::z).collect();
    let zm = Moments::of(&z);
    #[allow(clippy::cast_precision_loss)]
    let rms = (z.iter().map(|z| z * z).sum::<f64>() / z.len() as f64).sqrt();
    let err: Vec<f64> = rows
        .iter()
        .filter_map(|r| r.c_r.map(|(c, _)| (c - r.c_r_true).powi(2)))
        .collect();
    let std: Vec<f64> = rows
        .iter()
        .filter_map(|r| r.c_r.map(|(_, s)| s * s))
        .collect();
    #[allow(clippy::cast_precision_loss)]
    let rms_of = |v: &[f64]| (v.iter().sum::<f64>() / v.len() as f64).sqrt();
    let converged: Vec<f64> = rows.iter().filter_map(|r| r.converged_at_s).collect();
    let col = |f: fn(&UnseenRow) -> f64| rows.iter().map(f).collect::<Vec<_>>();
    let ratio: Vec<f64> = rows
        .iter()
        .map(|r| r.contour_mm / r.contour_floor_mm)
        .collect();
    println!(
        "identifier `{}`, {seeds} unseen plants, sonar range noise believed {:.3} mm",
        base.identify.identifier, base.controller.sonar_range_std_mm
    );
    println!(
        "protocol `{}`, wall sag up to {max_sag_mm} mm; walls flagged: {}",
        base.identify.protocol,
        rows.iter().filter(|r| r.wall_flagged).count()
    );
    println!(
        "identified: {} of {seeds}; converged: {} (at {} s)",
        z.len(),
        converged.len(),
        if converged.is_empty() {
            "—".to_string()
        } else {
            spread(&converged)
        }
    );
    println!(
        "z = (C_R − truth)/std: mean {:+.3} (se {:.3}), sd {:.3}, rms {rms:.3}",
        zm.mean,
        zm.se(),
        zm.std
    );
    println!(
        "rms C_R error {:.2e}, rms reported std {:.2e} (ratio {:.2})",
        rms_of(&err),
        rms_of(&std),
        rms_of(&err) / rms_of(&std)
    );
    let ratio = Percentiles::of(&ratio);
    println!(
        "max contour error, mm, median (10th–90th): hybrid {}, true C_R and gauge {}; per-seed ratio {:.2} ({:.2}–{:.2})",
        spread(&col(|r| r.contour_mm)),
        spread(&col(|r| r.contour_floor_mm)),
        ratio.median,
        ratio.p10,
        ratio.p90
    );
    println!(
        "max final position error, mm: hybrid {}, true C_R and gauge {}",
        spread(&col(|r| r.final_mm)),
        spread(&col(|r| r.final_floor_mm))
    );
    ExitCode::SUCCESS
}
