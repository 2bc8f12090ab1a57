//! Closure calibration: the systematic odometry parameters from what each
//! run's dead reckoning accumulates between its first and its last pose.
//!
//! # Why closures
//!
//! The parameters a calibration is for are those that keep dead reckoning
//! right over a run. On a real robot the heading residuals inside a run are
//! dominated by serially correlated errors the three-parameter model does
//! not describe: on the OptiOdom robot the rotation that the controller's
//! weave makes while driving straight turns the robot only about 85 % of
//! what the encoders say, against 99-102 % in the spot turns, and the
//! residual wanders by ±0.7° along each straight. Fitting the model sample by
//! sample then describes the turns and mispredicts the straights (the
//! published "max final" errors come out 2-3 times the best published
//! figure); fitting each run's *closure* — its total heading change, and
//! with positions its final displacement — fits the accumulated effect of
//! every kind of motion in the proportions the robot really drives, which
//! is what odometry needs. It is UMBmark's idea (Borenstein & Feng 1996),
//! for any path and any heading source, with least squares and an honest
//! uncertainty instead of the square's closed form.
//!
//! # The method
//!
//! 1. **Heading closures**, with the same estimator the robot runs online
//!    ([`crosstrack_core::track_geometry::GeometryEstimator`]): anchored at
//!    the first heading of each run, fed every encoder step, measured at the
//!    last heading; re-anchored between runs. Each run contributes
//!    `Δθ = g·A + h·C` with `A`, `C` its summed regressors.
//! 2. **Mean diameter** (when the log has positions): the ratio of the
//!    ground-truth chord to the dead-reckoned chord over the run's *legs*
//!    (motion between stops; or 0.5 m stretches when the robot never stops)
//!    that turn less than 20°: path length, which closures of loops do not
//!    see.
//! 3. **Position closures** (when the log has positions): Gauss–Newton on
//!    the runs' final displacements, with the heading closures' information
//!    as the prior.
//! 4. **Weights**: the closure variances of heading (rad²) and position
//!    (mm²) are estimated from the residuals by restricted maximum
//!    likelihood (each group's sum of squares over its residual degrees of
//!    freedom, from the leverages), iterated with steps 1 and 3.
//! 5. **Uncertainty**: delete-one-run jackknife of the whole procedure
//!    (steps 1-4): a run is one independent replicate whatever the
//!    correlation of the errors inside it. Per run, the parameter estimated
//!    from that run alone with the other held at the set's value, with the
//!    model standard deviation from the set's closure variances.

use crosstrack_core::identifier::Heading;
use crosstrack_core::time::Duration;
use crosstrack_core::track_geometry::{
    EstimatorConfig, Geometry, GeometryEstimator, HeadingWalk, Measurement, Prior,
};
use crosstrack_core::tracks::Tracks;
use serde::Serialize;

use crate::clean::PreparedRun;
use crate::error::{Error, Result};
use crate::evaluation::Odometry;
use crate::log::Robot;

/// The model's parameters relative to the nominal robot: `g`, `h` of the
/// heading-increment model (see `crosstrack_core::track_geometry`) and the
/// mean-diameter scale `k = D_m/D_n`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fit {
    /// Rotation gain `g` (dimensionless).
    pub g: f64,
    /// Straight-line drift gain `h` (dimensionless).
    pub h: f64,
    /// Mean diameter over nominal mean diameter (dimensionless).
    pub scale: f64,
}

impl Fit {
    /// The nominal robot.
    pub const NOMINAL: Self = Self {
        g: 1.0,
        h: 0.0,
        scale: 1.0,
    };

    /// `C_R = D_R/D_L` relative to the nominal diameters' ratio.
    #[must_use]
    pub fn c_r_relative(&self) -> f64 {
        (self.g + self.h) / (self.g - self.h)
    }

    /// The protocol's parameters `(D_R, D_L, b)` for `robot`.
    #[must_use]
    pub fn odometry(&self, robot: &Robot) -> Odometry {
        let c = self.c_r_relative();
        Odometry {
            d_l_mm: robot.diameter_left_mm * self.scale * 2.0 / (1.0 + c),
            d_r_mm: robot.diameter_right_mm * self.scale * 2.0 * c / (1.0 + c),
            gauge_mm: robot.gauge_mm * self.scale / self.g,
        }
    }

    /// `C_R = D_R/D_L`.
    #[must_use]
    pub fn c_r(&self, robot: &Robot) -> f64 {
        let o = self.odometry(robot);
        o.d_r_mm / o.d_l_mm
    }
}

