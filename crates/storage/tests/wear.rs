//! Wear: the rate limit, the "unchanged" skip, and a simulated 10-year duty
//! cycle on the default configuration.

mod common;

use common::{T, assert_clean, boot, config, rec};
use crosstrack_core::time::{Duration, Instant};
use crosstrack_hal::calibration::{CalibrationRecord, CalibrationStore, ErrorKind};
use crosstrack_storage::mock::MockFlash;
use crosstrack_storage::{Config, Slot, StoreError, StoreOutcome, TwoSlotStore};

type Mock = MockFlash<128, 2, 4>;

const HOUR: Duration = Duration::from_secs(3_600);

fn at(d: Duration) -> Instant {
    Instant::ZERO.saturating_add(d)
}

fn limited(f: &mut Mock, booted: Instant) -> TwoSlotStore<&mut Mock> {
    TwoSlotStore::new(f, Config::default(), booted).unwrap()
}

#[test]
fn the_first_calibration_is_written_at_once_then_the_limit_applies() {
    let mut f = Mock::new();
    let mut s = limited(&mut f, Instant::ZERO);
    assert!(
        s.store_at(Instant::from_millis(500), &rec(1))
            .unwrap()
            .wrote()
    );
    let ready_at = Instant::from_millis(500).saturating_add(Config::DEFAULT_MIN_INTERVAL);
    for t in [
        Instant::from_millis(1_000),
        at(HOUR),
        at(HOUR.saturating_mul(4)),
    ] {
        assert_eq!(s.store_at(t, &rec(2)), Err(StoreError::Busy { ready_at }));
    }
    assert_eq!(
        s.store_at(ready_at, &rec(2)).unwrap(),
        StoreOutcome::Written {
            slot: Slot::B,
            generation: rec(1).generation + 1
        }
    );
    assert_eq!(f.erase_counts(), &[1, 1]);
    assert_clean(&f);
}

#[test]
fn the_window_starts_at_boot_on_a_calibrated_medium() {
    let mut f = Mock::new();
    limited(&mut f, Instant::ZERO)
        .store_at(Instant::ZERO, &rec(1))
        .unwrap();
    // Reboot: a new value right away is refused, so reboots add no writes.
    let booted = Instant::from_millis(7);
    let mut s = limited(&mut f, booted);
    let ready_at = booted.saturating_add(Config::DEFAULT_MIN_INTERVAL);
    assert_eq!(
        s.store_at(booted, &rec(2)),
        Err(StoreError::Busy { ready_at })
    );
    assert!(s.store_at(ready_at, &rec(2)).unwrap().wrote());
}

#[test]
fn a_clock_going_backwards_counts_as_no_time() {
    let mut f = Mock::new();
    let booted = at(HOUR.saturating_mul(10));
    let mut s = limited(&mut f, booted);
    s.store_at(booted, &rec(1)).unwrap();
    assert!(matches!(
        s.store_at(Instant::ZERO, &rec(2)),
        Err(StoreError::Busy { .. })
    ));
}

#[test]
fn an_unchanged_calibration_costs_no_erase() {
    let mut f = Mock::new();
    let mut s = limited(&mut f, Instant::ZERO);
    let r = rec(1);
    s.store_at(T, &r).unwrap();
    let later = at(HOUR.saturating_mul(100));
    let nearly = [
        CalibrationRecord {
            c_r: r.c_r + 0.9e-3,
            ..r
        },
        CalibrationRecord {
            k_l: r.k_l * 1.000_5,
            tau_r_s: r.tau_r_s * 0.999_5,
            ..r
        },
        // Generation and c_r_std are not compared.
        CalibrationRecord {
            generation: 77,
            c_r_std: Some(1.0),
            ..r
        },
    ];
    for n in nearly {
        assert_eq!(
            s.store_at(later, &n).unwrap(),
            StoreOutcome::Unchanged {
                slot: Slot::A,
                generation: r.generation
            }
        );
        // Within the window too: unchanged is not "busy".
        assert!(!s.store_at(Instant::from_millis(1), &n).unwrap().wrote());
    }
    let c_r_moved = CalibrationRecord {
        c_r: r.c_r + 1.1e-3,
        ..r
    };
    // Then only K_R, by 0.2 %.
    let k_r_moved = CalibrationRecord {
        k_r: r.k_r * 1.002,
        ..c_r_moved
    };
    for (hours, changed) in [(100, c_r_moved), (105, k_r_moved)] {
        let t = at(HOUR.saturating_mul(hours));
        assert!(s.store_at(t, &changed).unwrap().wrote(), "{changed:?}");
    }
    assert_eq!(f.erase_counts(), &[2, 1]);
}

