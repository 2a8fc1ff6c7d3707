//! Driven joints: a revolute to the ground whose angle follows a quintic profile in time (the
//! passive flexion's dummy part).

use crate::math::{exp_so3, Vec3};
use crate::mech::{BodyId, BodyState, Pose};

/// A prescribed joint angle as a function of time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Drive {
    /// Angle at the start (rad) — the assembly pose.
    pub from: f64,
    /// Angle at the end (rad).
    pub to: f64,
    /// Start time (s).
    pub t0: f64,
    /// End time (s).
    pub t1: f64,
}

impl Drive {
    /// Quintic 10s³ − 15s⁴ + 6s⁵ from `from` to `to` over [t0, t1] ([`crate::control::trajectory::Quintic`]):
    /// (angle, rate).
    pub fn at(&self, t: f64) -> (f64, f64) {
        let (angle, rate, _) = crate::control::trajectory::Quintic {
            from: self.from,
            to: self.to,
            t0: self.t0,
            t1: self.t1,
        }
        .at(t);
        (angle, rate)
    }

    /// The time at which the drive reaches `angle` (rad), by bisection on the monotone
    /// profile.
    pub fn time_of(&self, angle: f64) -> f64 {
        let (mut lo, mut hi) = (self.t0, self.t1);
        let up = self.to >= self.from;
        for _ in 0..80 {
            let mid = 0.5 * (lo + hi);
            if (self.at(mid).0 < angle) == up {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    }
}

/// A driven revolute joint to the ground.
#[derive(Debug, Clone)]
pub struct DrivenJoint {
    /// Joint name.
    pub name: String,
    /// Driven rigid body.
    pub body: BodyId,
    /// Joint centre (m, world).
    pub origin: Vec3,
    /// Axis (unit, world).
    pub axis: Vec3,
    /// Its drive.
    pub drive: Drive,
    /// The body's pose at assembly.
    pub assembly: Pose,
}

impl DrivenJoint {
    /// The driven body's state when the joint angle is `angle` (rad) turning at `rate` (rad/s).
    pub fn state_at_angle(&self, angle: f64, rate: f64) -> BodyState {
        let rot = exp_so3(&(self.axis * (angle - self.drive.from)));
        let p = self.origin + rot * (self.assembly.p - self.origin);
        let w = self.axis * rate;
        BodyState {
            world_from_body: Pose {
                r: rot * self.assembly.r,
                p,
            },
            v: w.cross(&(p - self.origin)),
            w,
        }
    }
}
