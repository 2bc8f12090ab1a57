//! The paper's experiments on the simulated plant, as data: the CLI turns
//! them into figures and a report.
//!
//! | experiment | paper | function |
//! |---|---|---|
//! | independent vs cross-coupled control at 100 mm/s | Fig. 5, 6 | [`speed_difference`] |
//! | `C_R` and orientation during identification | Fig. 10, 11 | [`identification`], [`cramer_rao_c_r`] |
//! | 10 runs of 4 m, hybrid vs cross-coupling only | Table 1 | [`table1`] |
//! | spread of the identified `C_R` over seeds | math.md §5 | [`efficiency`] |
//! | UMBmark (Borenstein & Feng 1996) | — | [`umbmark`] |
//! | Table 1 over seeds, against the true-`C_R` floor | Table 1 | [`table1_over_seeds`] |
//! | UMBmark over seeds | — | [`umbmark_over_seeds`] |
//! | robots the controller was not told about, over seeds | — | [`unseen`] |
//!
//! Every headline number is one draw of the plant's noise: [`seeded`] runs
//! an experiment for seeds `0..n` and summarises it by percentiles.

pub mod seeded;
mod unseen;

pub use unseen::{UnseenRow, unseen, unseen_plant, unseen_plant_by_wall};

use std::string::{String, ToString};
use std::vec::Vec;

use rayon::prelude::*;

use crosstrack_core::cross_coupling::Compensation;
use crosstrack_core::tracks::Tracks;
use crosstrack_executive::Control;

use crate::knowledge::Knowledge;
use crate::runner::{self, Outcome, RunError, Stack as _};
use crate::scenario::{Scenario, ScenarioError};
use seeded::{Moments, OverSeeds, Percentiles, over_seeds};

/// Fig. 5/6: one long straight run with independent proportional loops and
/// one with cross-coupling (`C_R = 1`), from the same seed.
///
/// # Errors
/// [`RunError`].
pub fn speed_difference(base: &Scenario, distance_mm: f32) -> Result<(Outcome, Outcome), RunError> {
    let with = |mode: &str| {
        let mut s = base.clone();
        s.drive.mode = mode.to_string();
        s.drive.c_r = None;
        s.drive.runs = 1;
        s.drive.distance_mm = distance_mm;
        runner::run(&s)
    };
    Ok((with("independent")?, with("cross_coupled")?))
}

/// Fig. 10/11: the identification run with the given identifier (`"mrac"` or
/// `"rls"`), followed by one straight run.
///
/// # Errors
/// [`RunError`].
pub fn identification(base: &Scenario, identifier: &str) -> Result<Outcome, RunError> {
    let mut s = base.clone();
    s.identify.identifier = identifier.to_string();
    s.drive.mode = "hybrid".to_string();
    s.drive.c_r = None;
    s.drive.runs = 1;
    runner::run(&s)
}

