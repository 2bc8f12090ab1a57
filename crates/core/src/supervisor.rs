//! The hybrid supervisor: the 30 ms cross-coupled loop and the 500 ms
//! identifier on one schedule, and the decision to fix `C_R` and carry on
//! without the sonars (paper §4, "hybrid motion control").
//!
//! The supervisor is a pure state machine: the caller calls
//! [`Supervisor::step`] once per control period with the time, the track
//! speed references and measurements, and the latest sonar heading; the
//! supervisor runs the cross-coupled loop every call and the identifier
//! whenever an identification period has elapsed. It never reads a clock.
//!
//! # States and transitions
//!
//! While identifying, the gains in force when identification started (`C⁰`,
//! usually `C_R = 1`) stay in force: the orientation model is then
//! time-invariant and the identified `B_p` converts to `C_R` exactly
//! ([`crate::orientation_model`]).
//!
//! | from | condition (checked at identification ticks) | to | event |
//! |---|---|---|---|
//! | start | no stored calibration ([`Supervisor::identifying`]) | Identifying | — |
//! | start | a stored calibration ([`Supervisor::fixed`]) | Fixed | — |
//! | Identifying | identified for at least `min_identification`, the wall not flagged, the estimate has a spread, meets the [`Convergence`] rule (an absolute `std(C_R) ≤ c_r_tolerance` and, for an identifier of the gauge, `std(gauge) ≤ gauge_rel_tolerance·gauge`; or settled relative to its own uncertainty), `C_R` inside `c_r_range` and `B_p` not at its projection bound | Converged | [`Event::Converged`] |
//! | Identifying | no usable heading for `degrade_after` | Degraded(NoOrientationData) | [`Event::Degraded`] |
//! | Identifying | identifying for longer than `max_identification` | Degraded(NotConverged) | [`Event::Degraded`] |
//! | Degraded(NoOrientationData) | a usable heading arrives | Identifying (the identifier re-anchors; its estimate is kept) | [`Event::Resumed`] |
//! | Degraded(NotConverged) | the convergence condition becomes true | Converged | [`Event::Converged`] |
//! | Converged | each tick: the acceptable estimate refines the calibration | Converged | — |
//! | Converged | `refine_for` elapsed, or no usable heading for `degrade_after` (the wall ended) | Fixed with the calibration | [`Event::Fixed`] |
//! | any but Fixed | [`Supervisor::fix`] | Fixed: the converged calibration, else `C⁰` kept and the [`Refusal`] said; a wall the identifier's check flags ([`Identifier::wall_check`]) keeps `C⁰` whatever converged ([`Refusal::WallNotStraight`]) | [`Event::Fixed`] |
//! | any but Fixed | [`Supervisor::fix_unconverged`] (the caller's override) | Fixed: the converged calibration, else the current estimate if acceptable apart from its spread, else `C⁰` | [`Event::Fixed`] |
//! | Fixed | [`Supervisor::restart_identification`] | Identifying with `C⁰` = the gains in force | — |
//!
//! In Fixed the identifier is idle and headings are ignored: the robot
//! drives on the identified `C_R` without the sonars. The cross-coupled loop
//! runs in every state; nothing the identification side does (including an
//! identifier error) can stop it. Applying a calibration is bumpless
//! ([`CrossCoupledPi::set_compensation`]).
//!
//! # Timing
//!
//! `dt` for the control law is the measured time since the previous step,
//! clamped to `max_control_step` (the step output says when it was); a
//! step at the same or an earlier instant is an error. The identifier
//! receives the exact span since its previous tick and the integral of the
//! model input `u` over it, accumulated each control period from the
//! measured track speeds (or, as the paper writes it, from the reference:
//! see [`ModelInput`]). A period in which the reference was not straight
//! (the model `θ̇ = B_p·u` describes straight driving only) re-anchors the
//! identifier instead of feeding it.

use crate::cross_coupling::{Compensation, CouplingStep, CrossCoupledPi};
use crate::error::{Error, Result};
use crate::identifier::{Estimate, Heading, Identifier, IdentifierInput};
use crate::num::{non_negative_param, positive_param};
use crate::orientation_model::{Calibration, OrientationModel};
use crate::time::{Duration, Instant};
use crate::track_geometry::GeometryEstimate;
use crate::tracks::Tracks;

/// A plausible range of `C_R` (dimensionless).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CrRange {
    /// Smallest plausible `C_R`.
    pub min: f32,
    /// Largest plausible `C_R`.
    pub max: f32,
}