#[test]
fn the_unchanged_skip_rereads_the_medium() {
    // A bit flip after the store read the medium: the same calibration is
    // written again instead of being skipped on stale knowledge.
    let mut f = Mock::new();
    let mut s = TwoSlotStore::new(&mut f, config(1), T).unwrap();
    s.store_at(T, &rec(1)).unwrap();
    s.flash_mut().flip_bit(8 * 20);
    let mut s2 = TwoSlotStore::new(s.release(), config(1), T).unwrap();
    assert_eq!(s2.load().unwrap(), None);
    assert!(s2.store_at(T, &rec(1)).unwrap().wrote());
}

#[test]
fn the_trait_store_uses_the_time_it_was_given() {
    let mut f = Mock::new();
    let mut s = limited(&mut f, Instant::ZERO);
    s.store(&rec(1)).unwrap();
    s.set_time(at(HOUR));
    let e = s.store(&rec(2)).unwrap_err();
    assert_eq!(
        crosstrack_hal::calibration::Error::kind(&e),
        ErrorKind::Busy
    );
    s.set_time(at(HOUR.saturating_mul(4)));
    s.store(&rec(2)).unwrap();
    assert_eq!(s.load().unwrap().map(|r| r.c_r), Some(rec(2).c_r));
}

#[test]
fn the_gauge_counts_in_unchanged() {
    let mut f = Mock::new();
    let r = rec(1);
    let gauge = r.gauge_mm.unwrap();
    // Stored without a gauge (as from earlier firmware or the MRAC).
    let bare = CalibrationRecord {
        gauge_mm: None,
        gauge_std_mm: None,
        ..r
    };
    let mut s = limited(&mut f, Instant::ZERO);
    s.store_at(T, &bare).unwrap();
    let mut t = HOUR;
    let mut store = |s: &mut TwoSlotStore<&mut Mock>, x: &CalibrationRecord| {
        t = t.saturating_add(HOUR.saturating_mul(5));
        s.store_at(at(t), x).unwrap().wrote()
    };
    // The same C_R with an identified gauge is new: written.
    assert!(store(&mut s, &r));
    // Within 0.5 % (and any std): unchanged.
    for nearly in [gauge * 1.004_9, gauge * 0.995_1] {
        let n = CalibrationRecord {
            gauge_mm: Some(nearly),
            gauge_std_mm: Some(9.0),
            ..r
        };
        assert!(!store(&mut s, &n), "{nearly}");
    }
    // Beyond: written; and dropping the gauge again is a change too.
    let moved = CalibrationRecord {
        gauge_mm: Some(gauge * 1.006),
        ..r
    };
    assert!(store(&mut s, &moved));
    assert!(store(&mut s, &bare));
    assert_eq!(f.erase_counts(), &[2, 2]);
}

// The 10-year duty cycle.

/// 500 ms identifier ticks in an 8-hour session.
const TICK_MS: u64 = 500;
const SESSION_TICKS: u64 = 8 * 3_600 * 1_000 / TICK_MS;
const DAYS: u64 = 10 * 365;

/// What the identifier reports at global tick `tick`: a `C_R` that jumps
/// by up to ±0.01 every tick (ten times the tolerance), so that nearly
/// every attempt is a change: the worst case for wear.
fn identified(tick: u64) -> CalibrationRecord {
    let mut z = tick.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 31)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    let u = (z >> 40) as f32 / (1_u64 << 24) as f32;
    CalibrationRecord {
        c_r: 1.003 + 0.02 * (u - 0.5),
        ..rec(0)
    }
}

