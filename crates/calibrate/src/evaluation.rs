//! The evaluation protocol of the OptiOdom article (Sousa et al. 2022): how
//! the field compares odometry calibrations on logs with ground truth.
//!
//! For a calibration `(D_R, D_L, b)` every run is dead-reckoned from its
//! first ground-truth pose with the encoder ticks,
//!
//! ```text
//! d_R = π·D_R·ticks_R/N,  d_L = π·D_L·ticks_L/N       (N ticks per revolution)
//! ds = (d_R + d_L)/2,     dθ = (d_R − d_L)/b
//! x += ds·cos(θ + dθ/2),  y += ds·sin(θ + dθ/2),  θ += dθ
//! ```
//!
//! and the error is ground truth minus odometry, sample by sample. *max
//! final* is the largest over the runs of the final position error and of
//! the final `|heading error|` (wrapped to `±π`); *max* is the same over
//! every sample of every run. Samples without ground truth (dropouts,
//! excluded glitches) are dead-reckoned through and not scored.

use serde::Serialize;

use crate::clean::{PreparedRun, wrap_pi};
use crate::log::Robot;

/// The parameters the protocol evaluates: wheel diameters and gauge, mm.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Odometry {
    /// Left wheel diameter `D_L`, mm.
    pub d_l_mm: f64,
    /// Right wheel diameter `D_R`, mm.
    pub d_r_mm: f64,
    /// Gauge `b`, mm.
    pub gauge_mm: f64,
}

impl Odometry {
    /// The robot's nominal parameters.
    #[must_use]
    pub fn nominal(robot: &Robot) -> Self {
        Self {
            d_l_mm: robot.diameter_left_mm,
            d_r_mm: robot.diameter_right_mm,
            gauge_mm: robot.gauge_mm,
        }
    }

    /// Dead reckoning of `run` (whose distances are at `robot`'s nominal
    /// diameters) from its first ground-truth pose: `(x mm, y mm, θ rad)` at
    /// every step from that one on, or `None` when the run has no pose.
    #[must_use]
    pub fn dead_reckon(&self, run: &PreparedRun, robot: &Robot) -> Option<(usize, Vec<[f64; 3]>)> {
        let start = run
            .steps
            .iter()
            .position(|s| s.position_mm.is_some() && s.heading_rad.is_some())?;
        let first = run.steps.get(start)?;
        let ([x0, y0], th0) = first.position_mm.zip(first.heading_rad)?;
        let (kl, kr) = (
            self.d_l_mm / robot.diameter_left_mm,
            self.d_r_mm / robot.diameter_right_mm,
        );
        let (mut x, mut y, mut th) = (x0, y0, th0);
        let mut out = Vec::with_capacity(run.steps.len().saturating_sub(start));
        out.push([x, y, th]);
        for s in run.steps.iter().skip(start + 1) {
            let (dl, dr) = (kl * s.d_mm[0], kr * s.d_mm[1]);
            let (ds, dth) = (0.5 * (dr + dl), (dr - dl) / self.gauge_mm);
            x += ds * (th + 0.5 * dth).cos();
            y += ds * (th + 0.5 * dth).sin();
            th += dth;
            out.push([x, y, th]);
        }
        Some((start, out))
    }
}

/// One run's errors.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunErrors {
    /// The run.
    pub name: String,
    /// Position error at the last scored sample, mm.
    pub final_position_error_mm: f64,
    /// `|heading error|` at the last scored sample, deg.
    pub final_heading_error_deg: f64,
    /// Largest position error, mm.
    pub max_position_error_mm: f64,
    /// Largest `|heading error|`, deg.
    pub max_heading_error_deg: f64,
}

/// The protocol's four measures over a set of runs (each the largest over
/// the runs), and the runs' own.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Evaluation {
    /// Largest final position error, mm.
    pub max_final_position_error_mm: f64,
    /// Largest final `|heading error|`, deg.
    pub max_final_heading_error_deg: f64,
    /// Largest position error of any sample, mm.
    pub max_position_error_mm: f64,
    /// Largest `|heading error|` of any sample, deg.
    pub max_heading_error_deg: f64,
    /// Per run.
    #[serde(skip)]
    pub runs: Vec<RunErrors>,
}

/// Evaluates `odometry` on `runs` by the protocol; `None` when no run has
/// ground-truth poses.
#[must_use]
pub fn evaluate(odometry: &Odometry, runs: &[PreparedRun], robot: &Robot) -> Option<Evaluation> {
    let mut per_run = Vec::new();
    for run in runs {
        let Some((start, track)) = odometry.dead_reckon(run, robot) else {
            continue;
        };
        let mut e = RunErrors {
            name: run.name.clone(),
            final_position_error_mm: f64::NAN,
            final_heading_error_deg: f64::NAN,
            max_position_error_mm: 0.0,
            max_heading_error_deg: 0.0,
        };
        for (s, [x, y, th]) in run.steps.iter().skip(start).zip(&track) {
            if let Some([gx, gy]) = s.position_mm {
                let pe = (gx - x).hypot(gy - y);
                e.max_position_error_mm = e.max_position_error_mm.max(pe);
                e.final_position_error_mm = pe;
            }
            if let Some(gth) = s.heading_rad {
                let he = wrap_pi(gth - th).abs().to_degrees();
                e.max_heading_error_deg = e.max_heading_error_deg.max(he);
                e.final_heading_error_deg = he;
            }
        }
        per_run.push(e);
    }
    if per_run.is_empty() {
        return None;
    }
    let max = |f: fn(&RunErrors) -> f64| per_run.iter().map(f).fold(0.0, f64::max);
    Some(Evaluation {
        max_final_position_error_mm: max(|r| r.final_position_error_mm),
        max_final_heading_error_deg: max(|r| r.final_heading_error_deg),
        max_position_error_mm: max(|r| r.max_position_error_mm),
        max_heading_error_deg: max(|r| r.max_heading_error_deg),
        runs: per_run,
    })
}
