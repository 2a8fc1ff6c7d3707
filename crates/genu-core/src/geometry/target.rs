//! Contact targets: anything that answers a signed-distance query in its own frame — a closed
//! mesh ([`MeshSdf`]), an analytic sphere or half-space for tests and simple models, or a
//! condyle of the parametric femoral component in closed form.

use crate::geometry::implant_surface::{CondyleSurface, Distance};
use crate::geometry::query::{Feature, MeshSdf, SdQuery};
use crate::geometry::trochlea::TrochleaSurface;
use crate::math::{Mat3, Vec3};
use crate::mech::Pose;
use std::sync::Arc;

/// A body's contact geometry, in that body's frame (m).
#[derive(Debug, Clone)]
pub enum Target {
    /// Closed triangle mesh.
    Mesh(Arc<MeshSdf>),
    /// Sphere of radius (m) at `centre`.
    Sphere {
        /// Centre (m).
        centre: Vec3,
        /// Radius (m).
        radius: f64,
    },
    /// Half-space `n·(x − point) ≤ 0` (inside below the plane).
    HalfSpace {
        /// A point of the plane (m).
        point: Vec3,
        /// Outward unit normal.
        normal: Vec3,
    },
    /// The parametric femoral component's trochlear groove in closed form
    /// ([`TrochleaSurface::distance`]), placed by `frame` (geometry frame from the groove's).
    Trochlea {
        /// The surface.
        surface: TrochleaSurface,
        /// Geometry frame from the surface's frame.
        frame: Pose,
    },
    /// A condyle of the parametric femoral component in closed form
    /// ([`CondyleSurface::distance`], exact near the articular surface), placed by `frame`
    /// (the target's geometry frame from the condyle's femur frame).
    Condyle {
        /// The surface.
        surface: CondyleSurface,
        /// Geometry frame from the surface's frame.
        frame: Pose,
    },
}

impl Target {
    /// A closed form's distance, normal and Hessian in the geometry frame (`None` for a mesh,
    /// sphere or half-space, which answer through [`Target::query`]).
    fn closed_form(&self, p: &Vec3) -> Option<Distance> {
        let (d, frame) = match self {
            Target::Condyle { surface, frame } => {
                (surface.distance(&frame.inverse_apply(p)), frame)
            }
            Target::Trochlea { surface, frame } => {
                (surface.distance(&frame.inverse_apply(p)), frame)
            }
            _ => return None,
        };
        Some(Distance {
            sd: d.sd,
            normal: frame.r * d.normal,
            hessian: frame.r * d.hessian * frame.r.transpose(),
        })
    }

    /// Signed distance of `p` within `max_dist` (see [`MeshSdf::query`]).
    pub fn query(
        &self,
        p: &Vec3,
        max_dist: f64,
        hint: Option<u32>,
        smooth: bool,
    ) -> Option<SdQuery> {
        match self {
            Target::Mesh(m) => m.query(p, max_dist, hint, smooth),
            Target::Sphere { centre, radius } => {
                let d = p - centre;
                let r = d.norm();
                let sd = r - radius;
                if sd > max_dist || r < 1e-12 {
                    return None;
                }
                let n = d / r;
                Some(SdQuery {
                    sd,
                    normal: n,
                    hessian: (Mat3::identity() - n * n.transpose()) / r,
                    closest: centre + n * *radius,
                    flat: sd,
                    face: 0,
                    feature: Feature::Face,
                })
            }
            Target::HalfSpace { point, normal } => {
                let sd = normal.dot(&(p - point));
                if sd > max_dist {
                    return None;
                }
                Some(SdQuery {
                    sd,
                    normal: *normal,
                    hessian: Mat3::zeros(),
                    closest: p - sd * normal,
                    flat: sd,
                    face: 0,
                    feature: Feature::Face,
                })
            }
            Target::Condyle { .. } | Target::Trochlea { .. } => {
                let d = self.closed_form(p)?;
                if d.sd > max_dist {
                    return None;
                }
                Some(SdQuery {
                    sd: d.sd,
                    normal: d.normal,
                    hessian: d.hessian,
                    closest: p - d.sd * d.normal,
                    flat: d.sd,
                    face: 0,
                    feature: Feature::Face,
                })
            }
        }
    }

    /// As [`Target::query`], walking from the hint on meshes (see [`MeshSdf::query_walk`]).
    pub fn query_near(
        &self,
        p: &Vec3,
        max_dist: f64,
        hint: Option<u32>,
        smooth: bool,
    ) -> Option<SdQuery> {
        match (self, hint) {
            (Target::Mesh(m), Some(h)) => m.query_walk(p, max_dist, h, smooth),
            _ => self.query(p, max_dist, hint, smooth),
        }
    }

    /// The target's interpolated normal at a query's closest point and its derivative with
    /// the query point ([`MeshSdf::interpolated_normal`]); an analytic shape's normal is its
    /// distance's gradient already, with the distance's Hessian as its derivative.
    pub fn interpolated_normal(&self, q: &SdQuery) -> (Vec3, Mat3) {
        match self {
            Target::Mesh(m) => m.interpolated_normal(q),
            _ => (q.normal, q.hessian),
        }
    }

    /// As [`Target::query_near`], also giving a face near `p` to start the next walk from (see
    /// [`MeshSdf::query_walk_ending`]) even when there is no answer.
    pub fn query_near_ending(
        &self,
        p: &Vec3,
        max_dist: f64,
        hint: Option<u32>,
        smooth: bool,
    ) -> (Option<SdQuery>, Option<u32>) {
        match (self, hint) {
            (Target::Mesh(m), Some(h)) => {
                let (q, f) = m.query_walk_ending(p, max_dist, h, smooth);
                (q, Some(f))
            }
            _ => {
                let q = self.query(p, max_dist, hint, smooth);
                (q, q.map(|q| q.face))
            }
        }
    }

    /// How far the smooth distance can differ from the flat one at a point of flat distance
    /// `flat` (m; see [`MeshSdf::smooth_slack`]); the analytic shapes' distances are exact.
    pub fn smooth_slack(&self, flat: f64) -> f64 {
        match self {
            Target::Mesh(m) => m.smooth_slack(flat),
            _ => 0.0,
        }
    }

    /// As [`Target::smooth_slack`], for a point whose closest point lies within
    /// [`crate::geometry::query::SLACK_NEAR`] of face `face` ([`MeshSdf::near_slack`]).
    pub fn near_slack(&self, face: u32, flat: f64) -> f64 {
        match self {
            Target::Mesh(m) => m.near_slack(face, flat),
            _ => 0.0,
        }
    }

    /// The slack's growth with the distance ([`MeshSdf::slack_slope`]; 0 for the analytic
    /// shapes).
    pub fn slack_slope(&self) -> f64 {
        match self {
            Target::Mesh(m) => m.slack_slope(),
            _ => 0.0,
        }
    }

    /// Lower bound of the distance from `p` to the surface (cheap culling).
    pub fn distance_lower_bound(&self, p: &Vec3) -> f64 {
        match self {
            Target::Mesh(m) => m.box_distance(p),
            Target::Sphere { centre, radius } => ((p - centre).norm() - radius).max(0.0),
            Target::HalfSpace { point, normal } => normal.dot(&(p - point)).max(0.0),
            Target::Condyle { .. } | Target::Trochlea { .. } => {
                self.closed_form(p).map_or(0.0, |d| d.sd.max(0.0))
            }
        }
    }
}
