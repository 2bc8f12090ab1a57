//! Orientation sensors: the twin sonar pair looking at a wall (paper §4.4,
//! Fig. 9), [`OrientationSensor`]; and a heading source that needs no wall
//! (an IMU), [`HeadingSensor`], further down.
//!
//! # For driver implementers
//!
//! Report every ping, oldest first, with the instant the echo was timed (the
//! firing time plus half the flight time is close enough at these ranges: a
//! few ms) and the beam range in mm, or [`Echo::None`] when no echo came back
//! within the sensor's window. Do not filter, gate or average: the estimator
//! (`crosstrack-sonar`) does that with knowledge of the robot's motion.
//!
//! # For controller code
//!
//! Poll until `None` each control period and feed the pings to the twin-sonar
//! estimator, which turns pairs of ranges into a heading relative to the wall
//! with a quality flag for the identifier.

use crosstrack_core::time::Instant;

/// What kind of failure an orientation sensor reported.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum ErrorKind {
    /// The sensor or its link did not answer in time.
    Timeout,
    /// The sensor is gone.
    Disconnected,
    /// Pings were lost (a queue overflowed); the estimator must restart its pairs.
    Overrun,
    /// Anything else.
    Other,
}

impl core::fmt::Display for ErrorKind {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            Self::Timeout => "sensor timeout",
            Self::Disconnected => "sensor disconnected",
            Self::Overrun => "pings lost",
            Self::Other => "sensor error",
        })
    }
}

impl core::error::Error for ErrorKind {}

crate::error_scaffold!("orientation sensor");

/// Which sonar of the pair.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SonarId {
    /// The sensor nearer the front of the robot.
    Front,
    /// The sensor nearer the rear.
    Rear,
}

/// What came back.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Echo {
    /// An echo at this beam range, mm.
    Range(f32),
    /// No echo within the sensor's window.
    None,
}

/// One ping.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ping {
    /// Which sensor.
    pub sensor: SonarId,
    /// When the echo was timed.
    pub at: Instant,
    /// The result.
    pub echo: Echo,
}

/// The twin sonar pair.
pub trait OrientationSensor: ErrorType {
    /// The next ping not yet returned, oldest first; `None` when there is none.
    ///
    /// # Errors
    /// `Timeout`, `Disconnected`, or `Overrun` when pings were lost.
    fn poll(&mut self) -> Result<Option<Ping>, Self::Error>;

    /// Distance between the two sensors along the body, mm (840 on the
    /// paper's robot).
    fn baseline_mm(&self) -> f32;
}

impl<T: OrientationSensor + ?Sized> OrientationSensor for &mut T {
    fn poll(&mut self) -> Result<Option<Ping>, Self::Error> {
        T::poll(self)
    }
    fn baseline_mm(&self) -> f32 {
        T::baseline_mm(self)
    }
}

/// A heading reported by a [`HeadingSensor`], with the three figures an
/// estimator needs to weigh it: white noise, random walk since the
/// reference, and the residual gyro bias.
///
/// The heading is relative to the sensor's reference (its heading at
/// [`HeadingSample::since`], taken as 0), rad, counter-clockwise positive,
/// unwrapped. Its error at [`HeadingSample::at`] is modelled as
///
/// ```text
/// e = n + w(t) + b·t,   t = at − since,
/// n ~ N(0, noise_std²),  w(t) ~ N(0, random_walk·t),  b ~ N(0, bias_std²)
/// ```
///
/// `n` is independent from sample to sample, `w` is a random walk (the
/// gyro's white rate noise, integrated) and `b` a constant rate error (the
/// bias left after the sensor's standstill estimate). Treat them apart: a
/// heading *difference* over a short span is far better than its
/// [`HeadingSample::std_rad`] says.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeadingSample {
    /// When the heading was valid.
    pub at: Instant,
    /// The instant of the reference (heading 0).
    pub since: Instant,
    /// The heading, rad.
    pub rad: f32,
    /// White-noise 1-σ of each sample, rad (≥ 0).
    pub noise_std_rad: f32,
    /// Random-walk rate of the heading error, rad²/s (≥ 0).
    pub random_walk_rad2_s: f32,
    /// 1-σ of the rate error left after the bias estimate, rad/s (≥ 0).
    pub bias_std_rad_s: f32,
}

impl HeadingSample {
    /// The total 1-σ error at [`HeadingSample::at`], rad:
    /// `√(noise_std² + random_walk·t + (bias_std·t)²)` with `t` the time
    /// since the reference, s.
    #[must_use]
    pub fn std_rad(&self) -> f32 {
        let t = self.at.saturating_duration_since(self.since).as_secs_f32();
        let bias = self.bias_std_rad_s * t;
        libm::sqrtf(
            self.noise_std_rad * self.noise_std_rad + self.random_walk_rad2_s * t + bias * bias,
        )
    }
}

/// A heading source that needs no wall: an IMU integrating its gyro's yaw
/// rate (or a part that fuses its own heading).
///
/// # For driver implementers
///
/// Read everything the part has produced since the last call, advance the
/// heading to `now`, and report it with its error figures
/// ([`HeadingSample`]); `None` until the sensor has a reference (for
/// example while it still estimates its bias). `still` is the caller's
/// judgement, from the encoders and the commands, that the robot does not
/// move: a gyro should then learn its bias and hold its heading.
///
/// # For controller code
///
/// Call once per control period with the period's instant. The heading is
/// relative to where the robot pointed at the sensor's reference; relative
/// to a wall only if the robot was parallel to it then.
pub trait HeadingSensor: ErrorType {
    /// The heading at `now`.
    ///
    /// # Errors
    /// `Timeout`, `Disconnected`, or `Overrun` when samples were lost (the
    /// heading then carries the gap in its error figures, or is `None`).
    fn heading(&mut self, now: Instant, still: bool) -> Result<Option<HeadingSample>, Self::Error>;
}

impl<T: HeadingSensor + ?Sized> HeadingSensor for &mut T {
    fn heading(&mut self, now: Instant, still: bool) -> Result<Option<HeadingSample>, Self::Error> {
        T::heading(self, now, still)
    }
}

/// No heading sensor: always `None` (a robot with only its sonars).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct NoHeading;

impl ErrorType for NoHeading {
    type Error = core::convert::Infallible;
}

impl HeadingSensor for NoHeading {
    fn heading(&mut self, _: Instant, _: bool) -> Result<Option<HeadingSample>, Self::Error> {
        Ok(None)
    }
}
