//! The whole calibration of a log: preparation, the closure fit, the
//! jackknife, the per-run estimates and the protocol's evaluation, as one
//! result that serialises to `calibration.json`.

use serde::Serialize;

use crate::clean::{CleanConfig, PreparedRun, Rejected, prepare};
use crate::closure::{ClosureConfig, Fit, SetFit, fit_set};
use crate::error::{Error, Result};
use crate::evaluation::{Evaluation, Odometry, evaluate};
use crate::log::{Log, Robot};

/// Everything that tunes a calibration.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Config {
    /// Sample preparation.
    pub clean: CleanConfig,
    /// The fit.
    pub closure: ClosureConfig,
}

/// One run's own estimates and errors.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunResult {
    /// The run.
    pub name: String,
    /// `C_R` from this run alone, the gauge held at the set's value.
    pub c_r: f64,
    /// Its standard deviation by the set's closure variances.
    pub c_r_std: f64,
    /// The gauge from this run alone, `C_R` held at the set's value, mm.
    pub gauge_mm: f64,
    /// Its standard deviation by the set's closure variances, mm.
    pub gauge_std_mm: f64,
    /// The protocol's final position error with the set's calibration, mm
    /// (`null` without ground-truth positions).
    pub final_position_error_mm: Option<f64>,
    /// The protocol's final heading error with the set's calibration, deg.
    pub final_heading_error_deg: Option<f64>,
}

/// The protocol's four measures, calibrated and uncalibrated.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EvaluationPair {
    /// Largest final position error, mm.
    pub max_final_position_error_mm: f64,
    /// Largest final heading error, deg.
    pub max_final_heading_error_deg: f64,
    /// Largest position error of any sample, mm.
    pub max_position_error_mm: f64,
    /// Largest heading error of any sample, deg.
    pub max_heading_error_deg: f64,
    /// The same four with the nominal parameters.
    pub uncalibrated: Evaluation,
}

/// A calibration: `calibration.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Calibration {
    /// Format version of this record.
    pub format_version: u32,
    /// Where the log came from.
    pub source: String,
    /// The radius ratio `C_R = D_R/D_L` (the compensation gain).
    pub c_r: f64,
    /// Its standard deviation (delete-one-run jackknife; with fewer than
    /// three runs, the model's).
    pub c_r_std: f64,
    /// The effective gauge, mm.
    pub gauge_mm: f64,
    /// Its standard deviation, mm (as `c_r_std`).
    pub gauge_std_mm: f64,
    /// Right wheel diameter `D_R`, mm.
    pub d_r_mm: f64,
    /// Left wheel diameter `D_L`, mm.
    pub d_l_mm: f64,
    /// Mean diameter, mm (the nominal one when the log has no positions).
    pub mean_diameter_mm: f64,
    /// Whether the mean diameter was measured (the log has positions).
    pub mean_diameter_measured: bool,
    /// How the standard deviations were obtained.
    pub uncertainty: String,
    /// The model's standard deviation of `C_R` (closure variances), beside
    /// the jackknife's.
    pub c_r_std_model: f64,
    /// The model's standard deviation of the gauge, mm.
    pub gauge_std_model_mm: f64,
    /// Standard deviation of a run's heading closure, deg.
    pub heading_closure_std_deg: f64,
    /// Standard deviation of a run's end position per axis, mm.
    pub position_closure_std_mm: Option<f64>,
    /// Legs the mean diameter was measured on.
    pub diameter_legs: usize,
    /// The nominal robot.
    pub nominal: Robot,
    /// Per run.
    pub runs: Vec<RunResult>,
    /// Samples excluded, by reason.
    pub rejected: Rejected,
    /// The protocol's evaluation (`null` without ground-truth poses).
    pub evaluation: Option<EvaluationPair>,
}

impl Calibration {
    /// The calibrated parameters in the protocol's form.
    #[must_use]
    pub fn odometry(&self) -> Odometry {
        Odometry {
            d_l_mm: self.d_l_mm,
            d_r_mm: self.d_r_mm,
            gauge_mm: self.gauge_mm,
        }
    }
}

/// Prepares every run of `log`, counting what was excluded.
#[must_use]
pub fn prepare_log(log: &Log, config: &CleanConfig) -> (Vec<PreparedRun>, Rejected) {
    let mut rejected = Rejected::default();
    let runs = log
        .runs
        .iter()
        .map(|r| prepare(r, &log.robot, config, &mut rejected))
        .collect();
    (runs, rejected)
}