/// Where the identifier's model input `u` comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ModelInput {
    /// From the measured track speeds
    /// ([`OrientationModel::input_from_speeds_rad_s`]): immune to the
    /// droop of the drive loops under load.
    Measured,
    /// From the reference, as the paper writes Eq. 8
    /// ([`OrientationModel::input_rad_s`]): biased when the drive loops do
    /// not reach `K·u`.
    Reference,
}

/// Schedule and decision thresholds of the supervisor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SupervisorConfig {
    /// Nominal control period (the paper's 30 ms); used as `dt` of the first step.
    pub control_period: Duration,
    /// Identification period (the paper's 500 ms).
    pub identification_period: Duration,
    /// Longest `dt` given to the control law; a longer gap is clamped.
    pub max_control_step: Duration,
    /// A heading older than this at an identification tick is not used.
    pub heading_max_age: Duration,
    /// A motion-using identifier is fed a heading at most this often: the
    /// twin sonars complete a pair with every ping (every 40 ms), so
    /// consecutive pairs share a ping and their errors are correlated;
    /// headings at least one full pair apart (80 ms) are independent and
    /// carry the same information.
    pub heading_interval: Duration,
    /// No usable heading for this long: Identifying degrades, Converged fixes.
    pub degrade_after: Duration,
    /// Shortest identification before convergence may be declared.
    pub min_identification: Duration,
    /// Longest identification before it is declared not converged (`None`: no limit).
    pub max_identification: Option<Duration>,
    /// How convergence is judged.
    pub convergence: Convergence,
    /// [`Convergence::Tolerance`]: the identifier's own `std(C_R)` at most
    /// this (dimensionless), `> 0`.
    pub c_r_tolerance: f32,
    /// [`Convergence::Tolerance`] of an identifier that estimates the gauge
    /// as well: its `std(gauge)/gauge` at most this (dimensionless), `> 0`.
    pub gauge_rel_tolerance: f32,
    /// Plausible `C_R`; an estimate outside is never applied.
    pub c_r_range: CrRange,
    /// A reference counts as straight when `|R_L − R_R| ≤ straight_tolerance·max(|R_L|, |R_R|)`
    /// (dimensionless, `>= 0`).
    pub straight_tolerance: f32,
    /// After convergence, keep refining with the sonars this long, then fix
    /// (`None`: until the headings stop or [`Supervisor::fix`] is called).
    pub refine_for: Option<Duration>,
    /// Where the model input `u` comes from.
    pub model_input: ModelInput,
}

impl Default for SupervisorConfig {
    /// 30 ms / 500 ms schedule, `dt` clamped to 90 ms, headings used up to
    /// 250 ms old, degrade after 5 s without headings, converge after at
    /// least 10 s once `std(C_R) ≤ 5e-4` (and the gauge known to 0.2 %,
    /// when it is identified) with `C_R` in `[0.9, 1.1]`,
    /// straight within 1 %, refine for 10 s after convergence, model input
    /// from the measured speeds.
    fn default() -> Self {
        Self {
            control_period: Duration::from_millis(30),
            identification_period: Duration::from_millis(500),
            max_control_step: Duration::from_millis(90),
            heading_max_age: Duration::from_millis(250),
            heading_interval: Duration::from_millis(70),
            degrade_after: Duration::from_secs(5),
            min_identification: Duration::from_secs(10),
            max_identification: None,
            convergence: Convergence::Tolerance,
            c_r_tolerance: 5e-4,
            gauge_rel_tolerance: 2e-3,
            c_r_range: CrRange { min: 0.9, max: 1.1 },
            straight_tolerance: 0.01,
            refine_for: Some(Duration::from_secs(10)),
            model_input: ModelInput::Measured,
        }
    }
}

impl SupervisorConfig {
    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the first bad field.
    pub fn validate(&self) -> Result<()> {
        if self.control_period.is_zero() {
            return Err(Error::InvalidParameter("control_period"));
        }
        if self.identification_period < self.control_period {
            return Err(Error::InvalidParameter("identification_period"));
        }
        if self.max_control_step < self.control_period {
            return Err(Error::InvalidParameter("max_control_step"));
        }
        positive_param(self.c_r_tolerance, "c_r_tolerance")?;
        positive_param(self.gauge_rel_tolerance, "gauge_rel_tolerance")?;
        if let Convergence::Settled {
            window,
            sigmas,
            consistency,
        } = self.convergence
        {
            if window < self.identification_period {
                return Err(Error::InvalidParameter("convergence.window"));
            }
            positive_param(sigmas, "convergence.sigmas")?;
            if !(consistency.is_finite() && consistency >= 1.0) {
                return Err(Error::InvalidParameter("convergence.consistency"));
            }
        }
        let r = self.c_r_range;
        if !(r.min.is_finite() && r.max.is_finite() && r.min > 0.0 && r.min < r.max) {
            return Err(Error::InvalidParameter("c_r_range"));
        }
        non_negative_param(self.straight_tolerance, "straight_tolerance")?;
        Ok(())
    }
}

