//! A body twist — forward speed `v` and turn rate `ω` — and the two track
//! speeds that drive it, for a robot whose tracks are `b` apart (the
//! effective gauge `χ·b` of a skid-steered robot):
//!
//! ```text
//! v_L = v − ω·b/2        v = (v_L + v_R)/2
//! v_R = v + ω·b/2        ω = (v_R − v_L)/b
//! ```
//!
//! This is the convention of ROS's `geometry_msgs/Twist` (`linear.x`,
//! `angular.z`, counter-clockwise positive) in this crate's units: a
//! planner's twist becomes the track targets the executive takes, and the
//! measured track speeds become the twist odometry reports.
//!
//! ```
//! use crosstrack_core::twist::Twist;
//! // 100 mm/s while turning left at 0.1 rad/s on a 600 mm gauge.
//! let tracks = Twist { v_mm_s: 100.0, omega_rad_s: 0.1 }.to_tracks(600.0)?;
//! assert_eq!((tracks.left, tracks.right), (70.0, 130.0));
//! let back = Twist::from_tracks(tracks, 600.0)?;
//! assert!((back.omega_rad_s - 0.1).abs() < 1e-6);
//! # Ok::<(), crosstrack_core::Error>(())
//! ```

use crate::error::{Error, Result};
use crate::tracks::Tracks;

/// A body twist.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Twist {
    /// Forward speed of the body centre, mm/s.
    pub v_mm_s: f32,
    /// Turn rate, rad/s, counter-clockwise positive.
    pub omega_rad_s: f32,
}

fn gauge(gauge_mm: f32) -> Result<f32> {
    if gauge_mm.is_finite() && gauge_mm > 0.0 {
        Ok(gauge_mm)
    } else {
        Err(Error::InvalidParameter("gauge_mm"))
    }
}

impl Twist {
    /// The track speeds (mm/s) that drive this twist with tracks
    /// `gauge_mm` apart.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a gauge that is not a positive
    /// finite length; [`Error::InvalidInput`] for a non-finite twist or
    /// track speed.
    pub fn to_tracks(self, gauge_mm: f32) -> Result<Tracks<f32>> {
        let half = 0.5 * gauge(gauge_mm)?;
        let tracks = Tracks::new(
            self.v_mm_s - self.omega_rad_s * half,
            self.v_mm_s + self.omega_rad_s * half,
        );
        if tracks.is_finite() {
            Ok(tracks)
        } else {
            Err(Error::InvalidInput("twist"))
        }
    }

    /// The twist that track speeds `tracks` (mm/s) drive, tracks
    /// `gauge_mm` apart.
    ///
    /// # Errors
    /// As [`Twist::to_tracks`].
    pub fn from_tracks(tracks: Tracks<f32>, gauge_mm: f32) -> Result<Self> {
        let b = gauge(gauge_mm)?;
        let twist = Self {
            v_mm_s: tracks.mean(),
            omega_rad_s: tracks.difference() / b,
        };
        if twist.v_mm_s.is_finite() && twist.omega_rad_s.is_finite() {
            Ok(twist)
        } else {
            Err(Error::InvalidInput("tracks"))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_spot_turn_and_a_straight_line() {
        // Spinning on the spot: equal and opposite tracks, ω·b/2 each.
        let t = Twist {
            v_mm_s: 0.0,
            omega_rad_s: 1.0,
        }
        .to_tracks(600.0)
        .unwrap();
        assert_eq!((t.left, t.right), (-300.0, 300.0));
        let s = Twist {
            v_mm_s: 250.0,
            omega_rad_s: 0.0,
        }
        .to_tracks(600.0)
        .unwrap();
        assert_eq!((s.left, s.right), (250.0, 250.0));
    }

    #[test]
    fn the_round_trip_is_the_identity_and_the_turn_radius_is_v_over_omega() {
        for (v, w) in [(100.0, 0.1), (-50.0, 0.3), (10.0, -2.0)] {
            let tw = Twist {
                v_mm_s: v,
                omega_rad_s: w,
            };
            let tracks = tw.to_tracks(660.0).unwrap();
            let back = Twist::from_tracks(tracks, 660.0).unwrap();
            assert!((back.v_mm_s - v).abs() < 1e-4 && (back.omega_rad_s - w).abs() < 1e-6);
            // The body centre's radius R = v/ω: the tracks run at ω·(R ∓ b/2).
            let r = v / w;
            assert!((tracks.left - w * (r - 330.0)).abs() < 1e-3);
        }
    }

    #[test]
    fn bad_gauges_and_values_are_refused() {
        let t = Twist {
            v_mm_s: 1.0,
            omega_rad_s: 0.0,
        };
        for g in [0.0, -1.0, f32::NAN, f32::INFINITY] {
            assert_eq!(t.to_tracks(g), Err(Error::InvalidParameter("gauge_mm")));
            assert_eq!(
                Twist::from_tracks(Tracks::both(1.0), g),
                Err(Error::InvalidParameter("gauge_mm"))
            );
        }
        assert_eq!(
            Twist {
                v_mm_s: f32::NAN,
                omega_rad_s: 0.0
            }
            .to_tracks(600.0),
            Err(Error::InvalidInput("twist"))
        );
        assert_eq!(
            Twist::from_tracks(Tracks::new(f32::MAX, -f32::MAX), 1e-30),
            Err(Error::InvalidInput("tracks"))
        );
    }
}
