//! `crosstrack paper`: the paper's experiments on the simulated plant,
//! their figures, and a report beside the paper's numbers.

use std::fmt::Write as _;
use std::fs;
use std::path::Path;

use crate::exit::Error;
use crate::output::Staging;
use crate::plot::{Chart, Series};
use crosstrack_sim::experiments::seeded::{OverSeeds, Percentiles};
use crosstrack_sim::experiments::{
    self, BiasRow, CrSource, EfficiencyRow, Table1OverSeeds, Table1RowOverSeeds, UmbmarkOverSeeds,
    UmbmarkResult,
};
use crosstrack_sim::metrics::{Phase, TraceRow};
use crosstrack_sim::runner::Outcome;
use crosstrack_sim::scenario::Scenario;

/// Options of the paper command.
pub(crate) struct Options {
    /// Seeds of every study over seeds (efficiency, bias, Table 1,
    /// UMBmark; at least 2: a spread needs two; 100 for the report's
    /// numbers).
    pub(crate) seeds: u64,
    /// Replace a non-empty output directory.
    pub(crate) force: bool,
    /// Show progress.
    pub(crate) progress: bool,
}

/// Everything the report needs.
struct Results {
    fig5: (Outcome, Outcome),
    mrac: Outcome,
    rls: Outcome,
    cr_band: Vec<(f64, f64)>,
    /// The bound over the efficiency study's longest identification.
    cr_efficiency: Vec<(f64, f64)>,
    table1: (Outcome, Outcome),
    table1_seeds: Table1OverSeeds,
    efficiency: Vec<EfficiencyRow>,
    bias: Vec<BiasRow>,
    umbmark: Vec<UmbmarkResult>,
    umbmark_seeds: Vec<UmbmarkOverSeeds>,
    /// The scenario's own seed: the single runs'.
    seed: u64,
}

/// The identification times of the efficiency study, s.
const EFFICIENCY_S: [f32; 3] = [30.0, 60.0, 120.0];

/// UMBmark's injected diameter ratios `r_R/r_L`.
const UMBMARK_RATIOS: [f64; 3] = [1.001, 1.003, 1.01];

/// UMBmark's `C_R` sources, in the order of its single-run results.
const UMBMARK_SOURCES: [CrSource; 3] = [CrSource::Unity, CrSource::Identified, CrSource::True];

/// UMBmark's square side, mm, and runs each way.
const UMBMARK_SIDE_MM: f32 = 4000.0;
const UMBMARK_RUNS: u32 = 5;

/// Scenario runs per seed of each study over seeds: efficiency (both
/// identifiers, each duration), bias (2 model inputs × 2 gauges), Table 1
/// (hybrid, cross-coupled, floor), UMBmark (each ratio and source).
const JOBS_PER_SEED: u64 =
    2 * EFFICIENCY_S.len() as u64 + 4 + 3 + (UMBMARK_RATIOS.len() * UMBMARK_SOURCES.len()) as u64;