/// How the supervisor judges that an identification converged (beyond
/// `min_identification`, a plausible `C_R` and an estimate off its bound,
/// which every rule needs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Convergence {
    /// The identifier's `std(C_R)` at most `c_r_tolerance` (and, for an
    /// identifier of the gauge, `std(gauge)/gauge` at most
    /// `gauge_rel_tolerance`): an accuracy the caller requires. Whether an
    /// identification can reach it depends on its length and noise: the
    /// paper's procedure.
    Tolerance,
    /// Judged against the identifier's own uncertainty, not an absolute
    /// number: over the last `window` (at least one identification period)
    ///
    /// * the estimate moved by at most `sigmas` (`> 0`) of its current std,
    ///   for `C_R` and, when identified, the gauge (it has settled: a
    ///   transient or a drifting model moves it by more);
    /// * its std shrank (information arrived: a robot at rest settles
    ///   trivially and does not converge; for an identifier with a model
    ///   bound, the bound shrank: the consistency scaling is not
    ///   information);
    /// * for an identifier with a model bound
    ///   ([`Identifier::geometry`]),
    ///   its std is at most `consistency` (`>= 1`) times that bound, i.e. the
    ///   headings fit the noise model (a mean normalised innovation squared
    ///   of at most `consistency²`).
    ///
    /// The estimate's std is then whatever the identification achieved; the
    /// caller judges whether it is enough (the calibration carries it).
    Settled {
        /// Span over which the estimate must have settled.
        window: Duration,
        /// Largest move over `window`, in standard deviations.
        sigmas: f32,
        /// Largest ratio of the reported std to the model bound.
        consistency: f32,
    },
}

impl Convergence {
    /// [`Convergence::Settled`] over 10 s, within one standard deviation,
    /// the std at most 1.5 times the model bound.
    pub const SETTLED: Self = Self::Settled {
        window: Duration::from_secs(10),
        sigmas: 1.0,
        consistency: 1.5,
    };
}

/// What the estimate was at one identification tick, for
/// [`Convergence::Settled`]: `C_R` and its std, and the gauge and its std
/// (mm; zero when not identified).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Checkpoint {
    at: Instant,
    c_r: f32,
    c_r_std: f32,
    /// The std that only information shrinks: the model bound of an
    /// identifier that has one, else `c_r_std`.
    information_std: f32,
    gauge_mm: f32,
    gauge_std_mm: f32,
}

impl Checkpoint {
    /// The checkpoint of `c` at `at`, with the identifier's model bound
    /// `bound` of `std(C_R)` when it has one.
    fn of(at: Instant, c: &Calibration, bound: Option<f32>) -> Option<Self> {
        let c_r_std = c.c_r_std?;
        Some(Self {
            at,
            c_r: c.c_r(),
            c_r_std,
            information_std: bound.unwrap_or(c_r_std),
            gauge_mm: c.gauge_mm.unwrap_or(0.0),
            gauge_std_mm: c.gauge_std_mm.unwrap_or(0.0),
        })
    }

    /// `self` (now) has settled since `then`: moved by at most `sigmas` of
    /// its std, and information arrived. The model bound judges the
    /// information, not the reported std: a consistency scaling that
    /// relaxes as the noise is learnt shrinks the reported std of a robot
    /// at rest.
    fn settled_since(&self, then: &Self, sigmas: f32) -> bool {
        let within = |now: f32, before: f32, std: f32| libm::fabsf(now - before) <= sigmas * std;
        within(self.c_r, then.c_r, self.c_r_std)
            && within(self.gauge_mm, then.gauge_mm, self.gauge_std_mm)
            && self.information_std < then.information_std
    }
}

/// How many checkpoints [`Convergence::Settled`] keeps: one every half
/// window, so the oldest is between one and one and a half windows old.
const CHECKPOINTS: usize = 3;

/// Why [`Supervisor::fix`] kept the gains in force.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Refusal {
    /// An acceptable estimate exists but never met the convergence
    /// condition ([`Supervisor::fix_unconverged`] applies it).
    NotConverged,
    /// Nothing plausible was identified (no estimate, outside `c_r_range`,
    /// or at the identifier's projection bound).
    NothingAcceptable,
    /// The wall the sonars looked at is not straight enough for the
    /// accuracy asked: its shape may have moved `C_R` by more than that
    /// ([`Identifier::wall_check`], [`crate::wall_check`]). Never
    /// overridden: the calibration would be wrong, not just uncertain.
    WallNotStraight,
}

