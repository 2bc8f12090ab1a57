//! The identification and the hybrid runs on robots the controller was not
//! told about, over seeds (`crosstrack_sim::experiments::unseen`):
//!
//! ```sh
//! cargo run --release -p crosstrack-sim --example unseen -- 100          # the default (joint) identification
//! cargo run --release -p crosstrack-sim --example unseen -- 100 mrac     # the paper's, told the nominal gauge
//! ```
//!
//! Prints the bias of the identified `C_R` in its own reported std, the
//! spread against the reported std, the convergence times, and the hybrid
//! runs' errors against the same plants driven with the true `C_R` and
//! gauge (medians and 10th/90th percentiles).

use std::process::ExitCode;

use crosstrack_sim::experiments::{UnseenRow, unseen};
use crosstrack_sim::scenario::Scenario;

fn percentile(v: &[f64], q: f64) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    // Nearest rank: the smallest value with at least q of the data at or below it.
    #[allow(
        clippy::cast_possible_truncation,
        clippy::cast_sign_loss,
        clippy::cast_precision_loss
    )]
    let rank = ((q * v.len() as f64).ceil() as usize).clamp(1, v.len());
    v[rank - 1]
}

fn spread(v: &[f64]) -> String {
    format!(
        "{:.1} ({:.1}–{:.1})",
        percentile(v, 0.5),
        percentile(v, 0.1),
        percentile(v, 0.9)
    )
}

fn main() -> ExitCode {
    let mut args = std::env::args().skip(1);
    let seeds: u64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(100);
    let mut base = Scenario::default();
    if let Some(identifier) = args.next() {
        base.identify.identifier = identifier;
    }
    let rows = match unseen(&base, seeds, &|| {}) {
        Ok(rows) => rows,
        Err(e) => {
            eprintln!("unseen: {e}");
            return ExitCode::FAILURE;
        }
    };
    let z: Vec<f64> = rows.iter().filter_map(UnseenRow::z).collect();
    #[allow(clippy::cast_precision_loss)]
    let n = z.len() as f64;
    let mean = z.iter().sum::<f64>() / n;
    let rms = (z.iter().map(|z| z * z).sum::<f64>() / n).sqrt();
    let sd = (z.iter().map(|z| (z - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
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
        "identifier `{}`, {seeds} unseen plants",
        base.identify.identifier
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
        "z = (C_R − truth)/std: mean {mean:+.3} (se {:.3}), sd {sd:.3}, rms {rms:.3}",
        sd / n.sqrt()
    );
    println!(
        "rms C_R error {:.2e}, rms reported std {:.2e} (ratio {:.2})",
        rms_of(&err),
        rms_of(&std),
        rms_of(&err) / rms_of(&std)
    );
    println!(
        "max contour error, mm, median (10th–90th): hybrid {}, true C_R and gauge {}; per-seed ratio {:.2} ({:.2}–{:.2})",
        spread(&col(|r| r.contour_mm)),
        spread(&col(|r| r.contour_floor_mm)),
        percentile(&ratio, 0.5),
        percentile(&ratio, 0.1),
        percentile(&ratio, 0.9)
    );
    println!(
        "max final position error, mm: hybrid {}, true C_R and gauge {}",
        spread(&col(|r| r.final_mm)),
        spread(&col(|r| r.final_floor_mm))
    );
    ExitCode::SUCCESS
}
