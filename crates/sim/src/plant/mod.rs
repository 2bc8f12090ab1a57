//! The simulated ANDROS: drive loops, tracks, body, encoders, wall and
//! sonars, stepped at a fine fixed physics step (1 ms by default) while the
//! controllers tick at their own periods.
//!
//! `no_std`, no heap, `f32`, and deterministic for a given seed: the same
//! implementation runs on the host and, in the firmware, on the Cortex-M4.
//!
//! # What is modelled
//!
//! | part | model | module |
//! |---|---|---|
//! | drive loops | first order, DC gain `K`, time constant `τ`, speed droop under load | [`drive`] |
//! | load | rolling resistance + acceleration + per-side constant and random (Ornstein–Uhlenbeck) force | [`drive`] |
//! | tracks | effective sprocket radii `r_L`, `r_R`; force-dependent longitudinal slip | [`terrain`] |
//! | turning | ICR expansion χ and body ICR offset (lateral skid) | [`terrain`], [`body`] |
//! | encoders | integer counts per sprocket revolution | [`encoder`] |
//! | walls | straight, curved, piecewise, wavy, rough; one side or a corridor | [`wall`] |
//! | sonars | exact beam ranges with noise, alternating schedule, dropouts, spurious echoes, speed of sound, mounting errors, specular loss | [`sonar`] |
//!
//! # Assumptions (the paper does not give these)
//!
//! The gauge `b` (600 mm; the vehicle is 723.9 mm wide), the drive-loop time
//! constants (0.1 s), the mass (317.5 kg from the paper's 3115 N), the
//! encoder resolution (120 000 counts per sprocket revolution), the droop of
//! the proportional velocity loop (1e-4 rad/s per N of load) and the
//! terrain parameters.

pub mod body;
pub mod drive;
pub mod encoder;
pub mod sonar;
pub mod terrain;
pub mod wall;

use core::num::NonZeroU64;

use crosstrack_core::Error;
use crosstrack_core::dead_reckoning::Pose;
use crosstrack_core::rand::Rng;
use crosstrack_core::time::{Duration, Instant};
use crosstrack_core::tracks::Tracks;
use crosstrack_hal::orientation::Ping;

pub use crosstrack_dg96::bridge::message::Truth;
pub use crosstrack_sonar::{Mounting, WallSide};
pub use drive::DriveParams;
pub use sonar::{
    OppositeWall, SPEED_OF_SOUND_20C_MM_S, SonarConfig, range_noise_for_heading,
    speed_of_sound_mm_s,
};
pub use terrain::{SpeedSlip, Terrain};
pub use wall::{Kink, WallShape};

use drive::{DriveLoop, LoadNoise};
use encoder::Encoder;
use sonar::Sonars;

/// Gravity, m/s².
const G: f32 = 9.81;

/// Per-side load disturbances.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadConfig {
    /// Constant extra resisting force on each track, N (a dragging track).
    pub constant_n: Tracks<f32>,
    /// Standard deviation of the random resisting force on each track, N.
    pub random_std_n: f32,
    /// Correlation time of the random force, s.
    pub random_time_s: f32,
}

impl Default for LoadConfig {
    /// No constant extra load, 20 N of random load with a 0.5 s correlation
    /// time.
    fn default() -> Self {
        Self {
            constant_n: Tracks::both(0.0),
            random_std_n: 20.0,
            random_time_s: 0.5,
        }
    }
}

/// What the plant's drive command means.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DriveInput {
    /// A track speed, mm/s: the drive loops include the velocity controller
    /// (the functional stack).
    SpeedCommand,
    /// The HCTL-1100's motor-command byte as a signed value, −128…127: the
    /// drive parameters are the bare motor's and an emulated chip closes the
    /// loop (the register-level stack, [`crate::register`]).
    MotorCommand,
}

/// Everything the plant is made of.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantConfig {
    /// The two drive loops.
    pub drive: Tracks<DriveParams>,
    /// What the drive command means.
    pub input: DriveInput,
    /// True effective sprocket radii, mm.
    pub radius_mm: Tracks<f32>,
    /// Nominal radius the controller assumes, mm.
    pub nominal_radius_mm: f32,
    /// Gauge `b`: distance between the track centre lines, mm.
    pub gauge_mm: f32,
    /// Vehicle mass, kg.
    pub mass_kg: f32,
    /// The ground.
    pub terrain: Terrain,
    /// Slip beyond the force model: its speed and acceleration terms.
    pub speed_slip: SpeedSlip,
    /// Load disturbances.
    pub load: LoadConfig,
    /// Encoder counts per sprocket revolution (after 4× decoding).
    pub encoder_counts_per_rev: u32,
    /// The wall and the sonars.
    pub sonar: SonarConfig,
    /// Physics step (at most 1 ms for the paper's experiments).
    pub physics_step: Duration,
}

