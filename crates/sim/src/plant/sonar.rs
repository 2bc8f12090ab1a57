//! The twin sonars and what they see of the walls (paper §4.4, Fig. 9).
//!
//! Two sensors `L = 840 mm` apart along the robot's side, beams
//! perpendicular to the body (up to a mounting error), facing the side the
//! [`Mounting`] names. The world has a wall on that side at the start, at
//! `wall_distance_mm` from the sensor faces, and optionally a second one on
//! the other side (a corridor), each of its own shape ([`super::wall`]).
//!
//! # What a ping returns
//!
//! The range **along the beam axis** to the first wall it meets (the exact
//! ray–wall intersection of [`super::wall::Wall::cast`], nearest over the
//! walls), plus Gaussian noise: for a straight wall at perpendicular
//! distance `d` and the beam at `θ` to its normal, `r = d/cos θ` — the
//! narrow-beam model of `crosstrack-sonar`'s geometry. A wide-beam ranger
//! would return the perpendicular distance `d` instead; the two differ by
//! the factor `cos θ` (0.14 % at 3°, and the heading computed from either
//! agrees to second order). No echo once the beam meets the wall more than
//! the beam half-angle (±12°) from its normal (the echo is reflected away),
//! or beyond the effective range (450–2000 mm). The sensors look at
//! whichever side [`super::Plant::set_sonar_facing`] last chose (the mounting's at the
//! start): turned around in a corridor they see its other wall.
//!
//! # Errors beyond white noise (defaults: none)
//!
//! * **Speed of sound.** The sensor converts its time of flight with the
//!   speed of sound it was calibrated for, `c₀`; the air's is `c`. The
//!   reported range is the true one scaled by `c₀/c`; with
//!   `c = c₀·√((273.15 + T)/(273.15 + T₀))` a sensor calibrated at 20 °C
//!   reads 1.7 % short at 30 °C ([`speed_of_sound_mm_s`]).
//! * **Mounting angle.** Each beam may be turned towards the robot's front
//!   by its own angle `β` (rad) from the body normal: it then meets a
//!   straight wall at `θ − β`, so the sensor reads `d/cos(θ − β)` from a
//!   point shifted along the wall by `d·tan(θ − β)`.
//! * **Specular loss.** Beyond the beam half-angle `α_c` there is never an
//!   echo; from `specular_onset_rad` (`α₀ < α_c`) the probability of losing
//!   the echo rises linearly from 0 to 1 at `α_c`
//!   ([`SonarConfig::specular_loss`]). Without an onset the loss is the
//!   sharp cut at `α_c`.
//!
//! # Schedule
//!
//! The sensors fire alternately, each every `period` (80 ms: front at 0,
//! rear at 40 ms, …). The echo is reported when it arrives, a round trip at
//! the speed of sound after firing (about 4 ms at 700 mm), with the
//! geometry at the firing instant.
//!
//! # Faults
//!
//! With probability `dropout` a ping has no echo; with probability
//! `spurious` it returns a uniformly random range in the effective range (a
//! multipath or crosstalk echo).
//!
//! # Noise calibration
//!
//! With beam ranges the heading is `θ = atan((r_rear − r_front)/L)`, so
//! independent range noise `σ_r` gives a heading noise of
//! `σ_θ = √2·σ_r·cos²θ/L ≈ √2·σ_r/L` per pair near parallel;
//! [`range_noise_for_heading`] inverts it (1.04 mm for the paper's 0.1°).

use crosstrack_core::dead_reckoning::Pose;
use crosstrack_core::rand::Rng;
use crosstrack_core::time::{Duration, Instant};
use crosstrack_hal::orientation::{Echo, Ping, SonarId};
use crosstrack_sonar::{Mounting, WallSide};

use super::wall::{Hit, Wall, WallShape};

/// The wall on the far side of a corridor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OppositeWall {
    /// Its distance at the start from where the sensor faces would be on
    /// that side (the mounting mirrored), mm.
    pub distance_mm: f32,
    /// Its shape.
    pub shape: WallShape,
}