/// The Cramér–Rao bound on `std(C_R)` for the identification run of `s`,
/// one heading every `sample_s` seconds: `(time s, std)` pairs.
///
/// The heading is `θ_n = θ₀ + B_p·U_n + w_n + v_n` with `v` the sonar's
/// white noise (its 1-σ heading noise) and `w` the random walk of the slip
/// the encoders do not see, `walk_rad2_per_s` rad²/s (math.md §5a). The
/// model is linear Gaussian, so the Kalman filter of `(θ, B_p)` with an
/// uninformative prior gives the bound exactly (its covariance does not
/// depend on the data). The regressor is the exact `∫u dt` of the commanded
/// profile with the gauge the controller uses.
#[must_use]
pub fn cramer_rao_c_r(s: &Scenario, sample_s: f64, walk_rad2_per_s: f64) -> Vec<(f64, f64)> {
    let id = &s.identify;
    let (k_r, k_l) = (f64::from(s.plant.k_r), f64::from(s.plant.k_l));
    let gauge = f64::from(s.controller_gauge_mm().unwrap_or(s.plant.gauge_mm));
    let gain = f64::from(s.plant.nominal_radius_mm) * k_r / gauge;
    // u(t) = 2·v(t)·r·K_R/b with v = base + amplitude·sin(2πt/P).
    let w = std::f64::consts::TAU / f64::from(id.period_s);
    let u_integral = |t: f64| {
        2.0 * gain
            * (f64::from(id.base_mm_s) * t
                + f64::from(id.amplitude_mm_s) * (1.0 - (w * t).cos()) / w)
    };
    let r = f64::from(s.sonar.noise_deg).to_radians().powi(2);
    let kappa = k_r / k_l;
    // Covariance of (θ, B_p): a prior of 1 rad² and 1 (B_p is ~1e-3 and
    // known to ~1e-4: the prior's information is 1e-8 of the data's, while
    // a huge one would cancel catastrophically), then one heading per sample.
    let (mut p11, mut p12, mut p22) = (1.0_f64, 0.0_f64, 1.0_f64);
    let mut out = Vec::new();
    let (mut t, mut last_u, mut n) = (0.0, u_integral(0.0), 0_u32);
    while t <= f64::from(id.duration_s) + 1e-9 {
        let u = u_integral(t);
        let du = u - last_u;
        last_u = u;
        if n > 0 {
            // θ ← θ + B_p·ΔU, plus the walk over the sample.
            p11 += 2.0 * du * p12 + du * du * p22 + walk_rad2_per_s * sample_s;
            p12 += du * p22;
        }
        let s_inn = p11 + r;
        let (k1, k2) = (p11 / s_inn, p12 / s_inn);
        (p11, p12, p22) = (p11 - k1 * p11, p12 - k1 * p12, p22 - k2 * p12);
        n = n.saturating_add(1);
        if n >= 3 {
            // std(B_p), then dC_R/dB_p = (1 + κ) at C⁰ = 1, B_p ≈ 0.
            out.push((t, (1.0 + kappa) * p22.max(0.0).sqrt()));
        }
        t += sample_s;
    }
    out
}

/// The heading's random walk the bounds count, rad²/s: the level the plant's
/// default random load makes at the identification speed (`[identify]
/// rls_heading_diffusion`, whose default is documented as that level).
#[must_use]
pub fn walk(s: &Scenario) -> f64 {
    f64::from(s.identify.rls_heading_diffusion)
}

/// Table 1: 10 runs of 4 m with the identified `C_R` (hybrid) and with
/// cross-coupling only (`C_R = 1`).
///
/// # Errors
/// [`RunError`].
pub fn table1(base: &Scenario) -> Result<(Outcome, Outcome), RunError> {
    let [hybrid, cc] = table1_scenarios(base);
    Ok((runner::run(&hybrid)?, runner::run(&cc)?))
}

/// Table 1's two rows as scenarios: hybrid (identifying `C_R` with the
/// scenario's identifier) and cross-coupling only.
fn table1_scenarios(base: &Scenario) -> [Scenario; 2] {
    let mut hybrid = base.clone();
    hybrid.drive.mode = "hybrid".to_string();
    hybrid.drive.c_r = None;
    let mut cc = base.clone();
    cc.drive.mode = "cross_coupled".to_string();
    cc.drive.c_r = None;
    [hybrid, cc]
}

/// The floor under Table 1's hybrid row: the same plant and runs driven
/// with what a perfect identification would give, the true `C_R` at the
/// drive speed ([`crate::plant::PlantConfig::c_r_at`]) and the effective
/// gauge on the encoders' scale
/// ([`crate::plant::PlantConfig::encoder_gauge_mm`]). What is left is the
/// plant's slip noise, which no `C_R` corrects.
///
/// # Errors
/// [`ScenarioError`] for an invalid plant.
pub fn floor_scenario(base: &Scenario) -> Result<Scenario, ScenarioError> {
    let plant = base.plant_config()?;
    let mut s = base.clone();
    s.drive.mode = "hybrid".to_string();
    s.drive.c_r = Some(plant.c_r_at(s.drive.speed_mm_s));
    s.controller.gauge_mm = Some(plant.encoder_gauge_mm());
    Ok(s)
}

/// One Table 1 row of one seed: the worst of its runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Table1Row {
    /// The `C_R` the runs used.
    pub c_r_used: f64,
    /// Largest final position error over the runs, mm.
    pub position_mm: f64,
    /// Largest |contour (lateral) error| over the runs, mm.
    pub contour_mm: f64,
    /// Largest |orientation error| over the runs, degrees.
    pub orientation_deg: f64,
}

