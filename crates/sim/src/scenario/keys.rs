//! The reference of every scenario key: its unit, the range of values that
//! are physically plausible for a tracked robot of the ANDROS's class, and
//! what it means. One table, [`KEYS`], from which
//!
//! - [`check`] refuses a value outside its range, with the key, the value
//!   and the range in one message (part of [`Scenario::validate`]);
//! - [`defaults_toml`] writes the complete default scenario with units and
//!   comments (`crosstrack scenario --defaults`);
//! - [`markdown`] writes the key tables of `docs/scenario.md` (a test
//!   compares them, so the document cannot drift from the code).
//!
//! # Adding a key
//! Add the field to its section in `scenario.rs`, then a [`Key`] here in
//! the same section, then regenerate the document with
//! `UPDATE_DOCS=1 cargo test -p crosstrack-sim --test docs`. The test
//! `every_key_has_a_reference_entry` fails, naming the key, until the
//! entry exists.

use std::fmt::{self, Write as _};
use std::string::{String, ToString};
use std::vec::Vec;

use super::{Scenario, ScenarioError};

/// The values a key accepts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Range {
    /// A number from `min` to `max`; each end included or not.
    Number {
        /// Lower end.
        min: f64,
        /// `min` itself is allowed.
        min_included: bool,
        /// Upper end.
        max: f64,
        /// `max` itself is allowed.
        max_included: bool,
    },
    /// One of these strings.
    OneOf(&'static [&'static str]),
    /// `true` or `false`.
    Bool,
    /// Any value of the key's type (a seed: any integer TOML can write,
    /// 0 to 2⁶³ − 1).
    Any,
    /// A list whose items the key's description gives.
    List,
}

/// `[min, max]`.
#[must_use]
pub const fn closed(min: f64, max: f64) -> Range {
    Range::Number {
        min,
        min_included: true,
        max,
        max_included: true,
    }
}

/// `(min, max]`: `min` itself is refused (e.g. a length that must be positive).
#[must_use]
pub const fn above(min: f64, max: f64) -> Range {
    Range::Number {
        min,
        min_included: false,
        max,
        max_included: true,
    }
}

/// `[min, max)`.
#[must_use]
pub const fn below(min: f64, max: f64) -> Range {
    Range::Number {
        min,
        min_included: true,
        max,
        max_included: false,
    }
}

/// A probability, `[0, 1]`.
pub const PROBABILITY: Range = closed(0.0, 1.0);
/// A time of day-long scale, `[0, 86 400]` s.
const A_DAY_S: f64 = 86_400.0;

impl Range {
    /// Whether `x` lies in the range (NaN never does).
    #[must_use]
    pub fn contains(&self, x: f64) -> bool {
        match *self {
            Self::Number {
                min,
                min_included,
                max,
                max_included,
            } => {
                let lo = if min_included { x >= min } else { x > min };
                let hi = if max_included { x <= max } else { x < max };
                lo && hi
            }
            Self::Any => true,
            Self::OneOf(_) | Self::Bool | Self::List => false,
        }
    }
}

/// A number as the reference writes it: plain for moderate magnitudes,
/// scientific otherwise (`1e-8`, `1e6`).
fn number(x: f64) -> String {
    let a = x.abs();
    if a != 0.0 && !(1e-3..1e6).contains(&a) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

impl fmt::Display for Range {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::Number {
                min,
                min_included,
                max,
                max_included,
            } => write!(
                f,
                "{}{}, {}{}",
                if min_included { '[' } else { '(' },
                number(min),
                number(max),
                if max_included { ']' } else { ')' }
            ),
            Self::OneOf(options) => {
                for (i, o) in options.iter().enumerate() {
                    if i > 0 {
                        f.write_str(", ")?;
                    }
                    write!(f, "`\"{o}\"`")?;
                }
                Ok(())
            }
            Self::Bool => f.write_str("`true`, `false`"),
            Self::Any => f.write_str("any"),
            Self::List => f.write_str("a list (see the meaning)"),
        }
    }
}

/// One scenario key.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Key {
    /// Dotted path: `section.key` (`seed` at the top).
    pub path: &'static str,
    /// Unit of its value (`""` when it has none).
    pub unit: &'static str,
    /// The values it accepts.
    pub range: Range,
    /// What it means, one sentence or two.
    pub doc: &'static str,
}

