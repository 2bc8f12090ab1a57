//! Scenario files: TOML, every key optional with the paper's robot and
//! conditions as defaults, unknown keys rejected.
//!
//! The key names and units are a contract (users' scenario files depend on
//! them): keys are added, never renamed. A bad file (unknown key, wrong type,
//! impossible value such as a negative radius or a zero duration) fails with
//! a [`ScenarioError`] that names the key.
//!
//! ```toml
//! seed = 1
//! [plant]
//! k_l = 7.608e-3          # rad/s per mm/s
//! k_r = 7.458e-3
//! tau_l_s = 0.10
//! tau_r_s = 0.10
//! r_l_mm = 146.0          # effective sprocket radii
//! r_r_mm = 146.438
//! gauge_mm = 600.0
//! [sonar]
//! noise_deg = 0.1         # 1-sigma heading noise the range noise is calibrated to
//! wall_distance_mm = 700.0
//! [identify]              # phase 1: along the wall, each track at base + amplitude*sin(2*pi*t/period)
//! duration_s = 60.0
//! base_mm_s = 20.0
//! amplitude_mm_s = 5.0
//! period_s = 16.0
//! identifier = "mrac"     # or "rls"
//! [drive]                 # phase 2: straight runs, sonars unused
//! mode = "hybrid"         # "hybrid" (the identified C_R), "cross_coupled" (C_R = 1), "independent"
//! # c_r = 1.003           # optional: force a C_R instead of identifying it
//! distance_mm = 4000.0
//! speed_mm_s = 100.0
//! runs = 10
//! ```
//!
//! Every other key of each section is documented on its field below; the
//! reference of every key — unit, allowed range, default, meaning — is the
//! table in [`keys`] (printed by `crosstrack scenario --defaults`, and
//! `docs/scenario.md`, which a test keeps equal to it).

pub mod introspect;
pub mod keys;

use std::fmt;
use std::string::{String, ToString};
use std::vec::Vec;

use crosstrack_core::cross_coupling::CrossCouplingConfig;
use crosstrack_core::independent::IndependentConfig;
use crosstrack_core::mrac::{AdaptationGain, MracConfig};
use crosstrack_core::rls::RlsConfig;
use crosstrack_core::supervisor::{Convergence, CrRange, ModelInput, SupervisorConfig};
use crosstrack_core::time::Duration;
use crosstrack_core::track_geometry::{EstimatorConfig, HeadingWalk};
use crosstrack_core::tracks::Tracks;
use serde::{Deserialize, Serialize};

use crate::plant::{
    DriveInput, DriveParams, Kink, LoadConfig, Mounting, OppositeWall, PlantConfig, SonarConfig,
    SpeedSlip, Terrain, WallShape, WallSide, range_noise_for_heading, speed_of_sound_mm_s,
};

/// A scenario file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Scenario {
    /// Seed of every random stream (plant noise, sonar, faults).
    pub seed: u64,
    /// The robot.
    pub plant: PlantSection,
    /// The wall and the sonars.
    pub sonar: SonarSection,
    /// Phase 1: identification along the wall.
    pub identify: IdentifySection,
    /// Phase 2: straight runs without the sonars.
    pub drive: DriveSection,
    /// Controller tuning.
    pub controller: ControllerSection,
    /// Which hardware stack the controller talks through.
    pub stack: StackSection,
    /// Injected faults (none by default).
    pub faults: FaultsSection,
}

impl Default for Scenario {
    fn default() -> Self {
        Self {
            seed: 1,
            plant: PlantSection::default(),
            sonar: SonarSection::default(),
            identify: IdentifySection::default(),
            drive: DriveSection::default(),
            controller: ControllerSection::default(),
            stack: StackSection::default(),
            faults: FaultsSection::default(),
        }
    }
}

/// `[faults]`: faults injected into any run, seeded from the scenario's
/// seed (see `crosstrack-faults` and `docs/reliability.md`). Every key
/// defaults to no fault. Times are on the phase's clock: the identification
/// phase and each straight run start at 0.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct FaultsSection {
    /// Probability that a sonar ping has no echo.
    pub sonar_dropout: f32,
    /// Probability that a ping's range is spurious (uniform 100–3 000 mm).
    pub sonar_spike_rate: f32,
    /// From this time on, s, the rear sonar repeats its last range.
    pub sonar_stuck_after_s: Option<f32>,
    /// Added to every range of the front sonar, mm (a biased sensor).
    pub sonar_bias_mm: f32,
    /// Pings reach the controller this much later than they were timed,
    /// ms (their timestamps stay true).
    pub sonar_delay_ms: f32,
    /// Probability that a ping reports the other sonar's last range.
    pub sonar_crosstalk_rate: f32,
    /// Probability that an encoder read glitches (a jump of 2²³ counts for
    /// that read).
    pub encoder_glitch_rate: f32,
    /// Register-level stack only: probability that a DG96 port operation
    /// (so the bus transaction it belongs to) fails.
    pub bus_error_rate: f32,
    /// `run --port` only: probability that a bit on the serial link is
    /// flipped, both directions.
    pub link_bit_error_rate: f32,
    /// Largest displacement of a control tick from its nominal instant, as
    /// a fraction of the period (`[0, 0.5)`).
    pub deadline_jitter: f32,
    /// Probability that a control tick is missed.
    pub missed_tick_rate: f32,
    /// A brown-out at this time of the first straight run, s: the
    /// controller reboots, loads the stored calibration, and waits for a
    /// fresh command.
    pub power_cut_at_s: Option<f32>,
}

/// `[faults]` as the injectors take them.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Faults {
    /// Sonar faults.
    pub sonar: crosstrack_faults::SonarFaults,
    /// Track-drive faults.
    pub drive: crosstrack_faults::DriveFaults,
    /// Bus faults (register level).
    pub bus: crosstrack_faults::BusFaults,
    /// Link faults (`run --port`).
    pub link_bit_error_rate: f32,
    /// Schedule faults.
    pub schedule: crosstrack_faults::ScheduleFaults,
    /// The brown-out, on the first straight run's clock.
    pub power_cut_at: Option<Duration>,
}

impl Faults {
    /// `true` when nothing is injected.
    #[must_use]
    pub fn none(&self) -> bool {
        *self == Self::default()
    }
}

/// `[stack]`: what the controller talks through.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StackSection {
    /// `"functional"`: the plant's drive loops through simulated hal drives;
    /// `"register"`: the HCTL-1100 drivers over the DG96 bus cycles on the
    /// 8255 model, to two emulated HCTL-1100s closing the motors' loops;
    /// `"pwm"`: two software drives (`crosstrack-pwm-drive`) closing the same
    /// motors' loops at the physics step through simulated PWM channels,
    /// direction pins and 16-bit counters.
    pub level: String,
    /// Which heading the identifier uses: `"sonar"` (the twin sonars' wall
    /// heading, every level) or `"imu"` (level `pwm` only: the simulated
    /// LSM6DSO's integrated gyro, `crosstrack-imu`). Default `"sonar"`.
    pub heading: String,
    /// `heading = "imu"`: the robot stands still this long at the start of
    /// the identification phase while the gyro learns its bias, s (`≥ 1`,
    /// the heading's minimum standstill). Default 2.
    pub imu_standstill_s: f32,
    /// The simulated gyro's bias (zero-rate level), °/s. Default 0.5 (the
    /// LSM6DSO's is within ±1).
    pub imu_bias_deg_s: f32,
    /// The simulated gyro's rate noise density, mdps/√Hz (`> 0`; the
    /// heading is told the same). Default 3.8 (the LSM6DSO's typical).
    pub imu_noise_mdps_rt_hz: f32,
}

impl Default for StackSection {
    fn default() -> Self {
        Self {
            level: "functional".to_string(),
            heading: "sonar".to_string(),
            imu_standstill_s: 2.0,
            imu_bias_deg_s: 0.5,
            imu_noise_mdps_rt_hz: 3.8,
        }
    }
}

/// The levels of `[stack] level`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum StackLevel {
    /// Simulated hal drives on the plant's drive loops.
    Functional,
    /// Drivers, bus cycles, board model and chip emulators.
    Register,
    /// Software drive loops on PWM, pins and counters (`crate::pwm`).
    Pwm,
}

