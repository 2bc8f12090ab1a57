//! The ST LSM6DSO (and its register-compatible LSM6DSOX, LSM6DSL,
//! LSM6DS3TR-C) gyroscope at the register level, over embedded-hal 1.0 I2C
//! or SPI: the yaw rate, nothing else.
//!
//! Why the register level: the part sits on ST's X-NUCLEO-IKS01A3 shield
//! and many breakouts, but no maintained, permissively licensed
//! embedded-hal 1.0 driver for it exists (ST's own Rust drivers cover newer
//! parts), and the gyro needs five registers.
//!
//! | register | address | use |
//! |---|---|---|
//! | `WHO_AM_I` | 0Fh | 6Ch (LSM6DSO/DSOX), 6Ah (LSM6DSL/DS3TR-C) |
//! | `CTRL1_XL` | 10h | 00h: accelerometer off |
//! | `CTRL2_G` | 11h | `ODR_G[7:4]`, `FS_G[3:2]`, `FS_125[1]` |
//! | `CTRL3_C` | 12h | `BDU[6]` (output registers not updated between the two bytes' reads), `IF_INC[2]` (auto-increment), `SW_RESET[0]` |
//! | `STATUS_REG` | 1Eh | `GDA[1]`: a new gyro sample |
//! | `OUTX_L_G` … `OUTZ_H_G` | 22h–27h | angular rate, two's complement, little endian |
//!
//! On I2C the register address is written and the data read in one
//! write–read; on SPI (mode 3) the first byte is the address with bit 7 set
//! for a read. Sensitivity (datasheet DS12140 Table 2): 4.375, 8.75, 17.5,
//! 35, 70 mdps/LSB at ±125, ±250, ±500, ±1000, ±2000 dps.

use core::fmt;

use crosstrack_hal::orientation::ErrorKind;
use embedded_hal::i2c::I2c;
use embedded_hal::spi::{Operation, SpiDevice};

/// The register addresses the driver uses (datasheet names).
pub mod register {
    /// `WHO_AM_I`.
    pub const WHO_AM_I: u8 = 0x0F;
    /// `CTRL1_XL`: accelerometer control.
    pub const CTRL1_XL: u8 = 0x10;
    /// `CTRL2_G`: gyroscope control.
    pub const CTRL2_G: u8 = 0x11;
    /// `CTRL3_C`: interface control.
    pub const CTRL3_C: u8 = 0x12;
    /// `STATUS_REG`.
    pub const STATUS_REG: u8 = 0x1E;
    /// `OUTX_L_G`: the first of six angular-rate bytes (X, Y, Z).
    pub const OUTX_L_G: u8 = 0x22;
    /// `CTRL3_C` bits.
    pub const BDU: u8 = 1 << 6;
    /// `CTRL3_C` bits.
    pub const IF_INC: u8 = 1 << 2;
    /// `CTRL3_C` bits.
    pub const SW_RESET: u8 = 1 << 0;
    /// `STATUS_REG` bit: gyroscope data available.
    pub const GDA: u8 = 1 << 1;
    /// `WHO_AM_I` of the LSM6DSO and LSM6DSOX.
    pub const ID_LSM6DSO: u8 = 0x6C;
    /// `WHO_AM_I` of the LSM6DSL and LSM6DS3TR-C.
    pub const ID_LSM6DSL: u8 = 0x6A;
}

/// The I2C address (7 bits): `SA0` low 6Ah, high 6Bh (the X-NUCLEO-IKS01A3's).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Address {
    /// `SA0` low: 6Ah.
    Low,
    /// `SA0` high: 6Bh.
    #[default]
    High,
}

impl Address {
    /// The 7-bit address.
    #[must_use]
    pub const fn bits(self) -> u8 {
        match self {
            Self::Low => 0x6A,
            Self::High => 0x6B,
        }
    }
}

/// Gyroscope output data rate (`ODR_G`), Hz.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[repr(u8)]
pub enum DataRate {
    /// 26 Hz.
    Hz26 = 0b0010,
    /// 52 Hz.
    Hz52 = 0b0011,
    /// 104 Hz.
    #[default]
    Hz104 = 0b0100,
    /// 208 Hz.
    Hz208 = 0b0101,
    /// 416 Hz.
    Hz416 = 0b0110,
    /// 833 Hz.
    Hz833 = 0b0111,
}

impl DataRate {
    /// The rate, Hz.
    #[must_use]
    pub const fn hz(self) -> f32 {
        match self {
            Self::Hz26 => 26.0,
            Self::Hz52 => 52.0,
            Self::Hz104 => 104.0,
            Self::Hz208 => 208.0,
            Self::Hz416 => 416.0,
            Self::Hz833 => 833.0,
        }
    }
}

/// Gyroscope full scale, dps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum FullScale {
    /// ±125 dps.
    Dps125,
    /// ±250 dps: a robot turns far slower; the finest of the usual ranges.
    #[default]
    Dps250,
    /// ±500 dps.
    Dps500,
    /// ±1000 dps.
    Dps1000,
    /// ±2000 dps.
    Dps2000,
}