const fn key(path: &'static str, unit: &'static str, range: Range, doc: &'static str) -> Key {
    Key {
        path,
        unit,
        range,
        doc,
    }
}

/// What each section is, in file order.
pub const SECTIONS: &[(&str, &str)] = &[
    ("", "The scenario's seed."),
    (
        "plant",
        "The robot: drive loops, effective radii, gauge, mass, ground and loads.",
    ),
    (
        "sonar",
        "The wall and the two sonars the identification phase uses.",
    ),
    (
        "sonar.opposite_wall",
        "A second wall on the robot's other side, making a corridor (absent by default: write the section to have one).",
    ),
    (
        "identify",
        "Phase 1: along the wall, each track commanded `base_mm_s + amplitude_mm_s·sin(2πt/period_s)` while `C_R` is identified.",
    ),
    (
        "drive",
        "Phase 2: straight runs without the sonars, with the identified, unit or forced `C_R`.",
    ),
    (
        "controller",
        "Controller tuning and what the controller believes about the robot.",
    ),
    (
        "stack",
        "Which hardware stack the controller talks through.",
    ),
    (
        "faults",
        "Faults injected into any run, seeded from `seed` (`docs/reliability.md`); times are on the phase's clock (the identification phase and each straight run start at 0).",
    ),
];

