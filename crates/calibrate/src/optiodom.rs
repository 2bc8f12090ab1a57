//! The OptiOdom dataset format (Sousa et al. 2022, github.com/sousarbarb/optiodom):
//! one folder per set, `<id>_metadata.csv` and `<id>_run-NN.csv`.
//!
//! The metadata file has one `key,value[,value...]` row per field; the ones
//! read here are `ngear` (gear ratio) and `encRes` (ticks per motor
//! revolution: ticks per wheel revolution = `ngear·encRes`), `Li` (nominal
//! gauge, m) and `Di` (nominal diameters `D_R, D_L`, m). Each run file has
//! no header and, at 20 Hz, `time (s), x (m), y (m), theta (rad), ticks_R,
//! ticks_L` with the ticks counted in that cycle.

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::log::{Log, Robot, Run, Sample};

/// Reads one dataset folder.
///
/// # Errors
/// [`Error::Io`] or [`Error::Parse`] naming the file and line; a folder with
/// no metadata or no runs is a [`Error::Parse`] of the folder.
pub fn read(dir: &Path) -> Result<Log> {
    let entries = std::fs::read_dir(dir).map_err(|source| Error::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut metadata = None;
    let mut run_files = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|source| Error::Io {
            path: dir.to_path_buf(),
            source,
        })?;
        let path = entry.path();
        let name = entry.file_name().to_string_lossy().into_owned();
        if name.ends_with("_metadata.csv") {
            metadata = Some(path);
        } else if name.contains("_run-") && name.ends_with(".csv") {
            run_files.push(path);
        }
    }
    let no = |what: &str| Error::Parse {
        path: dir.to_path_buf(),
        line: 0,
        message: format!("not an OptiOdom set folder: no {what}"),
    };
    let metadata = metadata.ok_or_else(|| no("`*_metadata.csv`"))?;
    if run_files.is_empty() {
        return Err(no("`*_run-NN.csv` files"));
    }
    run_files.sort();
    let robot = read_metadata(&metadata)?;
    let runs = run_files
        .iter()
        .map(|p| read_run(p))
        .collect::<Result<Vec<_>>>()?;
    Ok(Log {
        source: dir.display().to_string(),
        robot,
        runs,
    })
}

fn read_text(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })
}

fn parse_err(path: &Path, line: usize, message: String) -> Error {
    Error::Parse {
        path: path.to_path_buf(),
        line,
        message,
    }
}

fn number(path: &Path, line: usize, field: &str, text: &str) -> Result<f64> {
    text.trim()
        .parse::<f64>()
        .map_err(|_| parse_err(path, line, format!("`{field}`: `{text}` is not a number")))
}

fn read_metadata(path: &Path) -> Result<Robot> {
    let text = read_text(path)?;
    let mut fields = std::collections::HashMap::new();
    for (i, line) in text.lines().enumerate() {
        let mut cells = line.split(',').map(str::trim);
        let Some(key) = cells.next().filter(|k| !k.is_empty()) else {
            continue;
        };
        let values: Vec<&str> = cells.filter(|c| !c.is_empty()).collect();
        fields.insert(key.to_string(), (i + 1, values));
    }
    let get = |key: &str, n: usize| -> Result<Vec<f64>> {
        let (line, values) = fields
            .get(key)
            .ok_or_else(|| parse_err(path, 0, format!("no `{key}` row")))?;
        if values.len() < n {
            return Err(parse_err(
                path,
                *line,
                format!("`{key}` needs {n} value(s), has {}", values.len()),
            ));
        }
        values
            .iter()
            .take(n)
            .map(|v| number(path, *line, key, v))
            .collect()
    };
    let ngear = get("ngear", 1)?;
    let enc = get("encRes", 1)?;
    let li = get("Li", 1)?;
    let di = get("Di", 2)?;
    let (&[ngear], &[enc], &[li], &[d_r, d_l]) = (
        ngear.as_slice(),
        enc.as_slice(),
        li.as_slice(),
        di.as_slice(),
    ) else {
        return Err(parse_err(path, 0, "malformed metadata".into()));
    };
    let robot = Robot {
        ticks_per_rev: ngear * enc,
        diameter_left_mm: d_l * 1e3,
        diameter_right_mm: d_r * 1e3,
        gauge_mm: li * 1e3,
    };
    robot
        .validate()
        .map_err(|e| parse_err(path, 0, e.to_string()))?;
    Ok(robot)
}

fn read_run(path: &Path) -> Result<Run> {
    let text = read_text(path)?;
    let mut samples = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let cells: Vec<&str> = line.split(',').collect();
        let [t, x, y, th, tr, tl] = cells.as_slice() else {
            return Err(parse_err(
                path,
                i + 1,
                format!("expected 6 columns, found {}", cells.len()),
            ));
        };
        let n = |f, v| number(path, i + 1, f, v);
        let (t, x, y, th) = (n("time", t)?, n("x", x)?, n("y", y)?, n("theta", th)?);
        let (tr, tl) = (n("ticks_R", tr)?, n("ticks_L", tl)?);
        // A motion-capture dropout is NaN in the pose; it is kept as "no
        // ground truth here", the encoders still count.
        let pose_ok = x.is_finite() && y.is_finite() && th.is_finite();
        samples.push(Sample {
            t_s: t,
            ticks_left: tl,
            ticks_right: tr,
            heading_rad: pose_ok.then_some(th),
            position_mm: pose_ok.then_some([x * 1e3, y * 1e3]),
        });
    }
    if samples.is_empty() {
        return Err(parse_err(path, 0, "no samples".into()));
    }
    Ok(Run {
        name: run_name(path),
        samples,
    })
}

fn run_name(path: &Path) -> String {
    path.file_stem().map_or_else(
        || PathBuf::from(path).display().to_string(),
        |s| s.to_string_lossy().into_owned(),
    )
}