impl FullScale {
    /// `FS_G[3:2]` and `FS_125[1]` of `CTRL2_G`.
    const fn bits(self) -> u8 {
        match self {
            Self::Dps125 => 0b0010,
            Self::Dps250 => 0b0000,
            Self::Dps500 => 0b0100,
            Self::Dps1000 => 0b1000,
            Self::Dps2000 => 0b1100,
        }
    }

    /// Sensitivity, rad/s per LSB (the datasheet's mdps/LSB).
    #[must_use]
    pub const fn rad_s_per_lsb(self) -> f32 {
        let mdps = match self {
            Self::Dps125 => 4.375,
            Self::Dps250 => 8.75,
            Self::Dps500 => 17.5,
            Self::Dps1000 => 35.0,
            Self::Dps2000 => 70.0,
        };
        mdps * 1e-3 * core::f32::consts::PI / 180.0
    }
}

/// Which body axis is the robot's yaw (up), as the part is mounted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum YawAxis {
    /// The part's +Z points up (mounted flat, face up).
    #[default]
    PlusZ,
    /// The part's +Z points down.
    MinusZ,
    /// +X up (mounted on a vertical face).
    PlusX,
    /// +Y up.
    PlusY,
}

/// The driver's settings.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Config {
    /// Output data rate. Default 104 Hz.
    pub rate: DataRate,
    /// Full scale. Default ±250 dps.
    pub full_scale: FullScale,
    /// The yaw axis. Default +Z.
    pub yaw: YawAxis,
}

/// A driver error, generic over the bus error `E`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Error<E> {
    /// The bus failed.
    Bus(E),
    /// `WHO_AM_I` read this, not a supported part.
    WrongDevice(u8),
    /// The software reset did not complete.
    ResetTimeout,
    /// Used before [`Lsm6dso::init`].
    NotInitialised,
}

impl<E: fmt::Debug> fmt::Display for Error<E> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Bus(e) => write!(f, "LSM6DSO bus error: {e:?}"),
            Self::WrongDevice(id) => write!(f, "not an LSM6DSO: WHO_AM_I = {id:#04x}"),
            Self::ResetTimeout => f.write_str("LSM6DSO software reset did not complete"),
            Self::NotInitialised => f.write_str("LSM6DSO not initialised"),
        }
    }
}

impl<E: fmt::Debug> core::error::Error for Error<E> {}

impl<E: fmt::Debug> crosstrack_hal::orientation::Error for Error<E> {
    /// A bus error is `Timeout` (the part did not answer as it should),
    /// a wrong or unresponsive part `Disconnected`.
    fn kind(&self) -> ErrorKind {
        match self {
            Self::Bus(_) => ErrorKind::Timeout,
            Self::WrongDevice(_) | Self::ResetTimeout => ErrorKind::Disconnected,
            Self::NotInitialised => ErrorKind::Other,
        }
    }
}

/// Register access over one bus: read `buf.len()` bytes from `register`
/// on, or write one.
pub trait Interface {
    /// The bus error.
    type Error: fmt::Debug;
    /// Reads consecutive registers (the part auto-increments).
    ///
    /// # Errors
    /// The bus's.
    fn read(&mut self, register: u8, buf: &mut [u8]) -> Result<(), Self::Error>;
    /// Writes one register.
    ///
    /// # Errors
    /// The bus's.
    fn write(&mut self, register: u8, value: u8) -> Result<(), Self::Error>;
}

/// The part on an I2C bus.
#[derive(Debug)]
pub struct I2cInterface<I> {
    i2c: I,
    address: u8,
}

impl<I> I2cInterface<I> {
    /// The bus (a simulation reaches its emulated part through it).
    pub fn bus_mut(&mut self) -> &mut I {
        &mut self.i2c
    }
}

impl<I: I2c> Interface for I2cInterface<I> {
    type Error = I::Error;
    fn read(&mut self, register: u8, buf: &mut [u8]) -> Result<(), I::Error> {
        self.i2c.write_read(self.address, &[register], buf)
    }
    fn write(&mut self, register: u8, value: u8) -> Result<(), I::Error> {
        self.i2c.write(self.address, &[register, value])
    }
}

/// The part on an SPI device (mode 3, chip select handled by the device).
#[derive(Debug)]
pub struct SpiInterface<S> {
    spi: S,
}

/// The SPI read bit of the address byte.
const SPI_READ: u8 = 0x80;

impl<S: SpiDevice> Interface for SpiInterface<S> {
    type Error = S::Error;
    fn read(&mut self, register: u8, buf: &mut [u8]) -> Result<(), S::Error> {
        self.spi.transaction(&mut [
            Operation::Write(&[register | SPI_READ]),
            Operation::Read(buf),
        ])
    }
    fn write(&mut self, register: u8, value: u8) -> Result<(), S::Error> {
        self.spi.write(&[register & !SPI_READ, value])
    }
}

