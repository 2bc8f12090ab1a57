#![doc = include_str!("../README.md")]
#![no_std]
#![cfg_attr(
    not(test),
    deny(
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::panic,
        clippy::unreachable,
        clippy::todo,
        clippy::unimplemented,
        clippy::indexing_slicing,
        clippy::arithmetic_side_effects
    )
)]

pub mod calibration;

use crosstrack_core::command_limits::{CommandLimits, CommandShaper};
use crosstrack_core::cross_coupling::CouplingStep;
use crosstrack_core::dead_reckoning::{DeadReckoning, Pose};
use crosstrack_core::degraded::detect::{
    Consecutive, EncoderCheck, MotionLimits, Repeats, Stall, TickTiming, Timing,
};
use crosstrack_core::degraded::{Action, Fault, FaultSet, Monitor, MonitorConfig};
use crosstrack_core::identifier::{Heading, Identifier};
use crosstrack_core::independent::IndependentP;
use crosstrack_core::supervisor::{Supervisor, SupervisorInput, SupervisorStep, TimedHeading};
use crosstrack_core::time::{Duration, Instant};
use crosstrack_core::track_geometry::Geometry;
use crosstrack_core::tracks::Tracks;
use crosstrack_hal::orientation::{
    self, Echo, HeadingSample, HeadingSensor, NoHeading, OrientationSensor, SonarId,
};
use crosstrack_hal::track_drive::{self, Mode, TrackDrive};
use crosstrack_sonar::{Motion, Orientation, TwinSonar};

/// Which track.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Side {
    /// The left track.
    Left,
    /// The right track.
    Right,
}

/// What went wrong in a tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum ExecError {
    /// A drive failed; the executive tried to stop both.
    Drive {
        /// Which drive.
        side: Side,
        /// What kind of failure.
        kind: track_drive::ErrorKind,
    },
    /// A controller refused its input (see the core's error).
    Control(crosstrack_core::Error),
    /// `tick` before `start`.
    NotStarted,
}

impl core::fmt::Display for ExecError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Drive { side, kind } => write!(f, "{side:?} drive: {kind}"),
            Self::Control(e) => write!(f, "controller: {e}"),
            Self::NotStarted => f.write_str("executive not started"),
        }
    }
}

impl core::error::Error for ExecError {}

/// The controller the executive runs.
// One value lives in the executive for its whole life, and a no_std crate
// has no heap to box the larger variant into.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum Control<I> {
    /// The paper's hybrid controller: cross-coupled loop and identifier
    /// under the supervisor.
    Hybrid(Supervisor<I>),
    /// The paper's baseline: independent proportional loops.
    Independent(IndependentP),
}

/// Which heading the identifier is given.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum HeadingSource {
    /// The twin-sonar estimator's heading relative to the wall (the
    /// paper's).
    #[default]
    Sonar,
    /// The [`HeadingSensor`]'s (an IMU), relative to its reference: the
    /// robot must have been parallel to the path then.
    Sensor,
}

/// Schedule and geometry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExecutiveConfig {
    /// Control period (the paper's 30 ms): `dt` of the first tick.
    pub control_period: Duration,
    /// Gauge for odometry, mm (nominal): the odometry's gauge until an
    /// identified one is set ([`Executive::set_odometry_geometry`]).
    pub gauge_mm: f32,
    /// Command shaping.
    pub limits: CommandLimits,
    /// Most pings drained per tick (a babbling sensor cannot stall control).
    pub max_pings_per_tick: u8,
    /// The degraded-mode policy.
    pub monitor: MonitorConfig,
    /// Allowed lateness of a tick, fraction of the period (default 0.3).
    pub jitter: f32,
    /// Plausible track motion, for the encoder check.
    pub motion: MotionLimits,
    /// A saturated track slower than this, mm/s, is stalled (default 2)…
    pub stall_still_mm_s: f32,
    /// …after this long (default 1 s).
    pub stall_after: Duration,
    /// Periods in a row with a failed drive call before the drives are
    /// taken as failed (default 3).
    pub drive_failures: u32,
    /// Identical ranges in a row that make a sonar stuck (default 6).
    pub stuck_repeats: u32,
    /// Where the identifier's heading comes from (default the sonars).
    pub identify_with: HeadingSource,
}