/// Every key of a scenario file, section by section.
pub const KEYS: &[Key] = &[
    key(
        "seed",
        "",
        Range::Any,
        "Seed of every random stream (plant noise, sonar, faults).",
    ),
    // [plant]
    key(
        "plant.k_l",
        "rad/s per mm/s",
        closed(1e-4, 1.0),
        "Left drive-loop DC gain.",
    ),
    key(
        "plant.k_r",
        "rad/s per mm/s",
        closed(1e-4, 1.0),
        "Right drive-loop DC gain.",
    ),
    key(
        "plant.tau_l_s",
        "s",
        closed(1e-3, 10.0),
        "Left drive-loop time constant.",
    ),
    key(
        "plant.tau_r_s",
        "s",
        closed(1e-3, 10.0),
        "Right drive-loop time constant.",
    ),
    key(
        "plant.r_l_mm",
        "mm",
        closed(10.0, 1000.0),
        "Left effective sprocket radius (the truth; `r_r_mm / r_l_mm` must stay within the identifier's `C_R` range [0.9, 1.1]).",
    ),
    key(
        "plant.r_r_mm",
        "mm",
        closed(10.0, 1000.0),
        "Right effective sprocket radius (the truth).",
    ),
    key(
        "plant.nominal_radius_mm",
        "mm",
        closed(10.0, 1000.0),
        "Sprocket radius the controller assumes for its encoders.",
    ),
    key(
        "plant.gauge_mm",
        "mm",
        closed(50.0, 5000.0),
        "Gauge: distance between the track centre lines.",
    ),
    key(
        "plant.mass_kg",
        "kg",
        closed(1.0, 20_000.0),
        "Vehicle mass.",
    ),
    key(
        "plant.terrain",
        "",
        Range::OneOf(&["concrete", "packed_soil", "grass", "sand"]),
        "Ground preset (rolling resistance, adhesion, shear slip, ICR expansion).",
    ),
    key(
        "plant.rolling_resistance",
        "",
        below(0.0, 1.0),
        "Override the terrain's rolling resistance, a fraction of the weight (below `adhesion`).",
    ),
    key(
        "plant.adhesion",
        "",
        above(0.0, 2.0),
        "Override the terrain's adhesion coefficient.",
    ),
    key(
        "plant.shear_slip",
        "",
        above(0.0, 1.0),
        "Override the terrain's shear slip `i₀`.",
    ),
    key(
        "plant.icr_expansion",
        "",
        closed(1.0, 3.0),
        "Override the terrain's ICR expansion factor χ (skid steering; 1 = no skid; the effective gauge is χ·gauge).",
    ),
    key(
        "plant.icr_offset_mm",
        "mm",
        closed(-1000.0, 1000.0),
        "Override the terrain's body ICR offset (lateral skid on turns).",
    ),
    key(
        "plant.load_l_n",
        "N",
        closed(-10_000.0, 10_000.0),
        "Constant extra resisting force on the left track.",
    ),
    key(
        "plant.load_r_n",
        "N",
        closed(-10_000.0, 10_000.0),
        "Constant extra resisting force on the right track.",
    ),
    key(
        "plant.load_noise_n",
        "N",
        closed(0.0, 10_000.0),
        "Standard deviation of the random resisting force on each track.",
    ),
    key(
        "plant.load_noise_time_s",
        "s",
        closed(0.0, 100.0),
        "Correlation time of the random force.",
    ),
    key(
        "plant.droop_rad_s_per_n",
        "rad/s per N",
        closed(0.0, 0.1),
        "Speed droop of the velocity loops per N of load.",
    ),
    key(
        "plant.speed_slip_l_s_per_mm",
        "s/mm",
        closed(0.0, 1e-3),
        "Slip of the left track added per mm/s of its tread speed (`i += c_v·|v|`; 0: slip from force only). A difference between the sides makes `C_R` depend on speed.",
    ),
    key(
        "plant.speed_slip_r_s_per_mm",
        "s/mm",
        closed(0.0, 1e-3),
        "The same for the right track.",
    ),
    key(
        "plant.accel_slip_l_s2_per_mm",
        "s²/mm",
        closed(-1e-2, 1e-2),
        "Slip of the left track added per mm/s² of its tread acceleration along its motion (`i += c_a·v̇`).",
    ),
    key(
        "plant.accel_slip_r_s2_per_mm",
        "s²/mm",
        closed(-1e-2, 1e-2),
        "The same for the right track.",
    ),
    key(
        "plant.encoder_counts_per_rev",
        "counts",
        closed(1.0, 1e7),
        "Encoder counts per sprocket revolution.",
    ),
    key(
        "plant.physics_step_ms",
        "ms",
        closed(1e-3, 1.0),
        "Physics integration step.",
    ),
    // [sonar]
    key(
        "sonar.noise_deg",
        "deg",
        closed(0.0, 10.0),
        "1-σ heading noise per sonar pair; the range noise is calibrated to it.",
    ),
    key(
        "sonar.wall_distance_mm",
        "mm",
        closed(10.0, 20_000.0),
        "Distance from the sensor faces to the wall at the start.",
    ),
    key(
        "sonar.wall_side",
        "",
        Range::OneOf(&["left", "right"]),
        "Side of the robot the wall is on.",
    ),
    key(
        "sonar.baseline_mm",
        "mm",
        closed(10.0, 5000.0),
        "Distance between the two sensors along the body.",
    ),
    key(
        "sonar.lateral_offset_mm",
        "mm",
        closed(0.0, 5000.0),
        "Distance from the body centre line to the sensor faces.",
    ),
    key(
        "sonar.period_ms",
        "ms",
        closed(1.0, 10_000.0),
        "Firing period of each sensor (they alternate).",
    ),
    key(
        "sonar.min_range_mm",
        "mm",
        closed(1.0, 20_000.0),
        "Shortest range with an echo.",
    ),
    key(
        "sonar.max_range_mm",
        "mm",
        closed(1.0, 50_000.0),
        "Longest range with an echo (above `min_range_mm`).",
    ),
    key(
        "sonar.beam_half_angle_deg",
        "deg",
        closed(0.1, 89.0),
        "Beam half-angle.",
    ),
    key(
        "sonar.dropout",
        "",
        PROBABILITY,
        "Probability that a ping has no echo (the sensor's own, not a fault).",
    ),
    key(
        "sonar.spurious",
        "",
        PROBABILITY,
        "Probability of a spurious echo (the sensor's own, not a fault).",
    ),
    key(
        "sonar.wall_radius_mm",
        "mm",
        Range::Any,
        "Signed radius of curvature of the wall (0: straight). Positive: it bends away from the robot (convex); negative: towards it. Otherwise `|R| >= 1000`. Sag over a chord `L`: `L²/(8|R|)`.",
    ),
    key(
        "sonar.wall_kinks",
        "[mm, deg]",
        Range::List,
        "Corners of a piecewise-straight wall: `[x_mm, angle_deg]` pairs, ascending, each turn and the direction after it within ±45°, at most 4.",
    ),
    key(
        "sonar.wall_wave_amplitude_mm",
        "mm",
        closed(0.0, 1000.0),
        "Amplitude `A` of a sinusoidal waviness `A·sin(2π·x/λ)` of the wall (0: none).",
    ),
    key(
        "sonar.wall_wave_length_mm",
        "mm",
        closed(1.0, 1e6),
        "Wavelength `λ` of the waviness.",
    ),
    key(
        "sonar.wall_roughness_mm",
        "mm",
        closed(0.0, 1000.0),
        "RMS roughness of the wall (a Gaussian-correlated random profile drawn from the seed; 0: smooth).",
    ),
    key(
        "sonar.wall_roughness_length_mm",
        "mm",
        closed(1.0, 1e6),
        "Correlation length of the roughness.",
    ),
    key(
        "sonar.opposite_wall.distance_mm",
        "mm",
        above(0.0, 1e5),
        "A second wall on the robot's other side (a corridor): its distance from the mirrored sensor faces at the start.",
    ),
    key(
        "sonar.opposite_wall.radius_mm",
        "mm",
        Range::Any,
        "Its signed radius of curvature (0: straight; otherwise `|R| >= 1000`).",
    ),
    key(
        "sonar.opposite_wall.kinks",
        "[mm, deg]",
        Range::List,
        "Its corners, `[x_mm, angle_deg]` pairs.",
    ),
    key(
        "sonar.opposite_wall.wave_amplitude_mm",
        "mm",
        closed(0.0, 1000.0),
        "Its waviness amplitude.",
    ),
    key(
        "sonar.opposite_wall.wave_length_mm",
        "mm",
        closed(1.0, 1e6),
        "Its waviness wavelength.",
    ),
    key(
        "sonar.opposite_wall.roughness_mm",
        "mm",
        closed(0.0, 1000.0),
        "Its RMS roughness (independent of the first wall's).",
    ),
    key(
        "sonar.opposite_wall.roughness_length_mm",
        "mm",
        closed(1.0, 1e6),
        "Correlation length of its roughness.",
    ),
    key(
        "sonar.temperature_c",
        "°C",
        closed(-40.0, 80.0),
        "Air temperature: ranges converted at 20 °C are scaled by `√(293.15/(273.15 + T))` (−0.17 % per °C above 20).",
    ),
    key(
        "sonar.front_mounting_angle_deg",
        "deg",
        closed(-45.0, 45.0),
        "Mounting error of the front sensor: its beam turned this much towards the front (smaller in magnitude than `beam_half_angle_deg`).",
    ),
    key(
        "sonar.rear_mounting_angle_deg",
        "deg",
        closed(-45.0, 45.0),
        "Mounting error of the rear sensor.",
    ),
    key(
        "sonar.specular_onset_deg",
        "deg",
        closed(0.0, 89.0),
        "Incidence angle from which echoes start to be lost to specular reflection (probability rising linearly to 1 at `beam_half_angle_deg`); absent: a sharp cut.",
    ),
    // [identify]
    key(
        "identify.duration_s",
        "s",
        above(0.0, A_DAY_S),
        "Length of the identification run.",
    ),
    key(
        "identify.base_mm_s",
        "mm/s",
        closed(-2000.0, 2000.0),
        "Mean track command.",
    ),
    key(
        "identify.amplitude_mm_s",
        "mm/s",
        closed(0.0, 2000.0),
        "Amplitude of the sinusoidal part of the command.",
    ),
    key(
        "identify.period_s",
        "s",
        closed(0.1, A_DAY_S),
        "Period of the sinusoid.",
    ),
    key(
        "identify.identifier",
        "",
        Range::OneOf(&["joint", "mrac", "rls"]),
        "`\"joint\"`: `C_R` and the effective gauge together from every heading and motion (needs no gauge); `\"mrac\"`: the paper's parallel identifier; `\"rls\"`: recursive least squares on the paper's model (both on the straight run, with the gauge known).",
    ),
    key(
        "identify.weave_mm_s",
        "mm/s",
        closed(0.0, 1000.0),
        "Weave: the tracks commanded `∓ weave_mm_s·cos(2πt/weave_period_s)` apart, so the heading swings and the gauge is excited. Default 8 for `joint` along the wall (0 out and back, where the turn excites the gauge), 0 for `mrac` and `rls` (which need a straight run).",
    ),
    key(
        "identify.weave_period_s",
        "s",
        closed(0.1, A_DAY_S),
        "Period of the weave.",
    ),
    key(
        "identify.apply_unconverged",
        "",
        Range::Bool,
        "Apply an estimate that never converged at the end of identification. Default `false` for `joint` (refused, with the reason), `true` for `mrac` and `rls` (the paper's procedure).",
    ),
    key(
        "identify.convergence",
        "",
        Range::OneOf(&["settled", "tolerance"]),
        "How convergence is judged: `\"tolerance\"`: the identifier's `std(C_R)` at most `c_r_tolerance` (an accuracy asked for); `\"settled\"`: relative to the identifier's own uncertainty (over the last 10 s the estimate moved by at most one std while its model bound shrank, and the std is within 1.5x that bound). Default `settled` for `joint`, `tolerance` for `mrac` and `rls`.",
    ),
    key(
        "identify.walk_rad2_per_mm",
        "rad²/mm",
        closed(0.0, 1e-3),
        "The heading random walk the joint estimator assumes, per mm driven (a level measured on earlier runs). Default: learnt from the headings.",
    ),
    key(
        "identify.protocol",
        "",
        Range::OneOf(&["along", "out_and_back"]),
        "`\"along\"`: the paper's run along the wall, `duration_s` long. `\"out_and_back\"` (needs `joint`): `duration_s` out along the wall, a spot turn of π, back to the start along the same wall with the sonars facing the body's other side; heading closures cancel the wall's shape, and the wall's profile (the legs' sum) bounds what is left. Needs one wall seen from both sides at the same points (see docs/design.md).",
    ),
    key(
        "identify.turn_mm_s",
        "mm/s",
        closed(1.0, 2000.0),
        "Track speed of the out-and-back spot turn (its last 0.1·π at a fifth of it, until the sonars see the wall parallel again).",
    ),
    key(
        "identify.wall_tolerance_c_r",
        "",
        closed(1e-6, 0.1),
        "Accuracy asked of the identification against the wall, as an absolute `C_R` tolerance: a wall whose shape may bias `C_R` by more is flagged (`wall_flagged`) and nothing is stored. Absent: 0.3 of the identifier's own std.",
    ),
    key(
        "identify.mrac_k",
        "1/s",
        closed(1e-3, 1000.0),
        "MRAC model gain `k`.",
    ),
    key(
        "identify.mrac_gamma",
        "1/s",
        closed(1e-6, 1000.0),
        "MRAC normalised adaptation rate `γ` (ignored when `mrac_k1` is set).",
    ),
    key(
        "identify.mrac_k1",
        "1/rad²",
        closed(1e-12, 1e12),
        "MRAC raw adaptation gain `k_1` as in the paper (optional).",
    ),
    key(
        "identify.mrac_burn_in_s",
        "s",
        closed(0.0, A_DAY_S),
        "MRAC burn-in before averaging `B_s`.",
    ),
    key(
        "identify.c_r_tolerance",
        "",
        above(0.0, 0.1),
        "Convergence (rule `tolerance`) when the identifier's `std(C_R)` is at most this.",
    ),
    key(
        "identify.min_time_s",
        "s",
        closed(0.0, A_DAY_S),
        "Earliest convergence.",
    ),
    key(
        "identify.rls_heading_diffusion",
        "rad²/s",
        closed(0.0, 1.0),
        "RLS heading random walk (the default is what the default random load does at the identification speed).",
    ),
    key(
        "identify.model_input",
        "",
        Range::OneOf(&["measured", "reference"]),
        "The identifier's model input: `\"measured\"` encoder speeds (immune to droop) or `\"reference\"` commands (the paper's Eq. 8).",
    ),
    key(
        "identify.required",
        "",
        Range::Bool,
        "A hybrid run whose identification gives no usable `C_R` (the runs then drive with `C_R = 1`) fails with exit status 1; `false` accepts it.",
    ),
    // [drive]
    key(
        "drive.mode",
        "",
        Range::OneOf(&["hybrid", "cross_coupled", "independent"]),
        "`\"hybrid\"`: the identified `C_R`; `\"cross_coupled\"`: `C_R = 1`; `\"independent\"`: the paper's proportional baseline.",
    ),
    key(
        "drive.c_r",
        "",
        closed(0.9, 1.1),
        "Force this `C_R` instead of identifying it (hybrid) or of 1 (cross_coupled) (optional).",
    ),
    key(
        "drive.distance_mm",
        "mm",
        above(0.0, 1e6),
        "Length of each run, measured by the encoders.",
    ),
    key(
        "drive.speed_mm_s",
        "mm/s",
        above(0.0, 5000.0),
        "Cruise speed (at most `controller.command_limit_mm_s`).",
    ),
    key(
        "drive.runs",
        "",
        closed(1.0, 1e6),
        "Number of straight runs.",
    ),
    key(
        "drive.accel_mm_s2",
        "mm/s²",
        closed(1.0, 100_000.0),
        "Acceleration of the command ramps.",
    ),
    key(
        "drive.transient_s",
        "s",
        closed(0.0, 3600.0),
        "Start-up transient excluded from the mean speed difference.",
    ),
    // [controller]
    key(
        "controller.kp",
        "",
        closed(0.0, 100.0),
        "Cross-coupled loop proportional gain.",
    ),
    key(
        "controller.ki_per_s",
        "1/s",
        closed(0.0, 1000.0),
        "Cross-coupled loop integral gain.",
    ),
    key(
        "controller.independent_kp",
        "",
        closed(0.0, 100.0),
        "Independent baseline proportional gain.",
    ),
    key(
        "controller.command_limit_mm_s",
        "mm/s",
        closed(1.0, 5000.0),
        "Largest drive-loop command.",
    ),
    key(
        "controller.period_ms",
        "ms",
        closed(1.0, 1000.0),
        "Control period.",
    ),
    key(
        "controller.gauge_mm",
        "mm",
        closed(50.0, 5000.0),
        "The gauge the controller believes (odometry, orientation model); default `plant.gauge_mm` (optional).",
    ),
    key(
        "controller.drive_gains",
        "",
        Range::OneOf(&["fitted", "plant"]),
        "Where the controller's K and τ come from: `fitted` (least squares on a short excitation run, what a user can do) or `plant` (the truth).",
    ),
    key(
        "controller.sonar_range_std_mm",
        "mm",
        closed(0.01, 100.0),
        "The sonars' 1-σ range noise the controller believes (each heading's reported std follows from it); default the sensor's published 1.037 mm (0.1° over the 840 mm pair), never the plant's `sonar.noise_deg`: the joint estimator learns how far off it is.",
    ),
    // [stack]
    key(
        "stack.level",
        "",
        Range::OneOf(&["functional", "register", "pwm"]),
        "`\"functional\"`: simulated hal drives on the plant's drive loops; `\"register\"`: the HCTL-1100 drivers over the DG96 bus cycles to two emulated chips; `\"pwm\"`: two software drives (`crosstrack-pwm-drive`) on the same bare motors through simulated PWM channels, direction pins and 16-bit counters.",
    ),
    key(
        "stack.heading",
        "",
        Range::OneOf(&["sonar", "imu"]),
        "Which heading the identifier uses: the twin sonars' wall heading (every level) or the simulated LSM6DSO's integrated gyro (level `pwm` only).",
    ),
    key(
        "stack.imu_standstill_s",
        "s",
        closed(1.0, 600.0),
        "`heading = \"imu\"`: the robot stands still this long at the start of identification while the gyro learns its bias.",
    ),
    key(
        "stack.imu_bias_deg_s",
        "°/s",
        closed(-30.0, 30.0),
        "The simulated gyro's bias (zero-rate level).",
    ),
    key(
        "stack.imu_noise_mdps_rt_hz",
        "mdps/√Hz",
        above(0.0, 1000.0),
        "The simulated gyro's rate noise density (the heading is told the same).",
    ),
    // [faults]
    key(
        "faults.sonar_dropout",
        "",
        PROBABILITY,
        "Probability that a sonar ping has no echo.",
    ),
    key(
        "faults.sonar_spike_rate",
        "",
        PROBABILITY,
        "Probability that a ping's range is spurious (uniform 100–3 000 mm).",
    ),
    key(
        "faults.sonar_stuck_after_s",
        "s",
        closed(0.0, A_DAY_S),
        "From this time on the rear sonar repeats its last range (optional).",
    ),
    key(
        "faults.sonar_bias_mm",
        "mm",
        closed(-10_000.0, 10_000.0),
        "Added to every range of the front sonar (a biased sensor).",
    ),
    key(
        "faults.sonar_delay_ms",
        "ms",
        closed(0.0, 10_000.0),
        "Pings reach the controller this much later than they were timed (their timestamps stay true).",
    ),
    key(
        "faults.sonar_crosstalk_rate",
        "",
        PROBABILITY,
        "Probability that a ping reports the other sonar's last range.",
    ),
    key(
        "faults.encoder_glitch_rate",
        "",
        PROBABILITY,
        "Probability that an encoder read glitches (a jump of 2²³ counts for that read).",
    ),
    key(
        "faults.bus_error_rate",
        "",
        PROBABILITY,
        "Register-level stack, in process only: probability that a DG96 port operation fails (refused by `run --port`).",
    ),
    key(
        "faults.link_bit_error_rate",
        "",
        PROBABILITY,
        "`run --port` only: probability that a bit on the serial link is flipped, both directions.",
    ),
    key(
        "faults.deadline_jitter",
        "",
        below(0.0, 0.5),
        "Largest displacement of a control tick from its nominal instant, a fraction of the period.",
    ),
    key(
        "faults.missed_tick_rate",
        "",
        PROBABILITY,
        "Probability that a control tick is missed.",
    ),
    key(
        "faults.power_cut_at_s",
        "s",
        closed(0.0, A_DAY_S),
        "A brown-out at this time of the first straight run: the controller reboots from the stored calibration (in process only; refused by `run --port`) (optional).",
    ),
];

