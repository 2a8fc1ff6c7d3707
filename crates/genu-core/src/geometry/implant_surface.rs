//! The parametric implant's articular surfaces in closed form (SI, metres): the exact surfaces
//! that [`ImplantParams::femoral_component`] and [`ImplantParams::insert_half`] tessellate.
//!
//! **Condyle** ([`CondyleSurface`]). Over each sagittal arc (distal: radius R_d about the
//! distal centre, profile angles up to the transition; posterior: R_p about the femur frame's
//! origin) the outer surface is a surface of revolution about that arc's centre axis (along
//! z). In the meridian half-plane through the axis and a point p — radial coordinate
//! ρ = |(p − C)ₓᵧ|, axial w = p_z − z_c — its section is convex: the articular arc (radius R_c
//! about (R − R_c, 0), out to ψ_max = asin(width / 2R_c)), the rounded edges (radius r_e,
//! tangent to it, out to the normal angle β_end) and the side walls (the planes
//! z = z_c ± w_E from the edges' ends inwards). The signed distance (outside positive) is the
//! distance to the piece whose normal cone holds the point, with its gradient (the outward
//! normal) and Hessian
//!
//! ```text
//!     arc or edge of radius r about (ρ_c, w_c):  d = |q| − r,  q = (ρ − ρ_c, |w| − w_c)
//!     ∇d = u_ρ e_ρ + u_w sign(w) e_z,   ∇²d = t tᵀ / |q| + (u_ρ / ρ) e_θ e_θᵀ
//! ```
//!
//! (u = q/|q|, t the section's tangent, e_θ the azimuthal direction: the second term is the
//! curvature of the revolution); the wall: d = |w| − w_E, ∇d = sign(w) e_z, ∇²d = 0; the
//! edge's end itself is a piece of radius 0. Which arc a point belongs to follows from its
//! profile angle about the distal centre: both centres lie on the transition's normal line.
//! The distance is exact near the articular surface (where an insert can reach); the shell's
//! inner surface and the profile's anterior and posterior ends are not modelled.
//!
//! **Insert** ([`InsertSurface`]): the height field of `ImplantParams::insert_height`, a
//! sagittal profile (the standard dish or a design's chain of arcs and lines,
//! [`crate::geometry::insert_design`]) and a coronal dish (a circular arc continued by its
//! tangents), C¹, with its first and second derivatives.

use crate::geometry::implant::{arc_line, ImplantParams, Side};
use crate::geometry::insert_design::SagittalProfile;
use crate::math::{Mat3, Vec3};

/// The signed distance to a surface at a point, with its gradient and Hessian.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Distance {
    /// Signed distance (m; positive outside).
    pub sd: f64,
    /// Outward unit normal (the gradient).
    pub normal: Vec3,
    /// Hessian of the signed distance (1/m).
    pub hessian: Mat3,
}

/// One condyle's outer surface (femur frame, metres; see the module doc).
#[derive(Debug, Clone, PartialEq)]
pub struct CondyleSurface {
    /// The condyle centre's z (m).
    pub zc: f64,
    /// Distal arc: centre (x, y) and radius (m).
    pub distal: ((f64, f64), f64),
    /// Posterior arc: centre (x, y) and radius (m).
    pub posterior: ((f64, f64), f64),
    /// Profile angle of the transition (rad).
    pub transition: f64,
    /// Coronal radius R_c (m).
    pub coronal_radius: f64,
    /// Edge radius r_e (m; 0: a sharp edge).
    pub edge_radius: f64,
    /// The articular arc's half angle ψ_max (rad).
    pub psi_max: f64,
    /// The edges' end angle β_end (rad; ψ_max for a sharp edge).
    pub beta_end: f64,
}