impl Default for PlantConfig {
    /// The paper's ANDROS: `K_L = 7.608e-3`, `K_R = 7.458e-3` rad/s per mm/s,
    /// `τ = 0.1 s`, radii 146 and 146.438 mm (`C_R = 1.003`), gauge 600 mm,
    /// 317.5 kg, concrete with force-only slip, default loads, encoders and
    /// sonars, 1 ms step.
    fn default() -> Self {
        Self {
            input: DriveInput::SpeedCommand,
            drive: Tracks::new(
                DriveParams {
                    k_rad_s_per_mm_s: 7.608e-3,
                    tau_s: 0.1,
                    droop_rad_s_per_n: 1e-4,
                },
                DriveParams {
                    k_rad_s_per_mm_s: 7.458e-3,
                    tau_s: 0.1,
                    droop_rad_s_per_n: 1e-4,
                },
            ),
            radius_mm: Tracks::new(146.0, 146.438),
            nominal_radius_mm: 146.0,
            gauge_mm: 600.0,
            mass_kg: 3115.0 / G,
            terrain: Terrain::CONCRETE,
            speed_slip: SpeedSlip::default(),
            load: LoadConfig::default(),
            encoder_counts_per_rev: 120_000,
            sonar: SonarConfig::default(),
            physics_step: Duration::from_millis(1),
        }
    }
}

