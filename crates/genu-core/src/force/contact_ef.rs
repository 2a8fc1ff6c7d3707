//! Elastic-foundation contact (thesis §2.3.2): the sampled surface of body A (an insert) is
//! divided into elements (columns) of area A_i; each is a linear spring layer of thickness h:
//!
//! ```text
//!     p = (1 − ν) E δ / ((1 + ν)(1 − 2ν) h)                      (thesis eq. 6)
//!     K_el = A_i (1 − ν) E / ((1 + ν)(1 − 2ν) h),   e = 1
//!     F_i  = max(0, K_el δ_i + STEP(δ_i, 0, 0, δ_max, C_max) δ̇_i),   p_i = F_i / A_i
//! ```
//!
//! δ_i is the depth of the element's centre in the target, positive inside: on a mesh by
//! default its **smooth signed distance** ([`crate::geometry::query`]: ½ (d_flat + d_tan) at
//! the nearest point, exact to second order on a curved surface the mesh tessellates, the
//! flat distance across creases and at open rims), or with [`MeshDistance::Flat`] the distance
//! to the **nearest point** of the faceted mesh as it is (on a face, an edge or a vertex).
//! Both estimate the distance to the femoral surface the mesh tessellates (physics.md); the
//! faceted one rocks a coarse condyle over its facets, which the smooth one does not (their
//! errors against the closed form: docs/validation.md). The force acts along the target's
//! **interpolated normal** at that point, n_s = Σ b_k n_k / |Σ b_k n_k| (the closest point's
//! barycentric weights b_k on its face's crease-aware corner normals n_k,
//! [`crate::geometry::query::MeshSdf::interpolated_normal`]), not along the distance's
//! gradient g: inside a faceted condyle g is the face's normal, and it turns by the facets'
//! angle (6° on a coarse mesh) where an element's closest point passes to the next face, so
//! the foundation's force stepped at every such crossing and Newton cycled there; n_s turns
//! only by that jump of the closest point over the radius. On a smooth target (an analytic
//! shape) n_s = g. Jacobian per element, with u the element centre relative to B:
//!
//! ```text
//!     ∂f/∂u = −K_el n_s gᵀ + F N,     N = ∂n_s/∂u = Σ_k (I − n_s n_sᵀ) n_k / |Σ b_k n_k| · ∂b_kᵀ
//! ```
//!
//! (∂b_k/∂u: the barycentric gradients on a face, ±e/|e|² along an edge e, 0 at a vertex) — not
//! symmetric: the forces are not the gradient of the stored energy ½ K_el δ², which `loads`
//! reports. Friction, if given, acts on each element against its own slip in the plane normal
//! to n_s. The contact centre is the force-weighted element centroid.

use super::contact_terms::{PairTerms, PointElement};
use super::friction::Friction;
use super::{Category, ContactPair, EvalContext, ForceElement};
use crate::geometry::search::{Hit, HitFilter, SampleSearch, SampleTarget, SearchCache};
use crate::geometry::target::Target;
use crate::math::{step, Vec3};
use crate::mech::loads::{Block6, PointSum};
use crate::mech::{BodyId, Loads, Scratch};

/// Foundation stiffness per unit area `(1 − ν) E / ((1 + ν)(1 − 2ν) h)` (Pa/m) from the
/// modulus E (Pa), Poisson's ratio ν and layer thickness h (m).
pub fn foundation_modulus(e_pa: f64, nu: f64, h_m: f64) -> f64 {
    (1.0 - nu) * e_pa / ((1.0 + nu) * (1.0 - 2.0 * nu) * h_m)
}

/// The candidate lists' skin beyond the depth's reach (m). A thinner one (20 µm) measured
/// fewer elements a flexion, but a region of contact that appears apart from the list is
/// found only once the skin joins it to the list, and it joined later (docs/validation.md).
const SKIN: f64 = 0.05e-3;

/// How a foundation element's depth is measured in a mesh target.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MeshDistance {
    /// The smooth signed distance (second order on the tessellated surface; the default).
    #[default]
    Smooth,
    /// The distance to the faceted mesh as it is.
    Flat,
}

