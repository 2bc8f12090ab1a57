//! The store's other contracts: verification failures, configuration
//! errors, the trait and its error kinds, multi-page slots at an offset.

mod common;

use common::{T, as_written, assert_clean, assert_untouched, boot, config, protect_newest, rec};
use crosstrack_hal::calibration::{self, CalibrationRecord, CalibrationStore, ErrorKind};
use crosstrack_storage::mock::{MockError, MockFlash};
use crosstrack_storage::{Config, ConfigError, Slot, StoreError, StoreOutcome, TwoSlotStore};

type Mock = MockFlash<128, 2, 4>;

fn kind<E: calibration::Error>(e: &E) -> ErrorKind {
    e.kind()
}

#[test]
fn a_write_that_does_not_verify_keeps_the_previous_record() {
    let mut f = Mock::new();
    boot(&mut f, config(1)).store_at(T, &rec(1)).unwrap();
    let snapshot = protect_newest(&mut f, 1);
    // A worn cell in slot B's magic: programming cannot clear it.
    f.set_stuck_bits(Some((64, 0xFF)));
    let mut s = boot(&mut f, config(1));
    let e = s.store_at(T, &rec(2)).unwrap_err();
    assert_eq!(e, StoreError::Verify { slot: Slot::B });
    assert_eq!(kind(&e), ErrorKind::WriteFailed);
    assert_eq!(s.load().unwrap(), Some(rec(1)));
    assert_untouched(&f, snapshot.as_ref());
    // The failed slot was erased again, so nothing in it can ever load.
    assert!(f.region(64..128).unwrap().iter().all(|&b| b == 0xFF));
    assert_eq!(f.erase_counts(), &[1, 2]);
    f.protect(None);
    f.set_stuck_bits(None);
    let mut s = boot(&mut f, config(1));
    s.store_at(T, &rec(2)).unwrap();
    assert_eq!(s.load().unwrap(), Some(as_written(&rec(2), Some(&rec(1)))));
    assert_clean(&f);
}

#[test]
fn a_failed_first_write_is_rate_limited() {
    let mut f = Mock::new();
    f.set_stuck_bits(Some((0, 0xFF)));
    let mut s = TwoSlotStore::new(&mut f, Config::default(), T).unwrap();
    assert_eq!(
        s.store_at(T, &rec(1)),
        Err(StoreError::Verify { slot: Slot::A })
    );
    // Still uncalibrated, but a dying page is not hammered at 2 Hz.
    assert!(matches!(
        s.store_at(T, &rec(1)),
        Err(StoreError::Busy { .. })
    ));
}

#[test]
fn power_loss_is_a_device_error() {
    let mut f = Mock::new();
    f.cut_after(3);
    let mut s = boot(&mut f, config(1));
    let e = s.store(&rec(1)).unwrap_err();
    assert_eq!(e, StoreError::Flash(MockError::PowerLost));
    assert_eq!(kind(&e), ErrorKind::Device);
    assert_eq!(kind(&s.load().unwrap_err()), ErrorKind::Device);
}

#[test]
fn an_implausible_record_is_not_written() {
    let mut f = Mock::new();
    let mut s = boot(&mut f, config(1));
    let bad = CalibrationRecord { c_r: 3.0, ..rec(1) };
    let e = s.store(&bad).unwrap_err();
    assert!(matches!(e, StoreError::Implausible(_)));
    assert_eq!(kind(&e), ErrorKind::Other);
    assert_eq!(f.erase_counts(), &[0, 0]);
}

#[test]
fn configurations_that_do_not_fit_are_rejected_with_the_flash() {
    let cases: [(Config, ConfigError); 5] = [
        (config(0), ConfigError::SlotTooSmall),
        (config(2), ConfigError::OutOfBounds),
        (
            Config {
                first_page: 1,
                ..config(1)
            },
            ConfigError::OutOfBounds,
        ),
        (
            Config {
                c_r_tolerance: f32::NAN,
                ..config(1)
            },
            ConfigError::Tolerance,
        ),
        (
            Config {
                gain_tolerance: -1.0,
                ..config(1)
            },
            ConfigError::Tolerance,
        ),
    ];
    for (cfg, error) in cases {
        let r = TwoSlotStore::new(Mock::new(), cfg, T).unwrap_err();
        assert_eq!(r.error, error, "{cfg:?}");
        assert_eq!(r.flash.steps(), 0);
    }
    // 32-byte pages cannot hold the 52-byte record alone.
    let small = TwoSlotStore::new(MockFlash::<128, 4, 4>::new(), config(1), T);
    assert_eq!(small.unwrap_err().error, ConfigError::SlotTooSmall);
    // Words larger than MAX_WORD_SIZE.
    let wide = TwoSlotStore::new(MockFlash::<256, 2, 128>::new(), config(1), T);
    assert_eq!(wide.unwrap_err().error, ConfigError::Geometry);
    // A huge first page does not overflow.
    let far = Config {
        first_page: usize::MAX,
        ..config(1)
    };
    assert_eq!(
        TwoSlotStore::new(Mock::new(), far, T).unwrap_err().error,
        ConfigError::OutOfBounds
    );
}

#[test]
fn slots_at_an_offset_leave_the_other_pages_alone() {
    // Eight 32-byte pages; the slots are pages 3–4 and 5–6.
    let cfg = Config {
        first_page: 3,
        ..config(2)
    };
    let mut f = MockFlash::<256, 8, 8>::new();
    f.protect(Some(0..96));
    let mut s = boot(&mut f, cfg);
    assert_eq!(s.slot_offset(Slot::A), 96);
    assert_eq!(s.slot_offset(Slot::B), 160);
    assert_eq!(s.programmed_len(), 56);
    for i in 0..5 {
        s.store_at(T, &rec(i)).unwrap();
    }
    assert_eq!(s.load().unwrap().map(|r| r.c_r), Some(rec(4).c_r));
    assert_eq!(f.erase_counts(), &[0, 0, 0, 3, 3, 2, 2, 0]);
    assert!(f.region(224..256).unwrap().iter().all(|&b| b == 0xFF));
    assert_clean(&f);
}

#[test]
fn a_generic_supervisor_sees_only_the_trait() {
    fn boot_calibration<S: CalibrationStore>(
        s: &mut S,
        identified: &CalibrationRecord,
    ) -> Result<CalibrationRecord, ErrorKind> {
        use calibration::Error as _;
        if let Some(r) = s.load().map_err(|e| e.kind())? {
            return Ok(r);
        }
        s.store(identified).map_err(|e| e.kind())?;
        s.load()
            .map_err(|e| e.kind())?
            .ok_or(ErrorKind::WriteFailed)
    }
    let mut f = Mock::new();
    let mut s = TwoSlotStore::new(&mut f, Config::default(), T).unwrap();
    assert_eq!(boot_calibration(&mut s, &rec(1)), Ok(rec(1)));
    assert_eq!(boot_calibration(&mut s, &rec(2)), Ok(rec(1)));
    assert_eq!(s.newest().unwrap().map(|n| n.slot), Some(Slot::A));
    assert_eq!(
        s.decode_slot(Slot::B).unwrap().map(|r| r.c_r),
        Err(calibration::DecodeError::Magic)
    );
    assert!(matches!(
        s.store_at(T, &rec(1)),
        Ok(StoreOutcome::Unchanged { .. })
    ));
}
