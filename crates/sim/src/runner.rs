//! Runs one scenario: the identification phase along the wall, then the
//! straight runs without the sonars, on the simulated plant through the
//! executive — the same controller code the firmware runs.
//!
//! # Phases
//!
//! 1. **Identify** (mode `hybrid`, no forced `c_r`): after a standstill of
//!    `stack.imu_standstill_s` when the IMU is the heading (`stack.heading =
//!    "imu"`), for `identify.duration_s`
//!    each track is commanded `base + amplitude·sin(2πt/period)` mm/s while
//!    the supervisor identifies `C_R` from the sonar headings; at the end the
//!    supervisor fixes the best acceptable calibration.
//! 2. **Drive**: `drive.runs` straight runs from the origin along +x, each
//!    ramping to `drive.speed_mm_s` and stopping when the encoders (at the
//!    nominal radius) have covered `drive.distance_mm`, with `C_R` fixed (the
//!    identified one, 1, or the forced one) or with the independent loops.
//!    Each run has its own plant, seeded from the scenario's seed and the
//!    run's index: runs are independent, run in parallel, and give the same
//!    results whatever the number of threads. Trace times restart at 0 for
//!    each phase and run (the `phase` and `run` columns tell them apart).
//!
//! The errors are measured on the plant's true pose against the straight
//! path, with the desired point at the encoder distance (Fig. 1).

use std::cell::RefCell;
use std::string::{String, ToString};
use std::vec::Vec;

use rayon::prelude::*;

use crosstrack_core::cross_coupling::{Compensation, CrossCoupledPi};
use crosstrack_core::identifier::AnyIdentifier;
use crosstrack_core::independent::IndependentP;
use crosstrack_core::motion_error::{Path, decompose};
use crosstrack_core::mrac::Mrac;
use crosstrack_core::out_and_back::{Leg, OutAndBack, OutAndBackConfig};
use crosstrack_core::rls::Rls;
use crosstrack_core::supervisor::{Event, Mode, Refusal, Supervisor};
use crosstrack_core::time::{Duration, Instant};
use crosstrack_core::track_geometry::GeometryEstimator;
use crosstrack_core::tracks::Tracks;
use crosstrack_executive::{Control, ExecError, Executive, Report};
use crosstrack_faults::Schedule;
use crosstrack_sonar::{TwinSonar, WallSide};

use crosstrack_hal::orientation::{HeadingSensor, NoHeading, OrientationSensor};
use crosstrack_hal::track_drive::TrackDrive;

use crate::devices::{Side, SimDrive, SimSonar};
use crate::knowledge::{self, Knowledge};
use crate::memory::Memory;
use crate::metrics::{
    ControllerModel, FaultMetrics, IdentificationMetrics, InjectedFaults, Metrics,
    Phase as TracePhase, RunMetrics, Summary, TraceRow, WallMetrics,
};
use crate::plant::{Plant, Truth};
use crate::pwm::{ImuHandle, PwmHandle, PwmStack};
use crate::register::{HctlLoop, RegisterDrive, RegisterStack};
use crate::scenario::{DriveMode, IdentifierKind, Protocol, Scenario, ScenarioError, StackLevel};

/// Why a run failed.
#[derive(Debug, Clone, PartialEq)]
pub enum RunError {
    /// The scenario is invalid.
    Scenario(ScenarioError),
    /// The executive failed (a simulated device or controller error).
    Executive(String),
    /// The serial bridge failed, or its peer is not an emulator.
    Link(String),
    /// The drive-loop fit of the excitation run was refused (what and why).
    DriveFit(String),
}

impl std::fmt::Display for RunError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Scenario(e) => e.fmt(f),
            Self::Executive(e) => write!(f, "simulation failed: {e}"),
            Self::Link(e) => write!(f, "bridge: {e}"),
            Self::DriveFit(e) => write!(f, "drive-loop fit of the excitation run: {e}"),
        }
    }
}

impl std::error::Error for RunError {}

impl From<ScenarioError> for RunError {
    fn from(e: ScenarioError) -> Self {
        Self::Scenario(e)
    }
}

impl From<ExecError> for RunError {
    fn from(e: ExecError) -> Self {
        Self::Executive(e.to_string())
    }
}

/// A run's results.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// `metrics.json`.
    pub metrics: Metrics,
    /// Every control period of every phase.
    pub trace: Vec<TraceRow>,
}

/// A simulated robot the runner drives: its two track drives, its sonars,
/// its true state, and how time advances — the functional plant alone, the
/// register-level stack of emulated chips on the DG96 model, or that stack
/// behind the serial bridge.
pub(crate) trait Stack {
    /// A track drive of this stack.
    type Drive<'a>: TrackDrive
    where
        Self: 'a;

    /// The sonar pair of this stack.
    type Sonar<'a>: OrientationSensor
    where
        Self: 'a;

    /// The heading sensor of this stack (an IMU, or none).
    type Heading<'a>: HeadingSensor
    where
        Self: 'a;

    /// The two track drives.
    fn drives(&self) -> Tracks<Self::Drive<'_>>;

    /// The sonar pair.
    fn sonar(&self) -> Self::Sonar<'_>;

    /// The heading sensor.
    fn heading(&self) -> Self::Heading<'_>;

    /// The plant's true state now (what the runs are scored against).
    fn truth(&self) -> Result<Truth, RunError>;

    /// Advances the simulation to `until`.
    fn advance_to(&self, until: Instant) -> Result<(), RunError>;

    /// Port operations the stack's bus injector failed so far.
    fn bus_errors(&self) -> u64 {
        0
    }

    /// A brown-out: the controller and the drive chips lose power; the
    /// motors get no command until the drives are started again.
    fn brown_out(&self) -> Result<(), RunError>;

    /// Turns the sonar pair to look at `side` of the body.
    fn set_sonar_facing(&self, side: WallSide) -> Result<(), RunError>;
}

/// Turns the sonars of a plant behind a `RefCell`.
fn face(plant: &RefCell<Plant>, side: WallSide) -> Result<(), RunError> {
    plant
        .try_borrow_mut()
        .map_err(|_| RunError::Executive("the plant is in use".to_string()))?
        .set_sonar_facing(side);
    Ok(())
}

/// The truth of a plant behind a `RefCell`.
fn truth_of(plant: &RefCell<Plant>) -> Result<Truth, RunError> {
    plant
        .try_borrow()
        .map(|p| p.truth())
        .map_err(|_| RunError::Executive("the plant is in use".to_string()))
}