/// Runs every experiment and writes figures and `report.md` into `out`.
///
/// Progress counts simulated jobs: the single runs of the figures and
/// tables, then each seed of the efficiency and bias studies.
///
/// # Errors
/// Status 2 for too few seeds or an `--out` that is taken or not
/// writable (before anything runs); status 1 for a failed experiment or
/// write (nothing is left half-written in `out`).
pub(crate) fn paper(out: &Path, options: &Options) -> Result<(), Error> {
    if options.seeds < 2 {
        return Err(Error::input(format!(
            "--seeds {}: the studies over seeds need at least 2 seeds for a spread (the report uses 100)",
            options.seeds
        )));
    }
    let staging = Staging::new(out, options.force)?;
    let base = Scenario::default();
    let singles = 2 + 2 + 2 + (UMBMARK_RATIOS.len() * UMBMARK_SOURCES.len()) as u64;
    let seeded = options.seeds.saturating_mul(JOBS_PER_SEED);
    let bar = crate::progress::bar(options.progress, singles + seeded, "jobs", "paper");
    let step = |msg: &'static str, jobs: u64| {
        bar.set_message(msg);
        bar.inc(jobs);
        log::info!("{msg}");
    };
    step("Fig. 5/6: independent vs cross-coupled", 0);
    let fig5 = experiments::speed_difference(&base, 6000.0)?;
    step("Fig. 10/11: identification runs", 2);
    let mrac = experiments::identification(&base, "mrac")?;
    let rls = experiments::identification(&base, "rls")?;
    let period = f64::from(
        base.supervisor_config()
            .map_err(Error::input)?
            .identification_period
            .as_secs_f32(),
    );
    let cr_band = experiments::cramer_rao_c_r(&base, period, experiments::walk(&base));
    let mut longest = base.clone();
    longest.identify.duration_s = EFFICIENCY_S.iter().copied().fold(0.0, f32::max);
    // The efficiency study hands the identifiers the effective gauge: its
    // bound uses it too.
    longest.controller.gauge_mm = Some(
        base.plant_config()
            .map_err(Error::input)?
            .encoder_gauge_mm(),
    );
    let cr_efficiency = experiments::cramer_rao_c_r(&longest, period, experiments::walk(&longest));
    step("Table 1: 10 runs of 4 m", 2);
    let table1 = experiments::table1(&base)?;
    step("Table 1 over seeds, and its floor", 2);
    let table1_seeds = experiments::table1_over_seeds(&base, options.seeds, &|| bar.inc(1))?;
    step("identifier efficiency over seeds", 0);
    let efficiency =
        experiments::efficiency_with_progress(&base, options.seeds, &EFFICIENCY_S, &|| bar.inc(1))?;
    step("bias of the paper's model", 0);
    let bias = experiments::bias_with_progress(&base, options.seeds, 60.0, &|| bar.inc(1))?;
    step("UMBmark", 0);
    let mut umbmark = Vec::new();
    for ratio in UMBMARK_RATIOS {
        for source in UMBMARK_SOURCES {
            umbmark.push(experiments::umbmark(
                &base,
                ratio,
                source,
                UMBMARK_SIDE_MM,
                UMBMARK_RUNS,
            )?);
            bar.inc(1);
        }
    }
    step("UMBmark over seeds", 0);
    let umbmark_seeds = experiments::umbmark_over_seeds(
        &base,
        &UMBMARK_RATIOS,
        UMBMARK_SIDE_MM,
        UMBMARK_RUNS,
        options.seeds,
        &|| bar.inc(1),
    )?;
    step("figures and report", 0);
    let results = Results {
        fig5,
        mrac,
        rls,
        cr_band,
        cr_efficiency,
        table1,
        table1_seeds,
        efficiency,
        bias,
        umbmark,
        umbmark_seeds,
        seed: base.seed,
    };
    figures(&results, staging.path()).map_err(Error::failed)?;
    let report = report(&results, options);
    let write = |name: &str, text: String| {
        let path = staging.path().join(name);
        fs::write(&path, text).map_err(|e| Error::failed(format!("{}: {e}", path.display())))
    };
    write("report.md", report)?;
    write("results.json", results_json(&results))?;
    staging.commit()?;
    bar.finish_and_clear();
    Ok(())
}

fn drive_rows(o: &Outcome) -> Vec<&TraceRow> {
    o.trace
        .iter()
        .filter(|r| r.phase == Phase::Drive && r.run == 0)
        .collect()
}

fn identify_rows(o: &Outcome) -> Vec<&TraceRow> {
    o.trace
        .iter()
        .filter(|r| r.phase == Phase::Identify)
        .collect()
}

fn line<'a>(label: &'a str, color: usize, points: Vec<(f64, f64)>) -> Series<'a> {
    Series {
        label,
        points,
        color,
        dashed: false,
    }
}

fn dashed<'a>(label: &'a str, color: usize, points: Vec<(f64, f64)>) -> Series<'a> {
    Series {
        label,
        points,
        color,
        dashed: true,
    }
}

