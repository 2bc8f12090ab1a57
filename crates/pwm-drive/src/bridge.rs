//! H-bridge outputs over embedded-hal: a signed duty in `[−1, 1]` becomes
//! PWM duty cycles and pin levels.
//!
//! Two wirings cover nearly every brushed-DC driver:
//!
//! | wiring | pins | parts |
//! |---|---|---|
//! | [`SignMagnitude`] | one PWM (magnitude), one direction pin, optionally a brake pin | Cytron MD10C/MD30C, Pololu DRV8874/DRV8876 in PH/EN mode, VNH5019 (with INA/INB as direction and brake) |
//! | [`TwoPwm`] | two PWMs, one per half-bridge input | DRV8833, DRV8871, TB6612 (IN1/IN2 mode), L298 with the enables tied high |
//!
//! # Shoot-through
//!
//! A half-bridge whose high and low sides conduct together shorts the
//! supply. The drive's loop never reverses without a sample at zero duty
//! in between ([`crate::velocity`]), and each wiring orders its writes so
//! that no intermediate state drives both directions: [`SignMagnitude`]
//! sets the magnitude to zero before it flips the direction pin;
//! [`TwoPwm`] lowers the input that must go low before it raises the other.
//! The bridge chip's own dead time (tens to hundreds of ns) covers the
//! switching edges themselves.

use embedded_hal::digital::{self, OutputPin};
use embedded_hal::pwm::{self, SetDutyCycle};

/// What the outputs do in the safe state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Release {
    /// Both low sides on: the motor is shorted and brakes.
    #[default]
    Brake,
    /// Everything off: the motor coasts.
    Coast,
}

/// A bridge output failed: the PWM or a pin, with the embedded-hal kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BridgeError {
    /// A PWM channel refused its duty cycle.
    Pwm(pwm::ErrorKind),
    /// A direction or brake pin could not be set.
    Pin(digital::ErrorKind),
}

impl core::fmt::Display for BridgeError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Pwm(k) => write!(f, "PWM error: {k:?}"),
            Self::Pin(k) => write!(f, "bridge pin error: {k:?}"),
        }
    }
}

impl core::error::Error for BridgeError {}

/// An H-bridge driven by a signed duty.
pub trait Bridge {
    /// Applies `duty` (`[−1, 1]`, values beyond are clamped; NaN is 0):
    /// positive drives the track forward. The caller passes through 0
    /// before a reversal.
    ///
    /// # Errors
    /// [`BridgeError`]; the outputs are then in an unknown state, and the
    /// caller should [`Bridge::release`].
    fn apply(&mut self, duty: f32) -> Result<(), BridgeError>;

    /// The safe state ([`Release`]).
    ///
    /// # Errors
    /// [`BridgeError`] (cut the motor supply).
    fn release(&mut self) -> Result<(), BridgeError>;
}

impl<T: Bridge + ?Sized> Bridge for &mut T {
    fn apply(&mut self, duty: f32) -> Result<(), BridgeError> {
        T::apply(self, duty)
    }
    fn release(&mut self) -> Result<(), BridgeError> {
        T::release(self)
    }
}

/// `|duty|` as a PWM channel's duty cycle (rounded; `[0, max]`).
fn set_magnitude<P: SetDutyCycle>(pwm: &mut P, magnitude: f32) -> Result<(), BridgeError> {
    let max = pwm.max_duty_cycle();
    let m = if magnitude.is_nan() {
        0.0
    } else {
        magnitude.clamp(0.0, 1.0)
    };
    // In [0, max] after the clamp: the cast cannot truncate or wrap.
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let counts = (m * f32::from(max) + 0.5) as u16;
    pwm.set_duty_cycle(counts.min(max))
        .map_err(|e| BridgeError::Pwm(pwm::Error::kind(&e)))
}

fn set_pin<D: OutputPin>(pin: &mut D, high: bool) -> Result<(), BridgeError> {
    if high { pin.set_high() } else { pin.set_low() }
        .map_err(|e| BridgeError::Pin(digital::Error::kind(&e)))
}

