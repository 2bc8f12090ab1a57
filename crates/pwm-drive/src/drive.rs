//! [`PwmDrive`]: one track's software drive — an H-bridge ([`Bridge`]) and
//! a quadrature counter, a velocity loop sampled at a fixed rate, and the
//! hal's [`TrackDrive`] on top.
//!
//! # Two rates
//!
//! [`PwmDrive::sample`] is the fast loop (the HCTL-1100's sample timer):
//! call it every [`DriveConfig::sample_period`] (1 ms by default), from a
//! timer interrupt or a cooperative loop. It reads the counter, filters the
//! speed, runs the loop and writes the bridge. The [`TrackDrive`] methods
//! are the slow side, the executive's 30 ms calls: they set the mode and
//! the command and read what the last sample measured; they never touch
//! the outputs except to stop.
//!
//! # Faults and the safe stop
//!
//! A stall (the loop saturated below [`StallConfig::speed_mm_s`] for
//! [`StallConfig::after`]), an encoder jump (more than
//! [`DriveConfig::encoder_jump_counts`] in one sample), a counter read that
//! fails, or a bridge write that fails each **release the bridge, put the
//! drive in [`Mode::Idle`] and latch the [`Fault`]**: every
//! [`TrackDrive::set_velocity`] then fails with [`Error::Fault`] until a
//! [`TrackDrive::set_mode`] or [`TrackDrive::initialise`] acknowledges it.
//! [`TrackDrive::stop`] releases the bridge at once, whatever the state.
//!
//! [`StallConfig::speed_mm_s`]: crate::config::StallConfig::speed_mm_s
//! [`StallConfig::after`]: crate::config::StallConfig::after

use core::fmt;

use crosstrack_hal::encoder::{self, Extension, QuadratureCounter};
use crosstrack_hal::track_drive::{self, Mode, TrackDrive};

use crate::bridge::{Bridge, BridgeError};
use crate::config::DriveConfig;
use crate::velocity::VelocityLoop;

/// Why the drive stopped itself.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Fault {
    /// The loop was saturated with the track (nearly) still.
    Stall,
    /// The counter moved implausibly far in one sample.
    EncoderJump,
    /// The counter could not be read.
    Counter,
    /// The bridge refused a write.
    Bridge,
}

/// A drive error, generic over the counter's error `C`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Error<C> {
    /// The bridge failed (the drive released it and latched
    /// [`Fault::Bridge`]).
    Bridge(BridgeError),
    /// The counter failed (the drive latched [`Fault::Counter`]).
    Counter(C),
    /// Used before [`TrackDrive::initialise`].
    NotInitialised,
    /// A command beyond [`DriveConfig::max_speed_mm_s`] or not finite, or an
    /// invalid configuration; nothing changed.
    OutOfRange,
    /// A velocity command outside the velocity modes; nothing changed.
    InvalidState,
    /// The drive stopped itself; acknowledge with `set_mode`.
    Fault(Fault),
}

impl<C: fmt::Debug> fmt::Display for Error<C> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Bridge(e) => write!(f, "drive bridge: {e}"),
            Self::Counter(e) => write!(f, "drive counter: {e:?}"),
            Self::NotInitialised => f.write_str("drive not initialised"),
            Self::OutOfRange => f.write_str("drive command or configuration out of range"),
            Self::InvalidState => f.write_str("not a velocity mode"),
            Self::Fault(fault) => write!(f, "drive stopped itself: {fault:?}"),
        }
    }
}

impl<C: fmt::Debug> core::error::Error for Error<C> {}

impl<C: encoder::Error> track_drive::Error for Error<C> {
    /// A bridge or counter failure is `Bus`, a latched fault `Fault`,
    /// `InvalidState` is `Other`.
    fn kind(&self) -> track_drive::ErrorKind {
        match self {
            Self::Bridge(_) | Self::Counter(_) => track_drive::ErrorKind::Bus,
            Self::NotInitialised => track_drive::ErrorKind::NotInitialised,
            Self::OutOfRange => track_drive::ErrorKind::OutOfRange,
            Self::InvalidState => track_drive::ErrorKind::Other,
            Self::Fault(_) => track_drive::ErrorKind::Fault,
        }
    }
}

/// What one sample measured and did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// The unwrapped count, counts.
    pub position: i64,
    /// The filtered speed, mm/s at the nominal radius.
    pub speed_mm_s: f32,
    /// The loop's reference, mm/s (after the command scale and the mode's
    /// shaping; 0 when idle).
    pub reference_mm_s: f32,
    /// The duty applied, `[−1, 1]` (0 when idle).
    pub duty: f32,
    /// `true` when a limit held the duty below the PI's demand.
    pub saturated: bool,
}

