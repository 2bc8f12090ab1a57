//! `crosstrack export --ros FILE`: an identified calibration as the
//! parameters a ROS 2 `diff_drive_controller` user configures, in SI
//! units.
//!
//! | parameter | from |
//! |---|---|
//! | `wheel_separation` | the effective gauge, m: `gauge_mm` of calibration.json; `gauge_identified_mm` of metrics.json when present; else the scenario's `controller.gauge_mm` (default `plant.gauge_mm`) |
//! | `wheel_radius` | the nominal radius `plant.nominal_radius_mm`, m |
//! | `left_wheel_radius_multiplier`, `right_wheel_radius_multiplier` | the effective radii over the nominal one: from `d_l_mm`, `d_r_mm` when calibration.json has them, else from `C_R = r_R/r_L` with the mean radius at its nominal value: `2/(1 + C_R)` and `2·C_R/(1 + C_R)` |
//! | `wheel_separation_multiplier` | 1 (the separation is already the effective one) |
//!
//! The reader is tolerant: keys it does not use are ignored, so newer
//! files still export.

use std::path::Path;

use crosstrack_sim::scenario::Scenario;
use serde_json::Value;

use crate::exit::Error;

/// What the export needs from a calibration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Calibration {
    /// `C_R = r_R/r_L`.
    pub(crate) c_r: f64,
    /// Its standard deviation, if known.
    pub(crate) c_r_std: Option<f64>,
    /// The effective gauge, mm, if identified.
    pub(crate) gauge_mm: Option<f64>,
    /// Effective sprocket diameters (left, right), mm, if identified.
    pub(crate) diameters_mm: Option<(f64, f64)>,
}

fn number(v: &Value, key: &str) -> Option<f64> {
    v.get(key).and_then(Value::as_f64)
}

/// Reads a calibration.json (keys `c_r`, `c_r_std`, `gauge_mm`,
/// `gauge_std_mm`, `d_r_mm`, `d_l_mm`) or a metrics.json
/// (`c_r_identified`, `c_r_identified_std`, `gauge_identified_mm`).
///
/// # Errors
/// A message naming the file and what is missing or implausible.
pub(crate) fn read(path: &Path, text: &str) -> Result<Calibration, String> {
    let shown = path.display();
    let v: Value = serde_json::from_str(text).map_err(|e| format!("{shown}: not JSON: {e}"))?;
    let c = if v.get("c_r").is_some() {
        Calibration {
            c_r: number(&v, "c_r").ok_or_else(|| format!("{shown}: `c_r` is not a number"))?,
            c_r_std: number(&v, "c_r_std"),
            gauge_mm: number(&v, "gauge_mm"),
            diameters_mm: number(&v, "d_l_mm").zip(number(&v, "d_r_mm")),
        }
    } else if v.get("c_r_identified").is_some() {
        Calibration {
            c_r: number(&v, "c_r_identified").ok_or_else(|| {
                format!("{shown}: `c_r_identified` is null: that run identified nothing to export")
            })?,
            c_r_std: number(&v, "c_r_identified_std"),
            gauge_mm: number(&v, "gauge_identified_mm"),
            diameters_mm: None,
        }
    } else {
        return Err(format!(
            "{shown}: neither a calibration.json (`c_r`) nor a metrics.json (`c_r_identified`)"
        ));
    };
    if !(c.c_r.is_finite() && (0.5..=2.0).contains(&c.c_r)) {
        return Err(format!("{shown}: C_R = {} is outside [0.5, 2]", c.c_r));
    }
    if let Some(g) = c.gauge_mm
        && !(g.is_finite() && g > 0.0)
    {
        return Err(format!(
            "{shown}: the gauge {g} mm is not a positive length"
        ));
    }
    if let Some((l, r)) = c.diameters_mm
        && !(l.is_finite() && l > 0.0 && r.is_finite() && r > 0.0)
    {
        return Err(format!(
            "{shown}: the diameters {l} mm, {r} mm are not positive lengths"
        ));
    }
    Ok(c)
}

/// The `diff_drive_controller` parameter file (YAML) for `c` on the robot
/// of `scenario`.
pub(crate) fn ros_yaml(
    c: &Calibration,
    scenario: &Scenario,
    controller: &str,
    source: &str,
) -> String {
    let nominal_mm = f64::from(scenario.plant.nominal_radius_mm);
    let gauge_mm = c.gauge_mm.unwrap_or_else(|| {
        f64::from(
            scenario
                .controller
                .gauge_mm
                .unwrap_or(scenario.plant.gauge_mm),
        )
    });
    let (left, right) = match c.diameters_mm {
        Some((l, r)) => (l / (2.0 * nominal_mm), r / (2.0 * nominal_mm)),
        None => (2.0 / (1.0 + c.c_r), 2.0 * c.c_r / (1.0 + c.c_r)),
    };
    let std = c
        .c_r_std
        .map_or_else(String::new, |s| format!(" (std {s:.2e})"));
    format!(
        "# ROS 2 diff_drive_controller parameters, SI units, from {source} (crosstrack export --ros).\n\
         # C_R = r_R/r_L = {c_r:.6}{std}; wheel separation = the effective gauge, {gauge_mm:.1} mm{gauge_src}.\n\
         {controller}:\n  ros__parameters:\n\
         \x20   wheel_separation: {sep:.6}\n\
         \x20   wheel_radius: {radius:.6}\n\
         \x20   left_wheel_radius_multiplier: {left:.6}\n\
         \x20   right_wheel_radius_multiplier: {right:.6}\n\
         \x20   wheel_separation_multiplier: 1.0\n",
        c_r = c.c_r,
        gauge_src = if c.gauge_mm.is_some() {
            " (identified)"
        } else {
            " (nominal: not identified)"
        },
        sep = gauge_mm / 1000.0,
        radius = nominal_mm / 1000.0,
    )
}

