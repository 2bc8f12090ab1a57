//! The SRF02 at the bus level (embedded-hal-mock), the pair's schedule on a
//! virtual clock, and a wall seen through the pair by the twin-sonar
//! estimator.

use core::cell::Cell;

use crosstrack_core::time::Instant;
use crosstrack_hal::clock::{self, Clock};
use crosstrack_hal::orientation::{Echo, Error as _, ErrorKind, OrientationSensor, SonarId};
use crosstrack_rangefinder::twin::Error;
use crosstrack_rangefinder::{Rangefinder, Srf02, TwinConfig, TwinRangefinder};
use embedded_hal_mock::eh1::i2c::{Mock as I2c, Transaction as T};

const SRF02: u8 = 0x70; // E0h in Devantech's 8-bit notation

#[test]
fn the_srf02_ranges_in_microseconds_and_reads_busy_as_not_ready() {
    let t = [
        T::write(SRF02, vec![0x00, 0x52]),
        T::write_read(SRF02, vec![0x00], vec![0xFF]), // ranging
        T::write_read(SRF02, vec![0x00], vec![0x06]), // revision 6: done
        T::write_read(SRF02, vec![0x02], vec![0x0F, 0xA0]), // 4000 µs
        T::write(SRF02, vec![0x00, 0x52]),
        T::write_read(SRF02, vec![0x00], vec![0x06]),
        T::write_read(SRF02, vec![0x02], vec![0x00, 0x00]), // no echo
    ];
    let mut srf = Srf02::new(I2c::new(&t), SRF02, 343.4);
    srf.start().unwrap();
    assert_eq!(srf.result().unwrap(), None);
    // 4000 µs there and back at 343.4 m/s: 686.8 mm.
    match srf.result().unwrap() {
        Some(Echo::Range(mm)) => assert!((mm - 686.8).abs() < 1e-3, "{mm}"),
        other => panic!("{other:?}"),
    }
    srf.start().unwrap();
    assert_eq!(srf.result().unwrap(), Some(Echo::None));
    srf.release().done();
}

/// A virtual clock.
struct Virtual<'a>(&'a Cell<Instant>);
impl clock::ErrorType for Virtual<'_> {
    type Error = clock::ErrorKind;
}
impl Clock for Virtual<'_> {
    fn now(&mut self) -> Result<Instant, clock::ErrorKind> {
        Ok(self.0.get())
    }
}

/// A rangefinder that answers `range` once ranged, or fails, or is silent.
#[derive(Default)]
struct Fake {
    range: Option<f32>,
    fail: bool,
    starts: u32,
}
/// A handle on a [`Fake`] the test keeps.
struct Sensor<'a>(&'a Cell<Fake>);
impl Rangefinder for Sensor<'_> {
    type Error = &'static str;
    fn start(&mut self) -> Result<(), &'static str> {
        let mut f = self.0.take();
        f.starts += 1;
        self.0.set(f);
        Ok(())
    }
    fn result(&mut self) -> Result<Option<Echo>, &'static str> {
        let f = self.0.take();
        let out = if f.fail {
            Err("sensor gone")
        } else {
            Ok(f.range.map(Echo::Range))
        };
        self.0.set(f);
        out
    }
}

fn at_ms(ms: u64) -> Instant {
    Instant::from_millis(ms)
}

/// Two sensors that answer `front` and `rear` (mm).
fn answering(front: f32, rear: f32) -> (Cell<Fake>, Cell<Fake>) {
    let fake = |range| {
        Cell::new(Fake {
            range: Some(range),
            ..Fake::default()
        })
    };
    (fake(front), fake(rear))
}

