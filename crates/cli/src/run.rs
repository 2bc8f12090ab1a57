//! `crosstrack run SCENARIO.toml --out DIR [--port DEVICE]`: one scenario,
//! its metrics, trace and plots — simulated in process, or with the robot
//! behind a serial bridge (`crosstrack emulate` on the other end).
//!
//! The job is checked before it runs (the scenario, the `--out`
//! directory, its cost against the limits of [`budget`]), the trace is
//! streamed to `trace.csv` as it is made, and the plots are drawn from
//! what the stream kept: the identification phase decimated to at most
//! 4 000 points, each straight run as a line (up to ten runs) or all runs
//! as percentile bands over the distance.

use std::fs;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use crosstrack_dg96::bridge::host::BridgeClient;
use crosstrack_sim::budget::{self, Estimate, Limits};
use crosstrack_sim::metrics::{Metrics, Phase, TraceRow};
use crosstrack_sim::runner::{run_bridged_into, run_into};
use crosstrack_sim::scenario::Scenario;

use crate::exit::Error;
use crate::output::Staging;
use crate::plot::{Band, Chart, MAX_LINES, Series};
use crate::progress;

/// Reads and validates a scenario file, then applies the command-line
/// overrides: a bad value is blamed on the file, a bad override on its flag.
///
/// # Errors
/// Status 2, with a message naming the file (or the flag) and the key.
pub(crate) fn load(path: &Path, seed: Option<u64>, runs: Option<u32>) -> Result<Scenario, Error> {
    let text =
        fs::read_to_string(path).map_err(|e| Error::input(format!("{}: {e}", path.display())))?;
    let mut scenario =
        Scenario::from_toml(&text).map_err(|e| Error::input(format!("{}: {e}", path.display())))?;
    if let Some(seed) = seed {
        scenario.seed = seed;
        scenario
            .validate()
            .map_err(|e| Error::input(format!("--seed {seed}: {e}")))?;
    }
    if let Some(runs) = runs {
        scenario.drive.runs = runs;
        scenario
            .validate()
            .map_err(|e| Error::input(format!("--runs {runs}: {e}")))?;
    }
    log::debug!("{}: scenario read and valid", path.display());
    Ok(scenario)
}

/// Where the robot is.
pub(crate) enum Robot<'a> {
    /// Simulated in this process, at the scenario's `[stack] level`.
    InProcess,
    /// Behind the serial bridge on this device, at this baud rate.
    Port(&'a str, u32),
}

/// What `run` writes and how far it may go.
pub(crate) struct Options<'a> {
    /// The robot.
    pub(crate) robot: Robot<'a>,
    /// The output directory.
    pub(crate) out: PathBuf,
    /// Replace a non-empty `out`.
    pub(crate) force: bool,
    /// Write `trace.csv`.
    pub(crate) trace: bool,
    /// Draw the plots.
    pub(crate) plots: bool,
    /// The job's limits.
    pub(crate) limits: Limits,
    /// Show a progress bar.
    pub(crate) progress: bool,
}

/// Identification series kept for the plots: time, encoder speeds,
/// headings, `C_R` estimate and instantaneous `C_R`.
type IdPoint = [f64; 7];

/// Most points of the identification plots.
const ID_POINTS: usize = 4000;
/// Most points of one run's line.
const RUN_POINTS: usize = 2000;
/// Distance bins of the summary plots.
const BINS: usize = budget::PLOT_BINS as usize;

/// What the plots need, kept from the streamed trace.
struct PlotData {
    id_every: usize,
    id_seen: usize,
    identify: Vec<IdPoint>,
    run_every: usize,
    run_seen: usize,
    /// Per run: `(x, contour, orientation, speed difference)` (as lines).
    lines: Vec<Vec<[f64; 4]>>,
    /// Per run and distance bin: the three signals' last value in the bin
    /// (summary bands).
    bins: Vec<Vec<[f32; 3]>>,
    bin_mm: f64,
    summary: bool,
}

impl PlotData {
    fn new(estimate: &Estimate, scenario: &Scenario, period_s: f64) -> Self {
        let runs = estimate.runs as usize;
        let summary = runs > MAX_LINES;
        let per = |s: f64, points: usize| ((s / period_s) as usize / points).max(1);
        Self {
            id_every: per(estimate.identify_s, ID_POINTS),
            id_seen: 0,
            identify: Vec::new(),
            run_every: per(estimate.run_s, RUN_POINTS),
            run_seen: 0,
            lines: if summary {
                Vec::new()
            } else {
                vec![Vec::new(); runs]
            },
            bins: if summary {
                vec![vec![[f32::NAN; 3]; BINS]; runs]
            } else {
                Vec::new()
            },
            bin_mm: 1.1 * f64::from(scenario.drive.distance_mm) / BINS as f64,
            summary,
        }
    }

