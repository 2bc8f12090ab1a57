//! One device behind several drivers: [`Shared`] is a handle on a
//! `&RefCell<T>` that implements each trait `T` implements, borrowing the
//! device for the duration of one call.
//!
//! # Why
//!
//! A laptop talks to the robot through one serial bridge that carries both
//! the DG96 port operations (for the HCTL-1100 bus) and the sonar pings:
//! the HCTL bus driver owns a `Shared` handle as its [`ParallelBus`] and
//! the executive owns another as its [`OrientationSensor`]. An emulator
//! does the same on its side with the board model, which both the bridge
//! server and the simulated world use.
//!
//! # Errors
//!
//! A call made while the device is borrowed elsewhere (only possible if a
//! device calls back into itself) fails with [`SharedError::Busy`], kind
//! `Other`, instead of panicking; the device's own errors pass through as
//! [`SharedError::Device`] with their own kind.
//!
//! ```
//! use core::cell::RefCell;
//! use crosstrack_hal::parallel_bus::{ErrorKind, ErrorType, ParallelBus};
//! use crosstrack_hal::shared::Shared;
//!
//! /// One port that remembers its latch.
//! struct Latch(u8);
//! impl ErrorType for Latch { type Error = ErrorKind; }
//! impl ParallelBus for Latch {
//!     fn port_count(&self) -> u8 { 1 }
//!     fn set_direction(&mut self, _: u8, _: u8) -> Result<(), ErrorKind> { Ok(()) }
//!     fn write(&mut self, _: u8, v: u8) -> Result<(), ErrorKind> { self.0 = v; Ok(()) }
//!     fn read(&mut self, _: u8) -> Result<u8, ErrorKind> { Ok(self.0) }
//! }
//!
//! let board = RefCell::new(Latch(0));
//! let (mut a, mut b) = (Shared::new(&board), Shared::new(&board));
//! a.write(0, 0x5A)?;
//! assert_eq!(b.read(0)?, 0x5A);
//! # Ok::<(), crosstrack_hal::shared::SharedError<ErrorKind>>(())
//! ```

use core::cell::{RefCell, RefMut};

use crate::clock::{self, Clock};
use crate::orientation::{self, HeadingSample, HeadingSensor, OrientationSensor, Ping};
use crate::parallel_bus::{self, ParallelBus};
use crate::time::Instant;
use crate::track_drive::{self, Mode, TrackDrive};

/// A handle on a shared device: see the [module docs](self).
#[derive(Debug)]
pub struct Shared<'a, T> {
    cell: &'a RefCell<T>,
}

impl<T> Clone for Shared<'_, T> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<T> Copy for Shared<'_, T> {}

impl<'a, T> Shared<'a, T> {
    /// A handle on `cell`.
    pub const fn new(cell: &'a RefCell<T>) -> Self {
        Self { cell }
    }

    /// The shared cell.
    #[must_use]
    pub const fn cell(&self) -> &'a RefCell<T> {
        self.cell
    }

    fn device<E>(&self) -> Result<RefMut<'a, T>, SharedError<E>> {
        self.cell.try_borrow_mut().map_err(|_| SharedError::Busy)
    }
}

/// Why a call through a [`Shared`] handle failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SharedError<E> {
    /// The device was borrowed by another handle (a re-entrant call).
    Busy,
    /// The device's own error.
    Device(E),
}

impl<E: core::fmt::Display> core::fmt::Display for SharedError<E> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Busy => f.write_str("the shared device is in use"),
            Self::Device(e) => e.fmt(f),
        }
    }
}

impl<E: core::fmt::Debug + core::fmt::Display> core::error::Error for SharedError<E> {}

/// Implements one trait module's error scaffold for [`SharedError`].
macro_rules! shared_error {
    ($module:ident) => {
        impl<E: $module::Error> $module::Error for SharedError<E> {
            fn kind(&self) -> $module::ErrorKind {
                match self {
                    Self::Busy => $module::ErrorKind::Other,
                    Self::Device(e) => e.kind(),
                }
            }
        }

        impl<T: $module::ErrorType> $module::ErrorType for Shared<'_, T> {
            type Error = SharedError<T::Error>;
        }
    };
}

shared_error!(parallel_bus);
shared_error!(orientation);
shared_error!(clock);
shared_error!(track_drive);

impl<T: ParallelBus> ParallelBus for Shared<'_, T> {
    /// The device's port count; 0 while it is borrowed elsewhere.
    fn port_count(&self) -> u8 {
        self.cell.try_borrow().map_or(0, |d| d.port_count())
    }
    fn set_direction(&mut self, port: u8, output_mask: u8) -> Result<(), Self::Error> {
        self.device()?
            .set_direction(port, output_mask)
            .map_err(SharedError::Device)
    }
    fn write(&mut self, port: u8, value: u8) -> Result<(), Self::Error> {
        self.device()?
            .write(port, value)
            .map_err(SharedError::Device)
    }
    fn read(&mut self, port: u8) -> Result<u8, Self::Error> {
        self.device()?.read(port).map_err(SharedError::Device)
    }
    fn write_bit(&mut self, port: u8, bit: u8, value: bool) -> Result<(), Self::Error> {
        self.device()?
            .write_bit(port, bit, value)
            .map_err(SharedError::Device)
    }
    fn flush(&mut self) -> Result<(), Self::Error> {
        self.device()?.flush().map_err(SharedError::Device)
    }
}