/// The functional stack: the plant's drive loops behind [`SimDrive`]s.
pub(crate) struct Functional(RefCell<Plant>);

impl Functional {
    pub(crate) fn new(config: crate::plant::PlantConfig, seed: u64) -> Result<Self, RunError> {
        Ok(Self(RefCell::new(
            Plant::new(config, seed).map_err(|e| invalid_config("plant", &e))?,
        )))
    }

    /// Puts the robot back at the origin, at rest (a new mission on the
    /// same plant: time and noise streams run on).
    pub(crate) fn place_at_origin(&self) -> Result<(), RunError> {
        self.0
            .try_borrow_mut()
            .map_err(|_| RunError::Executive("the plant is in use".to_string()))?
            .place(crosstrack_core::dead_reckoning::Pose::default());
        Ok(())
    }
}

impl Stack for Functional {
    type Drive<'a> = SimDrive<'a>;

    fn set_sonar_facing(&self, side: WallSide) -> Result<(), RunError> {
        face(&self.0, side)
    }

    type Sonar<'a> = SimSonar<'a>;
    type Heading<'a> = NoHeading;

    fn heading(&self) -> NoHeading {
        NoHeading
    }

    fn brown_out(&self) -> Result<(), RunError> {
        self.0
            .try_borrow_mut()
            .map_err(|_| RunError::Executive("the plant is in use".to_string()))?
            .set_command(Tracks::both(0.0));
        Ok(())
    }

    fn sonar(&self) -> SimSonar<'_> {
        SimSonar::new(&self.0)
    }

    fn truth(&self) -> Result<Truth, RunError> {
        truth_of(&self.0)
    }

    fn drives(&self) -> Tracks<SimDrive<'_>> {
        Tracks::new(
            SimDrive::new(&self.0, Side::Left),
            SimDrive::new(&self.0, Side::Right),
        )
    }

    fn advance_to(&self, until: Instant) -> Result<(), RunError> {
        self.0
            .try_borrow_mut()
            .map_err(|_| RunError::Executive("the plant is in use".to_string()))?
            .advance_to(until);
        Ok(())
    }
}

impl Stack for RegisterStack {
    type Drive<'a> = RegisterDrive<'a>;

    fn set_sonar_facing(&self, side: WallSide) -> Result<(), RunError> {
        face(self.plant(), side)
    }

    type Sonar<'a> = SimSonar<'a>;
    type Heading<'a> = NoHeading;

    fn heading(&self) -> NoHeading {
        NoHeading
    }

    fn brown_out(&self) -> Result<(), RunError> {
        let mut bus = self
            .bus()
            .try_borrow_mut()
            .map_err(|_| RunError::Executive("the register stack is in use".to_string()))?;
        let chips = bus.bus_mut().inner_mut().device_mut();
        chips.left_mut().hardware_reset();
        chips.right_mut().hardware_reset();
        Ok(())
    }

    fn sonar(&self) -> SimSonar<'_> {
        SimSonar::new(self.plant())
    }

    fn truth(&self) -> Result<Truth, RunError> {
        truth_of(self.plant())
    }

    fn drives(&self) -> Tracks<RegisterDrive<'_>> {
        RegisterStack::drives(self)
    }

    fn advance_to(&self, until: Instant) -> Result<(), RunError> {
        RegisterStack::advance_to(self, until).map_err(|e| RunError::Executive(e.to_string()))
    }

    fn bus_errors(&self) -> u64 {
        self.bus()
            .try_borrow()
            .map_or(0, |b| u64::from(b.bus().errors()))
    }
}

impl Stack for PwmStack {
    type Drive<'a> = PwmHandle<'a>;

    fn set_sonar_facing(&self, side: WallSide) -> Result<(), RunError> {
        face(self.plant(), side)
    }

    type Sonar<'a> = SimSonar<'a>;
    type Heading<'a> = ImuHandle<'a>;

    fn heading(&self) -> ImuHandle<'_> {
        PwmStack::imu(self)
    }

    fn brown_out(&self) -> Result<(), RunError> {
        PwmStack::brown_out(self).map_err(|e| RunError::Executive(e.to_string()))
    }

    fn sonar(&self) -> SimSonar<'_> {
        SimSonar::new(self.plant())
    }

    fn truth(&self) -> Result<Truth, RunError> {
        truth_of(self.plant())
    }

    fn drives(&self) -> Tracks<PwmHandle<'_>> {
        PwmStack::drives(self)
    }

    fn advance_to(&self, until: Instant) -> Result<(), RunError> {
        PwmStack::advance_to(self, until).map_err(|e| RunError::Executive(e.to_string()))
    }
}

/// The executive over a stack's devices.
pub(crate) type StackExecutive<'a, S> = crate::start::FaultedExecutive<
    <S as Stack>::Drive<'a>,
    <S as Stack>::Sonar<'a>,
    AnyIdentifier,
    <S as Stack>::Heading<'a>,
>;

/// What was injected into one phase or run, and what the monitor saw.
fn injected<S: Stack>(exec: StackExecutive<'_, S>, clock: &Clock, stack: &S) -> FaultMetrics {
    let mut metrics = FaultMetrics::default();
    metrics.add_monitor(exec.monitor());
    let (left, right, sonar) = exec.release();
    let (l, r, o, t) = (
        left.counts(),
        right.counts(),
        sonar.counts(),
        clock.counts(),
    );
    metrics.injected = InjectedFaults {
        sonar_dropouts: u64::from(o.dropouts),
        sonar_spikes: u64::from(o.spikes),
        sonar_stuck: u64::from(o.stuck),
        encoder_glitches: u64::from(l.glitches).saturating_add(u64::from(r.glitches)),
        drive_errors: u64::from(l.errors).saturating_add(u64::from(r.errors)),
        missed_ticks: u64::from(t.missed),
        jittered_ticks: u64::from(t.jittered),
        bus_errors: stack.bus_errors(),
        ..InjectedFaults::default()
    };
    metrics
}