/// `C_R` and the gauge (mm) of a fit, with their model standard deviations
/// from the covariance of `(g, h)`.
fn parameters(fit: &SetFit, robot: &Robot) -> (f64, f64, f64, f64) {
    let f = fit.fit();
    let o = f.odometry(robot);
    let c_r = o.d_r_mm / o.d_l_mm;
    let (g, h) = (f.g, f.h);
    let ratio = robot.diameter_right_mm / robot.diameter_left_mm;
    let den = (g - h) * (g - h);
    let (dc_dg, dc_dh) = (-2.0 * h / den * ratio, 2.0 * g / den * ratio);
    let [gg, gh, hh] = fit.covariance;
    let var_c = dc_dg * dc_dg * gg + 2.0 * dc_dg * dc_dh * gh + dc_dh * dc_dh * hh;
    let db_dg = -robot.gauge_mm * f.scale / (g * g);
    (
        c_r,
        var_c.max(0.0).sqrt(),
        o.gauge_mm,
        (db_dg * db_dg * gg).max(0.0).sqrt(),
    )
}

/// Checks what the data can determine.
fn observable(fit: &SetFit, robot: &Robot, closures_a: &[f64], closures_c: &[f64]) -> Result<()> {
    let (c_r, _, gauge, _) = parameters(fit, robot);
    if !(fit.g.is_finite() && fit.h.is_finite()) || fit.g <= 0.0 {
        return Err(Error::Disagree("the fit diverged".into()));
    }
    let rot: f64 = closures_a.iter().map(|a| a.abs()).sum();
    let dist: f64 = closures_c.iter().map(|c| c.abs()).sum();
    if rot < 0.5 {
        return Err(Error::NotObservable(format!(
            "the gauge: the runs turn {:.1}° in all; drive turns both ways (a square both ways)",
            rot.to_degrees()
        )));
    }
    if dist * robot.gauge_mm < 1000.0 {
        return Err(Error::NotObservable(format!(
            "C_R: the runs drive {:.0} mm in all; drive at least 1 m of straights or arcs",
            0.5 * dist * robot.gauge_mm
        )));
    }
    let (pos, neg) = (
        closures_a.iter().any(|&a| a > 0.25),
        closures_a.iter().any(|&a| a < -0.25),
    );
    if !(pos && neg) && fit.position_closure_std_mm.is_none() {
        return Err(Error::NotObservable(
            "C_R and the gauge: every run turns the same way, and without positions the two \
             cannot be told apart; add runs turning the other way"
                .into(),
        ));
    }
    #[allow(clippy::cast_precision_loss)]
    let mean_rot = rot / closures_a.len().max(1) as f64;
    let limit = 0.05 * mean_rot + 2f64.to_radians();
    if fit.heading_closure_std_rad > limit {
        return Err(Error::Disagree(format!(
            "the runs' heading changes differ from the encoders' by {:.1}° (RMS, after \
             calibration) where {:.1}° would be plausible: check the heading's sign and the \
             encoder sides",
            fit.heading_closure_std_rad.to_degrees(),
            limit.to_degrees()
        )));
    }
    if !(0.5..=2.0).contains(&(robot.gauge_mm / gauge)) || (c_r - 1.0).abs() > 0.2 {
        return Err(Error::Disagree(format!(
            "the fit gives C_R = {c_r:.4} and a gauge of {gauge:.1} mm (nominal {:.1} mm): \
             check the encoder sides and signs, the ticks per revolution and the heading's sign",
            robot.gauge_mm
        )));
    }
    Ok(())
}

/// Calibrates `log`.
///
/// # Errors
/// [`Error::TooShort`] with fewer than two runs with headings;
/// [`Error::NotObservable`] when the runs cannot determine the gauge (no
/// turns) or `C_R` (no driving); [`Error::Disagree`] when heading and
/// encoders disagree grossly (a fit far from any plausible robot, or more
/// than half of the runs' heading closures rejected).
pub fn calibrate(log: &Log, config: &Config) -> Result<Calibration> {
    log.robot.validate()?;
    let (runs, rejected) = prepare_log(log, &config.clean);
    calibrate_prepared(log, &runs, rejected, config)
}

