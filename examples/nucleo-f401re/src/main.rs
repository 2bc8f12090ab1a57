//! crosstrack on a board of today: a NUCLEO-F401RE (STM32F401RE,
//! Cortex-M4F at 84 MHz) with an X-NUCLEO-IKS01A3 shield (LSM6DSO), two
//! sign–magnitude H-bridges (for example Pololu DRV8874 carriers in PH/EN
//! mode), two quadrature encoders and two Devantech SRF02 rangers.
//!
//! One cooperative loop on the cycle counter: every 1 ms both software
//! drives sample (encoder → PI → PWM); every 5 ms the gyro and the
//! rangefinders are serviced; every 30 ms the executive ticks (odometry,
//! sonar and IMU headings, the supervisor, the commands). The mission: 2 s
//! still (the gyro learns its bias), 60 s of identification along a wall,
//! then 4 m straight with the identified `C_R`, then stop. Pins, clocks
//! and timings: `README.md` beside this file.
#![no_std]
#![no_main]
#![deny(unsafe_code)]

mod board;
mod robot;

use core::cell::RefCell;

use cortex_m_rt::entry;
use panic_halt as _;
use stm32f4xx_hal::i2c::I2c;
use stm32f4xx_hal::qei::Qei;
use stm32f4xx_hal::rcc::Config;
use stm32f4xx_hal::{pac, prelude::*};

use crosstrack_core::time::Duration;
use crosstrack_core::tracks::Tracks;
use crosstrack_executive::{Control, Executive};
use crosstrack_hal::encoder::Extension;
use crosstrack_imu::{Address, DataRate, GyroHeading, Lsm6dso};
use crosstrack_pwm_drive::{PwmDrive, SignMagnitude};
use crosstrack_rangefinder::{Srf02, TwinRangefinder};
use crosstrack_sonar::TwinSonar;
use embedded_hal_bus::i2c::RefCellDevice;

use board::{BoardClock, Encoder};

/// What the robot is doing.
#[derive(Clone, Copy, PartialEq)]
enum Phase {
    /// Still, so that the gyro learns its bias.
    Settle,
    /// Along the wall: each track at 20 + 5·sin(2πt/16 s) mm/s.
    Identify,
    /// Straight, with the identified compensation.
    Drive,
    /// Stopped.
    Done,
}

const SETTLE: Duration = Duration::from_secs(2);
const IDENTIFY: Duration = Duration::from_secs(60);
const DISTANCE_MM: f32 = 4000.0;
const SPEED_MM_S: f32 = 100.0;

/// SRF02 addresses (7-bit; E0h is the factory's, E2h the second one's after
/// Devantech's address-change sequence).
const FRONT_RANGER: u8 = 0x70;
const REAR_RANGER: u8 = 0x71;
/// Sound at 20 °C, m/s.
const SPEED_OF_SOUND: f32 = 343.4;

/// Stops the program where a debugger finds it (the drives are released:
/// every PWM output is at zero duty after reset).
fn halt() -> ! {
    loop {
        cortex_m::asm::bkpt();
    }
}