/// `∫(v_R − v_L) dt` from the encoders: the tracks' position difference.
fn position_difference(rows: &[&TraceRow]) -> Vec<(f64, f64)> {
    let mut acc = 0.0;
    let mut last_t = rows.first().map_or(0.0, |r| r.t_s);
    rows.iter()
        .map(|r| {
            acc += f64::from(r.meas_r_mm_s - r.meas_l_mm_s) * (r.t_s - last_t);
            last_t = r.t_s;
            (r.t_s, acc)
        })
        .collect()
}

fn figures(r: &Results, dir: &Path) -> Result<(), String> {
    let (ind, cc) = (drive_rows(&r.fig5.0), drive_rows(&r.fig5.1));
    let diff = |rows: &[&TraceRow]| {
        rows.iter()
            .map(|r| (r.t_s, f64::from(r.meas_r_mm_s - r.meas_l_mm_s)))
            .collect()
    };
    Chart {
        title: "Fig. 5: track speed difference at 100 mm/s (encoders)",
        x_label: "time [s]",
        y_label: "v_R − v_L [mm/s]",
        bands: vec![],
        series: vec![
            line("(a) proportional", 1, diff(&ind)),
            line("(b) cross-coupling", 0, diff(&cc)),
        ],
    }
    .save(&dir.join("fig5_speed_difference"))?;
    Chart {
        title: "Fig. 6: track position difference (encoders)",
        x_label: "time [s]",
        y_label: "∫(v_R − v_L) dt [mm]",
        bands: vec![],
        series: vec![
            line("(a) proportional", 1, position_difference(&ind)),
            line("(b) cross-coupling", 0, position_difference(&cc)),
        ],
    }
    .save(&dir.join("fig6_position_error"))?;
    let lateral = |rows: &[&TraceRow]| {
        rows.iter()
            .map(|r| (r.t_s, f64::from(r.contour_mm)))
            .collect()
    };
    Chart {
        title: "Fig. 6 (ground truth): lateral error, C_R = 1",
        x_label: "time [s]",
        y_label: "contour error [mm]",
        bands: vec![],
        series: vec![
            line("(a) proportional", 1, lateral(&ind)),
            line("(b) cross-coupling", 0, lateral(&cc)),
        ],
    }
    .save(&dir.join("fig6_lateral_error"))?;

    let (m, l) = (identify_rows(&r.mrac), identify_rows(&r.rls));
    let truth = r.mrac.metrics.c_r_true;
    let t_end = m.last().map_or(60.0, |r| r.t_s);
    let pick = |rows: &[&TraceRow], f: fn(&TraceRow) -> f32| -> Vec<(f64, f64)> {
        rows.iter().map(|r| (r.t_s, f64::from(f(r)))).collect()
    };
    let band = |sign: f64| {
        r.cr_band
            .iter()
            .filter(|p| p.0 >= 2.0)
            .map(|&(t, s)| (t, truth + sign * s))
            .collect()
    };
    Chart {
        title: "Fig. 10: C_R during the identification run",
        x_label: "time [s]",
        y_label: "C_R",
        bands: vec![],
        series: vec![
            line("MRAC B_s (instantaneous)", 2, pick(&m, |r| r.c_r_instant)),
            line("MRAC estimate (average)", 0, pick(&m, |r| r.c_r_estimate)),
            line("RLS estimate", 3, pick(&l, |r| r.c_r_estimate)),
            dashed("true C_R", 1, vec![(0.0, truth), (t_end, truth)]),
            dashed("±1σ Cramér–Rao", 5, band(1.0)),
            dashed("", 5, band(-1.0)),
        ],
    }
    .save(&dir.join("fig10_c_r"))?;
    Chart {
        title: "Fig. 11: orientation error during the identification run",
        x_label: "time [s]",
        y_label: "heading relative to the wall [deg]",
        bands: vec![],
        series: vec![
            line("true", 1, pick(&m, |r| r.heading_deg)),
            line("sonar estimate", 0, pick(&m, |r| r.sonar_heading_deg)),
        ],
    }
    .save(&dir.join("fig11_orientation"))?;

    let mut spread = Vec::new();
    for id in ["mrac", "rls"] {
        let pts = r
            .efficiency
            .iter()
            .filter(|e| e.identifier == id)
            .map(|e| (e.duration_s, e.spread))
            .collect();
        spread.push(line(
            if id == "mrac" {
                "MRAC spread"
            } else {
                "RLS spread"
            },
            if id == "mrac" { 0 } else { 3 },
            pts,
        ));
    }
    spread.push(dashed(
        "Cramér–Rao bound",
        1,
        r.cr_efficiency
            .iter()
            .filter(|p| p.0 >= 20.0)
            .copied()
            .collect(),
    ));
    Chart {
        title: "Identifier efficiency: spread of the identified C_R over seeds",
        x_label: "identification time [s]",
        y_label: "std(C_R)",
        series: spread,
        bands: vec![],
    }
    .save(&dir.join("efficiency"))?;
    Ok(())
}