/// An elastic-foundation contact.
#[derive(Debug)]
pub struct FoundationContact {
    /// Name.
    pub name: String,
    /// Body carrying the elements (A).
    pub body_a: BodyId,
    /// Element centres, COM-relative coordinates of A (m).
    pub centres: Vec<Vec3>,
    /// Element areas (m²).
    pub areas: Vec<f64>,
    /// Foundation modulus (Pa/m): element stiffness = modulus × area.
    pub modulus: f64,
    /// Maximum damping per element C_max (N·s/m).
    pub c_max: f64,
    /// Damping ramp δ_max (m).
    pub d_max: f64,
    /// Target body (B).
    pub body_b: BodyId,
    /// Target geometry.
    pub target: Target,
    /// B's COM in its geometry frame (m).
    pub target_com: Vec3,
    /// Friction per element.
    pub friction: Option<Friction>,
    /// Candidate search.
    pub search: SampleSearch,
    /// The layer's thickness h (m; infinite when not given): an element deeper than it has
    /// gone through the layer, where the law no longer holds (`max_depth_mm` shows it).
    pub layer: f64,
}

/// Output columns of an elastic-foundation contact (`max_depth_mm`: the deepest element's
/// penetration, which must stay below the layer's thickness).
pub const EF_OUTPUTS: [&str; 8] = [
    "force_N",
    "peak_pressure_MPa",
    "point_x_mm",
    "point_y_mm",
    "point_z_mm",
    "area_mm2",
    "elements",
    "max_depth_mm",
];

impl FoundationContact {
    /// Creates the contact (the smooth distance; the lists' skin [`SKIN`] beyond the depth's
    /// reach: the insert slides ≈ 0.4 mm per degree, so the list is rebuilt about once an
    /// angle whatever the skin, and a thin one lists fewer elements).
    pub fn new(
        pair: ContactPair,
        centres: Vec<Vec3>,
        areas: Vec<f64>,
        modulus: f64,
        target: Target,
        target_com: Vec3,
    ) -> FoundationContact {
        let ContactPair {
            name,
            body_a,
            body_b,
        } = pair;
        let search = SampleSearch::new(&centres, SKIN, true).with_interpolated_normals();
        let fc = FoundationContact {
            name,
            body_a,
            centres,
            areas,
            modulus,
            c_max: 0.0,
            d_max: 1e-4,
            body_b,
            target,
            target_com,
            friction: None,
            search,
            layer: f64::INFINITY,
        };
        fc.with_distance(MeshDistance::Smooth)
    }

    /// Measures the depth as `distance` says (on an analytic target both are its exact
    /// distance).
    ///
    /// The list's skin is [`SKIN`] beyond what the depth can reach: with the smooth distance
    /// that is the target's slack beyond the flat distance the lists hold (on coarse facets
    /// the slack alone would use up a fixed skin, and the list be rebuilt at every step).
    pub fn with_distance(mut self, distance: MeshDistance) -> FoundationContact {
        let smooth = distance == MeshDistance::Smooth;
        self.search.smooth = smooth;
        self.search.skin = SKIN
            + if smooth {
                self.target.smooth_slack(SKIN)
            } else {
                0.0
            };
        self
    }

    /// Gives the elements' adjacency (e.g. [`crate::geometry::mesh::edge_adjacency`] of
    /// their faces): the candidate lists are then rebuilt by flood fill from the previous one
    /// ([`SampleSearch::with_neighbours`]).
    pub fn with_neighbours(mut self, neighbours: Vec<Vec<u32>>) -> FoundationContact {
        self.search = self.search.with_neighbours(neighbours);
        self
    }

    /// Checks every rebuilt candidate list for regions of contact apart from it
    /// ([`SampleSearch::with_island_guard`]).
    pub fn with_island_guard(mut self) -> FoundationContact {
        self.search = self.search.with_island_guard();
        self
    }

    /// The element centres and the target they are measured against.
    fn sample_target(&self) -> SampleTarget<'_> {
        SampleTarget {
            samples: &self.centres,
            target: &self.target,
            com: &self.target_com,
        }
    }
}

/// A foundation's per-run state: its candidate search's cache and the hits' buffer (kept,
/// so that an evaluation allocates nothing once it has grown).
#[derive(Debug, Default)]
struct RunState {
    cache: SearchCache,
    hits: Vec<Hit>,
}

/// One element's spring at a hit: its index, its centre's levers and relative velocity, its
/// stiffness K_el = E_eff · A, its damping and its normal force
/// F = max(0, K_el δ + c(δ) δ̇) — what the forces and the pressure map both use.
struct Element {
    i: usize,
    ra: Vec3,
    x: Vec3,
    rb: Vec3,
    vrel: Vec3,
    kel: f64,
    c: f64,
    fmag: f64,
}

