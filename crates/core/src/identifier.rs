//! What the two identifiers of `B_p` have in common: their input, their
//! output, and the validity and freeze rules (paper §4, math.md §4–5).
//!
//! Both identify the orientation-model gain `B_p` of `θ̇ = B_p·u` (see
//! [`crate::orientation_model`]) from the heading `θ` measured by the twin
//! sonars, once per identification period (500 ms in the paper):
//!
//! * [`crate::mrac::Mrac`], the paper's hyperstable parallel identifier;
//! * [`crate::rls::Rls`], recursive least squares on the integrated model,
//!   which reaches the Cramér–Rao bound.
//!
//! # Validity and freeze rules
//!
//! [`Validity::gate`] classifies every [`IdentifierInput`]:
//!
//! | condition | result |
//! |---|---|
//! | `dt` zero | `Err(InvalidTimeStep)`, state unchanged |
//! | `u` NaN, infinite or beyond `max_input_rad_s` | `Err(InvalidInput("u_rad_s"))`, state unchanged |
//! | time since the last usable heading beyond `max_gap` | [`Freeze::Gap`]: the heading reference is dropped and re-anchored on the next valid heading; the estimate of `B_p` is kept |
//! | no heading | [`Freeze::NoMeasurement`] |
//! | heading or its standard deviation NaN, infinite, `|θ|` beyond `max_heading_rad`, std not in `(0, max_heading_std_rad]` | [`Freeze::InvalidMeasurement`] |
//! | `|u|` below `min_excitation_rad_s` | [`Freeze::NotExciting`] |
//! | otherwise | the estimate adapts |
//!
//! A frozen step never changes the estimate of `B_p`. Sensor faults (NaN,
//! out-of-range headings) freeze rather than fail: they are expected in the
//! field and the identifier's state is not affected by them.

use crate::error::{Error, Result};
use crate::num::{non_negative_param, positive_param};
use crate::time::Duration;

/// A heading measurement relative to the wall, radians, positive
/// counter-clockwise, with its standard deviation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Heading {
    /// Heading, rad.
    pub rad: f32,
    /// Standard deviation of `rad`, rad, `> 0`.
    pub std_rad: f32,
}

/// One identification period's data.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IdentifierInput {
    /// Time since the previous update.
    pub dt: Duration,
    /// The model input `u` averaged over `dt`, rad/s
    /// (see [`crate::orientation_model::OrientationModel::input_rad_s`]).
    /// The average, not a sample: `u·dt` must be the integral of `u`.
    pub u_rad_s: f32,
    /// The heading at the end of `dt`, if the sonars produced one.
    pub heading: Option<Heading>,
}

/// Why an update did not adapt the estimate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Freeze {
    /// `|u|` was below the excitation threshold.
    NotExciting,
    /// No heading was supplied.
    NoMeasurement,
    /// The heading was not finite, out of range, or had an unusable
    /// standard deviation.
    InvalidMeasurement,
    /// Too long since the last usable heading: the heading reference was
    /// dropped.
    Gap,
}

/// What an update did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Status {
    /// The estimate adapted.
    Adapted,
    /// The first usable heading after a start, reset or gap: it became the
    /// heading reference; the estimate did not change.
    Anchored,
    /// The estimate did not change.
    Frozen(Freeze),
}

/// The identifier's view of `B_p` (dimensionless).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// The best estimate of `B_p` (MRAC: the average of `B_s` after its
    /// burn-in; RLS: the least-squares estimate), projected onto the
    /// configured interval.
    pub b_p: f32,
    /// The adaptive law's instantaneous parameter (MRAC: `B_s`, as in the
    /// paper's Fig. 10; RLS: the same as `b_p`).
    pub b_p_instant: f32,
    /// The identifier's own estimate of the standard deviation of `b_p`
    /// (MRAC: the spread of `B_s` about its average; RLS: from its
    /// covariance), when it has one.
    pub b_p_std: Option<f32>,
    /// Number of updates that adapted the estimate.
    pub updates: u32,
    /// What the last update did.
    pub status: Status,
    /// `true` when `b_p` is held at an end of the projection interval.
    pub at_bound: bool,
}

/// An identifier of `B_p`, or of the whole track geometry.
///
/// The supervisor calls [`Identifier::observe_motion`] and
/// [`Identifier::observe_heading`] every control period (the measured track
/// distances, each new heading once) and [`Identifier::update`] every
/// identification period. The orientation-model identifiers (MRAC, RLS) use
/// only `update`, with the period's integral of `u` and its heading; the
/// joint estimator of `C_R` and the gauge
/// ([`crate::track_geometry::GeometryEstimator`]) uses every motion and
/// every heading, and answers `update` with its current estimate.
pub trait Identifier {
    /// One identification period.
    ///
    /// # Errors
    /// [`Error::InvalidTimeStep`] or [`Error::InvalidInput`] as described by
    /// [`Validity::gate`]; the identifier is then unchanged.
    fn update(&mut self, input: &IdentifierInput) -> Result<Estimate>;

