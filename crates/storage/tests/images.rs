//! Any two-slot image, however damaged, loads as a valid record or as
//! uncalibrated, and never panics (property test; slots of either record
//! version); the committed fuzz seeds load as documented.

mod common;

use common::{RECORD, RECORD_V1, T, boot, config, encode_v1, rec, without_gauge};
use crosstrack_hal::calibration::{
    CalibrationRecord, CalibrationStore, Plausibility, generation_newer,
};
use crosstrack_storage::mock::MockFlash;
use proptest::prelude::*;

type Mock = MockFlash<128, 2, 4>;
const IMAGE: usize = 128;
const SLOT: usize = 64;

/// Whether `slot` holds `r` byte for byte: the whole record for version
/// 2; for version 1 (no gauge) the generation and the seven fields, which
/// sit where version 2 has them.
pub fn holds(slot: &[u8], r: &CalibrationRecord) -> bool {
    match CalibrationRecord::encoded_len(slot) {
        Ok(RECORD) => slot[..RECORD] == r.encode(),
        Ok(RECORD_V1) => slot[8..40] == r.encode()[8..40] && r.gauge_mm.is_none(),
        _ => false,
    }
}

/// Loads `image` and checks the answer against the raw slots: `None` only
/// when neither slot decodes, otherwise a plausible record that is byte for
/// byte the newer valid slot (slot A on a tie).
fn check_image(image: &[u8]) -> Option<CalibrationRecord> {
    let mut f = Mock::from_image(image);
    let loaded = boot(&mut f, config(1)).load().unwrap();
    let raw = f.contents();
    let slot = |i: usize| &raw[i * SLOT..(i + 1) * SLOT];
    let valid = [0, 1].map(|i| CalibrationRecord::decode_prefix(slot(i)).ok());
    match (loaded, valid) {
        (None, [None, None]) => {}
        (None, _) => panic!("a valid slot was not loaded: {valid:?}"),
        (Some(r), _) => {
            r.check(&Plausibility::default()).unwrap();
            let from = (0..2)
                .find(|&i| holds(slot(i), &r))
                .expect("not a slot's bytes");
            if let [Some(a), Some(b)] = valid {
                let newer_b = generation_newer(b.generation, a.generation);
                assert_eq!(from == 1, newer_b, "not the newer slot: {a:?} {b:?}");
            }
        }
    }
    loaded
}

/// A slot's 64 bytes: garbage, erased, a CRC-valid record (version 2, or
/// version 1 as earlier firmware wrote it) with arbitrary fields (mostly
/// implausible), a plausible record, or either of those torn (a prefix
/// kept, the rest erased) or with a few bits flipped.
fn slot() -> impl Strategy<Value = Vec<u8>> {
    let record = prop_oneof![
        (
            any::<u32>(),
            prop::array::uniform9(any::<u32>()),
            prop::array::uniform3(any::<bool>())
        )
            .prop_map(|(generation, f, [std, gauge, gauge_std])| {
                let [c_l, c_r, s, k_l, k_r, tau_l_s, tau_r_s, g, gs] = f.map(f32::from_bits);
                CalibrationRecord {
                    generation,
                    c_l,
                    c_r,
                    c_r_std: std.then_some(s),
                    k_l,
                    k_r,
                    tau_l_s,
                    tau_r_s,
                    gauge_mm: gauge.then_some(g),
                    gauge_std_mm: gauge_std.then_some(gs),
                }
            }),
        (
            any::<u32>(),
            0.5_f32..2.0,
            0.6_f32..1.4,
            1e-4_f32..1.0,
            1e-3_f32..10.0,
            prop::option::of(10.0_f32..10_000.0),
        )
            .prop_map(
                |(generation, c_l, ratio, k, tau, gauge_mm)| CalibrationRecord {
                    generation,
                    c_l,
                    c_r: c_l * ratio,
                    c_r_std: Some(1e-4),
                    k_l: k,
                    k_r: k,
                    tau_l_s: tau,
                    tau_r_s: tau,
                    gauge_mm,
                    gauge_std_mm: gauge_mm.map(|g| g * 1e-3),
                }
            ),
    ];
    let encoded = (record, any::<bool>()).prop_map(|(r, v1)| {
        let mut s = vec![0xFF; SLOT];
        if v1 {
            s[..RECORD_V1].copy_from_slice(&encode_v1(&r));
        } else {
            s[..RECORD].copy_from_slice(&r.encode());
        }
        s
    });
    prop_oneof![
        prop::collection::vec(any::<u8>(), SLOT),
        Just(vec![0xFF; SLOT]),
        encoded.clone(),
        encoded.clone(),
        (encoded.clone(), 0..RECORD, any::<u8>()).prop_map(|(mut s, keep, torn)| {
            s[keep] &= torn;
            s[keep + 1..].fill(0xFF);
            s
        }),
        (encoded, prop::collection::vec(0..RECORD * 8, 1..4)).prop_map(|(mut s, bits)| {
            for b in bits {
                s[b / 8] ^= 1 << (b % 8);
            }
            s
        }),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2_000))]

    #[test]
    fn any_two_slot_image_is_valid_or_uncalibrated(a in slot(), b in slot()) {
        let image = [a, b].concat();
        check_image(&image);
    }

    #[test]
    fn any_bytes_are_valid_or_uncalibrated(image in prop::collection::vec(any::<u8>(), 0..=IMAGE + 8)) {
        check_image(&image);
    }
}

