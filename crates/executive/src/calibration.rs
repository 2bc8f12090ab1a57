//! The robot's memory: boot from the stored calibration, store once after
//! an identification.
//!
//! ```text
//! boot ──load──▶ valid record ──▶ Supervisor::fixed(stored C_R)   drive without the sonars
//!          └───▶ nothing / error ─▶ Supervisor::identifying         identify along the wall
//!                                       └─ fix ──▶ store once ──▶ next boot: fixed
//! ```
//!
//! A load error or a record that fails its checks boots **uncalibrated**:
//! never a silently wrong `C_R`. A store is attempted once per boot (the
//! medium rate-limits further writes on its own); a failed store keeps the
//! robot running on the identified gains and is reported.
//!
//! # The odometry geometry
//!
//! An identification by the joint estimator
//! (`crosstrack_core::track_geometry`) finds the effective gauge with
//! `C_R`; [`record`] stores both (record version 2), and [`Boot::geometry`]
//! gives them back as the [`Geometry`] the executive's odometry needs:
//! hand it to [`crate::Executive::set_odometry_geometry`] after a boot. (A
//! calibration fixed by the running supervisor is taken up by the
//! executive itself.) A record without a gauge — from earlier firmware
//! (version 1) or from an identifier of `C_R` alone — gives `None`: the
//! odometry keeps the configured nominal gauge and equal radii, as before.
//!
//! ```
//! use crosstrack_core::cross_coupling::Compensation;
//! use crosstrack_core::orientation_model::{Calibration, OrientationModel};
//! use crosstrack_core::track_geometry::Geometry;
//! use crosstrack_executive::calibration::{self, Boot};
//! use crosstrack_hal::calibration::CalibrationRecord;
//!
//! let identified = Calibration {
//!     compensation: Compensation::new(1.0, 1.003)?,
//!     rho: 1.0 / 1.003,
//!     c_r_std: Some(2e-4),
//!     b_p: 1.5e-3,
//!     in_force: Compensation::UNITY,
//!     gauge_mm: Some(663.3),
//!     gauge_std_mm: Some(1.1),
//! };
//! let model = OrientationModel::default();
//! let record = calibration::record(&identified, &model, (0.1, 0.1));
//! assert_eq!(record.gauge_mm, Some(663.3));
//! // What a reboot finds on the medium.
//! let boot = Boot::Calibrated {
//!     record,
//!     compensation: Compensation::new(record.c_l, record.c_r)?,
//! };
//! assert_eq!(boot.geometry(), Some(Geometry { c_r: 1.003, gauge_mm: 663.3 }));
//! // Without a gauge (version 1, or the MRAC): the nominal odometry stays.
//! let bare = Boot::Calibrated {
//!     record: CalibrationRecord { gauge_mm: None, gauge_std_mm: None, ..record },
//!     compensation: Compensation::new(1.0, 1.003)?,
//! };
//! assert_eq!(bare.geometry(), None);
//! # Ok::<(), crosstrack_core::Error>(())
//! ```

use crosstrack_core::cross_coupling::Compensation;
use crosstrack_core::orientation_model::{Calibration, OrientationModel};
use crosstrack_core::track_geometry::Geometry;
use crosstrack_hal::calibration::{self, CalibrationRecord, CalibrationStore, Plausibility};

/// What a robot boots into.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Boot {
    /// A valid record: drive with its gains.
    Calibrated {
        /// The record loaded.
        record: CalibrationRecord,
        /// Its compensation gains.
        compensation: Compensation,
    },
    /// Nothing usable: identify first.
    Uncalibrated(Uncalibrated),
}

/// Why a robot boots uncalibrated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Uncalibrated {
    /// The medium holds no valid record.
    Empty,
    /// The medium could not be read (its error kind).
    Unreadable(calibration::ErrorKind),
    /// A record was loaded but fails the plausibility checks, or its gains
    /// are not a valid compensation (the field).
    Implausible(&'static str),
}

impl Boot {
    /// The compensation to drive with, if calibrated.
    #[must_use]
    pub const fn compensation(&self) -> Option<Compensation> {
        match self {
            Self::Calibrated { compensation, .. } => Some(*compensation),
            Self::Uncalibrated(_) => None,
        }
    }