    /// The current estimate, without updating.
    fn estimate(&self) -> Estimate;

    /// Drops the heading reference, keeping the estimate of `B_p`: call it
    /// when the heading changed for reasons the model does not describe (a
    /// commanded turn, the robot lifted). The next valid heading anchors.
    fn reanchor(&mut self);

    /// Back to the initial state of the configuration.
    fn reset(&mut self);

    /// The encoder distances (mm, at the nominal diameter) the tracks
    /// travelled in `dt`. Ignored by identifiers of the orientation model.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] or [`Error::InvalidTimeStep`] for a distance
    /// or span the identifier refuses; it is then unchanged.
    fn observe_motion(&mut self, distance: crate::tracks::Tracks<f32>, dt: Duration) -> Result<()> {
        let _ = (distance, dt);
        Ok(())
    }

    /// A heading measured at the end of the motion observed so far.
    /// Ignored by identifiers of the orientation model (they take one
    /// heading per identification period in [`Identifier::update`]).
    ///
    /// # Errors
    /// As the identifier documents; it is then unchanged.
    fn observe_heading(&mut self, heading: Heading) -> Result<()> {
        let _ = heading;
        Ok(())
    }

    /// The identified track geometry, for identifiers that estimate it
    /// (`None` for those of `B_p` alone).
    fn geometry(&self) -> Option<crate::track_geometry::GeometryEstimate> {
        None
    }

    /// `true` for identifiers that learn from every motion and heading
    /// (turns included), so that the supervisor neither re-anchors them on
    /// turns nor needs the period's `u`.
    fn uses_motion(&self) -> bool {
        false
    }

    /// Whether the wall was straight enough for the identification's
    /// accuracy ([`crate::wall_check`]), for identifiers that can tell
    /// (`None`: this one cannot).
    fn wall_check(&self) -> Option<crate::wall_check::WallCheck> {
        None
    }
}

/// The shared validity and freeze rules.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Validity {
    /// Smallest `|u|` that counts as exciting, rad/s, `>= 0`.
    pub min_excitation_rad_s: f32,
    /// Largest plausible `|u|`, rad/s, `> 0`; beyond it the input is an error.
    pub max_input_rad_s: f32,
    /// Largest plausible `|θ|`, rad, `> 0`.
    pub max_heading_rad: f32,
    /// Largest usable heading standard deviation, rad, `> 0`.
    pub max_heading_std_rad: f32,
    /// Longest time without a usable heading that is bridged; beyond it the
    /// heading reference is dropped.
    pub max_gap: Duration,
}

impl Default for Validity {
    /// Exciting from 0.01 rad/s (about 2.7 mm/s per track on the paper's
    /// robot), inputs up to 10 rad/s, headings within ±1 rad with a standard
    /// deviation up to 0.05 rad (≈ 3°), gaps up to 5 s bridged.
    fn default() -> Self {
        Self {
            min_excitation_rad_s: 0.01,
            max_input_rad_s: 10.0,
            max_heading_rad: 1.0,
            max_heading_std_rad: 0.05,
            max_gap: Duration::from_secs(5),
        }
    }
}

/// The verdict of [`Validity::gate`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Gate {
    /// Adapt with this heading.
    Use(Heading),
    /// The heading is usable, but `u` is not exciting: track it without
    /// adapting.
    Track(Heading),
    /// Do not adapt.
    Freeze(Freeze),
}

impl Validity {
    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the first bad field.
    pub fn validate(&self) -> Result<()> {
        non_negative_param(self.min_excitation_rad_s, "min_excitation_rad_s")?;
        positive_param(self.max_input_rad_s, "max_input_rad_s")?;
        positive_param(self.max_heading_rad, "max_heading_rad")?;
        positive_param(self.max_heading_std_rad, "max_heading_std_rad")?;
        if self.max_gap.is_zero() {
            return Err(Error::InvalidParameter("max_gap"));
        }
        Ok(())
    }