#[entry]
fn main() -> ! {
    let (Some(dp), Some(mut cp)) = (pac::Peripherals::take(), cortex_m::Peripherals::take()) else {
        halt()
    };
    // 16 MHz HSI through the PLL: SYSCLK 84 MHz, APB1 42 MHz (its timers
    // 84 MHz), APB2 84 MHz. The HSI needs no solder bridge on any Nucleo.
    let mut rcc = dp
        .RCC
        .freeze(Config::hsi().sysclk(board::SYSCLK_HZ.Hz()).pclk1(42.MHz()));
    cp.DCB.enable_trace();
    cp.DWT.enable_cycle_counter();
    let cycles = RefCell::new(Extension::new(32).unwrap_or_else(|| halt()));
    let clock = BoardClock::new(&cycles);

    let gpioa = dp.GPIOA.split(&mut rcc);
    let gpiob = dp.GPIOB.split(&mut rcc);

    // PWM: TIM1 at 20 kHz (ARR 4199), CH1 on PA8 (D7) left, CH2 on PA9 (D8)
    // right; directions on PB14 and PB15 (CN10 28 and 26).
    let (_pwm, (ch1, ch2, ..)) = dp.TIM1.pwm_hz(20.kHz(), &mut rcc);
    let mut left_pwm = ch1.with(gpioa.pa8);
    let mut right_pwm = ch2.with(gpioa.pa9);
    left_pwm.enable();
    right_pwm.enable();
    let left_dir = gpiob.pb14.into_push_pull_output();
    let right_dir = gpiob.pb15.into_push_pull_output();

    // Encoders: TIM3 on PA6/PA7 (D12/D11) left, TIM4 on PB6/PB7 (D10,
    // CN7 21) right, 16 bits, 4× decoding.
    let (tim3, _left_pins) = Qei::new(dp.TIM3, (gpioa.pa6, gpioa.pa7), &mut rcc).release();
    let (tim4, _right_pins) = Qei::new(dp.TIM4, (gpiob.pb6, gpiob.pb7), &mut rcc).release();

    let (Ok(left_config), Ok(right_config)) = (
        robot::drive(robot::MODEL.k_l),
        robot::drive(robot::MODEL.k_r),
    ) else {
        halt()
    };
    let (Ok(left), Ok(right)) = (
        PwmDrive::new(
            SignMagnitude::new(left_pwm, left_dir),
            Encoder::new(tim3),
            left_config,
        ),
        PwmDrive::new(
            SignMagnitude::new(right_pwm, right_dir),
            Encoder::new(tim4),
            right_config,
        ),
    ) else {
        halt()
    };

    // I2C1 at 400 kHz on PB8 (SCL, D15) and PB9 (SDA, D14): the shield's
    // LSM6DSO at 6Bh and the two rangers.
    let i2c = RefCell::new(I2c::new(
        dp.I2C1,
        (gpiob.pb8, gpiob.pb9),
        400.kHz(),
        &mut rcc,
    ));
    let mut imu = Lsm6dso::new_i2c(
        RefCellDevice::new(&i2c),
        Address::High,
        crosstrack_imu::Config {
            rate: DataRate::Hz208,
            ..crosstrack_imu::Config::default()
        },
    );
    if imu.init().is_err() {
        halt()
    }
    let Ok(heading) = GyroHeading::new(imu, robot::gyro()) else {
        halt()
    };
    let rangers = TwinRangefinder::new(
        Srf02::new(RefCellDevice::new(&i2c), FRONT_RANGER, SPEED_OF_SOUND),
        Srf02::new(RefCellDevice::new(&i2c), REAR_RANGER, SPEED_OF_SOUND),
        clock,
        robot::rangefinders(),
    );

    let (Ok(estimator), Ok(supervisor)) = (TwinSonar::new(robot::sonar()), robot::supervisor())
    else {
        halt()
    };
    let Ok(mut exec) = Executive::with_heading(
        robot::executive(),
        left,
        right,
        rangers,
        estimator,
        heading,
        Control::Hybrid(supervisor),
    ) else {
        halt()
    };
    if exec.start().is_err() {
        halt()
    }

    let start = clock.instant();
    let mut next = start;
    let mut sample = 0_u32;
    let mut phase = Phase::Settle;
    let mut phase_start = start;
    loop {
        // The 1 kHz beat: wait for the next sample instant.
        let mut now = clock.instant();
        while now < next {
            now = clock.instant();
        }
        next = next.saturating_add(robot::DRIVE_PERIOD);
        sample = sample.wrapping_add(1);

        let (l, r) = exec.drives_mut();
        // A failed sample latches its fault in the drive (bridge released);
        // the executive sees it at its next command.
        let _ = l.sample();
        let _ = r.sample();
        if sample.is_multiple_of(robot::SAMPLES_PER_SERVICE) {
            let _ = exec.heading_mut().update(now);
            let _ = exec.sonar_mut().service();
        }
        if !sample.is_multiple_of(robot::SAMPLES_PER_TICK) {
            continue;
        }

        let elapsed = now.saturating_duration_since(phase_start);
        let target = match phase {
            Phase::Settle if elapsed >= SETTLE => {
                (phase, phase_start) = (Phase::Identify, now);
                0.0
            }
            Phase::Identify if elapsed >= IDENTIFY => {
                if let Control::Hybrid(s) = exec.control_mut() {
                    s.fix();
                }
                let _ = exec.reset_pose(Default::default());
                (phase, phase_start) = (Phase::Drive, now);
                0.0
            }
            Phase::Identify => {
                let t = elapsed.as_secs_f32();
                20.0 + 5.0 * libm::sinf(core::f32::consts::TAU * t / 16.0)
            }
            Phase::Drive if exec.odometer_mm() >= DISTANCE_MM => {
                phase = Phase::Done;
                0.0
            }
            Phase::Drive => SPEED_MM_S,
            Phase::Settle | Phase::Done => 0.0,
        };
        let _ = exec.set_target(now, Tracks::both(target));
        // Faults do not end the tick: the monitor's action (hold, stop,
        // latched stop) is in the report.
        let _ = exec.tick(now);
    }
}
