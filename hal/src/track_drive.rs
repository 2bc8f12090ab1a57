//! A track drive: what closes one track's velocity loop — a
//! motion-controller chip (on the ANDROS, an HCTL-1100,
//! `crosstrack-hctl1100`) or a software loop over a PWM H-bridge and a
//! timer's quadrature counter (`crosstrack-pwm-drive`).
//!
//! # For driver implementers
//!
//! Convert between the controller's units and the chip's: speeds are mm/s of
//! track at the *nominal* sprocket radius, positions are encoder counts
//! (quadrature, after 4× decoding). Keep the position unwrapped (a 24-bit
//! hardware counter wraps every few metres; extend it to `i64` on every
//! read). `initialise` must leave the chip idle with every parameter written
//! (reset values are not to be trusted). Map your errors to an
//! [`ErrorKind`].
//!
//! # For controller code
//!
//! Call [`TrackDrive::initialise`] once, choose a velocity [`Mode`], then each
//! control period read [`TrackDrive::position`] (and derive the speed from
//! position differences over the period: the chip's own velocity register is
//! an integer number of counts per chip sample and too coarse at low speed)
//! and write [`TrackDrive::set_velocity`]. [`TrackDrive::stop`] is the safe
//! state: motor command zero, chip idle.

/// What kind of failure a track drive reported.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum ErrorKind {
    /// The bus to the chip failed (see the bus error for details).
    Bus,
    /// The chip or the link did not answer in time.
    Timeout,
    /// The drive was used before [`TrackDrive::initialise`] succeeded.
    NotInitialised,
    /// A command was outside what the chip can represent (it was not sent).
    OutOfRange,
    /// The chip reports a fault (limit switch, stop input, implausible state).
    Fault,
    /// Anything else.
    Other,
}

impl core::fmt::Display for ErrorKind {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            Self::Bus => "bus error",
            Self::Timeout => "timeout",
            Self::NotInitialised => "drive not initialised",
            Self::OutOfRange => "command out of range",
            Self::Fault => "drive fault",
            Self::Other => "drive error",
        })
    }
}

impl core::error::Error for ErrorKind {}

crate::error_scaffold!("track drive");

/// The control modes. Every drive honours them as described here (the
/// HCTL-1100's flags in brackets); how a drive gets there is its own
/// business.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Mode {
    /// No control: motor command zero (the bridge braked or released).
    Idle,
    /// Position control: the drive holds the position it had when the mode
    /// was entered (the chip's command position is synced to it).
    Position,
    /// Velocity control that follows each command at once (HCTL-1100 flag
    /// F3).
    ProportionalVelocity,
    /// Velocity control that approaches each command at the drive's
    /// acceleration limit (HCTL-1100 flag F5).
    IntegralVelocity,
    /// Point-to-point moves. Entered through this trait it holds the
    /// position, as [`Mode::Position`]; a move is started through the
    /// drive's own API (HCTL-1100 flag F0, `Hctl1100::start_trapezoid`).
    Trapezoid,
}

/// One track's drive.
pub trait TrackDrive: ErrorType {
    /// Resets the chip and writes every parameter; leaves it idle.
    ///
    /// # Errors
    /// A bus, timeout or fault error.
    fn initialise(&mut self) -> Result<(), Self::Error>;

    /// Enters a control mode (from idle, as the chip requires; implementations
    /// pass through idle when needed).
    ///
    /// # Errors
    /// As [`TrackDrive::initialise`], or `NotInitialised`.
    fn set_mode(&mut self, mode: Mode) -> Result<(), Self::Error>;

    /// Commands the track speed, mm/s at the nominal radius, in the current
    /// velocity mode. A value the chip cannot represent is refused with
    /// `OutOfRange` and not sent.
    ///
    /// # Errors
    /// `OutOfRange`, `NotInitialised`, or a bus error.
    fn set_velocity(&mut self, mm_s: f32) -> Result<(), Self::Error>;

    /// The track position: encoder counts since initialisation, unwrapped.
    ///
    /// # Errors
    /// A bus or timeout error.
    fn position(&mut self) -> Result<i64, Self::Error>;

    /// The chip's own velocity measurement, mm/s at the nominal radius (coarse:
    /// see the module docs).
    ///
    /// # Errors
    /// A bus or timeout error.
    fn velocity(&mut self) -> Result<f32, Self::Error>;

    /// Encoder counts per mm of track at the nominal radius.
    fn counts_per_mm(&self) -> f32;

    /// The safe state: motor command zero, chip idle.
    ///
    /// # Errors
    /// A bus or timeout error (the caller should then cut motor power).
    fn stop(&mut self) -> Result<(), Self::Error>;
}

impl<T: TrackDrive + ?Sized> TrackDrive for &mut T {
    fn initialise(&mut self) -> Result<(), Self::Error> {
        T::initialise(self)
    }
    fn set_mode(&mut self, mode: Mode) -> Result<(), Self::Error> {
        T::set_mode(self, mode)
    }
    fn set_velocity(&mut self, mm_s: f32) -> Result<(), Self::Error> {
        T::set_velocity(self, mm_s)
    }
    fn position(&mut self) -> Result<i64, Self::Error> {
        T::position(self)
    }
    fn velocity(&mut self) -> Result<f32, Self::Error> {
        T::velocity(self)
    }
    fn counts_per_mm(&self) -> f32 {
        T::counts_per_mm(self)
    }
    fn stop(&mut self) -> Result<(), Self::Error> {
        T::stop(self)
    }
}