    fn add(&mut self, r: &TraceRow) {
        match r.phase {
            Phase::Identify => {
                if self.id_seen.is_multiple_of(self.id_every) {
                    self.identify.push([
                        r.t_s,
                        f64::from(r.meas_l_mm_s),
                        f64::from(r.meas_r_mm_s),
                        f64::from(r.sonar_heading_deg),
                        f64::from(r.heading_deg),
                        f64::from(r.c_r_estimate),
                        f64::from(r.c_r_instant),
                    ]);
                }
                self.id_seen += 1;
            }
            Phase::Drive => {
                let run = r.run as usize;
                let values = [
                    r.contour_mm,
                    r.orientation_deg,
                    r.meas_r_mm_s - r.meas_l_mm_s,
                ];
                if self.summary {
                    let bin = ((f64::from(r.x_mm) / self.bin_mm).max(0.0) as usize).min(BINS - 1);
                    if let Some(b) = self.bins.get_mut(run).and_then(|b| b.get_mut(bin)) {
                        *b = values;
                    }
                } else if let Some(line) = self.lines.get_mut(run)
                    && self.run_seen.is_multiple_of(self.run_every)
                {
                    line.push([
                        f64::from(r.x_mm),
                        f64::from(values[0]),
                        f64::from(values[1]),
                        f64::from(values[2]),
                    ]);
                }
                self.run_seen += 1;
            }
        }
    }
}

/// The trace as it streams out of the runner: to `trace.csv`, to the
/// plots, and to the progress bar.
struct Sink {
    csv: Option<BufWriter<fs::File>>,
    error: Option<std::io::Error>,
    plots: Option<PlotData>,
    bar: indicatif::ProgressBar,
    period_s: f64,
    done_s: f64,
}

impl Extend<TraceRow> for Sink {
    fn extend<I: IntoIterator<Item = TraceRow>>(&mut self, rows: I) {
        for r in rows {
            if let (Some(w), None) = (&mut self.csv, &self.error)
                && let Err(e) = r.write_csv(w)
            {
                self.error = Some(e);
            }
            if let Some(p) = &mut self.plots {
                p.add(&r);
            }
            self.done_s += self.period_s;
        }
        self.bar.set_position(self.done_s as u64);
    }
}

/// Runs `scenario` and writes `metrics.json`, `trace.csv`, the scenario as
/// run (`scenario.toml`) and the plots into `options.out`, all or nothing.
///
/// # Errors
/// Status 2 before the job (a scenario that cannot run this way, an
/// `--out` that is taken or not writable, a job over its limits); status 1
/// for a run or a write that failed (nothing is left in `out`).
pub(crate) fn run_to(scenario: &Scenario, options: &Options<'_>) -> Result<Metrics, Error> {
    let estimate =
        Estimate::of_run(scenario, options.trace, options.plots).map_err(Error::input)?;
    log::info!(
        "job: {:.0} s of robot time, {:.0} control periods, trace {:.0} MB, memory {:.0} MB",
        estimate.robot_s,
        estimate.periods,
        estimate.trace_bytes / 1e6,
        estimate.memory_bytes / 1e6
    );
    estimate.check(&options.limits).map_err(Error::input)?;
    let out = &options.out;
    let staging = Staging::new(out, options.force)?;
    let io = |p: &Path, e: std::io::Error| Error::failed(format!("{}: {e}", p.display()));
    let csv_path = staging.path().join("trace.csv");
    let csv = if options.trace {
        let mut w = BufWriter::new(fs::File::create(&csv_path).map_err(|e| io(&csv_path, e))?);
        writeln!(w, "{}", TraceRow::HEADER).map_err(|e| io(&csv_path, e))?;
        Some(w)
    } else {
        None
    };
    let period_s = f64::from(
        scenario
            .supervisor_config()
            .map_err(Error::input)?
            .control_period
            .as_secs_f32(),
    );
    let message = match options.robot {
        Robot::InProcess => "simulating".to_string(),
        Robot::Port(port, _) => format!("over {port}"),
    };
    let mut sink = Sink {
        csv,
        error: None,
        plots: options
            .plots
            .then(|| PlotData::new(&estimate, scenario, period_s)),
        bar: progress::bar(
            options.progress,
            estimate.robot_s as u64,
            "robot s",
            &message,
        ),
        period_s,
        done_s: 0.0,
    };
    let metrics = match options.robot {
        Robot::InProcess => run_into(scenario, &mut sink)?,
        Robot::Port(port, baud) => {
            log::info!("opening {port} at {baud} Bd");
            let client = BridgeClient::open(port, baud)
                .map_err(|e| Error::input(format!("--port {port}: {e}")))?;
            run_bridged_into(scenario, client, &mut sink)?
        }
    };
    sink.bar.finish_and_clear();
    if let Some(e) = sink.error.take() {
        return Err(io(&csv_path, e));
    }
    if let Some(mut w) = sink.csv.take() {
        w.flush().map_err(|e| io(&csv_path, e))?;
    }
    let dir = staging.path();
    let metrics_path = dir.join("metrics.json");
    let json = serde_json::to_string_pretty(&metrics).map_err(Error::failed)?;
    fs::write(&metrics_path, json + "\n").map_err(|e| io(&metrics_path, e))?;
    let toml = dir.join("scenario.toml");
    fs::write(&toml, scenario.to_toml().map_err(Error::failed)?).map_err(|e| io(&toml, e))?;
    if let Some(p) = &sink.plots {
        log::info!("drawing the plots");
        plots(p, metrics.c_r_true, dir).map_err(Error::failed)?;
    }
    staging.commit()?;
    Ok(metrics)
}

