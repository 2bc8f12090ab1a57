//! The twin-sonar estimator: pings in, a heading relative to the wall with
//! its standard deviation, a wall distance, and a quality flag out.
//!
//! Feed every ping, oldest first, with the robot's [`Motion`] from odometry
//! ([`TwinSonar::update`], or [`TwinSonar::drain`] for a whole
//! [`OrientationSensor`]); ask [`TwinSonar::current`] for the heading when
//! the identifier runs. The geometry and the noise model are derived in
//! [`crate::geometry`].
//!
//! # What one ping does
//!
//! 1. **Time.** A ping stamped before the newest timestamp seen is rejected
//!    ([`Rejection::TimeWentBackwards`]) and changes nothing but a counter.
//!    So that a single corrupt timestamp far in the future cannot lock the
//!    estimator out, [`SonarConfig::resync_after`] consecutive such pings
//!    make it accept the new time line: tracks, orientation and reference are
//!    dropped (a *resync*) and the ping is processed. [`TwinSonar::update_at`]
//!    also rejects a ping stamped after the caller's `now`
//!    ([`Rejection::FromFuture`]), changing nothing.
//! 2. **Motion.** A [`Motion`] that is not finite or beyond
//!    [`SonarConfig::max_speed_mm_s`] / [`SonarConfig::max_yaw_rate_rad_s`]
//!    rejects the ping ([`Rejection::InvalidMotion`]); the time line does not
//!    advance, so the next ping's motion covers the gap.
//! 3. **Range gating.** [`Echo::None`], a NaN or infinite range, and a range
//!    outside `[min_range_mm, max_range_mm]` (inclusive; 450–2000 mm by
//!    default) are rejected and counted per sensor.
//! 4. **Outlier gate.** Each sensor keeps a *track*: its last accepted range.
//!    The new range is compared with the track propagated to the ping's
//!    instant by the motion (B5), using the last good heading carried forward
//!    by odometry. A difference beyond
//!    `max(gate_mm, gate_sigmas·σ_innovation)`, with
//!    `σ_innovation² = 2·σ_r² + (B7)`, rejects the echo as spurious. A track
//!    older than [`SonarConfig::track_timeout`] predicts nothing: the next
//!    in-range echo starts a new track ([`PingStatus::Acquired`]).
//! 5. **Re-lock.** Rejected echoes that agree with each other (each within
//!    the gate of the previous one, propagated) form a candidate. After
//!    [`SonarConfig::relock_after`] of them in a row the sensor re-locks onto
//!    the newest ([`PingStatus::Relocked`]): a real step in the wall is
//!    followed after `N` pings, while random spurious echoes, which do not
//!    agree with each other, essentially never re-lock. A new or re-locked
//!    track is trusted after [`SonarConfig::confirm_after`] consecutive
//!    consistent echoes; until then pairs that use it are
//!    [`Quality::Locking`].
//! 6. **Pairing.** An accepted range pairs with the other sensor's track if
//!    that is at most [`SonarConfig::max_pair_span`] older. The older range is
//!    propagated to the newer ping's instant (B5), linearised first about the
//!    raw pair's heading and then once more about the compensated one, and
//!    the pair gives the heading (B2), the wall distance (B3) and their
//!    standard deviations (B6–B8) at the newer ping's instant.
//!
//! # Trade-offs of the gate
//!
//! A wide gate tolerates wall texture, unmodelled motion and odometry errors,
//! but lets through spurious echoes that happen to land near the wall: for
//! echoes spread uniformly over the 1550 mm effective range, a fraction
//! `2·gate/1550` of them passes (2 % for the default 15 mm), each moving one
//! range by up to the gate and so the heading by up to `atan(gate/L)` (1°).
//! A narrow gate rejects more of them but also rejects genuine changes, which
//! then cost `N` pings of re-lock (N·80 ms with no pair from that sensor)
//! and, if the gate is narrower than the real noise, keeps re-locking. Small
//! `N` follows a real step sooner but re-locks onto bursts of consistent
//! false echoes (multipath from a fixed object); large `N` is the opposite.
//! A wall feature smaller than the gate is not an outlier: it shows as a
//! heading error of `atan(step/L)` while it lies between the sensors.
//!
//! # Steps in the wall
//!
//! When one sensor re-locks (a step in the wall passes the front sensor), the
//! two sensors see different wall sections and the pair's heading is off by
//! `atan(step/L)` — 6.8° for 100 mm — until the rear sensor passes the step
//! too, which no range gate can see. Odometry can: at a re-lock the last good
//! heading (if at most [`SonarConfig::step_reference_max_age`] old) becomes a
//! reference, carried forward by the odometry yaw rate. While a pair's
//! heading disagrees with it by more than
//! `max(step_tolerance_rad, 4·σ_θ)` the pair is [`Quality::WallStep`]. The
//! hold ends when they agree again (the other sensor has re-locked onto the
//! same section, or the obstacle has gone), or after
//! [`SonarConfig::step_hold_travel_mm`] of travel (by then a step would have
//! passed both sensors; a persistent disagreement means the wall itself
//! turned, and the new heading is accepted).
//!
//! # Quality and staleness
//!
//! Every produced [`Orientation`] carries the [`Quality`] it was produced
//! with; [`TwinSonar::quality`] says whether there is a good current one and
//! otherwise why not:
//!
//! | quality | meaning |
//! |---|---|
//! | [`Quality::Good`] | both tracks confirmed, heading plausible, no wall step; current for [`SonarConfig::max_age`] after its newer ping |
//! | [`Quality::NoData`] | nothing paired since start, reset or resync |
//! | [`Quality::Stale`] | the newest good orientation is older than `max_age` and nothing newer explains why |
//! | [`Quality::FromFuture`] | the query instant is before the orientation's |
//! | [`Quality::Missing`] | a sensor has no range within `max_pair_span` (it is silent) |
//! | [`Quality::NoEcho`], [`Quality::OutOfRange`], [`Quality::InvalidEcho`], [`Quality::Outlier`] | a sensor's latest echo was rejected for that reason |
//! | [`Quality::Locking`] | a sensor's track is new (start, dropout, re-lock) and not yet confirmed |
//! | [`Quality::WallStep`] | after that sensor re-locked the heading disagrees with odometry |
//! | [`Quality::Implausible`] | `|θ|` beyond [`SonarConfig::max_heading_rad`], or the geometry failed |
//! | [`Quality::InvalidMotion`] | the odometry supplied with the latest ping was unusable |
//!
//! [`TwinSonar::current`] returns an orientation only when it is good and
//! fresh, so the identifier freezes on anything else.

