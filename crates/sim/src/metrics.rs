//! What a run measures: `metrics.json` and the per-period trace.
//!
//! The keys of [`Metrics`] and [`RunMetrics`] are a contract (scripts read
//! them): they are added to, never renamed.

use std::collections::BTreeMap;
use std::io::{self, Write};

use crosstrack_core::degraded::{Action, Fault, Monitor};
use std::string::String;
use std::vec::Vec;

use serde::Serialize;

/// `metrics.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Metrics {
    /// The compensation gain the plant calls for (`r_R/r_L` with the mean
    /// effect of slip) in the straight runs, at `drive.speed_mm_s`
    /// (`PlantConfig::c_r_at`; the same at every speed with force-only
    /// slip, the default).
    pub c_r_true: f64,
    /// The same at the identification's mean speed `identify.base_mm_s`:
    /// what an unbiased identification finds.
    pub c_r_true_identify: f64,
    /// The plant's effective gauge `χ·b`, mm (`PlantConfig::gauge_true_mm`;
    /// on the encoders' scale the heading sees `χ·b/(1 − i)`, with `i` the
    /// rolling-resistance slip: `PlantConfig::encoder_gauge_mm`).
    pub gauge_true_mm: f64,
    /// The plant's effective gauge on the encoders' scale, `χ·b/(1 − i)`,
    /// mm: what an estimator fed encoder increments finds
    /// (`PlantConfig::encoder_gauge_mm`).
    pub gauge_encoder_mm: f64,
    /// What the controller believed about the robot.
    pub controller_model: ControllerModel,
    /// The identified `C_R`, or `null` when nothing was identified.
    pub c_r_identified: Option<f64>,
    /// The identifier's own estimate of the spread of `c_r_identified`.
    pub c_r_identified_std: Option<f64>,
    /// The identified effective gauge, mm, when the identifier estimates
    /// it (`identifier = "joint"`); `null` otherwise.
    pub gauge_identified_mm: Option<f64>,
    /// Its standard deviation, mm.
    pub gauge_identified_std_mm: Option<f64>,
    /// Whether the identification's wall check flagged the wall as not
    /// straight enough for the accuracy asked (`false` also when there was
    /// no check: no identification, or an identifier of `B_p`);
    /// `identification.wall` has the detail. A flagged wall stores nothing.
    pub wall_flagged: bool,
    /// The `C_R` the straight runs used.
    pub c_r_used: f64,
    /// The identification phase, when there was one.
    pub identification: Option<IdentificationMetrics>,
    /// One entry per straight run.
    pub runs: Vec<RunMetrics>,
    /// Aggregates over the runs.
    pub summary: Summary,
    /// What `[faults]` injected, over every phase and run.
    pub faults: FaultMetrics,
}

/// `metrics.json`'s `controller_model` object: what the controller
/// believed about the robot (`crate::knowledge`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ControllerModel {
    /// `"fitted"` (on the excitation run) or `"plant"` (the truth).
    pub drive_gains: &'static str,
    /// Left drive-loop gain, rad/s per mm/s.
    pub k_l: f64,
    /// Right drive-loop gain, rad/s per mm/s.
    pub k_r: f64,
    /// Standard error of the fitted `k_l` (`null` for the plant's own).
    pub k_l_std: Option<f64>,
    /// Standard error of the fitted `k_r` (`null` for the plant's own).
    pub k_r_std: Option<f64>,
    /// Left drive-loop time constant, s.
    pub tau_l_s: f64,
    /// Right drive-loop time constant, s.
    pub tau_r_s: f64,
    /// Nominal sprocket radius, mm.
    pub nominal_radius_mm: f64,
    /// The gauge the controller believes, mm.
    pub gauge_mm: f64,
}

impl ControllerModel {
    /// The metrics of `know`.
    #[must_use]
    pub fn of(know: &crate::knowledge::Knowledge) -> Self {
        let m = &know.model;
        Self {
            drive_gains: know.source(),
            k_l: f64::from(m.k_l),
            k_r: f64::from(m.k_r),
            k_l_std: know.fit.map(|f| f64::from(f.left.gain_std)),
            k_r_std: know.fit.map(|f| f64::from(f.right.gain_std)),
            tau_l_s: f64::from(know.tau_s.0),
            tau_r_s: f64::from(know.tau_s.1),
            nominal_radius_mm: f64::from(m.nominal_radius_mm),
            gauge_mm: f64::from(m.gauge_mm),
        }
    }
}

