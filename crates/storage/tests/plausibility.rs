//! Records whose CRC is valid but whose values are physically absurd are
//! rejected: one test per field. Each absurd record is written with a valid
//! CRC (hal's `encode`, or a patched version with the CRC recomputed) as
//! the newest record next to an older valid one, which must be loaded
//! instead, and alone, which must load as uncalibrated. The store also
//! refuses to write it.

mod common;

use common::{RECORD, T, assert_clean, boot, config, rec};
use crosstrack_hal::calibration::{
    CalibrationRecord, CalibrationStore, DecodeError, Plausibility, crc32,
};
use crosstrack_hal::flash::Flash;
use crosstrack_storage::StoreError;
use crosstrack_storage::mock::MockFlash;

type Mock = MockFlash<128, 2, 4>;

/// A medium with `older` (if any) in slot A and `bytes` in slot B, both
/// written with erase + program as the store would.
fn image(older: Option<&CalibrationRecord>, bytes: &[u8; RECORD]) -> Mock {
    let mut f = Mock::new();
    if let Some(o) = older {
        f.erase_page(0).unwrap();
        f.program(0, &o.encode()).unwrap();
    }
    f.erase_page(1).unwrap();
    f.program(64, bytes).unwrap();
    assert_clean(&f);
    f
}

/// `bytes` (CRC-valid) must never load: with an older valid record that
/// one is loaded, alone it is uncalibrated.
fn assert_rejected_bytes(bytes: &[u8; RECORD], limits: Plausibility, what: &str) {
    let crc = u32::from_le_bytes(bytes[48..].try_into().unwrap());
    assert_eq!(crc, crc32(&bytes[..48]), "{what}: the CRC must be valid");
    // C_R = 1.0: plausible under every range tried here.
    let older = CalibrationRecord {
        generation: 1,
        ..rec(20)
    };
    let cfg = crosstrack_storage::Config {
        plausibility: limits,
        ..config(1)
    };
    let mut f = image(Some(&older), bytes);
    assert_eq!(boot(&mut f, cfg).load().unwrap(), Some(older), "{what}");
    let mut f = image(None, bytes);
    assert_eq!(boot(&mut f, cfg).load().unwrap(), None, "{what}");
}

/// `bad` (generation 2, newer than the fallback) must never load, nor be
/// stored.
fn assert_rejected_with(bad: CalibrationRecord, limits: Plausibility, what: &str) {
    let bad = CalibrationRecord {
        generation: 2,
        ..bad
    };
    assert!(
        matches!(
            CalibrationRecord::decode_with(&bad.encode(), &limits),
            Err(DecodeError::Implausible(_))
        ),
        "{what}"
    );
    assert_rejected_bytes(&bad.encode(), limits, what);
    let mut f = Mock::new();
    let cfg = crosstrack_storage::Config {
        plausibility: limits,
        ..config(1)
    };
    let result = boot(&mut f, cfg).store_at(T, &bad);
    assert!(
        matches!(result, Err(StoreError::Implausible(_))),
        "{what}: {result:?}"
    );
    assert_eq!(f.erase_counts(), &[0, 0], "{what}: nothing written");
}

fn assert_rejected(bad: CalibrationRecord, what: &str) {
    assert_rejected_with(bad, Plausibility::default(), what);
}

/// The absurd values every gain is tried with (the maximum is 1 for `K`,
/// 10 s for `τ`).
fn absurd(max: f32) -> [f32; 6] {
    [
        f32::NAN,
        f32::INFINITY,
        f32::NEG_INFINITY,
        -1e-3,
        0.0,
        max * 1.5,
    ]
}

#[test]
fn c_l_not_finite_or_not_positive() {
    for c_l in [f32::NAN, f32::INFINITY, -1.0, 0.0, -0.0] {
        assert_rejected(CalibrationRecord { c_l, ..rec(2) }, "c_l");
    }
}

#[test]
fn c_r_ratio_below_the_range() {
    for (c_l, c_r) in [
        (1.0, 0.49),
        (2.0, 0.99),
        (1.0, 1e-6),
        (1.0, -1.0),
        (1.0, 0.0),
    ] {
        assert_rejected(CalibrationRecord { c_l, c_r, ..rec(2) }, "c_r below");
    }
}

#[test]
fn c_r_ratio_above_the_range() {
    for (c_l, c_r) in [
        (1.0, 1.51),
        (0.5, 0.76),
        (1.0, f32::INFINITY),
        (1.0, f32::NAN),
    ] {
        assert_rejected(CalibrationRecord { c_l, c_r, ..rec(2) }, "c_r above");
    }
}

