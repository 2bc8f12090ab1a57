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

pub mod emulator;
pub mod heading;
pub mod lsm6dso;

pub use heading::{GapError, Gyro, GyroConfig, GyroHeading};
pub use lsm6dso::{Address, Config, DataRate, FullScale, Lsm6dso, YawAxis};