/// Evaluates `$body` with `$st` bound to the scenario's stack (functional,
/// register or pwm level) built with `$seed`. A macro rather than a function:
/// the body is generic over the stack type, which a closure cannot be.
macro_rules! on_stack {
    ($s:expr, $seed:expr, |$st:ident| $body:expr) => {{
        let config = $s.plant_config()?;
        match $s.stack_level()? {
            StackLevel::Functional => {
                let $st = &Functional::new(config, $seed)?;
                $body
            }
            StackLevel::Register => {
                let $st = &RegisterStack::with_bus_faults(
                    &config,
                    &HctlLoop::default(),
                    $seed,
                    $s.faults_config()?.bus,
                )
                .map_err(|e| invalid_config("stack", &e))?;
                $body
            }
            StackLevel::Pwm => {
                let $st = &PwmStack::with_tuning(&config, $seed, $s.imu_model()?, |c| c)
                    .map_err(|e| invalid_config("stack", &e))?;
                $body
            }
        }
    }};
}

/// What the controller believes about the robot ([`crate::knowledge`]):
/// the plant's own drive gains if the scenario says so, else those fitted
/// on an excitation run of the scenario's robot.
///
/// # Errors
/// [`RunError`] for an invalid scenario, a failed simulation or a refused
/// fit.
pub fn knowledge(s: &Scenario) -> Result<Knowledge, RunError> {
    if knowledge::needs_excitation(s)? {
        let fit = on_stack!(s, knowledge::excitation_seed(s.seed), |st| {
            knowledge::excite(s, st)
        })?;
        Knowledge::fitted(s, fit)
    } else {
        Ok(Knowledge::plant(s)?)
    }
}

fn identifier(s: &Scenario, know: &Knowledge) -> Result<AnyIdentifier, ScenarioError> {
    Ok(match s.identifier_kind()? {
        // The controller's nominal gauge is what the encoder distances are
        // referred to; the estimator finds the effective one.
        IdentifierKind::Joint if s.protocol()? == Protocol::OutAndBack => {
            let mut config = OutAndBackConfig::new(know.model.gauge_mm);
            config.pair_offset_mm = s.plant_config()?.sonar.mounting.longitudinal_offset_mm;
            config.max_bias_c_r = s.identify.wall_tolerance_c_r;
            AnyIdentifier::OutAndBack(
                OutAndBack::new(config).map_err(|e| invalid_config("identify", &e))?,
            )
        }
        IdentifierKind::Joint => AnyIdentifier::Joint(
            GeometryEstimator::new(s.estimator_config(know.model.gauge_mm)?)
                .map_err(|e| invalid_config("identify", &e))?,
        ),
        IdentifierKind::Mrac => AnyIdentifier::Mrac(
            Mrac::new(s.mrac_config()?).map_err(|e| invalid_config("identify", &e))?,
        ),
        IdentifierKind::Rls => AnyIdentifier::Rls(
            Rls::new(s.rls_config()?).map_err(|e| invalid_config("identify", &e))?,
        ),
    })
}

fn invalid_config(key: &'static str, e: &crosstrack_core::Error) -> ScenarioError {
    ScenarioError::Invalid {
        key,
        reason: e.to_string(),
    }
}

/// The twin-sonar estimator for the scenario's sonars.
fn estimator(s: &Scenario) -> Result<TwinSonar, ScenarioError> {
    let plant = s.plant_config()?;
    crate::devices::sonar_estimator(&plant.sonar, s.sonar_range_std_mm()?).map_err(|e| {
        ScenarioError::Invalid {
            key: "sonar",
            reason: e.to_string(),
        }
    })
}

fn executive<'a, S: Stack>(
    s: &Scenario,
    know: &Knowledge,
    stack: &'a S,
    control: Control<AnyIdentifier>,
    seed: u64,
) -> Result<StackExecutive<'a, S>, RunError> {
    executive_with(
        s,
        stack,
        control,
        know.model.gauge_mm,
        s.drive.accel_mm_s2,
        seed,
    )
}

/// An executive over `stack`'s devices, faulted as `[faults]` says (with
/// `seed`), whose odometry uses `gauge_mm` and whose commands ramp at
/// `accel_mm_s2`.
pub(crate) fn executive_with<'a, S: Stack>(
    s: &Scenario,
    stack: &'a S,
    control: Control<AnyIdentifier>,
    gauge_mm: f32,
    accel_mm_s2: f32,
    seed: u64,
) -> Result<StackExecutive<'a, S>, RunError> {
    let faults = s.faults_config()?;
    let config = crate::start::executive_config(
        s.supervisor_config()?.control_period,
        gauge_mm,
        s.controller.command_limit_mm_s,
        accel_mm_s2,
    );
    let config = crosstrack_executive::ExecutiveConfig {
        identify_with: s.heading_source()?,
        ..config
    };
    let now = stack.truth()?.at;
    crate::start::executive_with_heading(
        config,
        stack.drives(),
        stack.sonar(),
        stack.heading(),
        crate::start::DeviceFaults {
            drive: faults.drive,
            sonar: faults.sonar,
        },
        seed,
        estimator(s)?,
        control,
        |d| stack.advance_to(now.saturating_add(d)),
    )
}

/// The supervisor for `s` believing `know`: identifying, or fixed on
/// `fixed`.
pub(crate) fn supervisor(
    s: &Scenario,
    know: &Knowledge,
    fixed: Option<Compensation>,
) -> Result<Supervisor<AnyIdentifier>, ScenarioError> {
    let coupling = CrossCoupledPi::new(s.coupling_config()?, Compensation::UNITY)
        .map_err(|e| invalid_config("controller", &e))?;
    let (config, model, id) = (s.supervisor_config()?, know.model, identifier(s, know)?);
    match fixed {
        None => Supervisor::identifying(config, model, coupling, id),
        Some(c) => Supervisor::fixed(config, model, coupling, id, c),
    }
    .map_err(|e| invalid_config("drive.c_r", &e))
}

/// Runs `scenario` (already validated by [`Scenario::from_toml`]) and
/// returns its metrics with the whole trace.
///
/// # Errors
/// [`RunError`] for an invalid scenario or a failed simulation.
pub fn run(scenario: &Scenario) -> Result<Outcome, RunError> {
    let mut trace = Vec::new();
    let metrics = run_into(scenario, &mut trace)?;
    Ok(Outcome { metrics, trace })
}