use core::fmt;

use crosstrack_core::identifier::Heading;
use crosstrack_core::time::{Duration, Instant};
use crosstrack_hal::orientation::{Echo, Error as _, ErrorKind, OrientationSensor, Ping, SonarId};

use crate::angle::{SinCos, Turn};
use crate::config::{ConfigError, Motion, SonarConfig};
use crate::num::{bump, secs_within};

/// Whether an orientation is usable, and if not, why.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Quality {
    /// Usable: both tracks confirmed, heading plausible, no wall step, fresh.
    Good,
    /// Nothing has been paired since start, reset or resync.
    NoData,
    /// The newest good orientation is older than `max_age`.
    Stale,
    /// The query instant is earlier than the orientation's.
    FromFuture,
    /// This sensor has no accepted range within `max_pair_span`: it is
    /// silent.
    Missing(SonarId),
    /// This sensor's latest ping had no echo.
    NoEcho(SonarId),
    /// This sensor's latest echo was outside the effective range.
    OutOfRange(SonarId),
    /// This sensor's latest echo was NaN or infinite.
    InvalidEcho(SonarId),
    /// This sensor's latest echo was rejected as spurious.
    Outlier(SonarId),
    /// This sensor's track is new (start, dropout or re-lock) and not yet
    /// confirmed.
    Locking(SonarId),
    /// After this sensor re-locked, the heading disagrees with the heading
    /// before the re-lock carried forward by odometry: a step in the wall
    /// between the sensors.
    WallStep(SonarId),
    /// `|θ|` beyond `max_heading_rad`, or the geometry could not be solved.
    Implausible,
    /// The motion supplied with the latest ping was not finite or beyond
    /// the plausible limits.
    InvalidMotion,
}

impl Quality {
    /// `true` for [`Quality::Good`].
    #[must_use]
    pub const fn is_good(self) -> bool {
        matches!(self, Self::Good)
    }

    /// The sensor the quality names, if any.
    #[must_use]
    pub const fn sensor(self) -> Option<SonarId> {
        match self {
            Self::Missing(s)
            | Self::NoEcho(s)
            | Self::OutOfRange(s)
            | Self::InvalidEcho(s)
            | Self::Outlier(s)
            | Self::Locking(s)
            | Self::WallStep(s) => Some(s),
            _ => None,
        }
    }
}

fn name(s: SonarId) -> &'static str {
    match s {
        SonarId::Front => "front",
        SonarId::Rear => "rear",
    }
}

impl fmt::Display for Quality {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::Good => f.write_str("good"),
            Self::NoData => f.write_str("no pair yet"),
            Self::Stale => f.write_str("stale"),
            Self::FromFuture => f.write_str("from the future"),
            Self::Missing(s) => write!(f, "{} sensor silent", name(s)),
            Self::NoEcho(s) => write!(f, "{} sensor: no echo", name(s)),
            Self::OutOfRange(s) => write!(f, "{} sensor: out of range", name(s)),
            Self::InvalidEcho(s) => write!(f, "{} sensor: invalid range", name(s)),
            Self::Outlier(s) => write!(f, "{} sensor: outlier", name(s)),
            Self::Locking(s) => write!(f, "{} sensor: locking", name(s)),
            Self::WallStep(s) => write!(f, "wall step after {} re-lock", name(s)),
            Self::Implausible => f.write_str("implausible heading"),
            Self::InvalidMotion => f.write_str("invalid motion"),
        }
    }
}

/// One heading and wall distance, from one pair of pings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Orientation {
    /// The heading `θ` relative to the wall, rad, positive counter-clockwise,
    /// with its 1-σ standard deviation (rad, `> 0`) from (B6, B7): the
    /// identifier's input.
    pub heading: Heading,
    /// Perpendicular distance of the body centre from the wall, mm (B3).
    pub wall_distance_mm: f32,
    /// 1-σ standard deviation of `wall_distance_mm`, mm (B8).
    pub wall_distance_std_mm: f32,
    /// The instant both are valid at: the newer ping's, µs since the epoch.
    pub at: Instant,
    /// Time between the pair's two pings, µs.
    pub span: Duration,
    /// How usable it was when produced.
    pub quality: Quality,
}

/// Why a ping was not used.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Rejection {
    /// [`Echo::None`].
    NoEcho,
    /// The range was outside `[min_range_mm, max_range_mm]` (including
    /// negative ranges).
    OutOfRange,
    /// The range was NaN or infinite.
    InvalidRange,
    /// The range disagreed with the sensor's track beyond the gate.
    Outlier,
    /// The ping was stamped before the newest timestamp seen.
    TimeWentBackwards,
    /// The ping was stamped after the caller's `now`.
    FromFuture,
    /// The motion was not finite or beyond the plausible limits.
    InvalidMotion,
}