/// Why identification is degraded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum DegradedReason {
    /// No usable heading for `degrade_after`.
    NoOrientationData,
    /// `max_identification` elapsed without convergence.
    NotConverged,
}

/// The supervisor's state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Mode {
    /// Identifying `B_p` with the sonars; `C⁰` in force.
    Identifying,
    /// An acceptable calibration exists and is being refined; `C⁰` still in force.
    Converged,
    /// `C_R` fixed; sonars unused.
    Fixed,
    /// Identification wanted but not possible; `C⁰` in force.
    Degraded(DegradedReason),
}

/// Something that happened in a step, to log or to act on (for example, to
/// store the calibration once it is fixed).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Event {
    /// The convergence condition became true.
    Converged(Calibration),
    /// The gains are now fixed: `compensation` is in force; `calibration` is
    /// the identified result it came from (`None`: nothing acceptable was
    /// identified and `C⁰` was kept).
    Fixed {
        /// The gains now in force.
        compensation: Compensation,
        /// The identification behind them, if any.
        calibration: Option<Calibration>,
        /// Why no identification was applied, when none was.
        refused: Option<Refusal>,
    },
    /// Identification degraded.
    Degraded(DegradedReason),
    /// Identification resumed after a degradation.
    Resumed,
}

/// A heading with the time it was measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimedHeading {
    /// When the heading was measured.
    pub at: Instant,
    /// The heading relative to the wall.
    pub heading: Heading,
}

/// One control period's inputs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SupervisorInput {
    /// Now.
    pub now: Instant,
    /// Track speed references `R_L`, `R_R`, mm/s.
    pub reference: Tracks<f32>,
    /// Encoder track speeds at the nominal radius, mm/s.
    pub measured: Tracks<f32>,
    /// The latest sonar heading, if any.
    pub heading: Option<TimedHeading>,
}

/// One control period's outputs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SupervisorStep {
    /// The cross-coupled loop's step, with the commands for the drive loops.
    pub coupling: CouplingStep,
    /// The state after this step.
    pub mode: Mode,
    /// The `dt` given to the control law.
    pub dt: Duration,
    /// `true` when the measured `dt` exceeded `max_control_step` and was clamped.
    pub dt_clamped: bool,
    /// The identifier's estimate, when it ran in this step.
    pub identification: Option<Estimate>,
    /// What happened, if anything.
    pub event: Option<Event>,
}

/// The hybrid supervisor, generic over the identifier.
#[derive(Debug, Clone, PartialEq)]
pub struct Supervisor<I> {
    config: SupervisorConfig,
    model: OrientationModel,
    coupling: CrossCoupledPi,
    identifier: I,
    mode: Mode,
    in_force: Compensation,
    calibration: Option<Calibration>,
    last_step: Option<Instant>,
    last_identification: Option<Instant>,
    identifying_since: Option<Instant>,
    converged_at: Option<Instant>,
    last_usable_heading: Option<Instant>,
    last_reference: Option<Tracks<f32>>,
    u_integral: f32,
    interval_straight: bool,
    last_fed_heading: Option<Instant>,
    refusal: Option<Refusal>,
    /// Oldest first; for [`Convergence::Settled`].
    checkpoints: [Option<Checkpoint>; CHECKPOINTS],
}

impl<I: Identifier> Supervisor<I> {
    /// A supervisor that starts identifying, with the coupling loop's current
    /// gains as `C⁰`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] if the configuration or model is invalid.
    #[inline]
    pub fn identifying(
        config: SupervisorConfig,
        model: OrientationModel,
        coupling: CrossCoupledPi,
        identifier: I,
    ) -> Result<Self> {
        config.validate()?;
        model.validate()?;
        Ok(Self {
            config,
            model,
            in_force: coupling.compensation(),
            coupling,
            identifier,
            mode: Mode::Identifying,
            calibration: None,
            last_step: None,
            last_identification: None,
            identifying_since: None,
            converged_at: None,
            last_usable_heading: None,
            last_reference: None,
            u_integral: 0.0,
            interval_straight: true,
            last_fed_heading: None,
            refusal: None,
            checkpoints: [None; CHECKPOINTS],
        })
    }

