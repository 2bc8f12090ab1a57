//! The Cramér–Rao bound of the identification run with white sonar noise
//! and the heading's random walk (math.md §5a).

use crosstrack_sim::experiments::cramer_rao_c_r;
use crosstrack_sim::scenario::Scenario;

/// The bound by its definition, `[J⁻¹]_BB` with `J = Xᵀ S⁻¹ X`, `X = [1 | U]`,
/// `S = σ²I + q·min(t_i, t_j)` (dense, f64, Cholesky): for the last time of
/// `times`.
fn dense_bound(times: &[f64], u: &[f64], r: f64, q: f64) -> f64 {
    let n = times.len();
    let t0 = times[0];
    let mut s = vec![vec![0.0; n]; n];
    for i in 0..n {
        for j in 0..n {
            s[i][j] = q * (times[i].min(times[j]) - t0) + if i == j { r } else { 0.0 };
        }
    }
    // Cholesky S = L·Lᵀ.
    let mut l = vec![vec![0.0; n]; n];
    for i in 0..n {
        for j in 0..=i {
            let sum: f64 = (0..j).map(|k| l[i][k] * l[j][k]).sum();
            l[i][j] = if i == j {
                (s[i][i] - sum).sqrt()
            } else {
                (s[i][j] - sum) / l[j][j]
            };
        }
    }
    // Whitened columns L⁻¹·1 and L⁻¹·U.
    let solve = |b: &[f64]| {
        let mut y = vec![0.0; n];
        for i in 0..n {
            let sum: f64 = (0..i).map(|k| l[i][k] * y[k]).sum();
            y[i] = (b[i] - sum) / l[i][i];
        }
        y
    };
    let (a, b) = (solve(&vec![1.0; n]), solve(u));
    let dot = |x: &[f64], y: &[f64]| x.iter().zip(y).map(|(p, q)| p * q).sum::<f64>();
    let (j11, j12, j22) = (dot(&a, &a), dot(&a, &b), dot(&b, &b));
    (j11 / (j11 * j22 - j12 * j12)).sqrt()
}

/// The Kalman recursion of `cramer_rao_c_r` equals the dense definition,
/// with and without the random walk, and at the paper's numbers gives
/// math.md §5a's 9.9e-4, 5.2e-4 and 3.2e-4 at 30, 60 and 120 s (one
/// heading per 500 ms, q = 1.1e-8 rad²/s, the effective gauge χ·b = 660 mm
/// the estimator is then given).
#[test]
fn the_bound_is_the_gls_covariance_with_both_noises() {
    let mut s = Scenario::default();
    s.identify.duration_s = 120.0;
    s.controller.gauge_mm = Some(660.0);
    let kappa = f64::from(s.plant.k_r / s.plant.k_l);
    let gain = f64::from(s.plant.nominal_radius_mm * s.plant.k_r) / 660.0;
    let w = std::f64::consts::TAU / f64::from(s.identify.period_s);
    let (base, amp) = (
        f64::from(s.identify.base_mm_s),
        f64::from(s.identify.amplitude_mm_s),
    );
    let r = f64::from(s.sonar.noise_deg).to_radians().powi(2);
    for q in [0.0, 1.1e-8] {
        let bound = cramer_rao_c_r(&s, 0.5, q);
        for &(t_end, published) in &[(30.0, 9.9e-4), (60.0, 5.2e-4), (120.0, 3.2e-4)] {
            let times: Vec<f64> = (0..)
                .map(|k| 0.5 * f64::from(k))
                .take_while(|t| *t <= t_end + 1e-9)
                .collect();
            let u: Vec<f64> = times
                .iter()
                .map(|&t| 2.0 * gain * (base * t + amp * (1.0 - (w * t).cos()) / w))
                .collect();
            let dense = (1.0 + kappa) * dense_bound(&times, &u, r, q);
            let recursive = bound.iter().find(|p| (p.0 - t_end).abs() < 1e-6).unwrap().1;
            assert!(
                (recursive / dense - 1.0).abs() < 1e-6,
                "q {q}, {t_end} s: {recursive} vs {dense}"
            );
            if q > 0.0 {
                assert!(
                    (recursive / published - 1.0).abs() < 0.05,
                    "{t_end} s: {recursive} vs math.md's {published}"
                );
            }
        }
    }
}
