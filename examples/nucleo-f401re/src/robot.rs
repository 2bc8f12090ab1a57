//! The robot this image drives: placeholders for the simulated ANDROS's
//! pwm-level stack (its bare motors, encoders, sonar mounting and the
//! paper's controller), so that what runs here is what
//! `[stack] level = "pwm"` simulates. A real robot replaces these numbers
//! with its own (`docs/hardware.md`, "Building it today").

use crosstrack_core::Error;
use crosstrack_core::command_limits::CommandLimits;
use crosstrack_core::cross_coupling::{Compensation, CrossCoupledPi, CrossCouplingConfig};
use crosstrack_core::mrac::{Mrac, MracConfig};
use crosstrack_core::orientation_model::OrientationModel;
use crosstrack_core::supervisor::{Supervisor, SupervisorConfig};
use crosstrack_core::time::Duration;
use crosstrack_executive::{ExecutiveConfig, HeadingSource};
use crosstrack_imu::GyroConfig;
use crosstrack_pwm_drive::{DriveConfig, PiGains};
use crosstrack_rangefinder::TwinConfig;
use crosstrack_sonar::{Mounting, SonarConfig};

/// The control period.
pub const CONTROL_PERIOD: Duration = Duration::from_millis(30);
/// The drive loops' sample period.
pub const DRIVE_PERIOD: Duration = Duration::from_millis(1);
/// Drive samples per control period.
pub const SAMPLES_PER_TICK: u32 = 30;
/// Drive samples between two gyro and rangefinder services (5 ms: every
/// 208 Hz gyro sample is read within a period).
pub const SAMPLES_PER_SERVICE: u32 = 5;

/// What the controller believes: the paper's drive-loop gains, nominal
/// radius and gauge.
pub const MODEL: OrientationModel = OrientationModel::PAPER;

/// Bare motor: track speed at full duty, mm/s, and mechanical time
/// constant, s (the simulated ANDROS's; fit your own with
/// `crosstrack_core::drive_fit` on a duty record).
const FULL_DUTY_MM_S: f32 = 546.0;
const MOTOR_TAU_S: f32 = 1.0;

/// One drive's configuration: 1 ms, the paper's loop (DC gain `K·r`, time
/// constant 0.1 s) closed around the motor.
pub fn drive(k_rad_s_per_mm_s: f32) -> Result<DriveConfig, Error> {
    let gains = PiGains::for_first_order_motor(FULL_DUTY_MM_S, MOTOR_TAU_S, 0.1)
        .ok_or(Error::InvalidParameter("drive gains"))?;
    let config = DriveConfig {
        sample_period: DRIVE_PERIOD,
        command_scale: k_rad_s_per_mm_s * MODEL.nominal_radius_mm,
        gains,
        ..DriveConfig::default()
    };
    config.validate().map_err(Error::InvalidParameter)?;
    Ok(config)
}

/// The executive: 30 ms, the nominal gauge, 600 mm/s and 200 mm/s², the
/// identifier on the sonars' wall heading (`HeadingSource::Sensor` to
/// identify from the IMU instead).
pub fn executive() -> ExecutiveConfig {
    ExecutiveConfig {
        control_period: CONTROL_PERIOD,
        gauge_mm: MODEL.gauge_mm,
        limits: CommandLimits {
            max_speed_mm_s: CrossCouplingConfig::default().command_limit_mm_s,
            max_accel_mm_s2: 200.0,
            ..CommandLimits::default()
        },
        identify_with: HeadingSource::Sonar,
        ..ExecutiveConfig::default()
    }
}

/// The two SRF02s, 840 mm apart on the left side, as the paper's sonars.
pub fn sonar() -> SonarConfig {
    SonarConfig {
        mounting: Mounting::PAPER,
        min_range_mm: 150.0,
        max_range_mm: 2000.0,
        // An SRF02's repeatability on a flat wall, about 3 mm (an
        // assumption: Devantech gives a resolution, not a noise).
        range_std_mm: 3.0,
        ..SonarConfig::default()
    }
}

/// The pair's schedule (an SRF02 ranges in 65 ms).
pub fn rangefinders() -> TwinConfig {
    TwinConfig {
        baseline_mm: Mounting::PAPER.baseline_mm,
        ..TwinConfig::default()
    }
}

/// The LSM6DSO's error figures (the heading's defaults: the datasheet's).
pub fn gyro() -> GyroConfig {
    GyroConfig::default()
}

/// The hybrid supervisor, identifying, over the paper's loop and the MRAC.
pub fn supervisor() -> Result<Supervisor<Mrac>, Error> {
    let coupling = CrossCoupledPi::new(CrossCouplingConfig::default(), Compensation::UNITY)?;
    Supervisor::identifying(
        SupervisorConfig {
            control_period: CONTROL_PERIOD,
            max_control_step: CONTROL_PERIOD.saturating_mul(3),
            ..SupervisorConfig::default()
        },
        MODEL,
        coupling,
        Mrac::new(MracConfig::default())?,
    )
}