impl FoundationContact {
    /// The element of hit `h` with the distance's gradient `grad` (`damping`: the context's).
    fn element(
        &self,
        sa: &crate::mech::BodyState,
        sb: &crate::mech::BodyState,
        damping: bool,
        h: &crate::geometry::search::Hit,
        grad: Vec3,
    ) -> Element {
        let i = h.idx as usize;
        let kel = self.modulus * self.areas[i];
        let ra = sa.world_from_body.r * self.centres[i];
        let x = sa.world_from_body.p + ra;
        let rb = x - sb.world_from_body.p;
        let vrel = sa.point_velocity(&ra) - sb.point_velocity(&rb);
        let ddot = -grad.dot(&vrel);
        let c = if damping {
            step(h.depth, 0.0, 0.0, self.d_max, self.c_max).0
        } else {
            0.0
        };
        Element {
            i,
            ra,
            x,
            rb,
            vrel,
            kel,
            c,
            fmag: (kel * h.depth + c * ddot).max(0.0),
        }
    }
}

impl ForceElement for FoundationContact {
    fn detached(&self, bodies: &[crate::mech::Body]) -> bool {
        super::without_dofs(bodies, self.body_b)
    }
    fn name(&self) -> &str {
        &self.name
    }
    fn category(&self) -> Category {
        Category::Contact
    }
    fn outputs(&self) -> Vec<&'static str> {
        EF_OUTPUTS.to_vec()
    }
    fn sampled_body(&self) -> Option<BodyId> {
        Some(self.body_a)
    }
    fn limit_violation(&self, out: &[f64]) -> Option<String> {
        (out[7] * 1e-3 > self.layer).then(|| {
            format!(
                "an element of '{}' is {:.2} mm deep, through its {:.2} mm layer: the elastic foundation does not hold there (a stiffer or thicker layer, or a smaller load)",
                self.name,
                out[7],
                self.layer * 1e3
            )
        })
    }
    fn pressure_map(&self, ctx: &EvalContext) -> Option<Vec<(Vec3, f64)>> {
        // each element's normal force over its area, as `eval` has it (damping included)
        let mut p = vec![0.0; self.centres.len()];
        let (sa, sb) = (&ctx.states[self.body_a], &ctx.states[self.body_b]);
        let rel = ctx.b_from_a(self.body_b, self.body_a);
        let mut cache = SearchCache::default();
        let hits = self.search.hits(
            &mut cache,
            &self.sample_target(),
            &rel,
            &sb.world_from_body.r,
            HitFilter {
                window: None,
                min_depth: 0.0,
            },
        );
        let grads = cache.gradients();
        for (k, h) in hits.iter().enumerate() {
            let grad = grads.get(k).copied().unwrap_or(h.n);
            let e = self.element(sa, sb, ctx.damping, h, grad);
            p[e.i] = e.fmag / self.areas[e.i];
        }
        Some(self.centres.iter().copied().zip(p).collect())
    }
    fn clearance(&self, ctx: &EvalContext, scratch: &mut Scratch, below: f64) -> Option<f64> {
        let rel = ctx.b_from_a(self.body_b, self.body_a);
        Some(self.search.clearance(
            &mut scratch.get::<RunState>().cache,
            &self.sample_target(),
            &rel,
            below,
        ))
    }

    fn eval(&self, ctx: &EvalContext, scratch: &mut Scratch, loads: &mut Loads, out: &mut [f64]) {
        out.fill(0.0);
        let sa = &ctx.states[self.body_a];
        let sb = &ctx.states[self.body_b];
        let (da, db) = (ctx.bodies[self.body_a].dof, ctx.bodies[self.body_b].dof);
        let rel = ctx.b_from_a(self.body_b, self.body_a);
        let RunState { cache, hits } = scratch.get::<RunState>();
        self.search.hits_into(
            cache,
            &self.sample_target(),
            &rel,
            &sb.world_from_body.r,
            HitFilter {
                window: None,
                min_depth: 0.0,
            },
            hits,
        );
        let grads = cache.gradients();
        let mut total = 0.0;
        let mut moment = Vec3::zeros();
        let mut peak: f64 = 0.0;
        let mut area = 0.0;
        let mut count = 0.0;
        let mut deepest: f64 = 0.0;
        let friction = self.friction.map(|f| {
            if ctx.stiction {
                f
            } else {
                f.without_stiction()
            }
        });
        let mut fixed = FixedSums::default();
        let mut pair = PairTerms::default();
        for (k, h) in hits.iter().enumerate() {
            // the distance's gradient; a search without interpolated normals reports it as n
            let grad = grads.get(k).copied().unwrap_or(h.n);
            let Element {
                i,
                ra,
                x,
                rb,
                vrel,
                kel,
                c,
                fmag,
            } = self.element(sa, sb, ctx.damping, h, grad);
            loads.energy += 0.5 * kel * h.depth * h.depth;
            deepest = deepest.max(h.depth);
            if fmag <= 0.0 {
                continue;
            }
            total += fmag;
            moment += fmag * x;
            peak = peak.max(fmag / self.areas[i]);
            area += self.areas[i];
            count += 1.0;
            let el = PointElement {
                n: h.n,
                h: h.h,
                grad,
                ra,
                rb,
                vrel,
                kel,
                c,
                fmag,
            };
            if db.is_none() {
                fixed.add(&el, friction.as_ref(), loads.want_jacobian);
            } else {
                el.add_to_pair_summed(friction.as_ref(), loads, (da, db), &mut pair);
            }
        }
        fixed.apply(loads, da);
        // every element's levers differ by the same d = r_b − r_a
        pair.apply(
            loads,
            da,
            db,
            &(sa.world_from_body.p - sb.world_from_body.p),
        );
        if total > 0.0 {
            let cop = sa.world_from_body.inverse_apply(&(moment / total));
            out[0] = total;
            out[1] = peak * 1e-6;
            out[2] = cop.x * 1e3;
            out[3] = cop.y * 1e3;
            out[4] = cop.z * 1e3;
            out[5] = area * 1e6;
            out[6] = count;
        }
        out[7] = deepest * 1e3;
    }
}

