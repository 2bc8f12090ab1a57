//! What the stack tests share.

// Each test binary compiles this module and uses some of it.
#![allow(dead_code)]

use crosstrack_sim::plant::{LoadConfig, PlantConfig};

/// The default plant without the random load (a deterministic response).
pub(crate) fn quiet() -> PlantConfig {
    PlantConfig {
        load: LoadConfig {
            random_std_n: 0.0,
            ..LoadConfig::default()
        },
        ..PlantConfig::default()
    }
}

/// Initialises both drives and puts them in proportional velocity mode.
pub(crate) fn proportional_velocity<D: crosstrack_hal::track_drive::TrackDrive>(
    drives: crosstrack_core::tracks::Tracks<D>,
) where
    D::Error: core::fmt::Debug,
{
    for mut d in [drives.left, drives.right] {
        d.initialise().unwrap();
        d.set_mode(crosstrack_hal::track_drive::Mode::ProportionalVelocity)
            .unwrap();
    }
}
