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

pub mod command_limits;
pub mod cross_coupling;
pub mod dead_reckoning;
pub mod degraded;
pub mod drive_fit;
pub mod error;
pub mod identifier;
pub mod independent;
pub mod motion_error;
pub mod mrac;
mod num;
pub mod orientation_model;
pub mod out_and_back;
pub mod rand;
pub mod rls;
pub mod supervisor;
pub mod time;
pub mod track_geometry;
pub mod tracks;
pub mod twist;
pub mod wall_check;

pub use error::{Error, Result};