/// `metrics.json`'s `faults` object: what was injected, what the
/// degraded-mode monitor detected, and how long the robot spent in each
/// action — summed over the identification phase and every run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FaultMetrics {
    /// What the injectors did.
    pub injected: InjectedFaults,
    /// Per fault class (every class, by its name).
    pub detected: BTreeMap<&'static str, DetectedFault>,
    /// Per degraded-mode action (every action, by its name).
    pub states: BTreeMap<&'static str, StateTime>,
}

impl Default for FaultMetrics {
    fn default() -> Self {
        Self {
            injected: InjectedFaults::default(),
            detected: Fault::ALL
                .iter()
                .map(|f| (f.name(), DetectedFault::default()))
                .collect(),
            states: Action::ALL
                .iter()
                .map(|a| (a.name(), StateTime::default()))
                .collect(),
        }
    }
}

impl FaultMetrics {
    /// Adds `other` (another phase or run).
    pub fn add(&mut self, other: &Self) {
        self.injected.add(&other.injected);
        for (name, d) in &other.detected {
            let mine = self.detected.entry(name).or_default();
            mine.reports = mine.reports.saturating_add(d.reports);
            mine.episodes = mine.episodes.saturating_add(d.episodes);
            mine.active_s += d.active_s;
        }
        for (name, t) in &other.states {
            let mine = self.states.entry(name).or_default();
            mine.visits = mine.visits.saturating_add(t.visits);
            mine.duration_s += t.duration_s;
        }
    }

    /// Adds what `monitor` saw in one phase or run.
    pub fn add_monitor(&mut self, monitor: &Monitor) {
        for fault in Fault::ALL {
            let r = monitor.record(fault);
            let d = self.detected.entry(fault.name()).or_default();
            d.reports = d.reports.saturating_add(u64::from(r.reports));
            d.episodes = d.episodes.saturating_add(u64::from(r.episodes));
            d.active_s += f64::from(r.active_for.as_secs_f32());
        }
        for action in Action::ALL {
            let t = self.states.entry(action.name()).or_default();
            t.visits = t.visits.saturating_add(u64::from(monitor.visits(action)));
            t.duration_s += f64::from(monitor.time_in(action).as_secs_f32());
        }
    }
}

/// One fault class as the monitor saw it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct DetectedFault {
    /// Detector reports.
    pub reports: u64,
    /// Separate episodes (inactive → active).
    pub episodes: u64,
    /// Time active, s.
    pub active_s: f64,
}

/// Time in one degraded-mode action.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct StateTime {
    /// Times entered (the initial `normal` of each phase counts).
    pub visits: u64,
    /// Time spent, s.
    pub duration_s: f64,
}

/// Counts of injected faults (all phases and runs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Default)]
pub struct InjectedFaults {
    /// Sonar pings whose echo was removed.
    pub sonar_dropouts: u64,
    /// Sonar pings with a spurious range.
    pub sonar_spikes: u64,
    /// Sonar pings that repeated a stuck value.
    pub sonar_stuck: u64,
    /// Encoder reads that glitched.
    pub encoder_glitches: u64,
    /// Track-drive calls that failed.
    pub drive_errors: u64,
    /// DG96 port operations that failed (register level).
    pub bus_errors: u64,
    /// Bits flipped on the serial link (`run --port`).
    pub link_bits_flipped: u64,
    /// Control ticks missed.
    pub missed_ticks: u64,
    /// Control ticks displaced by more than 10 % of the period.
    pub jittered_ticks: u64,
    /// Brown-outs.
    pub power_cuts: u64,
}

impl InjectedFaults {
    /// Adds `other`'s counts (saturating).
    pub fn add(&mut self, other: &Self) {
        let sum = |a: &mut u64, b: u64| *a = a.saturating_add(b);
        sum(&mut self.sonar_dropouts, other.sonar_dropouts);
        sum(&mut self.sonar_spikes, other.sonar_spikes);
        sum(&mut self.sonar_stuck, other.sonar_stuck);
        sum(&mut self.encoder_glitches, other.encoder_glitches);
        sum(&mut self.drive_errors, other.drive_errors);
        sum(&mut self.bus_errors, other.bus_errors);
        sum(&mut self.link_bits_flipped, other.link_bits_flipped);
        sum(&mut self.missed_ticks, other.missed_ticks);
        sum(&mut self.jittered_ticks, other.jittered_ticks);
        sum(&mut self.power_cuts, other.power_cuts);
    }
}

