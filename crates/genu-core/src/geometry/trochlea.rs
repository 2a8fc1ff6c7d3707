//! The femoral component's trochlear groove, on which the patellar dome rides, in closed form
//! and as a mesh (femur frame: x anterior, y proximal, z medial; metres).
//!
//! The groove is a surface of revolution about an axis along z through (c_x, c_y): in the
//! meridian half-plane (radial ρ from the axis, w = z − z_c) its section is a circle of the
//! coronal radius R_g centred at ρ = R_t + R_g, the groove's bottom at ρ = R_t — the inner
//! side of a torus, concave across (the patella sits in it) and convex along (it wraps the
//! femur). With d_c the distance to the torus's centre circle, the signed distance (outside
//! positive) and its derivatives are
//!
//! ```text
//!     sd = R_g − d_c,   d_c = √((ρ − R_t − R_g)² + w²),   u = (ρ − R_t − R_g, w)/d_c,
//!     ∇sd = −(u_ρ e_ρ + u_w e_z),   ∇²sd = −(t tᵀ/d_c + (u_ρ/ρ) e_θ e_θᵀ)
//! ```
//!
//! (t = −u_w e_ρ + u_ρ e_z, the section's tangent). Exact near the groove (ρ within R_g of its
//! bottom, |w| < R_g), which is where a patella reaches; a sphere of radius r < R_g in it
//! touches at one point. Beyond the section's centre (ρ > R_t + R_g) the groove's nearest
//! point is its rim, the circle ρ = R_t + R_g, w = ±R_g: there sd is the (positive) distance
//! to it, with that distance's gradient and Hessian — continuous with the groove's at
//! ρ = R_t + R_g — so a point far anterior of the femur (a tendon's link) is outside. The mesh ([`TrochleaSurface::mesh`]) is the groove over the profile
//! angles φ (about the axis; φ = 0 distal, −90° anterior) from `from_deg` to `to_deg`,
//! `half_width` either side of its bottom, an open surface facing out.

use crate::geometry::implant_surface::Distance;
use crate::geometry::mesh::TriMesh;
use crate::math::Vec3;

/// The trochlear groove (metres; see the module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrochleaSurface {
    /// The axis's (x, y) in the femur frame (m).
    pub centre: (f64, f64),
    /// The groove's bottom radius R_t about the axis (m).
    pub radius: f64,
    /// The section's (coronal) radius R_g (m).
    pub groove_radius: f64,
    /// The groove's z (m).
    pub zc: f64,
}

impl Default for TrochleaSurface {
    /// The medium component's groove: axis 5 mm anterior and 10 mm proximal of the flexion
    /// axis, bottom radius 25 mm (the anterior flange at x = 30 mm, the groove's distal end
    /// 15 mm below the flexion axis, 7.7 mm above the condyles' distal points), coronal radius
    /// 30 mm, on the midline.
    fn default() -> Self {
        TrochleaSurface {
            centre: (5e-3, 10e-3),
            radius: 25e-3,
            groove_radius: 30e-3,
            zc: 0.0,
        }
    }
}

impl TrochleaSurface {
    /// The same groove with every length multiplied by `f`.
    pub fn scaled(&self, f: f64) -> TrochleaSurface {
        TrochleaSurface {
            centre: (self.centre.0 * f, self.centre.1 * f),
            radius: self.radius * f,
            groove_radius: self.groove_radius * f,
            zc: self.zc * f,
        }
    }

