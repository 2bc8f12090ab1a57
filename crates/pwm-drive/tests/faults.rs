//! The drive's outputs at the pin level (embedded-hal-mock), and its
//! faults: each one releases the bridge and latches until acknowledged.

use core::cell::Cell;

use crosstrack_hal::encoder::{self, QuadratureCounter};
use crosstrack_hal::track_drive::{Error as _, ErrorKind, Mode, TrackDrive};
use crosstrack_pwm_drive::{
    Bridge, BridgeError, DriveConfig, Error, Fault, PwmDrive, Release, SignMagnitude,
};
use embedded_hal_mock::eh1::MockError;
use embedded_hal_mock::eh1::digital::{Mock as Pin, State, Transaction as PinT};
use embedded_hal_mock::eh1::pwm::{Mock as Pwm, Transaction as PwmT};

/// A 16-bit counter the test moves by hand, or that fails.
struct Counter<'a> {
    value: &'a Cell<u32>,
    fail: &'a Cell<bool>,
}

impl encoder::ErrorType for Counter<'_> {
    type Error = encoder::ErrorKind;
}

impl QuadratureCounter for Counter<'_> {
    fn count(&mut self) -> Result<u32, encoder::ErrorKind> {
        if self.fail.get() {
            Err(encoder::ErrorKind::Bus)
        } else {
            Ok(self.value.get())
        }
    }
    fn width_bits(&self) -> u8 {
        16
    }
}

/// A bridge that records its last duty and can be told to fail.
#[derive(Default)]
struct Recorder {
    duty: f32,
    released: u32,
    fail: bool,
}

impl Bridge for &mut Recorder {
    fn apply(&mut self, duty: f32) -> Result<(), BridgeError> {
        if self.fail {
            return Err(BridgeError::Pwm(embedded_hal::pwm::ErrorKind::Other));
        }
        self.duty = duty;
        Ok(())
    }
    fn release(&mut self) -> Result<(), BridgeError> {
        self.duty = 0.0;
        self.released += 1;
        Ok(())
    }
}

#[test]
fn initialise_releases_the_brake_and_a_command_drives_the_pins() {
    // Release on initialise: magnitude 0, brake on. The first sample in
    // ProportionalVelocity with a forward command: magnitude 0, direction
    // high, brake off, magnitude. `stop`: magnitude 0, brake on.
    let pwm = Pwm::new(&[
        PwmT::max_duty_cycle(1000),
        PwmT::set_duty_cycle(0),
        PwmT::max_duty_cycle(1000),
        PwmT::set_duty_cycle(0),
        PwmT::max_duty_cycle(1000),
        PwmT::set_duty_cycle(37), // kp·e = 0.0183 × 2 mm/s, rounded
        PwmT::max_duty_cycle(1000),
        PwmT::set_duty_cycle(0),
    ]);
    let direction = Pin::new(&[PinT::set(State::High)]);
    let brake = Pin::new(&[
        PinT::set(State::High),
        PinT::set(State::Low),
        PinT::set(State::High),
    ]);
    let (value, fail) = (Cell::new(100), Cell::new(false));
    let mut drive = PwmDrive::new(
        SignMagnitude::with_brake(pwm, direction, brake, Release::Brake),
        Counter {
            value: &value,
            fail: &fail,
        },
        DriveConfig::default(),
    )
    .unwrap();
    assert_eq!(drive.sample().unwrap_err(), Error::NotInitialised);
    drive.initialise().unwrap();
    drive.set_mode(Mode::ProportionalVelocity).unwrap();
    drive.set_velocity(2.0).unwrap();
    let s = drive.sample().unwrap();
    assert_eq!(
        s.position, 0,
        "the count starts at 0 from the counter's value"
    );
    drive.stop().unwrap();
    let (bridge, _) = drive.release();
    let (mut pwm, mut direction, mut brake) = bridge.release_parts();
    pwm.done();
    direction.done();
    brake.done();
}