/// The identification phase.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct IdentificationMetrics {
    /// `"joint"`, `"mrac"` or `"rls"`.
    pub identifier: String,
    /// Length of the phase, s.
    pub duration_s: f64,
    /// When the supervisor declared convergence, s (null: it did not).
    pub converged_at_s: Option<f64>,
    /// Identifier updates that adapted the estimate.
    pub updates: u32,
    /// Largest |orientation error| relative to the wall during the phase, degrees.
    pub max_abs_orientation_error_deg: f64,
    /// Mean |orientation error| after the first 10 s, degrees (Fig. 11).
    pub mean_abs_orientation_error_deg: f64,
    /// Whether the identified `C_R` was certain enough to store (its std
    /// at most `crosstrack_executive::calibration::STORE_MAX_C_R_STD`), so
    /// that the straight runs drive with it; `false`: nothing usable was
    /// identified and they drive with `C_R = 1`.
    pub usable: bool,
    /// Why the supervisor applied nothing at the end of the phase:
    /// `"not_converged"` (an estimate that never met the convergence
    /// condition, refused), `"nothing_acceptable"`, `"wall_not_straight"`
    /// (the wall check flagged the wall: `wall`), or `null` (a calibration
    /// was applied).
    pub refused: Option<&'static str>,
    /// The joint estimator's diagnostics at the end of the phase (`null`
    /// for the identifiers of `B_p`).
    pub joint: Option<JointDiagnostics>,
    /// `"along"` or `"out_and_back"`.
    pub protocol: String,
    /// The wall check at the end of the phase (`null` for the identifiers
    /// of `B_p`, which have none).
    pub wall: Option<WallMetrics>,
}

/// What the joint estimator (`crosstrack_core::track_geometry`) says of
/// its own fit at the end of the identification phase.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct JointDiagnostics {
    /// `std(C_R)` of the Kalman covariance alone (the bound of the model,
    /// before the consistency scaling), dimensionless.
    pub c_r_std_bound: f64,
    /// Mean normalised innovation squared of the used headings
    /// (dimensionless; 1 for a consistent noise model).
    pub nis_mean: f64,
    /// The heading random-walk level learnt from the data, rad² per mm of
    /// track travel.
    pub walk_rad2_per_mm: f64,
    /// The scale on the reported heading variances that the innovations
    /// support (dimensionless: 1 when the sonars' configured range noise,
    /// `controller.sonar_range_std_mm`, is right; 9 when it is 3× too
    /// small).
    pub heading_noise_scale: f64,
    /// The white heading noise the estimator used, `√(scale · mean
    /// reported variance)`, rad.
    pub heading_std_rad: f64,
    /// Headings used.
    pub updates: u32,
    /// Headings rejected by the glitch gate.
    pub glitches: u32,
}

/// `identification.wall`: whether the wall was straight enough
/// (`crosstrack_core::wall_check`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WallMetrics {
    /// The wall is not straight enough for the accuracy asked; nothing was
    /// stored (`refused` is `"wall_not_straight"`).
    pub flagged: bool,
    /// Bound on the `C_R` error the wall's shape can have caused
    /// (out and back; `null` along the wall, where a curvature is
    /// indistinguishable from the `C_R` signal).
    pub bias_bound_c_r: Option<f64>,
    /// The accuracy asked for, as a `C_R` tolerance.
    pub tolerance_c_r: f64,
    /// The wall's mean curvature from its measured profile, 1/mm (out and
    /// back; positive turning counter-clockwise along the outbound leg).
    pub curvature_per_mm: Option<f64>,
    /// The sag of that curvature over the span measured, mm.
    pub sag_mm: Option<f64>,
    /// Mean normalised square of the residuals the test judged (headings
    /// along the wall, closures out and back).
    pub residual_nis: f64,
    /// Its limit: above it the residuals have structure the noise model
    /// does not explain.
    pub residual_limit: f64,
    /// Headings (along) or closures (out and back) the check used.
    pub samples: u32,
}

