//! Boot from the two-slot flash store: calibrated with the stored `C_R`,
//! uncalibrated (never a wrong value) otherwise; store once per boot.

use crosstrack_core::time::{Duration, Instant};
use crosstrack_executive::calibration::{Boot, StoreOnce, Uncalibrated, boot};
use crosstrack_hal::calibration::{CalibrationRecord, CalibrationStore, Plausibility};
use crosstrack_storage::mock::MockFlash;
use crosstrack_storage::{Config, TwoSlotStore};

type Flash = MockFlash<1024, 4, 8>;

fn config() -> Config {
    Config {
        pages_per_slot: 1,
        min_interval: Duration::ZERO,
        ..Config::default()
    }
}

fn store(flash: Flash) -> TwoSlotStore<Flash> {
    TwoSlotStore::new(flash, config(), Instant::ZERO).unwrap()
}

fn record(c_r: f32) -> CalibrationRecord {
    CalibrationRecord {
        generation: 1,
        c_l: 1.0,
        c_r,
        c_r_std: Some(2e-4),
        k_l: 7.608e-3,
        k_r: 7.458e-3,
        tau_l_s: 0.1,
        tau_r_s: 0.1,
        gauge_mm: Some(663.3),
        gauge_std_mm: Some(1.2),
    }
}

#[test]
fn an_empty_medium_boots_uncalibrated() {
    let mut s = store(Flash::new());
    assert_eq!(
        boot(&mut s, &Plausibility::default()),
        Boot::Uncalibrated(Uncalibrated::Empty)
    );
}

#[test]
fn a_stored_record_boots_calibrated_with_its_exact_gains() {
    let mut s = store(Flash::new());
    s.store(&record(1.002_57)).unwrap();
    // A reboot: a new store on the same medium.
    let mut s = store(s.release());
    let b = boot(&mut s, &Plausibility::default());
    let Boot::Calibrated {
        record: r,
        compensation,
    } = b
    else {
        panic!("{b:?}");
    };
    assert_eq!(r.c_r.to_bits(), 1.002_57_f32.to_bits());
    assert_eq!(compensation.ratio().to_bits(), 1.002_57_f32.to_bits());
}

#[test]
fn a_corrupt_or_implausible_record_boots_uncalibrated() {
    let mut s = store(Flash::new());
    s.store(&record(1.003)).unwrap();
    let mut flash = s.release();
    // Flip a bit of the one stored slot: the CRC fails, nothing else valid.
    assert!(flash.flip_bit(8 * 20 + 3));
    let mut s = store(flash);
    assert_eq!(
        boot(&mut s, &Plausibility::default()),
        Boot::Uncalibrated(Uncalibrated::Empty)
    );
    // A valid record outside this robot's (tighter) limits.
    let mut s = store(Flash::new());
    s.store(&record(1.2)).unwrap();
    let tight = Plausibility {
        c_r_min: 0.9,
        c_r_max: 1.1,
        ..Plausibility::default()
    };
    assert_eq!(
        boot(&mut s, &tight),
        Boot::Uncalibrated(Uncalibrated::Implausible("c_r"))
    );
}

/// A medium that cannot be read.
struct Dead;

impl crosstrack_hal::calibration::ErrorType for Dead {
    type Error = crosstrack_hal::calibration::ErrorKind;
}

impl CalibrationStore for Dead {
    fn load(&mut self) -> Result<Option<CalibrationRecord>, Self::Error> {
        Err(crosstrack_hal::calibration::ErrorKind::Timeout)
    }
    fn store(&mut self, _: &CalibrationRecord) -> Result<(), Self::Error> {
        Err(crosstrack_hal::calibration::ErrorKind::Timeout)
    }
}

#[test]
fn an_unreadable_medium_boots_uncalibrated_with_its_kind() {
    assert_eq!(
        boot(&mut Dead, &Plausibility::default()),
        Boot::Uncalibrated(Uncalibrated::Unreadable(
            crosstrack_hal::calibration::ErrorKind::Timeout
        ))
    );
    // A failed store is reported, and not retried in the same boot.
    let mut once = StoreOnce::new();
    assert!(once.store(&mut Dead, &record(1.0)).is_err());
    assert_eq!(once.store(&mut Dead, &record(1.0)), Ok(false));
}

#[test]
fn store_once_writes_once_per_boot() {
    let mut s = store(Flash::new());
    let mut once = StoreOnce::new();
    assert_eq!(once.store(&mut s, &record(1.003)), Ok(true));
    assert_eq!(once.store(&mut s, &record(1.004)), Ok(false));
    assert!(once.done());
    let mut s = store(s.release());
    assert_eq!(
        boot(&mut s, &Plausibility::default())
            .compensation()
            .map(|c| c.ratio()),
        Some(1.003)
    );
}