/// Tuning of the method.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClosureConfig {
    /// Legs whose dead-reckoned rotation exceeds this are not used for the
    /// mean diameter, rad.
    pub leg_max_rotation_rad: f64,
    /// Shortest leg chord used for the mean diameter, mm.
    pub leg_min_chord_mm: f64,
    /// Length of the stretches a robot that never stops is cut into for the
    /// mean diameter, mm.
    pub stretch_mm: f64,
    /// Restricted-maximum-likelihood iterations.
    pub iterations: usize,
}

impl Default for ClosureConfig {
    /// Legs turning less than 20° with chords from 200 mm, 500 mm stretches,
    /// 8 iterations.
    fn default() -> Self {
        Self {
            leg_max_rotation_rad: 20f64.to_radians(),
            leg_min_chord_mm: 200.0,
            stretch_mm: 500.0,
            iterations: 8,
        }
    }
}

/// The result of a fit to a set of runs, before the jackknife.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SetFit {
    /// Rotation gain `g`.
    pub g: f64,
    /// Drift gain `h`.
    pub h: f64,
    /// Mean-diameter scale.
    pub scale: f64,
    /// Legs the mean diameter was measured on.
    pub legs: usize,
    /// Standard deviation of a heading closure, rad (restricted ML).
    pub heading_closure_std_rad: f64,
    /// Standard deviation of a position closure per axis, mm (restricted
    /// ML; `None` without positions).
    pub position_closure_std_mm: Option<f64>,
    /// Covariance of `(g, h)` by the model: `[gg, gh, hh]`.
    pub covariance: [f64; 3],
    /// Closures the online estimator rejected as glitches.
    pub rejected_closures: usize,
}

impl SetFit {
    /// As a [`Fit`].
    #[must_use]
    pub fn fit(&self) -> Fit {
        Fit {
            g: self.g,
            h: self.h,
            scale: self.scale,
        }
    }
}

/// One run's closure: its summed regressors and what the references say.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Closure {
    /// Summed `a = (d_R − d_L)/b_n`, rad, and `c = (d_R + d_L)/b_n`.
    a: f64,
    c: f64,
    /// Measured heading change, rad.
    dtheta: f64,
    /// Whether the run has a start pose and an end position.
    positioned: bool,
}

/// The regressors `(A, C)` summed between a run's first and last heading:
/// the part of its heading closure the encoders explain.
pub(crate) fn summed_regressors(run: &PreparedRun, robot: &Robot) -> Option<(f64, f64)> {
    let first = run.steps.iter().position(|s| s.heading_rad.is_some())?;
    let last = run.steps.iter().rposition(|s| s.heading_rad.is_some())?;
    if last <= first {
        return None;
    }
    let (mut a, mut c) = (0.0, 0.0);
    for s in run.steps.get(first + 1..=last)? {
        let [dl, dr] = s.d_mm;
        a += (dr - dl) / robot.gauge_mm;
        c += (dr + dl) / robot.gauge_mm;
    }
    Some((a, c))
}

fn closure(run: &PreparedRun, robot: &Robot) -> Option<Closure> {
    let (a, c) = summed_regressors(run, robot)?;
    let first = run.steps.iter().position(|s| s.heading_rad.is_some())?;
    let last = run.steps.iter().rposition(|s| s.heading_rad.is_some())?;
    let dtheta = run.steps.get(last)?.heading_rad? - run.steps.get(first)?.heading_rad?;
    let start_pose = run
        .steps
        .iter()
        .any(|s| s.position_mm.is_some() && s.heading_rad.is_some());
    let end = run.steps.iter().rposition(|s| s.position_mm.is_some());
    let start = run
        .steps
        .iter()
        .position(|s| s.position_mm.is_some() && s.heading_rad.is_some());
    Some(Closure {
        a,
        c,
        dtheta,
        positioned: start_pose && matches!((start, end), (Some(s), Some(e)) if e > s),
    })
}