impl<T: OrientationSensor> OrientationSensor for Shared<'_, T> {
    fn poll(&mut self) -> Result<Option<Ping>, Self::Error> {
        self.device()?.poll().map_err(SharedError::Device)
    }

    /// The device's baseline, mm; NaN while it is borrowed elsewhere.
    fn baseline_mm(&self) -> f32 {
        self.cell.try_borrow().map_or(f32::NAN, |d| d.baseline_mm())
    }
}

impl<T: HeadingSensor> HeadingSensor for Shared<'_, T> {
    fn heading(&mut self, now: Instant, still: bool) -> Result<Option<HeadingSample>, Self::Error> {
        self.device()?
            .heading(now, still)
            .map_err(SharedError::Device)
    }
}

/// A drive shared with its own fast loop: a software drive's sample
/// runs between the executive's calls (`crosstrack-pwm-drive`).
impl<T: TrackDrive> TrackDrive for Shared<'_, T> {
    fn initialise(&mut self) -> Result<(), Self::Error> {
        self.device()?.initialise().map_err(SharedError::Device)
    }
    fn set_mode(&mut self, mode: Mode) -> Result<(), Self::Error> {
        self.device()?.set_mode(mode).map_err(SharedError::Device)
    }
    fn set_velocity(&mut self, mm_s: f32) -> Result<(), Self::Error> {
        self.device()?
            .set_velocity(mm_s)
            .map_err(SharedError::Device)
    }
    fn position(&mut self) -> Result<i64, Self::Error> {
        self.device()?.position().map_err(SharedError::Device)
    }
    fn velocity(&mut self) -> Result<f32, Self::Error> {
        self.device()?.velocity().map_err(SharedError::Device)
    }
    /// The device's counts per mm; NaN while it is borrowed elsewhere.
    fn counts_per_mm(&self) -> f32 {
        self.cell
            .try_borrow()
            .map_or(f32::NAN, |d| d.counts_per_mm())
    }
    fn stop(&mut self) -> Result<(), Self::Error> {
        self.device()?.stop().map_err(SharedError::Device)
    }
}

impl<T: Clock> Clock for Shared<'_, T> {
    fn now(&mut self) -> Result<Instant, Self::Error> {
        self.device()?.now().map_err(SharedError::Device)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::parallel_bus::{Error as _, ErrorKind};

    #[derive(Default)]
    struct Ports {
        latch: [u8; 2],
        flushes: u32,
    }

    impl parallel_bus::ErrorType for Ports {
        type Error = ErrorKind;
    }

    impl ParallelBus for Ports {
        fn port_count(&self) -> u8 {
            2
        }
        fn set_direction(&mut self, port: u8, _: u8) -> Result<(), ErrorKind> {
            self.latch
                .get(usize::from(port))
                .map(|_| ())
                .ok_or(ErrorKind::InvalidPort)
        }
        fn write(&mut self, port: u8, value: u8) -> Result<(), ErrorKind> {
            *self
                .latch
                .get_mut(usize::from(port))
                .ok_or(ErrorKind::InvalidPort)? = value;
            Ok(())
        }
        fn read(&mut self, port: u8) -> Result<u8, ErrorKind> {
            self.latch
                .get(usize::from(port))
                .copied()
                .ok_or(ErrorKind::InvalidPort)
        }
        fn flush(&mut self) -> Result<(), ErrorKind> {
            self.flushes += 1;
            Ok(())
        }
    }

    #[test]
    fn handles_see_one_device_and_forward_flush() {
        let cell = RefCell::new(Ports::default());
        let (mut a, mut b) = (Shared::new(&cell), Shared::new(&cell));
        a.write_bit(1, 3, true).unwrap();
        assert_eq!(b.read(1).unwrap(), 0x08);
        b.flush().unwrap();
        assert_eq!(cell.borrow().flushes, 1);
        assert_eq!(a.port_count(), 2);
    }

    #[test]
    fn device_errors_keep_their_kind() {
        let cell = RefCell::new(Ports::default());
        let err = Shared::new(&cell).write(7, 0).unwrap_err();
        assert_eq!(err, SharedError::Device(ErrorKind::InvalidPort));
        assert_eq!(err.kind(), ErrorKind::InvalidPort);
    }

    #[test]
    fn a_reentrant_call_is_busy_not_a_panic() {
        let cell = RefCell::new(Ports::default());
        let _held = cell.borrow_mut();
        let mut handle = Shared::new(&cell);
        let err = handle.read(0).unwrap_err();
        assert_eq!(err, SharedError::Busy);
        assert_eq!(err.kind(), ErrorKind::Other);
        assert_eq!(handle.port_count(), 0);
    }
}
