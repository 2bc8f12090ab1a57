//! The pwm-level stack: the plant's bare motors under two software drives
//! (`crosstrack-pwm-drive`), each an H-bridge on a PWM channel and a
//! direction pin and a 16-bit quadrature counter, sampled at the physics
//! step — what a board of today runs.
//!
//! ```text
//! executive ─ Shared<PwmDrive> ─ SignMagnitude ─ PWM channel, pin ─ H-bridge ─ motor ─ plant
//!  (TrackDrive)   (1 kHz loop)     (Bridge)        (embedded-hal)     (duty)          encoder
//!                      ▲                                                                │
//!                      └──────────── 16-bit counter (QuadratureCounter) ◀───────────────┘
//! ```
//!
//! # Matching the functional plant
//!
//! The motors are the register-level stack's
//! ([`crate::register::register_level`] with the default [`HctlLoop`]):
//! first order, `τ_m·ω̇ = g·MC − droop_m·F − ω`, the bridge's duty `d`
//! feeding `MC = 127·d`. Seen at the track, full duty gives
//! `b = 127·g·r` mm/s. Each drive's PI cancels its motor's pole and closes
//! a first-order loop with the functional plant's time constant `τ`
//! ([`PiGains::for_first_order_motor`]`(b, τ_m, τ)`), and its command scale
//! is the functional loop's DC gain `K·r`: the closed loop is then
//! `τ·v̇ = K·r·u − v`, the functional drive loop, except that the integral
//! removes the load droop (a PI loop is stiff, the functional model's
//! proportional one is not).

use core::cell::{Cell, RefCell};
use core::convert::Infallible;

use crosstrack_core::Error;
use crosstrack_core::time::Instant;
use crosstrack_core::tracks::Tracks;
use crosstrack_hal::encoder::{self, QuadratureCounter};
use crosstrack_hal::shared::Shared;
use crosstrack_pwm_drive::{DriveConfig, PiGains, PwmDrive, SignMagnitude};
use embedded_hal::digital::{self, OutputPin};
use embedded_hal::pwm::{self, SetDutyCycle};

use crate::plant::{Plant, PlantConfig};
use crate::register::{HctlLoop, register_level};

/// The simulated timer's PWM resolution: 84 MHz / 20 kHz, the board
/// example's.
pub const PWM_MAX_DUTY: u16 = 4200;
/// Motor command units at full duty (the bare motor's input is the
/// HCTL-1100's −128…127 motor command).
const MC_PER_DUTY: f32 = 127.0;

/// One PWM channel of the simulated timer.
#[derive(Debug, Default)]
pub struct SimPwm(Cell<u16>);

impl pwm::ErrorType for SimPwm {
    type Error = Infallible;
}

impl SetDutyCycle for SimPwm {
    fn max_duty_cycle(&self) -> u16 {
        PWM_MAX_DUTY
    }
    fn set_duty_cycle(&mut self, duty: u16) -> Result<(), Infallible> {
        self.0.set(duty.min(PWM_MAX_DUTY));
        Ok(())
    }
}

/// The bridge's direction pin.
#[derive(Debug, Default)]
pub struct SimPin(Cell<bool>);

impl digital::ErrorType for SimPin {
    type Error = Infallible;
}

impl OutputPin for SimPin {
    fn set_low(&mut self) -> Result<(), Infallible> {
        self.0.set(false);
        Ok(())
    }
    fn set_high(&mut self) -> Result<(), Infallible> {
        self.0.set(true);
        Ok(())
    }
}

/// A 16-bit timer in encoder mode on the plant's encoder.
#[derive(Debug, Default)]
pub struct SimCounter(Cell<u32>);

impl SimCounter {
    /// Latches the encoder's unwrapped count (the timer shows its low 16
    /// bits).
    pub fn set(&self, count: i64) {
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        self.0.set((count & 0xFFFF) as u32);
    }
}

impl encoder::ErrorType for SimCounter {
    type Error = Infallible;
}

impl QuadratureCounter for SimCounter {
    fn count(&mut self) -> Result<u32, Infallible> {
        Ok(self.0.get())
    }
    fn width_bits(&self) -> u8 {
        16
    }
}

/// One simulated H-bridge: sign–magnitude on a PWM channel and a pin.
pub type SimBridge = SignMagnitude<SimPwm, SimPin>;
/// One track's software drive on the simulated board.
pub type SimPwmDrive = PwmDrive<SimBridge, SimCounter>;
/// The executive's handle on one drive (the stack runs its samples).
pub type PwmHandle<'a> = Shared<'a, SimPwmDrive>;

/// The duty the bridge applies, `[−1, 1]`.
fn bridge_duty(bridge: &mut SimBridge) -> f32 {
    let (pwm, direction, _) = bridge.parts_mut();
    let magnitude = f32::from(pwm.0.get()) / f32::from(PWM_MAX_DUTY);
    if direction.0.get() {
        magnitude
    } else {
        -magnitude
    }
}