/// The reference entry of `path`.
#[must_use]
pub fn find(path: &str) -> Option<&'static Key> {
    KEYS.iter().find(|k| k.path == path)
}

/// The value at `path` of a serialized scenario, if present.
fn lookup<'v>(table: &'v toml::Table, path: &str) -> Option<&'v toml::Value> {
    let mut parts = path.split('.');
    let first = table.get(parts.next()?)?;
    parts.try_fold(first, |v, p| v.get(p))
}

/// A value as TOML, floats at `f32` precision (what the file was read
/// into): `146.0`, `0.007608`, `1e30`.
fn shown(v: &toml::Value) -> String {
    match v {
        toml::Value::Float(x) => {
            #[allow(clippy::cast_possible_truncation)]
            let f = *x as f32;
            let a = f.abs();
            if a != 0.0 && a.is_finite() && !(1e-3..1e6).contains(&a) {
                format!("{f:e}")
            } else if f.is_finite() && f.fract() == 0.0 {
                format!("{f:.1}")
            } else {
                format!("{f}")
            }
        }
        other => other.to_string(),
    }
}

/// Refuses the first value outside its key's range: the key, the value
/// and the range in one message.
///
/// # Errors
/// [`ScenarioError::Invalid`] naming the key.
pub fn check(scenario: &Scenario) -> Result<(), ScenarioError> {
    let table = toml::Table::try_from(scenario).map_err(|e| ScenarioError::Invalid {
        key: "seed",
        reason: format!("cannot be written as TOML ({e}); seeds are at most 2^63 − 1"),
    })?;
    for k in KEYS {
        let Some(value) = lookup(&table, k.path) else {
            continue;
        };
        #[allow(clippy::cast_precision_loss)]
        let ok = match (value, k.range) {
            (toml::Value::Float(x), r @ Range::Number { .. }) => r.contains(*x),
            (toml::Value::Integer(i), r @ Range::Number { .. }) => r.contains(*i as f64),
            (toml::Value::String(s), Range::OneOf(options)) => options.contains(&s.as_str()),
            (toml::Value::Boolean(_), Range::Bool)
            | (toml::Value::Array(_), Range::List)
            | (_, Range::Any) => true,
            _ => false,
        };
        if !ok {
            let unit = if k.unit.is_empty() || matches!(k.range, Range::OneOf(_) | Range::Bool) {
                String::new()
            } else {
                format!(" {}", k.unit)
            };
            return Err(ScenarioError::Invalid {
                key: k.path,
                reason: format!(
                    "{} is outside its allowed range {}{unit}",
                    shown(value),
                    k.range
                ),
            });
        }
    }
    Ok(())
}