fn id_series<'a>(p: &PlotData, label: &'a str, color: usize, i: usize) -> Series<'a> {
    Series {
        label,
        points: p.identify.iter().map(|r| (r[0], r[i])).collect(),
        color,
        dashed: false,
    }
}

/// The percentiles of finite `values` at `q` (0–1), by linear interpolation.
fn percentile(sorted: &[f32], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let pos = q * (sorted.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    let (a, b) = (f64::from(sorted[lo]), f64::from(sorted[hi]));
    a + (b - a) * (pos - lo as f64)
}

fn plots(p: &PlotData, c_r_true: f64, dir: &Path) -> Result<(), String> {
    if !p.identify.is_empty() {
        Chart {
            title: "Identification: track speeds (encoders, nominal radius)",
            x_label: "time [s]",
            y_label: "speed [mm/s]",
            series: vec![id_series(p, "left", 0, 1), id_series(p, "right", 1, 2)],
            bands: vec![],
        }
        .save(&dir.join("identify_speeds"))?;
        Chart {
            title: "Identification: heading relative to the wall",
            x_label: "time [s]",
            y_label: "heading [deg]",
            series: vec![
                id_series(p, "sonar estimate", 0, 3),
                id_series(p, "true", 1, 4),
            ],
            bands: vec![],
        }
        .save(&dir.join("identify_heading"))?;
        let (t0, t1) = (
            p.identify.first().map_or(0.0, |r| r[0]),
            p.identify.last().map_or(1.0, |r| r[0]),
        );
        Chart {
            title: "Identification: C_R",
            x_label: "time [s]",
            y_label: "C_R",
            series: vec![
                id_series(p, "estimate", 0, 5),
                id_series(p, "instantaneous", 2, 6),
                Series {
                    label: "true",
                    points: vec![(t0, c_r_true), (t1, c_r_true)],
                    color: 1,
                    dashed: true,
                },
            ],
            bands: vec![],
        }
        .save(&dir.join("identify_c_r"))?;
    }
    let runs = if p.summary {
        p.bins.len()
    } else {
        p.lines.len()
    };
    let labels: Vec<String> = (0..runs).map(|r| format!("run {r}")).collect();
    let all = format!("all {runs} runs (min–max)");
    for (i, (stem, title, y_label)) in [
        (
            "drive_contour",
            "Straight runs: contour (lateral) error",
            "contour error [mm]",
        ),
        (
            "drive_orientation",
            "Straight runs: orientation error",
            "orientation error [deg]",
        ),
        (
            "drive_speed_difference",
            "Straight runs: right minus left track speed (encoders)",
            "speed difference [mm/s]",
        ),
    ]
    .into_iter()
    .enumerate()
    {
        let (series, bands) = if p.summary {
            let mut lo_hi = Vec::new();
            let mut inner = Vec::new();
            let mut median = Vec::new();
            for bin in 0..BINS {
                let mut v: Vec<f32> = p
                    .bins
                    .iter()
                    .filter_map(|b| b.get(bin).map(|x| x[i]))
                    .filter(|x| x.is_finite())
                    .collect();
                if v.is_empty() {
                    continue;
                }
                v.sort_by(f32::total_cmp);
                let x = (bin as f64 + 0.5) * p.bin_mm;
                lo_hi.push((x, percentile(&v, 0.0), percentile(&v, 1.0)));
                inner.push((x, percentile(&v, 0.05), percentile(&v, 0.95)));
                median.push((x, percentile(&v, 0.5)));
            }
            (
                vec![Series {
                    label: "median",
                    points: median,
                    color: 0,
                    dashed: false,
                }],
                vec![
                    Band {
                        label: &all,
                        points: lo_hi,
                        color: 5,
                    },
                    Band {
                        label: "5–95 %",
                        points: inner,
                        color: 0,
                    },
                ],
            )
        } else {
            let series = p
                .lines
                .iter()
                .enumerate()
                .map(|(r, line)| Series {
                    label: labels.get(r).map_or("run", String::as_str),
                    points: line.iter().map(|x| (x[0], x[i + 1])).collect(),
                    color: r,
                    dashed: false,
                })
                .collect();
            (series, vec![])
        };
        Chart {
            title,
            x_label: "distance along the path [mm]",
            y_label,
            series,
            bands,
        }
        .save(&dir.join(stem))?;
    }
    Ok(())
}

/// The default output directory for a scenario file: `out/STEM`.
pub(crate) fn default_out(scenario: &Path) -> PathBuf {
    let stem = scenario
        .file_stem()
        .map_or_else(|| "run".into(), |s| s.to_string_lossy().into_owned());
    Path::new("out").join(stem)
}