impl From<crosstrack_core::wall_check::WallCheck> for WallMetrics {
    fn from(w: crosstrack_core::wall_check::WallCheck) -> Self {
        Self {
            flagged: w.flagged,
            bias_bound_c_r: w.bias_bound_c_r.map(f64::from),
            tolerance_c_r: f64::from(w.tolerance_c_r),
            curvature_per_mm: w.curvature_per_mm.map(f64::from),
            sag_mm: w.sag_mm.map(f64::from),
            residual_nis: f64::from(w.residual_nis),
            residual_limit: f64::from(w.residual_limit),
            samples: w.samples,
        }
    }
}

/// One straight run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunMetrics {
    /// Distance from the commanded end point when the robot stopped, mm.
    pub final_position_error_mm: f64,
    /// Largest |contour error| during the run, mm.
    pub max_abs_contour_error_mm: f64,
    /// Largest |orientation error| during the run, degrees.
    pub max_abs_orientation_error_deg: f64,
    /// Mean right-minus-left track speed as the encoders measure it at the
    /// nominal radius (Fig. 5), after the start-up transient, mm/s.
    pub mean_track_speed_difference_mm_s: f64,
    /// Final along-track (tracking) error, mm.
    pub final_tracking_error_mm: f64,
    /// Final cross-track (contour) error, mm.
    pub final_contour_error_mm: f64,
    /// Final heading error, degrees.
    pub final_orientation_error_deg: f64,
    /// Time the run took, s.
    pub duration_s: f64,
}

/// Aggregates over the runs (what Table 1 reports).
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct Summary {
    /// Largest final position error over the runs, mm.
    pub max_final_position_error_mm: f64,
    /// Largest |contour error| over the runs, mm.
    pub max_abs_contour_error_mm: f64,
    /// Largest |orientation error| over the runs, degrees.
    pub max_abs_orientation_error_deg: f64,
    /// Mean of the runs' mean speed differences, mm/s.
    pub mean_track_speed_difference_mm_s: f64,
}

impl Summary {
    /// The aggregates of `runs`.
    #[must_use]
    pub fn of(runs: &[RunMetrics]) -> Self {
        let max = |f: fn(&RunMetrics) -> f64| runs.iter().map(f).fold(0.0, f64::max);
        #[allow(clippy::cast_precision_loss)]
        let n = runs.len().max(1) as f64;
        Self {
            max_final_position_error_mm: max(|r| r.final_position_error_mm),
            max_abs_contour_error_mm: max(|r| r.max_abs_contour_error_mm),
            max_abs_orientation_error_deg: max(|r| r.max_abs_orientation_error_deg),
            mean_track_speed_difference_mm_s: runs
                .iter()
                .map(|r| r.mean_track_speed_difference_mm_s)
                .sum::<f64>()
                / n,
        }
    }
}

/// Which part of a scenario a trace row belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// Along the wall, identifying.
    Identify,
    /// A straight run.
    Drive,
}