impl fmt::Display for Rejection {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::NoEcho => "no echo",
            Self::OutOfRange => "range out of the effective range",
            Self::InvalidRange => "range not finite",
            Self::Outlier => "outlier",
            Self::TimeWentBackwards => "timestamp before the newest seen",
            Self::FromFuture => "timestamp in the future",
            Self::InvalidMotion => "invalid motion",
        })
    }
}

/// What happened to one ping.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PingStatus {
    /// Within the gate of the sensor's track: the track moved to it.
    Accepted,
    /// Started a new track (no track, or it had timed out): nothing to
    /// compare it with.
    Acquired,
    /// The sensor re-locked onto it after repeated consistent rejections.
    Relocked,
    /// Not used.
    Rejected(Rejection),
}

impl PingStatus {
    /// `true` when the range was used (accepted, acquired or re-locked).
    #[must_use]
    pub const fn is_used(self) -> bool {
        !matches!(self, Self::Rejected(_))
    }
}

/// The result of [`TwinSonar::update`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Update {
    /// What happened to the ping.
    pub status: PingStatus,
    /// The orientation this ping completed, of any quality; `None` when the
    /// ping was rejected or found no partner.
    pub orientation: Option<Orientation>,
    /// `true` when this ping resynchronised the time line (see the module
    /// documentation).
    pub resynced: bool,
}

impl Update {
    /// The produced orientation if it is [`Quality::Good`].
    #[must_use]
    pub fn good(&self) -> Option<Orientation> {
        self.orientation.filter(|o| o.quality.is_good())
    }

    const fn rejected(rejection: Rejection, resynced: bool) -> Self {
        Self {
            status: PingStatus::Rejected(rejection),
            orientation: None,
            resynced,
        }
    }
}

/// Diagnostic counts for one sensor (saturating at `u32::MAX`). Pings
/// rejected for their time or motion are counted in [`Counters`] only; for
/// the others `pings = used + no_echo + out_of_range + invalid + outliers`,
/// with `used` counting the accepted, acquired and re-locked ones.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct SensorCounters {
    /// Pings that passed the time and motion checks.
    pub pings: u32,
    /// Ranges used (accepted, acquired or re-locked).
    pub used: u32,
    /// Of `used`: new tracks started.
    pub acquired: u32,
    /// Of `used`: re-locks.
    pub relocks: u32,
    /// Pings without echo.
    pub no_echo: u32,
    /// Ranges outside the effective range.
    pub out_of_range: u32,
    /// NaN or infinite ranges.
    pub invalid: u32,
    /// Ranges rejected by the outlier gate.
    pub outliers: u32,
}

impl SensorCounters {
    /// All counts zero.
    pub const ZERO: Self = Self {
        pings: 0,
        used: 0,
        acquired: 0,
        relocks: 0,
        no_echo: 0,
        out_of_range: 0,
        invalid: 0,
        outliers: 0,
    };
}

/// Diagnostic counts (saturating at `u32::MAX`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Counters {
    /// The front sensor's.
    pub front: SensorCounters,
    /// The rear sensor's.
    pub rear: SensorCounters,
    /// Pings stamped before the newest timestamp seen.
    pub backwards: u32,
    /// Pings stamped after the caller's `now`.
    pub future: u32,
    /// Pings with unusable motion.
    pub invalid_motion: u32,
    /// Time-line resynchronisations.
    pub resyncs: u32,
    /// Orientations produced, of any quality.
    pub orientations: u32,
    /// Of `orientations`: good ones.
    pub good: u32,
    /// Of `orientations`: flagged [`Quality::WallStep`].
    pub wall_step: u32,
    /// Of `orientations`: flagged [`Quality::Locking`].
    pub locking: u32,
    /// Pairs that were implausible (produced as [`Quality::Implausible`],
    /// or dropped because the geometry failed).
    pub implausible: u32,
    /// Used ranges that found no partner within `max_pair_span`.
    pub unpaired: u32,
    /// Calls of [`TwinSonar::restart`] (including overruns).
    pub restarts: u32,
    /// Overruns reported by a drained sensor.
    pub overruns: u32,
    /// Other errors reported by a drained sensor.
    pub sensor_errors: u32,
    /// Calls of [`TwinSonar::reset`].
    pub resets: u32,
}

impl Counters {
    /// The counts of `sensor`.
    #[must_use]
    pub const fn sensor(&self, sensor: SonarId) -> &SensorCounters {
        match sensor {
            SonarId::Front => &self.front,
            SonarId::Rear => &self.rear,
        }
    }

    fn sensor_mut(&mut self, sensor: SonarId) -> &mut SensorCounters {
        match sensor {
            SonarId::Front => &mut self.front,
            SonarId::Rear => &mut self.rear,
        }
    }
}

/// What [`TwinSonar::drain`] did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Drained {
    /// Pings polled and fed to the estimator.
    pub pings: u16,
    /// Orientations produced, of any quality.
    pub orientations: u16,
    /// Of `orientations`: good ones.
    pub good: u16,
    /// Overruns reported (each restarted the pairing).
    pub overruns: u16,
    /// `true` when draining stopped at [`TwinSonar::MAX_DRAIN`] polls with
    /// the sensor still returning something.
    pub truncated: bool,
    /// The last orientation produced, of any quality.
    pub last: Option<Orientation>,
}