/// The sonars and the wall.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SonarConfig {
    /// Where the sensors sit on the body, and which side the wall is on
    /// (the same description the estimator uses).
    pub mounting: Mounting,
    /// Perpendicular distance from the sensor faces to the wall at the start, mm.
    pub wall_distance_mm: f32,
    /// The shape of that wall (default straight).
    pub wall: WallShape,
    /// A second wall on the other side, making a corridor (default none).
    pub opposite_wall: Option<OppositeWall>,
    /// 1-σ range noise, mm.
    pub noise_mm: f32,
    /// Firing period of each sensor (they alternate, half a period apart).
    pub period: Duration,
    /// Shortest range that returns an echo, mm.
    pub min_range_mm: f32,
    /// Longest range that returns an echo, mm.
    pub max_range_mm: f32,
    /// Half-angle of the beam, rad: meeting the wall further from its
    /// normal, no echo (the critical angle of specular reflection).
    pub beam_half_angle_rad: f32,
    /// Incidence angle from which echoes start to be lost, rad, in
    /// `[0, beam_half_angle_rad]` (`None`: a sharp cut at the half-angle).
    pub specular_onset_rad: Option<f32>,
    /// The front beam's mounting error, rad, positive turned towards the
    /// robot's front.
    pub front_offset_rad: f32,
    /// The rear beam's mounting error, rad, positive turned towards the
    /// robot's front.
    pub rear_offset_rad: f32,
    /// Probability that a ping has no echo.
    pub dropout: f32,
    /// Probability that a ping returns a spurious random range.
    pub spurious: f32,
    /// Speed of sound in the air, mm/s (the echoes' flight).
    pub speed_of_sound_mm_s: f32,
    /// Speed of sound the sensors convert their time of flight with, mm/s.
    pub assumed_speed_of_sound_mm_s: f32,
}

impl Default for SonarConfig {
    /// The paper's geometry: 840 mm baseline, sensors on the left side of the
    /// 723.9 mm-wide body (362 mm from the centre line), 700 mm from the wall,
    /// a straight wall and none opposite, heading noise 0.1° (range noise
    /// 1.04 mm), 80 ms period, 450–2000 mm, ±12° beam with a sharp cut, no
    /// mounting error, 1 % dropouts, 0.5 % spurious echoes, 343 m/s in the
    /// air and in the sensors (20 °C).
    fn default() -> Self {
        Self {
            mounting: Mounting {
                lateral_offset_mm: 362.0,
                ..Mounting::PAPER
            },
            wall_distance_mm: 700.0,
            wall: WallShape::STRAIGHT,
            opposite_wall: None,
            noise_mm: range_noise_for_heading(0.1_f32.to_radians(), 840.0),
            period: Duration::from_millis(80),
            min_range_mm: 450.0,
            max_range_mm: 2000.0,
            beam_half_angle_rad: 12.0_f32.to_radians(),
            specular_onset_rad: None,
            front_offset_rad: 0.0,
            rear_offset_rad: 0.0,
            dropout: 0.01,
            spurious: 0.005,
            speed_of_sound_mm_s: SPEED_OF_SOUND_20C_MM_S,
            assumed_speed_of_sound_mm_s: SPEED_OF_SOUND_20C_MM_S,
        }
    }
}

/// The speed of sound in dry air at 20 °C, mm/s (what a sensor is usually
/// calibrated for).
pub const SPEED_OF_SOUND_20C_MM_S: f32 = 343_000.0;

/// The speed of sound in dry air at `celsius` (°C), mm/s, from its value at
/// 20 °C: `c = c₂₀·√((273.15 + T)/293.15)` (an ideal gas; NaN below
/// absolute zero). 20 °C gives [`SPEED_OF_SOUND_20C_MM_S`] exactly.
#[must_use]
pub fn speed_of_sound_mm_s(celsius: f32) -> f32 {
    SPEED_OF_SOUND_20C_MM_S * libm::sqrtf((273.15 + celsius) / 293.15)
}