#[test]
fn the_pair_alternates_and_stamps_each_range_at_its_start() {
    let now = Cell::new(at_ms(0));
    let (front, rear) = answering(700.0, 710.0);
    let mut pair = TwinRangefinder::new(
        Sensor(&front),
        Sensor(&rear),
        Virtual(&now),
        TwinConfig::default(),
    );
    let mut pings = Vec::new();
    // A fast loop servicing every 1 ms for 1 s; the 30 ms loop polls.
    for ms in 0..=1000 {
        now.set(at_ms(ms));
        pair.service().unwrap();
        if ms % 30 == 0 {
            while let Some(p) = pair.poll().unwrap() {
                pings.push(p);
            }
        }
    }
    // A ping every 66 ms, alternating, each stamped 6 ms after its start.
    assert_eq!(pings.len(), 15);
    for (k, p) in pings.iter().enumerate() {
        let sensor = if k % 2 == 0 {
            SonarId::Front
        } else {
            SonarId::Rear
        };
        assert_eq!(p.sensor, sensor);
        assert_eq!(p.at, at_ms(66 * k as u64 + 6));
    }
    assert!((pair.baseline_mm() - 840.0).abs() < f32::EPSILON);
}

#[test]
fn silence_is_no_echo_and_a_failing_sensor_gives_way_to_the_other() {
    let now = Cell::new(at_ms(0));
    let front = Cell::new(Fake::default()); // never answers
    let rear = Cell::new(Fake {
        fail: true,
        ..Fake::default()
    });
    let mut pair = TwinRangefinder::new(
        Sensor(&front),
        Sensor(&rear),
        Virtual(&now),
        TwinConfig::default(),
    );
    pair.service().unwrap(); // front starts at 0
    now.set(at_ms(99));
    assert_eq!(pair.poll().unwrap(), None, "still inside the timeout");
    now.set(at_ms(100));
    let p = pair.poll().unwrap().unwrap();
    assert_eq!((p.sensor, p.echo), (SonarId::Front, Echo::None));
    // The rear started at 100 ms and fails at 166 ms: reported once, kind
    // Timeout, and the front goes next.
    now.set(at_ms(166));
    let e = pair.poll().unwrap_err();
    assert_eq!(e, Error::Rear("sensor gone"));
    assert_eq!(e.kind(), ErrorKind::Timeout);
    now.set(at_ms(167));
    assert_eq!(pair.poll().unwrap(), None);
    assert_eq!(front.take().starts, 2);
}

#[test]
fn pings_beyond_the_queue_are_an_overrun() {
    let now = Cell::new(at_ms(0));
    let (front, rear) = answering(700.0, 700.0);
    let mut pair = TwinRangefinder::new(
        Sensor(&front),
        Sensor(&rear),
        Virtual(&now),
        TwinConfig::default(),
    );
    // Six pings without a poll: four fit.
    for ms in 0..=400 {
        now.set(at_ms(ms));
        pair.service().unwrap();
    }
    let e = pair.poll().unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Overrun);
    let mut n = 0;
    while pair.poll().unwrap().is_some() {
        n += 1;
    }
    assert_eq!(n, 4);
}

/// A straight wall 700 mm from the body centre, the robot at 2° to it and
/// still: the ranges the paper's mounting sees, through the pair, give the
/// estimator that heading.
#[test]
fn a_wall_through_the_pair_gives_the_estimator_its_heading() {
    use crosstrack_sonar::{Motion, Mounting, SonarConfig, TwinSonar};
    let heading = 2.0_f32.to_radians();
    let (r_front, r_rear) = Mounting::PAPER.beam_ranges_mm(heading, 700.0).unwrap();
    let now = Cell::new(at_ms(0));
    let (front, rear) = answering(r_front, r_rear);
    let mut pair = TwinRangefinder::new(
        Sensor(&front),
        Sensor(&rear),
        Virtual(&now),
        TwinConfig::default(),
    );
    let mut sonar = TwinSonar::new(SonarConfig::default()).unwrap();
    let still = Motion::new(0.0, 0.0);
    for ms in (0..2000).step_by(30) {
        now.set(at_ms(ms));
        sonar.drain(&mut pair, still, at_ms(ms)).unwrap();
    }
    let o = sonar.current(at_ms(1980)).unwrap();
    assert!((o.heading.rad - heading).abs() < 1e-5, "{}", o.heading.rad);
    assert!((o.wall_distance_mm - 700.0).abs() < 0.01);
}