    /// A supervisor that starts Fixed on stored gains (the paper's point:
    /// once identified, the robot runs without the sonars).
    ///
    /// # Errors
    /// As [`Supervisor::identifying`], and [`Error::InvalidParameter`]
    /// (`compensation`) if `C_R/C_L` is outside `c_r_range`.
    pub fn fixed(
        config: SupervisorConfig,
        model: OrientationModel,
        mut coupling: CrossCoupledPi,
        identifier: I,
        compensation: Compensation,
    ) -> Result<Self> {
        let range = config.c_r_range;
        if !(range.min..=range.max).contains(&compensation.ratio()) {
            return Err(Error::InvalidParameter("compensation"));
        }
        coupling.set_compensation(compensation);
        let mut s = Self::identifying(config, model, coupling, identifier)?;
        s.mode = Mode::Fixed;
        Ok(s)
    }

    /// The state.
    #[must_use]
    pub const fn mode(&self) -> Mode {
        self.mode
    }

    /// The gains in force.
    #[must_use]
    pub const fn compensation(&self) -> Compensation {
        self.coupling.compensation()
    }

    /// The best calibration so far (Converged), or the one fixed (Fixed).
    #[must_use]
    pub const fn calibration(&self) -> Option<Calibration> {
        self.calibration
    }

    /// The identifier.
    #[must_use]
    pub const fn identifier(&self) -> &I {
        &self.identifier
    }

    /// The identifier, for what its protocol needs from the mission (the
    /// leg of an out-and-back identification,
    /// [`crate::out_and_back::OutAndBack::set_leg`]).
    pub const fn identifier_mut(&mut self) -> &mut I {
        &mut self.identifier
    }

    /// `true` when the identifier's wall check flags the wall.
    fn wall_flagged(&self) -> bool {
        self.identifier.wall_check().is_some_and(|w| w.flagged)
    }

    /// The cross-coupled loop.
    #[must_use]
    pub const fn coupling(&self) -> &CrossCoupledPi {
        &self.coupling
    }

    /// The configuration.
    #[must_use]
    pub const fn config(&self) -> &SupervisorConfig {
        &self.config
    }

    /// One control period.
    ///
    /// # Errors
    /// * [`Error::TimeWentBackwards`] when `now` is before the previous step,
    ///   [`Error::InvalidTimeStep`] when it is the same instant;
    /// * the cross-coupled loop's [`Error::InvalidInput`] for bad references
    ///   or measurements.
    ///
    /// On error nothing changes; the caller holds its last command (or
    /// stops, see `command_limits`).
    pub fn step(&mut self, input: &SupervisorInput) -> Result<SupervisorStep> {
        // Bare-metal builds keep one function for every mode (flash is
        // their budget); hosted builds take the short one in Fixed.
        if cfg!(not(target_os = "none")) && self.mode == Mode::Fixed {
            self.step_fixed(input)
        } else {
            self.step_any(input)
        }
    }

    /// The time since the previous step (the nominal period at the first),
    /// the `dt` given to the control law, and the control law's step (with
    /// its inlined shortcut for the usual step if `inline_coupling`).
    #[inline(always)]
    fn control(
        &mut self,
        input: &SupervisorInput,
        inline_coupling: bool,
    ) -> Result<(Duration, Duration, CouplingStep)> {
        let measured_dt = match self.last_step {
            None => self.config.control_period,
            Some(last) => {
                input
                    .now
                    .checked_duration_since(last)
                    .ok_or(Error::TimeWentBackwards {
                        by_us: last.saturating_duration_since(input.now).as_micros(),
                    })?
            }
        };
        if measured_dt.is_zero() {
            return Err(Error::InvalidTimeStep {
                dt_us: 0,
                max_us: self.config.max_control_step.as_micros(),
            });
        }
        let dt = measured_dt.min(self.config.max_control_step);
        let coupling = if inline_coupling {
            self.coupling.step(input.reference, input.measured, dt)?
        } else {
            self.coupling
                .step_out_of_line(input.reference, input.measured, dt)?
        };
        Ok((measured_dt, dt, coupling))
    }

    /// A step in Fixed: only the coupling runs. The model input, the
    /// straightness of the interval and the headings serve the identifier,
    /// and [`Supervisor::restart_identification`] begins them afresh.
    #[inline(never)]
    fn step_fixed(&mut self, input: &SupervisorInput) -> Result<SupervisorStep> {
        let (measured_dt, dt, coupling) = self.control(input, true)?;
        self.last_step = Some(input.now);
        self.last_reference = Some(coupling.reference_mm_s);
        Ok(SupervisorStep {
            coupling,
            mode: Mode::Fixed,
            dt,
            dt_clamped: measured_dt > dt,
            identification: None,
            event: None,
        })
    }