/// The range noise (1-σ, mm) that gives a heading noise of `heading_rad`
/// (1-σ, per pair) for sensors `baseline_mm` apart: `σ_r = σ_θ·L/√2`.
#[must_use]
pub fn range_noise_for_heading(heading_rad: f32, baseline_mm: f32) -> f32 {
    heading_rad * baseline_mm / core::f32::consts::SQRT_2
}

impl SonarConfig {
    /// Checks the fields.
    ///
    /// # Errors
    /// The name of the first field that is not physical.
    pub fn validate(&self) -> Result<(), &'static str> {
        let pos = |x: f32| x.is_finite() && x > 0.0;
        let prob = |p: f32| (0.0..=1.0).contains(&p);
        let m = &self.mounting;
        if !pos(m.baseline_mm) {
            return Err("baseline_mm");
        }
        if !(m.lateral_offset_mm.is_finite() && m.lateral_offset_mm >= 0.0) {
            return Err("lateral_offset_mm");
        }
        if !m.longitudinal_offset_mm.is_finite() {
            return Err("longitudinal_offset_mm");
        }
        if !pos(self.wall_distance_mm) {
            return Err("wall_distance_mm");
        }
        self.wall.validate()?;
        if let Some(w) = &self.opposite_wall {
            if !pos(w.distance_mm) {
                return Err("opposite_wall.distance_mm");
            }
            w.shape.validate()?;
        }
        if !(self.noise_mm.is_finite() && self.noise_mm >= 0.0) {
            return Err("noise_mm");
        }
        if self.period.is_zero() {
            return Err("period");
        }
        if !(pos(self.min_range_mm)
            && pos(self.max_range_mm)
            && self.min_range_mm < self.max_range_mm)
        {
            return Err("min_range_mm");
        }
        if !(pos(self.beam_half_angle_rad)
            && self.beam_half_angle_rad < core::f32::consts::FRAC_PI_2)
        {
            return Err("beam_half_angle_rad");
        }
        if let Some(onset) = self.specular_onset_rad
            && !(onset >= 0.0 && onset <= self.beam_half_angle_rad)
        {
            return Err("specular_onset_rad");
        }
        let mounting_error = |b: f32| b.is_finite() && libm::fabsf(b) < self.beam_half_angle_rad;
        if !mounting_error(self.front_offset_rad) {
            return Err("front_offset_rad");
        }
        if !mounting_error(self.rear_offset_rad) {
            return Err("rear_offset_rad");
        }
        if !prob(self.dropout) {
            return Err("dropout");
        }
        if !prob(self.spurious) {
            return Err("spurious");
        }
        if !pos(self.speed_of_sound_mm_s) {
            return Err("speed_of_sound_mm_s");
        }
        if !pos(self.assumed_speed_of_sound_mm_s) {
            return Err("assumed_speed_of_sound_mm_s");
        }
        Ok(())
    }

    /// The probability (in `[0, 1]`) that an echo meeting the wall at
    /// `incidence_rad` from its normal is lost to specular reflection: 0 up
    /// to the onset, rising linearly to 1 at the beam half-angle, 1 beyond.
    #[must_use]
    pub fn specular_loss(&self, incidence_rad: f32) -> f32 {
        let critical = self.beam_half_angle_rad;
        if incidence_rad.is_nan() || incidence_rad > critical {
            return 1.0;
        }
        match self.specular_onset_rad {
            Some(onset) if incidence_rad > onset => {
                ((incidence_rad - onset) / (critical - onset)).clamp(0.0, 1.0)
            }
            _ => 0.0,
        }
    }

    /// The factor the sensors' ranges are scaled by, `c₀/c`
    /// (dimensionless; 1 when they are calibrated for the air's speed of
    /// sound).
    #[must_use]
    pub fn range_scale(&self) -> f32 {
        self.assumed_speed_of_sound_mm_s / self.speed_of_sound_mm_s
    }
}