/// Runs `scenario`, handing every trace row to `trace` in order as it is
/// made (the identification phase period by period, the straight runs one
/// after the other), so that a caller can stream the trace to disk instead
/// of holding it. The runs are simulated in parallel a batch at a time
/// ([`RUN_BATCH`] per thread), so at most that many runs' rows are held.
///
/// # Errors
/// [`RunError`] for an invalid scenario or a failed simulation.
pub fn run_into(
    scenario: &Scenario,
    trace: &mut impl Extend<TraceRow>,
) -> Result<Metrics, RunError> {
    scenario.validate()?;
    let know = knowledge(scenario)?;
    let mut memory = Memory::new();
    let identified = if identifies(scenario)? {
        Some(on_stack!(scenario, scenario.seed, |st| {
            identification_phase(scenario, &know, st, trace, &mut memory)
        })?)
    } else {
        None
    };
    let c_r = c_r_used(scenario, &memory, Instant::ZERO)?;
    let batch = u32::try_from(rayon::current_num_threads().saturating_mul(RUN_BATCH))
        .unwrap_or(u32::MAX)
        .max(1);
    let mut results = Vec::new();
    let mut first = 0;
    while first < scenario.drive.runs {
        let last = first.saturating_add(batch).min(scenario.drive.runs);
        let phases: Vec<Phase> = (first..last)
            .into_par_iter()
            .map(|run| {
                let mut rows = Vec::new();
                let seed = run_seed(scenario.seed, run);
                let (metrics, faults) = on_stack!(scenario, seed, |st| drive_phase(
                    scenario, &know, st, run, &memory, &mut rows
                ))?;
                Ok((metrics, faults, rows))
            })
            .collect::<Result<_, RunError>>()?;
        for (metrics, faults, rows) in phases {
            trace.extend(rows);
            results.push((metrics, faults));
        }
        first = last;
    }
    metrics(scenario, &know, identified, c_r, results)
}

/// Straight runs simulated at once per worker thread by [`run_into`]: the
/// rows of `threads × RUN_BATCH` runs are held before they are handed on.
pub const RUN_BATCH: usize = 2;

/// One straight run's metrics, injected faults and trace.
type Phase = (RunMetrics, FaultMetrics, Vec<TraceRow>);

/// One straight run's metrics and injected faults.
type RunResult = (RunMetrics, FaultMetrics);

/// Runs `scenario` with the controller here and the robot behind `client`:
/// an emulator (`crosstrack emulate`) serving the same scenario's `[plant]`
/// and `[sonar]`. The phases and runs are those of [`run`], one after the
/// other, each on a world restarted with the seed [`run`] gives it; the
/// `[stack] level` key does not apply (the far side is register level), and
/// `[stack] heading` must be `"sonar"`.
/// With the same scenario the metrics equal those of [`run`] at register
/// level.
///
/// # Errors
/// [`RunError::Link`] when the bridge fails or is not an emulator; as
/// [`run`] otherwise.
pub fn run_bridged<T: std::io::Read + std::io::Write>(
    scenario: &Scenario,
    client: crosstrack_dg96::bridge::host::BridgeClient<T>,
) -> Result<Outcome, RunError> {
    let mut trace = Vec::new();
    let metrics = run_bridged_into(scenario, client, &mut trace)?;
    Ok(Outcome { metrics, trace })
}

/// [`run_bridged`], handing every trace row to `trace` as it is made (see
/// [`run_into`]).
///
/// # Errors
/// As [`run_bridged`].
pub fn run_bridged_into<T: std::io::Read + std::io::Write>(
    scenario: &Scenario,
    client: crosstrack_dg96::bridge::host::BridgeClient<T>,
    trace: &mut impl Extend<TraceRow>,
) -> Result<Metrics, RunError> {
    use crate::bridged::{BridgedStack, prepare, same_robot};
    scenario.validate()?;
    let faults = scenario.faults_config()?;
    for (set, key, why) in [
        (
            faults.bus.error_rate > 0.0,
            "faults.bus_error_rate",
            "the DG96 bus is in the emulator, beyond the link; run in process with [stack] level = \"register\" to fault it",
        ),
        (
            faults.power_cut_at.is_some(),
            "faults.power_cut_at_s",
            "the bridge protocol has no brown-out; run in process to cut the power",
        ),
        (
            scenario.heading_source()? != crosstrack_executive::HeadingSource::Sonar,
            "stack.heading",
            "the emulator has no IMU; run in process with [stack] level = \"pwm\" to identify from it",
        ),
    ] {
        if set {
            return Err(RunError::Scenario(ScenarioError::Invalid {
                key,
                reason: format!("cannot apply over a link ({why})"),
            }));
        }
    }
    let config = scenario.plant_config()?;
    let link = crosstrack_faults::LinkFaults {
        bit_error_rate: scenario.faults_config()?.link_bit_error_rate,
        ..crosstrack_faults::LinkFaults::default()
    };
    let settings = client.config();
    let mut client = crosstrack_dg96::bridge::host::BridgeClient::new(
        crosstrack_faults::FaultyLink::new(client.into_inner(), link, scenario.seed),
        settings,
    );
    prepare(&mut client, config.sonar.mounting.baseline_mm)?;
    same_robot(scenario, &mut client)?;
    let client = RefCell::new(client);
    let know = if knowledge::needs_excitation(scenario)? {
        let seed = knowledge::excitation_seed(scenario.seed);
        let stack = BridgedStack::new(&client, &config, seed)?;
        Knowledge::fitted(scenario, knowledge::excite(scenario, &stack)?)?
    } else {
        Knowledge::plant(scenario)?
    };
    let mut memory = Memory::new();
    let identified = if identifies(scenario)? {
        let stack = BridgedStack::new(&client, &config, scenario.seed)?;
        Some(identification_phase(
            scenario,
            &know,
            &stack,
            trace,
            &mut memory,
        )?)
    } else {
        None
    };
    let c_r = c_r_used(scenario, &memory, Instant::ZERO)?;
    let mut results = Vec::new();
    for run in 0..scenario.drive.runs {
        let stack = BridgedStack::new(&client, &config, run_seed(scenario.seed, run))?;
        results.push(drive_phase(scenario, &know, &stack, run, &memory, trace)?);
    }
    let mut metrics = metrics(scenario, &know, identified, c_r, results)?;
    metrics.faults.injected.link_bits_flipped =
        client.into_inner().into_inner().counts().bits_flipped;
    Ok(metrics)
}

/// The identification phase's metrics and the calibration the supervisor
/// fixed at its end (`None` when nothing acceptable was identified).
pub type Identified = (
    IdentificationMetrics,
    Option<crosstrack_core::orientation_model::Calibration>,
);

/// Whether `scenario` identifies `C_R` before its runs.
fn identifies(scenario: &Scenario) -> Result<bool, ScenarioError> {
    Ok(scenario.drive_mode()? == DriveMode::Hybrid && scenario.drive.c_r.is_none())
}