/// `[plant]`: the robot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlantSection {
    /// Left drive-loop DC gain, rad/s per mm/s.
    pub k_l: f32,
    /// Right drive-loop DC gain, rad/s per mm/s.
    pub k_r: f32,
    /// Left drive-loop time constant, s.
    pub tau_l_s: f32,
    /// Right drive-loop time constant, s.
    pub tau_r_s: f32,
    /// Left effective sprocket radius, mm.
    pub r_l_mm: f32,
    /// Right effective sprocket radius, mm.
    pub r_r_mm: f32,
    /// Nominal sprocket radius the controller assumes, mm.
    pub nominal_radius_mm: f32,
    /// Gauge: distance between the track centre lines, mm.
    pub gauge_mm: f32,
    /// Vehicle mass, kg.
    pub mass_kg: f32,
    /// Ground: `"concrete"`, `"packed_soil"`, `"grass"` or `"sand"`.
    pub terrain: String,
    /// Override the terrain's rolling resistance (fraction of the weight).
    pub rolling_resistance: Option<f32>,
    /// Override the terrain's adhesion coefficient.
    pub adhesion: Option<f32>,
    /// Override the terrain's shear slip `i₀`.
    pub shear_slip: Option<f32>,
    /// Override the terrain's ICR expansion factor χ (skid steering; 1 = no skid).
    pub icr_expansion: Option<f32>,
    /// Override the terrain's body ICR offset, mm (lateral skid on turns).
    pub icr_offset_mm: Option<f32>,
    /// Constant extra resisting force on the left track, N.
    pub load_l_n: f32,
    /// Constant extra resisting force on the right track, N.
    pub load_r_n: f32,
    /// Standard deviation of the random resisting force on each track, N.
    pub load_noise_n: f32,
    /// Correlation time of the random force, s.
    pub load_noise_time_s: f32,
    /// Speed droop of the velocity loops per N of load, rad/s per N.
    pub droop_rad_s_per_n: f32,
    /// Encoder counts per sprocket revolution.
    pub encoder_counts_per_rev: u32,
    /// Physics step, ms.
    pub physics_step_ms: f32,
    /// Slip of the left track added per mm/s of its tread speed, s/mm
    /// (slip `i += c_v·|v|`; see `crate::plant::terrain`). Default 0 (slip
    /// from force only). A difference between the sides makes `C_R` depend
    /// on speed: 1e-5 s/mm more on the right lowers it by 8.1e-4 from 20 to
    /// 100 mm/s.
    pub speed_slip_l_s_per_mm: f32,
    /// The same for the right track, s/mm. Default 0.
    pub speed_slip_r_s_per_mm: f32,
    /// Slip of the left track added per mm/s² of its tread acceleration
    /// along its motion, s²/mm (`i += c_a·v̇`). Default 0.
    pub accel_slip_l_s2_per_mm: f32,
    /// The same for the right track, s²/mm. Default 0.
    pub accel_slip_r_s2_per_mm: f32,
}

impl Default for PlantSection {
    fn default() -> Self {
        let p = PlantConfig::default();
        Self {
            k_l: p.drive.left.k_rad_s_per_mm_s,
            k_r: p.drive.right.k_rad_s_per_mm_s,
            tau_l_s: p.drive.left.tau_s,
            tau_r_s: p.drive.right.tau_s,
            r_l_mm: p.radius_mm.left,
            r_r_mm: p.radius_mm.right,
            nominal_radius_mm: p.nominal_radius_mm,
            gauge_mm: p.gauge_mm,
            mass_kg: p.mass_kg,
            terrain: "concrete".to_string(),
            rolling_resistance: None,
            adhesion: None,
            shear_slip: None,
            icr_expansion: None,
            icr_offset_mm: None,
            load_l_n: p.load.constant_n.left,
            load_r_n: p.load.constant_n.right,
            load_noise_n: p.load.random_std_n,
            load_noise_time_s: p.load.random_time_s,
            droop_rad_s_per_n: p.drive.left.droop_rad_s_per_n,
            encoder_counts_per_rev: p.encoder_counts_per_rev,
            physics_step_ms: 1.0,
            speed_slip_l_s_per_mm: p.speed_slip.per_mm_s.left,
            speed_slip_r_s_per_mm: p.speed_slip.per_mm_s.right,
            accel_slip_l_s2_per_mm: p.speed_slip.per_mm_s2.left,
            accel_slip_r_s2_per_mm: p.speed_slip.per_mm_s2.right,
        }
    }
}

/// `[sonar]`: the wall and the sonars.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SonarSection {
    /// 1-σ heading noise per sonar pair, degrees; the range noise is
    /// calibrated to it.
    pub noise_deg: f32,
    /// Distance from the sensor faces to the wall at the start, mm.
    pub wall_distance_mm: f32,
    /// Wall side: `"left"` or `"right"`.
    pub wall_side: String,
    /// Distance between the sensors, mm.
    pub baseline_mm: f32,
    /// Distance from the body centre line to the sensor faces, mm.
    pub lateral_offset_mm: f32,
    /// Firing period of each sensor, ms (they alternate).
    pub period_ms: f32,
    /// Shortest range with an echo, mm.
    pub min_range_mm: f32,
    /// Longest range with an echo, mm.
    pub max_range_mm: f32,
    /// Beam half-angle, degrees.
    pub beam_half_angle_deg: f32,
    /// Probability that a ping has no echo.
    pub dropout: f32,
    /// Probability of a spurious echo.
    pub spurious: f32,
    /// Signed radius of curvature of the wall, mm. Absent or 0 (the
    /// default): straight. Positive: the wall bends away from the robot
    /// (its centre of curvature lies beyond it: a convex wall, the outside
    /// of a round pillar); negative: it bends towards the robot (the inside
    /// of a round room). Otherwise `|R| >= 1000`. The wall is tangent to the
    /// robot's start line at the start; over a chord `L` its sag is
    /// `L²/(8|R|)` (0.9 mm over 1.3 m at `|R| = 235 m`).
    pub wall_radius_mm: f32,
    /// Corners of a piecewise-straight wall, as `[x_mm, angle_deg]` pairs:
    /// at `x_mm` along the wall (from the start, ascending) it turns by
    /// `angle_deg`, positive away from the robot; each turn and the wall's
    /// direction after it within ±45°, at most 4 corners. Default: none.
    pub wall_kinks: Vec<[f32; 2]>,
    /// Amplitude of a sinusoidal waviness of the wall, mm, `A` in
    /// `A·sin(2π·x/λ)`. Default 0 (none).
    pub wall_wave_amplitude_mm: f32,
    /// Wavelength `λ` of the waviness, mm, at least 1. Default 2000.
    pub wall_wave_length_mm: f32,
    /// RMS roughness of the wall, mm: a random profile with a Gaussian
    /// correlation, drawn from the scenario's `seed` (every run meets the
    /// same wall). Default 0 (smooth).
    pub wall_roughness_mm: f32,
    /// Correlation length of the roughness, mm, at least 1. Default 200.
    pub wall_roughness_length_mm: f32,
    /// A second wall on the robot's other side, making a corridor
    /// (`[sonar.opposite_wall]`). Default: none.
    pub opposite_wall: Option<OppositeWallSection>,
    /// Air temperature, °C. The sensors convert time of flight with the
    /// speed of sound at 20 °C, so their ranges are scaled by
    /// `√(293.15/(273.15 + T))` (−0.17 % per °C above 20). Default 20 (no
    /// error).
    pub temperature_c: f32,
    /// The front sensor's mounting error, degrees: its beam is turned this
    /// much towards the robot's front from the body normal. Smaller in
    /// magnitude than `beam_half_angle_deg`. Default 0.
    pub front_mounting_angle_deg: f32,
    /// The rear sensor's mounting error, degrees (as
    /// `front_mounting_angle_deg`). Default 0.
    pub rear_mounting_angle_deg: f32,
    /// Incidence angle (beam to wall normal) from which echoes start to be
    /// lost to specular reflection, degrees, at most `beam_half_angle_deg`:
    /// the probability of losing an echo rises linearly from 0 here to 1 at
    /// `beam_half_angle_deg`. Default: absent (a sharp cut at
    /// `beam_half_angle_deg`).
    pub specular_onset_deg: Option<f32>,
}

/// `[sonar.opposite_wall]`: the corridor's other wall, on the side of the
/// robot opposite to `sonar.wall_side`. Its shape keys mean what the
/// `sonar.wall_*` keys mean for the first wall, in its own frame (a positive
/// radius or corner bends it away from the robot).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OppositeWallSection {
    /// Distance from where the sensor faces would be on that side (the
    /// mounting mirrored) to the wall at the start, mm. Default 700.
    pub distance_mm: f32,
    /// Signed radius of curvature, mm (0: straight). Default 0.
    pub radius_mm: f32,
    /// Corners, `[x_mm, angle_deg]` pairs. Default: none.
    pub kinks: Vec<[f32; 2]>,
    /// Waviness amplitude, mm. Default 0.
    pub wave_amplitude_mm: f32,
    /// Waviness wavelength, mm. Default 2000.
    pub wave_length_mm: f32,
    /// RMS roughness, mm (drawn from the scenario's `seed`, independently
    /// of the first wall's). Default 0.
    pub roughness_mm: f32,
    /// Correlation length of the roughness, mm. Default 200.
    pub roughness_length_mm: f32,
}

impl Default for OppositeWallSection {
    fn default() -> Self {
        let w = WallShape::STRAIGHT;
        Self {
            distance_mm: SonarConfig::default().wall_distance_mm,
            radius_mm: w.radius_mm,
            kinks: Vec::new(),
            wave_amplitude_mm: w.wave_amplitude_mm,
            wave_length_mm: w.wave_length_mm,
            roughness_mm: w.roughness_mm,
            roughness_length_mm: w.roughness_length_mm,
        }
    }
}

