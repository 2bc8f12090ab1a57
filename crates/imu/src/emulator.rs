//! An LSM6DSO at the register level behind an embedded-hal I2C bus, for
//! simulation: the driver talks to it as to the part, and the simulation
//! feeds it the angular rate it should measure (errors included: the
//! emulator quantises and samples, nothing more).
//!
//! Modelled: `WHO_AM_I`, the software reset (complete at once), `CTRL2_G`'s
//! data rate and full scale, `IF_INC`, `STATUS_REG.GDA` (set by each new
//! sample, cleared when the gyro output registers are read) and the output
//! registers; a gyro that is off (`ODR_G = 0`) produces no samples. Not
//! modelled: the accelerometer, FIFO, interrupts, filters (the samples are
//! the rate at the sample instant).

use embedded_hal::i2c::{self, ErrorKind, I2c, NoAcknowledgeSource, Operation, SevenBitAddress};

use crate::lsm6dso::{Address, register};

/// The bus error: the address was not acknowledged, or a write was empty.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BusError(ErrorKind);

impl i2c::Error for BusError {
    fn kind(&self) -> ErrorKind {
        self.0
    }
}

/// The emulated part.
#[derive(Debug, Clone, PartialEq)]
pub struct Emulator {
    address: u8,
    registers: [u8; 0x80],
    pointer: u8,
    /// Time since the last sample, s.
    phase_s: f32,
    /// Transactions to fail from now on (a disconnected part), for tests.
    pub nack: bool,
}

/// `CTRL3_C`'s reset value: `IF_INC`.
const CTRL3_C_RESET: u8 = register::IF_INC;

impl Emulator {
    /// A part at `address`, as after power-on (gyro off).
    #[must_use]
    pub fn new(address: Address) -> Self {
        let mut registers = [0; 0x80];
        if let Some(r) = registers.get_mut(usize::from(register::WHO_AM_I)) {
            *r = register::ID_LSM6DSO;
        }
        if let Some(r) = registers.get_mut(usize::from(register::CTRL3_C)) {
            *r = CTRL3_C_RESET;
        }
        Self {
            address: address.bits(),
            registers,
            pointer: 0,
            phase_s: 0.0,
            nack: false,
        }
    }

    fn get(&self, register: u8) -> u8 {
        self.registers
            .get(usize::from(register))
            .copied()
            .unwrap_or(0)
    }

    fn set(&mut self, register: u8, value: u8) {
        if let Some(r) = self.registers.get_mut(usize::from(register)) {
            *r = value;
        }
    }

    /// The data rate `CTRL2_G` selects, Hz (0: off).
    #[must_use]
    pub fn rate_hz(&self) -> f32 {
        match self.get(register::CTRL2_G) >> 4 {
            0b0001 => 12.5,
            0b0010 => 26.0,
            0b0011 => 52.0,
            0b0100 => 104.0,
            0b0101 => 208.0,
            0b0110 => 416.0,
            0b0111 => 833.0,
            0b1000 => 1666.0,
            0b1001 => 3332.0,
            0b1010 => 6664.0,
            _ => 0.0,
        }
    }

    /// The sensitivity `CTRL2_G` selects, rad/s per LSB.
    fn rad_s_per_lsb(&self) -> f32 {
        let ctrl2 = self.get(register::CTRL2_G);
        let mdps = if ctrl2 & 0b10 != 0 {
            4.375
        } else {
            match (ctrl2 >> 2) & 0b11 {
                0b00 => 8.75,
                0b01 => 17.5,
                0b10 => 35.0,
                _ => 70.0,
            }
        };
        mdps * 1e-3 * core::f32::consts::PI / 180.0
    }

    /// Lets `dt_s` seconds pass with the part measuring `rate_rad_s` (x, y,
    /// z, rad/s): a sample at each data-rate period that ends in it.
    pub fn advance(&mut self, dt_s: f32, rate_rad_s: [f32; 3]) {
        let hz = self.rate_hz();
        if !(hz > 0.0 && dt_s.is_finite() && dt_s > 0.0) {
            return;
        }
        let period = 1.0 / hz;
        self.phase_s += dt_s;
        if self.phase_s < period {
            return;
        }
        // One sample per period elapsed; the registers hold the newest.
        self.phase_s %= period;
        let lsb = self.rad_s_per_lsb();
        let x = register::OUTX_L_G;
        for (base, rate) in [x, x.wrapping_add(2), x.wrapping_add(4)]
            .into_iter()
            .zip(rate_rad_s)
        {
            let counts = libm::roundf(rate / lsb).clamp(f32::from(i16::MIN), f32::from(i16::MAX));
            // In i16's range after the clamp (NaN becomes 0).
            #[allow(clippy::cast_possible_truncation)]
            let [lo, hi] = (counts as i16).to_le_bytes();
            self.set(base, lo);
            self.set(base.wrapping_add(1), hi);
        }
        let status = self.get(register::STATUS_REG);
        self.set(register::STATUS_REG, status | register::GDA);
    }

    fn write_byte(&mut self, value: u8) {
        let r = self.pointer;
        if r == register::CTRL3_C && value & register::SW_RESET != 0 {
            // The reset completes at once: registers to their reset values.
            let (address, nack) = (self.address, self.nack);
            *self = Self::new(Address::High);
            self.address = address;
            self.nack = nack;
            self.pointer = r;
        } else {
            self.set(r, value);
        }
        self.step_pointer();
    }

    fn read_byte(&mut self) -> u8 {
        let r = self.pointer;
        let value = self.get(r);
        if (register::OUTX_L_G..register::OUTX_L_G.wrapping_add(6)).contains(&r) {
            let status = self.get(register::STATUS_REG);
            self.set(register::STATUS_REG, status & !register::GDA);
        }
        self.step_pointer();
        value
    }

    fn step_pointer(&mut self) {
        if self.get(register::CTRL3_C) & register::IF_INC != 0 {
            self.pointer = self.pointer.wrapping_add(1) & 0x7F;
        }
    }
}

impl i2c::ErrorType for Emulator {
    type Error = BusError;
}

impl I2c<SevenBitAddress> for Emulator {
    fn transaction(
        &mut self,
        address: u8,
        operations: &mut [Operation<'_>],
    ) -> Result<(), BusError> {
        if self.nack || address != self.address {
            return Err(BusError(ErrorKind::NoAcknowledge(
                NoAcknowledgeSource::Address,
            )));
        }
        for op in operations {
            match op {
                Operation::Write(bytes) => {
                    let Some((&first, rest)) = bytes.split_first() else {
                        return Err(BusError(ErrorKind::Other));
                    };
                    self.pointer = first & 0x7F;
                    for &b in rest {
                        self.write_byte(b);
                    }
                }
                Operation::Read(buf) => {
                    for b in buf.iter_mut() {
                        *b = self.read_byte();
                    }
                }
            }
        }
        Ok(())
    }
}
