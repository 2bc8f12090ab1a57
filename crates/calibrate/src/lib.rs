#![doc = include_str!("../README.md")]

pub mod calibration;
pub mod clean;
pub mod closure;
pub mod csv_log;
pub mod error;
pub mod evaluation;
pub mod log;
pub mod optiodom;
pub mod published;

pub use calibration::{Calibration, Config, calibrate};
pub use error::{Error, Result};
pub use log::{Log, Robot, Run, Sample};