#[test]
fn c_r_ratio_outside_a_configured_range() {
    let tight = Plausibility {
        c_r_min: 0.95,
        c_r_max: 1.05,
        ..Plausibility::default()
    };
    let r = CalibrationRecord { c_r: 0.9, ..rec(2) };
    assert!(
        CalibrationRecord::decode(&r.encode()).is_ok(),
        "plausible by default"
    );
    assert_rejected_with(r, tight, "c_r with a tight range");
}

#[test]
fn c_r_std_negative_or_not_finite() {
    for s in [-1e-4, f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        assert_rejected(
            CalibrationRecord {
                c_r_std: Some(s),
                ..rec(2)
            },
            "c_r_std",
        );
    }
}

#[test]
fn k_l_absurd() {
    for k_l in absurd(1.0) {
        assert_rejected(CalibrationRecord { k_l, ..rec(2) }, "k_l");
    }
}

#[test]
fn k_r_absurd() {
    for k_r in absurd(1.0) {
        assert_rejected(CalibrationRecord { k_r, ..rec(2) }, "k_r");
    }
}

#[test]
fn tau_l_absurd() {
    for tau_l_s in absurd(10.0) {
        assert_rejected(CalibrationRecord { tau_l_s, ..rec(2) }, "tau_l_s");
    }
}

#[test]
fn tau_r_absurd() {
    for tau_r_s in absurd(10.0) {
        assert_rejected(CalibrationRecord { tau_r_s, ..rec(2) }, "tau_r_s");
    }
}

#[test]
fn gauge_not_finite_or_outside_the_absolute_limits() {
    // Default limits: 10 mm to 10 m, whatever the robot.
    for g in [
        f32::NAN,
        f32::INFINITY,
        f32::NEG_INFINITY,
        -640.0,
        0.0,
        9.9,
        10_001.0,
    ] {
        assert_rejected(
            CalibrationRecord {
                gauge_mm: Some(g),
                gauge_std_mm: None,
                ..rec(2)
            },
            "gauge_mm",
        );
    }
}

#[test]
fn gauge_outside_the_nominal_factors() {
    // A store told the nominal 600 mm gauge takes 300 to 1 800 mm.
    let told = Plausibility::default().with_nominal_gauge(600.0);
    for g in [299.0, 1_801.0, 5_000.0] {
        let r = CalibrationRecord {
            gauge_mm: Some(g),
            gauge_std_mm: Some(1.0),
            ..rec(2)
        };
        assert!(
            CalibrationRecord::decode(&r.encode()).is_ok(),
            "{g}: plausible by default"
        );
        assert_rejected_with(r, told, "gauge_mm against the nominal gauge");
    }
}

#[test]
fn gauge_std_negative_not_finite_wider_than_the_gauge_or_alone() {
    let gauge = rec(2).gauge_mm.unwrap();
    for s in [-1e-3, f32::NAN, f32::INFINITY, gauge * 1.01] {
        assert_rejected(
            CalibrationRecord {
                gauge_std_mm: Some(s),
                ..rec(2)
            },
            "gauge_std_mm",
        );
    }
    assert_rejected(
        CalibrationRecord {
            gauge_mm: None,
            gauge_std_mm: Some(1.0),
            ..rec(2)
        },
        "gauge_std_mm without a gauge",
    );
}

#[test]
fn unknown_version() {
    for version in [0_u16, 3, 0xFFFF] {
        let mut bytes = CalibrationRecord {
            generation: 2,
            ..rec(2)
        }
        .encode();
        bytes[4..6].copy_from_slice(&version.to_le_bytes());
        let crc = crc32(&bytes[..48]);
        bytes[48..].copy_from_slice(&crc.to_le_bytes());
        assert_eq!(CalibrationRecord::decode(&bytes), Err(DecodeError::Version));
        assert_rejected_bytes(&bytes, Plausibility::default(), "version");
    }
}

#[test]
fn the_limits_themselves_are_plausible() {
    // The boundary values load: the rejections above are not of everything.
    let edge = CalibrationRecord {
        generation: 2,
        c_r: 1.5,
        k_l: 1.0,
        tau_r_s: 10.0,
        c_r_std: Some(0.0),
        gauge_mm: Some(10_000.0),
        gauge_std_mm: Some(10_000.0),
        ..rec(2)
    };
    let mut f = image(None, &edge.encode());
    assert_eq!(boot(&mut f, config(1)).load().unwrap(), Some(edge));
    let low = CalibrationRecord {
        gauge_mm: Some(300.0),
        gauge_std_mm: Some(0.0),
        ..edge
    };
    let told = crosstrack_storage::Config {
        plausibility: Plausibility::default().with_nominal_gauge(600.0),
        ..config(1)
    };
    let mut f = image(None, &low.encode());
    assert_eq!(boot(&mut f, told).load().unwrap(), Some(low));
}