    /// Classifies an input; `since_heading` is the time since the last usable
    /// heading including this input's `dt` (`None` when there is no heading
    /// reference).
    ///
    /// The rules assume a validated `Validity` (finite limits, as every
    /// identifier checks at construction): the limits then reject NaN and
    /// infinite inputs by comparison alone.
    ///
    /// # Errors
    /// See the module documentation.
    pub fn gate(&self, input: &IdentifierInput, since_heading: Option<Duration>) -> Result<Gate> {
        if input.dt.is_zero() {
            return Err(Error::InvalidTimeStep {
                dt_us: 0,
                max_us: u64::MAX,
            });
        }
        // Comparisons only: each is false for NaN, and with the limits
        // finite (as `validate` requires of them) they reject infinities too.
        let u = input.u_rad_s;
        let plausible_u = libm::fabsf(u) <= self.max_input_rad_s;
        if !plausible_u {
            return Err(Error::InvalidInput("u_rad_s"));
        }
        if since_heading.is_some_and(|t| t > self.max_gap) {
            return Ok(Gate::Freeze(Freeze::Gap));
        }
        let Some(h) = input.heading else {
            return Ok(Gate::Freeze(Freeze::NoMeasurement));
        };
        let plausible = libm::fabsf(h.rad) <= self.max_heading_rad
            && h.std_rad > 0.0
            && h.std_rad <= self.max_heading_std_rad;
        if !plausible {
            return Ok(Gate::Freeze(Freeze::InvalidMeasurement));
        }
        if libm::fabsf(u) < self.min_excitation_rad_s {
            return Ok(Gate::Track(h));
        }
        Ok(Gate::Use(h))
    }
}

/// A projection interval for `B_p` (dimensionless), `min < max`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    /// Lower end.
    pub min: f32,
    /// Upper end.
    pub max: f32,
}

impl Bounds {
    /// `B_p` in `[-0.05, 0.05]`: on the paper's robot with `C_R = 1` in force,
    /// radius ratios from about 0.95 to 1.05.
    pub const DEFAULT: Self = Self {
        min: -0.05,
        max: 0.05,
    };

    /// Checks that both ends are finite and `min < max`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] (`bounds`).
    pub fn validate(&self) -> Result<()> {
        if self.min.is_finite() && self.max.is_finite() && self.min < self.max {
            Ok(())
        } else {
            Err(Error::InvalidParameter("bounds"))
        }
    }

    /// `b` projected onto the interval, and whether it was moved.
    #[must_use]
    pub fn project(&self, b: f32) -> (f32, bool) {
        if b < self.min {
            (self.min, true)
        } else if b > self.max {
            (self.max, true)
        } else {
            (b, false)
        }
    }

    /// `true` when `b` is at (or beyond) an end.
    #[must_use]
    pub fn touches(&self, b: f32) -> bool {
        b <= self.min || b >= self.max
    }
}

impl Default for Bounds {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// Either identifier, chosen at run time (a scenario file, a firmware
/// setting) without making the supervisor generic over the choice.
// No allocator: the joint estimator's filters (one per walk level) and the
// out-and-back store (about 8 KiB) live in their variants, and the
// supervisor owns one identifier for its whole life.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum AnyIdentifier {
    /// The paper's MRAC parallel identifier.
    Mrac(crate::mrac::Mrac),
    /// Recursive least squares.
    Rls(crate::rls::Rls),
    /// The joint estimator of `C_R` and the effective gauge.
    Joint(crate::track_geometry::GeometryEstimator),
    /// The joint estimator fed heading closures out and back along one
    /// wall ([`crate::out_and_back`]).
    OutAndBack(crate::out_and_back::OutAndBack),
}

impl Identifier for AnyIdentifier {
    fn update(&mut self, input: &IdentifierInput) -> Result<Estimate> {
        match self {
            Self::Mrac(m) => m.update(input),
            Self::Rls(r) => r.update(input),
            Self::Joint(j) => j.update(input),
            Self::OutAndBack(o) => o.update(input),
        }
    }

    fn estimate(&self) -> Estimate {
        match self {
            Self::Mrac(m) => m.estimate(),
            Self::Rls(r) => r.estimate(),
            Self::Joint(j) => Identifier::estimate(j),
            Self::OutAndBack(o) => Identifier::estimate(o),
        }
    }

    fn reanchor(&mut self) {
        match self {
            Self::Mrac(m) => m.reanchor(),
            Self::Rls(r) => r.reanchor(),
            Self::Joint(j) => j.reanchor(),
            Self::OutAndBack(o) => o.reanchor(),
        }
    }

    fn reset(&mut self) {
        match self {
            Self::Mrac(m) => m.reset(),
            Self::Rls(r) => r.reset(),
            Self::Joint(j) => j.reset(),
            Self::OutAndBack(o) => o.reset(),
        }
    }

