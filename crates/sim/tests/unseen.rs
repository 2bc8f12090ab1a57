//! Robots the controller was not told about (`experiments::unseen`), on a
//! few seeds; the 100-seed statistics are the `unseen` example's.

use crosstrack_sim::experiments::{unseen, unseen_plant, unseen_plant_by_wall};
use crosstrack_sim::scenario::Scenario;

/// Each seed is a different plant inside the documented ranges, the draw
/// is reproducible, and the controller is told none of it.
#[test]
fn each_seed_draws_its_own_plant_within_the_ranges() {
    let base = Scenario::default();
    let (a, b) = (unseen_plant(&base, 1), unseen_plant(&base, 2));
    assert_eq!(a, unseen_plant(&base, 1));
    assert_ne!(a.plant, b.plant);
    for s in [&a, &b] {
        let p = &s.plant;
        let ratio = p.r_r_mm / p.r_l_mm;
        assert!((0.99..=1.01).contains(&ratio), "{ratio}");
        // The mean radius is the base's: only the ratio is unknown.
        assert!((0.5 * (p.r_l_mm + p.r_r_mm) - 146.219).abs() < 1e-3);
        let chi = p.icr_expansion.unwrap();
        assert!((1.0..=1.6).contains(&chi), "{chi}");
        assert!((0.08..=0.15).contains(&p.tau_l_s) && (0.08..=0.15).contains(&p.tau_r_s));
        assert_eq!(s.controller.gauge_mm, None);
        assert_eq!(s.identify.identifier, "joint");
        assert!(
            s.sonar.wall_radius_mm.abs() < f32::EPSILON,
            "a straight wall"
        );
    }
    // With a sag bound the wall curves, its sag over the outbound span
    // (20 mm/s for 60 s) within the bound.
    let curved = unseen_plant_by_wall(&base, 1, 2.0);
    let r = curved.sonar.wall_radius_mm;
    let sag = 1200.0_f32.powi(2) / (8.0 * r);
    assert!(r.abs() > 0.0 && sag.abs() <= 2.0, "R {r} mm, sag {sag} mm");
    assert_eq!(curved.plant, a.plant);
}

/// On three unseen plants the default (joint) identification converges,
/// `C_R` and the effective gauge are within 3.5 of their reported std of
/// the truth, and the hybrid runs' contour error is within what the
/// identification's uncertainty adds to the same plant driven with the
/// truth: `|δC_R|·d²/(2·χb)` over a `d` = 1 m run, 3.5σ of it, plus 2 mm
/// of slip noise between the two drives.
#[test]
fn unseen_plants_are_identified_without_bias() {
    let mut base = Scenario::default();
    base.drive.runs = 1;
    base.drive.distance_mm = 1000.0;
    let rows = unseen(&base, 3, 0.0, &|| {}).unwrap();
    for r in &rows {
        let (c_r, std) = r.c_r.expect("identified");
        assert!(r.converged_at_s.is_some(), "{r:?}");
        assert!((c_r - r.c_r_true).abs() < 3.5 * std, "{r:?}");
        let (gauge, g_std) = r.gauge_mm.unwrap();
        assert!((gauge - r.gauge_true_mm).abs() < 3.5 * g_std, "{r:?}");
        let allowance = 3.5 * std * 1000.0_f64.powi(2) / (2.0 * r.gauge_true_mm) + 2.0;
        assert!(r.contour_mm < r.contour_floor_mm + allowance, "{r:?}");
    }
}