impl PlantConfig {
    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the first bad field (as the
    /// scenario file spells it where there is a scenario key).
    pub fn validate(&self) -> Result<(), Error> {
        let pos = |x: f32, name| {
            if x.is_finite() && x > 0.0 {
                Ok(())
            } else {
                Err(Error::InvalidParameter(name))
            }
        };
        pos(self.drive.left.k_rad_s_per_mm_s, "k_l")?;
        pos(self.drive.right.k_rad_s_per_mm_s, "k_r")?;
        pos(self.drive.left.tau_s, "tau_l_s")?;
        pos(self.drive.right.tau_s, "tau_r_s")?;
        pos(self.radius_mm.left, "r_l_mm")?;
        pos(self.radius_mm.right, "r_r_mm")?;
        pos(self.nominal_radius_mm, "nominal_radius_mm")?;
        pos(self.gauge_mm, "gauge_mm")?;
        pos(self.mass_kg, "mass_kg")?;
        self.terrain.validate().map_err(Error::InvalidParameter)?;
        self.speed_slip
            .validate()
            .map_err(Error::InvalidParameter)?;
        let l = &self.load;
        if !(l.constant_n.is_finite() && l.random_std_n.is_finite() && l.random_std_n >= 0.0) {
            return Err(Error::InvalidParameter("load"));
        }
        if !(l.random_time_s.is_finite() && l.random_time_s >= 0.0) {
            return Err(Error::InvalidParameter("load_time_s"));
        }
        for d in [
            self.drive.left.droop_rad_s_per_n,
            self.drive.right.droop_rad_s_per_n,
        ] {
            if !(d.is_finite() && d >= 0.0) {
                return Err(Error::InvalidParameter("droop_rad_s_per_n"));
            }
        }
        if self.encoder_counts_per_rev == 0 {
            return Err(Error::InvalidParameter("encoder_counts_per_rev"));
        }
        self.sonar.validate().map_err(Error::InvalidParameter)?;
        if self.physics_step.is_zero() || self.physics_step > Duration::from_millis(10) {
            return Err(Error::InvalidParameter("physics_step_ms"));
        }
        Ok(())
    }

    /// Normal load on each track, N.
    #[must_use]
    pub fn normal_load_n(&self) -> f32 {
        0.5 * self.mass_kg * G
    }

    /// The compensation gain the plant calls for in slow steady straight
    /// driving: [`Self::c_r_at`] in the limit of zero speed, where only the
    /// force slip counts. With force-only slip (the default) it is the
    /// gain at every speed.
    #[must_use]
    pub fn c_r_true(&self) -> f32 {
        self.c_r_at(0.0)
    }

    /// The compensation gain the plant calls for in steady straight driving
    /// at `speed_mm_s`: the ratio `v_R/v_L` of the tread ground speeds with
    /// both sprockets at `ω = speed/r_nominal` (what the identifier
    /// measures with `C_R = 1` in force, and the `C_R/C_L` that makes the
    /// ground speeds equal), `r·ω·(1 − i)` on each side with the slip at
    /// its mean force (rolling resistance plus its constant extra load)
    /// and its speed term (see [`terrain`]).
    #[must_use]
    pub fn c_r_at(&self, speed_mm_s: f32) -> f32 {
        let n = self.normal_load_n();
        let rolling = self.terrain.rolling_resistance * n;
        let omega = speed_mm_s / self.nominal_radius_mm;
        let ground = |r: f32, extra: f32, c_v: f32| {
            let v = r * omega;
            let slip = terrain::total_slip(self.terrain.slip(rolling + extra, n), c_v, 0.0, v, 0.0);
            // At zero speed the ratio of the speeds is that of r·(1 − i).
            r * (1.0 - slip)
        };
        let l = ground(
            self.radius_mm.left,
            self.load.constant_n.left,
            self.speed_slip.per_mm_s.left,
        );
        let r = ground(
            self.radius_mm.right,
            self.load.constant_n.right,
            self.speed_slip.per_mm_s.right,
        );
        r / l
    }

    /// The plant's effective (ICR-expanded) gauge `χ·b`, mm: the heading
    /// turns by `(d_R − d_L)/(χ·b)` for tread ground distances `d`.
    #[must_use]
    pub fn gauge_true_mm(&self) -> f32 {
        self.terrain.icr_expansion * self.gauge_mm
    }

    /// The effective gauge on the encoders' scale, mm: `χ·b/(1 − i)`, with
    /// `i` the slip of a track working against rolling resistance alone.
    /// In steady motion, straight or turning on the spot, the heading turns
    /// by the encoders' track-travel difference over this (slip shortens
    /// both treads' travel alike), so it is the gauge that odometry and an
    /// identifier fed encoder speeds must use: 0.5 % above `χ·b` on
    /// concrete, 8.7 % on sand.
    #[must_use]
    pub fn encoder_gauge_mm(&self) -> f32 {
        let n = self.normal_load_n();
        let slip = self.terrain.slip(self.terrain.rolling_resistance * n, n);
        self.gauge_true_mm() / (1.0 - slip)
    }

    /// Encoder counts per mm of track at the nominal radius.
    #[must_use]
    pub fn counts_per_mm(&self) -> f32 {
        #[allow(clippy::cast_precision_loss)]
        let per_rev = self.encoder_counts_per_rev as f32;
        per_rev / (core::f32::consts::TAU * self.nominal_radius_mm)
    }
}

/// One track's state.
#[derive(Debug, Clone, PartialEq)]
struct Track {
    drive: DriveLoop,
    load_noise: LoadNoise,
    encoder: Encoder,
    /// Tread ground speed over the last step, mm/s.
    ground_speed: f32,
    /// Slip ratio over the last step.
    slip: f32,
    /// Force the track worked against over the last step, N.
    force: f32,
}

/// The sign of a speed, smoothed through zero so that the resistance does
/// not chatter at standstill: `x·(3 − x²)/2` for `|x| < 1` (continuous with
/// a continuous slope), ±1 beyond. `x` is the speed over [`STANDSTILL_MM_S`].
fn smooth_sign(x: f32) -> f32 {
    if x >= 1.0 {
        1.0
    } else if x <= -1.0 {
        -1.0
    } else {
        0.5 * x * (3.0 - x * x)
    }
}

/// Below this speed (mm/s) the resisting forces fade to zero.
const STANDSTILL_MM_S: f32 = 2.0;

/// What a track needs to know about the rest of the robot for one step.
struct TrackInput {
    radius_mm: f32,
    command: f32,
    constant_load_n: f32,
    /// `c_v`, s/mm.
    speed_slip: f32,
    /// `c_a`, s²/mm.
    accel_slip: f32,
}

impl Track {
    /// One physics step; returns the tread ground distance, mm.
    fn step(&mut self, c: &PlantConfig, input: &TrackInput, step_s: f32) -> f32 {
        let n = c.normal_load_n();
        // The force this track works against, from the state at the start of
        // the step: rolling resistance and the disturbances (their sign
        // smoothed through zero speed), and the acceleration of its half of
        // the mass.
        let v0 = self.drive.omega * input.radius_mm;
        // Every resisting force opposes the motion: at standstill none of
        // them can drive the track (the random part only modulates the
        // resistance, and never below zero).
        let resistance =
            (c.terrain.rolling_resistance * n + input.constant_load_n + self.load_noise.step())
                .max(0.0);
        let load = resistance * smooth_sign(v0 / STANDSTILL_MM_S);
        let step = self.drive.step(input.command, load);
        let v1 = self.drive.omega * input.radius_mm;
        let accel_m_s2 = 1e-3 * (v1 - v0) / step_s;
        self.force = load + 0.5 * c.mass_kg * accel_m_s2;
        let accel_mm_s2 = (v1 - v0) / step_s;
        // A track slips back when it drives (its force along its motion) and
        // is dragged ahead when it brakes: the sign of F·ω, in reverse too.
        let slip = c.terrain.slip(self.force, n);
        let (force_slip, accel_along) = if step.angle_rad < 0.0 {
            (-slip, -accel_mm_s2)
        } else {
            (slip, accel_mm_s2)
        };
        self.slip = terrain::total_slip(
            force_slip,
            input.speed_slip,
            input.accel_slip,
            v1,
            accel_along,
        );
        self.encoder.advance(step.angle_rad);
        let d = input.radius_mm * step.angle_rad * (1.0 - self.slip);
        self.ground_speed = d / step_s;
        d
    }
}

/// The simulated robot.
#[derive(Debug, Clone, PartialEq)]
pub struct Plant {
    config: PlantConfig,
    step_s: f32,
    now: Instant,
    command: Tracks<f32>,
    tracks: Tracks<Track>,
    body: body::Body,
    sonars: Sonars,
}

/// Random streams of one plant (fixed: part of a seed's meaning).
mod stream {
    pub(super) const LOAD_LEFT: u64 = 1;
    pub(super) const LOAD_RIGHT: u64 = 2;
    pub(super) const SONAR_NOISE: u64 = 3;
    pub(super) const SONAR_FAULTS: u64 = 4;
    pub(super) const SONAR_SPECULAR: u64 = 5;
}

impl Plant {
    /// A plant at rest at the origin, heading along the wall (+x), at time 0.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] if the configuration is invalid.
    pub fn new(config: PlantConfig, seed: u64) -> Result<Self, Error> {
        config.validate()?;
        let step_s = config.physics_step.as_secs_f32();
        // The random load changes slowly: update it every 10 ms.
        let step_us = NonZeroU64::new(config.physics_step.as_micros()).unwrap_or(NonZeroU64::MIN);
        let every = u32::try_from(10_000 / step_us).unwrap_or(1);
        let noise = |stream| {
            LoadNoise::new(
                config.load.random_std_n,
                config.load.random_time_s,
                step_s,
                every,
                Rng::substream(seed, stream),
            )
        };
        let track = |params, stream| Track {
            drive: DriveLoop::new(params, step_s),
            load_noise: noise(stream),
            encoder: Encoder::new(config.encoder_counts_per_rev),
            ground_speed: 0.0,
            slip: 0.0,
            force: 0.0,
        };
        Ok(Self {
            config,
            step_s,
            now: Instant::ZERO,
            command: Tracks::both(0.0),
            tracks: Tracks::new(
                track(config.drive.left, stream::LOAD_LEFT),
                track(config.drive.right, stream::LOAD_RIGHT),
            ),
            body: body::Body::new(Pose::default()),
            sonars: Sonars::new(
                config.sonar,
                Instant::ZERO,
                Rng::substream(seed, stream::SONAR_NOISE),
                Rng::substream(seed, stream::SONAR_FAULTS),
                Rng::substream(seed, stream::SONAR_SPECULAR),
            ),
        })
    }

