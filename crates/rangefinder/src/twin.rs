//! [`TwinRangefinder`]: two rangefinders fired alternately, their results
//! timestamped, as the hal's [`OrientationSensor`] that the twin-sonar
//! estimator (`crosstrack-sonar`) reads.
//!
//! # Schedule
//!
//! One sensor ranges at a time (two ultrasonic rangers firing together hear
//! each other; two time-of-flight sensors do not, but alternating keeps the
//! estimator's pairing the same). [`TwinRangefinder::service`] runs the
//! schedule: it starts the front sensor, and once
//! [`TwinConfig::ranging_time`] has passed asks for its result; a result
//! becomes a [`Ping`] stamped at the start plus
//! [`TwinConfig::stamp_offset`] (the instant the range belongs to, not the
//! instant it was read), and the rear sensor starts. A sensor that has no
//! result by [`TwinConfig::timeout`] gives [`Echo::None`]. Call `service`
//! from a fast loop for a steady rate; [`OrientationSensor::poll`] calls it
//! too, then returns the queued pings oldest first.
//!
//! # Errors
//!
//! A sensor error is returned once by `poll` (kind `Timeout`) and its
//! measurement is abandoned (the other sensor goes next); pings that do not
//! fit the queue are dropped and the next `poll` reports `Overrun`, which
//! makes the estimator restart its pairing.

use core::fmt;

use crosstrack_core::time::{Duration, Instant};
use crosstrack_hal::clock::Clock;
use crosstrack_hal::orientation::{self, Echo, ErrorKind, OrientationSensor, Ping, SonarId};

/// One rangefinder: start a measurement, then ask for its result.
pub trait Rangefinder {
    /// The sensor's error.
    type Error: fmt::Debug;

    /// Starts a measurement.
    ///
    /// # Errors
    /// The sensor's.
    fn start(&mut self) -> Result<(), Self::Error>;

    /// The started measurement's result: `None` while the sensor is still
    /// ranging; [`Echo::None`] when it heard nothing. Ranges are mm along
    /// the beam.
    ///
    /// # Errors
    /// The sensor's.
    fn result(&mut self) -> Result<Option<Echo>, Self::Error>;
}

impl<T: Rangefinder + ?Sized> Rangefinder for &mut T {
    type Error = T::Error;
    fn start(&mut self) -> Result<(), T::Error> {
        T::start(self)
    }
    fn result(&mut self) -> Result<Option<Echo>, T::Error> {
        T::result(self)
    }
}

/// The schedule's timing and the pair's geometry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TwinConfig {
    /// Distance between the two sensors along the body, mm (`> 0`).
    pub baseline_mm: f32,
    /// How long a measurement takes before its result is asked for.
    pub ranging_time: Duration,
    /// No result by this long after the start is no echo (`≥
    /// ranging_time`).
    pub timeout: Duration,
    /// The instant a range belongs to, after its start.
    pub stamp_offset: Duration,
}

impl Default for TwinConfig {
    /// 840 mm (the paper's robot); an SRF02's 66 ms ranging, 100 ms
    /// timeout, and a stamp 6 ms after the start (the echo of a wall 1 m
    /// away returns after 5.8 ms).
    fn default() -> Self {
        Self {
            baseline_mm: 840.0,
            ranging_time: Duration::from_millis(66),
            timeout: Duration::from_millis(100),
            stamp_offset: Duration::from_millis(6),
        }
    }
}

/// Pings the queue holds between two polls.
const QUEUE: usize = 4;

/// What went wrong.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Error<F, R> {
    /// The front sensor failed.
    Front(F),
    /// The rear sensor failed.
    Rear(R),
    /// The clock failed (nothing was scheduled).
    Clock,
    /// Pings were dropped (the queue was full).
    Overrun,
}

impl<F: fmt::Debug, R: fmt::Debug> orientation::Error for Error<F, R> {
    /// A sensor or clock failure is `Timeout`; a full queue `Overrun`.
    fn kind(&self) -> ErrorKind {
        match self {
            Self::Front(_) | Self::Rear(_) | Self::Clock => ErrorKind::Timeout,
            Self::Overrun => ErrorKind::Overrun,
        }
    }
}