    /// The signed distance, normal and Hessian at `p` (femur frame, m).
    pub fn distance(&self, p: &Vec3) -> Distance {
        let (dx, dy) = (p.x - self.centre.0, p.y - self.centre.1);
        let rho = dx.hypot(dy);
        let e_rho = Vec3::new(dx / rho, dy / rho, 0.0);
        let e_z = Vec3::z();
        let e_t = e_z.cross(&e_rho);
        let w = p.z - self.zc;
        let qr = rho - self.radius - self.groove_radius;
        if qr > 0.0 {
            // beyond the section's centre: the groove's nearest point is its rim circle
            // (ρ = R_t + R_g, w = ±R_g), and the point is outside
            let wr = w - self.groove_radius.copysign(w);
            let d = qr.hypot(wr);
            let (ur, uw) = (qr / d, wr / d);
            let t = -uw * e_rho + ur * e_z;
            return Distance {
                sd: d,
                normal: ur * e_rho + uw * e_z,
                hessian: t * t.transpose() / d + e_t * e_t.transpose() * (ur / rho),
            };
        }
        let dc = qr.hypot(w);
        let (ur, uw) = (qr / dc, w / dc);
        let t = -uw * e_rho + ur * e_z;
        Distance {
            sd: self.groove_radius - dc,
            normal: -(ur * e_rho + uw * e_z),
            hessian: -(t * t.transpose() / dc + e_t * e_t.transpose() * (ur / rho)),
        }
    }

    /// The groove's point at profile angle φ (deg) and offset w (m) from its bottom.
    fn point(&self, phi_deg: f64, w: f64) -> Vec3 {
        let phi = phi_deg.to_radians();
        let rg = self.groove_radius;
        let rho = self.radius + rg - (rg * rg - w * w).sqrt();
        Vec3::new(
            self.centre.0 - rho * phi.sin(),
            self.centre.1 - rho * phi.cos(),
            self.zc + w,
        )
    }