/// A sensor error other than an overrun stopped [`TwinSonar::drain`].
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("orientation sensor failed: {kind}")]
pub struct DrainError {
    /// The sensor's error, by kind.
    pub kind: ErrorKind,
    /// What was drained before the error.
    pub drained: Drained,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Track {
    range_mm: f32,
    at: Instant,
    confirmations: u8,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Candidate {
    range_mm: f32,
    at: Instant,
    count: u8,
}

#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct SensorState {
    track: Option<Track>,
    candidate: Option<Candidate>,
    last_rejection: Option<Rejection>,
}

/// The last good heading: `φ` (rad, toward the wall) at `at`, with its sine
/// and cosine (those of the pair's slope, kept so that carrying the
/// reference forward on every ping needs no square root).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Reference {
    phi: f32,
    sc: SinCos,
    at: Instant,
}

/// What every ping needs of the configuration, computed once.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Derived {
    /// `x_i` of the front and rear sensors, mm.
    front_x_mm: f32,
    rear_x_mm: f32,
    /// `σ_r²`, mm².
    range_var_mm2: f32,
    /// `2·σ_r²`, mm²: the variance of the difference of two ranges.
    range_pair_var_mm2: f32,
}

impl Derived {
    const fn of(config: &SonarConfig) -> Self {
        Self {
            front_x_mm: config.mounting.sensor_x_mm(SonarId::Front),
            rear_x_mm: config.mounting.sensor_x_mm(SonarId::Rear),
            range_var_mm2: config.range_std_mm * config.range_std_mm,
            range_pair_var_mm2: 2.0 * config.range_std_mm * config.range_std_mm,
        }
    }

