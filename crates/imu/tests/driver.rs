//! The LSM6DSO driver's bus transactions (embedded-hal-mock), with the
//! register addresses re-declared from the datasheet (DS12140 §8) so that
//! a wrong constant in the driver cannot confirm itself.

use crosstrack_hal::orientation::{Error as _, ErrorKind};
use crosstrack_imu::lsm6dso::Error;
use crosstrack_imu::{Address, Config, DataRate, FullScale, Lsm6dso, YawAxis};
use embedded_hal_mock::eh1::i2c::{Mock as I2c, Transaction as I};
use embedded_hal_mock::eh1::spi::{Mock as Spi, Transaction as S};

const ADDR: u8 = 0x6B; // SA0 high (X-NUCLEO-IKS01A3)
const WHO_AM_I: u8 = 0x0F;
const CTRL1_XL: u8 = 0x10;
const CTRL2_G: u8 = 0x11;
const CTRL3_C: u8 = 0x12;
const STATUS_REG: u8 = 0x1E;
const OUTX_L_G: u8 = 0x22;

/// `init`'s transactions for `ctrl2` (after the identity check).
fn init_i2c(ctrl2: u8) -> Vec<I> {
    vec![
        I::write_read(ADDR, vec![WHO_AM_I], vec![0x6C]),
        I::write(ADDR, vec![CTRL3_C, 0x05]), // SW_RESET | IF_INC
        I::write_read(ADDR, vec![CTRL3_C], vec![0x05]),
        I::write_read(ADDR, vec![CTRL3_C], vec![0x04]), // reset done
        I::write(ADDR, vec![CTRL3_C, 0x44]),            // BDU | IF_INC
        I::write(ADDR, vec![CTRL1_XL, 0x00]),
        I::write(ADDR, vec![CTRL2_G, ctrl2]),
    ]
}

#[test]
fn init_checks_the_identity_resets_and_writes_every_register() {
    let mut t = init_i2c(0x40); // 104 Hz, ±250 dps
    // A read with no sample, then one with z = −1000 LSB.
    t.push(I::write_read(ADDR, vec![STATUS_REG], vec![0x00]));
    t.push(I::write_read(ADDR, vec![STATUS_REG], vec![0x03]));
    t.push(I::write_read(
        ADDR,
        vec![OUTX_L_G],
        vec![1, 0, 2, 0, 0x18, 0xFC],
    ));
    let mut imu = Lsm6dso::new_i2c(I2c::new(&t), Address::High, Config::default());
    imu.init().unwrap();
    assert_eq!(imu.yaw_rate().unwrap(), None);
    let rate = imu.yaw_rate().unwrap().unwrap();
    // −1000 × 8.75 mdps = −8.75 dps.
    assert!((rate - (-8.75_f32).to_radians()).abs() < 1e-6, "{rate}");
    imu.release_i2c().done();
}

#[test]
fn the_rate_range_and_axis_are_honoured() {
    let config = Config {
        rate: DataRate::Hz833,
        full_scale: FullScale::Dps2000,
        yaw: YawAxis::MinusZ,
    };
    let mut t = init_i2c(0x7C); // 0111 << 4 | FS 11 << 2
    t.push(I::write_read(ADDR, vec![STATUS_REG], vec![0x02]));
    t.push(I::write_read(
        ADDR,
        vec![OUTX_L_G],
        vec![0, 0, 0, 0, 100, 0],
    ));
    let mut imu = Lsm6dso::new_i2c(I2c::new(&t), Address::High, config);
    imu.init().unwrap();
    let rate = imu.yaw_rate().unwrap().unwrap();
    assert!((rate - (-7.0_f32).to_radians()).abs() < 1e-6, "{rate}"); // 100 × 70 mdps, −Z up
    imu.release_i2c().done();
}

#[test]
fn a_wrong_part_is_refused_before_anything_is_written() {
    let t = [I::write_read(0x6A, vec![WHO_AM_I], vec![0x69])];
    let mut imu = Lsm6dso::new_i2c(I2c::new(&t), Address::Low, Config::default());
    let e = imu.init().unwrap_err();
    assert_eq!(e, Error::WrongDevice(0x69));
    assert_eq!(e.kind(), ErrorKind::Disconnected);
    assert_eq!(imu.yaw_rate().unwrap_err(), Error::NotInitialised);
    imu.release_i2c().done();
}

#[test]
fn a_reset_that_never_completes_times_out() {
    let mut t = vec![
        I::write_read(ADDR, vec![WHO_AM_I], vec![0x6A]), // an LSM6DSL
        I::write(ADDR, vec![CTRL3_C, 0x05]),
    ];
    t.extend((0..100).map(|_| I::write_read(ADDR, vec![CTRL3_C], vec![0x05])));
    let mut imu = Lsm6dso::new_i2c(I2c::new(&t), Address::High, Config::default());
    assert_eq!(imu.init().unwrap_err(), Error::ResetTimeout);
    imu.release_i2c().done();
}

#[test]
fn a_bus_error_is_a_timeout_kind() {
    use embedded_hal::i2c::{ErrorKind as Bus, NoAcknowledgeSource};
    let t = [I::write_read(ADDR, vec![WHO_AM_I], vec![0])
        .with_error(Bus::NoAcknowledge(NoAcknowledgeSource::Address))];
    let mut imu = Lsm6dso::new_i2c(I2c::new(&t), Address::High, Config::default());
    let e = imu.init().unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Timeout);
    imu.release_i2c().done();
}

#[test]
fn over_spi_reads_set_bit_7_of_the_address() {
    let read = |reg: u8, data: Vec<u8>| {
        [
            S::transaction_start(),
            S::write_vec(vec![reg | 0x80]),
            S::read_vec(data),
            S::transaction_end(),
        ]
    };
    let write = |reg: u8, value: u8| {
        [
            S::transaction_start(),
            S::write_vec(vec![reg, value]),
            S::transaction_end(),
        ]
    };
    let mut t = Vec::new();
    t.extend(read(WHO_AM_I, vec![0x6C]));
    t.extend(write(CTRL3_C, 0x05));
    t.extend(read(CTRL3_C, vec![0x04]));
    t.extend(write(CTRL3_C, 0x44));
    t.extend(write(CTRL1_XL, 0x00));
    t.extend(write(CTRL2_G, 0x40));
    t.extend(read(STATUS_REG, vec![0x02]));
    t.extend(read(OUTX_L_G, vec![0, 0, 0, 0, 0xE8, 0x03]));
    let mut imu = Lsm6dso::new_spi(Spi::new(&t), Config::default());
    imu.init().unwrap();
    let rate = imu.yaw_rate().unwrap().unwrap();
    assert!((rate - 8.75_f32.to_radians()).abs() < 1e-6);
    imu.release_spi().done();
}