/// [`calibrate`] on runs already prepared.
///
/// # Errors
/// As [`calibrate`].
pub fn calibrate_prepared(
    log: &Log,
    runs: &[PreparedRun],
    rejected: Rejected,
    config: &Config,
) -> Result<Calibration> {
    let robot = &log.robot;
    let usable = runs
        .iter()
        .filter(|r| r.steps.iter().filter(|s| s.heading_rad.is_some()).count() >= 2)
        .count();
    if usable < 2 {
        return Err(Error::TooShort(format!(
            "{usable} run(s) with headings; calibration needs at least two (three for the jackknife)"
        )));
    }
    let set = fit_set(runs, robot, &config.closure, None, None)?;
    let (a, c): (Vec<f64>, Vec<f64>) = runs
        .iter()
        .filter_map(|r| crate::closure::summed_regressors(r, robot))
        .unzip();
    observable(&set, robot, &a, &c)?;
    if 2 * set.rejected_closures > usable {
        return Err(Error::Disagree(format!(
            "{} of {usable} runs' heading changes are beyond any calibration of the others",
            set.rejected_closures
        )));
    }
    let fit = set.fit();
    let (c_r, c_r_std_model, gauge_mm, gauge_std_model_mm) = parameters(&set, robot);
    let (c_r_std, gauge_std_mm, uncertainty) = if usable >= 3 {
        let (sc, sb) = jackknife(runs, robot, &config.closure)?;
        (
            sc,
            sb,
            format!("delete-one-run jackknife over {} runs", runs.len()),
        )
    } else {
        (
            c_r_std_model,
            gauge_std_model_mm,
            "model (closure variances): fewer than three runs for the jackknife".to_string(),
        )
    };
    let odometry = fit.odometry(robot);
    let evaluated = evaluate(&odometry, runs, robot);
    let uncalibrated = evaluate(&Odometry::nominal(robot), runs, robot);
    let per_run = per_run(runs, robot, &config.closure, &set, evaluated.as_ref());
    Ok(Calibration {
        format_version: 1,
        source: log.source.clone(),
        c_r,
        c_r_std,
        gauge_mm,
        gauge_std_mm,
        d_r_mm: odometry.d_r_mm,
        d_l_mm: odometry.d_l_mm,
        mean_diameter_mm: 0.5 * (odometry.d_r_mm + odometry.d_l_mm),
        mean_diameter_measured: set.position_closure_std_mm.is_some() && set.legs > 0,
        uncertainty,
        c_r_std_model,
        gauge_std_model_mm,
        heading_closure_std_deg: set.heading_closure_std_rad.to_degrees(),
        position_closure_std_mm: set.position_closure_std_mm,
        diameter_legs: set.legs,
        nominal: *robot,
        runs: per_run,
        rejected,
        evaluation: evaluated.zip(uncalibrated).map(|(e, u)| EvaluationPair {
            max_final_position_error_mm: e.max_final_position_error_mm,
            max_final_heading_error_deg: e.max_final_heading_error_deg,
            max_position_error_mm: e.max_position_error_mm,
            max_heading_error_deg: e.max_heading_error_deg,
            uncalibrated: u,
        }),
    })
}

/// Delete-one-run jackknife standard deviations of `C_R` and the gauge.
fn jackknife(runs: &[PreparedRun], robot: &Robot, config: &ClosureConfig) -> Result<(f64, f64)> {
    let n = runs.len();
    let mut values = Vec::with_capacity(n);
    for i in 0..n {
        let rest: Vec<PreparedRun> = runs
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != i)
            .map(|(_, r)| r.clone())
            .collect();
        let f = fit_set(&rest, robot, config, None, None)?;
        let (c, _, b, _) = parameters(&f, robot);
        values.push((c, b));
    }
    #[allow(clippy::cast_precision_loss)]
    let nf = n as f64;
    let sd = |get: fn(&(f64, f64)) -> f64| {
        let mean = values.iter().map(get).sum::<f64>() / nf;
        ((nf - 1.0) / nf * values.iter().map(|v| (get(v) - mean).powi(2)).sum::<f64>()).sqrt()
    };
    Ok((sd(|v| v.0), sd(|v| v.1)))
}

/// One run's estimate of `C_R` (the gauge held at the set's value) and of
/// the gauge (`C_R` held), each with its standard deviation by the set's
/// closure variances.
fn per_run(
    runs: &[PreparedRun],
    robot: &Robot,
    config: &ClosureConfig,
    set: &SetFit,
    evaluated: Option<&Evaluation>,
) -> Vec<RunResult> {
    let fit = set.fit();
    let stds = (set.heading_closure_std_rad, set.position_closure_std_mm);
    let held = |hold_gauge: bool, run: &PreparedRun| {
        fit_set(
            std::slice::from_ref(run),
            robot,
            config,
            Some((fit, hold_gauge)),
            Some(stds),
        )
        .ok()
        .map(|s| parameters(&s, robot))
    };
    runs.iter()
        .map(|run| {
            let errors = evaluated.and_then(|e| e.runs.iter().find(|r| r.name == run.name));
            let (c_r, c_r_std) = held(true, run).map_or((f64::NAN, f64::NAN), |p| (p.0, p.1));
            let (gauge_mm, gauge_std_mm) =
                held(false, run).map_or((f64::NAN, f64::NAN), |p| (p.2, p.3));
            RunResult {
                name: run.name.clone(),
                c_r,
                c_r_std,
                gauge_mm,
                gauge_std_mm,
                final_position_error_mm: errors.map(|e| e.final_position_error_mm),
                final_heading_error_deg: errors.map(|e| e.final_heading_error_deg),
            }
        })
        .collect()
}

/// A calibration's fit, for callers that evaluate it elsewhere.
#[must_use]
pub fn fit_of(calibration: &Calibration) -> Fit {
    let r = &calibration.nominal;
    let c_rel = calibration.c_r * r.diameter_left_mm / r.diameter_right_mm;
    let scale = calibration.mean_diameter_mm / r.mean_diameter_mm();
    let g = r.gauge_mm * scale / calibration.gauge_mm;
    Fit {
        g,
        h: g * (c_rel - 1.0) / (c_rel + 1.0),
        scale,
    }
}