impl Table1Row {
    fn of(m: &crate::metrics::Metrics) -> Self {
        Self {
            c_r_used: m.c_r_used,
            position_mm: m.summary.max_final_position_error_mm,
            contour_mm: m.summary.max_abs_contour_error_mm,
            orientation_deg: m.summary.max_abs_orientation_error_deg,
        }
    }
}

/// Table 1 of one seed: the hybrid row, the cross-coupled row and the
/// floor ([`floor_scenario`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Table1Seed {
    /// Identified `C_R` (hybrid).
    pub hybrid: Table1Row,
    /// `C_R = 1`.
    pub cross_coupled: Table1Row,
    /// The true `C_R` and effective gauge.
    pub floor: Table1Row,
}

/// One Table 1 row over seeds.
#[derive(Debug, Clone, PartialEq)]
pub struct Table1RowOverSeeds {
    /// The `C_R` the runs used.
    pub c_r_used: OverSeeds,
    /// Worst final position error of the seed's runs, mm.
    pub position_mm: OverSeeds,
    /// Worst |contour error| of the seed's runs, mm.
    pub contour_mm: OverSeeds,
    /// Worst |orientation error| of the seed's runs, degrees.
    pub orientation_deg: OverSeeds,
}

impl Table1RowOverSeeds {
    fn of(seeds: &[Table1Seed], row: fn(&Table1Seed) -> Table1Row) -> Self {
        Self {
            c_r_used: OverSeeds::of(seeds, |s| row(s).c_r_used),
            position_mm: OverSeeds::of(seeds, |s| row(s).position_mm),
            contour_mm: OverSeeds::of(seeds, |s| row(s).contour_mm),
            orientation_deg: OverSeeds::of(seeds, |s| row(s).orientation_deg),
        }
    }
}

/// Table 1 over seeds `0..n`.
#[derive(Debug, Clone, PartialEq)]
pub struct Table1OverSeeds {
    /// Each seed's table, in seed order.
    pub seeds: Vec<Table1Seed>,
    /// The hybrid row (identified `C_R`).
    pub hybrid: Table1RowOverSeeds,
    /// The cross-coupled row (`C_R = 1`).
    pub cross_coupled: Table1RowOverSeeds,
    /// The floor: true `C_R` and effective gauge.
    pub floor: Table1RowOverSeeds,
}

impl Table1OverSeeds {
    /// `hybrid / floor` of a quantity's median and of its 90th percentile.
    #[must_use]
    pub fn over_floor(&self, quantity: fn(&Table1RowOverSeeds) -> &OverSeeds) -> (f64, f64) {
        let (h, f) = (
            quantity(&self.hybrid).percentiles,
            quantity(&self.floor).percentiles,
        );
        (h.median / f.median, h.p90 / f.p90)
    }
}

/// Table 1 ([`table1`]) for seeds `0..seeds` (the scenario's own seed is
/// replaced), with the floor ([`floor_scenario`]) of each seed, in
/// parallel. Calls `done` after each of the `3 × seeds` scenario runs.
///
/// # Errors
/// [`RunError`].
pub fn table1_over_seeds(
    base: &Scenario,
    seeds: u64,
    done: &(dyn Fn() + Sync),
) -> Result<Table1OverSeeds, RunError> {
    let [hybrid, cc] = table1_scenarios(base);
    let floor = floor_scenario(base)?;
    let per_seed = over_seeds(seeds, |seed| {
        let row = |s: &Scenario| {
            let mut s = s.clone();
            s.seed = seed;
            let m = runner::run_into(&s, &mut crate::metrics::Discard)?;
            done();
            Ok::<_, RunError>(Table1Row::of(&m))
        };
        Ok(Table1Seed {
            hybrid: row(&hybrid)?,
            cross_coupled: row(&cc)?,
            floor: row(&floor)?,
        })
    })?;
    Ok(Table1OverSeeds {
        hybrid: Table1RowOverSeeds::of(&per_seed, |s| s.hybrid),
        cross_coupled: Table1RowOverSeeds::of(&per_seed, |s| s.cross_coupled),
        floor: Table1RowOverSeeds::of(&per_seed, |s| s.floor),
        seeds: per_seed,
    })
}