/// The motor-level plant and the two drives' configurations that
/// reproduce the functional plant's drive loops (see the module docs).
///
/// # Errors
/// As [`register_level`]; [`Error::InvalidParameter`] naming `stack` when
/// no drive can be tuned for the motors.
pub fn pwm_level(functional: &PlantConfig) -> Result<(PlantConfig, Tracks<DriveConfig>), Error> {
    let (plant, _) = register_level(functional, &HctlLoop::default())?;
    let r = functional.nominal_radius_mm;
    let drive = |motor: crate::plant::DriveParams, model: crate::plant::DriveParams| {
        let full_duty_mm_s = MC_PER_DUTY * motor.k_rad_s_per_mm_s * r;
        let gains = PiGains::for_first_order_motor(full_duty_mm_s, motor.tau_s, model.tau_s)
            .ok_or(Error::InvalidParameter("stack"))?;
        let config = DriveConfig {
            sample_period: functional.physics_step,
            counts_per_mm: functional.counts_per_mm(),
            command_scale: model.k_rad_s_per_mm_s * r,
            gains,
            ..DriveConfig::default()
        };
        config
            .validate()
            .map_err(|_| Error::InvalidParameter("stack"))?;
        Ok(config)
    };
    let drives = Tracks::new(
        drive(plant.drive.left, functional.drive.left)?,
        drive(plant.drive.right, functional.drive.right)?,
    );
    Ok((plant, drives))
}

/// The pwm-level robot: the motor-level plant and the two software drives.
#[derive(Debug)]
pub struct PwmStack {
    plant: RefCell<Plant>,
    drives: Tracks<RefCell<SimPwmDrive>>,
    configs: Tracks<DriveConfig>,
}

fn new_drive(config: DriveConfig) -> Result<SimPwmDrive, Error> {
    PwmDrive::new(
        SignMagnitude::new(SimPwm::default(), SimPin::default()),
        SimCounter::default(),
        config,
    )
    .map_err(|_| Error::InvalidParameter("stack"))
}

impl PwmStack {
    /// The stack for a functional plant configuration; the drives are not
    /// initialised (the executive does that).
    ///
    /// # Errors
    /// As [`pwm_level`] and [`Plant::new`].
    pub fn new(functional: &PlantConfig, seed: u64) -> Result<Self, Error> {
        Self::with_tuning(functional, seed, |c| c)
    }

    /// [`PwmStack::new`] with each drive's configuration passed through
    /// `tune` (tuning experiments: other gains, limits or detectors).
    ///
    /// # Errors
    /// As [`PwmStack::new`], and [`Error::InvalidParameter`] naming `stack`
    /// for a configuration the drive refuses.
    pub fn with_tuning(
        functional: &PlantConfig,
        seed: u64,
        tune: impl Fn(DriveConfig) -> DriveConfig,
    ) -> Result<Self, Error> {
        let (plant, configs) = pwm_level(functional)?;
        let configs = configs.map(tune);
        Ok(Self {
            plant: RefCell::new(Plant::new(plant, seed)?),
            drives: Tracks::new(
                RefCell::new(new_drive(configs.left)?),
                RefCell::new(new_drive(configs.right)?),
            ),
            configs,
        })
    }

    /// The plant.
    #[must_use]
    pub const fn plant(&self) -> &RefCell<Plant> {
        &self.plant
    }

    /// The two drives (the executive's handles borrow them per call).
    #[must_use]
    pub const fn drive_cells(&self) -> &Tracks<RefCell<SimPwmDrive>> {
        &self.drives
    }

    /// The drives' configurations.
    #[must_use]
    pub const fn drive_configs(&self) -> Tracks<DriveConfig> {
        self.configs
    }

    /// A handle on each drive for the executive.
    #[must_use]
    pub fn drives(&self) -> Tracks<PwmHandle<'_>> {
        Tracks::new(
            Shared::new(&self.drives.left),
            Shared::new(&self.drives.right),
        )
    }

    /// A brown-out: both drives lose their state (uninitialised, bridges
    /// off) and the motors get no command.
    ///
    /// # Errors
    /// [`Error::InvalidState`] if a drive is borrowed.
    pub fn brown_out(&self) -> Result<(), Error> {
        let busy = Error::InvalidState("the pwm stack is in use");
        for (cell, config) in [
            (&self.drives.left, self.configs.left),
            (&self.drives.right, self.configs.right),
        ] {
            *cell.try_borrow_mut().map_err(|_| busy)? = new_drive(config)?;
        }
        Ok(())
    }

    /// Runs the physics and both drive loops in lockstep until `until`:
    /// at each physics step each drive samples its counter and writes its
    /// bridge, and the bridges' duties drive the motors.
    ///
    /// # Errors
    /// [`Error::InvalidState`] if the plant or a drive is borrowed.
    pub fn advance_to(&self, until: Instant) -> Result<(), Error> {
        let busy = Error::InvalidState("the pwm stack is in use");
        let mut plant = self.plant.try_borrow_mut().map_err(|_| busy)?;
        let mut left = self.drives.left.try_borrow_mut().map_err(|_| busy)?;
        let mut right = self.drives.right.try_borrow_mut().map_err(|_| busy)?;
        while plant.now() < until {
            let counts = plant.encoder_counts();
            let duty = |d: &mut SimPwmDrive, count: i64| {
                d.counter_mut().set(count);
                // A failed sample latches its fault in the drive, which the
                // executive sees at its next command; the bridge is released.
                let _ = d.sample();
                bridge_duty(d.bridge_mut())
            };
            let command = Tracks::new(
                MC_PER_DUTY * duty(&mut left, counts.left),
                MC_PER_DUTY * duty(&mut right, counts.right),
            );
            plant.set_command(command);
            plant.step();
        }
        Ok(())
    }
}
