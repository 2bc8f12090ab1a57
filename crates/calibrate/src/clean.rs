//! From raw samples to what the estimator uses: time checked, headings
//! unwrapped, dropouts and glitches of the heading source and the positions
//! detected and excluded (and counted, by reason), stationary samples
//! marked.
//!
//! # Glitches
//!
//! Both the heading and the position are compared with nominal dead
//! reckoning from the encoders: the difference (*residual*) drifts slowly
//! with the systematic errors being calibrated, but a glitch of the
//! motion capture, the IMU or the compass jumps. A sample whose residual is
//! farther than the gate from the median residual of its neighbours (the
//! [`CleanConfig::window`] valid samples around it) is a glitch. The median
//! is not moved by the glitch itself, so an isolated spike, a burst shorter
//! than half the window, and the jump into and out of either are told apart
//! from real motion. Headings are unwrapped the same way: each residual is
//! taken to within `±π` of the previous one, so a heading source that wraps
//! at `±π` (a compass, a yaw angle) and the unwrapped one give the same
//! data.

use std::collections::BTreeMap;

use serde::Serialize;

use crate::log::{Robot, Run};

/// How samples are judged.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CleanConfig {
    /// A heading farther than this from its neighbours' median residual is a
    /// glitch, rad.
    pub heading_gate_rad: f64,
    /// A position farther than this from its neighbours' median residual is
    /// a glitch, mm.
    pub position_gate_mm: f64,
    /// Neighbours (valid samples, odd) the median is taken over.
    pub window: usize,
}

impl Default for CleanConfig {
    /// 5° and 30 mm gates over 9 samples.
    fn default() -> Self {
        Self {
            heading_gate_rad: 5f64.to_radians(),
            position_gate_mm: 30.0,
            window: 9,
        }
    }
}

/// One step of a prepared run: the encoder distances since the previous step
/// and what is known at its end.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    /// Time since the previous step, s.
    pub dt_s: f64,
    /// Left and right distances at the nominal diameters, mm.
    pub d_mm: [f64; 2],
    /// The heading, unwrapped, rad; `None` where missing or excluded.
    pub heading_rad: Option<f64>,
    /// The position, mm; `None` where missing or excluded.
    pub position_mm: Option<[f64; 2]>,
    /// Neither encoder moved in this step.
    pub stationary: bool,
}

/// A run ready for the estimator. Its first step carries the first pose
/// (distances zero).
#[derive(Debug, Clone, PartialEq)]
pub struct PreparedRun {
    /// The run's name.
    pub name: String,
    /// Its steps.
    pub steps: Vec<Step>,
}