/// The `C_R` a straight run starts (or reboots) with at `now`: forced by
/// the scenario; in hybrid mode the one the robot boots with from its
/// flash; 1 otherwise (and for an uncalibrated robot).
fn c_r_used(scenario: &Scenario, memory: &Memory, now: Instant) -> Result<f64, ScenarioError> {
    Ok(match (scenario.drive_mode()?, scenario.drive.c_r) {
        (_, Some(c)) => f64::from(c),
        (DriveMode::Hybrid, None) => memory
            .boot(now)
            .compensation()
            .map_or(1.0, |c| f64::from(c.ratio())),
        _ => 1.0,
    })
}

/// The odometry geometry a hybrid straight run boots with: the stored
/// calibration's, when it has a gauge (the joint identifier's); `None`
/// keeps the nominal odometry.
fn boot_geometry(
    scenario: &Scenario,
    memory: &Memory,
    now: Instant,
) -> Result<Option<crosstrack_core::track_geometry::Geometry>, ScenarioError> {
    Ok(match (scenario.drive_mode()?, scenario.drive.c_r) {
        (DriveMode::Hybrid, None) => memory.boot(now).geometry(),
        _ => None,
    })
}

/// A straight run's executive, its odometry calibrated when the robot's
/// memory holds a geometry.
fn drive_executive<'a, S: Stack>(
    s: &Scenario,
    know: &Knowledge,
    stack: &'a S,
    memory: &Memory,
    now: Instant,
    seed: u64,
) -> Result<StackExecutive<'a, S>, RunError> {
    let c_r = c_r_used(s, memory, now)?;
    let mut exec = executive(s, know, stack, drive_control(s, know, c_r)?, seed)?;
    if let Some(g) = boot_geometry(s, memory, now)? {
        exec.set_odometry_geometry(g)
            .map_err(|e| RunError::Executive(format!("stored geometry: {e:?}")))?;
    }
    Ok(exec)
}

/// `metrics.json`, from the phases' results.
fn metrics(
    scenario: &Scenario,
    know: &Knowledge,
    identified: Option<(Identified, FaultMetrics)>,
    c_r_used: f64,
    results: Vec<RunResult>,
) -> Result<Metrics, RunError> {
    let mut fault_metrics = FaultMetrics::default();
    let (identification, calibration) = match identified {
        Some(((m, c), faults)) => {
            fault_metrics.add(&faults);
            (Some(m), c)
        }
        None => (None, None),
    };
    let mut runs = Vec::with_capacity(results.len());
    for (metrics, faults) in results {
        runs.push(metrics);
        fault_metrics.add(&faults);
    }
    let summary = Summary::of(&runs);
    let plant = scenario.plant_config()?;
    Ok(Metrics {
        c_r_true: f64::from(plant.c_r_at(scenario.drive.speed_mm_s)),
        c_r_true_identify: f64::from(plant.c_r_at(scenario.identify.base_mm_s)),
        gauge_true_mm: f64::from(plant.gauge_true_mm()),
        gauge_encoder_mm: f64::from(plant.encoder_gauge_mm()),
        controller_model: ControllerModel::of(know),
        c_r_identified: calibration.map(|c| f64::from(c.c_r())),
        c_r_identified_std: calibration.and_then(|c| c.c_r_std).map(f64::from),
        gauge_identified_mm: calibration.and_then(|c| c.gauge_mm).map(f64::from),
        gauge_identified_std_mm: calibration.and_then(|c| c.gauge_std_mm).map(f64::from),
        wall_flagged: identification
            .as_ref()
            .and_then(|i| i.wall)
            .is_some_and(|w| w.flagged),
        c_r_used,
        identification,
        runs,
        summary,
        faults: fault_metrics,
    })
}

/// The identification phase on the scenario's stack (after the excitation
/// run if the drive gains are fitted).
fn identify_phase_on_stack(
    scenario: &Scenario,
    trace: &mut impl Extend<TraceRow>,
) -> Result<Identified, RunError> {
    let know = knowledge(scenario)?;
    on_stack!(scenario, scenario.seed, |st| identification_phase(
        scenario,
        &know,
        st,
        trace,
        &mut Memory::new()
    ))
    .map(|(identified, _)| identified)
}

/// The identification phase alone (no straight runs, after the
/// excitation run if the drive gains are fitted): its metrics and the
/// calibration the supervisor fixed at its end.
///
/// # Errors
/// [`RunError`].
pub fn identify_only(scenario: &Scenario) -> Result<Identified, RunError> {
    scenario.validate()?;
    identify_phase_on_stack(scenario, &mut crate::metrics::Discard)
}

/// The seed of straight run `run` (the identification phase uses `seed`).
#[must_use]
pub fn run_seed(seed: u64, run: u32) -> u64 {
    seed.wrapping_add(
        u64::from(run)
            .wrapping_add(1)
            .wrapping_mul(0x9E37_79B9_7F4A_7C15),
    )
}

/// Simulated time in control periods, on the scenario's (possibly
/// faulty) schedule: with `deadline_jitter` and `missed_tick_rate` the
/// ticks move and go missing, and the controller measures what it gets.
pub(crate) struct Clock {
    schedule: Schedule,
    pub(crate) now: Instant,
}

impl Clock {
    /// Ticks every `period` from `start` (the first tick), faulted as
    /// `s`'s `[faults]` says with `seed`.
    pub(crate) fn start(s: &Scenario, seed: u64, start: Instant) -> Result<Self, ScenarioError> {
        let period = s.supervisor_config()?.control_period;
        let faults = s.faults_config()?.schedule;
        Ok(Self {
            schedule: Schedule::new(period, faults, seed, start),
            now: start,
        })
    }

    /// What the schedule injected.
    pub(crate) const fn counts(&self) -> crosstrack_faults::schedule::ScheduleCounts {
        self.schedule.counts()
    }

    fn secs(&self) -> f64 {
        #[allow(clippy::cast_precision_loss)]
        let us = self.now.as_micros() as f64;
        us * 1e-6
    }

    pub(crate) fn advance(&mut self, stack: &impl Stack) -> Result<(), RunError> {
        self.now = self.schedule.next_tick();
        stack.advance_to(self.now)
    }
}

