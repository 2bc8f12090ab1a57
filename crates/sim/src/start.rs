//! How a run's executive is built and started: shared by the host runner
//! ([`crate::runner`], every stack level) and the `no_std` firmware example,
//! so that both run the same computation.
//!
//! The devices are wrapped in the fault injectors (with no faults they pass
//! every value through unchanged), the executive is built over them, the
//! devices run for [`START_UP`] and only then does the executive start
//! them; the first control tick is at that instant, and the run's clock
//! ([`crosstrack_faults::Schedule`]) starts there.

use crosstrack_core::command_limits::CommandLimits;
use crosstrack_core::identifier::Identifier;
use crosstrack_core::time::Duration;
use crosstrack_core::tracks::Tracks;
use crosstrack_executive::{Control, ExecError, Executive, ExecutiveConfig};
use crosstrack_faults::{DriveFaults, FaultyDrive, FaultySonar, SonarFaults};
use crosstrack_hal::orientation::{HeadingSensor, NoHeading, OrientationSensor};
use crosstrack_hal::track_drive::TrackDrive;
use crosstrack_sonar::TwinSonar;

/// How long the devices run before the executive programs them: the
/// register-level chips must run a sample with their reset timer first (an
/// emulator records a mode entered before any time passed). Every stack
/// level waits alike, so that they all tick at the same instants.
pub const START_UP: Duration = Duration::from_millis(1);

/// The executive over a run's devices, behind the fault injectors (the
/// heading sensor `H`, if any, is not faulted).
pub type FaultedExecutive<D, S, I, H = NoHeading> =
    Executive<FaultyDrive<D>, FaultyDrive<D>, FaultySonar<S>, I, H>;

/// The faults injected into a run's devices (default: none).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DeviceFaults {
    /// Both track drives'.
    pub drive: DriveFaults,
    /// The sonar pair's.
    pub sonar: SonarFaults,
}

/// The executive's configuration of a run: `control_period`, odometry on
/// `gauge_mm`, commands up to `max_speed_mm_s` ramped at `max_accel_mm_s2`,
/// the library's defaults otherwise (the degraded-mode policy included).
#[must_use]
pub fn executive_config(
    control_period: Duration,
    gauge_mm: f32,
    max_speed_mm_s: f32,
    max_accel_mm_s2: f32,
) -> ExecutiveConfig {
    ExecutiveConfig {
        control_period,
        gauge_mm,
        limits: CommandLimits {
            max_speed_mm_s,
            max_accel_mm_s2,
            ..CommandLimits::default()
        },
        ..ExecutiveConfig::default()
    }
}

/// Builds the executive over `drives` and `sonar` behind the fault
/// injectors (`faults`; the sonar's drawn from `seed`, the left and right
/// drives' from `seed + 1` and `seed + 2`), lets the devices run for
/// [`START_UP`] (`advance(START_UP)` must advance the simulation that much)
/// and starts it. The first tick is due at the instant reached.
///
/// # Errors
/// `E` from `advance`, or from the executive's [`ExecError`].
#[allow(clippy::too_many_arguments)]
pub fn executive<D, S, I, E>(
    config: ExecutiveConfig,
    drives: Tracks<D>,
    sonar: S,
    faults: DeviceFaults,
    seed: u64,
    estimator: TwinSonar,
    control: Control<I>,
    advance: impl FnOnce(Duration) -> Result<(), E>,
) -> Result<FaultedExecutive<D, S, I>, E>
where
    D: TrackDrive,
    S: OrientationSensor,
    I: Identifier,
    E: From<ExecError>,
{
    executive_with_heading(
        config, drives, sonar, NoHeading, faults, seed, estimator, control, advance,
    )
}

/// [`executive`] with a heading sensor beside the sonars (an IMU).
///
/// # Errors
/// As [`executive`].
#[allow(clippy::too_many_arguments)]
pub fn executive_with_heading<D, S, I, H, E>(
    config: ExecutiveConfig,
    drives: Tracks<D>,
    sonar: S,
    heading: H,
    faults: DeviceFaults,
    seed: u64,
    estimator: TwinSonar,
    control: Control<I>,
    advance: impl FnOnce(Duration) -> Result<(), E>,
) -> Result<FaultedExecutive<D, S, I, H>, E>
where
    D: TrackDrive,
    S: OrientationSensor,
    I: Identifier,
    H: HeadingSensor,
    E: From<ExecError>,
{
    let mut exec = Executive::with_heading(
        config,
        FaultyDrive::new(drives.left, faults.drive, seed.wrapping_add(1)),
        FaultyDrive::new(drives.right, faults.drive, seed.wrapping_add(2)),
        FaultySonar::new(sonar, faults.sonar, seed),
        estimator,
        heading,
        control,
    )?;
    advance(START_UP)?;
    exec.start()?;
    Ok(exec)
}
