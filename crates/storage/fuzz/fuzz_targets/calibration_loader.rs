//! Arbitrary bytes as a two-slot image (two 64-byte pages of 4-byte words,
//! one page per slot; shorter inputs are padded with erased bytes) into the
//! two-slot store's loader. It must not panic, and must answer either
//! "uncalibrated" or a plausible record that is byte for byte the newer
//! valid slot (of either record version). A store after the load must then
//! succeed and load back.

#![no_main]

use crosstrack_hal::calibration::{
    CalibrationRecord, CalibrationStore, Plausibility, generation_newer,
};
use crosstrack_storage::mock::MockFlash;
use crosstrack_storage::{Config, Duration, Instant, TwoSlotStore};
use libfuzzer_sys::fuzz_target;

const SLOT: usize = 64;

/// Whether `slot` holds `r` byte for byte: the whole record for version 2;
/// for version 1 (no gauge) the generation and the seven fields, which sit
/// where version 2 has them.
fn holds(slot: &[u8], r: &CalibrationRecord) -> bool {
    let encoded = r.encode();
    match CalibrationRecord::encoded_len(slot) {
        Ok(CalibrationRecord::SIZE) => slot.get(..CalibrationRecord::SIZE) == Some(&encoded[..]),
        Ok(CalibrationRecord::SIZE_V1) => {
            slot.get(8..40) == encoded.get(8..40) && r.gauge_mm.is_none()
        }
        _ => false,
    }
}

fuzz_target!(|image: &[u8]| {
    let config = Config {
        min_interval: Duration::ZERO,
        ..Config::default()
    };
    let flash = MockFlash::<128, 2, 4>::from_image(image);
    let raw = *flash.contents();
    let slot = |i: usize| &raw[i * SLOT..(i + 1) * SLOT];
    let valid = [0, 1].map(|i| CalibrationRecord::decode_prefix(slot(i)).ok());

    let Ok(mut store) = TwoSlotStore::new(flash, config, Instant::ZERO) else {
        panic!("the configuration fits the mock");
    };
    let loaded = store.load().expect("the mock reads");
    match loaded {
        None => assert_eq!(valid, [None, None], "a valid slot was not loaded"),
        Some(r) => {
            assert!(
                r.check(&Plausibility::default()).is_ok(),
                "implausible: {r:?}"
            );
            let from = (0..2)
                .find(|&i| holds(slot(i), &r))
                .expect("not a slot's bytes");
            if let [Some(a), Some(b)] = valid {
                assert_eq!(from == 1, generation_newer(b.generation, a.generation));
            }
        }
    }

    // Whatever the image, the store then works.
    let fresh = CalibrationRecord {
        generation: 0,
        c_l: 1.0,
        c_r: if loaded.is_some_and(|r| (r.c_r - 1.2).abs() < 0.1) {
            0.9
        } else {
            1.2
        },
        c_r_std: None,
        k_l: 7.6e-3,
        k_r: 7.5e-3,
        tau_l_s: 0.1,
        tau_r_s: 0.1,
        gauge_mm: Some(640.0),
        gauge_std_mm: Some(1.0),
    };
    store
        .store_at(Instant::ZERO, &fresh)
        .expect("store after any image");
    let back = store.load().expect("the mock reads").expect("just stored");
    assert_eq!(back.c_r, fresh.c_r);
    assert_eq!(back.gauge_mm, fresh.gauge_mm);
    assert_eq!(
        store.flash().violations(),
        0,
        "{:?}",
        store.flash().first_violation()
    );
});