    /// The odometry geometry of the record booted from: its radius ratio
    /// `C_R/C_L` (dimensionless) and identified gauge (mm); `None` when
    /// uncalibrated or when the record has no gauge (version 1, or `C_R`
    /// identified alone): the nominal geometry stands.
    #[must_use]
    pub fn geometry(&self) -> Option<Geometry> {
        match self {
            Self::Calibrated {
                record,
                compensation,
            } => record.gauge_mm.map(|gauge_mm| Geometry {
                c_r: compensation.ratio(),
                gauge_mm,
            }),
            Self::Uncalibrated(_) => None,
        }
    }
}

/// The odometry geometry `calibration` identified: its radius ratio
/// `C_R/C_L` (dimensionless) and effective gauge (mm), when it has a gauge
/// (the joint estimator's); `None` when only `B_p` was identified.
#[must_use]
pub fn geometry(calibration: &Calibration) -> Option<Geometry> {
    calibration.gauge_mm.map(|gauge_mm| Geometry {
        c_r: calibration.compensation.ratio(),
        gauge_mm,
    })
}

/// Loads the calibration from `store` and checks it against `limits`.
pub fn boot<C: CalibrationStore>(store: &mut C, limits: &Plausibility) -> Boot {
    let record = match store.load() {
        Ok(Some(r)) => r,
        Ok(None) => return Boot::Uncalibrated(Uncalibrated::Empty),
        Err(e) => {
            return Boot::Uncalibrated(Uncalibrated::Unreadable(calibration::Error::kind(&e)));
        }
    };
    // The store checked it already; check again against this robot's
    // limits, which may be tighter than the store's.
    if let Err(e) = record.check(limits) {
        let field = match e {
            calibration::DecodeError::Implausible(field) => field,
            _ => "record",
        };
        return Boot::Uncalibrated(Uncalibrated::Implausible(field));
    }
    match Compensation::new(record.c_l, record.c_r) {
        Ok(compensation) => Boot::Calibrated {
            record,
            compensation,
        },
        Err(_) => Boot::Uncalibrated(Uncalibrated::Implausible("c_r")),
    }
}

/// The record of an identified `calibration` (its gains, `C_R`'s spread, and
/// its gauge and the gauge's spread when it identified them) with the
/// controller's drive model (`K_L`, `K_R`) and the drive-loop time
/// constants `tau_s`, s. Generation 0 (the store assigns it).
#[must_use]
pub fn record(
    calibration: &Calibration,
    model: &OrientationModel,
    tau_s: (f32, f32),
) -> CalibrationRecord {
    CalibrationRecord {
        generation: 0,
        c_l: calibration.compensation.c_l(),
        c_r: calibration.c_r(),
        c_r_std: calibration.c_r_std,
        k_l: model.k_l,
        k_r: model.k_r,
        tau_l_s: tau_s.0,
        tau_r_s: tau_s.1,
        gauge_mm: calibration.gauge_mm,
        gauge_std_mm: calibration.gauge_std_mm,
    }
}

/// The largest spread of `C_R` (its standard deviation, as the identifier
/// estimates it) a calibration may have to become the robot's memory: four
/// times the supervisor's default convergence tolerance of 5·10⁻⁴.
pub const STORE_MAX_C_R_STD: f32 = 2e-3;

/// Whether `calibration` is good enough to store: it carries a spread
/// estimate, and the spread is at most `max_std`. An identification that
/// saw too little data (no spread yet, or a wide one) may still drive the
/// current mission, but is never written over the robot's memory.
#[must_use]
pub fn worth_storing(calibration: &Calibration, max_std: f32) -> bool {
    calibration
        .c_r_std
        .is_some_and(|s| s.is_finite() && s <= max_std)
}

/// Stores at most once per boot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct StoreOnce {
    done: bool,
}

impl StoreOnce {
    /// Nothing stored yet this boot.
    #[must_use]
    pub const fn new() -> Self {
        Self { done: false }
    }

    /// Stores `record` unless this boot already tried; `Ok(true)` when it
    /// was handed to the store now.
    ///
    /// # Errors
    /// The store's error (the attempt counts: it is not retried).
    pub fn store<C: CalibrationStore>(
        &mut self,
        store: &mut C,
        record: &CalibrationRecord,
    ) -> Result<bool, C::Error> {
        if self.done {
            return Ok(false);
        }
        self.done = true;
        store.store(record).map(|()| true)
    }

    /// Whether this boot has tried.
    #[must_use]
    pub const fn done(&self) -> bool {
        self.done
    }
}
