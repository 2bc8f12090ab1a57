//! Devices shared by the executive's tests.

#![allow(unreachable_pub)]

use crosstrack_hal::orientation::{self, OrientationSensor, Ping};

/// No sonar: never a ping (the independent loops, and an identification
/// on a heading sensor, do not need one).
pub struct Silent;

impl orientation::ErrorType for Silent {
    type Error = orientation::ErrorKind;
}

impl OrientationSensor for Silent {
    fn poll(&mut self) -> Result<Option<Ping>, orientation::ErrorKind> {
        Ok(None)
    }
    fn baseline_mm(&self) -> f32 {
        840.0
    }
}
