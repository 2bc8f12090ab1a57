//! The calibration on real data: the three OptiOdom square sets vendored in
//! `tests/data/optiodom` (MIT licence, Sousa et al. 2022), judged by the
//! field's evaluation protocol against the published methods.

// The measures are indexed by their column in the published table.
#![allow(clippy::needless_range_loop)]

use std::path::PathBuf;
use std::sync::OnceLock;

use crosstrack_calibrate::calibration::prepare_log;
use crosstrack_calibrate::evaluation::{Evaluation, Odometry, evaluate};
use crosstrack_calibrate::published::{self, Published, SETS, TABLE};
use crosstrack_calibrate::{Calibration, Config, Error, Log, calibrate, optiodom};

fn set_dir(set: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/data/optiodom/diff/square")
        .join(set)
}

fn log(set: &str) -> Log {
    optiodom::read(&set_dir(set)).expect("the vendored set reads")
}

/// The three sets' logs and calibrations, computed once.
fn calibrated() -> &'static Vec<(Log, Calibration)> {
    static CELL: OnceLock<Vec<(Log, Calibration)>> = OnceLock::new();
    CELL.get_or_init(|| {
        SETS.iter()
            .map(|s| {
                let l = log(s);
                let c = calibrate(&l, &Config::default()).expect("the set calibrates");
                (l, c)
            })
            .collect()
    })
}

fn figures(e: &Evaluation) -> [f64; 4] {
    [
        e.max_final_position_error_mm,
        e.max_final_heading_error_deg,
        e.max_position_error_mm,
        e.max_heading_error_deg,
    ]
}

fn evaluate_on(set: &str, odometry: &Odometry) -> [f64; 4] {
    let l = log(set);
    let (runs, _) = prepare_log(&l, &Config::default().clean);
    figures(&evaluate(odometry, &runs, &l.robot).expect("the set has ground truth"))
}

fn odometry_m(d_r: f64, d_l: f64, b: f64) -> Odometry {
    Odometry {
        d_l_mm: d_l * 1e3,
        d_r_mm: d_r * 1e3,
        gauge_mm: b * 1e3,
    }
}

/// The README's uncalibrated figures of set 2042 to the digits it gives,
/// and every set's nominal evaluation is what `calibrate` reports as
/// `uncalibrated`.
#[test]
fn the_protocol_reproduces_the_published_uncalibrated_figures() {
    let got = evaluate_on(SETS[0], &odometry_m(0.084, 0.084, 0.200));
    for (g, want) in got.iter().zip([33.256, 3.302, 35.057, 4.660]) {
        assert!((g - want).abs() <= 0.0005, "{got:?}");
    }
    for (l, c) in calibrated() {
        let nominal = evaluate_on(
            l.source.rsplit('/').next().unwrap(),
            &Odometry::nominal(&l.robot),
        );
        let reported = figures(&c.evaluation.as_ref().unwrap().uncalibrated);
        assert_eq!(nominal.map(f64::to_bits), reported.map(f64::to_bits));
    }
}

/// Every published row, from its published parameters: the published
/// figure lies within the range the rounding of those parameters (to 1 µm)
/// allows, widened by the rounding of the figure itself.
#[test]
fn the_protocol_reproduces_the_published_methods_to_their_rounding() {
    for p in &TABLE {
        let mut lo = [f64::INFINITY; 4];
        let mut hi = [f64::NEG_INFINITY; 4];
        for corner in 0..8 {
            let s = |bit: u32| {
                if corner & (1 << bit) == 0 {
                    -0.5e-6
                } else {
                    0.5e-6
                }
            };
            let f = evaluate_on(
                p.set,
                &odometry_m(p.d_r_m + s(0), p.d_l_m + s(1), p.b_m + s(2)),
            );
            for k in 0..4 {
                lo[k] = lo[k].min(f[k]);
                hi[k] = hi[k].max(f[k]);
            }
        }
        for k in 0..4 {
            // Half a unit of the published figure's last digit.
            let half = if p.figures[k] >= 10.0 || k % 2 == 0 {
                0.005
            } else {
                0.0005
            };
            assert!(
                p.figures[k] >= lo[k] - half && p.figures[k] <= hi[k] + half,
                "{} {} measure {k}: published {} outside [{}, {}]",
                p.set,
                p.method,
                p.figures[k],
                lo[k],
                hi[k]
            );
        }
    }
}

