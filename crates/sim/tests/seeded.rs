//! The experiments over seeds: each seed's value is the single run's with
//! that seed, and the floor is driven with the truth.

// Same seed, same simulation: the values are equal to the last bit.
#![allow(clippy::float_cmp)]

use std::sync::atomic::{AtomicU64, Ordering};

use crosstrack_sim::experiments::{self, Table1Row};
use crosstrack_sim::runner::Outcome;
use crosstrack_sim::scenario::Scenario;

/// The default scenario, shortened so that a debug build runs it in
/// seconds: 10 s of identification, two runs of 1 m.
fn short() -> Scenario {
    let mut s = Scenario::default();
    s.identify.duration_s = 10.0;
    s.drive.runs = 2;
    s.drive.distance_mm = 1000.0;
    s
}

fn row(o: &Outcome) -> Table1Row {
    let (m, s) = (&o.metrics, &o.metrics.summary);
    Table1Row {
        c_r_used: m.c_r_used,
        position_mm: s.max_final_position_error_mm,
        contour_mm: s.max_abs_contour_error_mm,
        orientation_deg: s.max_abs_orientation_error_deg,
    }
}

#[test]
fn table1_over_seeds_holds_the_single_run_at_its_seed() {
    let base = short();
    let seeds = base.seed + 2;
    let jobs = AtomicU64::new(0);
    let t = experiments::table1_over_seeds(&base, seeds, &|| {
        jobs.fetch_add(1, Ordering::Relaxed);
    })
    .unwrap();
    // Three scenario runs per seed: the progress count is exact.
    assert_eq!(jobs.load(Ordering::Relaxed), 3 * seeds);
    assert_eq!(t.seeds.len() as u64, seeds);

    let (hybrid, cc) = experiments::table1(&base).unwrap();
    let at = usize::try_from(base.seed).unwrap();
    assert_eq!(t.seeds[at].hybrid, row(&hybrid));
    assert_eq!(t.seeds[at].cross_coupled, row(&cc));
    assert_eq!(
        t.hybrid.position_mm.at(base.seed),
        Some(row(&hybrid).position_mm)
    );

    // The floor is driven with the true C_R at the drive speed, every seed.
    for seed in &t.seeds {
        assert_eq!(seed.floor.c_r_used, hybrid.metrics.c_r_true);
        assert_eq!(seed.cross_coupled.c_r_used, 1.0);
    }
    // Seeds are different draws of the plant's noise.
    assert_ne!(t.seeds[0].hybrid, t.seeds[1].hybrid);
    // The percentiles summarise the per-seed values they sit beside.
    let p = t.hybrid.position_mm.percentiles;
    let values = &t.hybrid.position_mm.values;
    let (lo, hi) = values.iter().fold((f64::INFINITY, 0.0_f64), |(lo, hi), v| {
        (lo.min(*v), hi.max(*v))
    });
    assert_eq!(p.n, values.len());
    assert!(lo <= p.p10 && p.p10 <= p.median && p.median <= p.p90 && p.p90 <= hi);
}