/// No pin (a bridge without a brake input).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct NoPin;

impl digital::ErrorType for NoPin {
    type Error = core::convert::Infallible;
}

impl OutputPin for NoPin {
    fn set_low(&mut self) -> Result<(), Self::Error> {
        Ok(())
    }
    fn set_high(&mut self) -> Result<(), Self::Error> {
        Ok(())
    }
}

/// Sign–magnitude wiring: a PWM for `|duty|`, a direction pin (high =
/// forward), and an optional active-high brake pin.
///
/// Releasing sets the magnitude to 0 and, for [`Release::Brake`], the brake
/// pin high (without a brake pin, zero magnitude is what the part does:
/// brake on a DRV8874 in PH/EN mode, coast on an MD10C).
#[derive(Debug)]
pub struct SignMagnitude<P, D, B = NoPin> {
    pwm: P,
    direction: D,
    brake: B,
    release: Release,
    /// The direction pin's level, once written.
    forward: Option<bool>,
}

impl<P: SetDutyCycle, D: OutputPin> SignMagnitude<P, D, NoPin> {
    /// The bridge on `pwm` and `direction`, without a brake pin. Nothing is
    /// written until the first [`Bridge`] call.
    pub const fn new(pwm: P, direction: D) -> Self {
        Self::with_brake(pwm, direction, NoPin, Release::Coast)
    }
}

impl<P: SetDutyCycle, D: OutputPin, B: OutputPin> SignMagnitude<P, D, B> {
    /// The bridge with a brake pin and its release behaviour.
    pub const fn with_brake(pwm: P, direction: D, brake: B, release: Release) -> Self {
        Self {
            pwm,
            direction,
            brake,
            release,
            forward: None,
        }
    }

    /// Gives the outputs back.
    pub fn release_parts(self) -> (P, D, B) {
        (self.pwm, self.direction, self.brake)
    }

    /// The outputs in place (a simulation reads them back). Writing them
    /// behind the bridge's back is overwritten by its next call.
    pub fn parts_mut(&mut self) -> (&mut P, &mut D, &mut B) {
        (&mut self.pwm, &mut self.direction, &mut self.brake)
    }
}

impl<P: SetDutyCycle, D: OutputPin, B: OutputPin> Bridge for SignMagnitude<P, D, B> {
    fn apply(&mut self, duty: f32) -> Result<(), BridgeError> {
        let duty = if duty.is_nan() { 0.0 } else { duty };
        let forward = duty >= 0.0;
        if self.forward != Some(forward) {
            // The magnitude is zero while the direction changes.
            set_magnitude(&mut self.pwm, 0.0)?;
            self.forward = None;
            set_pin(&mut self.direction, forward)?;
            self.forward = Some(forward);
        }
        set_pin(&mut self.brake, false)?;
        set_magnitude(&mut self.pwm, duty.abs())
    }

    fn release(&mut self) -> Result<(), BridgeError> {
        let magnitude = set_magnitude(&mut self.pwm, 0.0);
        let brake = set_pin(&mut self.brake, self.release == Release::Brake);
        magnitude.and(brake)
    }
}

/// Two-PWM wiring: one PWM per half-bridge input (IN1 forward, IN2
/// reverse). Forward drives IN1 with the duty and holds IN2 low; reverse
/// the other way round. Released: both low (coast) or both high (brake, on
/// parts whose inputs brake when both are high: DRV8833, DRV8871).
#[derive(Debug)]
pub struct TwoPwm<A, B> {
    forward: A,
    reverse: B,
    release: Release,
}

impl<A: SetDutyCycle, B: SetDutyCycle> TwoPwm<A, B> {
    /// The bridge on its two inputs. Nothing is written until the first
    /// [`Bridge`] call.
    pub const fn new(forward: A, reverse: B, release: Release) -> Self {
        Self {
            forward,
            reverse,
            release,
        }
    }

    /// Gives the outputs back.
    pub fn release_parts(self) -> (A, B) {
        (self.forward, self.reverse)
    }
}