impl CondyleSurface {
    /// The surface of one condyle of the implant `p`.
    pub fn new(p: &ImplantParams, side: Side) -> CondyleSurface {
        let mm = 1e-3;
        let (dx, dy) = p.distal_centre();
        let psi_max = (p.condyle_width / 2.0 / p.coronal_radius).asin();
        let beta_end = p.edge_end_angle.to_radians();
        // as the mesh: no rounding for a radius outside (0, R_c) or an end not beyond the arc
        let rounded = p.edge_radius > 0.0
            && p.edge_radius < p.coronal_radius
            && beta_end > psi_max + 1e-9
            && p.edge_segments > 0;
        CondyleSurface {
            zc: side.sign() * p.condyle_spacing / 2.0 * mm,
            distal: ((dx * mm, dy * mm), p.distal_radius * mm),
            posterior: ((0.0, 0.0), p.posterior_radius * mm),
            transition: p.transition_angle.to_radians(),
            coronal_radius: p.coronal_radius * mm,
            edge_radius: if rounded { p.edge_radius * mm } else { 0.0 },
            psi_max,
            beta_end: if rounded { beta_end } else { psi_max },
        }
    }

    /// The signed distance, normal and Hessian at `p` (femur frame, m).
    pub fn distance(&self, p: &Vec3) -> Distance {
        // the arc: by the profile angle φ = atan2(−dx, −dy) about the distal centre
        let ((cx, cy), _) = self.distal;
        let phi = (-(p.x - cx)).atan2(-(p.y - cy));
        let ((cx, cy), r) = if phi <= self.transition {
            self.distal
        } else {
            self.posterior
        };
        let (dx, dy) = (p.x - cx, p.y - cy);
        let rho = (dx * dx + dy * dy).sqrt();
        let e_rho = Vec3::new(dx / rho, dy / rho, 0.0);
        let e_z = Vec3::z();
        let e_t = e_z.cross(&e_rho);
        let w = p.z - self.zc;
        let aw = w.abs();
        let sw = if w >= 0.0 { 1.0 } else { -1.0 };
        let (rc, re) = (self.coronal_radius, self.edge_radius);
        let rho0 = r - rc;
        // the section's pieces: (centre, radius) of the arc, the edge or the edge's end; or
        // the wall
        let piece = if aw.atan2(rho - rho0) <= self.psi_max {
            Some(((rho0, 0.0), rc))
        } else {
            let f = (
                rho0 + (rc - re) * self.psi_max.cos(),
                (rc - re) * self.psi_max.sin(),
            );
            if (aw - f.1).atan2(rho - f.0) <= self.beta_end {
                Some((f, re))
            } else {
                let end = (
                    f.0 + re * self.beta_end.cos(),
                    f.1 + re * self.beta_end.sin(),
                );
                // beside the wall (the plane |w| = w_E inwards of the end), or at the end
                if rho <= end.0 {
                    None
                } else {
                    Some((end, 0.0))
                }
            }
        };
        match piece {
            Some((c, radius)) => {
                let (qr, qw) = (rho - c.0, aw - c.1);
                let l = (qr * qr + qw * qw).sqrt();
                let (ur, uw) = (qr / l, qw / l);
                let normal = ur * e_rho + sw * uw * e_z;
                let t = -uw * e_rho + sw * ur * e_z;
                let hessian = t * t.transpose() / l + e_t * e_t.transpose() * (ur / rho);
                Distance {
                    sd: l - radius,
                    normal,
                    hessian,
                }
            }
            None => {
                let end_w = (rc - re) * self.psi_max.sin() + re * self.beta_end.sin();
                Distance {
                    sd: aw - end_w,
                    normal: sw * e_z,
                    hessian: Mat3::zeros(),
                }
            }
        }
    }
}

/// One insert half's articular surface as a height field (tibia frame, metres).
#[derive(Debug, Clone, PartialEq)]
pub struct InsertSurface {
    /// The dish centre's z (m).
    pub zc: f64,
    /// Sagittal profile (m).
    pub sagittal: SagittalProfile,
    /// Coronal dish radius and the half-width of its circular part (m).
    pub coronal: (f64, f64),
    /// Thickness at the dwell point (m).
    pub thickness: f64,
    /// The half's extent in (x, z): from the midline to the rim, over the insert's depth (m).
    pub lo: [f64; 2],
    /// See `lo`.
    pub hi: [f64; 2],
}