    /// A step in any mode (the coupling out of line: one shortcut copy is
    /// enough); in Fixed, as [`Supervisor::step_fixed`].
    #[inline(never)]
    fn step_any(&mut self, input: &SupervisorInput) -> Result<SupervisorStep> {
        let (measured_dt, dt, coupling) = self.control(input, false)?;
        let dt_clamped = measured_dt > dt;
        if self.mode == Mode::Fixed {
            self.last_step = Some(input.now);
            self.last_reference = Some(coupling.reference_mm_s);
            return Ok(SupervisorStep {
                coupling,
                mode: Mode::Fixed,
                dt,
                dt_clamped,
                identification: None,
                event: None,
            });
        }

        // The reference of the previous step was in force during the elapsed
        // time, and the measured speeds are its averages over it.
        if let Some(r) = self.last_reference {
            let u = match self.config.model_input {
                ModelInput::Measured => self.model.input_from_speeds_rad_s(input.measured),
                ModelInput::Reference => self.model.input_rad_s(r),
            };
            self.u_integral += u * measured_dt.as_secs_f32();
            self.interval_straight &= self.is_straight(r);
        }
        let previous_step = self.last_step;
        self.last_step = Some(input.now);
        self.last_reference = Some(coupling.reference_mm_s);
        let heading = input.heading.filter(|h| self.is_usable(h, input.now));
        if let Some(h) = heading {
            self.last_usable_heading = Some(self.last_usable_heading.map_or(h.at, |t| t.max(h.at)));
        }
        if self.mode != Mode::Fixed
            && self.identifier.uses_motion()
            && let Some(prev) = previous_step
        {
            self.observe(prev, measured_dt, input.measured, heading);
        }

        let mut identification = None;
        let mut event = None;
        if self.mode != Mode::Fixed {
            match self.last_identification {
                None => self.start_identification(input.now),
                Some(last) => {
                    let span = input.now.saturating_duration_since(last);
                    if span >= self.config.identification_period {
                        identification = self.identify(span, heading.map(|h| h.heading));
                        self.last_identification = Some(input.now);
                        event = self.transition(input.now, identification);
                    }
                }
            }
        }
        Ok(SupervisorStep {
            coupling,
            mode: self.mode,
            dt,
            dt_clamped,
            identification,
            event,
        })
    }

    /// Ends identification now: applies the converged calibration, or keeps
    /// `C⁰` and says why ([`Refusal`]): an estimate that never met the
    /// convergence condition is not applied. Returns the [`Event::Fixed`]
    /// that says which. In Fixed already, changes nothing and returns the
    /// same kind of event.
    pub fn fix(&mut self) -> Event {
        self.fix_with(false)
    }

    /// As [`Supervisor::fix`], but when nothing converged, applies the
    /// current estimate if it is acceptable apart from its spread: the
    /// caller's explicit override, for an estimate it has judged itself.
    pub fn fix_unconverged(&mut self) -> Event {
        self.fix_with(true)
    }

    fn fix_with(&mut self, override_convergence: bool) -> Event {
        if self.mode != Mode::Fixed {
            self.refusal = None;
            // The wall is judged on everything seen, at the end: a
            // calibration that converged before the shape showed is dropped.
            if self.wall_flagged() {
                self.calibration = None;
                self.refusal = Some(Refusal::WallNotStraight);
            } else if self.calibration.is_none() {
                let estimate = self.identifier.estimate();
                let acceptable = (estimate.updates > 0)
                    .then(|| self.acceptable(&estimate, self.identifier.geometry().as_ref()))
                    .flatten();
                if override_convergence {
                    self.calibration = acceptable;
                }
                if self.calibration.is_none() {
                    self.refusal = Some(if acceptable.is_some() {
                        Refusal::NotConverged
                    } else {
                        Refusal::NothingAcceptable
                    });
                }
            }
            if let Some(c) = self.calibration {
                self.coupling.set_compensation(c.compensation);
            }
            self.mode = Mode::Fixed;
        }
        Event::Fixed {
            compensation: self.coupling.compensation(),
            calibration: self.calibration,
            refused: self.refusal,
        }
    }