/// One track's software drive. See the [module docs](self).
#[derive(Debug)]
pub struct PwmDrive<B, C> {
    bridge: B,
    counter: C,
    config: DriveConfig,
    /// `None` before `initialise`.
    mode: Option<Mode>,
    extension: Extension,
    /// The extension has a reference reading.
    primed: bool,
    speed_mm_s: f32,
    command_mm_s: f32,
    reference_mm_s: f32,
    hold: i64,
    velocity: VelocityLoop,
    stalled_samples: u32,
    fault: Option<Fault>,
}

impl<B: Bridge, C: QuadratureCounter> PwmDrive<B, C> {
    /// A drive on `bridge` and `counter`; nothing is written until
    /// [`TrackDrive::initialise`].
    ///
    /// # Errors
    /// [`Error::OutOfRange`] for a configuration [`DriveConfig::validate`]
    /// refuses, or a counter width outside 2…32 bits.
    pub fn new(bridge: B, counter: C, config: DriveConfig) -> Result<Self, Error<C::Error>> {
        config.validate().map_err(|_| Error::OutOfRange)?;
        let extension = Extension::new(counter.width_bits()).ok_or(Error::OutOfRange)?;
        Ok(Self {
            bridge,
            counter,
            config,
            mode: None,
            extension,
            primed: false,
            speed_mm_s: 0.0,
            command_mm_s: 0.0,
            reference_mm_s: 0.0,
            hold: 0,
            velocity: VelocityLoop::new(),
            stalled_samples: 0,
            fault: None,
        })
    }

    /// Gives the bridge and the counter back (the bridge as it was left:
    /// call [`TrackDrive::stop`] first).
    pub fn release(self) -> (B, C) {
        (self.bridge, self.counter)
    }

    /// The configuration.
    #[must_use]
    pub const fn config(&self) -> &DriveConfig {
        &self.config
    }

    /// The mode (`None` before initialisation).
    #[must_use]
    pub const fn mode(&self) -> Option<Mode> {
        self.mode
    }

    /// The latched fault, if any.
    #[must_use]
    pub const fn fault(&self) -> Option<Fault> {
        self.fault
    }

    /// The duty of the last sample.
    #[must_use]
    pub const fn duty(&self) -> f32 {
        self.velocity.duty()
    }

    /// The loop's reference at the last sample, mm/s (after the command
    /// scale and the mode's shaping).
    #[must_use]
    pub const fn reference_mm_s(&self) -> f32 {
        self.reference_mm_s
    }

    /// The bridge, for what the drive does not cover. Writing its outputs
    /// behind the drive's back is overwritten by the next sample.
    pub fn bridge_mut(&mut self) -> &mut B {
        &mut self.bridge
    }

    /// The counter (to advance a simulated one, or for diagnostics).
    pub fn counter_mut(&mut self) -> &mut C {
        &mut self.counter
    }

    /// Releases the bridge and forgets the loop's state; `Err` if the
    /// bridge could not be released.
    fn release_outputs(&mut self) -> Result<(), Error<C::Error>> {
        self.velocity.released();
        self.stalled_samples = 0;
        self.bridge.release().map_err(Error::Bridge)
    }

    /// Latches `fault`: outputs released, mode Idle.
    fn trip(&mut self, fault: Fault) {
        self.fault = Some(fault);
        if self.mode.is_some() {
            self.mode = Some(Mode::Idle);
        }
        // Nothing more can be done from here if the release fails: the
        // fault is latched either way.
        let _ = self.release_outputs();
    }

    fn initialised(&self) -> Result<Mode, Error<C::Error>> {
        self.mode.ok_or(Error::NotInitialised)
    }