/// Pings in flight or waiting to be polled: a small ring, oldest first.
const QUEUE: usize = 8;

/// The two sensors, the walls, their schedule and their pending echoes.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Sonars {
    config: SonarConfig,
    /// The wall on the mounting's side and the corridor's other one.
    walls: [Option<Wall>; 2],
    /// The side the beams look at now.
    facing: WallSide,
    /// `(sin β, cos β)` of the front beam's mounting error.
    front_offset: (f32, f32),
    /// `(sin β, cos β)` of the rear beam's mounting error.
    rear_offset: (f32, f32),
    next_front: Instant,
    next_rear: Instant,
    queue: [Option<Ping>; QUEUE],
    /// Pings dropped because nobody polled.
    pub(crate) overruns: u32,
    noise: Rng,
    faults: Rng,
    specular: Rng,
}

/// The other side.
const fn opposite(side: WallSide) -> WallSide {
    match side {
        WallSide::Left => WallSide::Right,
        WallSide::Right => WallSide::Left,
    }
}

impl Sonars {
    /// The sonars of `config` at `start`, with their noise, fault and
    /// specular-loss random streams.
    pub(crate) fn new(
        config: SonarConfig,
        start: Instant,
        noise: Rng,
        faults: Rng,
        specular: Rng,
    ) -> Self {
        let half = Duration::from_micros(config.period.as_micros() / 2);
        let m = &config.mounting;
        let side = m.wall_side;
        let near = Wall::new(
            side,
            m.lateral_offset_mm + config.wall_distance_mm,
            config.wall,
        );
        let far = config
            .opposite_wall
            .map(|w| Wall::new(opposite(side), m.lateral_offset_mm + w.distance_mm, w.shape));
        Self {
            config,
            walls: [Some(near), far],
            facing: side,
            front_offset: libm::sincosf(config.front_offset_rad),
            rear_offset: libm::sincosf(config.rear_offset_rad),
            next_front: start,
            next_rear: start.saturating_add(half),
            queue: [None; QUEUE],
            overruns: 0,
            noise,
            faults,
            specular,
        }
    }

    /// Turns the beams to look at `side` (the same mounting, mirrored).
    pub(crate) fn set_facing(&mut self, side: WallSide) {
        self.facing = side;
    }

    /// The side the beams look at.
    pub(crate) const fn facing(&self) -> WallSide {
        self.facing
    }

    /// Where a sensor's beam first meets a wall, for the body at `pose`
    /// (world frame); `None` when it meets none within twice the longest
    /// range.
    pub(crate) fn geometry(&self, pose: Pose, sensor: SonarId) -> Option<Hit> {
        let c = &self.config;
        let m = &c.mounting;
        let half = 0.5 * m.baseline_mm;
        let (x_s, (sin_b, cos_b)) = match sensor {
            SonarId::Front => (m.longitudinal_offset_mm + half, self.front_offset),
            SonarId::Rear => (m.longitudinal_offset_mm - half, self.rear_offset),
        };
        // The beams leave the body's side `s` (+1 left, −1 right).
        let (s, lateral) = match self.facing {
            WallSide::Left => (1.0, m.lateral_offset_mm),
            WallSide::Right => (-1.0, -m.lateral_offset_mm),
        };
        let (sn, co) = libm::sincosf(pose.heading_wrapped_rad());
        let origin = (
            pose.x_mm + x_s * co - lateral * sn,
            pose.y_mm + x_s * sn + lateral * co,
        );
        // The body normal (0, s) turned towards the front by β, in the world.
        let direction = (sin_b * co - s * cos_b * sn, sin_b * sn + s * cos_b * co);
        let reach = 2.0 * c.max_range_mm;
        self.walls
            .iter()
            .flatten()
            .filter_map(|w| w.cast(origin, direction, reach))
            .min_by(|a, b| a.range_mm.total_cmp(&b.range_mm))
    }