/// A height and its derivatives: (h, h_x, h_z, h_xx, h_zz) (m, 1, 1, 1/m, 1/m); h_xz = 0.
pub type Height = (f64, f64, f64, f64, f64);

impl InsertSurface {
    /// The surface of one insert half of the implant `p`.
    pub fn new(p: &ImplantParams, side: Side) -> InsertSurface {
        let mm = 1e-3;
        let (ap, ml) = (p.insert_ap * mm, p.insert_ml * mm);
        let (lo, hi) = match side {
            Side::Medial => ([-ap / 2.0, 0.0], [ap / 2.0, ml / 2.0]),
            Side::Lateral => ([-ap / 2.0, -ml / 2.0], [ap / 2.0, 0.0]),
        };
        let c = p.compartment(side);
        InsertSurface {
            zc: side.sign() * p.condyle_spacing / 2.0 * mm,
            sagittal: c.sagittal.scaled(mm),
            coronal: (c.coronal_radius * mm, c.dish_half_width * mm),
            thickness: p.insert_thickness * mm,
            lo,
            hi,
        }
    }

    /// The height above the tray and its derivatives at (x, z) (m).
    pub fn height(&self, x: f64, z: f64) -> Height {
        let (a, a1, a2) = self.sagittal.at(x);
        let (b, b1, b2) = arc_line(z - self.zc, self.coronal.0, self.coronal.1);
        (a + b + self.thickness, a1, b1, a2, b2)
    }
}

/// The depth field g(s) = −sd(T X(s)) of an insert half in a condyle at one point s = (x, z)
/// of the insert's surface:
///
/// ```text
///     X(s) = (x, h(x, z), z),   ∇g = −(n·T X_x, n·T X_z),
///     ∇²g_ab = −((T X_a)ᵀ H (T X_b) + n·T X_ab)
/// ```
///
/// (T the insert's frame in the femur's, n and H the condyle distance's normal and Hessian; a
/// negative g is the clearance).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Field {
    /// g (m).
    pub depth: f64,
    /// ∇g (1).
    pub grad: [f64; 2],
    /// ∇²g: [xx, xz, zz] (1/m).
    pub hess: [f64; 3],
    /// The surface point X(s) in the insert's frame (m).
    pub point: Vec3,
    /// The condyle's outward normal there (femur frame).
    pub normal: Vec3,
    /// The condyle distance's Hessian there (femur frame, 1/m).
    pub curvature: Mat3,
    /// The surface's tangents T X_x, T X_z (femur frame).
    pub tangents: [Vec3; 2],
}

/// The deepest penetration of an insert half into a condyle (see [`deepest`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Deepest {
    /// The field at the maximiser (`field.depth` is the penetration; negative: the clearance).
    pub field: Field,
    /// The maximiser (x, z) in the insert's frame (m).
    pub s: [f64; 2],
    /// Axes held at the box's border by an outward gradient (the rim).
    pub held: [bool; 2],
    /// Field evaluations used.
    pub evaluations: usize,
}