fn fmt_run_table(out: &mut String, name: &str, o: &Outcome, paper: &str) {
    let s = &o.metrics.summary;
    let _ = writeln!(
        out,
        "| {name} | {:.5} | {:.1} mm | {:.1} mm | {:.2}° | {paper} |",
        o.metrics.c_r_used,
        s.max_final_position_error_mm,
        s.max_abs_contour_error_mm,
        s.max_abs_orientation_error_deg
    );
}

fn report(r: &Results, options: &Options) -> String {
    let mut out = String::new();
    let w = &mut out;
    let _ = writeln!(w, "# The paper's experiments on the simulated ANDROS\n");
    let _ = writeln!(
        w,
        "Generated by `crosstrack paper` ({} seeds for every study over seeds). Every number below comes from this run; the \
         paper's values are quoted beside them. See `docs/reproduction.md` for the discussion.\n",
        options.seeds
    );
    let (ind, cc) = (&r.fig5.0.metrics, &r.fig5.1.metrics);
    let _ = writeln!(
        w,
        "## Fig. 5 and 6: independent proportional vs cross-coupled control (100 mm/s, 6 m)\n"
    );
    table_head(
        w,
        "| controller | mean v_R − v_L (encoders) | final lateral error | paper |",
    );
    for (name, m, paper) in [
        (
            "independent proportional",
            ind,
            "non-zero mean, unbounded position error",
        ),
        (
            "cross-coupling (C_R = 1)",
            cc,
            "zero mean, near-zero position error",
        ),
    ] {
        let run = m.runs.first();
        let _ = writeln!(
            w,
            "| {name} | {:+.3} mm/s | {:+.1} mm | {paper} |",
            run.map_or(f64::NAN, |r| r.mean_track_speed_difference_mm_s),
            run.map_or(f64::NAN, |r| r.final_contour_error_mm),
        );
    }
    let _ = writeln!(
        w,
        "\n![Fig. 5](fig5_speed_difference.png)\n![Fig. 6](fig6_position_error.png)\n![lateral](fig6_lateral_error.png)\n"
    );

    let _ = writeln!(
        w,
        "## Fig. 10 and 11: identification along the wall (60 s)\n"
    );
    table_head(
        w,
        "| identifier | identified C_R | its std | true C_R | converged at | paper |",
    );
    for (name, o) in [("MRAC (normalised gain)", &r.mrac), ("RLS", &r.rls)] {
        let m = &o.metrics;
        let _ = writeln!(
            w,
            "| {name} | {} | {} | {:.5} | {} | 1.003 |",
            m.c_r_identified
                .map_or("—".to_string(), |c| format!("{c:.5}")),
            m.c_r_identified_std
                .map_or("—".to_string(), |c| format!("{c:.5}")),
            m.c_r_true,
            m.identification
                .as_ref()
                .and_then(|i| i.converged_at_s)
                .map_or("not within 60 s".to_string(), |t| format!("{t:.1} s")),
        );
    }
    if let Some(i) = &r.mrac.metrics.identification {
        let _ = writeln!(
            w,
            "\nOrientation error during the MRAC run: max {:.3}°, mean |·| after 10 s {:.3}° (paper: bounded, mean → 0 after 1 s).",
            i.max_abs_orientation_error_deg, i.mean_abs_orientation_error_deg
        );
    }
    let _ = writeln!(
        w,
        "\n![Fig. 10](fig10_c_r.png)\n![Fig. 11](fig11_orientation.png)\n"
    );

    let _ = writeln!(w, "## Table 1: 10 runs of 4 m\n");
    table_head(
        w,
        "| control | C_R | max position error | max lateral error | max orientation error | paper |",
    );
    fmt_run_table(w, "hybrid (identified C_R)", &r.table1.0, "< 1.3 cm, < 1°");
    fmt_run_table(w, "cross-coupling only", &r.table1.1, "< 6.7 cm, < 3.2°");
    table1_over_seeds(w, r, options);

    let _ = writeln!(w, "\n## Identifier efficiency ({} seeds)\n", options.seeds);
    table_head(
        w,
        "| identifier | time | mean C_R | spread | reported std | Cramér–Rao | spread / bound |",
    );
    for e in &r.efficiency {
        let _ = writeln!(
            w,
            "| {} | {:.0} s | {:.5} | {:.2e} | {} | {:.2e} | {:.2} |",
            e.identifier,
            e.duration_s,
            e.mean,
            e.spread,
            if e.reported.is_finite() {
                format!("{:.2e}", e.reported)
            } else {
                "— (< 2 batches)".to_string()
            },
            e.cramer_rao,
            e.spread / e.cramer_rao
        );
    }
    let _ = writeln!(
        w,
        "\nWith the effective gauge known (χ·b on the encoders' scale, χ·b/(1 − i)); drive gains fitted on an \
         excitation run. The Cramér–Rao bound counts the sonar's white heading noise and the heading's \
         random walk from the terrain's random load (1e-8 rad²/s, `[identify] rls_heading_diffusion`; math.md §5a), \
         which no estimator can average away.\n"
    );
    let _ = writeln!(w, "![efficiency](efficiency.png)\n");
    let _ = writeln!(
        w,
        "## Bias of the paper's orientation model (RLS, 60 s, {} seeds)\n",
        options.seeds
    );
    table_head(
        w,
        "| model input u | gauge the controller believes | mean C_R ± s.e. | true C_R | bias | spread | median [p10, p90] |",
    );
    for b in &r.bias {
        let p = &b.percentiles;
        let _ = writeln!(
            w,
            "| {} | {:.0} mm | {:.5} ± {:.5} | {:.5} | {:+.1e} | {:.1e} | {:.5} [{:.5}, {:.5}] |",
            if b.model_input == "reference" {
                "commands (paper's Eq. 8)"
            } else {
                "measured speeds"
            },
            b.gauge_mm,
            b.mean,
            b.mean_se,
            b.c_r_true,
            b.mean - b.c_r_true,
            b.spread,
            p.median,
            p.p10,
            p.p90,
        );
    }
    let _ = writeln!(
        w,
        "\nThe spread and percentiles are of the single seeds' estimates: one identification lands that far from \
         the mean; the bias is the mean's, known to ± its standard error.\n"
    );

    let _ = writeln!(w, "## UMBmark (4 m square, 5 runs each way)\n");
    table_head(
        w,
        "| r_R/r_L | C_R = 1 | C_R identified online | C_R true | reduction (identified) |",
    );
    for chunk in r.umbmark.chunks(3) {
        if let [unity, identified, truth] = chunk {
            let _ = writeln!(
                w,
                "| {:.3} | {:.0} mm | {:.0} mm (C_R {:.5}) | {:.0} mm | {:.1}× |",
                unity.ratio,
                unity.e_max_syst_mm,
                identified.e_max_syst_mm,
                identified.c_r,
                truth.e_max_syst_mm,
                unity.e_max_syst_mm / identified.e_max_syst_mm
            );
        }
    }
    let _ = writeln!(
        w,
        "\nE_max,syst as defined by Borenstein & Feng (1996); they report at least a tenfold reduction from offline calibration. \
         The table above is one seed (seed {}); over seeds:\n",
        r.seed
    );
    umbmark_over_seeds(w, r, options);
    out
}