// The fuzz seeds: `fuzz/corpus/calibration_loader/`.

fn seeds_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/corpus/calibration_loader")
}

/// The seeds, by name: their bytes (`None` for a file of earlier
/// firmware, kept as it was written) and what each must load as.
type Seed = (&'static str, Option<Vec<u8>>, Option<CalibrationRecord>);

fn seeds() -> Vec<Seed> {
    let mut f = Mock::new();
    let mut s = boot(&mut f, config(1));
    s.store_at(T, &rec(1)).unwrap();
    s.store_at(T, &rec(2)).unwrap();
    let newest = s.load().unwrap();
    assert!(newest.is_some_and(|r| r.gauge_mm.is_some() && r.gauge_std_mm.is_some()));
    let valid = f.contents().to_vec();
    // A store of rec(3) into slot A cut half-way through its program.
    let mut torn = f.clone();
    torn.cut_after(16 + 24);
    let _ = boot(&mut torn, config(1)).store_at(T, &rec(3));
    torn.reboot();
    let mut one = Mock::new();
    boot(&mut one, config(1)).store_at(T, &rec(4)).unwrap();
    let mut x = 0x2545_F491_4F6C_DD1D_u64;
    let garbage = (0..IMAGE)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x.to_le_bytes()[0]
        })
        .collect();
    let mut absurd = vec![0xFF; IMAGE];
    absurd[..RECORD].copy_from_slice(
        &CalibrationRecord {
            c_r: 40.0,
            ..rec(5)
        }
        .encode(),
    );
    // Earlier firmware's store of rec(1) then rec(2) (version 1, no
    // gauge): the committed seed of then, rebuilt byte for byte.
    let old = |i: u32| CalibrationRecord {
        generation: 1_000 + i,
        ..without_gauge(&rec(i))
    };
    let mut v1 = vec![0xFF; IMAGE];
    v1[..RECORD_V1].copy_from_slice(&encode_v1(&old(1)));
    v1[SLOT..SLOT + RECORD_V1].copy_from_slice(&encode_v1(&old(2)));
    // The update: this code's first store over it writes version 2 into
    // the slot of the older version 1 record.
    let mut upgraded = Mock::from_image(&v1);
    boot(&mut upgraded, config(1)).store_at(T, &rec(3)).unwrap();
    let upgraded_newest = CalibrationRecord {
        generation: 1_003,
        ..rec(3)
    };
    vec![
        ("seed_valid", Some(valid), newest),
        ("seed_torn", Some(torn.contents().to_vec()), newest),
        ("seed_one_slot", Some(one.contents().to_vec()), Some(rec(4))),
        ("seed_erased", Some(vec![0xFF; IMAGE]), None),
        ("seed_garbage", Some(garbage), None),
        ("seed_implausible", Some(absurd), None),
        ("seed_v1_valid", Some(v1), Some(old(2))),
        // Earlier firmware's torn store of rec(3) into slot A.
        ("seed_v1_torn", None, Some(old(2))),
        (
            "seed_v1_upgraded",
            Some(upgraded.contents().to_vec()),
            Some(upgraded_newest),
        ),
    ]
}

#[test]
fn the_fuzz_seeds_load_as_documented() {
    for (name, expected_bytes, expect) in seeds() {
        let path = seeds_dir().join(name);
        let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        if let Some(expected_bytes) = expected_bytes {
            assert_eq!(
                bytes, expected_bytes,
                "{name} is stale: rerun write_fuzz_seeds"
            );
        }
        assert_eq!(check_image(&bytes), expect, "{name}");
    }
}

/// Regenerates the seeds: `cargo test -p crosstrack-storage --test images
/// -- --ignored write_fuzz_seeds`.
#[test]
#[ignore = "writes files; run by hand"]
fn write_fuzz_seeds() {
    std::fs::create_dir_all(seeds_dir()).unwrap();
    for (name, bytes, _) in seeds() {
        if let Some(bytes) = bytes {
            std::fs::write(seeds_dir().join(name), bytes).unwrap();
        }
    }
}