impl Default for SonarSection {
    fn default() -> Self {
        let s = SonarConfig::default();
        Self {
            noise_deg: 0.1,
            wall_distance_mm: s.wall_distance_mm,
            wall_side: "left".to_string(),
            baseline_mm: s.mounting.baseline_mm,
            lateral_offset_mm: s.mounting.lateral_offset_mm,
            #[allow(clippy::cast_precision_loss)]
            period_ms: s.period.as_micros() as f32 / 1000.0,
            min_range_mm: s.min_range_mm,
            max_range_mm: s.max_range_mm,
            beam_half_angle_deg: s.beam_half_angle_rad.to_degrees(),
            dropout: s.dropout,
            spurious: s.spurious,
            wall_radius_mm: s.wall.radius_mm,
            wall_kinks: Vec::new(),
            wall_wave_amplitude_mm: s.wall.wave_amplitude_mm,
            wall_wave_length_mm: s.wall.wave_length_mm,
            wall_roughness_mm: s.wall.roughness_mm,
            wall_roughness_length_mm: s.wall.roughness_length_mm,
            opposite_wall: None,
            temperature_c: 20.0,
            front_mounting_angle_deg: s.front_offset_rad.to_degrees(),
            rear_mounting_angle_deg: s.rear_offset_rad.to_degrees(),
            specular_onset_deg: None,
        }
    }
}

/// `[identify]`: phase 1, along the wall.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IdentifySection {
    /// Length of the identification run, s.
    pub duration_s: f32,
    /// Mean track command, mm/s.
    pub base_mm_s: f32,
    /// Amplitude of the sinusoidal part, mm/s.
    pub amplitude_mm_s: f32,
    /// Period of the sinusoid, s.
    pub period_s: f32,
    /// `"joint"` (the default: `C_R` and the effective gauge together, from
    /// every heading and every motion of a weave,
    /// `crosstrack_core::track_geometry`; it needs no gauge, so a
    /// controller told the nominal one is not biased by skid steering),
    /// `"mrac"` (the paper's) or `"rls"` (the paper's model, least squares)
    /// — these two identify `B_p` on the straight run and need the gauge
    /// known.
    pub identifier: String,
    /// Weave of the identification run: the tracks are commanded
    /// `∓ weave_mm_s·cos(2πt/weave_period_s)` apart about their common
    /// speed, so that the heading swings (±3° on the paper's robot at 8 mm/s)
    /// and the gauge is excited as well as `C_R`, mm/s. Default: 8 for
    /// `"joint"` along the wall (0 out and back: the turn excites the
    /// gauge), 0 (the paper's straight run) for `"mrac"` and `"rls"`,
    /// which describe straight driving only.
    pub weave_mm_s: Option<f32>,
    /// Period of the weave, s.
    pub weave_period_s: f32,
    /// Whether an identification that never met the convergence condition
    /// is applied at its end (the supervisor's `fix_unconverged`). Default:
    /// `false` for `"joint"` (its reported std is honest: an unconverged
    /// estimate is refused, the runs keep `C_R = 1` and say why), `true` for
    /// `"mrac"` and `"rls"` (the paper's procedure applies the final
    /// estimate).
    pub apply_unconverged: Option<bool>,
    /// How convergence is judged: `"tolerance"` (the identifier's std at
    /// most `c_r_tolerance`: an accuracy asked for, the paper's procedure)
    /// or `"settled"` (relative to the identifier's own uncertainty: over
    /// the last 10 s the estimate moved by at most one of its standard
    /// deviations while its model bound shrank, and its std is within 1.5 times
    /// its model bound; `crosstrack_core::supervisor::Convergence`).
    /// Default: `"settled"` for `"joint"`, `"tolerance"` for `"mrac"` and
    /// `"rls"`.
    pub convergence: Option<String>,
    /// The heading random walk the joint estimator assumes, rad² per mm
    /// driven (optional: by default it learns the level from the headings
    /// among `crosstrack_core::track_geometry::WALK_GRID_PER_MM`). A level
    /// measured on earlier runs of the robot; the experiments give the
    /// plant's to compute the bound.
    pub walk_rad2_per_mm: Option<f32>,
    /// The identification manoeuvre: `"along"` (the default: the paper's
    /// run along the wall, `duration_s` long) or `"out_and_back"` (needs
    /// `"joint"`: `duration_s` out along the wall, a spot turn of π, and
    /// back to the start along the same wall with the sonars facing the
    /// body's other side; heading closures cancel the wall's shape,
    /// `crosstrack_core::out_and_back`).
    pub protocol: String,
    /// Track speed of the out-and-back protocol's spot turn, mm/s (the last
    /// 0.1·π of it at a fifth of this, until the sonars see the wall
    /// parallel again).
    pub turn_mm_s: f32,
    /// The accuracy asked of the identification against the wall, as an
    /// absolute `C_R` tolerance: a wall whose shape may bias `C_R` by more
    /// is flagged and nothing is stored (`None`: 0.3 of the identifier's own
    /// std).
    pub wall_tolerance_c_r: Option<f32>,
    /// MRAC model gain `k`, 1/s.
    pub mrac_k: f32,
    /// MRAC normalised adaptation rate `γ`, 1/s (ignored when `mrac_k1` is set).
    pub mrac_gamma: f32,
    /// MRAC raw adaptation gain `k_1` as in the paper, 1/rad² (optional).
    pub mrac_k1: Option<f32>,
    /// MRAC burn-in before averaging `B_s`, s.
    pub mrac_burn_in_s: f32,
    /// Convergence when the identifier's `std(C_R)` is at most this.
    pub c_r_tolerance: f32,
    /// Earliest convergence, s.
    pub min_time_s: f32,
    /// RLS heading random walk, rad²/s (see
    /// `RlsConfig::heading_diffusion_rad2_per_s`). The default, 1e-8, is what
    /// the plant's default random load does at the identification speed: a
    /// 20 N (0.5 s) load changes each track's slip by σ_i = 2.2e-3, i.e.
    /// heading-rate noise σ_ω = √2·20 mm/s·σ_i/b = 1.0e-4 rad/s, a random
    /// walk of 2σ_ω²·τ = 1.1e-8 rad²/s. With it the RLS's reported std
    /// matches its spread over seeds; with 0 it understates it about 2×.
    pub rls_heading_diffusion: f32,
    /// The identifier's model input `u`: `"measured"` (from the encoder
    /// speeds, immune to drive-loop droop) or `"reference"` (from the
    /// commands, as the paper writes Eq. 8).
    pub model_input: String,
    /// Whether an identification that gives no usable `C_R` (nothing
    /// identified, or too uncertain to store: the runs then use `C_R = 1`)
    /// makes the run fail (exit status 1 of `crosstrack run`).
    pub required: bool,
}

impl Default for IdentifySection {
    fn default() -> Self {
        let m = MracConfig::default();
        let gamma = match m.gain {
            AdaptationGain::Normalised { gamma_per_s } => gamma_per_s,
            AdaptationGain::Raw { .. } => 0.2,
        };
        let s = SupervisorConfig::default();
        Self {
            duration_s: 60.0,
            base_mm_s: 20.0,
            amplitude_mm_s: 5.0,
            period_s: 16.0,
            identifier: "joint".to_string(),
            weave_mm_s: None,
            weave_period_s: 16.0,
            apply_unconverged: None,
            convergence: None,
            walk_rad2_per_mm: None,
            protocol: "along".to_string(),
            turn_mm_s: 100.0,
            wall_tolerance_c_r: None,
            mrac_k: m.k_per_s,
            mrac_gamma: gamma,
            mrac_k1: None,
            mrac_burn_in_s: m.burn_in.as_secs_f32(),
            c_r_tolerance: s.c_r_tolerance,
            min_time_s: s.min_identification.as_secs_f32(),
            model_input: "measured".to_string(),
            rls_heading_diffusion: 1e-8,
            required: true,
        }
    }
}

/// `[drive]`: phase 2, straight runs without the sonars.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DriveSection {
    /// `"hybrid"` (the identified `C_R`), `"cross_coupled"` (`C_R = 1`), or
    /// `"independent"` (the paper's proportional baseline).
    pub mode: String,
    /// Force this `C_R` instead of identifying it (hybrid) or of 1
    /// (cross_coupled).
    pub c_r: Option<f32>,
    /// Length of each run, mm (measured by the encoders).
    pub distance_mm: f32,
    /// Cruise speed, mm/s.
    pub speed_mm_s: f32,
    /// Number of runs.
    pub runs: u32,
    /// Acceleration of the command ramps, mm/s².
    pub accel_mm_s2: f32,
    /// Start-up transient excluded from the mean speed difference, s.
    pub transient_s: f32,
}

impl Default for DriveSection {
    fn default() -> Self {
        Self {
            mode: "hybrid".to_string(),
            c_r: None,
            distance_mm: 4000.0,
            speed_mm_s: 100.0,
            runs: 10,
            accel_mm_s2: 200.0,
            transient_s: 2.0,
        }
    }
}

/// `[controller]`: tuning.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerSection {
    /// Cross-coupled loop proportional gain (dimensionless).
    pub kp: f32,
    /// Cross-coupled loop integral gain, 1/s.
    pub ki_per_s: f32,
    /// Independent baseline proportional gain (dimensionless).
    pub independent_kp: f32,
    /// Largest drive-loop command, mm/s.
    pub command_limit_mm_s: f32,
    /// Control period, ms.
    pub period_ms: f32,
    /// The gauge the controller believes, mm (odometry and the orientation
    /// model); default: `plant.gauge_mm`. Skid steering makes the effective
    /// gauge `χ·b` (see `plant.icr_expansion`).
    pub gauge_mm: Option<f32>,
    /// Where the controller's drive-loop gains `K_L`, `K_R` and time
    /// constants come from: `"fitted"` (the default: least squares on a
    /// short excitation run of the plant before anything else, what a user
    /// can do; see `crate::knowledge`) or `"plant"` (the plant's own
    /// `plant.k_l`, `k_r`, `tau_l_s`, `tau_r_s`: the truth, for experiments
    /// that compare against it).
    pub drive_gains: String,
    /// The sonars' range noise the controller believes, 1-σ per echo, mm:
    /// what the twin-sonar estimator reports each heading's std from
    /// (`crate::devices::sonar_estimator`). The default is the sensor's
    /// published accuracy, `crosstrack_sonar::SonarConfig::default()`
    /// (1.037 mm: the paper's 0.1° of heading over the 840 mm pair), not
    /// the plant's `sonar.noise_deg`: a user reads a datasheet, and the
    /// joint estimator learns from the innovations how far off it is.
    pub sonar_range_std_mm: f32,
}