/// The sensor ranging and since when.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Active {
    sensor: SonarId,
    since: Instant,
}

/// Two rangefinders as a twin sonar; see the [module docs](self).
#[derive(Debug)]
pub struct TwinRangefinder<F, R, C> {
    front: F,
    rear: R,
    clock: C,
    config: TwinConfig,
    active: Option<Active>,
    next: SonarId,
    queue: [Option<Ping>; QUEUE],
    dropped: bool,
}

impl<F, R, C> TwinRangefinder<F, R, C>
where
    F: Rangefinder,
    R: Rangefinder,
    C: Clock,
{
    /// The pair, nothing started yet.
    pub const fn new(front: F, rear: R, clock: C, config: TwinConfig) -> Self {
        Self {
            front,
            rear,
            clock,
            config,
            active: None,
            next: SonarId::Front,
            queue: [None; QUEUE],
            dropped: false,
        }
    }

    /// Gives the sensors and the clock back.
    pub fn release(self) -> (F, R, C) {
        (self.front, self.rear, self.clock)
    }

    fn push(&mut self, ping: Ping) {
        if let Some(slot) = self.queue.iter_mut().find(|s| s.is_none()) {
            *slot = Some(ping);
        } else {
            self.dropped = true;
        }
    }

    fn pop(&mut self) -> Option<Ping> {
        let first = self.queue.first_mut()?.take();
        self.queue.rotate_left(1);
        first
    }

    fn start(&mut self, sensor: SonarId, now: Instant) -> Result<(), Error<F::Error, R::Error>> {
        self.next = match sensor {
            SonarId::Front => SonarId::Rear,
            SonarId::Rear => SonarId::Front,
        };
        match sensor {
            SonarId::Front => self.front.start().map_err(Error::Front)?,
            SonarId::Rear => self.rear.start().map_err(Error::Rear)?,
        }
        self.active = Some(Active { sensor, since: now });
        Ok(())
    }

    /// Runs the schedule now (see the [module docs](self)).
    ///
    /// # Errors
    /// [`Error::Clock`], or the failing sensor's error (its measurement is
    /// abandoned; the other sensor starts at the next call).
    pub fn service(&mut self) -> Result<(), Error<F::Error, R::Error>> {
        let now = self.clock.now().map_err(|_| Error::Clock)?;
        let Some(active) = self.active else {
            return self.start(self.next, now);
        };
        let elapsed = now.saturating_duration_since(active.since);
        if elapsed < self.config.ranging_time {
            return Ok(());
        }
        let result = match active.sensor {
            SonarId::Front => self.front.result().map_err(Error::Front),
            SonarId::Rear => self.rear.result().map_err(Error::Rear),
        };
        let echo = match result {
            Ok(Some(echo)) => echo,
            Ok(None) if elapsed < self.config.timeout => return Ok(()),
            Ok(None) => Echo::None,
            Err(e) => {
                self.active = None;
                return Err(e);
            }
        };
        // Never stamped after now, whatever the configuration.
        let at = active
            .since
            .saturating_add(self.config.stamp_offset)
            .min(now);
        self.push(Ping {
            sensor: active.sensor,
            at,
            echo,
        });
        self.start(self.next, now)
    }
}

impl<F, R, C> orientation::ErrorType for TwinRangefinder<F, R, C>
where
    F: Rangefinder,
    R: Rangefinder,
{
    type Error = Error<F::Error, R::Error>;
}

impl<F, R, C> OrientationSensor for TwinRangefinder<F, R, C>
where
    F: Rangefinder,
    R: Rangefinder,
    C: Clock,
{
    fn poll(&mut self) -> Result<Option<Ping>, Self::Error> {
        if self.dropped {
            self.dropped = false;
            return Err(Error::Overrun);
        }
        if self.queue.first().is_some_and(Option::is_none) {
            self.service()?;
        }
        Ok(self.pop())
    }

    fn baseline_mm(&self) -> f32 {
        self.config.baseline_mm
    }
}
