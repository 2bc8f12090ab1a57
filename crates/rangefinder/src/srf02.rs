//! The Devantech SRF02 ultrasonic ranger (and the register-compatible
//! SRF08, SRF10, SRF235) over embedded-hal 1.0 I2C: a [`Rangefinder`].
//!
//! | register | read | write |
//! |---|---|---|
//! | 0 | software revision; 0xFF while ranging (the part does not answer on I2C then) | command: 0x50 inches, 0x51 cm, 0x52 µs |
//! | 2, 3 | the range, high byte first (0: no echo) | — |
//!
//! The driver ranges in µs (flight time, there and back) and converts with
//! the speed of sound: at 20 °C, 343.4 m/s, 0.1717 mm per µs. The part
//! needs 65 ms per measurement; it reads nothing closer than about 150 mm.
//! Default address E0h (8-bit), 70h as embedded-hal's 7-bit address.

use embedded_hal::i2c::I2c;

use crate::twin::Rangefinder;
use crosstrack_hal::orientation::Echo;

/// The command register.
const COMMAND: u8 = 0x00;
/// "Real ranging mode, result in µs".
const RANGE_US: u8 = 0x52;
/// The range's high byte (the low byte follows).
const RANGE_HIGH: u8 = 0x02;
/// Register 0 while the part is ranging.
const BUSY: u8 = 0xFF;

/// The default 7-bit address (E0h as Devantech writes it).
pub const DEFAULT_ADDRESS: u8 = 0x70;

/// One ranger.
#[derive(Debug)]
pub struct Srf02<I> {
    i2c: I,
    address: u8,
    /// mm per µs of flight (there and back): half the speed of sound.
    mm_per_us: f32,
}

impl<I: I2c> Srf02<I> {
    /// The ranger at `address` (7-bit), sound at `speed_of_sound_m_s`.
    pub fn new(i2c: I, address: u8, speed_of_sound_m_s: f32) -> Self {
        Self {
            i2c,
            address,
            mm_per_us: 0.5 * speed_of_sound_m_s * 1e-3,
        }
    }

    /// Gives the bus back.
    pub fn release(self) -> I {
        self.i2c
    }
}

impl<I: I2c> Rangefinder for Srf02<I> {
    type Error = I::Error;

    fn start(&mut self) -> Result<(), I::Error> {
        self.i2c.write(self.address, &[COMMAND, RANGE_US])
    }

    /// Register 0 first: 0xFF (or no answer, which a busy part gives) is
    /// still ranging; then the two range bytes.
    fn result(&mut self) -> Result<Option<Echo>, I::Error> {
        let mut revision = [0];
        if self
            .i2c
            .write_read(self.address, &[COMMAND], &mut revision)
            .is_err()
            || revision[0] == BUSY
        {
            return Ok(None);
        }
        let mut range = [0; 2];
        self.i2c
            .write_read(self.address, &[RANGE_HIGH], &mut range)?;
        let us = u16::from_be_bytes(range);
        Ok(Some(if us == 0 {
            Echo::None
        } else {
            Echo::Range(f32::from(us) * self.mm_per_us)
        }))
    }
}