/// One day: boot, load, 8 h of ticks with a store attempt at each, power
/// off. With `every_tick` false a `Busy` jumps to its `ready_at` (every
/// tick in between would be refused the same way; `fast_forward_is_exact`
/// checks that). Returns the writes.
fn day(f: &mut Mock, day: u64, every_tick: bool) -> u64 {
    let mut s = TwoSlotStore::new(&mut *f, Config::default(), Instant::ZERO).unwrap();
    let loaded = s.load().unwrap();
    assert!(day == 0 || loaded.is_some());
    let mut writes = 0;
    let mut tick = 0;
    while tick < SESSION_TICKS {
        let now = Instant::from_millis(tick * TICK_MS);
        match s.store_at(now, &identified(day * SESSION_TICKS + tick)) {
            Ok(o) => {
                writes += u64::from(o.wrote());
                tick += 1;
            }
            Err(StoreError::Busy { ready_at }) if !every_tick => {
                tick = ready_at.as_micros().div_ceil(TICK_MS * 1_000).max(tick + 1);
            }
            Err(StoreError::Busy { .. }) => tick += 1,
            Err(e) => panic!("day {day}, tick {tick}: {e:?}"),
        }
    }
    writes
}

#[test]
fn fast_forward_is_exact() {
    // Two days tick by tick (230 400 attempts) give the same medium as
    // with the jumps.
    let (mut slow, mut fast) = (Mock::new(), Mock::new());
    for d in 0..2 {
        assert_eq!(day(&mut slow, d, true), day(&mut fast, d, false));
    }
    assert_eq!(slow.contents(), fast.contents());
    assert_eq!(slow.erase_counts(), fast.erase_counts());
}

#[test]
fn ten_years_of_8_hour_days_stay_within_half_the_erase_budget() {
    let mut f = Mock::new();
    let writes: u64 = (0..DAYS).map(|d| day(&mut f, d, false)).sum();
    let counts = *f.erase_counts();
    eprintln!(
        "10 years, 8 h a day, a store tried every 500 ms: {writes} writes, page erase counts {counts:?} \
         (budget 10 000, target <= 5 000)"
    );
    // Day one: the first calibration at once, and one 4 h later; then one a
    // day, 4 h after boot (8 h after boot is past the session).
    assert_eq!(writes, 2 + (DAYS - 1));
    assert_eq!(counts, [1_826, 1_825]);
    assert!(f.max_erase_count() <= 5_000);
    assert_clean(&f);
}

#[test]
fn reboots_add_no_writes() {
    // The same 10 years as 8 one-hour sessions a day: after the first
    // calibration no session lasts the 4 h the limit asks for.
    let mut f = Mock::new();
    let mut writes = 0;
    for d in 0..DAYS * 8 {
        let mut s = TwoSlotStore::new(&mut f, Config::default(), Instant::ZERO).unwrap();
        let _ = s.load().unwrap();
        let mut tick = 0;
        while tick < SESSION_TICKS / 8 {
            match s.store_at(Instant::from_millis(tick * TICK_MS), &identified(d + tick)) {
                Ok(o) => {
                    writes += u64::from(o.wrote());
                    tick += 1;
                }
                Err(StoreError::Busy { ready_at }) => {
                    tick = ready_at.as_micros().div_ceil(TICK_MS * 1_000).max(tick + 1);
                }
                Err(e) => panic!("{e:?}"),
            }
        }
    }
    assert_eq!(writes, 1);
    assert_eq!(f.erase_counts(), &[1, 0]);
}

#[test]
fn boot_loads_are_free() {
    // Loading wears nothing: a thousand boots, one erase (the first store).
    let mut f = Mock::new();
    boot(&mut f, config(1)).store_at(T, &rec(1)).unwrap();
    for _ in 0..1_000 {
        assert!(boot(&mut f, config(1)).load().unwrap().is_some());
    }
    assert_eq!(f.erase_counts(), &[1, 0]);
}