    /// The groove as an open mesh facing out (see the module doc): `steps` along, `across`
    /// segments across.
    pub fn mesh(
        &self,
        (from_deg, to_deg): (f64, f64),
        half_width: f64,
        steps: usize,
        across: usize,
    ) -> TriMesh {
        let mut vertices = Vec::new();
        for i in 0..=steps {
            let phi = from_deg + (to_deg - from_deg) * i as f64 / steps as f64;
            for k in 0..=across {
                let w = -half_width + 2.0 * half_width * k as f64 / across as f64;
                vertices.push(self.point(phi, w));
            }
        }
        let at = |i: usize, k: usize| (i * (across + 1) + k) as u32;
        let mut faces = Vec::new();
        for i in 0..steps {
            for k in 0..across {
                faces.push([at(i, k), at(i + 1, k), at(i + 1, k + 1)]);
                faces.push([at(i, k), at(i + 1, k + 1), at(i, k + 1)]);
            }
        }
        let mut m = TriMesh { vertices, faces };
        // facing out: the first face's normal along the distance's gradient there
        let [a, b, c] = m.tri(0);
        let centroid = (a + b + c) / 3.0;
        if (b - a)
            .cross(&(c - a))
            .dot(&self.distance(&centroid).normal)
            < 0.0
        {
            for f in &mut m.faces {
                f.swap(1, 2);
            }
        }
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// On the groove's surface the distance is 0; along the normal it grows one to one; the
    /// gradient and Hessian are the distance's derivatives (central differences).
    #[test]
    fn the_distance_and_its_derivatives() {
        let s = TrochleaSurface::default();
        for (phi, w) in [(-90.0, 0.0), (-60.0, 0.004), (-20.0, -0.008), (5.0, 0.002)] {
            let p = s.point(phi, w);
            let d = s.distance(&p);
            assert!(d.sd.abs() < 1e-15, "{}", d.sd);
            for off in [0.5e-3, -0.5e-3] {
                let q = p + off * d.normal;
                assert!((s.distance(&q).sd - off).abs() < 1e-12);
            }
            let x = p + 0.3e-3 * d.normal + Vec3::new(1e-4, -2e-4, 3e-4);
            let dx = s.distance(&x);
            let h = 1e-7;
            for k in 0..3 {
                let mut e = Vec3::zeros();
                e[k] = h;
                let (a, b) = (s.distance(&(x + e)), s.distance(&(x - e)));
                assert!(((a.sd - b.sd) / (2.0 * h) - dx.normal[k]).abs() < 1e-8);
                let col = (a.normal - b.normal) / (2.0 * h);
                assert!(
                    (col - dx.hessian.column(k)).norm() < 1e-5,
                    "{col} vs {}",
                    dx.hessian.column(k)
                );
            }
        }
        // the bottom at the anterior flange: 30 mm anterior of the flexion axis, 10 mm up
        let bottom = s.point(-90.0, 0.0);
        assert!((bottom - Vec3::new(0.030, 0.010, 0.0)).norm() < 1e-15);
        // a point in the groove (outside the femur) is positive, one in the bone negative
        assert!(s.distance(&Vec3::new(0.032, 0.01, 0.0)).sd > 0.0);
        assert!(s.distance(&Vec3::new(0.028, 0.01, 0.0)).sd < 0.0);
    }

    /// Beyond the section's centre (ρ > R_t + R_g = 55 mm from the axis) a point is outside at
    /// its distance from the rim circle (ρ = 55 mm, w = ±30 mm), which a brute force over the
    /// rim confirms; the distance and its gradient are continuous across ρ = 55 mm (off the
    /// section's centre w = 0, where every point of the section is equally near), and the
    /// gradient and Hessian are its derivatives there.
    #[test]
    fn beyond_the_section_centre_the_distance_is_the_rims() {
        let s = TrochleaSurface::default();
        let (cx, cy) = s.centre;
        let at = |rho: f64, phi: f64, w: f64| {
            Vec3::new(cx + rho * phi.cos(), cy + rho * phi.sin(), s.zc + w)
        };
        for (rho, w) in [
            (0.080, 0.002),
            (0.060, 0.010),
            (0.120, -0.040),
            (0.056, 0.031),
        ] {
            let p = at(rho, 0.7, w);
            let d = s.distance(&p);
            // the rim: both circles, sampled finely
            let brute = (0..20_000)
                .flat_map(|k| {
                    let a = k as f64 * std::f64::consts::TAU / 20_000.0;
                    [1.0, -1.0].map(|side| (at(0.055, a, side * 0.030) - p).norm())
                })
                .fold(f64::INFINITY, f64::min);
            assert!(
                d.sd > 0.0 && (d.sd - brute).abs() < 1e-6,
                "{} vs {brute}",
                d.sd
            );
            let h = 1e-7;
            for k in 0..3 {
                let mut e = Vec3::zeros();
                e[k] = h;
                let (a, b) = (s.distance(&(p + e)), s.distance(&(p - e)));
                assert!(
                    ((a.sd - b.sd) / (2.0 * h) - d.normal[k]).abs() < 1e-8,
                    "rho {rho} w {w} k {k}: {} vs {}",
                    (a.sd - b.sd) / (2.0 * h),
                    d.normal[k]
                );
                let col = (a.normal - b.normal) / (2.0 * h);
                assert!((col - d.hessian.column(k)).norm() < 1e-5, "{col}");
            }
        }
        for w in [0.004, 0.012, -0.025] {
            let (a, b) = (
                s.distance(&at(0.055 - 1e-9, 0.3, w)),
                s.distance(&at(0.055 + 1e-9, 0.3, w)),
            );
            assert!(
                (a.sd - b.sd).abs() < 1e-8 && (a.normal - b.normal).norm() < 1e-6,
                "w {w}"
            );
        }
    }

    /// The mesh's vertices lie on the closed form, and its faces face out.
    #[test]
    fn the_mesh_is_the_groove() {
        let s = TrochleaSurface::default();
        let m = s.mesh((-110.0, 10.0), 0.012, 40, 12);
        assert_eq!(m.faces.len(), 2 * 40 * 12);
        for v in &m.vertices {
            assert!(s.distance(v).sd.abs() < 1e-15);
        }
        for t in 0..m.faces.len() {
            let [a, b, c] = m.tri(t);
            let n = (b - a).cross(&(c - a)).normalize();
            assert!(n.dot(&s.distance(&((a + b + c) / 3.0)).normal) > 0.95);
        }
    }
}
