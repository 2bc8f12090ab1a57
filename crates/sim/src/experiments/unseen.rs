//! Robots the controller was not told about: the identification and the
//! hybrid runs over many seeds, each seed a different plant.
//!
//! Each seed draws a plant ([`unseen_plant`]): the radius ratio
//! `r_R/r_L` uniform in [0.99, 1.01], the ICR expansion `χ` uniform in
//! [1.0, 1.6], each drive loop's `K` within ±5 % of the paper's mean and its
//! `τ` uniform in [0.08, 0.15] s; everything else is the base scenario's.
//! The controller knows what a user knows (the base scenario's defaults:
//! the nominal radii and gauge, drive gains fitted on an excitation run).
//! With a sag bound ([`unseen`]'s `max_sag_mm`), each seed's wall is also
//! curved: a constant curvature whose sag over the identification's
//! outbound span (`base_mm_s·duration_s`) is uniform in
//! `[−max_sag_mm, max_sag_mm]`.
//! Each seed is then driven twice, identically seeded: the base scenario's
//! hybrid (identification, then the runs with what it stored), and the
//! same plant driven with the truth (`C_R` at the run speed and the
//! effective gauge `χ·b` on the encoders' scale), the floor that the plant's
//! slip noise sets.

use std::vec::Vec;

use crosstrack_core::rand::Rng;

use super::seeded::over_seeds;
use crate::metrics::Discard;
use crate::runner::{self, RunError};
use crate::scenario::Scenario;

/// One seed's plant and what both drives made of it.
#[derive(Debug, Clone, PartialEq)]
pub struct UnseenRow {
    /// The seed (of the plant draw and of both drives).
    pub seed: u64,
    /// The plant's `r_R/r_L`.
    pub ratio: f64,
    /// The plant's ICR expansion `χ`.
    pub chi: f64,
    /// The truth the identification estimates: `C_R` at the identification
    /// speed.
    pub c_r_true: f64,
    /// The identified `C_R` and its reported std (`None`: nothing applied).
    pub c_r: Option<(f64, f64)>,
    /// The effective gauge on the encoders' scale, mm.
    pub gauge_true_mm: f64,
    /// The identified gauge and its std, mm (`None`: not identified).
    pub gauge_mm: Option<(f64, f64)>,
    /// When the supervisor declared convergence, s.
    pub converged_at_s: Option<f64>,
    /// The wall's radius, mm (0: straight).
    pub wall_radius_mm: f64,
    /// Whether the identification's wall check flagged the wall (nothing
    /// was then stored).
    pub wall_flagged: bool,
    /// Largest |contour error| of the hybrid runs, mm.
    pub contour_mm: f64,
    /// Largest |contour error| with the true `C_R` and gauge, mm.
    pub contour_floor_mm: f64,
    /// Largest final position error of the hybrid runs, mm.
    pub final_mm: f64,
    /// Largest final position error with the true `C_R` and gauge, mm.
    pub final_floor_mm: f64,
}

impl UnseenRow {
    /// `(C_R − truth)/std`, when something was identified.
    #[must_use]
    pub fn z(&self) -> Option<f64> {
        self.c_r.map(|(c, s)| (c - self.c_r_true) / s)
    }
}

/// The base scenario on seed `seed`'s unseen plant by a straight wall (see
/// the module docs).
#[must_use]
pub fn unseen_plant(base: &Scenario, seed: u64) -> Scenario {
    unseen_plant_by_wall(base, seed, 0.0)
}

/// [`unseen_plant`] by a wall of constant curvature whose sag over the
/// identification's outbound span is uniform in `[−max_sag_mm, max_sag_mm]`
/// (mm; 0: straight).
#[must_use]
pub fn unseen_plant_by_wall(base: &Scenario, seed: u64, max_sag_mm: f32) -> Scenario {
    // A stream of its own, so that the plant draw does not share numbers
    // with the simulation's own seeded noise.
    let mut rng = Rng::substream(seed, 0x0055_4e53_4545_4e00);
    let mut s = base.clone();
    s.seed = seed;
    let p = &mut s.plant;
    let mean_r = 0.5 * (p.r_l_mm + p.r_r_mm);
    let ratio = rng.uniform_in(0.99, 1.01);
    p.r_l_mm = 2.0 * mean_r / (1.0 + ratio);
    p.r_r_mm = p.r_l_mm * ratio;
    p.icr_expansion = Some(rng.uniform_in(1.0, 1.6));
    let k = 0.5 * (p.k_l + p.k_r);
    p.k_l = k * rng.uniform_in(0.95, 1.05);
    p.k_r = k * rng.uniform_in(0.95, 1.05);
    p.tau_l_s = rng.uniform_in(0.08, 0.15);
    p.tau_r_s = rng.uniform_in(0.08, 0.15);
    let sag = max_sag_mm * rng.uniform_in(-1.0, 1.0);
    let span = s.identify.base_mm_s * s.identify.duration_s;
    // Sag s over a chord c: R = c²/(8s); a sag below a micrometre is straight.
    s.sonar.wall_radius_mm = if sag.abs() > 1e-3 {
        span * span / (8.0 * sag)
    } else {
        0.0
    };
    s
}

/// Both drives of seeds `0..seeds` (in parallel) by walls of sag up to
/// `max_sag_mm` (mm; 0: straight walls), calling `done` after each seed.
///
/// # Errors
/// [`RunError`] of the first failed simulation.
pub fn unseen(
    base: &Scenario,
    seeds: u64,
    max_sag_mm: f32,
    done: &(dyn Fn() + Sync),
) -> Result<Vec<UnseenRow>, RunError> {
    over_seeds(seeds, |seed| {
        let r = unseen_row(base, seed, max_sag_mm);
        done();
        r
    })
}

fn unseen_row(base: &Scenario, seed: u64, max_sag_mm: f32) -> Result<UnseenRow, RunError> {
    let hybrid = unseen_plant_by_wall(base, seed, max_sag_mm);
    let plant = hybrid.plant_config()?;
    let floor = super::floor_scenario(&hybrid)?;
    let m = runner::run_into(&hybrid, &mut Discard)?;
    let f = runner::run_into(&floor, &mut Discard)?;
    let id = m.identification.as_ref();
    Ok(UnseenRow {
        seed,
        ratio: f64::from(plant.radius_mm.right / plant.radius_mm.left),
        chi: f64::from(plant.terrain.icr_expansion),
        c_r_true: f64::from(plant.c_r_at(hybrid.identify.base_mm_s)),
        c_r: m.c_r_identified.zip(m.c_r_identified_std),
        gauge_true_mm: f64::from(plant.encoder_gauge_mm()),
        gauge_mm: m.gauge_identified_mm.zip(m.gauge_identified_std_mm),
        converged_at_s: id.and_then(|i| i.converged_at_s),
        wall_radius_mm: f64::from(hybrid.sonar.wall_radius_mm),
        wall_flagged: m.wall_flagged,
        contour_mm: m.summary.max_abs_contour_error_mm,
        contour_floor_mm: f.summary.max_abs_contour_error_mm,
        final_mm: m.summary.max_final_position_error_mm,
        final_floor_mm: f.summary.max_final_position_error_mm,
    })
}