#[test]
fn a_failing_pin_latches_a_bridge_fault_and_the_bridge_is_released() {
    // initialise's release; the sample's zero before the direction pin,
    // which fails; the fault's release.
    let pwm = Pwm::new(&[
        PwmT::max_duty_cycle(10),
        PwmT::set_duty_cycle(0),
        PwmT::max_duty_cycle(10),
        PwmT::set_duty_cycle(0),
        PwmT::max_duty_cycle(10),
        PwmT::set_duty_cycle(0),
    ]);
    let direction =
        Pin::new(&[PinT::set(State::High).with_error(MockError::Io(std::io::ErrorKind::Other))]);
    let (value, fail) = (Cell::new(0), Cell::new(false));
    let mut drive = PwmDrive::new(
        SignMagnitude::new(pwm, direction),
        Counter {
            value: &value,
            fail: &fail,
        },
        DriveConfig::default(),
    )
    .unwrap();
    drive.initialise().unwrap();
    drive.set_mode(Mode::ProportionalVelocity).unwrap();
    drive.set_velocity(20.0).unwrap();
    assert_eq!(
        drive.sample().unwrap_err(),
        Error::Bridge(BridgeError::Pin(embedded_hal::digital::ErrorKind::Other))
    );
    assert_eq!(drive.fault(), Some(Fault::Bridge));
    let (bridge, _) = drive.release();
    let (mut pwm, mut direction, _) = bridge.release_parts();
    pwm.done();
    direction.done();
}

fn drive<'a>(
    bridge: &'a mut Recorder,
    value: &'a Cell<u32>,
    fail: &'a Cell<bool>,
) -> PwmDrive<&'a mut Recorder, Counter<'a>> {
    let mut d = PwmDrive::new(bridge, Counter { value, fail }, DriveConfig::default()).unwrap();
    d.initialise().unwrap();
    d.set_mode(Mode::ProportionalVelocity).unwrap();
    d
}

#[test]
fn every_fault_releases_the_bridge_and_latches_until_acknowledged() {
    let cases = [
        (Fault::EncoderJump, None),
        (
            Fault::Counter,
            Some(Error::Counter(encoder::ErrorKind::Bus)),
        ),
        (
            Fault::Bridge,
            Some(Error::Bridge(BridgeError::Pwm(
                embedded_hal::pwm::ErrorKind::Other,
            ))),
        ),
    ];
    for (fault, sample_error) in cases {
        let mut bridge = Recorder::default();
        let (value, fail) = (Cell::new(0), Cell::new(false));
        {
            let mut d = drive(&mut bridge, &value, &fail);
            d.set_velocity(50.0).unwrap();
            d.sample().unwrap();
            match fault {
                // More than the 2000 counts per sample allowed.
                Fault::EncoderJump => value.set(5000),
                Fault::Counter => fail.set(true),
                _ => d.bridge_mut().fail = true,
            }
            assert_eq!(d.sample().err(), sample_error, "{fault:?}");
            assert_eq!(d.fault(), Some(fault));
            assert_eq!(d.mode(), Some(Mode::Idle));
            let e = d.set_velocity(10.0).unwrap_err();
            assert_eq!(e, Error::Fault(fault));
            assert_eq!(e.kind(), ErrorKind::Fault);
            // Acknowledged: the drive runs again.
            fail.set(false);
            d.bridge_mut().fail = false;
            d.set_mode(Mode::ProportionalVelocity).unwrap();
            d.set_velocity(10.0).unwrap();
            assert!(d.sample().is_ok());
            assert_eq!(d.fault(), None);
        }
        // initialise's release and the fault's.
        assert!(
            bridge.released >= 2,
            "{fault:?}: released {}",
            bridge.released
        );
    }
}

#[test]
fn commands_outside_the_velocity_modes_or_the_range_are_refused_unchanged() {
    let mut bridge = Recorder::default();
    let (value, fail) = (Cell::new(0), Cell::new(false));
    let mut d = drive(&mut bridge, &value, &fail);
    for bad in [f32::NAN, f32::INFINITY, 1000.5, -2000.0] {
        assert_eq!(d.set_velocity(bad), Err(Error::OutOfRange));
    }
    d.set_mode(Mode::Position).unwrap();
    assert_eq!(d.set_velocity(10.0), Err(Error::InvalidState));
}