    /// The configuration.
    #[must_use]
    pub const fn config(&self) -> &PlantConfig {
        &self.config
    }

    /// Simulated time.
    #[must_use]
    pub const fn now(&self) -> Instant {
        self.now
    }

    /// Sets the drive commands, held until changed: track speeds in mm/s
    /// ([`DriveInput::SpeedCommand`], what the controller writes to the two
    /// HCTL-1100s) or the chips' motor commands, clamped to −128…127
    /// ([`DriveInput::MotorCommand`]). Non-finite commands are ignored.
    pub fn set_command(&mut self, u: Tracks<f32>) {
        if u.is_finite() {
            self.command = match self.config.input {
                DriveInput::SpeedCommand => u,
                // Constant, ordered bounds: this clamp cannot panic.
                DriveInput::MotorCommand => u.map(|x| x.clamp(-128.0, 127.0)),
            };
        }
    }

    /// The drive-loop commands in force, mm/s.
    #[must_use]
    pub const fn command(&self) -> Tracks<f32> {
        self.command
    }

    /// Runs whole physics steps until `until` (no-op if it is not later).
    pub fn advance_to(&mut self, until: Instant) {
        while self.now < until {
            self.step();
        }
    }

    /// One physics step.
    pub fn step(&mut self) {
        let c = &self.config;
        let input = |side: fn(&Tracks<f32>) -> f32| TrackInput {
            radius_mm: side(&c.radius_mm),
            command: side(&self.command),
            constant_load_n: side(&c.load.constant_n),
            speed_slip: side(&c.speed_slip.per_mm_s),
            accel_slip: side(&c.speed_slip.per_mm_s2),
        };
        let left = input(|t| t.left);
        let right = input(|t| t.right);
        let distance = Tracks::new(
            self.tracks.left.step(c, &left, self.step_s),
            self.tracks.right.step(c, &right, self.step_s),
        );
        self.body.advance(
            distance,
            c.gauge_mm,
            c.terrain.icr_expansion,
            c.terrain.icr_offset_mm,
        );
        self.now = self.now.saturating_add(c.physics_step);
        self.sonars.fire_due(self.now, self.body.pose);
    }