/// Samples excluded, by reason (the keys of `calibration.json`'s
/// `rejected`).
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct Rejected(pub BTreeMap<&'static str, usize>);

impl Rejected {
    fn add(&mut self, reason: &'static str) {
        *self.0.entry(reason).or_insert(0) += 1;
    }

    /// All excluded samples.
    #[must_use]
    pub fn total(&self) -> usize {
        self.0.values().sum()
    }

    /// How many were excluded for `reason`.
    #[must_use]
    pub fn count(&self, reason: &str) -> usize {
        self.0.get(reason).copied().unwrap_or(0)
    }

    /// Adds another run's counts.
    pub fn merge(&mut self, other: &Self) {
        for (k, v) in &other.0 {
            *self.0.entry(k).or_insert(0) += v;
        }
    }
}

/// Prepares one run. Excluded samples are counted in `rejected` under
/// `time_not_increasing` (the sample is dropped; its ticks carry to the
/// next), `heading_dropout`, `heading_glitch`, `position_dropout`
/// (positions missing in a log that has them) and `position_glitch`.
#[must_use]
pub fn prepare(
    run: &Run,
    robot: &Robot,
    config: &CleanConfig,
    rejected: &mut Rejected,
) -> PreparedRun {
    let has_positions = run.samples.iter().any(|s| s.position_mm.is_some());
    let mut steps: Vec<Step> = Vec::with_capacity(run.samples.len());
    let mut carry = [0.0, 0.0];
    let mut last_t: Option<f64> = None;
    let mut raw_headings = Vec::with_capacity(run.samples.len());
    for s in &run.samples {
        let [dl, dr] = robot.distances_mm(s.ticks_left, s.ticks_right);
        let (dl, dr) = (dl + carry[0], dr + carry[1]);
        if last_t.is_some_and(|t| s.t_s <= t) || !s.t_s.is_finite() {
            rejected.add("time_not_increasing");
            carry = [dl, dr];
            continue;
        }
        carry = [0.0, 0.0];
        let dt = last_t.map_or(0.0, |t| s.t_s - t);
        last_t = Some(s.t_s);
        let first = steps.is_empty();
        let d = if first { [0.0, 0.0] } else { [dl, dr] };
        if s.heading_rad.is_none() {
            rejected.add("heading_dropout");
        }
        if has_positions && s.position_mm.is_none() {
            rejected.add("position_dropout");
        }
        raw_headings.push(s.heading_rad);
        steps.push(Step {
            dt_s: dt,
            d_mm: d,
            heading_rad: None,
            position_mm: s.position_mm,
            stationary: !first && dl == 0.0 && dr == 0.0,
        });
    }
    // Nominal dead reckoning, the reference the residuals are taken against.
    let mut enc = Vec::with_capacity(steps.len());
    let (mut th, mut x, mut y) = (0.0, 0.0, 0.0);
    let b = robot.gauge_mm;
    for st in &steps {
        let [dl, dr] = st.d_mm;
        let (ds, dth) = (0.5 * (dl + dr), (dr - dl) / b);
        x += ds * (th + 0.5 * dth).cos();
        y += ds * (th + 0.5 * dth).sin();
        th += dth;
        enc.push((x, y, th));
    }
    // Headings: unwrapped residuals, then the median test.
    let mut residual: Vec<Option<f64>> = Vec::with_capacity(steps.len());
    let mut prev: Option<f64> = None;
    for (h, &(_, _, e)) in raw_headings.iter().zip(&enc) {
        residual.push(h.map(|h| {
            let r = h - e;
            let r = match prev {
                Some(p) => p + wrap_pi(r - p),
                None => r,
            };
            prev = Some(r);
            r
        }));
    }
    let glitch = outliers(&residual, config.window, config.heading_gate_rad, |a, b| {
        (a - b).abs()
    });
    for (i, st) in steps.iter_mut().enumerate() {
        let e = enc.get(i).map_or(0.0, |v| v.2);
        match (
            residual.get(i).copied().flatten(),
            glitch.get(i).copied().unwrap_or(false),
        ) {
            (Some(r), false) => st.heading_rad = Some(r + e),
            (Some(_), true) => rejected.add("heading_glitch"),
            (None, _) => {}
        }
    }
    // Positions: residual vectors against nominal dead reckoning, rotated
    // into the first pose's frame by the first heading.
    if has_positions {
        let first = steps.iter().find_map(|s| s.position_mm.zip(s.heading_rad));
        if let Some(([x0, y0], th0)) = first {
            let (c, s) = (th0.cos(), th0.sin());
            let res: Vec<Option<[f64; 2]>> = steps
                .iter()
                .zip(&enc)
                .map(|(st, &(ex, ey, _))| {
                    st.position_mm
                        .map(|[px, py]| [px - (x0 + c * ex - s * ey), py - (y0 + s * ex + c * ey)])
                })
                .collect();
            let bad = outliers(&res, config.window, config.position_gate_mm, |a, b| {
                (a[0] - b[0]).hypot(a[1] - b[1])
            });
            for (st, bad) in steps.iter_mut().zip(bad) {
                if bad && st.position_mm.is_some() {
                    st.position_mm = None;
                    rejected.add("position_glitch");
                }
            }
        }
    }
    PreparedRun {
        name: run.name.clone(),
        steps,
    }
}

/// `a` wrapped to `(−π, π]`.
#[must_use]
pub fn wrap_pi(a: f64) -> f64 {
    let w = a.rem_euclid(std::f64::consts::TAU);
    if w > std::f64::consts::PI {
        w - std::f64::consts::TAU
    } else {
        w
    }
}

/// For each present value, whether it is farther than `gate` (by `dist`)
/// from the component-wise median of the `window` present values centred on
/// it.
fn outliers<T: Copy + Median>(
    values: &[Option<T>],
    window: usize,
    gate: f64,
    dist: impl Fn(T, T) -> f64,
) -> Vec<bool> {
    let present: Vec<(usize, T)> = values
        .iter()
        .enumerate()
        .filter_map(|(i, v)| v.map(|v| (i, v)))
        .collect();
    let half = window.max(3) / 2;
    let mut out = vec![false; values.len()];
    for (k, &(i, v)) in present.iter().enumerate() {
        let lo = k.saturating_sub(half);
        let hi = (k + half + 1).min(present.len());
        let Some(neighbours) = present.get(lo..hi) else {
            continue;
        };
        let m = T::median(neighbours.iter().map(|p| p.1));
        if let Some(slot) = out.get_mut(i) {
            *slot = dist(v, m) > gate;
        }
    }
    out
}

/// A component-wise median.
trait Median: Sized {
    fn median(values: impl Iterator<Item = Self>) -> Self;
}

fn median_of(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    match (v.get(n / 2), n.checked_sub(1).and_then(|m| v.get(m / 2))) {
        (Some(a), Some(b)) => 0.5 * (a + b),
        _ => f64::NAN,
    }
}

impl Median for f64 {
    fn median(values: impl Iterator<Item = Self>) -> Self {
        median_of(values.collect())
    }
}

impl Median for [f64; 2] {
    fn median(values: impl Iterator<Item = Self>) -> Self {
        let (xs, ys): (Vec<f64>, Vec<f64>) = values.map(|[x, y]| (x, y)).unzip();
        [median_of(xs), median_of(ys)]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::log::Sample;

    fn robot() -> Robot {
        Robot {
            ticks_per_rev: 1000.0,
            diameter_left_mm: 100.0,
            diameter_right_mm: 100.0,
            gauge_mm: 300.0,
        }
    }

    /// A spot turn at 0.2 rad per sample, headings wrapped to ±π, one spike.
    #[test]
    fn wrap_is_undone_and_a_spike_is_a_glitch() {
        let r = robot();
        // 0.2 rad of turn: d_R − d_L = 60 mm, each side 30 mm = 95.49 ticks.
        let ticks = 30.0 / (std::f64::consts::PI * 100.0 / 1000.0);
        let samples: Vec<Sample> = (0..60)
            .map(|k| {
                let th = 0.2 * f64::from(k);
                let spike = if k == 30 { 0.5 } else { 0.0 };
                Sample {
                    t_s: 0.1 * f64::from(k),
                    ticks_left: if k == 0 { 0.0 } else { -ticks },
                    ticks_right: if k == 0 { 0.0 } else { ticks },
                    heading_rad: Some(wrap_pi(th + spike)),
                    position_mm: None,
                }
            })
            .collect();
        let run = Run {
            name: "turn".into(),
            samples,
        };
        let mut rej = Rejected::default();
        let p = prepare(&run, &r, &CleanConfig::default(), &mut rej);
        assert_eq!(rej.count("heading_glitch"), 1);
        assert_eq!(rej.total(), 1);
        let last = p.steps.last().unwrap().heading_rad.unwrap();
        assert!((last - 0.2 * 59.0).abs() < 1e-9, "{last}");
        assert_eq!(p.steps.get(30).unwrap().heading_rad, None);
    }

    #[test]
    fn repeated_times_are_dropped_and_their_ticks_kept() {
        let r = robot();
        let s = |t: f64, ticks: f64| Sample {
            t_s: t,
            ticks_left: ticks,
            ticks_right: ticks,
            heading_rad: Some(0.0),
            position_mm: None,
        };
        let run = Run {
            name: "dup".into(),
            samples: vec![s(0.0, 0.0), s(0.1, 10.0), s(0.1, 5.0), s(0.2, 10.0)],
        };
        let mut rej = Rejected::default();
        let p = prepare(&run, &r, &CleanConfig::default(), &mut rej);
        assert_eq!(rej.count("time_not_increasing"), 1);
        let total: f64 = p.steps.iter().map(|s| s.d_mm[0]).sum();
        let expected = 25.0 * std::f64::consts::PI * 100.0 / 1000.0;
        assert!((total - expected).abs() < 1e-9);
        assert!(!p.steps.iter().any(|s| s.stationary));
    }
}
