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
//!
//! # The IMU
//!
//! An emulated LSM6DSO ([`crosstrack_imu::emulator`]) on a simulated I2C
//! bus measures the body's yaw rate (the plant's heading change over each
//! physics step) plus a bias (constant, plus a rate random walk) and white
//! noise of the configured density ([`ImuModel`]); the real driver reads it
//! and a [`GyroHeading`] integrates it at every physics step (a board's
//! fast loop), learning its bias while the executive says the robot is
//! still. The executive reads the heading through an [`ImuHandle`].

use core::cell::{Cell, RefCell};
use core::convert::Infallible;

use crosstrack_core::Error;
use crosstrack_core::rand::Rng;
use crosstrack_core::time::Instant;
use crosstrack_core::tracks::Tracks;
use crosstrack_hal::encoder::{self, QuadratureCounter};
use crosstrack_hal::shared::Shared;
use crosstrack_imu::emulator::Emulator;
use crosstrack_imu::lsm6dso::I2cInterface;
use crosstrack_imu::{Address, Config, GyroConfig, GyroHeading, Lsm6dso};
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

/// The simulated gyro's errors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuModel {
    /// Bias (zero-rate level) at power-on, rad/s.
    pub bias_rad_s: f32,
    /// Rate noise density `N`, rad/s/√Hz: each sample's noise is `N·√f` at
    /// the data rate `f`, so that integrating every sample walks by `N²`
    /// rad²/s.
    pub noise_density_rad_s_rt_hz: f32,
    /// Bias instability as a rate random walk, rad/s/√s.
    pub bias_walk_rad_s_rt_s: f32,
}

impl Default for ImuModel {
    /// 0.5 °/s of bias and the heading's default noise density and bias
    /// walk ([`GyroConfig::default`]).
    fn default() -> Self {
        let g = GyroConfig::default();
        Self {
            bias_rad_s: 0.5_f32.to_radians(),
            noise_density_rad_s_rt_hz: g.noise_density_rad_s_rt_hz,
            bias_walk_rad_s_rt_s: g.bias_walk_rad_s_rt_s,
        }
    }
}

/// The simulated IMU: the driver on the emulated part, under the heading.
pub type SimImu = GyroHeading<Lsm6dso<I2cInterface<Emulator>>>;
/// The executive's handle on the IMU's heading.
pub type ImuHandle<'a> = Shared<'a, SimImu>;

/// The random stream of the gyro's noise (the plant's are 1–4).
const IMU_STREAM: u64 = 101;

/// The gyro's errors as they evolve.
#[derive(Debug)]
struct GyroErrors {
    model: ImuModel,
    bias_rad_s: f32,
    rng: Rng,
}

fn new_imu(model: &ImuModel) -> Result<SimImu, Error> {
    let mut part = Lsm6dso::new_i2c(
        Emulator::new(Address::High),
        Address::High,
        Config::default(),
    );
    part.init()
        .map_err(|_| Error::InvalidState("the LSM6DSO emulator refused its initialisation"))?;
    GyroHeading::new(
        part,
        GyroConfig {
            noise_density_rad_s_rt_hz: model.noise_density_rad_s_rt_hz,
            bias_walk_rad_s_rt_s: model.bias_walk_rad_s_rt_s,
            ..GyroConfig::default()
        },
    )
    .map_err(Error::InvalidParameter)
}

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
    imu: RefCell<SimImu>,
    gyro: RefCell<GyroErrors>,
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
        Self::with_tuning(functional, seed, ImuModel::default(), |c| c)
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
        imu: ImuModel,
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
            imu: RefCell::new(new_imu(&imu)?),
            gyro: RefCell::new(GyroErrors {
                model: imu,
                bias_rad_s: imu.bias_rad_s,
                rng: Rng::substream(seed, IMU_STREAM),
            }),
        })
    }

    /// The executive's handle on the IMU's heading.
    #[must_use]
    pub fn imu(&self) -> ImuHandle<'_> {
        Shared::new(&self.imu)
    }

    /// The IMU (its heading and the emulated part).
    #[must_use]
    pub const fn imu_cell(&self) -> &RefCell<SimImu> {
        &self.imu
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
    /// off) and the motors get no command; the IMU restarts (its bias is
    /// learnt again at the next standstill).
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
        let model = self.gyro.try_borrow().map_err(|_| busy)?.model;
        *self.imu.try_borrow_mut().map_err(|_| busy)? = new_imu(&model)?;
        Ok(())
    }

    /// Runs the physics, both drive loops and the IMU in lockstep until
    /// `until`: at each physics step each drive samples its counter and
    /// writes its bridge, the bridges' duties drive the motors, and the
    /// gyro measures the step's yaw rate, which the heading integrates.
    ///
    /// # Errors
    /// [`Error::InvalidState`] if the plant or a drive is borrowed.
    pub fn advance_to(&self, until: Instant) -> Result<(), Error> {
        let busy = Error::InvalidState("the pwm stack is in use");
        let mut plant = self.plant.try_borrow_mut().map_err(|_| busy)?;
        let mut left = self.drives.left.try_borrow_mut().map_err(|_| busy)?;
        let mut right = self.drives.right.try_borrow_mut().map_err(|_| busy)?;
        let mut imu = self.imu.try_borrow_mut().map_err(|_| busy)?;
        let mut gyro = self.gyro.try_borrow_mut().map_err(|_| busy)?;
        let h = plant.step_s();
        let rate_hz = imu.gyro_mut().sample_period_s().recip();
        let noise = gyro.model.noise_density_rad_s_rt_hz * libm::sqrtf(rate_hz);
        let walk = gyro.model.bias_walk_rad_s_rt_s * libm::sqrtf(h);
        while plant.now() < until {
            let theta = plant.pose().theta_rad;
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
            let yaw_rate = (plant.pose().theta_rad - theta) / h;
            let g = &mut *gyro;
            g.bias_rad_s += walk * g.rng.normal();
            let measured = yaw_rate + g.bias_rad_s + noise * g.rng.normal();
            imu.gyro_mut()
                .interface_mut()
                .bus_mut()
                .advance(h, [0.0, 0.0, measured]);
            // A gyro error shows in the executive's next heading call.
            let _ = imu.update(plant.now());
        }
        Ok(())
    }
}
