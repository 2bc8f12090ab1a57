//! Shared fixtures: records, configurations, and an oracle that reads the
//! mock's raw bytes with hal's decoder instead of asking the store.

#![allow(dead_code, unreachable_pub)]

use crosstrack_core::time::{Duration, Instant};
use crosstrack_hal::calibration::{CalibrationRecord, CalibrationStore, crc32, generation_newer};
use crosstrack_hal::flash::Flash;
use crosstrack_storage::mock::MockFlash;
use crosstrack_storage::{Config, TwoSlotStore};

/// The record size on hal's table (version 2): 52 bytes.
pub const RECORD: usize = 52;

/// The size of a version 1 record (earlier firmware): 44 bytes.
pub const RECORD_V1: usize = 44;

/// A plausible record, distinct for each `i` (its `C_R` moves by 0.01, far
/// beyond the "unchanged" tolerance); two in three carry an identified
/// gauge (with its std for even `i`).
pub fn rec(i: u32) -> CalibrationRecord {
    let step = (i % 40) as f32 * 0.01;
    let gauge_mm = (!i.is_multiple_of(3)).then_some(620.0 + 1_000.0 * step);
    CalibrationRecord {
        generation: 1_000 + i,
        c_l: 1.0,
        c_r: 0.8 + step,
        c_r_std: if i.is_multiple_of(2) {
            Some(2.5e-4)
        } else {
            None
        },
        k_l: 7.608e-3,
        k_r: 7.458e-3,
        tau_l_s: 0.1,
        tau_r_s: 0.12,
        gauge_mm,
        gauge_std_mm: gauge_mm.filter(|_| i.is_multiple_of(2)).map(|_| 1.5),
    }
}

/// `r` as earlier firmware encoded it (version 1: no gauge, the CRC over
/// the first 40 bytes), built from version 2's bytes, which share those 40
/// bytes apart from the version (hal's golden records check that).
pub fn encode_v1(r: &CalibrationRecord) -> [u8; RECORD_V1] {
    let mut out = [0_u8; RECORD_V1];
    out[..40].copy_from_slice(&r.encode()[..40]);
    out[4..6].copy_from_slice(&1_u16.to_le_bytes());
    out[6..8].copy_from_slice(&u16::from(r.c_r_std.is_some()).to_le_bytes());
    let crc = crc32(&out[..40]);
    out[40..].copy_from_slice(&crc.to_le_bytes());
    out
}

/// `r` as a version 1 record carries it: without a gauge.
pub fn without_gauge(r: &CalibrationRecord) -> CalibrationRecord {
    CalibrationRecord {
        gauge_mm: None,
        gauge_std_mm: None,
        ..*r
    }
}

/// `r` as the store writes it after `previous`: the store assigns the
/// generation after the newest one, or keeps the caller's on an empty
/// medium.
pub fn as_written(
    r: &CalibrationRecord,
    previous: Option<&CalibrationRecord>,
) -> CalibrationRecord {
    CalibrationRecord {
        generation: previous.map_or(r.generation, CalibrationRecord::next_generation),
        ..*r
    }
}

/// A configuration for tests: `pages_per_slot` pages per slot from page 0,
/// no rate limit.
pub fn config(pages_per_slot: usize) -> Config {
    Config {
        pages_per_slot,
        min_interval: Duration::ZERO,
        ..Config::default()
    }
}

/// Any instant: the test configurations have no rate limit.
pub const T: Instant = Instant::ZERO;

/// A store on `flash` "booted" at [`T`].
pub fn boot<F: Flash>(flash: F, config: Config) -> TwoSlotStore<F> {
    match TwoSlotStore::new(flash, config, T) {
        Ok(s) => s,
        Err(r) => panic!("config rejected: {:?}", r.error),
    }
}

/// Byte range of slot `i` (0 = A, 1 = B).
pub fn slot_range<const N: usize, const P: usize, const W: usize>(
    pages_per_slot: usize,
    i: usize,
) -> core::ops::Range<usize> {
    let len = pages_per_slot * MockFlash::<N, P, W>::PAGE_SIZE;
    i * len..(i + 1) * len
}

/// The oracle: each slot decoded from the raw bytes with hal's
/// `decode_prefix` (a record of either version at the slot's start).
pub fn decoded<const N: usize, const P: usize, const W: usize>(
    f: &MockFlash<N, P, W>,
    pages_per_slot: usize,
) -> [Option<CalibrationRecord>; 2] {
    [0, 1].map(|i| {
        let start = slot_range::<N, P, W>(pages_per_slot, i).start;
        CalibrationRecord::decode_prefix(&f.contents()[start..start + RECORD]).ok()
    })
}

/// The oracle's newest valid slot.
pub fn newest_slot<const N: usize, const P: usize, const W: usize>(
    f: &MockFlash<N, P, W>,
    pages_per_slot: usize,
) -> Option<usize> {
    match decoded(f, pages_per_slot) {
        [Some(a), Some(b)] if generation_newer(b.generation, a.generation) => Some(1),
        [Some(_), _] => Some(0),
        [None, Some(_)] => Some(1),
        [None, None] => None,
    }
}

/// Protects the slot holding the newest valid record (a store must not
/// touch it) and returns a copy of its bytes to compare afterwards.
pub fn protect_newest<const N: usize, const P: usize, const W: usize>(
    f: &mut MockFlash<N, P, W>,
    pages_per_slot: usize,
) -> Option<(core::ops::Range<usize>, [u8; N])> {
    let slot = newest_slot(f, pages_per_slot)?;
    let range = slot_range::<N, P, W>(pages_per_slot, slot);
    f.protect(Some(range.clone()));
    Some((range, *f.contents()))
}

/// The protected slot still holds what it held.
pub fn assert_untouched<const N: usize, const P: usize, const W: usize>(
    f: &MockFlash<N, P, W>,
    snapshot: Option<&(core::ops::Range<usize>, [u8; N])>,
) {
    if let Some((range, before)) = snapshot {
        assert_eq!(
            f.region(range.clone()),
            before.get(range.clone()),
            "the slot not being written changed"
        );
    }
}

/// No write-discipline violation.
pub fn assert_clean<const N: usize, const P: usize, const W: usize>(f: &MockFlash<N, P, W>) {
    assert_eq!(
        f.violations(),
        0,
        "write discipline: first violation {:?}",
        f.first_violation()
    );
}

/// A medium with `records` stored one after the other (acknowledged), and
/// the last one as written.
pub fn stored<const N: usize, const P: usize, const W: usize>(
    pages_per_slot: usize,
    records: &[CalibrationRecord],
) -> (MockFlash<N, P, W>, Option<CalibrationRecord>) {
    let mut f = MockFlash::<N, P, W>::new();
    let mut last = None;
    for r in records {
        let snapshot = protect_newest(&mut f, pages_per_slot);
        let mut s = boot(&mut f, config(pages_per_slot));
        s.store_at(T, r).unwrap();
        let written = as_written(r, last.as_ref());
        assert_eq!(s.load().unwrap(), Some(written));
        assert_untouched(&f, snapshot.as_ref());
        f.protect(None);
        last = Some(written);
    }
    assert_clean(&f);
    (f, last)
}