/// The heading closures through the online estimator: its posterior mean of
/// `(g, h)` and information matrix `[gg, gh, hh]`, and how many closures it
/// rejected. `held`: `Some((geometry, hold_gauge))` holds the gauge
/// (`true`) or `C_R` (`false`) of `geometry`.
fn heading_closures(
    runs: &[PreparedRun],
    robot: &Robot,
    closure_std_rad: f64,
    held: Option<(Geometry, bool)>,
) -> Result<([f64; 2], [f64; 3], usize)> {
    #[allow(clippy::cast_possible_truncation)]
    let b_n = robot.gauge_mm as f32;
    // A closure's variance is estimated by the fit itself (restricted ML),
    // so the estimator is told it: no random walk, and no noise scale, to
    // learn on top (one innovation per run could not tell them apart).
    let mut config = EstimatorConfig::with_known_walk(b_n, HeadingWalk::NONE);
    config.learn_heading_noise = false;
    #[allow(clippy::cast_possible_truncation)]
    let std = (closure_std_rad / std::f64::consts::SQRT_2) as f32;
    config.max_heading_std_rad = config.max_heading_std_rad.max(2.0 * std);
    if let Some((geometry, hold_gauge)) = held {
        config.prior = Prior {
            mean: geometry,
            c_r_std: if hold_gauge { 0.05 } else { 1e-7 },
            gauge_rel_std: if hold_gauge { 0.0 } else { 0.5 },
        };
    }
    let mut est = GeometryEstimator::new(config).map_err(|e| Error::Disagree(e.to_string()))?;
    let mut rejected = 0;
    for run in runs {
        est.reanchor();
        let Some(first) = run.steps.iter().position(|s| s.heading_rad.is_some()) else {
            continue;
        };
        let Some(last) = run.steps.iter().rposition(|s| s.heading_rad.is_some()) else {
            continue;
        };
        let heading = |i: usize| -> Option<Heading> {
            #[allow(clippy::cast_possible_truncation)]
            run.steps.get(i)?.heading_rad.map(|rad| Heading {
                rad: rad as f32,
                std_rad: std,
            })
        };
        if let Some(h) = heading(first) {
            est.measure(h).map_err(|e| Error::Disagree(e.to_string()))?;
        }
        for s in run.steps.iter().take(last + 1).skip(first + 1) {
            #[allow(clippy::cast_possible_truncation)]
            let d = Tracks::new(s.d_mm[0] as f32, s.d_mm[1] as f32);
            let dt = Duration::from_secs_f32(
                #[allow(clippy::cast_possible_truncation)]
                {
                    s.dt_s as f32
                },
            )
            .unwrap_or(Duration::ZERO);
            est.advance(d, dt)
                .map_err(|e| Error::Disagree(format!("run {}: {e}", run.name)))?;
        }
        if let Some(h) = heading(last)
            && let Measurement::Rejected(_) =
                est.measure(h).map_err(|e| Error::Disagree(e.to_string()))?
        {
            rejected += 1;
        }
    }
    let e = est.estimate();
    let [gg, gh, hh] = e.gains_covariance.map(f64::from);
    let info = inverse2([gg, gh, hh]).unwrap_or([0.0, 0.0, 0.0]);
    Ok(([f64::from(e.gains.g), f64::from(e.gains.h)], info, rejected))
}

/// The inverse of the symmetric 2×2 `[a, b, d]` (`[[a, b], [b, d]]`), when
/// it is positive definite; a zero diagonal entry (a held parameter) stays
/// zero and the other is inverted alone.
fn inverse2([a, b, d]: [f64; 3]) -> Option<[f64; 3]> {
    match (a > 0.0, d > 0.0) {
        (true, true) => {
            let det = a * d - b * b;
            (det > 0.0).then(|| [d / det, -b / det, a / det])
        }
        (true, false) => Some([1.0 / a, 0.0, 0.0]),
        (false, true) => Some([0.0, 0.0, 1.0 / d]),
        (false, false) => None,
    }
}

/// The end-position residual (ground truth minus dead reckoning, mm) of a
/// run for `fit`.
fn position_residual(run: &PreparedRun, robot: &Robot, fit: &Fit) -> Option<[f64; 2]> {
    let (start, track) = fit.odometry(robot).dead_reckon(run, robot)?;
    let end = run.steps.iter().rposition(|s| s.position_mm.is_some())?;
    let [gx, gy] = run.steps.get(end)?.position_mm?;
    let p = track.get(end.checked_sub(start)?)?;
    Some([gx - p[0], gy - p[1]])
}

