//! Power cuts at every step of a store, and at every pair of steps of two
//! stores, with a reboot after each cut: the record loaded after a reboot
//! is the last acknowledged one or the one in flight, never older, never
//! corrupt, never `None` once something was acknowledged.
//!
//! A step is one byte programmed or one word erased (see `mock`); a cut at
//! step `n` lets `n` steps complete and interrupts the next, leaving it
//! torn. The three geometries cover one, two and four pages per slot and
//! 4-, 8- and 16-byte words. The first store of this code over a medium of
//! earlier firmware (a version 1 record) is cut at every step too.

mod common;

use common::{
    RECORD_V1, T, as_written, assert_clean, assert_untouched, boot, config, decoded, encode_v1,
    protect_newest, rec, stored, without_gauge,
};
use crosstrack_hal::calibration::{CalibrationRecord, CalibrationStore};
use crosstrack_hal::flash::Flash;
use crosstrack_storage::StoreError;
use crosstrack_storage::mock::{MockError, MockFlash};

/// The steps of an uninterrupted store of `r` on a copy of `f`.
fn steps_of<const N: usize, const P: usize, const W: usize>(
    f: &MockFlash<N, P, W>,
    pages_per_slot: usize,
    r: &CalibrationRecord,
) -> u64 {
    let mut probe = f.clone();
    let before = probe.steps();
    boot(&mut probe, config(pages_per_slot))
        .store_at(T, r)
        .unwrap();
    probe.steps() - before
}

/// Store `r` on `f` with a cut after `cut` steps (tear pattern `seed`),
/// then reboot; checks that the store reported the power loss, that the
/// slot holding the newest record was untouched, and the write discipline.
fn cut_store<const N: usize, const P: usize, const W: usize>(
    f: &mut MockFlash<N, P, W>,
    pages_per_slot: usize,
    r: &CalibrationRecord,
    cut: u64,
    seed: u64,
) {
    let snapshot = protect_newest(f, pages_per_slot);
    f.set_tear_seed(seed);
    f.cut_after(cut);
    let result = boot(&mut *f, config(pages_per_slot)).store_at(T, r);
    assert_eq!(
        result,
        Err(StoreError::Flash(MockError::PowerLost)),
        "cut {cut}"
    );
    assert!(!f.is_powered());
    f.reboot();
    assert_untouched(f, snapshot.as_ref());
    f.protect(None);
    assert_clean(f);
}

/// Boots and loads; the answer must also be what the oracle decodes (no
/// record the raw bytes do not hold).
fn reboot_load<const N: usize, const P: usize, const W: usize>(
    f: &mut MockFlash<N, P, W>,
    pages_per_slot: usize,
) -> Option<CalibrationRecord> {
    let loaded = boot(&mut *f, config(pages_per_slot)).load().unwrap();
    if let Some(l) = loaded {
        assert!(decoded(f, pages_per_slot).contains(&Some(l)));
        l.check(&Default::default()).unwrap();
    }
    loaded
}

/// A cut at every step of three consecutive stores (the first on an empty
/// medium). After each cut and reboot: the load, then a recovery store
/// that must succeed. Returns the number of cut points.
fn every_single_cut<const N: usize, const P: usize, const W: usize>(pages_per_slot: usize) -> u64 {
    let mut base = MockFlash::<N, P, W>::new();
    let mut acked: Option<CalibrationRecord> = None;
    let mut points = 0;
    for k in 1..=3 {
        let r = rec(k);
        let in_flight = as_written(&r, acked.as_ref());
        let steps = steps_of(&base, pages_per_slot, &r);
        for cut in 0..steps {
            let mut f = base.clone();
            cut_store(&mut f, pages_per_slot, &r, cut, cut * 7 + u64::from(k));
            let loaded = reboot_load(&mut f, pages_per_slot);
            assert!(
                loaded == acked || loaded == Some(in_flight),
                "store {k}, cut {cut}: loaded {loaded:?}, acknowledged {acked:?}"
            );
            // The cut slot is reused, and the store goes on working.
            let next = rec(20 + k);
            let snapshot = protect_newest(&mut f, pages_per_slot);
            let mut s = boot(&mut f, config(pages_per_slot));
            s.store_at(T, &next).unwrap();
            assert_eq!(s.load().unwrap(), Some(as_written(&next, loaded.as_ref())));
            assert_untouched(&f, snapshot.as_ref());
            assert_clean(&f);
            points += 1;
        }
        // The store, uninterrupted and acknowledged.
        let mut s = boot(&mut base, config(pages_per_slot));
        s.store_at(T, &r).unwrap();
        acked = Some(in_flight);
    }
    points
}

