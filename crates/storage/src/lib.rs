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

pub mod mock;
pub mod nor_flash;
mod store;

pub use store::{
    Config, ConfigError, MAX_WORD_SIZE, Rejected, Slot, StoreError, StoreOutcome, Stored,
    TwoSlotStore,
};

// Re-exported so that callers need not depend on the hal and core crates for
// the types of the store's signatures.
pub use crosstrack_core::time::{Duration, Instant};
pub use crosstrack_hal::calibration::{
    CalibrationRecord, CalibrationStore, DecodeError, Plausibility,
};
pub use crosstrack_hal::flash::Flash;