/// One row of the identifier-efficiency study.
#[derive(Debug, Clone, PartialEq)]
pub struct EfficiencyRow {
    /// `"mrac"` or `"rls"`.
    pub identifier: String,
    /// Identification duration, s.
    pub duration_s: f64,
    /// Seeds that produced an estimate.
    pub seeds: usize,
    /// Mean identified `C_R`.
    pub mean: f64,
    /// Spread (standard deviation) of the identified `C_R` over seeds.
    pub spread: f64,
    /// Mean of the identifier's own reported std.
    pub reported: f64,
    /// The truth.
    pub c_r_true: f64,
    /// The Cramér–Rao bound for one heading per identification period.
    pub cramer_rao: f64,
}

/// The spread of the identified `C_R` over `seeds` seeds after each of
/// `durations` seconds, for both identifiers, against the Cramér–Rao bound.
/// The controller is given the effective gauge (`χ·b` on the encoders' scale,
/// [`crate::plant::PlantConfig::encoder_gauge_mm`]), so that the spread and
/// the mean measure the identifiers, not the skid-steering model error (see
/// [`bias`]). Runs in parallel.
///
/// # Errors
/// [`RunError`].
pub fn efficiency(
    base: &Scenario,
    seeds: u64,
    durations: &[f32],
) -> Result<Vec<EfficiencyRow>, RunError> {
    efficiency_with_progress(base, seeds, durations, &|| {})
}

/// [`efficiency`], calling `done` after each seed's identification run
/// (`2 × durations.len() × seeds` calls, from the worker threads).
///
/// # Errors
/// [`RunError`].
pub fn efficiency_with_progress(
    base: &Scenario,
    seeds: u64,
    durations: &[f32],
    done: &(dyn Fn() + Sync),
) -> Result<Vec<EfficiencyRow>, RunError> {
    let mut rows = Vec::new();
    let plant = base.plant_config()?;
    let c_r_true = f64::from(plant.c_r_true());
    let mut base = base.clone();
    base.controller.gauge_mm = Some(plant.encoder_gauge_mm());
    let base = &base;
    for identifier in ["mrac", "rls"] {
        for &duration in durations {
            let mut s = base.clone();
            s.identify.identifier = identifier.to_string();
            s.identify.duration_s = duration;
            let period = s.supervisor_config()?.identification_period.as_secs_f32();
            let estimates: Vec<(f64, f64)> = over_seeds(seeds, |seed| {
                let mut s = s.clone();
                s.seed = seed;
                let c = runner::identify_only(&s)?.1;
                done();
                Ok(c.map(|c| (f64::from(c.c_r()), c.c_r_std.map_or(f64::NAN, f64::from))))
            })?
            .into_iter()
            .flatten()
            .collect();
            let c_r = Moments::of(&estimates.iter().map(|e| e.0).collect::<Vec<_>>());
            // NaN when any estimate has no std of its own (too few batches).
            #[allow(clippy::cast_precision_loss)]
            let reported = estimates.iter().map(|e| e.1).sum::<f64>() / estimates.len() as f64;
            let bound = cramer_rao_c_r(&s, f64::from(period), walk(&s))
                .last()
                .map_or(f64::NAN, |p| p.1);
            rows.push(EfficiencyRow {
                identifier: identifier.to_string(),
                duration_s: f64::from(duration),
                seeds: c_r.n,
                mean: c_r.mean,
                spread: c_r.std,
                reported,
                c_r_true,
                cramer_rao: bound,
            });
        }
    }
    Ok(rows)
}

/// One row of the bias study: what the mean identified `C_R` is when the
/// controller's model is the paper's, or corrected.
#[derive(Debug, Clone, PartialEq)]
pub struct BiasRow {
    /// `"reference"` (the paper's Eq. 8 input from the commands) or `"measured"`.
    pub model_input: String,
    /// The gauge the controller believes, mm.
    pub gauge_mm: f32,
    /// Seeds.
    pub seeds: usize,
    /// Mean identified `C_R` (RLS).
    pub mean: f64,
    /// Standard error of that mean.
    pub mean_se: f64,
    /// Spread (sample standard deviation) of the identified `C_R` over seeds.
    pub spread: f64,
    /// Median and 10th/90th percentiles of the identified `C_R` over seeds.
    pub percentiles: Percentiles,
    /// The truth.
    pub c_r_true: f64,
}