    /// Feeds a motion-using identifier one control period: the measured
    /// distances, split at the instant of a new heading so that the heading
    /// meets the motion up to when it was measured. A heading older than
    /// the previous step is used at its start. Identifier errors lose that
    /// period's data, never control.
    fn observe(
        &mut self,
        previous: Instant,
        span: Duration,
        measured: Tracks<f32>,
        heading: Option<TimedHeading>,
    ) {
        let secs = span.as_secs_f32();
        let interval = self.config.heading_interval;
        let new = heading.filter(|h| {
            self.last_fed_heading.is_none_or(|t| {
                h.at.checked_duration_since(t)
                    .is_some_and(|d| d >= interval)
            })
        });
        let Some(h) = new else {
            let _ = self.identifier.observe_motion(measured.scale(secs), span);
            return;
        };
        let before = h.at.saturating_duration_since(previous).min(span);
        let after = span.saturating_sub(before);
        let _ = self
            .identifier
            .observe_motion(measured.scale(before.as_secs_f32()), before);
        let _ = self.identifier.observe_heading(h.heading);
        let _ = self
            .identifier
            .observe_motion(measured.scale(after.as_secs_f32()), after);
        self.last_fed_heading = Some(h.at);
    }

    /// Starts a new identification from Fixed (or restarts one), with the
    /// gains now in force as `C⁰` and a fresh identifier; the first
    /// identification tick is at the next [`Supervisor::step`].
    pub fn restart_identification(&mut self) {
        self.identifier.reset();
        self.in_force = self.coupling.compensation();
        self.calibration = None;
        self.mode = Mode::Identifying;
        self.last_identification = None;
        self.identifying_since = None;
        self.converged_at = None;
        self.last_usable_heading = None;
        self.last_fed_heading = None;
        self.refusal = None;
        self.checkpoints = [None; CHECKPOINTS];
    }

    fn start_identification(&mut self, now: Instant) {
        self.last_identification = Some(now);
        self.identifying_since = Some(now);
        self.u_integral = 0.0;
        self.interval_straight = true;
    }

    fn is_straight(&self, r: Tracks<f32>) -> bool {
        libm::fabsf(r.left - r.right) <= self.config.straight_tolerance * r.max_abs()
    }

    fn is_usable(&self, h: &TimedHeading, now: Instant) -> bool {
        let fresh = now
            .checked_duration_since(h.at)
            .is_some_and(|age| age <= self.config.heading_max_age);
        fresh
            && h.heading.rad.is_finite()
            && h.heading.std_rad.is_finite()
            && h.heading.std_rad > 0.0
    }

    /// Feeds the identifier one period; identifier errors count as "no
    /// estimate this tick" rather than stopping control.
    fn identify(&mut self, span: Duration, heading: Option<Heading>) -> Option<Estimate> {
        let secs = span.as_secs_f32();
        let u = if secs > 0.0 {
            self.u_integral / secs
        } else {
            0.0
        };
        let heading = if self.interval_straight || self.identifier.uses_motion() {
            heading
        } else {
            self.identifier.reanchor();
            None
        };
        self.u_integral = 0.0;
        self.interval_straight = true;
        self.identifier
            .update(&IdentifierInput {
                dt: span,
                u_rad_s: u,
                heading,
            })
            .ok()
    }

    fn transition(&mut self, now: Instant, estimate: Option<Estimate>) -> Option<Event> {
        let since = |t: Option<Instant>| t.map(|t| now.saturating_duration_since(t));
        let silent = since(self.last_usable_heading.or(self.identifying_since))
            .is_some_and(|d| d > self.config.degrade_after);
        // Only Identifying and Degraded(NotConverged) ask for convergence;
        // Converged needs the calibration alone (`acceptable`, once).
        let may_converge = matches!(
            self.mode,
            Mode::Identifying | Mode::Degraded(DegradedReason::NotConverged)
        );
        // The joint estimator's geometry is a mixture over its filters:
        // evaluated once per identification tick, for the calibration, the
        // consistency test and the checkpoint alike.
        let geometry = estimate
            .filter(|_| self.mode != Mode::Fixed)
            .and_then(|_| self.identifier.geometry());
        let candidate = estimate
            .filter(|_| may_converge)
            .and_then(|e| self.acceptable(&e, geometry.as_ref()));
        let converged = candidate.filter(|c| self.converged(now, c, geometry.as_ref()));
        if let Some(c) = &candidate {
            self.checkpoint(now, c, geometry.as_ref());
        }
        match self.mode {
            Mode::Fixed => None,
            Mode::Identifying | Mode::Degraded(DegradedReason::NotConverged)
                if converged.is_some() =>
            {
                self.calibration = converged;
                self.converged_at = Some(now);
                self.mode = Mode::Converged;
                converged.map(Event::Converged)
            }
            Mode::Identifying if silent => self.degrade(DegradedReason::NoOrientationData),
            Mode::Identifying => {
                let overdue = self
                    .config
                    .max_identification
                    .is_some_and(|max| since(self.identifying_since).is_some_and(|d| d > max));
                if overdue {
                    self.degrade(DegradedReason::NotConverged)
                } else {
                    None
                }
            }
            Mode::Degraded(DegradedReason::NoOrientationData) if !silent => {
                self.identifier.reanchor();
                self.mode = Mode::Identifying;
                Some(Event::Resumed)
            }
            Mode::Degraded(_) => None,
            Mode::Converged => {
                if let Some(c) = estimate.and_then(|e| self.acceptable(&e, geometry.as_ref())) {
                    self.calibration = Some(c);
                }
                let refined = self
                    .config
                    .refine_for
                    .is_some_and(|r| since(self.converged_at).is_some_and(|d| d >= r));
                (refined || silent).then(|| self.fix())
            }
        }
    }