/// The mean-diameter scale from the legs' chords, and how many legs.
fn chord_scale(
    runs: &[PreparedRun],
    robot: &Robot,
    fit: &Fit,
    config: &ClosureConfig,
) -> (f64, usize) {
    let unit = Fit { scale: 1.0, ..*fit };
    let (mut num, mut den, mut legs) = (0.0, 0.0, 0);
    for run in runs {
        let Some((start, track)) = unit.odometry(robot).dead_reckon(run, robot) else {
            continue;
        };
        let steps = run.steps.get(start..).unwrap_or_default();
        let ends = leg_ends(steps, config.stretch_mm);
        for pair in ends.windows(2) {
            let &[i0, i1] = pair else { continue };
            let (Some(s0), Some(s1), Some(p0), Some(p1)) =
                (steps.get(i0), steps.get(i1), track.get(i0), track.get(i1))
            else {
                continue;
            };
            let (Some(g0), Some(g1)) = (s0.position_mm, s1.position_mm) else {
                continue;
            };
            let dr = (p1[0] - p0[0]).hypot(p1[1] - p0[1]);
            let rot = (p1[2] - p0[2]).abs();
            if dr < config.leg_min_chord_mm || rot > config.leg_max_rotation_rad {
                continue;
            }
            let gt = (g1[0] - g0[0]).hypot(g1[1] - g0[1]);
            num += gt * dr;
            den += dr * dr;
            legs += 1;
        }
    }
    if den > 0.0 {
        (num / den, legs)
    } else {
        (1.0, 0)
    }
}

/// Indices that cut `steps` into legs: the stationary steps that end a
/// motion, or, with no stop for `stretch_mm` of travel, every `stretch_mm`.
fn leg_ends(steps: &[crate::clean::Step], stretch_mm: f64) -> Vec<usize> {
    let mut ends = vec![0];
    let mut travelled = 0.0;
    let mut moving = false;
    for (i, s) in steps.iter().enumerate().skip(1) {
        if s.stationary {
            if moving && s.position_mm.is_some() {
                ends.push(i);
                travelled = 0.0;
            }
            moving = false;
            continue;
        }
        moving = true;
        travelled += 0.5 * (s.d_mm[0] + s.d_mm[1]).abs();
        if travelled >= stretch_mm && s.position_mm.is_some() {
            ends.push(i);
            travelled = 0.0;
        }
    }
    ends
}