pub(crate) fn identification_phase<S: Stack>(
    s: &Scenario,
    know: &Knowledge,
    stack: &S,
    trace: &mut impl Extend<TraceRow>,
    memory: &mut Memory,
) -> Result<(Identified, FaultMetrics), RunError> {
    let seed = s.seed;
    let control = Control::Hybrid(supervisor(s, know, None)?);
    let mut exec = executive(s, know, stack, control, seed)?;
    let mut clock = Clock::start(s, seed, stack.truth()?.at)?;
    let start = clock.secs();
    let id = &s.identify;
    let path = Path::line(0.0, 0.0, 0.0).map_err(|e| invalid_config("plant", &e))?;
    let (mut converged_at, mut max_err, mut sum_err, mut n_err) = (None, 0.0_f64, 0.0_f64, 0_u32);
    // With an IMU heading, the robot first stands still while the gyro
    // learns its bias; the command and the phase's clock start after it.
    let standstill = f64::from(s.identify_standstill_s()?);
    while clock.secs() - start < standstill {
        exec.set_target(clock.now, Tracks::both(0.0))?;
        exec.tick(clock.now)?;
        clock.advance(stack)?;
    }
    let start = clock.secs();
    let weave = f64::from(s.weave_mm_s()?);
    let protocol = s.protocol()?;
    let side = s.plant_config()?.sonar.mounting.wall_side;
    let mut stage = Stage::Out;
    let mut turned_rad = 0.0_f32;
    let gauge = know.model.gauge_mm;
    while stage != Stage::Done {
        let t = clock.secs() - start;
        let v = f64::from(id.base_mm_s)
            + f64::from(id.amplitude_mm_s)
                * (std::f64::consts::TAU * t / f64::from(id.period_s)).sin();
        // A cosine, so that the heading it makes (its integral) swings about
        // the start's: a sine would turn the robot one way for half a
        // period and leave it veering off the wall by 6 % of the distance.
        let w = weave * (std::f64::consts::TAU * t / f64::from(id.weave_period_s)).cos();
        let turn = id.turn_mm_s;
        #[allow(clippy::cast_possible_truncation)]
        let target = match stage {
            Stage::Out => Tracks::new((v - w) as f32, (v + w) as f32),
            Stage::Turn => Tracks::new(-turn, turn),
            Stage::Align => Tracks::new(-0.2 * turn, 0.2 * turn),
            Stage::Back => Tracks::both(v as f32),
            Stage::Settle | Stage::Stop | Stage::Done => Tracks::both(0.0),
        };
        exec.set_target(clock.now, target)?;
        let report = exec.tick(clock.now)?;
        if let Some(Event::Converged(_)) = report.supervisor.and_then(|s| s.event) {
            converged_at = Some(t);
        }
        let truth = stack.truth()?;
        // Relative to the leg's direction: back along the wall is π.
        let leg_rad = if matches!(stage, Stage::Back | Stage::Stop) {
            std::f32::consts::PI
        } else {
            0.0
        };
        let heading_deg = f64::from(
            crosstrack_core::dead_reckoning::Pose {
                theta_rad: truth.pose.theta_rad - leg_rad,
                ..truth.pose
            }
            .heading_wrapped_rad()
            .to_degrees(),
        );
        if matches!(stage, Stage::Out | Stage::Back) {
            max_err = max_err.max(heading_deg.abs());
            if t >= 10.0 {
                sum_err += heading_deg.abs();
                n_err = n_err.saturating_add(1); // a tick count: cannot reach u32::MAX
            }
        }
        turned_rad += report.travelled_mm.difference() / gauge;
        let still = report.measured_mm_s.max_abs() < 0.5 && report.command_mm_s.max_abs() < 0.5;
        let out_done = t >= f64::from(id.duration_s);
        stage = match (protocol, stage) {
            (Protocol::Along, _) if out_done => Stage::Done,
            (Protocol::OutAndBack, Stage::Out) if out_done => {
                // Blind while turning; then the pair looks at the wall from
                // the body's other side.
                set_leg(&mut exec, Leg::Turn);
                stack.set_sonar_facing(opposite(side))?;
                exec.set_sonar_side(opposite(side))?;
                turned_rad = 0.0;
                Stage::Turn
            }
            // The nominal rotation under-reads the true one by the unknown
            // gauge ratio (up to 1.6 on tracks): fast to 0.9π by the
            // encoders, then slowly until the sonars see the wall parallel.
            (_, Stage::Turn) if turned_rad >= 0.9 * std::f32::consts::PI => Stage::Align,
            (_, Stage::Align)
                if report.orientation.is_some_and(|o| o.heading.rad >= 0.0)
                    || turned_rad > 1.8 * std::f32::consts::PI =>
            {
                Stage::Settle
            }
            (_, Stage::Settle) if still => {
                set_leg(&mut exec, Leg::Back);
                Stage::Back
            }
            (_, Stage::Back) => {
                let speed = f64::from(truth.ground_speed_mm_s.mean());
                let braking = speed * speed / (2.0 * f64::from(s.drive.accel_mm_s2));
                let left = along_mm(&exec).map_or(0.0, f64::from);
                // Back at the start, or as long again as the way out.
                if left <= braking || t > 3.0 * f64::from(id.duration_s) + 120.0 {
                    Stage::Stop
                } else {
                    Stage::Back
                }
            }
            (_, Stage::Stop) if still => {
                set_leg(&mut exec, Leg::Turn);
                Stage::Done
            }
            (_, other) => other,
        };
        let along = truth.pose.x_mm;
        trace.extend(Some(row(
            know,
            clock.secs(),
            TracePhase::Identify,
            0,
            &report,
            &truth,
            &exec,
            &path,
            along,
        )));
        clock.advance(stack)?;
    }
    let Control::Hybrid(sup) = exec.control_mut() else {
        return Err(RunError::Executive(
            "identification without a supervisor".to_string(),
        ));
    };
    let updates = crosstrack_core::identifier::Identifier::estimate(sup.identifier()).updates;
    let joint = crosstrack_core::identifier::Identifier::geometry(sup.identifier()).map(|g| {
        crate::metrics::JointDiagnostics {
            c_r_std_bound: f64::from(g.c_r_std_bound),
            nis_mean: f64::from(g.nis_mean),
            walk_rad2_per_mm: f64::from(g.walk_per_mm),
            heading_noise_scale: f64::from(g.heading_noise_scale),
            heading_std_rad: f64::from(g.heading_std_rad),
            updates: g.updates,
            glitches: g.glitches,
        }
    });
    let wall = crosstrack_core::identifier::Identifier::wall_check(sup.identifier());
    // Out and back lasts as long as the way back takes.
    let phase_s = match protocol {
        Protocol::Along => f64::from(id.duration_s),
        Protocol::OutAndBack => clock.secs() - start,
    };
    // The paper's procedure applies the identifier's final estimate,
    // converged or not; the joint estimator's unconverged estimate is
    // refused unless the scenario asks for it ([identify] apply_unconverged).
    let fixed = if s.apply_unconverged()? {
        sup.fix_unconverged()
    } else {
        sup.fix()
    };
    let (calibration, refused) = match fixed {
        Event::Fixed {
            calibration,
            refused,
            ..
        } => (calibration, refused),
        _ => (None, None),
    };
    let usable = calibration.filter(|c| {
        crosstrack_executive::calibration::worth_storing(
            c,
            crosstrack_executive::calibration::STORE_MAX_C_R_STD,
        )
    });
    if let Some(c) = usable {
        // The robot's memory: stored once, read back by every run.
        let record = crosstrack_executive::calibration::record(&c, &know.model, know.tau_s);
        memory
            .store(
                &mut crosstrack_executive::calibration::StoreOnce::new(),
                &record,
                clock.now,
            )
            .map_err(RunError::Executive)?;
    }
    let _ = exec.stop();
    let faults = injected::<S>(exec, &clock, stack);
    Ok((
        (
            IdentificationMetrics {
                identifier: s.identify.identifier.clone(),
                duration_s: phase_s,
                converged_at_s: converged_at,
                updates,
                max_abs_orientation_error_deg: max_err,
                mean_abs_orientation_error_deg: if n_err > 0 {
                    sum_err / f64::from(n_err)
                } else {
                    0.0
                },
                usable: usable.is_some(),
                refused: refused.map(|r| match r {
                    Refusal::NotConverged => "not_converged",
                    Refusal::WallNotStraight => "wall_not_straight",
                    _ => "nothing_acceptable",
                }),
                joint,
                protocol: s.identify.protocol.clone(),
                wall: wall.map(WallMetrics::from),
            },
            calibration,
        ),
        faults,
    ))
}