impl Default for ControllerSection {
    fn default() -> Self {
        let c = CrossCouplingConfig::default();
        Self {
            kp: c.kp,
            ki_per_s: c.ki_per_s,
            independent_kp: IndependentConfig::default().kp,
            command_limit_mm_s: c.command_limit_mm_s,
            period_ms: 30.0,
            gauge_mm: None,
            drive_gains: "fitted".to_string(),
            sonar_range_std_mm: crosstrack_sonar::SonarConfig::default().range_std_mm,
        }
    }
}

/// Why a scenario was refused. The message always names the key.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ScenarioError {
    /// The file is not valid TOML, has an unknown key, or a value of the wrong type.
    Parse {
        /// The key path, e.g. `plant.r_l_mm` (empty for a syntax error before any key).
        key: String,
        /// The parser's message, with line and column.
        message: String,
    },
    /// A value is impossible.
    Invalid {
        /// The key path.
        key: &'static str,
        /// What is wrong, with the value.
        reason: String,
    },
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Parse { key, message } if key.is_empty() || key == "." => {
                write!(f, "scenario: {message}")
            }
            Self::Parse { key, message } => write!(f, "scenario key `{key}`: {message}"),
            Self::Invalid { key, reason } => write!(f, "scenario key `{key}`: {reason}"),
        }
    }
}

impl std::error::Error for ScenarioError {}

/// The modes of `[drive] mode`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DriveMode {
    /// Identify `C_R`, then drive with it.
    Hybrid,
    /// Cross-coupling with `C_R = 1` (or the forced value).
    CrossCoupled,
    /// The independent proportional baseline.
    Independent,
}

/// Where the controller's drive gains come from (`[controller] drive_gains`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DriveGains {
    /// Fitted on an excitation run of the plant.
    Fitted,
    /// The plant's own.
    Plant,
}

/// The manoeuvres of `[identify] protocol`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Protocol {
    /// Along the wall (the paper's).
    Along,
    /// Out along the wall, a spot turn, back along it.
    OutAndBack,
}

/// The identifiers of `[identify] identifier`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum IdentifierKind {
    /// The paper's MRAC.
    Mrac,
    /// Recursive least squares.
    Rls,
    /// The joint estimator of `C_R` and the effective gauge.
    Joint,
}

fn invalid(key: &'static str, reason: impl Into<String>) -> ScenarioError {
    ScenarioError::Invalid {
        key,
        reason: reason.into(),
    }
}

fn positive(key: &'static str, x: f32) -> Result<f32, ScenarioError> {
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        Err(invalid(key, format!("must be a positive number (got {x})")))
    }
}

fn non_negative(key: &'static str, x: f32) -> Result<f32, ScenarioError> {
    if x.is_finite() && x >= 0.0 {
        Ok(x)
    } else {
        Err(invalid(key, format!("must be zero or positive (got {x})")))
    }
}

fn finite(key: &'static str, x: f32) -> Result<f32, ScenarioError> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(invalid(key, format!("must be a finite number (got {x})")))
    }
}

fn probability(key: &'static str, x: f32) -> Result<f32, ScenarioError> {
    if (0.0..=1.0).contains(&x) {
        Ok(x)
    } else {
        Err(invalid(
            key,
            format!("must be a probability in [0, 1] (got {x})"),
        ))
    }
}

fn millis(key: &'static str, ms: f32) -> Result<Duration, ScenarioError> {
    positive(key, ms)?;
    Duration::from_secs_f32(ms / 1000.0)
        .filter(|d| !d.is_zero())
        .ok_or_else(|| invalid(key, format!("must be at least 1 µs (got {ms} ms)")))
}

fn seconds(key: &'static str, s: f32) -> Result<Duration, ScenarioError> {
    millis(key, s * 1000.0)
}

/// A mounting error in degrees as radians, smaller in magnitude than the
/// beam half-angle `beam_deg`.
fn mounting_angle(key: &'static str, deg: f32, beam_deg: f32) -> Result<f32, ScenarioError> {
    if deg.is_finite() && deg.abs() < beam_deg {
        Ok(deg.to_radians())
    } else {
        Err(invalid(
            key,
            format!("must be within ±sonar.beam_half_angle_deg = {beam_deg} (got {deg})"),
        ))
    }
}

/// The keys of one wall's shape, for error messages.
struct WallKeys {
    radius_mm: &'static str,
    kinks: &'static str,
    wave_amplitude_mm: &'static str,
    wave_length_mm: &'static str,
    roughness_mm: &'static str,
    roughness_length_mm: &'static str,
}

/// One wall's shape keys, as written in the file.
struct WallKeyValues<'a> {
    radius_mm: f32,
    kinks: &'a [[f32; 2]],
    wave_amplitude_mm: f32,
    wave_length_mm: f32,
    roughness_mm: f32,
    roughness_length_mm: f32,
}

impl WallKeyValues<'_> {
    /// The shape, its roughness drawn from `seed`.
    fn shape(&self, keys: &WallKeys, seed: u64) -> Result<WallShape, ScenarioError> {
        let mut kinks = [None; crate::plant::wall::MAX_KINKS];
        if self.kinks.len() > kinks.len() {
            return Err(invalid(
                keys.kinks,
                format!("at most {} corners (got {})", kinks.len(), self.kinks.len()),
            ));
        }
        for (slot, &[at_mm, angle_deg]) in kinks.iter_mut().zip(self.kinks) {
            *slot = Some(Kink {
                at_mm,
                angle_rad: angle_deg.to_radians(),
            });
        }
        let shape = WallShape {
            radius_mm: self.radius_mm,
            kinks,
            wave_amplitude_mm: self.wave_amplitude_mm,
            wave_length_mm: self.wave_length_mm,
            roughness_mm: self.roughness_mm,
            roughness_length_mm: self.roughness_length_mm,
            roughness_seed: seed,
        };
        shape.validate().map_err(|field| {
            let (key, rule) = match field {
                "radius_mm" => (keys.radius_mm, "0 (straight) or at least 1000 in magnitude"),
                "kinks" => (
                    keys.kinks,
                    "finite [x_mm, angle_deg] pairs, x ascending, each turn and the direction after it within ±45°",
                ),
                "wave_amplitude_mm" => (keys.wave_amplitude_mm, "zero or positive"),
                "wave_length_mm" => (keys.wave_length_mm, "at least 1"),
                "roughness_mm" => (keys.roughness_mm, "zero or positive"),
                _ => (keys.roughness_length_mm, "at least 1"),
            };
            invalid(key, format!("must be {rule}"))
        })?;
        Ok(shape)
    }
}

/// Seed streams of the walls' roughness (the scenario's seed mixed with these).
const ROUGH_NEAR: u64 = 0x5741_4C4C_0001;
const ROUGH_OPPOSITE: u64 = 0x5741_4C4C_0002;

impl Scenario {
    /// The shape of the wall on `sonar.wall_side`.
    ///
    /// # Errors
    /// [`ScenarioError::Invalid`] naming the bad `sonar.wall_*` key.
    pub fn wall_shape(&self) -> Result<WallShape, ScenarioError> {
        let s = &self.sonar;
        WallKeyValues {
            radius_mm: s.wall_radius_mm,
            kinks: &s.wall_kinks,
            wave_amplitude_mm: s.wall_wave_amplitude_mm,
            wave_length_mm: s.wall_wave_length_mm,
            roughness_mm: s.wall_roughness_mm,
            roughness_length_mm: s.wall_roughness_length_mm,
        }
        .shape(
            &WallKeys {
                radius_mm: "sonar.wall_radius_mm",
                kinks: "sonar.wall_kinks",
                wave_amplitude_mm: "sonar.wall_wave_amplitude_mm",
                wave_length_mm: "sonar.wall_wave_length_mm",
                roughness_mm: "sonar.wall_roughness_mm",
                roughness_length_mm: "sonar.wall_roughness_length_mm",
            },
            self.seed ^ ROUGH_NEAR,
        )
    }

    /// The corridor's other wall, if any.
    ///
    /// # Errors
    /// [`ScenarioError::Invalid`] naming the bad `sonar.opposite_wall` key.
    pub fn opposite_wall(&self) -> Result<Option<OppositeWall>, ScenarioError> {
        let Some(w) = &self.sonar.opposite_wall else {
            return Ok(None);
        };
        let shape = WallKeyValues {
            radius_mm: w.radius_mm,
            kinks: &w.kinks,
            wave_amplitude_mm: w.wave_amplitude_mm,
            wave_length_mm: w.wave_length_mm,
            roughness_mm: w.roughness_mm,
            roughness_length_mm: w.roughness_length_mm,
        }
        .shape(
            &WallKeys {
                radius_mm: "sonar.opposite_wall.radius_mm",
                kinks: "sonar.opposite_wall.kinks",
                wave_amplitude_mm: "sonar.opposite_wall.wave_amplitude_mm",
                wave_length_mm: "sonar.opposite_wall.wave_length_mm",
                roughness_mm: "sonar.opposite_wall.roughness_mm",
                roughness_length_mm: "sonar.opposite_wall.roughness_length_mm",
            },
            self.seed ^ ROUGH_OPPOSITE,
        )?;
        Ok(Some(OppositeWall {
            distance_mm: positive("sonar.opposite_wall.distance_mm", w.distance_mm)?,
            shape,
        }))
    }