    /// Fires whatever is due at `now` (the body at `pose`).
    pub(crate) fn fire_due(&mut self, now: Instant, pose: Pose) {
        if now < self.next_front.min(self.next_rear) {
            return;
        }
        for sensor in [SonarId::Front, SonarId::Rear] {
            let next = if sensor == SonarId::Front {
                self.next_front
            } else {
                self.next_rear
            };
            if now >= next {
                self.fire(sensor, now, pose);
                let after = next.saturating_add(self.config.period);
                match sensor {
                    SonarId::Front => self.next_front = after,
                    SonarId::Rear => self.next_rear = after,
                }
            }
        }
    }

    fn fire(&mut self, sensor: SonarId, now: Instant, pose: Pose) {
        let c = self.config;
        let hit = self.geometry(pose, sensor);
        let noise = c.noise_mm * self.noise.normal();
        let dropout = self.faults.chance(c.dropout);
        let spurious = self.faults.chance(c.spurious);
        let random = self.faults.uniform_in(c.min_range_mm, c.max_range_mm);
        // The specular draw only where the loss is uncertain, from its own
        // stream: the other streams do not depend on it.
        let returned = hit.filter(|h| match c.specular_loss(h.incidence_rad) {
            p if p <= 0.0 => true,
            p if p >= 1.0 => false,
            p => !self.specular.chance(p),
        });
        let range = match (spurious, returned) {
            (true, _) => random,
            (false, Some(h)) => c.range_scale() * h.range_mm + noise,
            (false, None) => f32::NAN,
        };
        let echo = if dropout || !(range >= c.min_range_mm && range <= c.max_range_mm) {
            Echo::None
        } else {
            Echo::Range(range)
        };
        // The echo arrives after the round trip (the time the sensor
        // converted to its range); with no echo the sensor gives up at the
        // end of its window (the maximum range).
        let flight_mm = match echo {
            Echo::Range(r) => 2.0 * r,
            Echo::None => 2.0 * c.max_range_mm,
        };
        let flight = Duration::from_secs_f32(flight_mm / c.assumed_speed_of_sound_mm_s)
            .unwrap_or(Duration::ZERO);
        self.push(Ping {
            sensor,
            at: now.saturating_add(flight),
            echo,
        });
    }

    fn push(&mut self, ping: Ping) {
        if let Some(slot) = self.queue.iter_mut().find(|s| s.is_none()) {
            *slot = Some(ping);
        } else {
            // Full: drop the oldest.
            self.overruns = self.overruns.saturating_add(1);
            self.queue.rotate_left(1);
            if let Some(last) = self.queue.last_mut() {
                *last = Some(ping);
            }
        }
    }