impl<A: SetDutyCycle, B: SetDutyCycle> Bridge for TwoPwm<A, B> {
    fn apply(&mut self, duty: f32) -> Result<(), BridgeError> {
        let duty = if duty.is_nan() { 0.0 } else { duty };
        // The input that goes low is written first.
        if duty >= 0.0 {
            set_magnitude(&mut self.reverse, 0.0)?;
            set_magnitude(&mut self.forward, duty)
        } else {
            set_magnitude(&mut self.forward, 0.0)?;
            set_magnitude(&mut self.reverse, -duty)
        }
    }

    fn release(&mut self) -> Result<(), BridgeError> {
        let level = match self.release {
            Release::Brake => 1.0,
            Release::Coast => 0.0,
        };
        let a = set_magnitude(&mut self.forward, level);
        let b = set_magnitude(&mut self.reverse, level);
        a.and(b)
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use embedded_hal_mock::eh1::MockError;
    use embedded_hal_mock::eh1::digital::{Mock as Pin, State, Transaction as PinT};
    use embedded_hal_mock::eh1::pwm::{Mock as Pwm, Transaction as PwmT};

    #[test]
    fn sign_magnitude_zeroes_the_magnitude_before_it_flips_direction() {
        let mut pwm = Pwm::new(&[
            // First forward command: magnitude 0, pin, magnitude.
            PwmT::max_duty_cycle(1000),
            PwmT::set_duty_cycle(0),
            PwmT::max_duty_cycle(1000),
            PwmT::set_duty_cycle(500),
            // Same direction: the magnitude only.
            PwmT::max_duty_cycle(1000),
            PwmT::set_duty_cycle(250),
            // Reverse: zero first, then the pin, then the magnitude.
            PwmT::max_duty_cycle(1000),
            PwmT::set_duty_cycle(0),
            PwmT::max_duty_cycle(1000),
            PwmT::set_duty_cycle(1000),
        ]);
        let mut dir = Pin::new(&[PinT::set(State::High), PinT::set(State::Low)]);
        let mut bridge = SignMagnitude::new(pwm, dir);
        bridge.apply(0.5).unwrap();
        bridge.apply(0.25).unwrap();
        bridge.apply(-1.5).unwrap(); // clamped
        (pwm, dir, _) = bridge.release_parts();
        pwm.done();
        dir.done();
    }

    #[test]
    fn two_pwm_lowers_one_input_before_raising_the_other_and_brakes_high() {
        let mut fwd = Pwm::new(&[
            PwmT::max_duty_cycle(100),
            PwmT::set_duty_cycle(30),
            PwmT::max_duty_cycle(100),
            PwmT::set_duty_cycle(0),
            PwmT::max_duty_cycle(100),
            PwmT::set_duty_cycle(100),
        ]);
        let mut rev = Pwm::new(&[
            PwmT::max_duty_cycle(100),
            PwmT::set_duty_cycle(0),
            PwmT::max_duty_cycle(100),
            PwmT::set_duty_cycle(70),
            PwmT::max_duty_cycle(100),
            PwmT::set_duty_cycle(100),
        ]);
        let mut bridge = TwoPwm::new(fwd, rev, Release::Brake);
        bridge.apply(0.3).unwrap();
        bridge.apply(-0.7).unwrap();
        bridge.release().unwrap();
        (fwd, rev) = bridge.release_parts();
        fwd.done();
        rev.done();
    }

    #[test]
    fn a_failing_pin_is_reported_with_its_kind() {
        let mut pwm = Pwm::new(&[PwmT::max_duty_cycle(10), PwmT::set_duty_cycle(0)]);
        let mut dir = Pin::new(&[
            PinT::set(State::High).with_error(MockError::Io(std::io::ErrorKind::BrokenPipe))
        ]);
        let mut bridge = SignMagnitude::new(pwm, dir);
        assert_eq!(
            bridge.apply(0.2),
            Err(BridgeError::Pin(digital::ErrorKind::Other))
        );
        (pwm, dir, _) = bridge.release_parts();
        pwm.done();
        dir.done();
    }
}
