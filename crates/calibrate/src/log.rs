//! What a calibration reads: the robot's nominal geometry and its runs, one
//! sample per encoder reading.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// The nominal geometry of a differential or skid-steer robot, as its
/// drawings or its configuration give it (the starting point, not a
/// measurement).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Robot {
    /// Encoder ticks per wheel (or sprocket) revolution, after decoding and
    /// gearing, `> 0`.
    pub ticks_per_rev: f64,
    /// Nominal left wheel diameter `D_L`, mm, `> 0`.
    pub diameter_left_mm: f64,
    /// Nominal right wheel diameter `D_R`, mm, `> 0`.
    pub diameter_right_mm: f64,
    /// Nominal gauge `b` (distance between the wheel or track centre lines),
    /// mm, `> 0`.
    pub gauge_mm: f64,
}

impl Robot {
    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::Robot`] naming the field that is not a positive finite number.
    pub fn validate(&self) -> Result<()> {
        for (v, name) in [
            (self.ticks_per_rev, "ticks_per_rev"),
            (self.diameter_left_mm, "diameter_left_mm"),
            (self.diameter_right_mm, "diameter_right_mm"),
            (self.gauge_mm, "gauge_mm"),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::Robot(format!(
                    "`{name}` = {v}: must be a positive finite number"
                )));
            }
        }
        Ok(())
    }

    /// Track distances (mm, at the nominal diameters) of tick increments.
    #[must_use]
    pub fn distances_mm(&self, ticks_left: f64, ticks_right: f64) -> [f64; 2] {
        let k = std::f64::consts::PI / self.ticks_per_rev;
        [
            k * self.diameter_left_mm * ticks_left,
            k * self.diameter_right_mm * ticks_right,
        ]
    }

    /// The mean nominal diameter, mm.
    #[must_use]
    pub fn mean_diameter_mm(&self) -> f64 {
        0.5 * (self.diameter_left_mm + self.diameter_right_mm)
    }
}

/// One encoder reading and what was known of the pose at that instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Time, s (increasing within a run).
    pub t_s: f64,
    /// Left encoder ticks since the previous sample (0 for the first).
    pub ticks_left: f64,
    /// Right encoder ticks since the previous sample (0 for the first).
    pub ticks_right: f64,
    /// The heading at this instant, rad, positive counter-clockwise (wrapped
    /// or not), when the heading source had one.
    pub heading_rad: Option<f64>,
    /// The position at this instant, mm, when the log has positions.
    pub position_mm: Option<[f64; 2]>,
}

/// One run: a drive from rest to rest, dead-reckoned from its first pose.
#[derive(Debug, Clone, PartialEq)]
pub struct Run {
    /// Its name (the file it came from).
    pub name: String,
    /// The samples, in time order.
    pub samples: Vec<Sample>,
}

/// A robot and its runs.
#[derive(Debug, Clone, PartialEq)]
pub struct Log {
    /// Where it came from (a folder or the first file), for the report.
    pub source: String,
    /// The nominal geometry.
    pub robot: Robot,
    /// The runs.
    pub runs: Vec<Run>,
}

impl Log {
    /// `true` when every run has positions for some of its samples.
    #[must_use]
    pub fn has_positions(&self) -> bool {
        !self.runs.is_empty()
            && self
                .runs
                .iter()
                .all(|r| r.samples.iter().any(|s| s.position_mm.is_some()))
    }
}
