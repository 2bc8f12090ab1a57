//! The generic log: what a user exports from their own robot or a ROS bag.
//!
//! One CSV file per run, with a header row naming the columns (any order;
//! unknown columns are ignored):
//!
//! | column | unit | |
//! |---|---|---|
//! | `time_s` | s | increasing |
//! | `ticks_left`, `ticks_right` | ticks | the encoder **counters** (cumulative, any offset; wrapping counters are unwrapped with `counter_bits`) |
//! | `heading_rad` | rad | from any source (motion capture, IMU yaw, compass, twin sonars), positive counter-clockwise, wrapped or not; empty or `nan` where there is none |
//! | `x_mm`, `y_mm` | mm | optional: ground-truth position, empty or `nan` where there is none |
//!
//! and a small TOML robot description:
//!
//! ```toml
//! ticks_per_rev = 2796.8        # encoder ticks per wheel revolution
//! wheel_diameter_mm = 84.0      # or diameter_left_mm and diameter_right_mm
//! gauge_mm = 200.0              # nominal wheel (track) separation
//! # counter_bits = 16           # the counters wrap at 2^16
//! ```

use std::path::Path;

use serde::Deserialize;

use crate::error::{Error, Result};
use crate::log::{Log, Robot, Run, Sample};

/// The robot description file.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotFile {
    /// Encoder ticks per wheel revolution.
    pub ticks_per_rev: f64,
    /// Both nominal diameters, mm (or give each side).
    pub wheel_diameter_mm: Option<f64>,
    /// Nominal left diameter, mm.
    pub diameter_left_mm: Option<f64>,
    /// Nominal right diameter, mm.
    pub diameter_right_mm: Option<f64>,
    /// Nominal gauge, mm.
    pub gauge_mm: f64,
    /// Width of the encoder counters, bits, when they wrap (8 to 63).
    pub counter_bits: Option<u32>,
}

impl RobotFile {
    /// Reads and checks a robot description.
    ///
    /// # Errors
    /// [`Error::Io`], or [`Error::Parse`] naming the file and the key.
    pub fn read(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let file: Self = toml::from_str(&text).map_err(|e| Error::Parse {
            path: path.to_path_buf(),
            line: 0,
            message: e.to_string(),
        })?;
        file.robot()
            .and_then(|r| r.validate())
            .map_err(|e| Error::Parse {
                path: path.to_path_buf(),
                line: 0,
                message: e.to_string(),
            })?;
        if file.counter_bits.is_some_and(|b| !(8..=63).contains(&b)) {
            return Err(Error::Parse {
                path: path.to_path_buf(),
                line: 0,
                message: "`counter_bits` must be 8 to 63".into(),
            });
        }
        Ok(file)
    }

    /// The nominal geometry it describes.
    ///
    /// # Errors
    /// [`Error::Robot`] when the diameters are given neither both at once nor
    /// per side.
    pub fn robot(&self) -> Result<Robot> {
        let (l, r) = match (
            self.wheel_diameter_mm,
            self.diameter_left_mm,
            self.diameter_right_mm,
        ) {
            (Some(d), None, None) => (d, d),
            (None, Some(l), Some(r)) => (l, r),
            _ => {
                return Err(Error::Robot(
                    "give `wheel_diameter_mm`, or both `diameter_left_mm` and `diameter_right_mm`"
                        .into(),
                ));
            }
        };
        Ok(Robot {
            ticks_per_rev: self.ticks_per_rev,
            diameter_left_mm: l,
            diameter_right_mm: r,
            gauge_mm: self.gauge_mm,
        })
    }
}

/// Reads the runs `files` of the robot `robot_file` describes.
///
/// # Errors
/// [`Error::Io`] or [`Error::Parse`] naming the file, the line and the
/// column.
pub fn read(files: &[&Path], robot_file: &Path) -> Result<Log> {
    let robot = RobotFile::read(robot_file)?;
    let runs = files
        .iter()
        .map(|f| read_run(f, robot.counter_bits))
        .collect::<Result<Vec<_>>>()?;
    Ok(Log {
        source: files
            .first()
            .map_or_else(String::new, |f| f.display().to_string()),
        robot: robot.robot()?,
        runs,
    })
}

fn read_run(path: &Path, counter_bits: Option<u32>) -> Result<Run> {
    let err = |line: usize, message: String| Error::Parse {
        path: path.to_path_buf(),
        line,
        message,
    };
    let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let (_, header) = lines.next().ok_or_else(|| err(0, "empty file".into()))?;
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    let col = |name: &str| names.iter().position(|n| *n == name);
    let need = |name: &str| col(name).ok_or_else(|| err(1, format!("no `{name}` column")));
    let (ti, li, ri, hi) = (
        need("time_s")?,
        need("ticks_left")?,
        need("ticks_right")?,
        need("heading_rad")?,
    );
    let (xi, yi) = (col("x_mm"), col("y_mm"));
    if xi.is_some() != yi.is_some() {
        return Err(err(1, "give both `x_mm` and `y_mm`, or neither".into()));
    }
    let modulus = counter_bits.map(|b| 2f64.powi(i32::try_from(b).unwrap_or(63)));
    let mut samples: Vec<Sample> = Vec::new();
    let mut last_ticks: Option<[f64; 2]> = None;
    for (i, line) in lines {
        let cells: Vec<&str> = line.split(',').map(str::trim).collect();
        let cell = |c: usize, name: &str| {
            cells
                .get(c)
                .copied()
                .ok_or_else(|| err(i + 1, format!("no `{name}` value")))
        };
        let required = |c: usize, name: &str| -> Result<f64> {
            let v = cell(c, name)?;
            v.parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| err(i + 1, format!("`{name}`: `{v}` is not a finite number")))
        };
        let optional = |c: usize, name: &str| -> Result<Option<f64>> {
            let v = cell(c, name)?;
            if v.is_empty() || v.eq_ignore_ascii_case("nan") {
                return Ok(None);
            }
            v.parse::<f64>()
                .map(|x| x.is_finite().then_some(x))
                .map_err(|_| err(i + 1, format!("`{name}`: `{v}` is not a number")))
        };
        let t = required(ti, "time_s")?;
        let ticks = [required(li, "ticks_left")?, required(ri, "ticks_right")?];
        let increments = match last_ticks {
            None => [0.0, 0.0],
            Some(prev) => {
                let mut d = [ticks[0] - prev[0], ticks[1] - prev[1]];
                if let Some(m) = modulus {
                    for x in &mut d {
                        // The shortest way round the counter.
                        *x -= m * (*x / m).round();
                    }
                }
                d
            }
        };
        last_ticks = Some(ticks);
        let position = match (xi, yi) {
            (Some(xc), Some(yc)) => match (optional(xc, "x_mm")?, optional(yc, "y_mm")?) {
                (Some(x), Some(y)) => Some([x, y]),
                _ => None,
            },
            _ => None,
        };
        samples.push(Sample {
            t_s: t,
            ticks_left: increments[0],
            ticks_right: increments[1],
            heading_rad: optional(hi, "heading_rad")?,
            position_mm: position,
        });
    }
    if samples.is_empty() {
        return Err(err(0, "no samples".into()));
    }
    Ok(Run {
        name: path.file_stem().map_or_else(
            || path.display().to_string(),
            |s| s.to_string_lossy().into_owned(),
        ),
        samples,
    })
}