/// A markdown table's header row `columns` (`| a | b |`) and its rule.
fn table_head(w: &mut String, columns: &str) {
    let n = columns.matches('|').count().saturating_sub(1);
    let _ = writeln!(w, "{columns}\n|{}", "---|".repeat(n));
}

/// `median [p10, p90]` in `precision` decimals.
fn fmt_percentiles(p: &Percentiles, precision: usize) -> String {
    format!(
        "{:.precision$} [{:.precision$}, {:.precision$}]",
        p.median, p.p10, p.p90
    )
}

fn table1_over_seeds(w: &mut String, r: &Results, options: &Options) {
    let t = &r.table1_seeds;
    let _ = writeln!(
        w,
        "\n### Over {} seeds, against the floor\n\nEach seed's value is the worst of its 10 runs, as in the table \
         above. The floor is the same plant, seed and runs driven with the true C_R at the drive speed and the \
         effective gauge (χ·b on the encoders' scale): what a perfect identification would give.\n",
        options.seeds
    );
    table_head(
        w,
        &format!(
            "| control | quantity | single run (seed {}) | median [p10, p90] |",
            r.seed
        ),
    );
    let rows: [(&str, &Table1RowOverSeeds); 3] = [
        ("hybrid (identified C_R)", &t.hybrid),
        ("floor (true C_R and gauge)", &t.floor),
        ("cross-coupling only", &t.cross_coupled),
    ];
    for (name, row) in rows {
        let quantities: [(&str, &OverSeeds, &str, usize); 4] = [
            ("C_R", &row.c_r_used, "", 5),
            ("max position error", &row.position_mm, " mm", 1),
            ("max lateral error", &row.contour_mm, " mm", 1),
            ("max orientation error", &row.orientation_deg, "°", 2),
        ];
        for (quantity, d, unit, precision) in quantities {
            let _ = writeln!(
                w,
                "| {name} | {quantity} | {}{unit} | {}{unit} |",
                d.at(r.seed)
                    .map_or("—".to_string(), |v| format!("{v:.precision$}")),
                fmt_percentiles(&d.percentiles, precision),
            );
        }
    }
    let (pos_median, pos_p90) = t.over_floor(|row| &row.position_mm);
    let (lat_median, lat_p90) = t.over_floor(|row| &row.contour_mm);
    let _ = writeln!(
        w,
        "\nHybrid / floor: max position error {pos_median:.2}× at the median and {pos_p90:.2}× at the 90th \
         percentile; max lateral error {lat_median:.2}× and {lat_p90:.2}× (issue 10's target: 1.1× at both)."
    );
}