    /// The true pose (world frame, mm and rad; the wall runs along +x).
    #[must_use]
    pub const fn pose(&self) -> Pose {
        self.body.pose
    }

    /// Puts the robot at `pose` at rest (a new run), keeping time and noise
    /// streams running. Encoder counts are kept (they are the chip's).
    pub fn place(&mut self, pose: Pose) {
        self.body = body::Body::new(pose);
        self.tracks.left.drive.omega = 0.0;
        self.tracks.right.drive.omega = 0.0;
        self.command = Tracks::both(0.0);
    }

    /// The true state now — time, pose, ground speeds, slips — as an
    /// emulator reports it over the bridge.
    #[must_use]
    pub fn truth(&self) -> Truth {
        Truth {
            at: self.now,
            pose: self.body.pose,
            ground_speed_mm_s: self.ground_speed(),
            slip: self.slip(),
        }
    }

    /// Sprocket speeds, rad/s.
    #[must_use]
    pub fn sprocket_speed(&self) -> Tracks<f32> {
        Tracks::new(self.tracks.left.drive.omega, self.tracks.right.drive.omega)
    }

    /// Tread ground speeds over the last step, mm/s.
    #[must_use]
    pub fn ground_speed(&self) -> Tracks<f32> {
        Tracks::new(
            self.tracks.left.ground_speed,
            self.tracks.right.ground_speed,
        )
    }

    /// Slip ratios over the last step (dimensionless).
    #[must_use]
    pub fn slip(&self) -> Tracks<f32> {
        Tracks::new(self.tracks.left.slip, self.tracks.right.slip)
    }

    /// Track forces over the last step, N.
    #[must_use]
    pub fn force(&self) -> Tracks<f32> {
        Tracks::new(self.tracks.left.force, self.tracks.right.force)
    }

    /// Encoder counts (unwrapped).
    #[must_use]
    pub fn encoder_counts(&self) -> Tracks<i64> {
        Tracks::new(
            self.tracks.left.encoder.count,
            self.tracks.right.encoder.count,
        )
    }

    /// The oldest sonar ping that has arrived, if any.
    pub fn pop_ping(&mut self) -> Option<Ping> {
        self.sonars.pop(self.now)
    }

    /// Pings lost because nobody polled them.
    #[must_use]
    pub const fn sonar_overruns(&self) -> u32 {
        self.sonars.overruns
    }

    /// Where each sensor's beam (front as `left`, rear as `right`) meets a
    /// wall now — the range along the beam, mm, and the incidence angle,
    /// rad — without noise, scale or losses (the truth behind the pings);
    /// `None` when it meets none.
    #[must_use]
    pub fn sonar_truth(&self) -> Tracks<Option<wall::Hit>> {
        use crosstrack_hal::orientation::SonarId;
        Tracks::new(
            self.sonars.geometry(self.body.pose, SonarId::Front),
            self.sonars.geometry(self.body.pose, SonarId::Rear),
        )
    }

    /// Turns the sonar pair to look at `side` of the body (the mounting
    /// mirrored: a pair on a turret, or a second pair on the other side),
    /// e.g. to see the same wall on the way back of an out-and-back run. The
    /// controller's estimator must be told as well.
    pub fn set_sonar_facing(&mut self, side: WallSide) {
        self.sonars.set_facing(side);
    }

    /// The side of the body the sonar pair looks at.
    #[must_use]
    pub const fn sonar_facing(&self) -> WallSide {
        self.sonars.facing()
    }

    /// The physics step, s.
    #[must_use]
    pub const fn step_s(&self) -> f32 {
        self.step_s
    }

    /// A shorthand for the elapsed simulated time.
    #[must_use]
    pub fn elapsed(&self) -> Duration {
        self.now.since_epoch()
    }
}
