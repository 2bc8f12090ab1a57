#![doc = include_str!("../README.md")]
#![no_std]
// The panic-free contract of the no_std crates, for everything but tests
// (Cargo's `[workspace.lints]` cannot add lints for a subset of members).
#![cfg_attr(
    not(test),
    deny(
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::panic,
        clippy::unreachable,
        clippy::todo,
        clippy::unimplemented,
        clippy::indexing_slicing,
        clippy::arithmetic_side_effects
    )
)]

pub mod bridge;
pub mod config;
pub mod drive;
pub mod velocity;

pub use bridge::{Bridge, BridgeError, Release, SignMagnitude, TwoPwm};
pub use config::{DriveConfig, StallConfig};
pub use drive::{Error, Fault, PwmDrive, Sample};
pub use velocity::{CurrentLimit, PiGains};