/// The depth field at `s` (see [`Field`]); `t` maps the insert's frame to the femur's (m).
pub fn depth_field(
    c: &CondyleSurface,
    ins: &InsertSurface,
    t: &crate::mech::Pose,
    s: [f64; 2],
) -> Field {
    let (h, hx, hz, hxx, hzz) = ins.height(s[0], s[1]);
    let point = Vec3::new(s[0], h, s[1]);
    let q = c.distance(&t.apply(&point));
    let (n, hs) = (q.normal, q.hessian);
    let xu = t.r * Vec3::new(1.0, hx, 0.0);
    let xv = t.r * Vec3::new(0.0, hz, 1.0);
    let ty = t.r * Vec3::y();
    let (hu, hv) = (hs * xu, hs * xv);
    let grad = [-n.dot(&xu), -n.dot(&xv)];
    let hess = [
        -(xu.dot(&hu) + hxx * n.dot(&ty)),
        -xu.dot(&hv),
        -(xv.dot(&hv) + hzz * n.dot(&ty)),
    ];
    Field {
        depth: -q.sd,
        grad,
        hess,
        point,
        normal: n,
        curvature: hs,
        tangents: [xu, xv],
    }
}

/// The deepest penetration from the start `seed` (m, the insert's frame) within the half's
/// box `ins.lo ≤ s ≤ ins.hi`: a projected Newton ascent — an axis at the border whose gradient points
/// out is held, the others take the Newton step of their sub-system where it is concave (else
/// the gradient over the condyle's coronal radius), capped at 2 mm and halved until g rises —
/// until g no longer rises or the step falls below 1 nm; that last step is taken (Newton's
/// quadratic convergence leaves the maximiser within about 1e-18 m of it) and the field
/// evaluated there. `t` maps the insert's frame to the femur's (m).
pub fn deepest(
    c: &CondyleSurface,
    ins: &InsertSurface,
    t: &crate::mech::Pose,
    seed: [f64; 2],
) -> Deepest {
    let (lo, hi) = (ins.lo, ins.hi);
    let clamp = |s: [f64; 2]| [s[0].clamp(lo[0], hi[0]), s[1].clamp(lo[1], hi[1])];
    let mut s = clamp(seed);
    let mut f = depth_field(c, ins, t, s);
    let mut evaluations = 1;
    let held_at = |s: [f64; 2], g: [f64; 2]| {
        [0, 1].map(|i| (s[i] <= lo[i] && g[i] < 0.0) || (s[i] >= hi[i] && g[i] > 0.0))
    };
    for _ in 0..50 {
        let (g, [guu, guv, gvv]) = (f.grad, f.hess);
        let mut step = match held_at(s, g) {
            [false, false] => {
                let det = guu * gvv - guv * guv;
                if guu < 0.0 && det > 0.0 {
                    [
                        -(gvv * g[0] - guv * g[1]) / det,
                        -(guu * g[1] - guv * g[0]) / det,
                    ]
                } else {
                    [c.coronal_radius * g[0], c.coronal_radius * g[1]]
                }
            }
            [true, false] => [
                0.0,
                if gvv < 0.0 {
                    -g[1] / gvv
                } else {
                    c.coronal_radius * g[1]
                },
            ],
            [false, true] => [
                if guu < 0.0 {
                    -g[0] / guu
                } else {
                    c.coronal_radius * g[0]
                },
                0.0,
            ],
            [true, true] => break,
        };
        let len = (step[0] * step[0] + step[1] * step[1]).sqrt();
        if len < 1e-9 {
            // converged: the last, tiny step, and the field there
            let last = clamp([s[0] + step[0], s[1] + step[1]]);
            if last != s {
                let fl = depth_field(c, ins, t, last);
                evaluations += 1;
                if fl.depth >= f.depth {
                    s = last;
                    f = fl;
                }
            }
            break;
        }
        if len > 2e-3 {
            step = [step[0] * 2e-3 / len, step[1] * 2e-3 / len];
        }
        let mut alpha = 1.0;
        let mut moved = false;
        for _ in 0..30 {
            let trial = clamp([s[0] + alpha * step[0], s[1] + alpha * step[1]]);
            let ft = depth_field(c, ins, t, trial);
            evaluations += 1;
            if ft.depth >= f.depth {
                moved = (trial[0] - s[0]).abs() > 1e-12 || (trial[1] - s[1]).abs() > 1e-12;
                moved &= ft.depth > f.depth || alpha == 1.0;
                s = trial;
                f = ft;
                break;
            }
            alpha *= 0.5;
        }
        if !moved {
            break;
        }
    }
    Deepest {
        field: f,
        s,
        held: held_at(s, f.grad),
        evaluations,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::query::MeshSdf;

    /// Points near the condyle's articular surface and edges, on both arcs: (profile angle,
    /// section angle, offset along the normal) → a point.
    fn near_points(s: &CondyleSurface, p: &ImplantParams) -> Vec<Vec3> {
        let mut pts = Vec::new();
        for i in 0..23 {
            let phi = (-30.0 + 7.0 * i as f64).to_radians();
            let ((cx, cy), r) = if phi <= s.transition {
                s.distal
            } else {
                s.posterior
            };
            let n = Vec3::new(-phi.sin(), -phi.cos(), 0.0);
            for k in 0..9 {
                // across the arc and out onto the edges
                let psi = (-50.0 + 12.5 * k as f64).to_radians();
                for off in [-0.4e-3, -0.05e-3, 0.0, 0.03e-3, 0.5e-3, 2.0e-3] {
                    let centre = Vec3::new(cx, cy, s.zc) + (r - s.coronal_radius) * n;
                    let dir = psi.cos() * n + psi.sin() * Vec3::z();
                    pts.push(centre + (s.coronal_radius + off) * dir);
                }
            }
        }
        let _ = p;
        pts
    }

    /// The closed form against the built-in component's mesh, whose vertices lie on it: the
    /// mesh's flat distance lies within the facets' sagitta (sagittally R_d (1 − cos(Δφ/2)),
    /// coronally R_c (1 − cos(Δψ/2)): 3.6 + 7.2 µm) of it; its smooth distance, which
    /// corrects for the facets, within 0.5 µm.
    #[test]
    fn the_closed_form_is_the_component_the_mesh_tessellates() {
        let p = ImplantParams::default();
        for side in [Side::Medial, Side::Lateral] {
            let s = CondyleSurface::new(&p, side);
            let mesh = MeshSdf::new(p.condyle(side), 30.0);
            let sagitta = p.distal_radius * (1.0 - (p.profile_step_deg.to_radians() / 2.0).cos())
                + p.coronal_radius
                    * (1.0 - (2.0 * s.psi_max / p.coronal_segments as f64 / 2.0).cos());
            let (mut worst_flat, mut worst_smooth): (f64, f64) = (0.0, 0.0);
            for x in near_points(&s, &p) {
                let d = s.distance(&x);
                let q = mesh.query(&x, 5e-3, None, true).expect("near the mesh");
                worst_flat = worst_flat.max((d.sd - q.flat).abs());
                worst_smooth = worst_smooth.max((d.sd - q.sd).abs());
                assert!(
                    d.normal.dot(&q.normal) > 0.999,
                    "{x:?}: normals {:?} vs {:?}",
                    d.normal,
                    q.normal
                );
            }
            assert!(
                worst_flat <= sagitta * 1e-3 * 1.01,
                "{side:?}: flat distance off by {} µm (sagitta {} µm)",
                worst_flat * 1e6,
                sagitta * 1e3
            );
            // measured: 6.4 µm flat, 0.40 µm smooth
            assert!(
                worst_smooth < 0.5e-6,
                "{side:?}: smooth distance off by {} µm",
                worst_smooth * 1e6
            );
        }
    }

    /// The normal is the distance's gradient and the Hessian the normal's (central
    /// differences), on the arc, the edges, the wall and across the arcs' transition.
    #[test]
    fn normal_and_hessian_are_the_derivatives_of_the_distance() {
        let p = ImplantParams::default();
        let s = CondyleSurface::new(&p, Side::Medial);
        let h = 1e-7;
        let mut pts = near_points(&s, &p);
        // beside the wall
        pts.push(Vec3::new(0.0, -0.015, s.zc + 0.0142));
        for x in pts {
            let d = s.distance(&x);
            for k in 0..3 {
                let mut e = Vec3::zeros();
                e[k] = h;
                let (a, b) = (s.distance(&(x + e)), s.distance(&(x - e)));
                let g = (a.sd - b.sd) / (2.0 * h);
                assert!(
                    (g - d.normal[k]).abs() < 1e-6,
                    "{x:?} axis {k}: gradient {g} vs normal {}",
                    d.normal[k]
                );
                let hk = (a.normal - b.normal) / (2.0 * h);
                for j in 0..3 {
                    assert!(
                        (hk[j] - d.hessian[(j, k)]).abs() < 1e-3 * (1.0 + d.hessian.norm()),
                        "{x:?}: Hessian ({j},{k}) {} vs {}",
                        hk[j],
                        d.hessian[(j, k)]
                    );
                }
            }
            assert!((d.normal.norm() - 1.0).abs() < 1e-12);
        }
    }

    /// The height field is `insert_height`, its derivatives its differences.
    #[test]
    fn the_insert_height_field_and_its_derivatives() {
        let p = ImplantParams::default();
        for side in [Side::Medial, Side::Lateral] {
            let s = InsertSurface::new(&p, side);
            for i in 0..9 {
                for k in 0..15 {
                    let (x, z) = (
                        (-20.0 + 5.0 * i as f64) * 1e-3,
                        side.sign() * (1.0 + 2.3 * k as f64) * 1e-3,
                    );
                    let (hh, hx, hz, hxx, hzz) = s.height(x, z);
                    assert!(
                        (hh - p.insert_height(x * 1e3, z * 1e3) * 1e-3).abs() < 1e-15,
                        "({x}, {z})"
                    );
                    let d = 1e-7;
                    let fx = (s.height(x + d, z).0 - s.height(x - d, z).0) / (2.0 * d);
                    let fz = (s.height(x, z + d).0 - s.height(x, z - d).0) / (2.0 * d);
                    assert!(
                        (fx - hx).abs() < 1e-7 && (fz - hz).abs() < 1e-7,
                        "({x}, {z}): slopes"
                    );
                    let fxx = (s.height(x + d, z).1 - s.height(x - d, z).1) / (2.0 * d);
                    let fzz = (s.height(x, z + d).2 - s.height(x, z - d).2) / (2.0 * d);
                    // away from the dish's edge, where the curvature jumps
                    if ((z - s.zc).abs() - s.coronal.1).abs() > 2.0 * d {
                        assert!(
                            (fxx - hxx).abs() < 1e-3 * hxx.abs().max(1.0)
                                && (fzz - hzz).abs() < 1e-3 * hzz.abs().max(1.0),
                            "({x}, {z}): curvatures"
                        );
                    }
                }
            }
        }
    }

    /// The ascent's maximum against a brute-force search (a 0.5 mm scan of the whole half, then
    /// 0.05 mm around its best sample): never below any sample (it is the maximum, up to
    /// rounding), and, where it penetrates, within the fine scan's own error above the best: a
    /// sample lies within h/2 = 0.025 mm of the maximiser along each axis, where g falls by at
    /// most (h/2)² / 2R_rel per axis, R_rel ≥ 20 mm (the condyle's coronal radius on the
    /// insert's flat flank): 2 × 16 nm. At trays tilted up to 6° and shifted up to 13 mm
    /// medially or laterally, from 5° to 110° of flexion: the deeper compartment in the dish,
    /// and held at the half's borders (its rim, the midline).
    #[test]
    fn the_ascent_finds_the_deepest_point_a_brute_force_scan_finds() {
        use crate::math::exp_so3;
        use crate::mech::Pose;
        let p = ImplantParams::default();
        let mut rim = 0;
        for theta in [5.0, 40.0, 75.0, 110.0f64] {
            // (tilt about the AP axis (deg), medial shift of the tibia (m)): the condyles in the
            // dishes, then pushed towards the dish's edge (12 mm), onto the flank and the rim
            for (tilt, shift) in [
                (0.0, 0.0),
                (-6.0, 0.0),
                (4.0, 0.0),
                (0.0, 11e-3),
                (4.0, 12.2e-3),
                (6.0, 13e-3),
                (-6.0, -13e-3),
                (-6.0, 11e-3),
                (-4.0, 12.2e-3),
                (6.0, -11e-3),
                (-3.0, 9e-3),
            ] {
                // the tibia frame turned −θ about the flexion axis, tilted about its AP axis,
                // its origin 32.5 mm below the femur's: then lifted until the deeper side
                // penetrates ≈ 60 µm (by the coarse scan)
                let r = exp_so3(&(Vec3::z() * -theta.to_radians()))
                    * exp_so3(&(Vec3::x() * f64::to_radians(tilt)));
                let pose = |lift: f64| Pose {
                    r,
                    p: r * Vec3::new(0.6e-3, -32.5e-3 + lift, -shift),
                };
                let scan = |t: &Pose,
                            side: Side,
                            step: f64,
                            around: Option<([f64; 2], f64)>|
                 -> ([f64; 2], f64) {
                    let (c, ins) = (CondyleSurface::new(&p, side), InsertSurface::new(&p, side));
                    let ((x0, x1), (z0, z1)) = match around {
                        Some((s, w)) => (
                            ((s[0] - w).max(ins.lo[0]), (s[0] + w).min(ins.hi[0])),
                            ((s[1] - w).max(ins.lo[1]), (s[1] + w).min(ins.hi[1])),
                        ),
                        None => ((ins.lo[0], ins.hi[0]), (ins.lo[1], ins.hi[1])),
                    };
                    let (nx, nz) = (
                        ((x1 - x0) / step).round() as usize,
                        ((z1 - z0) / step).round() as usize,
                    );
                    let mut best = ([0.0; 2], f64::NEG_INFINITY);
                    for i in 0..=nx {
                        for k in 0..=nz {
                            let s = [
                                x0 + (x1 - x0) * i as f64 / nx as f64,
                                z0 + (z1 - z0) * k as f64 / nz as f64,
                            ];
                            let d = depth_field(&c, &ins, t, s).depth;
                            if d > best.1 {
                                best = (s, d);
                            }
                        }
                    }
                    best
                };
                let deeper = |lift: f64| {
                    [Side::Medial, Side::Lateral]
                        .map(|sd| scan(&pose(lift), sd, 0.5e-3, None).1)
                        .into_iter()
                        .fold(f64::NEG_INFINITY, f64::max)
                };
                let mut lift = 0.0;
                for _ in 0..4 {
                    lift += 60e-6 - deeper(lift);
                }
                let t = pose(lift);
                for side in [Side::Medial, Side::Lateral] {
                    let (c, ins) = (CondyleSurface::new(&p, side), InsertSurface::new(&p, side));
                    let (coarse, _) = scan(&t, side, 0.5e-3, None);
                    let (fine, best) = scan(&t, side, 0.05e-3, Some((coarse, 1.0e-3)));
                    let d = deepest(&c, &ins, &t, coarse);
                    let at = format!("θ {theta}°, tilt {tilt}°, shift {shift} m, {side:?}: ascent {} µm at {:?} mm ({} evaluations), scan {} µm at {:?} mm", d.field.depth * 1e6, d.s.map(|v| v * 1e3), d.evaluations, best * 1e6, fine.map(|v| v * 1e3));
                    assert!(d.field.depth >= best - 1e-12, "{at}");
                    if best > 0.0 {
                        assert!(d.field.depth - best < 32e-9, "{at}");
                    }
                    assert!(d.evaluations <= 40, "{at}");
                    rim += d.held.iter().filter(|h| **h).count();
                }
            }
        }
        // some of the tilted cases end on the insert's rim
        assert!(rim > 0);
    }
}