    /// One sample of the fast loop (see the [module docs](self)).
    ///
    /// # Errors
    /// [`Error::NotInitialised`]; [`Error::Counter`] or [`Error::Bridge`]
    /// (the fault is latched and the bridge released); the stall and
    /// encoder-jump faults are not errors of the sample: they show in
    /// [`PwmDrive::fault`] and in the next command's result.
    pub fn sample(&mut self) -> Result<Sample, Error<C::Error>> {
        let mode = self.initialised()?;
        let raw = match self.counter.count() {
            Ok(raw) => raw,
            Err(e) => {
                self.trip(Fault::Counter);
                return Err(Error::Counter(e));
            }
        };
        let before = self.extension.count();
        let position = self.extension.update(raw);
        let step = if self.primed {
            position.saturating_sub(before)
        } else {
            0
        };
        self.primed = true;
        if step.unsigned_abs() > u64::from(self.config.encoder_jump_counts) {
            self.trip(Fault::EncoderJump);
        }
        let period_s = self.config.period_s();
        #[allow(clippy::cast_precision_loss)]
        let raw_speed = step as f32 / (self.config.counts_per_mm * period_s);
        let alpha = period_s / (self.config.speed_filter_s + period_s);
        self.speed_mm_s += alpha * (raw_speed - self.speed_mm_s);
        if !self.speed_mm_s.is_finite() {
            self.speed_mm_s = 0.0;
        }

        let idle = Sample {
            position,
            speed_mm_s: self.speed_mm_s,
            reference_mm_s: 0.0,
            duty: 0.0,
            saturated: false,
        };
        if self.fault.is_some() {
            return Ok(idle);
        }
        let scale = self.config.command_scale;
        let target = scale * self.command_mm_s;
        self.reference_mm_s = match mode {
            Mode::ProportionalVelocity => target,
            Mode::IntegralVelocity => {
                let dv = self.config.acceleration_mm_s2 * period_s;
                let r = self.reference_mm_s;
                // max/min, not clamp: no panic path for any configuration.
                target.max(r - dv).min(r + dv)
            }
            Mode::Position | Mode::Trapezoid => {
                #[allow(clippy::cast_precision_loss)]
                let error_mm =
                    self.hold.saturating_sub(position) as f32 / self.config.counts_per_mm;
                let max = scale * self.config.max_speed_mm_s;
                (self.config.position_gain_per_s * error_mm)
                    .max(-max)
                    .min(max)
            }
            _ => return Ok(idle),
        };
        let out = self.velocity.step(
            self.config.gains,
            &self.config.limits(),
            self.reference_mm_s,
            self.speed_mm_s,
            period_s,
        );
        let still = self.speed_mm_s.abs() < self.config.stall.speed_mm_s;
        self.stalled_samples = if out.saturated && still {
            self.stalled_samples.saturating_add(1)
        } else {
            0
        };
        if self
            .config
            .stall_samples()
            .is_some_and(|n| self.stalled_samples >= n)
        {
            self.trip(Fault::Stall);
            return Ok(idle);
        }
        if let Err(e) = self.bridge.apply(out.duty) {
            self.trip(Fault::Bridge);
            return Err(Error::Bridge(e));
        }
        Ok(Sample {
            position,
            speed_mm_s: self.speed_mm_s,
            reference_mm_s: self.reference_mm_s,
            duty: out.duty,
            saturated: out.saturated,
        })
    }
}

impl<B: Bridge, C: QuadratureCounter> track_drive::ErrorType for PwmDrive<B, C> {
    type Error = Error<C::Error>;
}

impl<B: Bridge, C: QuadratureCounter> TrackDrive for PwmDrive<B, C> {
    /// Releases the bridge, clears any fault, restarts the count at 0 from
    /// the counter's present value (read at the next sample) and leaves the
    /// drive idle.
    fn initialise(&mut self) -> Result<(), Self::Error> {
        self.fault = None;
        self.mode = Some(Mode::Idle);
        self.command_mm_s = 0.0;
        self.reference_mm_s = 0.0;
        self.speed_mm_s = 0.0;
        self.extension = Extension::new(self.counter.width_bits()).ok_or(Error::OutOfRange)?;
        self.primed = false;
        self.release_outputs()
    }

    /// Clears a latched fault and enters `mode` with the command at 0 and
    /// the integral cleared; the position modes hold the position of the
    /// last sample. [`Mode::Idle`] is [`TrackDrive::stop`].
    fn set_mode(&mut self, mode: Mode) -> Result<(), Self::Error> {
        self.initialised()?;
        self.fault = None;
        self.command_mm_s = 0.0;
        self.velocity.reset_integral();
        self.stalled_samples = 0;
        self.hold = self.extension.count();
        // The integral-velocity ramp starts from the speed the track has.
        self.reference_mm_s = self.speed_mm_s;
        if mode == Mode::Idle {
            return self.stop();
        }
        self.mode = Some(mode);
        Ok(())
    }

    /// Stores the command (mm/s at the nominal radius) for the next
    /// samples, in either velocity mode.
    fn set_velocity(&mut self, mm_s: f32) -> Result<(), Self::Error> {
        let mode = self.initialised()?;
        if let Some(fault) = self.fault {
            return Err(Error::Fault(fault));
        }
        if !(mm_s.is_finite() && mm_s.abs() <= self.config.max_speed_mm_s) {
            return Err(Error::OutOfRange);
        }
        match mode {
            Mode::ProportionalVelocity | Mode::IntegralVelocity => {
                self.command_mm_s = mm_s;
                Ok(())
            }
            _ => Err(Error::InvalidState),
        }
    }

    /// The count of the last sample, counts since initialisation.
    fn position(&mut self) -> Result<i64, Self::Error> {
        self.initialised()?;
        Ok(self.extension.count())
    }

    /// The filtered speed of the last sample, mm/s.
    fn velocity(&mut self) -> Result<f32, Self::Error> {
        self.initialised()?;
        Ok(self.speed_mm_s)
    }

    fn counts_per_mm(&self) -> f32 {
        self.config.counts_per_mm
    }

    /// Releases the bridge now and idles (a latched fault stays latched).
    fn stop(&mut self) -> Result<(), Self::Error> {
        self.command_mm_s = 0.0;
        self.reference_mm_s = 0.0;
        if self.mode.is_some() {
            self.mode = Some(Mode::Idle);
        }
        self.release_outputs()
    }
}