    /// The oldest ping that has arrived by `now`.
    pub(crate) fn pop(&mut self, now: Instant) -> Option<Ping> {
        let (index, _) = self
            .queue
            .iter()
            .enumerate()
            .filter_map(|(i, p)| p.filter(|p| p.at <= now).map(|p| (i, p.at)))
            .min_by_key(|&(_, at)| at)?;
        let ping = self.queue.get_mut(index).and_then(Option::take);
        // Keep the occupied slots at the front, in order.
        self.queue
            .sort_unstable_by_key(|p| p.map_or(u64::MAX, |p| p.at.as_micros()));
        ping
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sonars(config: SonarConfig) -> Sonars {
        Sonars::new(config, Instant::ZERO, Rng::new(1), Rng::new(2), Rng::new(3))
    }

    #[test]
    fn geometry_of_a_rotated_robot() {
        let s = sonars(SonarConfig::default());
        let pose = Pose::new(0.0, 0.0, 0.01);
        let range = |s: &Sonars, pose, id| s.geometry(pose, id).unwrap().range_mm;
        let (front, rear) = (
            range(&s, pose, SonarId::Front),
            range(&s, pose, SonarId::Rear),
        );
        // Turning towards a wall on the left brings the front closer.
        assert!(front < rear);
        let theta = libm::atanf((rear - front) / 840.0);
        assert!((theta - 0.01).abs() < 1e-5, "{theta}");
        let right = sonars(SonarConfig {
            mounting: Mounting {
                wall_side: WallSide::Right,
                ..SonarConfig::default().mounting
            },
            ..SonarConfig::default()
        });
        let front_r = range(&right, Pose::new(0.0, 0.0, -0.01), SonarId::Front);
        assert!((front_r - front).abs() < 1e-3);
        let turned = s
            .geometry(Pose::new(0.0, 0.0, 0.3), SonarId::Front)
            .unwrap();
        assert!(turned.incidence_rad > s.config.beam_half_angle_rad);
    }

    #[test]
    fn pings_alternate_and_arrive_after_their_flight() {
        let mut s = sonars(SonarConfig {
            dropout: 0.0,
            spurious: 0.0,
            ..SonarConfig::default()
        });
        let mut got = std::vec::Vec::new();
        for ms in 0..400_u64 {
            let now = Instant::from_millis(ms);
            s.fire_due(now, Pose::default());
            while let Some(p) = s.pop(now) {
                got.push(p);
            }
        }
        assert_eq!(got.len(), 10);
        for (i, p) in got.iter().enumerate() {
            let expected = if i % 2 == 0 {
                SonarId::Front
            } else {
                SonarId::Rear
            };
            assert_eq!(p.sensor, expected);
            let Echo::Range(r) = p.echo else {
                panic!("{p:?}")
            };
            assert!((r - 700.0).abs() < 6.0);
            // Fired 40 ms apart; reported after the 2·700 mm flight (4.08 ms).
            let flight = p.at.as_micros() % 40_000;
            assert!(
                (flight as f32 - 2.0 * r / 343.0 * 1e3).abs() <= 1.0,
                "{p:?}"
            );
        }
        assert_eq!(s.overruns, 0);
    }

    /// A noise- and fault-free pair.
    fn exact() -> SonarConfig {
        SonarConfig {
            noise_mm: 0.0,
            dropout: 0.0,
            spurious: 0.0,
            ..SonarConfig::default()
        }
    }

    /// The ranges (`None`: no echo) of `n` pings of `sensor` at `pose`.
    fn pings(config: SonarConfig, pose: Pose, sensor: SonarId, n: usize) -> Vec<Option<f32>> {
        let mut s = sonars(config);
        let mut got = Vec::new();
        let mut ms = 0;
        while got.len() < n {
            let now = Instant::from_millis(ms);
            s.fire_due(now, pose);
            while let Some(p) = s.pop(now) {
                if p.sensor == sensor {
                    got.push(match p.echo {
                        Echo::Range(r) => Some(r),
                        Echo::None => None,
                    });
                }
            }
            ms += 1;
        }
        got
    }

    #[test]
    fn warm_air_shortens_every_range_by_the_speed_of_sound() {
        assert_eq!(
            speed_of_sound_mm_s(20.0).to_bits(),
            SPEED_OF_SOUND_20C_MM_S.to_bits()
        );
        let warm = SonarConfig {
            speed_of_sound_mm_s: speed_of_sound_mm_s(30.0),
            ..exact()
        };
        let scale = (293.15_f32 / 303.15).sqrt();
        assert!((warm.range_scale() - scale).abs() < 1e-6);
        let pose = Pose::new(100.0, 20.0, 0.02);
        let cold = pings(exact(), pose, SonarId::Front, 3)[0].unwrap();
        let hot = pings(warm, pose, SonarId::Front, 3)[0].unwrap();
        // The beam's true range, (1062 − y_s)/cos θ, read at c₀/c.
        assert!((hot - scale * cold).abs() < 1e-3, "{hot} {cold}");
        assert!(
            (cold
                - (1062.0 - 20.0 - (420.0 * 0.02_f32.sin() + 362.0 * 0.02_f32.cos()))
                    / 0.02_f32.cos())
            .abs()
                < 1e-2
        );
    }

    #[test]
    fn a_mounting_error_turns_the_beam() {
        let beta = 2.0_f32.to_radians();
        let config = SonarConfig {
            front_offset_rad: beta,
            ..exact()
        };
        for theta in [0.0_f32, 0.03, -0.05] {
            let pose = Pose::new(0.0, 0.0, theta);
            let front = pings(config, pose, SonarId::Front, 1)[0].unwrap();
            let rear = pings(config, pose, SonarId::Rear, 1)[0].unwrap();
            // d/cos(θ − β) from the front sensor's face; the rear is exact.
            let d = |x_s: f32| 1062.0 - (x_s * theta.sin() + 362.0 * theta.cos());
            assert!(
                (front - d(420.0) / (theta - beta).cos()).abs() < 1e-2,
                "{theta}: {front}"
            );
            assert!((rear - d(-420.0) / theta.cos()).abs() < 1e-2);
        }
    }

    #[test]
    fn specular_loss_rises_linearly_to_the_half_angle() {
        let config = SonarConfig {
            specular_onset_rad: Some(4.0_f32.to_radians()),
            ..exact()
        };
        let at = |deg: f32| config.specular_loss(deg.to_radians());
        assert!(at(3.9).abs() < f32::EPSILON && (at(12.1) - 1.0).abs() < f32::EPSILON);
        assert!((at(6.0) - 0.25).abs() < 1e-5 && (at(10.0) - 0.75).abs() < 1e-5);
        // Without an onset: the sharp cut of the beam half-angle.
        assert!(exact().specular_loss(11.9_f32.to_radians()).abs() < f32::EPSILON);
        assert!((exact().specular_loss(12.1_f32.to_radians()) - 1.0).abs() < f32::EPSILON);
        // Counted: echoes at 6° from the wall normal come back 3 times in 4.
        let n = 4000;
        let got = pings(
            config,
            Pose::new(0.0, 0.0, 6.0_f32.to_radians()),
            SonarId::Front,
            n,
        );
        let returned = got.iter().flatten().count() as f64;
        let sd = (n as f64 * 0.75 * 0.25).sqrt();
        assert!((returned - 0.75 * n as f64).abs() < 4.0 * sd, "{returned}");
        let inside = pings(
            config,
            Pose::new(0.0, 0.0, 3.0_f32.to_radians()),
            SonarId::Front,
            200,
        );
        assert!(inside.iter().all(Option::is_some));
    }

    #[test]
    fn a_corridor_has_a_wall_on_each_side() {
        let corridor = SonarConfig {
            opposite_wall: Some(OppositeWall {
                distance_mm: 900.0,
                shape: WallShape::STRAIGHT,
            }),
            ..exact()
        };
        let mut s = sonars(corridor);
        let range = |s: &Sonars, pose| s.geometry(pose, SonarId::Front).unwrap().range_mm;
        assert!((range(&s, Pose::default()) - 700.0).abs() < 1e-3);
        // Turned around, the same pair looks at the other wall.
        let back = Pose::new(1000.0, 0.0, core::f32::consts::PI);
        assert!((range(&s, back) - 900.0).abs() < 1e-3);
        // Looking right: the other wall; turned around, the first one again
        // (out and back along one wall, with the pair turned).
        s.set_facing(WallSide::Right);
        assert!((range(&s, Pose::default()) - 900.0).abs() < 1e-3);
        assert!((range(&s, back) - 700.0).abs() < 1e-3);
        // One wall only: looking away from it sees nothing.
        let mut single = sonars(exact());
        single.set_facing(WallSide::Right);
        assert!(single.geometry(Pose::default(), SonarId::Front).is_none());
    }
}