/// The mean identified `C_R` (RLS, `duration_s`) for the paper's model input
/// and ours, with the nominal and the effective gauge (`χ·b` on the
/// encoders' scale, [`crate::plant::PlantConfig::encoder_gauge_mm`]).
///
/// # Errors
/// [`RunError`].
pub fn bias(base: &Scenario, seeds: u64, duration_s: f32) -> Result<Vec<BiasRow>, RunError> {
    bias_with_progress(base, seeds, duration_s, &|| {})
}

/// [`bias`], calling `done` after each seed's identification run
/// (`4 × seeds` calls, from the worker threads).
///
/// # Errors
/// [`RunError`].
pub fn bias_with_progress(
    base: &Scenario,
    seeds: u64,
    duration_s: f32,
    done: &(dyn Fn() + Sync),
) -> Result<Vec<BiasRow>, RunError> {
    let plant = base.plant_config()?;
    let (nominal, effective) = (plant.gauge_mm, plant.encoder_gauge_mm());
    let mut rows = Vec::new();
    for model_input in ["reference", "measured"] {
        for gauge_mm in [nominal, effective] {
            let mut s = base.clone();
            s.identify.identifier = "rls".to_string();
            s.identify.duration_s = duration_s;
            s.identify.model_input = model_input.to_string();
            s.controller.gauge_mm = Some(gauge_mm);
            let estimates = over_seeds(seeds, |seed| {
                let mut s = s.clone();
                s.seed = seed;
                let c = runner::identify_only(&s)?.1;
                done();
                Ok(c.map_or(f64::NAN, |c| f64::from(c.c_r())))
            })?;
            let m = Moments::of(&estimates);
            rows.push(BiasRow {
                model_input: model_input.to_string(),
                gauge_mm,
                seeds: m.n,
                mean: m.mean,
                mean_se: m.se(),
                spread: m.std,
                percentiles: Percentiles::of(&estimates),
                c_r_true: f64::from(plant.c_r_true()),
            });
        }
    }
    Ok(rows)
}

/// Where a `C_R` for UMBmark comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CrSource {
    /// `C_R = 1`: cross-coupling only.
    Unity,
    /// Identified online along the wall first (the hybrid controller).
    Identified,
    /// The plant's true `c_r_true` (ideal offline calibration).
    True,
}

/// UMBmark for one diameter ratio and one `C_R` source.
#[derive(Debug, Clone, PartialEq)]
pub struct UmbmarkResult {
    /// Injected ratio `r_R/r_L`.
    pub ratio: f64,
    /// Where `C_R` came from.
    pub source: CrSource,
    /// The `C_R` used.
    pub c_r: f64,
    /// Return-position errors (x, y), mm, of the clockwise runs.
    pub cw: Vec<(f64, f64)>,
    /// Return-position errors (x, y), mm, of the counter-clockwise runs.
    pub ccw: Vec<(f64, f64)>,
    /// `E_max,syst = max(r_cg,cw, r_cg,ccw)`, mm: the larger distance of the
    /// two clusters' centres of gravity from the start.
    pub e_max_syst_mm: f64,
}