fn umbmark_over_seeds(w: &mut String, r: &Results, options: &Options) {
    table_head(
        w,
        "| r_R/r_L | seeds | C_R = 1 | C_R identified online | C_R true | identified C_R | reduction (identified) | seeds reaching 10× |",
    );
    for u in &r.umbmark_seeds {
        let _ = writeln!(
            w,
            "| {:.3} | {} | {} mm | {} mm | {} mm | {} | {}× | {:.0} % |",
            u.ratio,
            u.reduction.percentiles.n,
            fmt_percentiles(&u.unity.percentiles, 0),
            fmt_percentiles(&u.identified.percentiles, 0),
            fmt_percentiles(&u.truth.percentiles, 0),
            fmt_percentiles(&u.c_r_identified.percentiles, 5),
            fmt_percentiles(&u.reduction.percentiles, 1),
            100.0 * u.reduction.fraction_at_least(10.0),
        );
    }
    let _ = writeln!(
        w,
        "\nMedian [10th, 90th percentile] over {} seeds; the reduction is each seed's C_R = 1 error over its \
         identified-C_R error.",
        options.seeds
    );
}

fn results_json(r: &Results) -> String {
    let umb: Vec<_> = r
        .umbmark
        .iter()
        .map(|u| {
            serde_json::json!({
                "ratio": u.ratio, "source": format!("{:?}", u.source), "c_r": u.c_r,
                "e_max_syst_mm": u.e_max_syst_mm, "cw": u.cw, "ccw": u.ccw,
            })
        })
        .collect();
    let eff: Vec<_> = r
        .efficiency
        .iter()
        .map(|e| {
            serde_json::json!({
                "identifier": e.identifier, "duration_s": e.duration_s, "seeds": e.seeds, "mean": e.mean,
                "spread": e.spread, "reported": e.reported, "c_r_true": e.c_r_true, "cramer_rao": e.cramer_rao,
            })
        })
        .collect();
    let bias: Vec<_> = r
        .bias
        .iter()
        .map(|b| {
            serde_json::json!({
                "model_input": b.model_input, "gauge_mm": b.gauge_mm, "seeds": b.seeds,
                "mean": b.mean, "mean_se": b.mean_se, "c_r_true": b.c_r_true,
                "spread": b.spread, "percentiles": percentiles_json(&b.percentiles),
            })
        })
        .collect();
    let v = serde_json::json!({
        "fig5_independent": r.fig5.0.metrics, "fig5_cross_coupled": r.fig5.1.metrics,
        "fig10_mrac": r.mrac.metrics, "fig10_rls": r.rls.metrics,
        "table1_hybrid": r.table1.0.metrics, "table1_cross_coupled": r.table1.1.metrics,
        "efficiency": eff, "bias": bias, "umbmark": umb,
        "table1_over_seeds": table1_json(&r.table1_seeds),
        "umbmark_over_seeds": r.umbmark_seeds.iter().map(|u| serde_json::json!({
            "ratio": u.ratio, "e_max_syst_mm": {
                "unity": over_seeds_json(&u.unity), "identified": over_seeds_json(&u.identified),
                "true": over_seeds_json(&u.truth),
            },
            "c_r_identified": over_seeds_json(&u.c_r_identified),
            "reduction": over_seeds_json(&u.reduction),
            "fraction_reduction_at_least_10": u.reduction.fraction_at_least(10.0),
        })).collect::<Vec<_>>(),
    });
    serde_json::to_string_pretty(&v).unwrap_or_default() + "\n"
}