/// Status polls of the software reset before [`Error::ResetTimeout`]
/// (the reset takes about 50 µs; one poll is a bus transaction).
const RESET_POLLS: u8 = 100;

/// The gyroscope. See the [module docs](self).
#[derive(Debug)]
pub struct Lsm6dso<I> {
    interface: I,
    config: Config,
    initialised: bool,
}

impl<I: I2c> Lsm6dso<I2cInterface<I>> {
    /// The part at `address` on `i2c`; nothing is sent until
    /// [`Lsm6dso::init`].
    pub const fn new_i2c(i2c: I, address: Address, config: Config) -> Self {
        Self::new(
            I2cInterface {
                i2c,
                address: address.bits(),
            },
            config,
        )
    }

    /// Gives the bus back.
    pub fn release_i2c(self) -> I {
        self.interface.i2c
    }
}

impl<S: SpiDevice> Lsm6dso<SpiInterface<S>> {
    /// The part on `spi`; nothing is sent until [`Lsm6dso::init`].
    pub const fn new_spi(spi: S, config: Config) -> Self {
        Self::new(SpiInterface { spi }, config)
    }

    /// Gives the bus back.
    pub fn release_spi(self) -> S {
        self.interface.spi
    }
}

impl<I: Interface> Lsm6dso<I> {
    /// The part on any [`Interface`].
    pub const fn new(interface: I, config: Config) -> Self {
        Self {
            interface,
            config,
            initialised: false,
        }
    }

    /// The interface (for what the driver does not cover).
    pub fn interface_mut(&mut self) -> &mut I {
        &mut self.interface
    }

    /// The settings.
    #[must_use]
    pub const fn config(&self) -> &Config {
        &self.config
    }

    /// The sample period, s.
    #[must_use]
    pub fn sample_period_s(&self) -> f32 {
        1.0 / self.config.rate.hz()
    }

    /// Checks `WHO_AM_I`, resets the part, and writes every register the
    /// driver relies on (reset values are not trusted): `CTRL3_C` = BDU |
    /// IF_INC, `CTRL1_XL` = 0 (accelerometer off), `CTRL2_G` = rate | scale.
    ///
    /// # Errors
    /// [`Error::WrongDevice`], [`Error::ResetTimeout`], a bus error.
    pub fn init(&mut self) -> Result<(), Error<I::Error>> {
        self.initialised = false;
        let mut id = [0];
        self.interface
            .read(register::WHO_AM_I, &mut id)
            .map_err(Error::Bus)?;
        let [id] = id;
        if id != register::ID_LSM6DSO && id != register::ID_LSM6DSL {
            return Err(Error::WrongDevice(id));
        }
        self.interface
            .write(register::CTRL3_C, register::SW_RESET | register::IF_INC)
            .map_err(Error::Bus)?;
        let mut done = false;
        for _ in 0..RESET_POLLS {
            let mut ctrl3 = [0];
            self.interface
                .read(register::CTRL3_C, &mut ctrl3)
                .map_err(Error::Bus)?;
            if ctrl3[0] & register::SW_RESET == 0 {
                done = true;
                break;
            }
        }
        if !done {
            return Err(Error::ResetTimeout);
        }
        self.interface
            .write(register::CTRL3_C, register::BDU | register::IF_INC)
            .map_err(Error::Bus)?;
        self.interface
            .write(register::CTRL1_XL, 0)
            .map_err(Error::Bus)?;
        let ctrl2 = ((self.config.rate as u8) << 4) | self.config.full_scale.bits();
        self.interface
            .write(register::CTRL2_G, ctrl2)
            .map_err(Error::Bus)?;
        self.initialised = true;
        Ok(())
    }

    /// The newest yaw rate, rad/s counter-clockwise positive, if the part
    /// has a sample not read yet (`STATUS_REG.GDA`); `None` otherwise.
    ///
    /// # Errors
    /// [`Error::NotInitialised`]; a bus error.
    pub fn yaw_rate(&mut self) -> Result<Option<f32>, Error<I::Error>> {
        if !self.initialised {
            return Err(Error::NotInitialised);
        }
        let mut status = [0];
        self.interface
            .read(register::STATUS_REG, &mut status)
            .map_err(Error::Bus)?;
        if status[0] & register::GDA == 0 {
            return Ok(None);
        }
        let mut xyz = [0_u8; 6];
        self.interface
            .read(register::OUTX_L_G, &mut xyz)
            .map_err(Error::Bus)?;
        let [x0, x1, y0, y1, z0, z1] = xyz;
        let (raw, sign) = match self.config.yaw {
            YawAxis::PlusZ => (i16::from_le_bytes([z0, z1]), 1.0),
            YawAxis::MinusZ => (i16::from_le_bytes([z0, z1]), -1.0),
            YawAxis::PlusX => (i16::from_le_bytes([x0, x1]), 1.0),
            YawAxis::PlusY => (i16::from_le_bytes([y0, y1]), 1.0),
        };
        Ok(Some(
            sign * f32::from(raw) * self.config.full_scale.rad_s_per_lsb(),
        ))
    }
}