impl Default for ExecutiveConfig {
    /// 30 ms, 600 mm gauge, default command limits, 16 pings per tick, the
    /// default degraded-mode policy, 30 % jitter, a stall after 1 s below
    /// 2 mm/s, drives failed after 3 periods, a sonar stuck after 6 repeats,
    /// the identifier on the sonars' heading.
    fn default() -> Self {
        Self {
            control_period: Duration::from_millis(30),
            gauge_mm: 600.0,
            limits: CommandLimits::default(),
            max_pings_per_tick: 16,
            monitor: MonitorConfig::default(),
            jitter: 0.3,
            motion: MotionLimits::default(),
            stall_still_mm_s: 2.0,
            stall_after: Duration::from_secs(1),
            drive_failures: 3,
            stuck_repeats: Repeats::DEFAULT_LIMIT,
            identify_with: HeadingSource::Sonar,
        }
    }
}

/// Everything one tick saw and did, for telemetry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Report {
    /// When the tick ran.
    pub now: Instant,
    /// Time since the previous tick.
    pub dt: Duration,
    /// Encoder track speeds at the nominal radius over the last period, mm/s.
    pub measured_mm_s: Tracks<f32>,
    /// Encoder track distances over the last period, mm.
    pub travelled_mm: Tracks<f32>,
    /// The shaped reference, mm/s.
    pub reference_mm_s: Tracks<f32>,
    /// The commands written to the drives, mm/s.
    pub command_mm_s: Tracks<f32>,
    /// The cross-coupled loop's step (hybrid control only).
    pub coupling: Option<CouplingStep>,
    /// The supervisor's step (hybrid control only).
    pub supervisor: Option<SupervisorStep>,
    /// The twin-sonar orientation, when current.
    pub orientation: Option<Orientation>,
    /// The heading sensor's heading (an IMU), when it has one.
    pub heading_sample: Option<HeadingSample>,
    /// The odometry pose.
    pub pose: Pose,
    /// Sonar errors seen in this tick (they never stop control).
    pub sonar_errors: u8,
    /// `true` when the heading sensor failed in this tick (it never stops
    /// control).
    pub heading_error: bool,
    /// `true` when the command shaper had no live target.
    pub timed_out: bool,
    /// The degraded-mode action applied in this tick.
    pub action: Action,
    /// The faults detected in this tick.
    pub faults: FaultSet,
}

/// The executive: the only place that ticks. `H` is an optional heading
/// sensor beside the sonars (none by default).
#[derive(Debug)]
pub struct Executive<L, R, S, I, H = NoHeading> {
    config: ExecutiveConfig,
    left: L,
    right: R,
    sonar: S,
    estimator: TwinSonar,
    heading: H,
    control: Control<I>,
    shaper: CommandShaper,
    odometry: DeadReckoning,
    /// The geometry the odometry and the estimator's motion use.
    geometry: Geometry,
    /// The geometry last taken from a fixed supervisor's calibration.
    adopted: Option<Geometry>,
    started: bool,
    last: Option<(Instant, Tracks<i64>)>,
    odometer_mm: f32,
    monitor: Monitor,
    timing: TickTiming,
    encoders: EncoderCheck,
    stall: Stall,
    drive_failures: Consecutive,
    stuck: [Repeats; 2],
    last_tick: Option<Instant>,
    last_measured: Tracks<f32>,
    last_command: Tracks<f32>,
}