/// UMBmark (Borenstein & Feng 1996) in simulation: a `side_mm` square driven
/// `runs` times clockwise and `runs` times counter-clockwise on odometry
/// (straight legs by the encoders, spot turns by the odometry heading), for
/// the given injected ratio and `C_R` source.
///
/// The ratio is injected with the mean radius at its nominal value, and the
/// controller knows the *effective* gauge `χ·b` of the terrain (for odometry
/// and identification): the benchmark isolates the systematic error of
/// unequal radii (Borenstein's type A), which is what `C_R` corrects; the
/// scale and gauge errors (type B) are assumed calibrated, as Borenstein's
/// procedure does.
///
/// # Errors
/// [`RunError`].
pub fn umbmark(
    base: &Scenario,
    ratio: f64,
    source: CrSource,
    side_mm: f32,
    runs: u32,
) -> Result<UmbmarkResult, RunError> {
    let mut s = base.clone();
    // Borenstein's E_d = D_R/D_L with the mean diameter at its nominal value:
    // the scale error is a separate calibration.
    let r = f64::from(s.plant.nominal_radius_mm);
    #[allow(clippy::cast_possible_truncation)]
    {
        s.plant.r_l_mm = (2.0 * r / (1.0 + ratio)) as f32;
        s.plant.r_r_mm = (2.0 * r * ratio / (1.0 + ratio)) as f32;
    }
    // The gauge error (type B) is assumed calibrated: the controller knows
    // the effective gauge (χ·b on the encoders' scale), for odometry and
    // for identification alike.
    let plant = s.plant_config()?;
    s.controller.gauge_mm = Some(plant.encoder_gauge_mm());
    let c_r = match source {
        CrSource::Unity => 1.0,
        CrSource::True => f64::from(s.plant_config()?.c_r_true()),
        CrSource::Identified => runner::identify_only(&s)?
            .1
            .map_or(1.0, |c| f64::from(c.c_r())),
    };
    let know = runner::knowledge(&s)?;
    let one = |clockwise: bool, run: u32| square_run(&s, &know, c_r, clockwise, run, side_mm);
    let cw = (0..runs)
        .into_par_iter()
        .map(|r| one(true, r))
        .collect::<Result<Vec<_>, _>>()?;
    let ccw = (0..runs)
        .into_par_iter()
        .map(|r| one(false, r))
        .collect::<Result<Vec<_>, _>>()?;
    let centre = |v: &[(f64, f64)]| {
        #[allow(clippy::cast_precision_loss)]
        let n = v.len().max(1) as f64;
        let (x, y) = v.iter().fold((0.0, 0.0), |a, p| (a.0 + p.0, a.1 + p.1));
        (x / n).hypot(y / n)
    };
    Ok(UmbmarkResult {
        ratio,
        source,
        c_r,
        e_max_syst_mm: centre(&cw).max(centre(&ccw)),
        cw,
        ccw,
    })
}

/// UMBmark of one diameter ratio over seeds: `E_max,syst` for each `C_R`
/// source, seed by seed.
#[derive(Debug, Clone, PartialEq)]
pub struct UmbmarkOverSeeds {
    /// Injected ratio `r_R/r_L`.
    pub ratio: f64,
    /// `E_max,syst` with `C_R = 1`, mm.
    pub unity: OverSeeds,
    /// `E_max,syst` with the `C_R` identified online, mm.
    pub identified: OverSeeds,
    /// `E_max,syst` with the true `C_R`, mm.
    pub truth: OverSeeds,
    /// The identified `C_R`.
    pub c_r_identified: OverSeeds,
    /// The reduction factor `unity / identified` of each seed.
    pub reduction: OverSeeds,
}

/// [`umbmark`] for each of `ratios` and each [`CrSource`], for seeds
/// `0..seeds` (the scenario's own seed is replaced), in parallel over
/// seeds. Calls `done` after each of the `3 × ratios.len() × seeds`
/// benchmarks.
///
/// # Errors
/// [`RunError`].
pub fn umbmark_over_seeds(
    base: &Scenario,
    ratios: &[f64],
    side_mm: f32,
    runs: u32,
    seeds: u64,
    done: &(dyn Fn() + Sync),
) -> Result<Vec<UmbmarkOverSeeds>, RunError> {
    // Per seed, per ratio: (unity, identified, true, identified C_R).
    let per_seed = over_seeds(seeds, |seed| {
        let mut s = base.clone();
        s.seed = seed;
        ratios
            .iter()
            .map(|&ratio| {
                let one = |source| {
                    let u = umbmark(&s, ratio, source, side_mm, runs)?;
                    done();
                    Ok::<_, RunError>(u)
                };
                let (unity, identified, truth) = (
                    one(CrSource::Unity)?,
                    one(CrSource::Identified)?,
                    one(CrSource::True)?,
                );
                Ok([
                    unity.e_max_syst_mm,
                    identified.e_max_syst_mm,
                    truth.e_max_syst_mm,
                    identified.c_r,
                ])
            })
            .collect::<Result<Vec<_>, RunError>>()
    })?;
    Ok(ratios
        .iter()
        .enumerate()
        .map(|(i, &ratio)| {
            let column = |k: usize| {
                OverSeeds::of(&per_seed, |seed| {
                    seed.get(i)
                        .and_then(|r| r.get(k))
                        .copied()
                        .unwrap_or(f64::NAN)
                })
            };
            let (unity, identified) = (column(0), column(1));
            let reduction = OverSeeds::new(
                unity
                    .values
                    .iter()
                    .zip(&identified.values)
                    .map(|(u, id)| u / id)
                    .collect(),
            );
            UmbmarkOverSeeds {
                ratio,
                truth: column(2),
                c_r_identified: column(3),
                unity,
                identified,
                reduction,
            }
        })
        .collect())
}

