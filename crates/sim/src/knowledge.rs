//! What the controller knows about the robot, and how it comes to know it.
//!
//! By default the controller knows what a user knows, never the plant's
//! truth:
//!
//! * the **nominal** sprocket radius (`plant.nominal_radius_mm`), not the
//!   true `r_L`, `r_R`;
//! * the **nominal** gauge, the measured distance between the track centre
//!   lines (`controller.gauge_mm`, else `plant.gauge_mm`), not the effective
//!   `χ·b` of skid steering;
//! * drive-loop gains `K_L`, `K_R` and time constants `τ_L`, `τ_R`
//!   **fitted** by least squares (`crosstrack_core::drive_fit`) on a short
//!   excitation run of the robot before anything else, not the plant's own;
//! * the sonars' **published** range noise (`[controller]
//!   sonar_range_std_mm`, default the sensor's 1.037 mm: 0.1° over the
//!   840 mm pair), not the plant's `sonar.noise_deg`: the twin-sonar
//!   estimator reports each heading's std from it
//!   (`crate::devices::sonar_estimator`);
//! * the heading's random-walk level and the white noise's true scale are
//!   **learnt** from the headings by the joint estimator
//!   (`crosstrack_core::track_geometry`: the walk by multiple models, the
//!   noise from the innovations), never copied from the plant.
//!
//! `[controller] drive_gains = "plant"` hands the controller the plant's
//! `K` and `τ` instead, `[controller] gauge_mm` any gauge, and
//! `[identify] walk_rad2_per_mm` a known walk level (the experiments that
//! isolate one error source use them to give the truth). The paper's
//! identifiers of `B_p` take the heading noise as configured
//! (`[identify] rls_heading_diffusion`).
//!
//! # The excitation run
//!
//! A separate mission of the same robot (its own plant, seeded with
//! [`excitation_seed`], on the scenario's stack and with its `[faults]`):
//! from rest, both tracks are commanded the steps of [`EXCITATION`] (mm/s,
//! each held [`STEP_HOLD`], 8 s in all) through the independent loops with
//! `K_p = 0` (the commands go to the drive loops unchanged), ramped at
//! [`EXCITATION_ACCEL_MM_S2`] so that each step is reached within about one
//! control period. Every control period records the command written and
//! the encoder speed measured (mm/s at the nominal radius, divided by it to
//! rad/s); each track's record is fitted on its own.
//!
//! What the fit returns is what a user's fit would: on the paper's robot
//! `K_L`, `K_R` 0.4 % and 0.5 % high (within one of the fit's own standard
//! errors, about 0.65 %; `κ` 0.09 % high) and the time constants read long,
//! 0.126 s for 0.100 s (0.21 s at register level): the encoder speed is a
//! mean over the control period, which a first-order model without delay
//! reads as a slower loop, and the loops also accelerate the robot's mass.
//! `C_R` identified from measured speeds does not depend on `K` to first
//! order (`κ` cancels between the model input and Eq. 8); from the commands
//! (`[identify] model_input = "reference"`) it moves by the error in `K_R`.

use crosstrack_core::drive_fit::{self, DriveLoopFit, DriveSample};
use crosstrack_core::independent::{IndependentConfig, IndependentP};
use crosstrack_core::orientation_model::OrientationModel;
use crosstrack_core::time::Duration;
use crosstrack_core::tracks::Tracks;
use crosstrack_executive::Control;

use crate::runner::{Clock, RunError, Stack};
use crate::scenario::{DriveGains, Scenario, ScenarioError};

/// The excitation's command levels, mm/s, both tracks alike, each held for
/// [`STEP_HOLD`]: steps up from rest, between levels and back to rest.
pub const EXCITATION: [f32; 8] = [150.0, 0.0, 100.0, 0.0, 150.0, 50.0, 150.0, 0.0];

/// How long each level of [`EXCITATION`] is held: ten drive-loop time
/// constants of the paper's assumed 0.1 s.
pub const STEP_HOLD: Duration = Duration::from_millis(1000);

/// The command ramp of the excitation run, mm/s²: 150 mm/s in 30 ms.
pub const EXCITATION_ACCEL_MM_S2: f32 = 5000.0;

/// What the controller believes about the robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Knowledge {
    /// Drive gains, nominal radius and gauge, as the orientation model and
    /// odometry use them.
    pub model: OrientationModel,
    /// Drive-loop time constants `(τ_L, τ_R)`, s (stored with a
    /// calibration).
    pub tau_s: (f32, f32),
    /// The drive-loop fits, when the gains were fitted.
    pub fit: Option<Tracks<DriveLoopFit>>,
}