/// Where the identification manoeuvre is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Stage {
    /// Along the wall (the whole of the `along` protocol).
    Out,
    /// Turning on the spot, fast, by the encoders.
    Turn,
    /// Turning slowly until the sonars see the wall parallel.
    Align,
    /// Stopping the turn.
    Settle,
    /// Back along the wall.
    Back,
    /// Stopping at the start.
    Stop,
    /// The manoeuvre is over.
    Done,
}

/// The other side of the body.
const fn opposite(side: WallSide) -> WallSide {
    match side {
        WallSide::Left => WallSide::Right,
        WallSide::Right => WallSide::Left,
    }
}

/// Tells an out-and-back identifier the mission's leg (other identifiers
/// have none).
fn set_leg<L, R, O, H>(exec: &mut Executive<L, R, O, AnyIdentifier, H>, leg: Leg)
where
    L: TrackDrive,
    R: TrackDrive,
    O: OrientationSensor,
    H: HeadingSensor,
{
    if let Control::Hybrid(sup) = exec.control_mut()
        && let AnyIdentifier::OutAndBack(o) = sup.identifier_mut()
    {
        o.set_leg(leg);
    }
}

/// How far along the wall an out-and-back identifier's encoders put the
/// robot, mm.
fn along_mm<L, R, O, H>(exec: &Executive<L, R, O, AnyIdentifier, H>) -> Option<f32>
where
    L: TrackDrive,
    R: TrackDrive,
    O: OrientationSensor,
    H: HeadingSensor,
{
    match exec.control() {
        Control::Hybrid(sup) => match sup.identifier() {
            AnyIdentifier::OutAndBack(o) => Some(o.along_mm()),
            _ => None,
        },
        Control::Independent(_) => None,
    }
}

/// The controller of a straight run with `C_R = c_r`.
fn drive_control(
    s: &Scenario,
    know: &Knowledge,
    c_r: f64,
) -> Result<Control<AnyIdentifier>, ScenarioError> {
    Ok(match s.drive_mode()? {
        DriveMode::Independent => Control::Independent(
            IndependentP::new(s.independent_config()?)
                .map_err(|e| invalid_config("controller", &e))?,
        ),
        _ => {
            #[allow(clippy::cast_possible_truncation)]
            let comp =
                Compensation::with_c_r(c_r as f32).map_err(|e| invalid_config("drive.c_r", &e))?;
            Control::Hybrid(supervisor(s, know, Some(comp))?)
        }
    })
}

/// How long a brown-out keeps the controller down before it runs again.
const REBOOT: Duration = Duration::from_millis(500);