/// Every pair of cuts: a cut in the store of `R1`, reboot, a cut in the
/// store of `R2`, reboot, starting from two acknowledged records. After the
/// second reboot the record is the one loaded after the first (the last
/// acknowledged one, or `R1` if its store had completed) or `R2`, in
/// flight. Returns the number of pairs.
fn every_pair_of_cuts<const N: usize, const P: usize, const W: usize>(
    pages_per_slot: usize,
) -> u64 {
    let (base, acked) = stored::<N, P, W>(pages_per_slot, &[rec(1), rec(2)]);
    let (r1, r2) = (rec(3), rec(4));
    let r1_written = as_written(&r1, acked.as_ref());
    let mut pairs = 0;
    for cut1 in 0..steps_of(&base, pages_per_slot, &r1) {
        let mut f = base.clone();
        cut_store(&mut f, pages_per_slot, &r1, cut1, cut1);
        let first = reboot_load(&mut f, pages_per_slot);
        assert!(
            first == acked || first == Some(r1_written),
            "cut {cut1}: {first:?}"
        );
        let r2_written = as_written(&r2, first.as_ref());
        for cut2 in 0..steps_of(&f, pages_per_slot, &r2) {
            let mut g = f.clone();
            cut_store(&mut g, pages_per_slot, &r2, cut2, cut1 * 1_000 + cut2);
            let second = reboot_load(&mut g, pages_per_slot);
            assert!(
                second == first || second == Some(r2_written),
                "cuts {cut1}, {cut2}: {second:?} after {first:?}"
            );
            pairs += 1;
        }
    }
    pairs
}

#[test]
fn a_cut_at_every_step_of_three_stores() {
    let counts = [
        every_single_cut::<128, 2, 4>(1),
        every_single_cut::<128, 4, 8>(2),
        every_single_cut::<128, 8, 16>(4),
    ];
    eprintln!(
        "single cuts over three stores: {counts:?} cut points (64-byte slots of 1 page/4-byte \
         words, 2 pages/8-byte words, 4 pages/16-byte words), {} in all",
        counts.iter().sum::<u64>()
    );
    // Per store: one step per word erased, one per byte programmed (the
    // 52-byte record padded to whole words): 16 + 52, 2 × 4 + 56, 4 × 1 + 64.
    assert_eq!(counts, [3 * 68, 3 * 64, 3 * 68]);
}

#[test]
fn every_pair_of_cuts_over_two_stores() {
    let counts = [
        every_pair_of_cuts::<128, 2, 4>(1),
        every_pair_of_cuts::<128, 4, 8>(2),
        every_pair_of_cuts::<128, 8, 16>(4),
    ];
    eprintln!(
        "pairs of cuts over two stores: {counts:?}, {} in all",
        counts.iter().sum::<u64>()
    );
    assert_eq!(counts, [68 * 68, 64 * 64, 68 * 68]);
}

#[test]
fn tear_patterns_do_not_matter() {
    // The same cut points under several tear seeds, on the smallest
    // geometry: only the bits of the torn byte or word change.
    let (base, acked) = stored::<128, 2, 4>(1, &[rec(1), rec(2)]);
    let r = rec(3);
    let in_flight = as_written(&r, acked.as_ref());
    for cut in 0..steps_of(&base, 1, &r) {
        for seed in [0, 1, 0xDEAD_BEEF, u64::MAX] {
            let mut f = base.clone();
            cut_store(&mut f, 1, &r, cut, seed);
            let loaded = reboot_load(&mut f, 1);
            assert!(loaded == acked || loaded == Some(in_flight));
        }
    }
}

#[test]
fn only_the_last_step_makes_the_record_in_flight_visible() {
    // On one page of 4-byte words: erase (16 steps), then 52 bytes. The new
    // record becomes the loaded one only once its last byte is programmed.
    let (base, acked) = stored::<128, 2, 4>(1, &[rec(1)]);
    let r = rec(2);
    // (A last byte of 0xFF would need no programming: the record would be
    // complete one step earlier.)
    assert_ne!(as_written(&r, acked.as_ref()).encode()[51], 0xFF);
    for cut in [0, 15, 16, 17, 30, 58, 59, 66, 67] {
        let mut f = base.clone();
        cut_store(&mut f, 1, &r, cut, 3);
        let loaded = reboot_load(&mut f, 1);
        assert_eq!(loaded, acked, "cut {cut}");
    }
    let mut f = base.clone();
    f.cut_after(68);
    boot(&mut f, config(1)).store(&r).unwrap();
    assert_eq!(reboot_load(&mut f, 1), Some(as_written(&r, acked.as_ref())));
}

#[test]
fn the_first_store_over_earlier_firmware_is_cut_safe() {
    // Slot A holds a version 1 record, as earlier firmware wrote it (44
    // bytes, already whole 4-byte words); this code loads it without a
    // gauge, and its first store (version 2, with a gauge) goes to slot B.
    let old = without_gauge(&rec(1));
    let mut base = MockFlash::<128, 2, 4>::new();
    base.erase_page(0).unwrap();
    base.program(0, &encode_v1(&old)).unwrap();
    assert_eq!(reboot_load(&mut base, 1), Some(old));
    let r = rec(2);
    assert!(r.gauge_mm.is_some());
    let in_flight = as_written(&r, Some(&old));
    let steps = steps_of(&base, 1, &r);
    assert_eq!(steps, 16 + 52);
    for cut in 0..steps {
        let mut f = base.clone();
        cut_store(&mut f, 1, &r, cut, cut);
        let loaded = reboot_load(&mut f, 1);
        assert!(
            loaded == Some(old) || loaded == Some(in_flight),
            "cut {cut}: {loaded:?}"
        );
        // The version 1 record is never touched: the next store overwrites
        // the torn slot B, or (after the completed one) slot A.
        assert_eq!(&f.contents()[..RECORD_V1], &encode_v1(&old));
    }
    let mut f = base.clone();
    boot(&mut f, config(1)).store_at(T, &r).unwrap();
    assert_eq!(reboot_load(&mut f, 1), Some(in_flight));
}
