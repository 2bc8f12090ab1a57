//! The published results on the three OptiOdom square sets vendored in
//! `tests/data/optiodom` (the OptiOdom article's data spreadsheet): each
//! method's calibrated parameters and the protocol's four measures, the
//! figures a calibration of these sets is compared with.

/// The sets, by folder name.
pub const SETS: [&str; 3] = ["230620202042", "230620202144", "230620202258"];

/// One published row.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Published {
    /// The set (folder name).
    pub set: &'static str,
    /// The method.
    pub method: &'static str,
    /// Right wheel diameter `D_R`, m.
    pub d_r_m: f64,
    /// Left wheel diameter `D_L`, m.
    pub d_l_m: f64,
    /// Gauge `b`, m.
    pub b_m: f64,
    /// Max final position error (mm), max final heading error (deg), max
    /// position error (mm), max heading error (deg), as published.
    pub figures: [f64; 4],
}

impl Published {
    /// The parameters in the protocol's form (mm).
    #[must_use]
    pub fn odometry(&self) -> crate::evaluation::Odometry {
        crate::evaluation::Odometry {
            d_l_mm: self.d_l_m * 1e3,
            d_r_mm: self.d_r_m * 1e3,
            gauge_mm: self.b_m * 1e3,
        }
    }
}

const fn row(
    set: usize,
    method: &'static str,
    d_r_m: f64,
    d_l_m: f64,
    b_m: f64,
    figures: [f64; 4],
) -> Published {
    Published {
        set: SETS[set],
        method,
        d_r_m,
        d_l_m,
        b_m,
        figures,
    }
}

/// The table (`tests/data/optiodom/README.md`). UMBmark and Jung & Chung
/// started from the set's own metadata, OptiOdom from 0.084/0.084/0.200.
pub const TABLE: [Published; 10] = [
    row(
        0,
        "uncalibrated",
        0.084,
        0.084,
        0.200,
        [33.26, 3.302, 35.06, 4.660],
    ),
    row(
        0,
        "UMBmark",
        0.083954,
        0.084046,
        0.201458,
        [7.16, 0.874, 22.35, 1.760],
    ),
    row(
        0,
        "Jung & Chung",
        0.083990,
        0.084010,
        0.200409,
        [24.60, 2.355, 26.53, 3.746],
    ),
    row(
        0,
        "OptiOdom",
        0.083714,
        0.083780,
        0.200628,
        [7.16, 0.423, 19.04, 1.878],
    ),
    row(
        1,
        "UMBmark",
        0.083978,
        0.084022,
        0.201304,
        [4.64, 1.878, 22.63, 2.775],
    ),
    row(
        1,
        "Jung & Chung",
        0.083992,
        0.084008,
        0.203820,
        [46.21, 5.118, 46.21, 5.158],
    ),
    row(
        1,
        "OptiOdom",
        0.083632,
        0.083684,
        0.200638,
        [5.53, 1.685, 22.54, 2.621],
    ),
    row(
        2,
        "UMBmark",
        0.084968,
        0.085032,
        0.203768,
        [3.68, 1.136, 21.03, 2.410],
    ),
    row(
        2,
        "Jung & Chung",
        0.084993,
        0.085007,
        0.204597,
        [20.76, 2.256, 27.95, 2.841],
    ),
    row(
        2,
        "OptiOdom",
        0.083646,
        0.083701,
        0.200658,
        [5.24, 0.917, 14.57, 2.383],
    ),
];

/// The published calibrations of `set` (not the uncalibrated row).
pub fn methods(set: &str) -> impl Iterator<Item = &'static Published> + '_ {
    TABLE
        .iter()
        .filter(move |p| p.set == set && p.method != "uncalibrated")
}

/// The best published figure of `set` for measure `k` (0-3, as
/// [`Published::figures`]).
#[must_use]
pub fn best(set: &str, k: usize) -> f64 {
    methods(set)
        .filter_map(|p| p.figures.get(k).copied())
        .fold(f64::INFINITY, f64::min)
}