pub(crate) fn drive_phase<S: Stack>(
    s: &Scenario,
    know: &Knowledge,
    stack: &S,
    run: u32,
    memory: &Memory,
    trace: &mut impl Extend<TraceRow>,
) -> Result<(RunMetrics, FaultMetrics), RunError> {
    let seed = run_seed(s.seed, run);
    let mut exec = drive_executive(s, know, stack, memory, stack.truth()?.at, seed)?;
    let mut clock = Clock::start(s, seed, stack.truth()?.at)?;
    // A brown-out in the first run, if the scenario has one.
    let mut power_cut = if run == 0 {
        s.faults_config()?.power_cut_at
    } else {
        None
    };
    let mut faults = FaultMetrics::default();
    let mut odometer_before_mm = 0.0_f32;
    let d = &s.drive;
    let path = Path::line(0.0, 0.0, 0.0).map_err(|e| invalid_config("plant", &e))?;
    let start = clock.secs();
    // Generous: twice the nominal time, plus ramps.
    let limit = 2.0 * f64::from(d.distance_mm / d.speed_mm_s) + 10.0;
    let (mut max_contour, mut max_orientation) = (0.0_f64, 0.0_f64);
    let (mut diff_sum, mut diff_n) = (0.0_f64, 0_u32);
    loop {
        let t = clock.secs() - start;
        if power_cut.is_some_and(|at| t >= f64::from(at.as_secs_f32())) {
            // The controller loses power (RAM, odometry, the command); the
            // chips reset with it. It reboots from flash and waits for a
            // fresh command, which the run's next target is.
            power_cut = None;
            odometer_before_mm += exec.odometer_mm();
            faults.add(&injected::<S>(exec, &clock, stack));
            faults.injected.power_cuts = faults.injected.power_cuts.saturating_add(1);
            stack.brown_out()?;
            let back = clock.now.saturating_add(REBOOT);
            stack.advance_to(back)?;
            exec = drive_executive(s, know, stack, memory, back, seed.wrapping_add(7))?;
            clock = Clock::start(s, seed.wrapping_add(7), stack.truth()?.at)?;
            continue;
        }
        // Time moves only between periods: this is the state for the whole tick.
        let truth = stack.truth()?;
        let speed = f64::from(truth.ground_speed_mm_s.mean());
        let braking = speed * speed / (2.0 * f64::from(d.accel_mm_s2));
        let odometer = odometer_before_mm + exec.odometer_mm();
        let go = f64::from(odometer) + braking < f64::from(d.distance_mm);
        exec.set_target(clock.now, Tracks::both(if go { d.speed_mm_s } else { 0.0 }))?;
        let report = exec.tick(clock.now)?;
        let progress = (odometer_before_mm + exec.odometer_mm()).min(d.distance_mm);
        let e = decompose(&path, progress, truth.pose).map_err(|e| invalid_config("plant", &e))?;
        max_contour = max_contour.max(f64::from(e.contour_mm.abs()));
        max_orientation = max_orientation.max(f64::from(e.orientation_rad.abs().to_degrees()));
        if go && t >= f64::from(d.transient_s) {
            diff_sum += f64::from(report.measured_mm_s.difference());
            diff_n = diff_n.saturating_add(1); // a tick count: cannot reach u32::MAX
        }
        trace.extend(Some(row(
            know,
            clock.secs(),
            TracePhase::Drive,
            run,
            &report,
            &truth,
            &exec,
            &path,
            progress,
        )));
        let stopped =
            !go && report.measured_mm_s.max_abs() < 0.5 && report.command_mm_s.max_abs() < 0.5;
        clock.advance(stack)?;
        if stopped || t > limit {
            break;
        }
    }
    let _ = exec.stop();
    faults.add(&injected::<S>(exec, &clock, stack));
    let end = stack.truth()?.pose;
    let e = decompose(&path, d.distance_mm, end).map_err(|e| invalid_config("plant", &e))?;
    let metrics = RunMetrics {
        final_position_error_mm: f64::from(end.x_mm - d.distance_mm).hypot(f64::from(end.y_mm)),
        max_abs_contour_error_mm: max_contour,
        max_abs_orientation_error_deg: max_orientation,
        mean_track_speed_difference_mm_s: if diff_n > 0 {
            diff_sum / f64::from(diff_n)
        } else {
            0.0
        },
        final_tracking_error_mm: f64::from(e.tracking_mm),
        final_contour_error_mm: f64::from(e.contour_mm),
        final_orientation_error_deg: f64::from(e.orientation_rad.to_degrees()),
        duration_s: clock.secs() - start,
    };
    Ok((metrics, faults))
}

#[allow(clippy::too_many_arguments)]
fn row<L: TrackDrive, R: TrackDrive, O: OrientationSensor, H: HeadingSensor>(
    know: &Knowledge,
    t_s: f64,
    phase: TracePhase,
    run: u32,
    report: &Report,
    state: &Truth,
    exec: &Executive<L, R, O, AnyIdentifier, H>,
    path: &Path,
    progress_mm: f32,
) -> TraceRow {
    let truth = state.pose;
    let e = decompose(path, progress_mm, truth).ok();
    let coupling = report.coupling.unwrap_or_default();
    let (mode, in_force) = match exec.control() {
        Control::Hybrid(sup) => (
            match sup.mode() {
                Mode::Identifying => 0,
                Mode::Converged => 1,
                Mode::Fixed => 2,
                Mode::Degraded(_) => 3,
            },
            sup.compensation().ratio(),
        ),
        Control::Independent(_) => (-1, f32::NAN),
    };
    let (mut c_r_estimate, mut c_r_instant, mut c_r_std) = (f32::NAN, f32::NAN, f32::NAN);
    if let Control::Hybrid(sup) = exec.control()
        && sup.mode() != Mode::Fixed
    {
        let est = crosstrack_core::identifier::Identifier::estimate(sup.identifier());
        let model = know.model;
        if let Some(g) = crosstrack_core::identifier::Identifier::geometry(sup.identifier()) {
            // The joint estimator's C_R is the radius ratio itself.
            (c_r_estimate, c_r_instant, c_r_std) = (g.geometry.c_r, g.geometry.c_r, g.c_r_std);
        } else {
            if let Ok(c) = model.calibrate(est.b_p, est.b_p_std, Compensation::UNITY) {
                c_r_estimate = c.c_r();
                c_r_std = c.c_r_std.unwrap_or(f32::NAN);
            }
            if let Ok(c) = model.calibrate(est.b_p_instant, None, Compensation::UNITY) {
                c_r_instant = c.c_r();
            }
        }
    }
    let slip = state.slip;
    TraceRow {
        t_s,
        phase,
        run,
        ref_l_mm_s: report.reference_mm_s.left,
        ref_r_mm_s: report.reference_mm_s.right,
        cmd_l_mm_s: report.command_mm_s.left,
        cmd_r_mm_s: report.command_mm_s.right,
        meas_l_mm_s: report.measured_mm_s.left,
        meas_r_mm_s: report.measured_mm_s.right,
        epsilon_mm_s: coupling.epsilon_mm_s,
        p_mm_s: coupling.proportional_mm_s,
        i_mm_s: coupling.integral_mm_s,
        x_mm: truth.x_mm,
        y_mm: truth.y_mm,
        heading_deg: truth.heading_wrapped_rad().to_degrees(),
        odo_x_mm: report.pose.x_mm,
        odo_y_mm: report.pose.y_mm,
        odo_heading_deg: report.pose.heading_wrapped_rad().to_degrees(),
        sonar_heading_deg: report
            .orientation
            .map_or(f32::NAN, |o| o.heading.rad.to_degrees()),
        contour_mm: e.map_or(f32::NAN, |e| e.contour_mm),
        orientation_deg: e.map_or(f32::NAN, |e| e.orientation_rad.to_degrees()),
        tracking_mm: e.map_or(f32::NAN, |e| e.tracking_mm),
        c_r_estimate,
        c_r_instant,
        c_r_std,
        c_r_in_force: in_force,
        mode,
        slip_l: slip.left,
        slip_r: slip.right,
        action: u8::try_from(report.action.rank()).unwrap_or(u8::MAX),
        faults: report.faults.bits(),
    }
}