impl<L, R, S, I> Executive<L, R, S, I>
where
    L: TrackDrive,
    R: TrackDrive,
    S: OrientationSensor,
    I: Identifier,
{
    /// An executive over two drives and a sonar pair, running `control`.
    ///
    /// # Errors
    /// [`ExecError::Control`] if the configuration is invalid.
    pub fn new(
        config: ExecutiveConfig,
        left: L,
        right: R,
        sonar: S,
        estimator: TwinSonar,
        control: Control<I>,
    ) -> Result<Self, ExecError> {
        Executive::with_heading(config, left, right, sonar, estimator, NoHeading, control)
    }
}

impl<L, R, S, I, H> Executive<L, R, S, I, H>
where
    L: TrackDrive,
    R: TrackDrive,
    S: OrientationSensor,
    I: Identifier,
    H: HeadingSensor,
{
    /// [`Executive::new`] with a heading sensor beside the sonars, polled
    /// every tick (see [`ExecutiveConfig::identify_with`]).
    ///
    /// # Errors
    /// [`ExecError::Control`] if the configuration is invalid.
    pub fn with_heading(
        config: ExecutiveConfig,
        left: L,
        right: R,
        sonar: S,
        estimator: TwinSonar,
        heading: H,
        control: Control<I>,
    ) -> Result<Self, ExecError> {
        let shaper = CommandShaper::new(config.limits).map_err(ExecError::Control)?;
        let odometry =
            DeadReckoning::new(config.gauge_mm, Pose::default()).map_err(ExecError::Control)?;
        if config.control_period.is_zero() {
            return Err(ExecError::Control(
                crosstrack_core::Error::InvalidParameter("control_period"),
            ));
        }
        let timing =
            TickTiming::new(config.control_period, config.jitter).map_err(ExecError::Control)?;
        let encoders = EncoderCheck::new(config.motion).map_err(ExecError::Control)?;
        let stall = Stall::new(
            config.limits.max_speed_mm_s,
            config.stall_still_mm_s,
            config.stall_after,
        )
        .map_err(ExecError::Control)?;
        Ok(Self {
            config,
            left,
            right,
            sonar,
            estimator,
            heading,
            control,
            shaper,
            odometry,
            geometry: Geometry::nominal(config.gauge_mm),
            adopted: None,
            started: false,
            last: None,
            odometer_mm: 0.0,
            monitor: Monitor::new(config.monitor),
            timing,
            encoders,
            stall,
            drive_failures: Consecutive::new(config.drive_failures),
            stuck: [Repeats::new(config.stuck_repeats); 2],
            last_tick: None,
            last_measured: Tracks::both(0.0),
            last_command: Tracks::both(0.0),
        })
    }

    /// Initialises both drives and enters proportional velocity mode.
    ///
    /// # Errors
    /// [`ExecError::Drive`] naming the drive that failed.
    pub fn start(&mut self) -> Result<(), ExecError> {
        fn up(d: &mut impl TrackDrive, side: Side) -> Result<(), ExecError> {
            d.initialise().map_err(|e| drive_error(side, &e))?;
            d.set_mode(Mode::ProportionalVelocity)
                .map_err(|e| drive_error(side, &e))
        }
        up(&mut self.left, Side::Left)?;
        up(&mut self.right, Side::Right)?;
        self.started = true;
        self.last = None;
        self.last_tick = None;
        self.encoders.reset();
        Ok(())
    }

    /// Sets the target track speeds, mm/s, received at `now`; the shaper
    /// ramps to it and times it out.
    ///
    /// # Errors
    /// [`ExecError::Control`] for a non-finite target or time going backwards.
    pub fn set_target(&mut self, now: Instant, target: Tracks<f32>) -> Result<(), ExecError> {
        self.shaper
            .set_target(now, target)
            .map_err(ExecError::Control)
    }

    /// One control period at `now`: read the encoders, check them, feed
    /// the sonar pings to the estimator, run the controller, write the
    /// commands — and let the degraded-mode monitor decide what of that is
    /// applied (see [`crosstrack_core::degraded`]).
    ///
    /// Faults do not end the tick: a failed drive call, an implausible
    /// encoder reading, a refused controller input or a late period is
    /// reported to the monitor, and the action in force (hold the last
    /// command, stop, latch) is applied; [`Report::action`] and
    /// [`Report::faults`] say what happened.
    ///
    /// # Errors
    /// [`ExecError::NotStarted`], or [`ExecError::Control`] when time went
    /// backwards (nothing is changed).
    pub fn tick(&mut self, now: Instant) -> Result<Report, ExecError> {
        if !self.started {
            return Err(ExecError::NotStarted);
        }
        let dt = match self.last_tick {
            None => self.config.control_period,
            Some(at) => now.checked_duration_since(at).ok_or(ExecError::Control(
                crosstrack_core::Error::TimeWentBackwards {
                    by_us: at.saturating_duration_since(now).as_micros(),
                },
            ))?,
        };
        let mut faults = FaultSet::EMPTY;
        if self.last_tick.is_some()
            && let Timing::Late { missed } = self.timing.classify(dt)
        {
            faults.insert(if missed >= 3 {
                Fault::MissedTicks
            } else {
                Fault::LateTick
            });
        }
        self.last_tick = Some(now);
        let mut drive_ok = true;

        // Encoders: a failed read or an implausible one holds the last
        // good speed and keeps the last good counts as the reference.
        let (l, r) = (self.left.position(), self.right.position());
        let (travelled, measured) = match (l, r, self.last) {
            (Ok(l), Ok(r), Some((at, before))) => {
                let span = now.saturating_duration_since(at).as_secs_f32();
                let travelled = Tracks::new(
                    distance_mm(l, before.left, self.left.counts_per_mm()),
                    distance_mm(r, before.right, self.right.counts_per_mm()),
                );
                let measured = if span > 0.0 {
                    travelled.scale(1.0 / span)
                } else {
                    self.last_measured
                };
                if self.encoders.observe(measured, span) {
                    faults.insert(Fault::EncoderImplausible);
                    (
                        self.last_measured.scale(dt.as_secs_f32()),
                        self.last_measured,
                    )
                } else {
                    self.last = Some((now, Tracks::new(l, r)));
                    (travelled, measured)
                }
            }
            (Ok(l), Ok(r), None) => {
                self.last = Some((now, Tracks::new(l, r)));
                (Tracks::both(0.0), Tracks::both(0.0))
            }
            _ => {
                drive_ok = false;
                faults.insert(Fault::DriveError);
                (
                    self.last_measured.scale(dt.as_secs_f32()),
                    self.last_measured,
                )
            }
        };
        self.last_measured = measured;
        // The tracks' true distances and speeds: the encoders' at the
        // nominal radius, split by the identified radius ratio (the same
        // values for the nominal geometry).
        let (ground, ground_mm_s) = (
            self.geometry.true_distances(travelled),
            self.geometry.true_distances(measured),
        );
        // Odometry refuses absurd steps; the pose then simply does not move.
        let pose = self
            .odometry
            .advance(ground)
            .unwrap_or_else(|_| self.odometry.pose());
        self.odometer_mm += ground.mean();

        let motion = Motion::new(
            ground_mm_s.mean(),
            ground_mm_s.difference() / self.geometry.gauge_mm,
        );
        let sonar_errors = self.drain_sonar(motion, &mut faults);
        let orientation = self.estimator.current(now);
        // Still: nothing commanded in the last period and nothing moving
        // (a gyro learns its bias then).
        let still =
            self.last_command.max_abs() == 0.0 && measured.max_abs() < self.config.stall_still_mm_s;
        let (heading_sample, heading_error) = match self.heading.heading(now, still) {
            Ok(sample) => (sample, false),
            Err(_) => (None, true),
        };
        let chosen = match self.config.identify_with {
            HeadingSource::Sonar => orientation.map(|o| TimedHeading {
                at: o.at,
                heading: o.heading,
            }),
            HeadingSource::Sensor => heading_sample.map(|h| TimedHeading {
                at: h.at,
                heading: Heading {
                    rad: h.rad,
                    std_rad: h.std_rad(),
                },
            }),
        };
        let wants_heading = matches!(&self.control, Control::Hybrid(sup)
            if matches!(sup.mode(), crosstrack_core::supervisor::Mode::Identifying
                | crosstrack_core::supervisor::Mode::Converged));
        if wants_heading && chosen.is_none() {
            faults.insert(Fault::SonarLost);
        }

        // The speeds measured over the period answer the command in force
        // during it: the last one written.
        if self.stall.observe(self.last_command, measured, dt) {
            faults.insert(Fault::Stall);
        }

        let shaped = self.shaper.step(now).map_err(ExecError::Control)?;
        let reference = shaped.command_mm_s;
        for fault in faults.iter() {
            self.monitor.report(fault, now);
        }
        let action = self.monitor.update(now);
        let heading = chosen.filter(|_| !action.freezes_identifier());

        let (command, coupling, supervisor) = match action {
            Action::Stop | Action::LatchedStop => {
                self.shaper.halt();
                (Tracks::both(0.0), None, None)
            }
            Action::HoldSpeed => (self.last_command, None, None),
            Action::Normal | Action::Warn | Action::FreezeIdentifier => {
                match self.control_step(now, reference, measured, heading) {
                    Ok(step) => step,
                    Err(_) => {
                        faults.insert(Fault::NonFinite);
                        self.monitor.report(Fault::NonFinite, now);
                        (self.last_command, None, None)
                    }
                }
            }
        };
        if action == Action::LatchedStop {
            // Output cut: the chips idle with the motor command at zero.
            drive_ok &= self.left.stop().is_ok();
            drive_ok &= self.right.stop().is_ok();
            self.started_idle();
        } else {
            drive_ok &= self.left.set_velocity(command.left).is_ok();
            drive_ok &= self.right.set_velocity(command.right).is_ok();
        }
        if !drive_ok {
            faults.insert(Fault::DriveError);
            self.monitor.report(Fault::DriveError, now);
        }
        if self.drive_failures.observe(drive_ok) {
            faults.insert(Fault::DriveFailed);
            self.monitor.report(Fault::DriveFailed, now);
        }
        self.last_command = command;
        self.adopt_fixed_geometry();
        Ok(Report {
            now,
            dt,
            measured_mm_s: measured,
            travelled_mm: travelled,
            reference_mm_s: reference,
            command_mm_s: command,
            coupling,
            supervisor,
            orientation,
            heading_sample,
            pose,
            sonar_errors,
            heading_error,
            timed_out: shaped.timed_out,
            action,
            faults,
        })
    }

    /// The controller's step; `Err` when it refused its input.
    #[allow(clippy::type_complexity)]
    fn control_step(
        &mut self,
        now: Instant,
        reference: Tracks<f32>,
        measured: Tracks<f32>,
        heading: Option<TimedHeading>,
    ) -> Result<(Tracks<f32>, Option<CouplingStep>, Option<SupervisorStep>), crosstrack_core::Error>
    {
        match &mut self.control {
            Control::Hybrid(sup) => {
                let step = sup.step(&SupervisorInput {
                    now,
                    reference,
                    measured,
                    heading,
                })?;
                Ok((step.coupling.command_mm_s, Some(step.coupling), Some(step)))
            }
            Control::Independent(loops) => Ok((loops.step(reference, measured)?, None, None)),
        }
    }

    /// Takes up the geometry of the calibration a hybrid supervisor fixed
    /// (in this tick, or through [`Executive::control_mut`]), once per
    /// calibration: from the next tick the odometry is calibrated. A
    /// calibration without a gauge, or one whose geometry is invalid (a
    /// supervisor never fixes one), leaves the geometry in force.
    fn adopt_fixed_geometry(&mut self) {
        let Control::Hybrid(sup) = &self.control else {
            return;
        };
        if sup.mode() != crosstrack_core::supervisor::Mode::Fixed {
            return;
        }
        let fixed = sup.calibration().as_ref().and_then(calibration::geometry);
        if fixed.is_some() && fixed != self.adopted {
            self.adopted = fixed;
            if let Some(g) = fixed {
                let _ = self.set_odometry_geometry(g);
            }
        }
    }

    /// After a latched stop the drives are idle: they must be started again
    /// (after [`Executive::acknowledge`]) before they follow commands.
    fn started_idle(&mut self) {
        self.last = None;
        self.encoders.reset();
    }

    /// Feeds every waiting ping to the estimator; returns the number of
    /// sensor errors (an overrun restarts the pairing).
    fn drain_sonar(&mut self, motion: Motion, faults: &mut FaultSet) -> u8 {
        let mut errors = 0_u8;
        for _ in 0..self.config.max_pings_per_tick {
            match self.sonar.poll() {
                Ok(Some(ping)) => {
                    if let Echo::Range(r) = ping.echo {
                        let i = match ping.sensor {
                            SonarId::Front => 0,
                            SonarId::Rear => 1,
                        };
                        if self.stuck.get_mut(i).is_some_and(|s| s.observe(r)) {
                            faults.insert(Fault::SonarSuspect);
                        }
                    }
                    if !faults.contains(Fault::SonarSuspect) {
                        let _ = self.estimator.update(ping, motion);
                    }
                }
                Ok(None) => break,
                Err(e) => {
                    errors = errors.saturating_add(1);
                    if orientation::Error::kind(&e) == orientation::ErrorKind::Overrun {
                        faults.insert(Fault::SonarOverrun);
                        self.estimator.reset();
                    } else {
                        faults.insert(Fault::SonarLost);
                        break;
                    }
                }
            }
        }
        errors
    }

    /// Turns the sonar estimator to a pair looking at `side` of the body
    /// (the same mounting, mirrored): after a turn that put the wall on the
    /// robot's other side, with the pair facing it (a second pair, or the
    /// same one turned). The estimator starts afresh (tracks, heading and
    /// counters).
    ///
    /// # Errors
    /// [`ExecError::Control`] if the mirrored configuration is refused (it
    /// never is for a configuration the estimator accepted); nothing changes.
    pub fn set_sonar_side(&mut self, side: crosstrack_sonar::WallSide) -> Result<(), ExecError> {
        let mut config = *self.estimator.config();
        config.mounting.wall_side = side;
        self.estimator = TwinSonar::new(config).map_err(|_| {
            ExecError::Control(crosstrack_core::Error::InvalidParameter("sonar.mounting"))
        })?;
        self.stuck = [Repeats::new(self.config.stuck_repeats); 2];
        Ok(())
    }

    /// The sonar estimator.
    #[must_use]
    pub const fn sonar_estimator(&self) -> &TwinSonar {
        &self.estimator
    }

    /// Emergency stop: the command drops to zero at once and both drives go
    /// idle; the robot does not move again until a new target.
    ///
    /// # Errors
    /// [`ExecError::Drive`] if a drive could not be stopped (cut power).
    pub fn stop(&mut self) -> Result<(), ExecError> {
        self.shaper.halt();
        let l = self.left.stop().map_err(|e| drive_error(Side::Left, &e));
        let r = self.right.stop().map_err(|e| drive_error(Side::Right, &e));
        self.started = false;
        l.and(r)
    }

    /// The controller.
    #[must_use]
    pub const fn control(&self) -> &Control<I> {
        &self.control
    }

    /// The controller, to fix or restart identification.
    pub fn control_mut(&mut self) -> &mut Control<I> {
        &mut self.control
    }

    /// The odometry pose.
    #[must_use]
    pub const fn pose(&self) -> Pose {
        self.odometry.pose()
    }

    /// The geometry the odometry (and the motion handed to the twin-sonar
    /// estimator) uses: the nominal one (`C_R` 1, [`ExecutiveConfig::gauge_mm`])
    /// until an identified one is set or taken up.
    #[must_use]
    pub const fn odometry_geometry(&self) -> Geometry {
        self.geometry
    }

    /// Calibrates the odometry: from the next tick, the encoder distances
    /// (at the nominal diameter) are split by `geometry`'s radius ratio
    /// `C_R/C_L` into the tracks' true distances
    /// ([`Geometry::true_distances`]) and turn the robot over its effective
    /// gauge, mm. The pose is kept. Give it the geometry of the record
    /// booted from ([`calibration::Boot::geometry`]); a hybrid supervisor
    /// that fixes an identified calibration with a gauge sets it itself.
    ///
    /// # Errors
    /// [`ExecError::Control`] ([`crosstrack_core::Error::InvalidParameter`]
    /// naming `c_r` or `gauge_mm`) for a geometry outside
    /// [`Geometry::validate`]'s ranges; nothing is changed.
    pub fn set_odometry_geometry(&mut self, geometry: Geometry) -> Result<(), ExecError> {
        geometry.validate().map_err(ExecError::Control)?;
        self.odometry = DeadReckoning::new(geometry.gauge_mm, self.odometry.pose())
            .map_err(ExecError::Control)?;
        self.geometry = geometry;
        Ok(())
    }

    /// Resets the odometry pose (a new run from a known place).
    ///
    /// # Errors
    /// [`ExecError::Control`] for a non-finite pose.
    pub fn reset_pose(&mut self, pose: Pose) -> Result<(), ExecError> {
        self.odometry.reset(pose).map_err(ExecError::Control)?;
        self.odometer_mm = 0.0;
        Ok(())
    }

    /// Distance travelled by the robot's centre by the encoders since start
    /// or the last [`Executive::reset_pose`], mm (at the true radii once an
    /// odometry geometry is set: [`Executive::set_odometry_geometry`]).
    #[must_use]
    pub const fn odometer_mm(&self) -> f32 {
        self.odometer_mm
    }

    /// The degraded-mode monitor (faults seen, time in each action).
    #[must_use]
    pub const fn monitor(&self) -> &Monitor {
        &self.monitor
    }

    /// An operator's acknowledgement of a latched stop at `now`: releases
    /// the latch and starts the drives again; the robot moves on the next
    /// fresh target.
    ///
    /// # Errors
    /// [`ExecError::Control`] while a latching fault is still active;
    /// [`ExecError::Drive`] if a drive cannot be started.
    pub fn acknowledge(&mut self, now: Instant) -> Result<(), ExecError> {
        self.monitor.acknowledge(now).map_err(ExecError::Control)?;
        self.shaper.halt();
        self.start()
    }

    /// The twin-sonar estimator.
    #[must_use]
    pub const fn estimator(&self) -> &TwinSonar {
        &self.estimator
    }

    /// The heading sensor (a board's fast loop updates a gyro through it
    /// between ticks).
    pub fn heading_mut(&mut self) -> &mut H {
        &mut self.heading
    }

    /// The sonar pair (a board's fast loop services a rangefinder pair
    /// through it between ticks).
    pub fn sonar_mut(&mut self) -> &mut S {
        &mut self.sonar
    }

    /// The two drives, for maintenance between ticks (a position preset,
    /// diagnostics). A position changed between ticks reads as motion: do
    /// it before the first tick after [`Executive::start`].
    pub fn drives_mut(&mut self) -> (&mut L, &mut R) {
        (&mut self.left, &mut self.right)
    }

    /// Gives the devices back.
    pub fn release(self) -> (L, R, S) {
        (self.left, self.right, self.sonar)
    }
}

fn drive_error(side: Side, e: &impl track_drive::Error) -> ExecError {
    ExecError::Drive {
        side,
        kind: e.kind(),
    }
}

/// The distance in mm between two unwrapped encoder counts.
fn distance_mm(now: i64, before: i64, counts_per_mm: f32) -> f32 {
    #[allow(clippy::cast_precision_loss)]
    let counts = now.saturating_sub(before) as f32;
    if counts_per_mm > 0.0 {
        counts / counts_per_mm
    } else {
        0.0
    }
}