/// The elements' loads on A against a fixed target (B has no dofs), summed and added once:
/// the terms of [`PointElement::add_to_pair_summed`], the position Jacobian folded into each
/// element's 3 × 3 `∂f/∂u` — F N − K (n − μ t) gᵀ: friction's dependence on F_n, −(K/F_n)
/// F_t gᵀ = K μ t gᵀ, joined with the normal's — and summed over the levers by [`PointSum`];
/// the velocity Jacobian as rank-one 6 × 6 updates: −c (n − μ t) gᵀ (damping, through the
/// normal force and friction's share of it), friction's slip Jacobian −F_n (μ/s b bᵀ + μ' t
/// tᵀ) with t the slip direction and b = n × t (as (I − t tᵀ)(I − n nᵀ) = b bᵀ).
#[derive(Default)]
struct FixedSums {
    /// Forces and torques, with the levers' geometric stiffness and the elements' ∂f/∂u.
    on_a: PointSum,
    d: Block6,
}

impl FixedSums {
    fn add(&mut self, el: &PointElement, friction: Option<&Friction>, want_jacobian: bool) {
        let ra = &el.ra;
        let slip = friction.and_then(|fr| el.slip(fr));
        // per newton of normal force: the normal, less friction's share against the slip
        let dir = match slip {
            Some((t, _, mu, _)) => el.n - mu * t,
            None => el.n,
        };
        let (normal, tangential) = (el.fmag * el.n, el.fmag * (dir - el.n));
        if !want_jacobian {
            self.on_a.add_force(ra, &normal);
            if slip.is_some() {
                self.on_a.add_force(ra, &tangential);
            }
            return;
        }
        // the normal force's lever stiffness, not friction's (as Loads::contact_pair has it)
        let kx = el.fmag * el.h - el.kel * dir * el.grad.transpose();
        self.on_a.add_general(ra, &normal, &kx);
        if slip.is_some() {
            self.on_a.add_force(ra, &tangential);
        }
        if el.c != 0.0 {
            self.d.add(
                -el.c,
                &Block6::lever(&dir, ra),
                &Block6::lever(&el.grad, ra),
            );
        }
        if let Some((t, s, mu, dmu)) = slip {
            let (wt, wb) = (Block6::lever(&t, ra), Block6::lever(&el.n.cross(&t), ra));
            self.d.add(-el.fmag * mu / s, &wb, &wb);
            self.d.add(-el.fmag * dmu, &wt, &wt);
        }
    }

    fn apply(&self, loads: &mut Loads, da: Option<usize>) {
        self.on_a.apply(loads, da);
        self.d.apply(&mut loads.d, da);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn element_stiffness_matches_the_thesis_table_9() {
        // E 648 MPa, ν 0.46, h 10 mm, 4 mm² → 1198 N/mm
        let k = foundation_modulus(648e6, 0.46, 0.010) * 4e-6;
        assert!((k / 1e3 - 1198.0).abs() < 0.5, "{} N/mm", k / 1e3);
    }
}