/// One control period of the trace. Every signal, in the units of its name.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TraceRow {
    /// Time on the phase's clock, s: it starts at 0 for the identification
    /// phase and again for each straight run (each run is a new plant;
    /// `phase` and `run` tell them apart).
    pub t_s: f64,
    /// Phase.
    pub phase: Phase,
    /// Straight run index (0 during identification).
    pub run: u32,
    /// Reference speeds after shaping, mm/s.
    pub ref_l_mm_s: f32,
    /// Reference speeds after shaping, mm/s.
    pub ref_r_mm_s: f32,
    /// Commands to the drive loops, mm/s.
    pub cmd_l_mm_s: f32,
    /// Commands to the drive loops, mm/s.
    pub cmd_r_mm_s: f32,
    /// Encoder speeds at the nominal radius, mm/s.
    pub meas_l_mm_s: f32,
    /// Encoder speeds at the nominal radius, mm/s.
    pub meas_r_mm_s: f32,
    /// Cross-coupled error ε, mm/s.
    pub epsilon_mm_s: f32,
    /// Proportional term, mm/s.
    pub p_mm_s: f32,
    /// Integral term, mm/s.
    pub i_mm_s: f32,
    /// True pose, mm.
    pub x_mm: f32,
    /// True pose, mm.
    pub y_mm: f32,
    /// True heading, degrees.
    pub heading_deg: f32,
    /// Odometry pose, mm.
    pub odo_x_mm: f32,
    /// Odometry pose, mm.
    pub odo_y_mm: f32,
    /// Odometry heading, degrees.
    pub odo_heading_deg: f32,
    /// Sonar heading estimate, degrees (NaN when none).
    pub sonar_heading_deg: f32,
    /// Contour error against the desired path, mm.
    pub contour_mm: f32,
    /// Orientation error against the desired path, degrees.
    pub orientation_deg: f32,
    /// Tracking error against the desired point, mm.
    pub tracking_mm: f32,
    /// The identifier's estimate of `C_R` (NaN when none).
    pub c_r_estimate: f32,
    /// The identifier's instantaneous `C_R` (MRAC: from `B_s`; NaN when none).
    pub c_r_instant: f32,
    /// The identifier's std of `C_R` (NaN when none).
    pub c_r_std: f32,
    /// The `C_R` in force.
    pub c_r_in_force: f32,
    /// Supervisor mode: 0 identifying, 1 converged, 2 fixed, 3 degraded, −1 none.
    pub mode: i8,
    /// True slip ratios.
    pub slip_l: f32,
    /// True slip ratios.
    pub slip_r: f32,
    /// Degraded-mode action applied: 0 normal, 1 warn, 2 freeze
    /// identifier, 3 hold speed, 4 stop, 5 latched stop.
    pub action: u8,
    /// Faults detected in the period: bit `i` for the fault class of index
    /// `i` (`crosstrack_core::degraded::Fault::index`).
    pub faults: u16,
}

impl TraceRow {
    /// The CSV header, in field order.
    pub const HEADER: &'static str = "t_s,phase,run,ref_l_mm_s,ref_r_mm_s,cmd_l_mm_s,cmd_r_mm_s,\
meas_l_mm_s,meas_r_mm_s,epsilon_mm_s,p_mm_s,i_mm_s,x_mm,y_mm,heading_deg,odo_x_mm,odo_y_mm,\
odo_heading_deg,sonar_heading_deg,contour_mm,orientation_deg,tracking_mm,c_r_estimate,\
c_r_instant,c_r_std,c_r_in_force,mode,slip_l,slip_r,action,faults";

    /// Writes the row as one CSV line.
    ///
    /// # Errors
    /// The writer's.
    pub fn write_csv(&self, w: &mut impl Write) -> io::Result<()> {
        let phase = match self.phase {
            Phase::Identify => "identify",
            Phase::Drive => "drive",
        };
        writeln!(
            w,
            "{:.3},{phase},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            self.t_s,
            self.run,
            self.ref_l_mm_s,
            self.ref_r_mm_s,
            self.cmd_l_mm_s,
            self.cmd_r_mm_s,
            self.meas_l_mm_s,
            self.meas_r_mm_s,
            self.epsilon_mm_s,
            self.p_mm_s,
            self.i_mm_s,
            self.x_mm,
            self.y_mm,
            self.heading_deg,
            self.odo_x_mm,
            self.odo_y_mm,
            self.odo_heading_deg,
            self.sonar_heading_deg,
            self.contour_mm,
            self.orientation_deg,
            self.tracking_mm,
            self.c_r_estimate,
            self.c_r_instant,
            self.c_r_std,
            self.c_r_in_force,
            self.mode,
            self.slip_l,
            self.slip_r,
            self.action,
            self.faults,
        )
    }
}

/// A trace that keeps nothing: every row handed to it is dropped (a run
/// whose trace is not wanted, `crosstrack run --no-trace`).
#[derive(Debug, Clone, Copy, Default)]
pub struct Discard;

impl<T> Extend<T> for Discard {
    fn extend<I: IntoIterator<Item = T>>(&mut self, rows: I) {
        rows.into_iter().for_each(drop);
    }
}

/// Writes a whole trace as CSV.
///
/// # Errors
/// The writer's.
pub fn write_trace(rows: &[TraceRow], w: &mut impl Write) -> io::Result<()> {
    writeln!(w, "{}", TraceRow::HEADER)?;
    for row in rows {
        row.write_csv(w)?;
    }
    Ok(())
}