    fn observe_motion(&mut self, distance: crate::tracks::Tracks<f32>, dt: Duration) -> Result<()> {
        match self {
            Self::Joint(j) => j.observe_motion(distance, dt),
            Self::OutAndBack(o) => o.observe_motion(distance, dt),
            Self::Mrac(_) | Self::Rls(_) => Ok(()),
        }
    }

    fn observe_heading(&mut self, heading: Heading) -> Result<()> {
        match self {
            Self::Joint(j) => j.observe_heading(heading),
            Self::OutAndBack(o) => o.observe_heading(heading),
            Self::Mrac(_) | Self::Rls(_) => Ok(()),
        }
    }

    fn geometry(&self) -> Option<crate::track_geometry::GeometryEstimate> {
        match self {
            Self::Joint(j) => Some(j.estimate()),
            Self::OutAndBack(o) => o.geometry(),
            Self::Mrac(_) | Self::Rls(_) => None,
        }
    }

    fn uses_motion(&self) -> bool {
        matches!(self, Self::Joint(_) | Self::OutAndBack(_))
    }

    fn wall_check(&self) -> Option<crate::wall_check::WallCheck> {
        match self {
            Self::Joint(j) => j.wall_check(),
            Self::OutAndBack(o) => Identifier::wall_check(o),
            Self::Mrac(_) | Self::Rls(_) => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn input(u: f32, heading: Option<Heading>) -> IdentifierInput {
        IdentifierInput {
            dt: Duration::from_millis(500),
            u_rad_s: u,
            heading,
        }
    }

    const H: Heading = Heading {
        rad: 0.01,
        std_rad: 0.002,
    };

    #[test]
    fn gate_table() {
        let v = Validity::default();
        assert_eq!(v.gate(&input(0.07, Some(H)), None), Ok(Gate::Use(H)));
        assert_eq!(v.gate(&input(0.001, Some(H)), None), Ok(Gate::Track(H)));
        // The edges belong to the valid side: |u| at the excitation
        // threshold adapts, a heading at its limits is plausible, a gap of
        // exactly max_gap is no gap.
        let at = v.min_excitation_rad_s;
        assert_eq!(v.gate(&input(-at, Some(H)), None), Ok(Gate::Use(H)));
        let edge = Heading {
            rad: -v.max_heading_rad,
            std_rad: v.max_heading_std_rad,
        };
        assert_eq!(v.gate(&input(0.07, Some(edge)), None), Ok(Gate::Use(edge)));
        assert_eq!(
            v.gate(&input(0.07, Some(H)), Some(v.max_gap)),
            Ok(Gate::Use(H))
        );
        assert_eq!(
            v.gate(&input(0.07, None), None),
            Ok(Gate::Freeze(Freeze::NoMeasurement))
        );
        for bad in [
            Heading { rad: f32::NAN, ..H },
            Heading { rad: 2.0, ..H },
            Heading { std_rad: 0.0, ..H },
            Heading {
                std_rad: f32::INFINITY,
                ..H
            },
            Heading { std_rad: 0.5, ..H },
        ] {
            assert_eq!(
                v.gate(&input(0.07, Some(bad)), None),
                Ok(Gate::Freeze(Freeze::InvalidMeasurement)),
                "{bad:?}"
            );
        }
        assert_eq!(
            v.gate(&input(0.07, Some(H)), Some(Duration::from_secs(6))),
            Ok(Gate::Freeze(Freeze::Gap))
        );
        assert_eq!(
            v.gate(&input(f32::NAN, Some(H)), None),
            Err(Error::InvalidInput("u_rad_s"))
        );
        assert_eq!(
            v.gate(&input(1e3, Some(H)), None),
            Err(Error::InvalidInput("u_rad_s"))
        );
        let mut zero = input(0.07, Some(H));
        zero.dt = Duration::ZERO;
        assert!(matches!(
            v.gate(&zero, None),
            Err(Error::InvalidTimeStep { .. })
        ));
    }

    #[test]
    fn bounds_project() {
        let b = Bounds::DEFAULT;
        assert_eq!(b.project(0.1), (0.05, true));
        assert_eq!(b.project(-0.1), (-0.05, true));
        assert_eq!(b.project(0.01), (0.01, false));
        assert!(b.touches(0.05) && b.touches(-0.05) && b.touches(0.06));
        assert_eq!(b.project(0.05), (0.05, false), "at the end is inside");
        assert_eq!(b.project(-0.05), (-0.05, false));
        assert!(!b.touches(0.0) && !b.touches(0.049));
        assert!(Bounds { min: 1.0, max: 0.0 }.validate().is_err());
        assert!(
            Bounds {
                min: f32::NAN,
                max: 0.0
            }
            .validate()
            .is_err()
        );
    }
}