/// The keys of section `section` (`""`: the top level).
fn section_keys(section: &str) -> impl Iterator<Item = (&'static Key, &'static str)> + '_ {
    KEYS.iter().filter_map(move |k| {
        let (s, name) = k.path.rsplit_once('.').unwrap_or(("", k.path));
        (s == section).then_some((k, name))
    })
}

/// The complete default scenario as TOML, every key with its unit, range
/// and meaning as a comment; optional keys without a default are written
/// commented out. It parses back to [`Scenario::default`].
#[must_use]
pub fn defaults_toml() -> String {
    let table = toml::Table::try_from(Scenario::default()).unwrap_or_default();
    let mut out = String::from(
        "# The complete default scenario: the paper's robot and conditions.\n\
         # Every key is optional (an empty file is this scenario); unknown keys are refused.\n\
         # Each comment gives the unit, the allowed range, and the meaning.\n",
    );
    for (section, about) in SECTIONS {
        // A section absent from the default scenario (an optional table) is
        // written commented out, header and keys.
        let absent = !section.is_empty() && lookup(&table, section).is_none();
        let hash = if absent { "# " } else { "" };
        if section.is_empty() {
            let _ = writeln!(out);
        } else {
            let _ = writeln!(out, "\n# {about}\n{hash}[{section}]");
        }
        for (k, name) in section_keys(section) {
            let unit = if k.unit.is_empty() {
                String::new()
            } else {
                format!("{}; ", k.unit)
            };
            let _ = writeln!(out, "# {}", k.doc);
            match lookup(&table, k.path) {
                Some(v) => {
                    let _ = writeln!(out, "{name} = {}  # {unit}{}", shown(v), k.range);
                }
                None => {
                    let _ = writeln!(
                        out,
                        "# {name} =  # {unit}{} (optional, no default)",
                        k.range
                    );
                }
            }
        }
    }
    out
}