    /// Parses and validates a scenario file.
    ///
    /// # Errors
    /// [`ScenarioError`] naming the first bad key.
    pub fn from_toml(text: &str) -> Result<Self, ScenarioError> {
        let de = toml::Deserializer::parse(text).map_err(|e| ScenarioError::Parse {
            key: String::new(),
            message: e.to_string(),
        })?;
        let scenario: Self =
            serde_path_to_error::deserialize(de).map_err(|e| ScenarioError::Parse {
                key: e.path().to_string(),
                message: e.inner().to_string(),
            })?;
        scenario.validate()?;
        Ok(scenario)
    }

    /// The scenario as TOML (every key, with its value).
    ///
    /// # Errors
    /// Never for a valid scenario; the serializer's message otherwise.
    pub fn to_toml(&self) -> Result<String, String> {
        toml::to_string(self).map_err(|e| e.to_string())
    }

    /// Checks every value.
    ///
    /// # Errors
    /// [`ScenarioError::Invalid`] naming the first bad key.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        keys::check(self)?;
        let c_r_true = self.plant_config()?.c_r_true();
        let range = self.supervisor_config()?.c_r_range;
        if !(c_r_true >= range.min && c_r_true <= range.max) {
            return Err(invalid(
                "plant.r_r_mm",
                format!(
                    "with plant.r_l_mm = {} mm and plant.r_r_mm = {} mm the true C_R is {c_r_true:.5}, \
                     outside [{}, {}], the range the identifier searches and the controller compensates",
                    self.plant.r_l_mm, self.plant.r_r_mm, range.min, range.max
                ),
            ));
        }
        self.stack_level()?;
        self.heading_source()?;
        self.imu_model()?;
        self.drive_mode()?;
        self.identifier_kind()?;
        self.weave_mm_s()?;
        self.apply_unconverged()?;
        self.estimator_config(self.controller_gauge_mm()?)?;
        self.protocol()?;
        positive("identify.turn_mm_s", self.identify.turn_mm_s)?;
        if let Some(t) = self.identify.wall_tolerance_c_r {
            positive("identify.wall_tolerance_c_r", t)?;
        }
        self.mrac_config()?;
        self.rls_config()?;
        self.supervisor_config()?;
        self.coupling_config()?;
        let i = &self.identify;
        positive("identify.duration_s", i.duration_s)?;
        finite("identify.base_mm_s", i.base_mm_s)?;
        non_negative("identify.amplitude_mm_s", i.amplitude_mm_s)?;
        positive("identify.period_s", i.period_s)?;
        positive("identify.weave_period_s", i.weave_period_s)?;
        let d = &self.drive;
        if let Some(c) = d.c_r {
            let range = self.supervisor_config()?.c_r_range;
            if !(c.is_finite() && c >= range.min && c <= range.max) {
                return Err(invalid(
                    "drive.c_r",
                    format!("must be in [{}, {}] (got {c})", range.min, range.max),
                ));
            }
        }
        positive("drive.distance_mm", d.distance_mm)?;
        positive("drive.speed_mm_s", d.speed_mm_s)?;
        if d.speed_mm_s > self.controller.command_limit_mm_s {
            return Err(invalid(
                "drive.speed_mm_s",
                format!(
                    "exceeds controller.command_limit_mm_s ({})",
                    self.controller.command_limit_mm_s
                ),
            ));
        }
        if d.runs == 0 {
            return Err(invalid("drive.runs", "must be at least 1"));
        }
        positive("drive.accel_mm_s2", d.accel_mm_s2)?;
        non_negative("drive.transient_s", d.transient_s)?;
        self.independent_config()?;
        millis("controller.period_ms", self.controller.period_ms)?;
        self.controller_gauge_mm()?;
        self.drive_gains()?;
        self.sonar_range_std_mm()?;
        self.faults_config()?;
        Ok(())
    }

    /// `[faults]`, checked.
    ///
    /// # Errors
    /// [`ScenarioError::Invalid`] for a probability outside `[0, 1]`, a
    /// jitter outside `[0, 0.5)`, or a negative or non-finite time.
    pub fn faults_config(&self) -> Result<Faults, ScenarioError> {
        let f = &self.faults;
        let time = |key, s: Option<f32>| -> Result<Option<Duration>, ScenarioError> {
            s.map(|s| {
                non_negative(key, s)?;
                Duration::from_secs_f32(s)
                    .ok_or_else(|| invalid(key, format!("too large (got {s} s)")))
            })
            .transpose()
        };
        let stuck_after = time("faults.sonar_stuck_after_s", f.sonar_stuck_after_s)?;
        let jitter = f.deadline_jitter;
        if !(jitter.is_finite() && (0.0..0.5).contains(&jitter)) {
            return Err(invalid(
                "faults.deadline_jitter",
                format!("must be in [0, 0.5) of the period (got {jitter})"),
            ));
        }
        Ok(Faults {
            sonar: crosstrack_faults::SonarFaults {
                dropout: probability("faults.sonar_dropout", f.sonar_dropout)?,
                spike_rate: probability("faults.sonar_spike_rate", f.sonar_spike_rate)?,
                stuck_after: stuck_after
                    .map(|d| crosstrack_core::time::Instant::ZERO.saturating_add(d)),
                stuck_sensor: stuck_after.map(|_| crosstrack_hal::orientation::SonarId::Rear),
                bias_front_mm: finite("faults.sonar_bias_mm", f.sonar_bias_mm)?,
                delay: if f.sonar_delay_ms == 0.0 {
                    Duration::ZERO
                } else {
                    millis("faults.sonar_delay_ms", f.sonar_delay_ms)?
                },
                crosstalk_rate: probability("faults.sonar_crosstalk_rate", f.sonar_crosstalk_rate)?,
                ..crosstrack_faults::SonarFaults::default()
            },
            drive: crosstrack_faults::DriveFaults {
                encoder_glitch_rate: probability(
                    "faults.encoder_glitch_rate",
                    f.encoder_glitch_rate,
                )?,
                ..crosstrack_faults::DriveFaults::default()
            },
            bus: crosstrack_faults::BusFaults {
                error_rate: probability("faults.bus_error_rate", f.bus_error_rate)?,
                ..crosstrack_faults::BusFaults::default()
            },
            link_bit_error_rate: probability("faults.link_bit_error_rate", f.link_bit_error_rate)?,
            schedule: crosstrack_faults::ScheduleFaults {
                jitter,
                missed_tick_rate: probability("faults.missed_tick_rate", f.missed_tick_rate)?,
            },
            power_cut_at: time("faults.power_cut_at_s", f.power_cut_at_s)?,
        })
    }

    /// `[drive] mode`.
    ///
    /// # Errors
    /// [`ScenarioError::Invalid`] for an unknown mode.
    pub fn drive_mode(&self) -> Result<DriveMode, ScenarioError> {
        match self.drive.mode.as_str() {
            "hybrid" => Ok(DriveMode::Hybrid),
            "cross_coupled" => Ok(DriveMode::CrossCoupled),
            "independent" => Ok(DriveMode::Independent),
            other => Err(invalid(
                "drive.mode",
                format!(
                    "unknown mode `{other}` (expected `hybrid`, `cross_coupled` or `independent`)"
                ),
            )),
        }
    }

    /// `[controller] drive_gains`.
    ///
    /// # Errors
    /// [`ScenarioError::Invalid`] for an unknown source.
    pub fn drive_gains(&self) -> Result<DriveGains, ScenarioError> {
        match self.controller.drive_gains.as_str() {
            "fitted" => Ok(DriveGains::Fitted),
            "plant" => Ok(DriveGains::Plant),
            other => Err(invalid(
                "controller.drive_gains",
                format!("unknown source `{other}` (expected `fitted` or `plant`)"),
            )),
        }
    }

    /// `[stack] heading` as the executive takes it.
    ///
    /// # Errors
    /// [`ScenarioError::Invalid`] for an unknown source, or `"imu"` at a
    /// level without the IMU model.
    pub fn heading_source(&self) -> Result<crosstrack_executive::HeadingSource, ScenarioError> {
        use crosstrack_executive::HeadingSource;
        match self.stack.heading.as_str() {
            "sonar" => Ok(HeadingSource::Sonar),
            "imu" if self.stack_level()? == StackLevel::Pwm => Ok(HeadingSource::Sensor),
            "imu" => Err(invalid(
                "stack.heading",
                "the IMU is simulated at level `pwm` only",
            )),
            other => Err(invalid(
                "stack.heading",
                format!("unknown heading `{other}` (expected `sonar` or `imu`)"),
            )),
        }
    }

    /// `[stack] imu_*` as the pwm stack's gyro model takes them.
    ///
    /// # Errors
    /// [`ScenarioError::Invalid`] naming the bad key.
    pub fn imu_model(&self) -> Result<crate::pwm::ImuModel, ScenarioError> {
        let st = &self.stack;
        if !(st.imu_standstill_s.is_finite() && st.imu_standstill_s >= 1.0) {
            return Err(invalid(
                "stack.imu_standstill_s",
                "must be at least 1 s (the heading's minimum standstill)",
            ));
        }
        finite("stack.imu_bias_deg_s", st.imu_bias_deg_s)?;
        positive("stack.imu_noise_mdps_rt_hz", st.imu_noise_mdps_rt_hz)?;
        Ok(crate::pwm::ImuModel {
            bias_rad_s: st.imu_bias_deg_s.to_radians(),
            noise_density_rad_s_rt_hz: (st.imu_noise_mdps_rt_hz * 1e-3).to_radians(),
            ..crate::pwm::ImuModel::default()
        })
    }

    /// The identification phase's standstill before its command, s: the
    /// IMU's (`[stack] imu_standstill_s`) when it is the heading, else 0.
    ///
    /// # Errors
    /// As [`Scenario::heading_source`] and [`Scenario::imu_model`].
    pub fn identify_standstill_s(&self) -> Result<f32, ScenarioError> {
        Ok(match self.heading_source()? {
            crosstrack_executive::HeadingSource::Sensor => {
                self.imu_model()?;
                self.stack.imu_standstill_s
            }
            _ => 0.0,
        })
    }

    /// `[stack] level`.
    ///
    /// # Errors
    /// [`ScenarioError::Invalid`] for an unknown level.
    pub fn stack_level(&self) -> Result<StackLevel, ScenarioError> {
        match self.stack.level.as_str() {
            "functional" => Ok(StackLevel::Functional),
            "register" => Ok(StackLevel::Register),
            "pwm" => Ok(StackLevel::Pwm),
            other => Err(invalid(
                "stack.level",
                format!("unknown level `{other}` (expected `functional`, `register` or `pwm`)"),
            )),
        }
    }

    /// `[identify] identifier`.
    ///
    /// # Errors
    /// [`ScenarioError::Invalid`] for an unknown identifier.
    pub fn identifier_kind(&self) -> Result<IdentifierKind, ScenarioError> {
        match self.identify.identifier.as_str() {
            "mrac" => Ok(IdentifierKind::Mrac),
            "rls" => Ok(IdentifierKind::Rls),
            "joint" => Ok(IdentifierKind::Joint),
            other => Err(invalid(
                "identify.identifier",
                format!("unknown identifier `{other}` (expected `joint`, `mrac` or `rls`)"),
            )),
        }
    }

    /// `[identify] protocol`.
    ///
    /// # Errors
    /// [`ScenarioError::Invalid`] for an unknown protocol, or out and back
    /// with an identifier other than `"joint"` (the closures feed the joint
    /// estimator).
    pub fn protocol(&self) -> Result<Protocol, ScenarioError> {
        match self.identify.protocol.as_str() {
            "along" => Ok(Protocol::Along),
            "out_and_back" if self.identifier_kind()? == IdentifierKind::Joint => {
                Ok(Protocol::OutAndBack)
            }
            "out_and_back" => Err(invalid(
                "identify.protocol",
                "out_and_back closes heading loops for the joint estimator: \
                 it needs identifier = \"joint\"",
            )),
            other => Err(invalid(
                "identify.protocol",
                format!("unknown protocol `{other}` (expected `along` or `out_and_back`)"),
            )),
        }
    }

    /// The identification run's weave amplitude, mm/s (`[identify]
    /// weave_mm_s`, or its default for the identifier).
    ///
    /// # Errors
    /// [`ScenarioError::Invalid`] for an unknown identifier, a negative or
    /// non-finite amplitude, or a weave with an identifier of `B_p`.
    pub fn weave_mm_s(&self) -> Result<f32, ScenarioError> {
        let kind = self.identifier_kind()?;
        match self.identify.weave_mm_s {
            // Out and back needs no weave (the turn shows the gauge), and
            // one would move the beams' wall points apart between the legs.
            None => Ok(
                if kind == IdentifierKind::Joint && self.protocol()? == Protocol::Along {
                    8.0
                } else {
                    0.0
                },
            ),
            Some(w) if !(w.is_finite() && w >= 0.0) => Err(invalid(
                "identify.weave_mm_s",
                "must be a finite amplitude >= 0",
            )),
            Some(w) if w > 0.0 && kind != IdentifierKind::Joint => Err(invalid(
                "identify.weave_mm_s",
                "the `mrac` and `rls` identifiers describe straight driving only: \
                 a weave needs identifier = \"joint\"",
            )),
            Some(w) => Ok(w),
        }
    }

    /// Whether an unconverged identification is applied (`[identify]
    /// apply_unconverged`, or its default for the identifier).
    ///
    /// # Errors
    /// [`ScenarioError::Invalid`] for an unknown identifier.
    pub fn apply_unconverged(&self) -> Result<bool, ScenarioError> {
        let joint = self.identifier_kind()? == IdentifierKind::Joint;
        Ok(self.identify.apply_unconverged.unwrap_or(!joint))
    }

    /// The joint estimator's configuration for a controller that believes
    /// the gauge `nominal_gauge_mm` (mm): the walk level learnt, or known
    /// (`[identify] walk_rad2_per_mm`).
    ///
    /// # Errors
    /// [`ScenarioError::Invalid`] for a walk level that is negative or not
    /// finite.
    pub fn estimator_config(
        &self,
        nominal_gauge_mm: f32,
    ) -> Result<EstimatorConfig, ScenarioError> {
        Ok(match self.identify.walk_rad2_per_mm {
            None => EstimatorConfig::new(nominal_gauge_mm),
            Some(w) => EstimatorConfig::with_known_walk(
                nominal_gauge_mm,
                HeadingWalk {
                    per_mm: non_negative("identify.walk_rad2_per_mm", w)?,
                    ..HeadingWalk::NONE
                },
            ),
        })
    }

    /// The convergence rule (`[identify] convergence`, or its default for
    /// the identifier).
    ///
    /// # Errors
    /// [`ScenarioError::Invalid`] for an unknown identifier or rule.
    pub fn convergence(&self) -> Result<Convergence, ScenarioError> {
        let joint = self.identifier_kind()? == IdentifierKind::Joint;
        let rule = self.identify.convergence.as_deref().unwrap_or(if joint {
            "settled"
        } else {
            "tolerance"
        });
        match rule {
            "settled" => Ok(Convergence::SETTLED),
            "tolerance" => Ok(Convergence::Tolerance),
            other => Err(invalid(
                "identify.convergence",
                format!("unknown rule `{other}` (expected `settled` or `tolerance`)"),
            )),
        }
    }

    /// The plant's configuration.
    ///
    /// # Errors
    /// [`ScenarioError::Invalid`] naming the first bad `[plant]` or `[sonar]` key.
    pub fn plant_config(&self) -> Result<PlantConfig, ScenarioError> {
        let p = &self.plant;
        let s = &self.sonar;
        let preset = Terrain::preset(&p.terrain).ok_or_else(|| {
            invalid(
                "plant.terrain",
                format!(
                    "unknown terrain `{}` (expected one of {:?})",
                    p.terrain,
                    Terrain::PRESETS
                ),
            )
        })?;
        let terrain = Terrain {
            rolling_resistance: p.rolling_resistance.unwrap_or(preset.rolling_resistance),
            adhesion: p.adhesion.unwrap_or(preset.adhesion),
            shear_slip: p.shear_slip.unwrap_or(preset.shear_slip),
            icr_expansion: p.icr_expansion.unwrap_or(preset.icr_expansion),
            icr_offset_mm: p.icr_offset_mm.unwrap_or(preset.icr_offset_mm),
        };
        terrain.validate().map_err(|field| {
            let key = match field {
                "rolling_resistance" => "plant.rolling_resistance",
                "adhesion" => "plant.adhesion",
                "shear_slip" => "plant.shear_slip",
                "icr_expansion" => "plant.icr_expansion",
                _ => "plant.icr_offset_mm",
            };
            invalid(
                key,
                format!("not physical for this terrain (got {terrain:?})"),
            )
        })?;
        let wall_side = match s.wall_side.as_str() {
            "left" => WallSide::Left,
            "right" => WallSide::Right,
            other => {
                return Err(invalid(
                    "sonar.wall_side",
                    format!("unknown side `{other}` (expected `left` or `right`)"),
                ));
            }
        };
        let baseline_mm = positive("sonar.baseline_mm", s.baseline_mm)?;
        let min_range_mm = positive("sonar.min_range_mm", s.min_range_mm)?;
        let max_range_mm = positive("sonar.max_range_mm", s.max_range_mm)?;
        if min_range_mm >= max_range_mm {
            return Err(invalid(
                "sonar.max_range_mm",
                "must exceed sonar.min_range_mm",
            ));
        }
        let beam = positive("sonar.beam_half_angle_deg", s.beam_half_angle_deg)?;
        if beam >= 90.0 {
            return Err(invalid(
                "sonar.beam_half_angle_deg",
                format!("must be below 90 (got {beam})"),
            ));
        }
        if p.encoder_counts_per_rev == 0 {
            return Err(invalid(
                "plant.encoder_counts_per_rev",
                "must be at least 1",
            ));
        }
        let step = millis("plant.physics_step_ms", p.physics_step_ms)?;
        if step > Duration::from_millis(1) {
            return Err(invalid(
                "plant.physics_step_ms",
                format!("must be at most 1 ms (got {} ms)", p.physics_step_ms),
            ));
        }
        let droop = non_negative("plant.droop_rad_s_per_n", p.droop_rad_s_per_n)?;
        let config = PlantConfig {
            input: DriveInput::SpeedCommand,
            drive: Tracks::new(
                DriveParams {
                    k_rad_s_per_mm_s: positive("plant.k_l", p.k_l)?,
                    tau_s: positive("plant.tau_l_s", p.tau_l_s)?,
                    droop_rad_s_per_n: droop,
                },
                DriveParams {
                    k_rad_s_per_mm_s: positive("plant.k_r", p.k_r)?,
                    tau_s: positive("plant.tau_r_s", p.tau_r_s)?,
                    droop_rad_s_per_n: droop,
                },
            ),
            radius_mm: Tracks::new(
                positive("plant.r_l_mm", p.r_l_mm)?,
                positive("plant.r_r_mm", p.r_r_mm)?,
            ),
            nominal_radius_mm: positive("plant.nominal_radius_mm", p.nominal_radius_mm)?,
            gauge_mm: positive("plant.gauge_mm", p.gauge_mm)?,
            mass_kg: positive("plant.mass_kg", p.mass_kg)?,
            terrain,
            speed_slip: SpeedSlip {
                per_mm_s: Tracks::new(
                    finite("plant.speed_slip_l_s_per_mm", p.speed_slip_l_s_per_mm)?,
                    finite("plant.speed_slip_r_s_per_mm", p.speed_slip_r_s_per_mm)?,
                ),
                per_mm_s2: Tracks::new(
                    finite("plant.accel_slip_l_s2_per_mm", p.accel_slip_l_s2_per_mm)?,
                    finite("plant.accel_slip_r_s2_per_mm", p.accel_slip_r_s2_per_mm)?,
                ),
            },
            load: LoadConfig {
                constant_n: Tracks::new(
                    finite("plant.load_l_n", p.load_l_n)?,
                    finite("plant.load_r_n", p.load_r_n)?,
                ),
                random_std_n: non_negative("plant.load_noise_n", p.load_noise_n)?,
                random_time_s: non_negative("plant.load_noise_time_s", p.load_noise_time_s)?,
            },
            encoder_counts_per_rev: p.encoder_counts_per_rev,
            sonar: SonarConfig {
                mounting: Mounting {
                    baseline_mm,
                    wall_side,
                    lateral_offset_mm: non_negative(
                        "sonar.lateral_offset_mm",
                        s.lateral_offset_mm,
                    )?,
                    longitudinal_offset_mm: 0.0,
                },
                wall_distance_mm: positive("sonar.wall_distance_mm", s.wall_distance_mm)?,
                noise_mm: range_noise_for_heading(
                    non_negative("sonar.noise_deg", s.noise_deg)?.to_radians(),
                    baseline_mm,
                ),
                period: millis("sonar.period_ms", s.period_ms)?,
                min_range_mm,
                max_range_mm,
                beam_half_angle_rad: beam.to_radians(),
                dropout: probability("sonar.dropout", s.dropout)?,
                spurious: probability("sonar.spurious", s.spurious)?,
                wall: self.wall_shape()?,
                opposite_wall: self.opposite_wall()?,
                specular_onset_rad: s
                    .specular_onset_deg
                    .map(|onset| {
                        if onset.is_finite() && onset >= 0.0 && onset <= beam {
                            Ok(onset.to_radians())
                        } else {
                            Err(invalid(
                                "sonar.specular_onset_deg",
                                format!("must be in [0, sonar.beam_half_angle_deg = {beam}] (got {onset})"),
                            ))
                        }
                    })
                    .transpose()?,
                front_offset_rad: mounting_angle("sonar.front_mounting_angle_deg", s.front_mounting_angle_deg, beam)?,
                rear_offset_rad: mounting_angle("sonar.rear_mounting_angle_deg", s.rear_mounting_angle_deg, beam)?,
                speed_of_sound_mm_s: {
                    let c = speed_of_sound_mm_s(finite("sonar.temperature_c", s.temperature_c)?);
                    if !(c.is_finite() && c > 0.0) {
                        return Err(invalid(
                            "sonar.temperature_c",
                            format!("must be above absolute zero, -273.15 (got {})", s.temperature_c),
                        ));
                    }
                    c
                },
                assumed_speed_of_sound_mm_s: SonarConfig::default().assumed_speed_of_sound_mm_s,
            },
            physics_step: step,
        };
        config
            .validate()
            .map_err(|e| invalid("plant", format!("inconsistent plant: {e}")))?;
        Ok(config)
    }

    /// The gauge the controller believes, mm.
    ///
    /// # Errors
    /// [`ScenarioError::Invalid`] for a non-positive `controller.gauge_mm`.
    pub fn controller_gauge_mm(&self) -> Result<f32, ScenarioError> {
        match self.controller.gauge_mm {
            Some(g) => positive("controller.gauge_mm", g),
            None => positive("plant.gauge_mm", self.plant.gauge_mm),
        }
    }

    /// The sonars' range noise the controller believes, mm
    /// (`[controller] sonar_range_std_mm`).
    ///
    /// # Errors
    /// [`ScenarioError::Invalid`] for a value that is not positive.
    pub fn sonar_range_std_mm(&self) -> Result<f32, ScenarioError> {
        positive(
            "controller.sonar_range_std_mm",
            self.controller.sonar_range_std_mm,
        )
    }

    /// The cross-coupled loop's configuration.
    ///
    /// # Errors
    /// [`ScenarioError::Invalid`] naming the bad `[controller]` key.
    pub fn coupling_config(&self) -> Result<CrossCouplingConfig, ScenarioError> {
        let c = &self.controller;
        Ok(CrossCouplingConfig {
            kp: non_negative("controller.kp", c.kp)?,
            ki_per_s: non_negative("controller.ki_per_s", c.ki_per_s)?,
            command_limit_mm_s: positive("controller.command_limit_mm_s", c.command_limit_mm_s)?,
            ..CrossCouplingConfig::default()
        })
    }

    /// The independent baseline's configuration.
    ///
    /// # Errors
    /// [`ScenarioError::Invalid`] naming the bad `[controller]` key.
    pub fn independent_config(&self) -> Result<IndependentConfig, ScenarioError> {
        Ok(IndependentConfig {
            kp: non_negative("controller.independent_kp", self.controller.independent_kp)?,
            command_limit_mm_s: positive(
                "controller.command_limit_mm_s",
                self.controller.command_limit_mm_s,
            )?,
            ..IndependentConfig::default()
        })
    }

    /// The MRAC's configuration.
    ///
    /// # Errors
    /// [`ScenarioError::Invalid`] naming the bad `[identify]` key.
    pub fn mrac_config(&self) -> Result<MracConfig, ScenarioError> {
        let i = &self.identify;
        // Checked even when `mrac_k1` overrides it: a file that parses has
        // no impossible value in it.
        let gamma_per_s = positive("identify.mrac_gamma", i.mrac_gamma)?;
        let gain = match i.mrac_k1 {
            Some(k1) => AdaptationGain::Raw {
                k1: positive("identify.mrac_k1", k1)?,
            },
            None => AdaptationGain::Normalised { gamma_per_s },
        };
        // Zero means no burn-in (the shortest span); NaN and negative values
        // are refused, not clamped by `max`.
        let burn_in_s = non_negative("identify.mrac_burn_in_s", i.mrac_burn_in_s)?;
        Ok(MracConfig {
            k_per_s: positive("identify.mrac_k", i.mrac_k)?,
            gain,
            burn_in: seconds("identify.mrac_burn_in_s", burn_in_s.max(1e-6))?,
            ..MracConfig::default()
        })
    }

    /// The RLS's configuration.
    ///
    /// # Errors
    /// [`ScenarioError::Invalid`] naming the bad `[identify]` key.
    pub fn rls_config(&self) -> Result<RlsConfig, ScenarioError> {
        Ok(RlsConfig {
            heading_diffusion_rad2_per_s: non_negative(
                "identify.rls_heading_diffusion",
                self.identify.rls_heading_diffusion,
            )?,
            ..RlsConfig::default()
        })
    }

    /// The supervisor's configuration. Identification is ended by the
    /// runner at the end of the run, so `refine_for` is off.
    ///
    /// # Errors
    /// [`ScenarioError::Invalid`] naming the bad key.
    pub fn supervisor_config(&self) -> Result<SupervisorConfig, ScenarioError> {
        let period = millis("controller.period_ms", self.controller.period_ms)?;
        // As `mrac_burn_in_s`: zero is allowed, NaN and negative values are not.
        let min_time_s = non_negative("identify.min_time_s", self.identify.min_time_s)?;
        let config = SupervisorConfig {
            control_period: period,
            max_control_step: period.saturating_mul(3),
            convergence: self.convergence()?,
            c_r_tolerance: positive("identify.c_r_tolerance", self.identify.c_r_tolerance)?,
            min_identification: seconds("identify.min_time_s", min_time_s.max(1e-6))?,
            refine_for: None,
            model_input: match self.identify.model_input.as_str() {
                "measured" => ModelInput::Measured,
                "reference" => ModelInput::Reference,
                other => {
                    return Err(invalid(
                        "identify.model_input",
                        format!("unknown input `{other}` (expected `measured` or `reference`)"),
                    ));
                }
            },
            c_r_range: CrRange { min: 0.9, max: 1.1 },
            ..SupervisorConfig::default()
        };
        config.validate().map_err(|e| {
            invalid(
                "controller.period_ms",
                format!("inconsistent schedule: {e}"),
            )
        })?;
        Ok(config)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_issues_example_is_the_default() {
        let text = r#"
seed = 1
[plant]
k_l = 7.608e-3
k_r = 7.458e-3
tau_l_s = 0.10
tau_r_s = 0.10
r_l_mm = 146.0
r_r_mm = 146.438
gauge_mm = 600.0
[sonar]
noise_deg = 0.1
wall_distance_mm = 700.0
[identify]
duration_s = 60.0
base_mm_s = 20.0
amplitude_mm_s = 5.0
period_s = 16.0
identifier = "mrac"
[drive]
mode = "hybrid"
distance_mm = 4000.0
speed_mm_s = 100.0
runs = 10
"#;
        // The first issue's example names the paper's identifier; the
        // default identifier is now the joint estimator (which needs no
        // gauge), and everything else is the example.
        let mut paper = Scenario::default();
        paper.identify.identifier = "mrac".to_string();
        assert_eq!(Scenario::from_toml(text).unwrap(), paper);
        assert_eq!(Scenario::from_toml("").unwrap(), Scenario::default());
        assert_eq!(Scenario::default().identify.identifier, "joint");
        let round = Scenario::from_toml(&Scenario::default().to_toml().unwrap()).unwrap();
        assert_eq!(round, Scenario::default());
    }

    /// Found by the `scenario_parser` fuzz target (`crates/sim/fuzz`): these
    /// were clamped by `max(1e-6)`, or skipped when `mrac_k1` is set, and
    /// accepted; a NaN then made the `to_toml` round trip unequal.
    #[test]
    fn nan_and_negative_spans_are_refused() {
        for (text, key) in [
            (
                "[identify]\nmrac_burn_in_s = nan",
                "identify.mrac_burn_in_s",
            ),
            (
                "[identify]\nmrac_burn_in_s = -1.0",
                "identify.mrac_burn_in_s",
            ),
            ("[identify]\nmin_time_s = -nan", "identify.min_time_s"),
            ("[identify]\nmin_time_s = -10.0", "identify.min_time_s"),
            (
                "[identify]\nmrac_k1 = 1.0\nmrac_gamma = nan",
                "identify.mrac_gamma",
            ),
        ] {
            let msg = Scenario::from_toml(text).unwrap_err().to_string();
            assert!(msg.contains(&format!("`{key}`")), "{text:?} → {msg}");
        }
        // Zero still means no burn-in and no minimum time.
        let s = Scenario::from_toml("[identify]\nmrac_burn_in_s = 0.0\nmin_time_s = 0.0").unwrap();
        assert_eq!(Scenario::from_toml(&s.to_toml().unwrap()).unwrap(), s);
    }

    /// The implausible values a new user ran with exit 0 (issue 13): each
    /// is refused with its key, its value and the allowed range.
    #[test]
    fn implausible_values_are_refused_with_their_range() {
        for (text, key, shown) in [
            (
                "[plant]\ngauge_mm = 1e30",
                "plant.gauge_mm",
                "1e30 is outside its allowed range [50, 5000] mm",
            ),
            (
                "[plant]\nmass_kg = 1e-30",
                "plant.mass_kg",
                "1e-30 is outside its allowed range [1, 20000] kg",
            ),
            (
                "[controller]\nkp = 1e30",
                "controller.kp",
                "1e30 is outside its allowed range [0, 100]",
            ),
            (
                "[controller]\nperiod_ms = 0.001",
                "controller.period_ms",
                "0.001 is outside its allowed range [1, 1000] ms",
            ),
            (
                "[sonar]\nnoise_deg = 100",
                "sonar.noise_deg",
                "100.0 is outside its allowed range [0, 10] deg",
            ),
            (
                "[drive]\nruns = 10000000",
                "drive.runs",
                "10000000 is outside its allowed range [1, 1e6]",
            ),
            (
                "[plant]\nr_r_mm = 300.0",
                "plant.r_r_mm",
                "the true C_R is 2.05",
            ),
        ] {
            let msg = Scenario::from_toml(text).unwrap_err().to_string();
            assert!(
                msg.contains(&format!("`{key}`")) && msg.contains(shown),
                "{text:?} → {msg}"
            );
        }
        // The ends of a range are values too.
        assert!(
            Scenario::from_toml("[plant]\ngauge_mm = 5000.0\n[controller]\ngauge_mm = 5000.0")
                .is_ok()
        );
    }

    #[test]
    fn walls_and_sonar_errors_round_trip() {
        let text = r#"
[sonar]
wall_radius_mm = -235000.0
wall_kinks = [[500.0, 0.5], [1500.0, -0.5]]
wall_wave_amplitude_mm = 0.5
wall_roughness_mm = 0.3
temperature_c = 30.0
front_mounting_angle_deg = 1.0
specular_onset_deg = 8.0
[sonar.opposite_wall]
distance_mm = 900.0
radius_mm = 235000.0
"#;
        let s = Scenario::from_toml(text).unwrap();
        assert_eq!(Scenario::from_toml(&s.to_toml().unwrap()).unwrap(), s);
        let c = s.plant_config().unwrap().sonar;
        assert!((c.wall.radius_mm + 235_000.0).abs() < f32::EPSILON);
        assert!(c.wall.kinks[1].is_some() && c.wall.kinks[2].is_none());
        assert!((c.range_scale() - (293.15_f32 / 303.15).sqrt()).abs() < 1e-6);
        assert!((c.specular_onset_rad.unwrap() - 8.0_f32.to_radians()).abs() < 1e-7);
        let far = c.opposite_wall.unwrap();
        assert!((far.distance_mm - 900.0).abs() < f32::EPSILON);
        // The walls are the scenario's: the roughness follows its seed.
        assert_ne!(c.wall.roughness_seed, far.shape.roughness_seed);
    }

    #[test]
    fn every_error_names_its_key() {
        for (text, key) in [
            ("[plant]\nr_lmm = 1.0", "plant.r_lmm"),
            ("[plant]\nr_l_mm = \"big\"", "plant.r_l_mm"),
            ("[plant]\nr_l_mm = -146.0", "plant.r_l_mm"),
            ("[identify]\nduration_s = 0.0", "identify.duration_s"),
            ("[identify]\nidentifier = \"kalman\"", "identify.identifier"),
            ("[drive]\nmode = \"fast\"", "drive.mode"),
            ("[stack]\nlevel = \"gate\"", "stack.level"),
            (
                "[identify]\nmodel_input = \"guess\"",
                "identify.model_input",
            ),
            ("[drive]\nruns = 0", "drive.runs"),
            ("[drive]\nc_r = 2.0", "drive.c_r"),
            ("[sonar]\ndropout = 1.5", "sonar.dropout"),
            ("[plant]\nterrain = \"ice\"", "plant.terrain"),
            ("[plant]\nicr_expansion = 0.5", "plant.icr_expansion"),
            ("[controller]\ngauge_mm = 0.0", "controller.gauge_mm"),
            (
                "[controller]\ndrive_gains = \"guessed\"",
                "controller.drive_gains",
            ),
            ("[plant]\nphysics_step_ms = 2.0", "plant.physics_step_ms"),
            ("[sonar]\nwall_radius_mm = 500.0", "sonar.wall_radius_mm"),
            (
                "[plant]\nspeed_slip_r_s_per_mm = inf",
                "plant.speed_slip_r_s_per_mm",
            ),
            (
                "[plant]\naccel_slip_l_s2_per_mm = nan",
                "plant.accel_slip_l_s2_per_mm",
            ),
            (
                "[sonar]\nwall_kinks = [[100.0, 1.0], [50.0, 1.0]]",
                "sonar.wall_kinks",
            ),
            ("[sonar]\nwall_kinks = [[1.0]]", "sonar.wall_kinks[0]"),
            (
                "[sonar]\nwall_wave_length_mm = 0.0",
                "sonar.wall_wave_length_mm",
            ),
            (
                "[sonar]\nwall_roughness_mm = -1.0",
                "sonar.wall_roughness_mm",
            ),
            (
                "[sonar.opposite_wall]\nradius_mm = 10.0",
                "sonar.opposite_wall.radius_mm",
            ),
            (
                "[sonar.opposite_wall]\ndistance_mm = 0.0",
                "sonar.opposite_wall.distance_mm",
            ),
            ("[sonar]\ntemperature_c = -300.0", "sonar.temperature_c"),
            (
                "[sonar]\nfront_mounting_angle_deg = 12.0",
                "sonar.front_mounting_angle_deg",
            ),
            (
                "[sonar]\nspecular_onset_deg = 13.0",
                "sonar.specular_onset_deg",
            ),
            ("seed = -3", "seed"),
            ("[unknown]\nx = 1", "unknown"),
        ] {
            let err = Scenario::from_toml(text).unwrap_err();
            let msg = err.to_string();
            assert!(msg.contains(&format!("`{key}`")), "{text:?} → {msg}");
        }
    }
}
