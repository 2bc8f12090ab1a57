//! The plant seen through the hal traits (the "functional" stack): what
//! the executive drives when it runs against the simulator instead of the
//! HCTL-1100s, the DG96 and the sonar hardware.
//!
//! All devices share one [`Plant`] through a `RefCell`; a borrow that fails
//! (a device used while the plant is being stepped) is an error, never a
//! panic. The simulation loop advances the plant, then lets the executive
//! tick; the executive cannot tell these devices from hardware.

use core::cell::RefCell;

use crosstrack_core::time::Instant;
use crosstrack_hal::clock::{self, Clock};
use crosstrack_hal::orientation::{self, OrientationSensor, Ping};
use crosstrack_hal::track_drive::{self, Mode, TrackDrive};

use crate::plant::{Plant, SonarConfig};

/// The twin-sonar estimator for the simulated sonars as a user configures
/// it: the same mounting and effective range (measured and read off the
/// datasheet), and the range noise the user believes, `range_std_mm` (mm,
/// `[controller] sonar_range_std_mm`), never the plant's own: each
/// heading's reported std follows from it, and the joint estimator learns
/// how far off it is (`crosstrack_core::track_geometry`).
///
/// # Errors
/// The estimator's, for a configuration it refuses (a range noise outside
/// `[1e-3, 1e3]` mm).
pub fn sonar_estimator(
    sonar: &SonarConfig,
    range_std_mm: f32,
) -> Result<crosstrack_sonar::TwinSonar, crosstrack_sonar::ConfigError> {
    crosstrack_sonar::TwinSonar::new(crosstrack_sonar::SonarConfig {
        mounting: sonar.mounting,
        min_range_mm: sonar.min_range_mm,
        max_range_mm: sonar.max_range_mm,
        range_std_mm,
        ..crosstrack_sonar::SonarConfig::default()
    })
}

/// Which track a device drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Side {
    /// The left track.
    Left,
    /// The right track.
    Right,
}

/// One track drive: commands go to the plant's drive loop, positions come
/// from its encoder.
#[derive(Debug)]
pub struct SimDrive<'a> {
    plant: &'a RefCell<Plant>,
    side: Side,
    mode: Option<Mode>,
}

impl<'a> SimDrive<'a> {
    /// The drive of `side`, not yet initialised.
    #[must_use]
    pub const fn new(plant: &'a RefCell<Plant>, side: Side) -> Self {
        Self {
            plant,
            side,
            mode: None,
        }
    }

    fn with<T>(&self, f: impl FnOnce(&mut Plant) -> T) -> Result<T, track_drive::ErrorKind> {
        let mut p = self
            .plant
            .try_borrow_mut()
            .map_err(|_| track_drive::ErrorKind::Other)?;
        Ok(f(&mut p))
    }

    fn velocity_mode(&self) -> Result<(), track_drive::ErrorKind> {
        match self.mode {
            None => Err(track_drive::ErrorKind::NotInitialised),
            Some(Mode::ProportionalVelocity | Mode::IntegralVelocity) => Ok(()),
            Some(_) => Err(track_drive::ErrorKind::Other),
        }
    }
}

impl track_drive::ErrorType for SimDrive<'_> {
    type Error = track_drive::ErrorKind;
}

impl TrackDrive for SimDrive<'_> {
    fn initialise(&mut self) -> Result<(), Self::Error> {
        self.stop()?;
        self.mode = Some(Mode::Idle);
        Ok(())
    }

    fn set_mode(&mut self, mode: Mode) -> Result<(), Self::Error> {
        if self.mode.is_none() {
            return Err(track_drive::ErrorKind::NotInitialised);
        }
        self.mode = Some(mode);
        if mode == Mode::Idle {
            self.set_command(0.0)?;
        }
        Ok(())
    }

    fn set_velocity(&mut self, mm_s: f32) -> Result<(), Self::Error> {
        self.velocity_mode()?;
        if !mm_s.is_finite() {
            return Err(track_drive::ErrorKind::OutOfRange);
        }
        self.set_command(mm_s)
    }

    fn position(&mut self) -> Result<i64, Self::Error> {
        let side = self.side;
        self.with(|p| {
            let c = p.encoder_counts();
            if side == Side::Left { c.left } else { c.right }
        })
    }

    /// The sprocket speed at the nominal radius, exact (the simulator has no
    /// register to quantise it to).
    fn velocity(&mut self) -> Result<f32, Self::Error> {
        let side = self.side;
        self.with(|p| {
            let w = p.sprocket_speed();
            p.config().nominal_radius_mm * if side == Side::Left { w.left } else { w.right }
        })
    }

    fn counts_per_mm(&self) -> f32 {
        self.plant
            .try_borrow()
            .map_or(0.0, |p| p.config().counts_per_mm())
    }

    fn stop(&mut self) -> Result<(), Self::Error> {
        self.set_command(0.0)?;
        if self.mode.is_some() {
            self.mode = Some(Mode::Idle);
        }
        Ok(())
    }
}

impl SimDrive<'_> {
    fn set_command(&mut self, mm_s: f32) -> Result<(), track_drive::ErrorKind> {
        let side = self.side;
        self.with(|p| {
            let mut u = p.command();
            match side {
                Side::Left => u.left = mm_s,
                Side::Right => u.right = mm_s,
            }
            p.set_command(u);
        })
    }
}

/// The twin sonars: the plant's pings as they arrive.
#[derive(Debug)]
pub struct SimSonar<'a> {
    plant: &'a RefCell<Plant>,
    overruns_seen: u32,
}

impl<'a> SimSonar<'a> {
    /// The sonar pair of `plant`.
    #[must_use]
    pub const fn new(plant: &'a RefCell<Plant>) -> Self {
        Self {
            plant,
            overruns_seen: 0,
        }
    }
}

impl orientation::ErrorType for SimSonar<'_> {
    type Error = orientation::ErrorKind;
}

impl OrientationSensor for SimSonar<'_> {
    fn poll(&mut self) -> Result<Option<Ping>, Self::Error> {
        let mut p = self
            .plant
            .try_borrow_mut()
            .map_err(|_| orientation::ErrorKind::Other)?;
        let overruns = p.sonar_overruns();
        if overruns != self.overruns_seen {
            self.overruns_seen = overruns;
            return Err(orientation::ErrorKind::Overrun);
        }
        Ok(p.pop_ping())
    }

    fn baseline_mm(&self) -> f32 {
        self.plant
            .try_borrow()
            .map_or(0.0, |p| p.config().sonar.mounting.baseline_mm)
    }
}

/// The plant's simulated time.
#[derive(Debug)]
pub struct SimClock<'a> {
    plant: &'a RefCell<Plant>,
}

impl<'a> SimClock<'a> {
    /// The clock of `plant`.
    #[must_use]
    pub const fn new(plant: &'a RefCell<Plant>) -> Self {
        Self { plant }
    }
}

impl clock::ErrorType for SimClock<'_> {
    type Error = clock::ErrorKind;
}

impl Clock for SimClock<'_> {
    fn now(&mut self) -> Result<Instant, Self::Error> {
        self.plant
            .try_borrow()
            .map(|p| p.now())
            .map_err(|_| clock::ErrorKind::Other)
    }
}
