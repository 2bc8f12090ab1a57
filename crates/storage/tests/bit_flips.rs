//! Every single-bit flip of a stored record, in either slot, is detected:
//! the load falls back to the other slot or to `None`, never returns the
//! flipped value, and the next store repairs the medium.

mod common;

use common::{RECORD, T, as_written, assert_clean, boot, config, rec, slot_range, stored};
use crosstrack_hal::calibration::{CalibrationRecord, CalibrationStore};
use crosstrack_storage::mock::MockFlash;

type Flash = MockFlash<128, 2, 4>;

fn load(f: &mut Flash) -> Option<CalibrationRecord> {
    boot(f, config(1)).load().unwrap()
}

/// Flips every bit of the record in `slot` of `base` in turn; `expect` is
/// what the load must give instead. Returns the number of flips.
fn flip_every_bit(base: &Flash, slot: usize, expect: Option<CalibrationRecord>) -> usize {
    let start = slot_range::<128, 2, 4>(1, slot).start;
    for bit in 0..RECORD * 8 {
        let mut f = base.clone();
        assert!(f.flip_bit(start * 8 + bit));
        assert_eq!(load(&mut f), expect, "slot {slot}, bit {bit}");
        // The next store writes the damaged slot (it holds no valid record
        // or the older one) and leaves the good one alone.
        let next = rec(9);
        let mut s = boot(&mut f, config(1));
        s.store_at(T, &next).unwrap();
        assert_eq!(s.load().unwrap(), Some(as_written(&next, expect.as_ref())));
        assert_clean(&f);
    }
    RECORD * 8
}

#[test]
fn every_bit_flip_of_either_slot_falls_back_to_the_other() {
    // Slot A holds rec(1), slot B the newer rec(2).
    let (base, newest) = stored::<128, 2, 4>(1, &[rec(1), rec(2)]);
    let older = Some(as_written(&rec(1), None));
    assert_eq!(
        newest.map(|n| n.generation),
        older.map(|o| o.next_generation())
    );
    let flips = flip_every_bit(&base, 1, older) + flip_every_bit(&base, 0, newest);
    eprintln!("bit flips detected with two valid slots: {flips}");
    assert_eq!(flips, 2 * 416);
}

#[test]
fn every_bit_flip_of_the_only_record_gives_uncalibrated() {
    let (base, _) = stored::<128, 2, 4>(1, &[rec(1)]);
    assert_eq!(flip_every_bit(&base, 0, None), 416);
}

#[test]
fn padding_is_not_part_of_the_record() {
    // With 8-byte words the record is padded to 56 bytes; flipping a padding
    // bit changes nothing that is loaded.
    let (base, newest) = stored::<128, 4, 8>(2, &[rec(1), rec(2)]);
    let start = slot_range::<128, 4, 8>(2, 1).start;
    for bit in RECORD * 8..56 * 8 {
        let mut f = base.clone();
        assert!(f.flip_bit(start * 8 + bit));
        assert_eq!(boot(&mut f, config(2)).load().unwrap(), newest);
    }
}
