//! The software drive loop alone (`crosstrack-pwm-drive`), on the target:
//! one `PwmDrive` over embedded-hal PWM, pin and 16-bit counter doubles
//! wired to a first-order motor (546 mm/s at full duty, 1 s time constant:
//! the pwm stack's bare motor), sampled at 1 kHz. Used for the panic check
//! (feature `panic-never`: the drive loop has no reachable panic), the
//! instruction count of one sample (`fw_drive_sample`) and as an
//! executable check: a step, a reversal through zero, a stall that trips
//! the drive, and the recovery after the acknowledgement.
#![no_std]
#![no_main]

use core::cell::Cell;
use core::convert::Infallible;

use cortex_m_rt::entry;

use crosstrack_firmware::out::{self, Out};
use crosstrack_hal::encoder::{self, QuadratureCounter};
use crosstrack_hal::track_drive::{Mode, TrackDrive};
use crosstrack_pwm_drive::{DriveConfig, Fault, PwmDrive, Sample, SignMagnitude};
use embedded_hal::digital::{self, OutputPin};
use embedded_hal::pwm::{self, SetDutyCycle};

crosstrack_firmware::panic_handler!(a_panic_path_is_reachable_in_the_drive_loop);

/// The motor: `τ·v̇ = b·d − v`, track speed `v` in mm/s, counted at
/// `COUNTS_PER_MM`; `held` blocks it (a stall).
struct Motor {
    speed_mm_s: Cell<f32>,
    counts: Cell<i64>,
    fraction: Cell<f32>,
    duty: Cell<u16>,
    forward: Cell<bool>,
    held: Cell<bool>,
}

const FULL_DUTY_MM_S: f32 = 546.0;
/// `1 − e^{−1 ms / 1 s}`.
const LAG: f32 = 9.995e-4;
const COUNTS_PER_MM: f32 = 130.8;
const MAX_DUTY: u16 = 4200;

impl Motor {
    const fn new() -> Self {
        Self {
            speed_mm_s: Cell::new(0.0),
            counts: Cell::new(0),
            fraction: Cell::new(0.0),
            duty: Cell::new(0),
            forward: Cell::new(true),
            held: Cell::new(false),
        }
    }

    fn duty(&self) -> f32 {
        let m = f32::from(self.duty.get()) / f32::from(MAX_DUTY);
        if self.forward.get() { m } else { -m }
    }

    /// One millisecond.
    fn advance(&self) {
        let v = if self.held.get() {
            0.0
        } else {
            let v = self.speed_mm_s.get();
            v + LAG * (FULL_DUTY_MM_S * self.duty() - v)
        };
        self.speed_mm_s.set(v);
        let total = self.fraction.get() + v * COUNTS_PER_MM * 1e-3;
        // |total| stays far below i32's range in one millisecond.
        #[allow(clippy::cast_possible_truncation)]
        let whole = total as i32;
        self.fraction.set(total - whole as f32);
        self.counts
            .set(self.counts.get().wrapping_add(i64::from(whole)));
    }
}

struct Pwm<'a>(&'a Motor);
impl pwm::ErrorType for Pwm<'_> {
    type Error = Infallible;
}
impl SetDutyCycle for Pwm<'_> {
    fn max_duty_cycle(&self) -> u16 {
        MAX_DUTY
    }
    fn set_duty_cycle(&mut self, duty: u16) -> Result<(), Infallible> {
        self.0.duty.set(duty);
        Ok(())
    }
}

struct Direction<'a>(&'a Motor);
impl digital::ErrorType for Direction<'_> {
    type Error = Infallible;
}
impl OutputPin for Direction<'_> {
    fn set_low(&mut self) -> Result<(), Infallible> {
        self.0.forward.set(false);
        Ok(())
    }
    fn set_high(&mut self) -> Result<(), Infallible> {
        self.0.forward.set(true);
        Ok(())
    }
}

struct Counter<'a>(&'a Motor);
impl encoder::ErrorType for Counter<'_> {
    type Error = Infallible;
}
impl QuadratureCounter for Counter<'_> {
    fn count(&mut self) -> Result<u32, Infallible> {
        // A 16-bit timer shows the low bits.
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        Ok((self.0.counts.get() & 0xFFFF) as u32)
    }
    fn width_bits(&self) -> u8 {
        16
    }
}

type Drive<'a> = PwmDrive<SignMagnitude<Pwm<'a>, Direction<'a>>, Counter<'a>>;

/// One sample of the drive loop (what a board's 1 kHz timer runs).
#[inline(never)]
fn fw_drive_sample(d: &mut Drive<'_>) -> Option<Sample> {
    d.sample().ok()
}

/// `ms` samples; counts the samples whose duty changed sign without a zero
/// sample between.
fn run(d: &mut Drive<'_>, motor: &Motor, ms: u32, shoot_through: &mut u32) {
    for _ in 0..ms {
        let before = d.duty();
        fw_drive_sample(d);
        if before * d.duty() < 0.0 {
            *shoot_through += 1;
        }
        motor.advance();
    }
}

/// mm/s to µm/s, for integer output.
fn um_s(x: f32) -> i32 {
    #[allow(clippy::cast_possible_truncation)]
    let v = (x * 1000.0) as i32;
    v
}

#[entry]
fn main() -> ! {
    let motor = Motor::new();
    let Ok(mut d) = PwmDrive::new(
        SignMagnitude::new(Pwm(&motor), Direction(&motor)),
        Counter(&motor),
        DriveConfig::default(),
    ) else {
        out::exit(false)
    };
    let mut flips = 0_u32;
    let ok = d.initialise().is_ok()
        && d.set_mode(Mode::ProportionalVelocity).is_ok()
        && d.set_velocity(40.0).is_ok();
    // A step: first order, 0.1 s: within 0.2 mm/s after 2 s.
    run(&mut d, &motor, 2000, &mut flips);
    let step = motor.speed_mm_s.get();
    // A reversal through zero: saturated on the way (80 mm/s × kp is
    // beyond the duty limit), then the motor's own 1 s mode: within
    // 0.2 mm/s after 4 s.
    let ok = ok && d.set_velocity(-40.0).is_ok();
    run(&mut d, &motor, 4000, &mut flips);
    let reversed = motor.speed_mm_s.get();
    // A stall: the track held for 1 s trips the drive after 0.5 s.
    motor.held.set(true);
    run(&mut d, &motor, 1000, &mut flips);
    let stalled = d.fault() == Some(Fault::Stall) && d.duty() == 0.0;
    motor.held.set(false);
    // Acknowledged, it drives again.
    let ok = ok && d.set_mode(Mode::ProportionalVelocity).is_ok() && d.set_velocity(20.0).is_ok();
    run(&mut d, &motor, 2000, &mut flips);
    let recovered = motor.speed_mm_s.get();
    let close = |v: f32, target: f32| (v - target).abs() < 0.2;
    let passed = ok
        && close(step, 40.0)
        && close(reversed, -40.0)
        && stalled
        && close(recovered, 20.0)
        && flips == 0;
    Out::new()
        .str("drive: step ")
        .i32(um_s(step))
        .str(" um/s (40 mm/s), reversed ")
        .i32(um_s(reversed))
        .str(", stall tripped ")
        .str(if stalled { "yes" } else { "no" })
        .str(", recovered ")
        .i32(um_s(recovered))
        .str(" (20 mm/s), sign flips without a zero sample ")
        .u32(flips)
        .str("\nstate: drive ")
        .u32(size_of::<Drive<'static>>() as u32)
        .str(" bytes\n")
        .str(if passed { "PASS\n" } else { "FAIL\n" });
    out::exit(passed)
}