/// One UMBmark square; returns the true return-position error (x, y), mm.
fn square_run(
    s: &Scenario,
    know: &Knowledge,
    c_r: f64,
    clockwise: bool,
    run: u32,
    side_mm: f32,
) -> Result<(f64, f64), RunError> {
    let config = s.plant_config()?;
    let seed = runner::run_seed(
        s.seed ^ 0x5155_4152_4500,
        // A seed offset: wrapping (like the hashing it feeds) cannot panic
        // and is exact for the few runs an experiment makes.
        run.wrapping_add(if clockwise { 0 } else { 1000 }),
    );
    let stack = runner::Functional::new(config, seed)?;
    #[allow(clippy::cast_possible_truncation)]
    let comp =
        Compensation::with_c_r(c_r as f32).map_err(|e| RunError::Executive(e.to_string()))?;
    let effective_gauge = know.model.gauge_mm;
    let mut exec = runner::executive_with(
        s,
        &stack,
        Control::Hybrid(runner::supervisor(s, know, Some(comp))?),
        effective_gauge,
        s.drive.accel_mm_s2,
        seed,
    )?;
    let mut clock = runner::Clock::start(s, seed, stack.truth()?.at)?;
    let speed = f64::from(s.drive.speed_mm_s);
    let half_gauge = 0.5 * f64::from(effective_gauge);
    let turn = if clockwise { -1.0_f64 } else { 1.0 };
    for _ in 0..4 {
        // A straight leg by the encoders.
        let start = f64::from(exec.odometer_mm());
        approach(
            &mut exec,
            &stack,
            &mut clock,
            Tracks::both(1.0),
            speed,
            |exec| f64::from(side_mm) - (f64::from(exec.odometer_mm()) - start),
        )?;
        // A spot turn by the odometry heading (remaining angle as track travel).
        let target = f64::from(exec.pose().theta_rad) + turn * core::f64::consts::FRAC_PI_2;
        #[allow(clippy::cast_possible_truncation)]
        let direction = Tracks::new(-turn as f32, turn as f32);
        approach(
            &mut exec,
            &stack,
            &mut clock,
            direction,
            0.5 * speed,
            |exec| turn * (target - f64::from(exec.pose().theta_rad)) * half_gauge,
        )?;
    }
    let end = stack.truth()?.pose;
    let _ = exec.stop();
    Ok((f64::from(end.x_mm), f64::from(end.y_mm)))
}

/// Moves along `direction` (a track-speed pattern) until `remaining(exec)`
/// — the track travel left, mm, as the odometry sees it — is used up. The
/// speed is proportional to what remains (gain 1/s, at most `max_mm_s`), so
/// the leg ends where the odometry says it should, at rest.
fn approach<'a>(
    exec: &mut runner::StackExecutive<'a, runner::Functional>,
    stack: &'a runner::Functional,
    clock: &mut runner::Clock,
    direction: Tracks<f32>,
    max_mm_s: f64,
    remaining: impl Fn(&runner::StackExecutive<'a, runner::Functional>) -> f64,
) -> Result<(), RunError> {
    const GAIN_PER_S: f64 = 1.0;
    const DONE_MM: f64 = 0.1;
    // `f64::clamp` below panics on a NaN or negative limit, which an
    // unvalidated scenario's `drive.speed_mm_s` could give: refuse it.
    if max_mm_s.is_nan() || max_mm_s < 0.0 {
        return Err(ScenarioError::Invalid {
            key: "drive.speed_mm_s",
            reason: format!("must be a positive number (got a limit of {max_mm_s} mm/s)"),
        }
        .into());
    }
    for _ in 0..100_000 {
        let left = remaining(exec);
        let speed = (GAIN_PER_S * left).clamp(-max_mm_s, max_mm_s);
        #[allow(clippy::cast_possible_truncation)]
        exec.set_target(clock.now, direction.scale(speed as f32))?;
        let report = exec.tick(clock.now)?;
        clock.advance(stack)?;
        if left.abs() < DONE_MM && report.measured_mm_s.max_abs() < 0.5 {
            return Ok(());
        }
    }
    Err(RunError::Executive(
        "a UMBmark leg did not finish".to_string(),
    ))
}