/// Fits `runs` (step 1-4 of the module docs). `held`: `Some((fit,
/// hold_gauge))` holds the gauge (`true`) or `C_R` (`false`) at `fit`'s
/// value; `fixed_std`: `Some((heading rad, position mm))` uses these closure
/// standard deviations instead of estimating them.
///
/// # Errors
/// [`Error::TooShort`] without any run that has two headings;
/// [`Error::Disagree`] when the estimator refuses the data.
pub fn fit_set(
    runs: &[PreparedRun],
    robot: &Robot,
    config: &ClosureConfig,
    held: Option<(Fit, bool)>,
    fixed_std: Option<(f64, Option<f64>)>,
) -> Result<SetFit> {
    let closures: Vec<(usize, Closure)> = runs
        .iter()
        .enumerate()
        .filter_map(|(i, r)| closure(r, robot).map(|c| (i, c)))
        .collect();
    if closures.is_empty() {
        return Err(Error::TooShort(
            "no run has a heading at two different times".into(),
        ));
    }
    let positioned: Vec<usize> = closures
        .iter()
        .filter(|(_, c)| c.positioned)
        .map(|(i, _)| *i)
        .collect();
    let use_positions = !positioned.is_empty();
    let (mut s_th, s_p) = fixed_std.unwrap_or((1e-2, Some(5.0)));
    let mut s_p_used = if use_positions {
        s_p.unwrap_or(5.0)
    } else {
        0.0
    };
    let mut fit = held.map_or(Fit::NOMINAL, |(f, _)| f);
    let mut legs = 0;
    let mut covariance = [0.0; 3];
    let mut rejected = 0;
    let iterations = if fixed_std.is_some() {
        1
    } else {
        config.iterations.max(1)
    };
    for _ in 0..iterations {
        let held_geometry = held.map(|(f, hold_gauge)| {
            #[allow(clippy::cast_possible_truncation)]
            let g = Geometry {
                c_r: f.c_r_relative() as f32,
                gauge_mm: (robot.gauge_mm / f.g) as f32,
            };
            (g, hold_gauge)
        });
        let (q0, info0, rej) = heading_closures(runs, robot, s_th, held_geometry)?;
        rejected = rej;
        let (g0, h0) = (q0[0], q0[1]);
        fit.g = g0;
        fit.h = h0;
        if use_positions {
            let (k, n) = chord_scale(runs, robot, &fit, config);
            fit.scale = k;
            legs = n;
            // Gauss–Newton on (g, h) with the heading information as prior.
            for _ in 0..10 {
                let w = 1.0 / (s_p_used * s_p_used);
                let mut hess = info0;
                let mut grad = [
                    info0[0] * (fit.g - g0) + info0[1] * (fit.h - h0),
                    info0[1] * (fit.g - g0) + info0[2] * (fit.h - h0),
                ];
                for &i in &positioned {
                    let Some(run) = runs.get(i) else { continue };
                    let Some(r) = position_residual(run, robot, &fit) else {
                        continue;
                    };
                    let j = residual_jacobian(run, robot, &fit, held);
                    // residual = gt − pred, d residual/dq = −J_pred = j.
                    for axis in 0..2 {
                        let (Some(&ja), Some(&ra)) = (j.get(axis), r.get(axis)) else {
                            continue;
                        };
                        hess[0] += w * ja[0] * ja[0];
                        hess[1] += w * ja[0] * ja[1];
                        hess[2] += w * ja[1] * ja[1];
                        grad[0] += w * ja[0] * ra;
                        grad[1] += w * ja[1] * ra;
                    }
                }
                let Some(inv) = inverse2(hess) else { break };
                let dg = -(inv[0] * grad[0] + inv[1] * grad[1]);
                let dh = -(inv[1] * grad[0] + inv[2] * grad[1]);
                fit.g += dg;
                fit.h += dh;
                covariance = inv;
                if dg.abs() < 1e-12 && dh.abs() < 1e-12 {
                    break;
                }
            }
        } else {
            covariance = inverse2(info0).unwrap_or([0.0; 3]);
        }
        if fixed_std.is_some() {
            break;
        }
        // Restricted ML of the two closure variances, from the residuals and
        // the leverages under the current covariance.
        let lev = |x: [f64; 2], w: f64| {
            w * (x[0] * x[0] * covariance[0]
                + 2.0 * x[0] * x[1] * covariance[1]
                + x[1] * x[1] * covariance[2])
        };
        let (mut ss, mut dof) = (0.0, 0.0);
        for (_, c) in &closures {
            let e = c.dtheta - (fit.g * c.a + fit.h * c.c);
            ss += e * e;
            dof += 1.0 - lev([c.a, c.c], 1.0 / (s_th * s_th)).min(1.0);
        }
        if dof > 0.5 {
            s_th = (ss / dof).sqrt().max(1e-5);
        }
        if use_positions {
            let (mut ss, mut dof) = (0.0, 0.0);
            for &i in &positioned {
                let Some(run) = runs.get(i) else { continue };
                let Some(r) = position_residual(run, robot, &fit) else {
                    continue;
                };
                let j = residual_jacobian(run, robot, &fit, held);
                ss += r[0] * r[0] + r[1] * r[1];
                dof += 2.0
                    - j.iter()
                        .map(|ja| lev(*ja, 1.0 / (s_p_used * s_p_used)))
                        .sum::<f64>()
                        .min(2.0);
            }
            if dof > 0.5 {
                s_p_used = (ss / dof).sqrt().max(0.1);
            }
        }
    }
    Ok(SetFit {
        g: fit.g,
        h: fit.h,
        scale: fit.scale,
        legs,
        heading_closure_std_rad: s_th,
        position_closure_std_mm: use_positions.then_some(s_p_used),
        covariance,
        rejected_closures: rejected,
    })
}

/// `d residual / d (g, h)` per axis, by central differences (a held
/// parameter's column is zero).
fn residual_jacobian(
    run: &PreparedRun,
    robot: &Robot,
    fit: &Fit,
    held: Option<(Fit, bool)>,
) -> [[f64; 2]; 2] {
    let step = 1e-6;
    let mut j = [[0.0; 2]; 2];
    for (col, free) in [
        (0, held.is_none_or(|(_, g)| !g)),
        (1, held.is_none_or(|(_, g)| g)),
    ] {
        if !free {
            continue;
        }
        let mut plus = *fit;
        let mut minus = *fit;
        if col == 0 {
            plus.g += step;
            minus.g -= step;
        } else {
            plus.h += step;
            minus.h -= step;
        }
        if let (Some(p), Some(m)) = (
            position_residual(run, robot, &plus),
            position_residual(run, robot, &minus),
        ) {
            for axis in 0..2 {
                j[axis][col] = (p[axis] - m[axis]) / (2.0 * step);
            }
        }
    }
    j
}
