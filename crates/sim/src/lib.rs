#![doc = include_str!("../README.md")]
#![cfg_attr(not(feature = "std"), no_std)]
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

#[cfg(feature = "std")]
mod bridged;
#[cfg(feature = "std")]
pub mod budget;
pub mod devices;
pub mod emulation;
#[cfg(feature = "std")]
pub mod experiments;
#[cfg(feature = "std")]
pub mod knowledge;
#[cfg(feature = "std")]
pub mod memory;
#[cfg(feature = "std")]
pub mod metrics;
pub mod plant;
pub mod pwm;
pub mod register;
#[cfg(feature = "std")]
pub mod runner;
#[cfg(feature = "std")]
pub mod scenario;
#[cfg(feature = "std")]
pub mod soak;
pub mod start;