    /// `x_i` of `sensor`, mm.
    const fn x_mm(&self, sensor: SonarId) -> f32 {
        match sensor {
            SonarId::Front => self.front_x_mm,
            SonarId::Rear => self.rear_x_mm,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Hold {
    sensor: SonarId,
    travel_mm: f32,
}

const fn other(s: SonarId) -> SonarId {
    match s {
        SonarId::Front => SonarId::Rear,
        SonarId::Rear => SonarId::Front,
    }
}

/// The twin-sonar orientation estimator (see the module documentation).
///
/// ```
/// use crosstrack_sonar::{Echo, Instant, Motion, Ping, SonarId, SonarConfig, TwinSonar};
///
/// let mut sonar = TwinSonar::new(SonarConfig::default())?;
/// let ping = |sensor, ms, mm| Ping { sensor, at: Instant::from_millis(ms), echo: Echo::Range(mm) };
/// // Parallel to the wall at 700 mm, standing still.
/// for k in 0..4 {
///     sonar.update(ping(SonarId::Front, 80 * k, 700.0), Motion::STILL);
///     sonar.update(ping(SonarId::Rear, 80 * k + 40, 700.0), Motion::STILL);
/// }
/// let o = sonar.current(Instant::from_millis(300)).expect("good and fresh");
/// assert!(o.heading.rad.abs() < 1e-6);
/// assert!((o.wall_distance_mm - 700.0).abs() < 1e-3);
/// // 250 ms after the last ping it is stale.
/// assert!(sonar.current(Instant::from_millis(530)).is_none());
/// # Ok::<(), crosstrack_sonar::ConfigError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct TwinSonar {
    config: SonarConfig,
    derived: Derived,
    front: SensorState,
    rear: SensorState,
    last_time: Option<Instant>,
    backwards_run: u8,
    latest: Option<Orientation>,
    problem: Option<Quality>,
    reference: Option<Reference>,
    /// `φ` turned since the reference, by odometry, rad.
    yaw_since_reference: f32,
    hold: Option<Hold>,
    counters: Counters,
}

impl TwinSonar {
    /// Most polls one [`TwinSonar::drain`] makes (2.5 s of pings at the
    /// paper's rate), so that a sensor that never runs dry cannot hang the
    /// caller.
    pub const MAX_DRAIN: u16 = 64;

    /// An estimator with no tracks and no orientation.
    ///
    /// # Errors
    /// The first problem [`SonarConfig::validate`] finds.
    pub fn new(config: SonarConfig) -> Result<Self, ConfigError> {
        config.validate()?;
        Ok(Self::fresh(config))
    }

    const fn fresh(config: SonarConfig) -> Self {
        Self {
            derived: Derived::of(&config),
            config,
            front: SensorState {
                track: None,
                candidate: None,
                last_rejection: None,
            },
            rear: SensorState {
                track: None,
                candidate: None,
                last_rejection: None,
            },
            last_time: None,
            backwards_run: 0,
            latest: None,
            problem: None,
            reference: None,
            yaw_since_reference: 0.0,
            hold: None,
            counters: Counters {
                front: SensorCounters::ZERO,
                rear: SensorCounters::ZERO,
                backwards: 0,
                future: 0,
                invalid_motion: 0,
                resyncs: 0,
                orientations: 0,
                good: 0,
                wall_step: 0,
                locking: 0,
                implausible: 0,
                unpaired: 0,
                restarts: 0,
                overruns: 0,
                sensor_errors: 0,
                resets: 0,
            },
        }
    }

    /// The configuration.
    #[must_use]
    pub const fn config(&self) -> &SonarConfig {
        &self.config
    }

    /// The diagnostic counters.
    #[must_use]
    pub const fn counters(&self) -> &Counters {
        &self.counters
    }

    /// Sets every counter to zero.
    pub fn clear_counters(&mut self) {
        self.counters = Counters::default();
    }

    /// Back to the state of [`TwinSonar::new`] (tracks, orientation, time
    /// line, reference all dropped), keeping the counters; counted in
    /// [`Counters::resets`]. Use it when the robot was moved by hand.
    pub fn reset(&mut self) {
        let counters = self.counters;
        *self = Self::fresh(self.config);
        self.counters = counters;
        bump(&mut self.counters.resets);
    }

    /// Restarts the pairing, as after lost pings (an overrun): both tracks
    /// and re-lock candidates are dropped, so the next ranges acquire anew
    /// and are [`Quality::Locking`] until confirmed. The latest orientation
    /// (current until `max_age` passes or a newer pair replaces it), the time
    /// line and the heading reference are kept.
    pub fn restart(&mut self) {
        self.front = SensorState::default();
        self.rear = SensorState::default();
        self.hold = None;
        bump(&mut self.counters.restarts);
    }

    /// The newest orientation produced, of any quality and age.
    #[must_use]
    pub const fn latest(&self) -> Option<Orientation> {
        self.latest
    }

    /// The newest orientation if it is [`Quality::Good`] and its newer ping
    /// is at most `max_age` before `now` (and not after it).
    #[must_use]
    pub fn current(&self, now: Instant) -> Option<Orientation> {
        let o = self.latest?;
        let fresh = o.at <= now && now.saturating_duration_since(o.at) <= self.config.max_age;
        (o.quality.is_good() && fresh).then_some(o)
    }

    /// [`Quality::Good`] when [`TwinSonar::current`] has an orientation at
    /// `now`, otherwise the most specific reason it has none (see the table
    /// in the module documentation).
    #[must_use]
    pub fn quality(&self, now: Instant) -> Quality {
        match self.latest {
            Some(o) if o.at > now => Quality::FromFuture,
            Some(_) if self.current(now).is_some() => Quality::Good,
            Some(_) => self.problem.unwrap_or(Quality::Stale),
            None => self.problem.unwrap_or(Quality::NoData),
        }
    }

    /// [`TwinSonar::update`], after rejecting a ping stamped after `now`
    /// ([`Rejection::FromFuture`]; nothing but a counter changes).
    pub fn update_at(&mut self, ping: Ping, motion: Motion, now: Instant) -> Update {
        if ping.at > now {
            bump(&mut self.counters.future);
            return Update::rejected(Rejection::FromFuture, false);
        }
        self.update(ping, motion)
    }

    /// Feeds one ping, with the robot's motion since the previous ping
    /// (assumed constant over the pair's span). Never fails: bad input is a
    /// [`PingStatus::Rejected`] with the reason, counted, and leaves the
    /// estimator as it was (see the module documentation for the rules).
    pub fn update(&mut self, ping: Ping, motion: Motion) -> Update {
        let mut resynced = false;
        if let Some(last) = self.last_time
            && ping.at < last
        {
            bump(&mut self.counters.backwards);
            self.backwards_run = self.backwards_run.saturating_add(1);
            if self.backwards_run < self.config.resync_after {
                return Update::rejected(Rejection::TimeWentBackwards, false);
            }
            self.resync();
            resynced = true;
        }
        self.backwards_run = 0;
        if !self.config.motion_within_limits(motion) {
            bump(&mut self.counters.invalid_motion);
            self.problem = Some(Quality::InvalidMotion);
            return Update::rejected(Rejection::InvalidMotion, resynced);
        }
        let dt_s = self.last_time.map_or(0.0, |last| {
            ping.at.saturating_duration_since(last).as_secs_f32()
        });
        self.advance(motion, dt_s);
        self.last_time = Some(ping.at);

        let sensor = ping.sensor;
        bump(&mut self.counters.sensor_mut(sensor).pings);
        let range = match self.classify(ping.echo) {
            Ok(r) => r,
            Err(rejection) => return self.reject_echo(sensor, rejection, resynced),
        };
        let status = self.gate(sensor, range, ping.at, motion);
        if let PingStatus::Rejected(rejection) = status {
            return self.reject_echo(sensor, rejection, resynced);
        }
        self.state_mut(sensor).last_rejection = None;
        let c = self.counters.sensor_mut(sensor);
        bump(&mut c.used);
        match status {
            PingStatus::Acquired => bump(&mut c.acquired),
            PingStatus::Relocked => bump(&mut c.relocks),
            _ => {}
        }
        if status == PingStatus::Relocked {
            self.start_hold(sensor, ping.at);
        }
        let orientation = self.pair(sensor, range, ping.at, motion);
        Update {
            status,
            orientation,
            resynced,
        }
    }

    /// Polls `sensor` until it returns `None` (at most
    /// [`TwinSonar::MAX_DRAIN`] times), feeding each ping to
    /// [`TwinSonar::update_at`] with `motion` and `now`. An
    /// [`ErrorKind::Overrun`] (pings were lost) [restarts](TwinSonar::restart)
    /// the pairing and draining continues.
    ///
    /// # Errors
    /// Any other sensor error stops draining: [`DrainError`] with its kind
    /// and what was drained before it. The estimator keeps what it learnt.
    pub fn drain<S: OrientationSensor + ?Sized>(
        &mut self,
        sensor: &mut S,
        motion: Motion,
        now: Instant,
    ) -> Result<Drained, DrainError> {
        let mut drained = Drained::default();
        for _ in 0..Self::MAX_DRAIN {
            match sensor.poll() {
                Ok(None) => return Ok(drained),
                Ok(Some(ping)) => {
                    let update = self.update_at(ping, motion, now);
                    drained.pings = drained.pings.saturating_add(1);
                    if let Some(o) = update.orientation {
                        drained.orientations = drained.orientations.saturating_add(1);
                        if o.quality.is_good() {
                            drained.good = drained.good.saturating_add(1);
                        }
                        drained.last = Some(o);
                    }
                }
                Err(e) => match e.kind() {
                    ErrorKind::Overrun => {
                        bump(&mut self.counters.overruns);
                        drained.overruns = drained.overruns.saturating_add(1);
                        self.restart();
                    }
                    kind => {
                        bump(&mut self.counters.sensor_errors);
                        return Err(DrainError { kind, drained });
                    }
                },
            }
        }
        drained.truncated = true;
        Ok(drained)
    }

    fn state(&self, sensor: SonarId) -> &SensorState {
        match sensor {
            SonarId::Front => &self.front,
            SonarId::Rear => &self.rear,
        }
    }

    fn state_mut(&mut self, sensor: SonarId) -> &mut SensorState {
        match sensor {
            SonarId::Front => &mut self.front,
            SonarId::Rear => &mut self.rear,
        }
    }

    /// Accepts a new time line: everything tied to the old one is dropped.
    fn resync(&mut self) {
        self.front = SensorState::default();
        self.rear = SensorState::default();
        self.last_time = None;
        self.backwards_run = 0;
        self.latest = None;
        self.problem = None;
        self.reference = None;
        self.yaw_since_reference = 0.0;
        self.hold = None;
        bump(&mut self.counters.resyncs);
    }

    /// Integrates odometry over `dt_s` seconds for the wall-step reference.
    fn advance(&mut self, motion: Motion, dt_s: f32) {
        let s = self.config.mounting.wall_side.sign();
        let yaw = self.yaw_since_reference + s * motion.yaw_rate_rad_s * dt_s;
        // A reference older than a few seconds is unused; keep the sum bounded.
        self.yaw_since_reference = if yaw.is_finite() { yaw } else { 0.0 };
        if let Some(hold) = &mut self.hold {
            let travel = hold.travel_mm + motion.speed_mm_s.abs() * dt_s;
            hold.travel_mm = if travel.is_finite() { travel } else { f32::MAX };
        }
    }

    fn classify(&self, echo: Echo) -> Result<f32, Rejection> {
        // The validated limits are finite, so the range test alone passes
        // no NaN or infinity; telling those apart waits for a failure.
        match echo {
            Echo::None => Err(Rejection::NoEcho),
            Echo::Range(r) if r >= self.config.min_range_mm && r <= self.config.max_range_mm => {
                Ok(r)
            }
            Echo::Range(r) if r.is_finite() => Err(Rejection::OutOfRange),
            Echo::Range(_) => Err(Rejection::InvalidRange),
        }
    }

    fn reject_echo(&mut self, sensor: SonarId, rejection: Rejection, resynced: bool) -> Update {
        let c = self.counters.sensor_mut(sensor);
        match rejection {
            Rejection::NoEcho => bump(&mut c.no_echo),
            Rejection::OutOfRange => bump(&mut c.out_of_range),
            Rejection::InvalidRange => bump(&mut c.invalid),
            _ => bump(&mut c.outliers),
        }
        self.state_mut(sensor).last_rejection = Some(rejection);
        self.problem = Some(reason(sensor, Some(rejection)));
        Update::rejected(rejection, resynced)
    }

    /// The toward-wall angle `φ` (rad) at the current ping, with its sine
    /// and cosine: the last good heading carried forward by odometry, or 0
    /// (parallel) without one. (A turn beyond ±π gives NaN sines, but then
    /// `|φ| > 1.4` and nothing is propagated with it.)
    fn heading_hint(&self, at: Instant) -> (f32, SinCos) {
        match self.reference {
            Some(r) if at.saturating_duration_since(r.at) <= self.config.step_reference_max_age => {
                let yaw = self.yaw_since_reference;
                let sc = r.sc.turned(&Turn::new(yaw));
                (r.phi + yaw, sc)
            }
            _ => (0.0, SinCos::ZERO),
        }
    }

    /// `range_mm` of `sensor` at `then` carried to `now` (mm), with the gate
    /// half-width (mm) for comparing a new range with it; `None` when `then`
    /// is more than [`SonarConfig::track_timeout`] before `now`.
    fn predict(
        &self,
        sensor: SonarId,
        range_mm: f32,
        then: Instant,
        now: Instant,
        motion: Motion,
    ) -> Option<(f32, f32)> {
        let cfg = &self.config;
        let m = &cfg.mounting;
        let tau = secs_within(now, then, cfg.track_timeout)?;
        let (phi_now, sc_now) = self.heading_hint(now);
        let turn = m.turn(motion, tau);
        let x_i = self.derived.x_mm(sensor);
        let travel_mm = motion.speed_mm_s * tau;
        let predicted = m.propagate_to(x_i, range_mm, phi_now, sc_now, &turn, travel_mm)?;
        // |φ| <= 1.4 here (checked by the propagation): cos φ >= 0.17.
        let var = self.derived.range_pair_var_mm2
            + m.propagation_var_at(
                x_i,
                predicted,
                sc_now.sin / sc_now.cos,
                tau,
                cfg.speed_std_mm_s,
                cfg.yaw_rate_std_rad_s,
            );
        let sigma = crosstrack_fpu::sqrtf(var);
        let gate = if cfg.gate_sigmas * sigma > cfg.gate_mm {
            cfg.gate_sigmas * sigma
        } else {
            cfg.gate_mm
        };
        // `predicted` is finite (the propagation checked it); an infinite
        // variance would give an infinite gate.
        gate.is_finite().then_some((predicted, gate))
    }

    /// The outlier gate and the re-lock rule for a range within the
    /// effective range.
    fn gate(&mut self, sensor: SonarId, range_mm: f32, at: Instant, motion: Motion) -> PingStatus {
        let prediction = self.state(sensor).track.and_then(|t| {
            self.predict(sensor, t.range_mm, t.at, at, motion)
                .map(|p| (t, p))
        });
        let Some((track, (predicted, gate))) = prediction else {
            *self.state_mut(sensor) = SensorState {
                track: Some(Track {
                    range_mm,
                    at,
                    confirmations: 1,
                }),
                candidate: None,
                last_rejection: None,
            };
            return PingStatus::Acquired;
        };
        if (range_mm - predicted).abs() <= gate {
            let confirmations = track
                .confirmations
                .saturating_add(1)
                .min(self.config.confirm_after);
            let st = self.state_mut(sensor);
            st.track = Some(Track {
                range_mm,
                at,
                confirmations,
            });
            st.candidate = None;
            return PingStatus::Accepted;
        }
        // An outlier: does it continue a run of mutually consistent ones?
        let count = match self.state(sensor).candidate {
            Some(c) => match self.predict(sensor, c.range_mm, c.at, at, motion) {
                Some((p, g)) if (range_mm - p).abs() <= g => c.count.saturating_add(1),
                _ => 1,
            },
            None => 1,
        };
        let relock = count >= self.config.relock_after;
        let st = self.state_mut(sensor);
        if relock {
            st.track = Some(Track {
                range_mm,
                at,
                confirmations: 1,
            });
            st.candidate = None;
            PingStatus::Relocked
        } else {
            st.candidate = Some(Candidate {
                range_mm,
                at,
                count,
            });
            PingStatus::Rejected(Rejection::Outlier)
        }
    }

    /// At a re-lock: hold the heading against the last good one, if recent.
    fn start_hold(&mut self, sensor: SonarId, at: Instant) {
        if self.hold.is_some() {
            return;
        }
        if let Some(r) = self.reference
            && at.saturating_duration_since(r.at) <= self.config.step_reference_max_age
        {
            self.hold = Some(Hold {
                sensor,
                travel_mm: 0.0,
            });
        }
    }

    /// Pairs the new range of `newer` with the other sensor's track.
    fn pair(
        &mut self,
        newer: SonarId,
        new_mm: f32,
        at: Instant,
        motion: Motion,
    ) -> Option<Orientation> {
        let cfg = self.config;
        let m = cfg.mounting;
        let older = other(newer);
        let Some((track, span)) = self.state(older).track.and_then(|t| {
            at.checked_duration_since(t.at)
                .filter(|&span| span <= cfg.max_pair_span)
                .map(|span| (t, span))
        }) else {
            bump(&mut self.counters.unpaired);
            self.problem = Some(reason(older, self.state(older).last_rejection));
            return None;
        };
        let tau = span.as_secs_f32();
        let s = m.wall_side.sign();
        let x_old = self.derived.x_mm(older);
        let order = |old_mm: f32| match newer {
            SonarId::Front => (new_mm, old_mm),
            SonarId::Rear => (old_mm, new_mm),
        };

        // Propagate the older range to `at`: linearised about the raw pair's
        // heading, then once more about the compensated one. The pair's angle
        // is atan(slope) (B2): its sine and cosine are algebraic.
        let turn = m.turn(motion, tau);
        let travel_mm = motion.speed_mm_s * tau;
        let (f, r) = order(track.range_mm);
        let mut slope = m.slope(f, r);
        let mut old_mm = track.range_mm;
        for _ in 0..2 {
            let sc = SinCos::of_slope(slope);
            let Some(p) = m.propagate_pair(x_old, track.range_mm, slope, sc, &turn, travel_mm)
            else {
                return self.implausible_pair();
            };
            old_mm = p;
            let (f, r) = order(old_mm);
            slope = m.slope(f, r);
        }
        let (f, r) = order(old_mm);
        // The angle itself only for the final pair.
        let phi = m.phi(f, r);
        let theta = s * phi;
        let sc = SinCos::of_slope(slope);
        let mean = 0.5 * (f + r);
        let distance = m.centre_distance(mean, sc);
        let var_new = self.derived.range_var_mm2;
        let var_old = var_new
            + m.propagation_var_at(
                x_old,
                old_mm,
                slope,
                tau,
                cfg.speed_std_mm_s,
                cfg.yaw_rate_std_rad_s,
            );
        let (var_f, var_r) = match newer {
            SonarId::Front => (var_new, var_old),
            SonarId::Rear => (var_old, var_new),
        };
        let (std_theta, std_distance) = m.stds_at(sc, mean, var_f, var_r);
        // `x·0` is ±0 for a finite `x` and NaN otherwise, and a NaN term
        // makes the sum NaN: three finiteness checks in four instructions.
        let finite = theta * 0.0 + distance * 0.0 + std_distance * 0.0 == 0.0
            && std_theta > 0.0
            && std_theta <= f32::MAX;
        if !finite {
            return self.implausible_pair();
        }

        let confirmed = |t: Option<Track>| t.is_some_and(|t| t.confirmations >= cfg.confirm_after);
        let step = self.check_hold(phi, std_theta);
        let quality = if theta.abs() > cfg.max_heading_rad {
            Quality::Implausible
        } else if !confirmed(self.state(newer).track) {
            Quality::Locking(newer)
        } else if !confirmed(Some(track)) {
            Quality::Locking(older)
        } else if let Some(sensor) = step {
            Quality::WallStep(sensor)
        } else {
            Quality::Good
        };

        let o = Orientation {
            heading: Heading {
                rad: theta,
                std_rad: std_theta,
            },
            wall_distance_mm: distance,
            wall_distance_std_mm: std_distance,
            at,
            span,
            quality,
        };
        bump(&mut self.counters.orientations);
        match quality {
            Quality::Good => {
                bump(&mut self.counters.good);
                self.problem = None;
                self.reference = Some(Reference { phi, sc, at });
                self.yaw_since_reference = 0.0;
            }
            q => {
                match q {
                    Quality::Implausible => bump(&mut self.counters.implausible),
                    Quality::Locking(_) => bump(&mut self.counters.locking),
                    _ => bump(&mut self.counters.wall_step),
                }
                self.problem = Some(q);
            }
        }
        self.latest = Some(o);
        Some(o)
    }

    fn implausible_pair(&mut self) -> Option<Orientation> {
        bump(&mut self.counters.implausible);
        self.problem = Some(Quality::Implausible);
        None
    }

    /// Evaluates a wall-step hold with a new heading `φ` (rad): releases it
    /// when the heading agrees with the reference or the travel limit is
    /// reached, otherwise returns the sensor that re-locked.
    fn check_hold(&mut self, phi: f32, std_theta: f32) -> Option<SonarId> {
        let hold = self.hold?;
        let cfg = &self.config;
        let Some(reference) = self.reference else {
            self.hold = None;
            return None;
        };
        if hold.travel_mm >= cfg.step_hold_travel_mm {
            self.hold = None;
            return None;
        }
        let expected = reference.phi + self.yaw_since_reference;
        let tolerance = if 4.0 * std_theta > cfg.step_tolerance_rad {
            4.0 * std_theta
        } else {
            cfg.step_tolerance_rad
        };
        if (phi - expected).abs() <= tolerance {
            self.hold = None;
            None
        } else {
            Some(hold.sensor)
        }
    }
}

/// The quality that names why `sensor` has nothing to pair: its latest
/// rejection, or silence.
fn reason(sensor: SonarId, rejection: Option<Rejection>) -> Quality {
    match rejection {
        Some(Rejection::NoEcho) => Quality::NoEcho(sensor),
        Some(Rejection::OutOfRange) => Quality::OutOfRange(sensor),
        Some(Rejection::InvalidRange) => Quality::InvalidEcho(sensor),
        Some(Rejection::Outlier) => Quality::Outlier(sensor),
        _ => Quality::Missing(sensor),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ping(sensor: SonarId, ms: u64, mm: f32) -> Ping {
        Ping {
            sensor,
            at: Instant::from_millis(ms),
            echo: Echo::Range(mm),
        }
    }

    fn sonar() -> TwinSonar {
        TwinSonar::new(SonarConfig::default()).unwrap()
    }

    #[test]
    fn first_pair_is_locking_then_good() {
        let mut s = sonar();
        let u = s.update(ping(SonarId::Front, 0, 700.0), Motion::STILL);
        assert_eq!(u.status, PingStatus::Acquired);
        assert_eq!(u.orientation, None);
        assert_eq!(
            s.quality(Instant::from_millis(0)),
            Quality::Missing(SonarId::Rear)
        );
        let u = s.update(ping(SonarId::Rear, 40, 700.0), Motion::STILL);
        assert_eq!(
            u.orientation.unwrap().quality,
            Quality::Locking(SonarId::Rear)
        );
        let u = s.update(ping(SonarId::Front, 80, 700.0), Motion::STILL);
        assert_eq!(u.status, PingStatus::Accepted);
        assert_eq!(
            u.orientation.unwrap().quality,
            Quality::Locking(SonarId::Rear)
        );
        let u = s.update(ping(SonarId::Rear, 120, 700.0), Motion::STILL);
        assert!(u.good().is_some());
        assert_eq!(s.quality(Instant::from_millis(120)), Quality::Good);
        assert_eq!(s.counters().good, 1);
        assert_eq!(s.counters().locking, 2);
    }

    #[test]
    fn reason_mapping() {
        assert_eq!(
            reason(SonarId::Front, Some(Rejection::NoEcho)),
            Quality::NoEcho(SonarId::Front)
        );
        assert_eq!(reason(SonarId::Rear, None), Quality::Missing(SonarId::Rear));
        assert_eq!(
            reason(SonarId::Rear, Some(Rejection::TimeWentBackwards)),
            Quality::Missing(SonarId::Rear)
        );
        assert_eq!(
            Quality::Outlier(SonarId::Rear).sensor(),
            Some(SonarId::Rear)
        );
        assert_eq!(Quality::Stale.sensor(), None);
    }

    #[test]
    fn display_is_total() {
        extern crate std;
        use std::string::ToString;
        assert_eq!(Quality::Good.to_string(), "good");
        assert_eq!(
            Quality::WallStep(SonarId::Front).to_string(),
            "wall step after front re-lock"
        );
        assert_eq!(Rejection::Outlier.to_string(), "outlier");
    }

    #[test]
    fn reset_keeps_counters() {
        let mut s = sonar();
        s.update(ping(SonarId::Front, 0, 700.0), Motion::STILL);
        s.reset();
        assert_eq!(s.counters().front.pings, 1);
        assert_eq!(s.counters().resets, 1);
        assert_eq!(s.latest(), None);
        assert_eq!(s.quality(Instant::ZERO), Quality::NoData);
        s.clear_counters();
        assert_eq!(*s.counters(), Counters::default());
    }
}
