//! The default scenario, as the host runner builds it
//! (`crosstrack_sim::scenario::Scenario::default()` and
//! `crosstrack_sim::runner`), without the `std`-only scenario code.
//!
//! The firmware binary checks at run time that what it can compare with the
//! plant's own configuration (the orientation model, the sonar estimator)
//! agrees with it.

use crosstrack_core::Error;
use crosstrack_core::command_limits::CommandLimits;
use crosstrack_core::cross_coupling::{Compensation, CrossCoupledPi, CrossCouplingConfig};
use crosstrack_core::mrac::{Mrac, MracConfig};
use crosstrack_core::orientation_model::OrientationModel;
use crosstrack_core::supervisor::{CrRange, ModelInput, Supervisor, SupervisorConfig};
use crosstrack_core::time::Duration;
use crosstrack_executive::ExecutiveConfig;
use crosstrack_sonar::{Mounting, SonarConfig, WallSide};

use crate::metering::Metered;

/// The identifier the firmware runs (see `docs/firmware.md` for the choice).
pub type Id = Metered<Mrac>;

/// Seed of the identification phase (`seed = 1`).
pub const SEED: u64 = 1;

/// The control period (`controller.period_ms = 30`).
pub const CONTROL_PERIOD: Duration = Duration::from_millis(30);

/// `[identify]`: 60 s, each track at 20 + 5·sin(2πt/16 s) mm/s.
pub const IDENTIFY_DURATION_S: f32 = 60.0;
/// Mean track command of the identification run, mm/s.
pub const IDENTIFY_BASE_MM_S: f32 = 20.0;
/// Amplitude of its sinusoid, mm/s.
pub const IDENTIFY_AMPLITUDE_MM_S: f32 = 5.0;
/// Period of its sinusoid, s.
pub const IDENTIFY_PERIOD_S: f32 = 16.0;

/// `[drive]`: 4 m at 100 mm/s, ramps at 200 mm/s².
pub const DRIVE_DISTANCE_MM: f32 = 4000.0;
/// Cruise speed, mm/s.
pub const DRIVE_SPEED_MM_S: f32 = 100.0;
/// Acceleration of the command ramps, mm/s².
pub const DRIVE_ACCEL_MM_S2: f32 = 200.0;

/// What the controller believes about the robot: the paper's drive gains,
/// the nominal radius and the nominal gauge (the runner's
/// `controller_model` of the default scenario).
pub const MODEL: OrientationModel = OrientationModel::PAPER;

/// The seed of straight run `run` (`crosstrack_sim::runner::run_seed`).
#[must_use]
pub const fn run_seed(seed: u64, run: u32) -> u64 {
    seed.wrapping_add(
        (run as u64)
            .wrapping_add(1)
            .wrapping_mul(0x9E37_79B9_7F4A_7C15),
    )
}

/// `Scenario::supervisor_config()` of the paper's scenario
/// (`examples/scenarios/paper.toml`, the MRAC and its tolerance rule): the library's
/// defaults, except that the runner ends identification itself
/// (`refine_for: None`) and clamps `dt` to three periods.
#[must_use]
pub fn supervisor_config() -> SupervisorConfig {
    let d = SupervisorConfig::default();
    SupervisorConfig {
        control_period: CONTROL_PERIOD,
        max_control_step: CONTROL_PERIOD.saturating_mul(3),
        c_r_tolerance: d.c_r_tolerance,
        min_identification: d.min_identification,
        refine_for: None,
        model_input: ModelInput::Measured,
        c_r_range: CrRange { min: 0.9, max: 1.1 },
        ..d
    }
}

/// The command shaper's limits (the runner's): commands up to 600 mm/s
/// with 200 mm/s² ramps, the library's timeout.
#[must_use]
pub fn command_limits() -> CommandLimits {
    CommandLimits {
        max_speed_mm_s: CrossCouplingConfig::default().command_limit_mm_s,
        max_accel_mm_s2: DRIVE_ACCEL_MM_S2,
        ..CommandLimits::default()
    }
}

/// The executive's schedule and limits (the runner's
/// `executive_with_gauge`, through the same
/// `crosstrack_sim::start::executive_config`): 30 ms, the nominal gauge,
/// the [`command_limits`].
#[must_use]
pub fn executive_config() -> ExecutiveConfig {
    let limits = command_limits();
    crosstrack_sim::start::executive_config(
        CONTROL_PERIOD,
        MODEL.gauge_mm,
        limits.max_speed_mm_s,
        limits.max_accel_mm_s2,
    )
}

/// The twin-sonar estimator's configuration for the simulated sonars
/// (`crosstrack_sim::devices::sonar_estimator` of the default plant with
/// the default `[controller] sonar_range_std_mm`): the paper's 840 mm pair
/// on the left, faces 362 mm from the centre line, 450–2000 mm, and the
/// sensor's published range noise (`SonarConfig::default()`'s, 0.1° of
/// heading), not the plant's.
#[must_use]
pub fn sonar_config() -> SonarConfig {
    let baseline_mm = 840.0;
    SonarConfig {
        mounting: Mounting {
            baseline_mm,
            wall_side: WallSide::Left,
            lateral_offset_mm: 362.0,
            longitudinal_offset_mm: 0.0,
        },
        min_range_mm: 450.0,
        max_range_mm: 2000.0,
        ..SonarConfig::default()
    }
}

/// The hybrid supervisor of the runner: identifying (`fixed: None`) or fixed
/// on stored gains, over the default cross-coupled loop and the MRAC.
///
/// # Errors
/// The core's, for a configuration it refuses (or gains outside `c_r_range`).
pub fn supervisor(fixed: Option<Compensation>) -> Result<Supervisor<Id>, Error> {
    let coupling = CrossCoupledPi::new(CrossCouplingConfig::default(), Compensation::UNITY)?;
    let id = Metered::new(Mrac::new(MracConfig::default())?);
    match fixed {
        None => Supervisor::identifying(supervisor_config(), MODEL, coupling, id),
        Some(c) => Supervisor::fixed(supervisor_config(), MODEL, coupling, id, c),
    }
}