fn percentiles_json(p: &Percentiles) -> serde_json::Value {
    serde_json::json!({ "median": p.median, "p10": p.p10, "p90": p.p90, "n": p.n })
}

/// A quantity over seeds: `values` in seed order (seed 0 first) and their
/// percentiles.
fn over_seeds_json(d: &OverSeeds) -> serde_json::Value {
    serde_json::json!({ "values": d.values, "percentiles": percentiles_json(&d.percentiles) })
}

fn table1_json(t: &Table1OverSeeds) -> serde_json::Value {
    let row = |r: &Table1RowOverSeeds| {
        serde_json::json!({
            "c_r_used": over_seeds_json(&r.c_r_used),
            "max_final_position_error_mm": over_seeds_json(&r.position_mm),
            "max_abs_contour_error_mm": over_seeds_json(&r.contour_mm),
            "max_abs_orientation_error_deg": over_seeds_json(&r.orientation_deg),
        })
    };
    let ratio = |(median, p90): (f64, f64)| serde_json::json!({ "median": median, "p90": p90 });
    serde_json::json!({
        "seeds": t.seeds.len(),
        "hybrid": row(&t.hybrid), "cross_coupled": row(&t.cross_coupled), "floor": row(&t.floor),
        "hybrid_over_floor": {
            "max_final_position_error_mm": ratio(t.over_floor(|r| &r.position_mm)),
            "max_abs_contour_error_mm": ratio(t.over_floor(|r| &r.contour_mm)),
        },
    })
}
