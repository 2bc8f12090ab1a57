//! What the STM32F401 gives the hal traits: a timer's quadrature counter
//! and a clock from the core's cycle counter. The PWM channels, GPIO pins
//! and I2C bus are `stm32f4xx-hal`'s, which implement embedded-hal 1.0
//! themselves.

use core::cell::RefCell;
use core::convert::Infallible;
use core::ops::Deref;

use cortex_m::peripheral::DWT;
use crosstrack_core::time::Instant;
use crosstrack_hal::clock::{self, Clock};
use crosstrack_hal::encoder::{self, Extension, QuadratureCounter};
use stm32f4xx_hal::pac::tim3;

/// A general-purpose 16-bit timer (TIM3, TIM4) in encoder mode, set up by
/// `stm32f4xx-hal`'s `Qei` and handed over with its input filter raised:
/// `fCK_INT`, N = 8, so an edge must be stable for 8 timer clocks (95 ns at
/// 84 MHz). The timer then cannot count faster than 21 M counts/s (both
/// channels at their fastest), 21 000 counts per millisecond: below the
/// 32 767 a 16-bit counter read at 1 kHz can follow, so the drive's
/// extension is exact at any speed the timer can see.
pub struct Encoder<T> {
    timer: T,
}

impl<T: Deref<Target = tim3::RegisterBlock>> Encoder<T> {
    /// Takes over a timer `Qei` configured (from `Qei::release`).
    pub fn new(timer: T) -> Self {
        timer
            .ccmr1_input()
            .modify(|_, w| w.ic1f().fck_int_n8().ic2f().fck_int_n8());
        Self { timer }
    }
}

impl<T> encoder::ErrorType for Encoder<T> {
    type Error = Infallible;
}

impl<T: Deref<Target = tim3::RegisterBlock>> QuadratureCounter for Encoder<T> {
    fn count(&mut self) -> Result<u32, Infallible> {
        Ok(self.timer.cnt().read().bits())
    }
    fn width_bits(&self) -> u8 {
        16
    }
}

/// The core clock, Hz (`SYSCLK`, see `main`).
pub const SYSCLK_HZ: u32 = 84_000_000;
/// Core cycles per µs.
const CYCLES_PER_US: u64 = (SYSCLK_HZ / 1_000_000) as u64;

/// Time from the Cortex-M4's cycle counter (`DWT.CYCCNT`, 32 bits at
/// 84 MHz: it wraps every 51 s), extended to 64 bits. Every copy shares one
/// extension, so all of them tell the same time; something must read it at
/// least every 25 s (the 1 kHz loop does).
#[derive(Clone, Copy)]
pub struct BoardClock<'a> {
    cycles: &'a RefCell<Extension>,
}

impl<'a> BoardClock<'a> {
    /// A clock on `cycles` (an [`Extension`] of 32 bits); the cycle counter
    /// must be running (`DWT::enable_cycle_counter`).
    pub const fn new(cycles: &'a RefCell<Extension>) -> Self {
        Self { cycles }
    }

    /// Now, µs since the first reading (infallible: a cycle counter does
    /// not fail; a re-entrant read returns the last time).
    pub fn instant(&self) -> Instant {
        let cycles = match self.cycles.try_borrow_mut() {
            Ok(mut e) => e.update(DWT::cycle_count()),
            Err(_) => 0,
        };
        Instant::from_micros(cycles.unsigned_abs() / CYCLES_PER_US)
    }
}

impl clock::ErrorType for BoardClock<'_> {
    type Error = Infallible;
}

impl Clock for BoardClock<'_> {
    fn now(&mut self) -> Result<Instant, Infallible> {
        Ok(self.instant())
    }
}