/// The key tables of `docs/scenario.md`: per section, every key with its
/// default, unit, allowed range and meaning.
#[must_use]
pub fn markdown() -> String {
    let table = toml::Table::try_from(Scenario::default()).unwrap_or_default();
    let mut out = String::new();
    for (section, about) in SECTIONS {
        let title = if section.is_empty() {
            "top level".to_string()
        } else {
            format!("`[{section}]`")
        };
        let _ = writeln!(out, "### {title}\n\n{about}\n");
        let _ = writeln!(out, "| key | default | unit | allowed | meaning |");
        let _ = writeln!(out, "|---|---|---|---|---|");
        for (k, name) in section_keys(section) {
            let default = lookup(&table, k.path)
                .map_or_else(|| "—".to_string(), |v| format!("`{}`", shown(v)));
            let unit = if k.unit.is_empty() { "—" } else { k.unit };
            let _ = writeln!(
                out,
                "| `{name}` | {default} | {unit} | {} | {} |",
                k.range, k.doc
            );
        }
        let _ = writeln!(out);
    }
    out
}

/// Every key of a scenario file as the types declare them (see
/// [`super::introspect`]).
///
/// # Errors
/// As [`super::introspect::fields`].
pub fn declared() -> Result<Vec<super::introspect::Field>, String> {
    super::introspect::fields::<Scenario>()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_include_and_exclude_their_ends_as_written() {
        assert!(closed(0.0, 1.0).contains(0.0) && closed(0.0, 1.0).contains(1.0));
        assert!(!above(0.0, 1.0).contains(0.0) && above(0.0, 1.0).contains(1.0));
        assert!(below(0.0, 0.5).contains(0.0) && !below(0.0, 0.5).contains(0.5));
        assert!(!closed(0.0, 1.0).contains(f64::NAN));
        assert_eq!(above(0.0, 1e6).to_string(), "(0, 1e6]");
        assert_eq!(closed(1e-4, 1.0).to_string(), "[1e-4, 1]");
    }
}