/// Reads `file` and writes its parameters to `out` (or standard output).
///
/// # Errors
/// Status 2 for a file that cannot be read or holds no usable
/// calibration; status 1 for a failed write.
pub(crate) fn ros(
    file: &Path,
    scenario: &Scenario,
    controller: &str,
    out: Option<&Path>,
) -> Result<(), Error> {
    let text = std::fs::read_to_string(file)
        .map_err(|e| Error::input(format!("{}: {e}", file.display())))?;
    let c = read(file, &text).map_err(Error::input)?;
    let yaml = ros_yaml(&c, scenario, controller, &file.display().to_string());
    match out {
        Some(path) => std::fs::write(path, yaml)
            .map_err(|e| Error::failed(format!("{}: {e}", path.display()))),
        None => {
            print!("{yaml}");
            Ok(())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn value(yaml: &str, key: &str) -> f64 {
        yaml.lines()
            .find_map(|l| l.trim().strip_prefix(&format!("{key}: ")))
            .and_then(|v| v.parse().ok())
            .unwrap_or(f64::NAN)
    }

    #[test]
    fn c_r_becomes_radius_multipliers_about_the_nominal_radius() {
        let c = Calibration {
            c_r: 1.003,
            c_r_std: None,
            gauge_mm: Some(660.0),
            diameters_mm: None,
        };
        let yaml = ros_yaml(&c, &Scenario::default(), "ddc", "x");
        let (l, r) = (
            value(&yaml, "left_wheel_radius_multiplier"),
            value(&yaml, "right_wheel_radius_multiplier"),
        );
        // Their ratio is C_R and their mean 1 (the mean radius stays nominal).
        assert!((r / l - 1.003).abs() < 1e-5, "{yaml}");
        assert!(((l + r) / 2.0 - 1.0).abs() < 1e-6);
        assert!((value(&yaml, "wheel_separation") - 0.66).abs() < 1e-9);
        assert!((value(&yaml, "wheel_radius") - 0.146).abs() < 1e-9);
        assert!(yaml.contains("ddc:\n  ros__parameters:\n"));
    }

    #[test]
    fn diameters_when_known_and_the_nominal_gauge_otherwise() {
        let c = Calibration {
            c_r: 1.0,
            c_r_std: None,
            gauge_mm: None,
            diameters_mm: Some((290.0, 294.0)),
        };
        let yaml = ros_yaml(&c, &Scenario::default(), "ddc", "x");
        assert!((value(&yaml, "left_wheel_radius_multiplier") - 290.0 / 292.0).abs() < 1e-6);
        assert!((value(&yaml, "right_wheel_radius_multiplier") - 294.0 / 292.0).abs() < 1e-6);
        assert!(
            (value(&yaml, "wheel_separation") - 0.6).abs() < 1e-9,
            "{yaml}"
        );
    }

    #[test]
    fn readers_ignore_extra_keys_and_refuse_what_is_missing() {
        let p = Path::new("c.json");
        let c = read(p, r#"{"c_r": 1.002, "c_r_std": 1e-4, "gauge_mm": 650, "gauge_std_mm": 2, "d_r_mm": 293, "d_l_mm": 292, "future": [1]}"#).unwrap();
        assert_eq!(c.diameters_mm, Some((292.0, 293.0)));
        let m = read(p, r#"{"c_r_true": 1.003, "c_r_identified": 1.0025, "c_r_identified_std": 2e-4, "runs": []}"#).unwrap();
        assert_eq!((m.c_r, m.gauge_mm), (1.0025, None));
        let g = read(
            p,
            r#"{"c_r_identified": 1.0025, "gauge_identified_mm": 661.0}"#,
        )
        .unwrap();
        assert_eq!(g.gauge_mm, Some(661.0));
        assert!(
            read(p, r#"{"c_r_identified": null}"#)
                .unwrap_err()
                .contains("identified nothing")
        );
        assert!(read(p, r#"{"c_r": 7.0}"#).unwrap_err().contains("outside"));
        assert!(read(p, r#"{"x": 1}"#).unwrap_err().contains("neither"));
    }
}