/// On each set, the two "max final" figures are each within 1.2x of the best
/// published figure for that measure, and no published method is better on
/// both.
#[test]
fn calibrate_is_near_the_best_published_and_not_dominated() {
    for (l, c) in calibrated() {
        let set = l.source.rsplit('/').next().unwrap();
        let e = c.evaluation.as_ref().unwrap();
        let ours = [e.max_final_position_error_mm, e.max_final_heading_error_deg];
        let rows: Vec<&Published> = published::methods(set).collect();
        for k in 0..2 {
            let best = published::best(set, k);
            assert!(
                ours[k] <= 1.2 * best,
                "{set} measure {k}: {} vs best {best}",
                ours[k]
            );
        }
        for p in &rows {
            assert!(
                !(p.figures[0] < ours[0] && p.figures[1] < ours[1]),
                "{set}: {} is better on both ({:?} vs {ours:?})",
                p.method,
                &p.figures[..2]
            );
        }
    }
}

/// Calibrate on one set, evaluate on the other two (6 pairs): the mean max
/// final errors are within 1.15x of those of the published OptiOdom
/// parameters treated the same way (7.0 mm and 1.20 deg).
#[test]
fn cross_validation_is_within_1_15_of_optiodom() {
    let mut ours = [0.0; 2];
    let mut theirs = [0.0; 2];
    for (i, (_, c)) in calibrated().iter().enumerate() {
        let opti = published::methods(SETS[i])
            .find(|p| p.method == "OptiOdom")
            .unwrap();
        for (j, target) in SETS.iter().enumerate() {
            if i == j {
                continue;
            }
            let a = evaluate_on(target, &c.odometry());
            let b = evaluate_on(target, &opti.odometry());
            for k in 0..2 {
                ours[k] += a[k] / 6.0;
                theirs[k] += b[k] / 6.0;
            }
        }
    }
    assert!(
        (theirs[0] - 7.0).abs() < 0.05 && (theirs[1] - 1.20).abs() < 0.005,
        "{theirs:?}"
    );
    for k in 0..2 {
        assert!(
            ours[k] <= 1.15 * theirs[k],
            "measure {k}: {} vs {}",
            ours[k],
            theirs[k]
        );
    }
}

/// `C_R` agrees across the three sets (one robot, one evening) within twice
/// the reported standard deviation of each difference.
#[test]
fn c_r_agrees_across_the_sets() {
    let c = calibrated();
    for (i, (_, a)) in c.iter().enumerate() {
        for (_, b) in c.iter().skip(i + 1) {
            let s = a.c_r_std.hypot(b.c_r_std);
            assert!(
                (a.c_r - b.c_r).abs() <= 2.0 * s,
                "{} vs {} (std {s})",
                a.c_r,
                b.c_r
            );
        }
    }
}

/// The gauge relative to the mean diameter — what turns the robot per
/// wheel revolution, the part of the gauge the headings measure — agrees
/// across the sets within twice the reported standard deviation of each
/// difference. (The gauge in mm does not: see `docs/calibration.md`, the
/// measured mean diameter of set 2042 is 0.15 % larger.)
#[test]
fn the_gauge_per_mean_diameter_agrees_across_the_sets() {
    let c = calibrated();
    let ratio = |c: &Calibration| c.gauge_mm / c.mean_diameter_mm;
    for (i, (_, a)) in c.iter().enumerate() {
        for (_, b) in c.iter().skip(i + 1) {
            let s =
                (a.gauge_std_mm / a.mean_diameter_mm).hypot(b.gauge_std_mm / b.mean_diameter_mm);
            assert!(
                (ratio(a) - ratio(b)).abs() <= 2.0 * s,
                "{} vs {} (std {s})",
                ratio(a),
                ratio(b)
            );
        }
    }
}

/// The reported standard deviations against the scatter of independent
/// estimates, within a factor 1.5 either way: each run's `C_R` (from that
/// run alone) over the 18 runs, pooled; and the sets' `C_R` (each from six
/// runs, jackknife) over the three sets.
#[test]
fn reported_std_matches_the_scatter_between_runs() {
    let c = calibrated();
    let (mut z2, mut n) = (0.0, 0.0);
    for (_, cal) in c {
        for r in &cal.runs {
            z2 += ((r.c_r - cal.c_r) / r.c_r_std).powi(2);
            n += 1.0;
        }
    }
    let per_run = (z2 / (n - 3.0)).sqrt();
    assert!(
        (1.0 / 1.5..=1.5).contains(&per_run),
        "per-run scatter/std {per_run}"
    );
    let mean = c.iter().map(|(_, a)| a.c_r).sum::<f64>() / 3.0;
    let scatter = (c.iter().map(|(_, a)| (a.c_r - mean).powi(2)).sum::<f64>() / 2.0).sqrt();
    let reported = (c.iter().map(|(_, a)| a.c_r_std.powi(2)).sum::<f64>() / 3.0).sqrt();
    let ratio = scatter / reported;
    eprintln!("per-run scatter/std {per_run:.2}, set scatter/std {ratio:.2}");
    assert!(
        (1.0 / 1.5..=1.5).contains(&ratio),
        "set scatter/std {ratio}"
    );
}