    fn degrade(&mut self, reason: DegradedReason) -> Option<Event> {
        self.mode = Mode::Degraded(reason);
        Some(Event::Degraded(reason))
    }

    /// The calibration an estimate implies, if it is plausible: from the
    /// identified geometry when the identifier has one (its `C_R` is the
    /// radius ratio whatever the gains in force), else from `B_p` through
    /// the orientation model and the gains in force. `geometry` is the
    /// identifier's ([`Identifier::geometry`]), evaluated by the caller.
    fn acceptable(
        &self,
        estimate: &Estimate,
        geometry: Option<&GeometryEstimate>,
    ) -> Option<Calibration> {
        let c = match geometry {
            Some(g) => {
                let c_l = self.in_force.c_l();
                Calibration {
                    compensation: Compensation::new(c_l, c_l * g.geometry.c_r).ok()?,
                    rho: 1.0 / g.geometry.c_r,
                    c_r_std: Some(c_l * g.c_r_std),
                    b_p: g.gains.h,
                    in_force: self.in_force,
                    gauge_mm: Some(g.geometry.gauge_mm),
                    gauge_std_mm: Some(g.gauge_std_mm),
                }
            }
            None => self
                .model
                .calibrate(estimate.b_p, estimate.b_p_std, self.in_force)
                .ok()?,
        };
        let r = self.config.c_r_range;
        let inside = c.c_r() > r.min && c.c_r() < r.max;
        (inside && !estimate.at_bound && !self.wall_flagged()).then_some(c)
    }

    /// Whether the acceptable calibration `c` meets the convergence rule;
    /// `geometry` is the identifier's.
    fn converged(
        &self,
        now: Instant,
        c: &Calibration,
        geometry: Option<&GeometryEstimate>,
    ) -> bool {
        let long_enough = self
            .identifying_since
            .is_some_and(|t| now.saturating_duration_since(t) >= self.config.min_identification);
        long_enough
            && match self.config.convergence {
                Convergence::Tolerance => {
                    let tight = c.c_r_std.is_some_and(|s| s <= self.config.c_r_tolerance);
                    let gauge_tight = match (c.gauge_mm, c.gauge_std_mm) {
                        (Some(g), Some(s)) => s <= self.config.gauge_rel_tolerance * g,
                        (None, _) => true,
                        (Some(_), None) => false,
                    };
                    tight && gauge_tight
                }
                Convergence::Settled {
                    window,
                    sigmas,
                    consistency,
                } => {
                    let consistent =
                        geometry.is_none_or(|g| g.c_r_std <= consistency * g.c_r_std_bound);
                    let reference = self
                        .checkpoints
                        .iter()
                        .flatten()
                        .rev()
                        .find(|k| now.saturating_duration_since(k.at) >= window);
                    let settled = Checkpoint::of(now, c, geometry.map(|g| g.c_r_std_bound))
                        .zip(reference)
                        .is_some_and(|(n, then)| n.settled_since(then, sigmas));
                    consistent && settled
                }
            }
    }

    /// Keeps a checkpoint of `c` every half window for
    /// [`Convergence::Settled`]; `geometry` is the identifier's.
    fn checkpoint(&mut self, now: Instant, c: &Calibration, geometry: Option<&GeometryEstimate>) {
        let Convergence::Settled { window, .. } = self.config.convergence else {
            return;
        };
        let newest = self.checkpoints.iter().flatten().last().map(|k| k.at);
        let due = newest.is_none_or(|t| {
            now.saturating_duration_since(t) >= Duration::from_micros(window.as_micros() / 2)
        });
        let point = Checkpoint::of(now, c, geometry.map(|g| g.c_r_std_bound));
        if let (true, Some(k)) = (due, point) {
            // The oldest out, `k` in at the end, shifted by hand:
            // `rotate_left` links `memmove` (1.6 KB) into the firmware.
            let mut next = Some(k);
            for slot in self.checkpoints.iter_mut().rev() {
                next = core::mem::replace(slot, next);
            }
        }
    }
}