impl Knowledge {
    /// The plant's own drive gains and time constants
    /// (`[controller] drive_gains = "plant"`), with the nominal radius and
    /// the controller's gauge.
    ///
    /// # Errors
    /// [`ScenarioError::Invalid`] for a bad `[plant]` or `controller.gauge_mm`.
    pub fn plant(s: &Scenario) -> Result<Self, ScenarioError> {
        let plant = s.plant_config()?;
        Ok(Self {
            model: OrientationModel {
                k_l: plant.drive.left.k_rad_s_per_mm_s,
                k_r: plant.drive.right.k_rad_s_per_mm_s,
                nominal_radius_mm: plant.nominal_radius_mm,
                gauge_mm: s.controller_gauge_mm()?,
            },
            tau_s: (plant.drive.left.tau_s, plant.drive.right.tau_s),
            fit: None,
        })
    }

    /// The gains and time constants of `fit`, with the nominal radius and
    /// the controller's gauge.
    ///
    /// # Errors
    /// [`RunError::DriveFit`] when the fitted model is not usable (a gain
    /// that is not positive); [`ScenarioError`] for a bad scenario.
    pub fn fitted(s: &Scenario, fit: Tracks<DriveLoopFit>) -> Result<Self, RunError> {
        let knowledge = Self {
            model: OrientationModel {
                k_l: fit.left.gain_rad_s_per_mm_s,
                k_r: fit.right.gain_rad_s_per_mm_s,
                nominal_radius_mm: s.plant_config()?.nominal_radius_mm,
                gauge_mm: s.controller_gauge_mm()?,
            },
            tau_s: (fit.left.time_constant_s, fit.right.time_constant_s),
            fit: Some(fit),
        };
        knowledge.model.validate().map_err(|e| {
            RunError::DriveFit(format!("the fitted drive loops are not usable: {e}"))
        })?;
        Ok(knowledge)
    }

    /// `"fitted"` or `"plant"`: where the drive gains came from.
    #[must_use]
    pub const fn source(&self) -> &'static str {
        if self.fit.is_some() {
            "fitted"
        } else {
            "plant"
        }
    }
}

/// The seed of the excitation run's plant.
#[must_use]
pub fn excitation_seed(seed: u64) -> u64 {
    crate::runner::run_seed(seed ^ 0x4B46_4954, 0)
}

/// Whether the controller's drive gains come from an excitation run.
///
/// # Errors
/// [`ScenarioError::Invalid`] for an unknown `controller.drive_gains`.
pub fn needs_excitation(s: &Scenario) -> Result<bool, ScenarioError> {
    Ok(s.drive_gains()? == DriveGains::Fitted)
}

/// Runs the excitation on `stack` (a fresh robot at rest) and fits both
/// drive loops.
///
/// # Errors
/// [`RunError::DriveFit`] naming the track whose fit was refused, and why;
/// [`RunError`] for a failed simulation.
pub(crate) fn excite<S: Stack>(s: &Scenario, stack: &S) -> Result<Tracks<DriveLoopFit>, RunError> {
    let seed = excitation_seed(s.seed);
    let loops = IndependentP::new(IndependentConfig {
        kp: 0.0,
        ..s.independent_config()?
    })
    .map_err(|e| RunError::DriveFit(e.to_string()))?;
    let mut exec = crate::runner::executive_with(
        s,
        stack,
        Control::Independent(loops),
        s.controller_gauge_mm()?,
        EXCITATION_ACCEL_MM_S2,
        seed,
    )?;
    let mut clock = Clock::start(s, seed, stack.truth()?.at)?;
    let start = clock.now;
    let radius = s.plant_config()?.nominal_radius_mm;
    let (mut left, mut right) = (Vec::new(), Vec::new());
    let hold = STEP_HOLD.as_micros();
    loop {
        let since = clock.now.saturating_duration_since(start).as_micros();
        let step = since
            .checked_div(hold)
            .and_then(|i| usize::try_from(i).ok())
            .unwrap_or(usize::MAX);
        let Some(&level) = EXCITATION.get(step) else {
            break;
        };
        exec.set_target(clock.now, Tracks::both(level))?;
        let report = exec.tick(clock.now)?;
        let (u, v) = (report.command_mm_s, report.measured_mm_s);
        left.push(DriveSample::new(u.left, v.left / radius));
        right.push(DriveSample::new(u.right, v.right / radius));
        clock.advance(stack)?;
    }
    let _ = exec.stop();
    let period = s.supervisor_config()?.control_period;
    let fit = |samples: &[DriveSample], side: &str| {
        drive_fit::fit(samples, period)
            .map_err(|e| RunError::DriveFit(format!("the {side} drive loop: {e}")))
    };
    Ok(Tracks::new(fit(&left, "left")?, fit(&right, "right")?))
}