/// Motion-capture dropouts and glitches are detected, excluded and counted,
/// and move the result by a small part of its standard deviation.
#[test]
fn dropouts_and_glitches_are_excluded_and_counted() {
    let (clean_log, clean) = &calibrated()[0];
    let mut l = clean_log.clone();
    let mut injected = (0, 0);
    for run in &mut l.runs {
        for (k, s) in run.samples.iter_mut().enumerate().skip(50) {
            if k % 97 == 0 {
                s.heading_rad = None;
                s.position_mm = None;
                injected.0 += 1;
            } else if k % 131 == 0 {
                s.heading_rad = s.heading_rad.map(|h| h + 0.5);
                s.position_mm = s.position_mm.map(|[x, y]| [x + 200.0, y]);
                injected.1 += 1;
            }
        }
    }
    let c = calibrate(&l, &Config::default()).unwrap();
    assert_eq!(c.rejected.count("heading_dropout"), injected.0);
    assert_eq!(c.rejected.count("position_dropout"), injected.0);
    assert_eq!(c.rejected.count("heading_glitch"), injected.1);
    assert_eq!(c.rejected.count("position_glitch"), injected.1);
    assert!(
        (c.c_r - clean.c_r).abs() < 0.3 * clean.c_r_std,
        "{} vs {}",
        c.c_r,
        clean.c_r
    );
    assert!((c.gauge_mm - clean.gauge_mm).abs() < 0.3 * clean.gauge_std_mm);
}

/// A heading source that wraps at ±π (a compass, an IMU's yaw) gives the
/// same calibration as the unwrapped one.
#[test]
fn a_wrapped_heading_gives_the_same_calibration() {
    let (clean_log, clean) = &calibrated()[1];
    let mut l = clean_log.clone();
    for run in &mut l.runs {
        for s in &mut run.samples {
            s.heading_rad = s.heading_rad.map(crosstrack_calibrate::clean::wrap_pi);
        }
    }
    let c = calibrate(&l, &Config::default()).unwrap();
    assert!((c.c_r - clean.c_r).abs() < 1e-9 && (c.gauge_mm - clean.gauge_mm).abs() < 1e-6);
}

/// Headings only (an IMU, no positions): `C_R` and the gauge at the nominal
/// mean diameter, the mean diameter not measured, and no protocol figures.
#[test]
fn headings_alone_calibrate_c_r_and_the_gauge() {
    let (clean_log, clean) = &calibrated()[0];
    let mut l = clean_log.clone();
    for run in &mut l.runs {
        for s in &mut run.samples {
            s.position_mm = None;
        }
    }
    let c = calibrate(&l, &Config::default()).unwrap();
    assert!(!c.mean_diameter_measured && c.evaluation.is_none());
    assert!((c.mean_diameter_mm - l.robot.mean_diameter_mm()).abs() < 1e-9);
    // The same robot: within the two results' uncertainties.
    assert!((c.c_r - clean.c_r).abs() < 2.0 * c.c_r_std.hypot(clean.c_r_std));
    let per_d = |c: &Calibration| c.gauge_mm / c.mean_diameter_mm;
    let s =
        (c.gauge_std_mm / c.mean_diameter_mm).hypot(clean.gauge_std_mm / clean.mean_diameter_mm);
    assert!((per_d(&c) - per_d(clean)).abs() < 2.0 * s);
}

/// What cannot be estimated is refused, naming why.
#[test]
fn what_cannot_be_estimated_is_refused() {
    let full = log(SETS[0]);
    // One run: too short.
    let mut one = full.clone();
    one.runs.truncate(1);
    assert!(matches!(
        calibrate(&one, &Config::default()),
        Err(Error::TooShort(_))
    ));
    // Only the first straight of each run (no turns): the gauge is not
    // observable.
    let mut straight = full.clone();
    for run in &mut straight.runs {
        run.samples.truncate(320);
    }
    match calibrate(&straight, &Config::default()) {
        Err(Error::NotObservable(why)) => assert!(why.contains("gauge"), "{why}"),
        other => panic!("{other:?}"),
    }
    // The heading's sign flipped: no plausible robot fits.
    let mut flipped = full;
    for run in &mut flipped.runs {
        for s in &mut run.samples {
            s.heading_rad = s.heading_rad.map(|h| -h);
            s.position_mm = s.position_mm.map(|[x, y]| [x, -y]);
        }
    }
    let r = calibrate(&flipped, &Config::default());
    assert!(matches!(r, Err(Error::Disagree(_))), "{r:?}");
}
