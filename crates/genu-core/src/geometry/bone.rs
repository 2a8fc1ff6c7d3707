//! The bones genu draws around its parametric implant, generated (genu ships no anatomical
//! data): a distal femur with both condyles under the femoral component, the trochlear groove
//! between them, the epicondyles and a tapering shaft; a proximal tibia resected flat under
//! the tray, with the tibial tuberosity, a tapering shaft and the fibula with its head.
//!
//! Each bone is a smooth union of simple solids (signed distance functions, mm) polygonised
//! by [`surface_nets`]: closed and outward-wound, in metres, left knee (+z medial), in the
//! frames of the femoral component (femur) and the tray (tibia). Visual only: the models
//! give the bones no mass and no contact.
//!
//! Proportions follow the implant: the component's mediolateral width `W` (condyle spacing
//! plus a condyle's width) sets the femur's, the tray's outline the tibia's. Ratios from the
//! knee morphometry literature (Mahfouz et al. 2012, Clin Orthop Relat Res 470:172–185:
//! epicondylar width ≈ 1.1 × the distal femoral cut's width, tibial plateau AP ≈ 0.65 × its ML;
//! mid-shaft diameters ≈ 0.33 × the epicondylar width for the femur, 0.3 × the plateau's ML for
//! the tibia; the tibial tuberosity's top ≈ 0.3 × the plateau's ML below the joint line; the
//! fibular head posterolateral, its top ≈ 0.2 × the plateau's ML below the lateral plateau).

use crate::geometry::implant::ImplantParams;
use crate::geometry::mesh::TriMesh;
use crate::geometry::surface_nets::{nodes, surface_nets};
use crate::math::Vec3;

/// Grid spacing near the joint (mm): the femur's distal 110 mm and the tibia's proximal
/// 90 mm; along the shafts, where the shapes change slowly, 6 mm along the bone's axis.
const FINE_MM: f64 = 1.5;
const SHAFT_MM: f64 = 6.0;

/// Polynomial smooth minimum of blend width `k` (mm; Quílez): the union of two solids with a
/// fillet of about `k`.
fn smin(a: f64, b: f64, k: f64) -> f64 {
    let h = (0.5 + 0.5 * (b - a) / k).clamp(0.0, 1.0);
    b + (a - b) * h - k * h * (1.0 - h)
}

/// Smooth difference: `a` with `b` carved out, fillet `k`.
fn smax(a: f64, b: f64, k: f64) -> f64 {
    -smin(-a, -b, k)
}

/// Ellipsoid of semi-axes `r` at `c` (a bound scaled to the smallest axis: exact on the
/// surface's sign, near-distance close to it).
fn ellipsoid(p: Vec3, c: Vec3, r: Vec3) -> f64 {
    let q = p - c;
    let s = Vec3::new(q.x / r.x, q.y / r.y, q.z / r.z).norm();
    (s - 1.0) * r.min()
}

/// Ellipse of semi-axes `r` at `c` in the plane (as [`ellipsoid`]).
fn ellipse(p: (f64, f64), c: (f64, f64), r: (f64, f64)) -> f64 {
    (((p.0 - c.0) / r.0).hypot((p.1 - c.1) / r.1) - 1.0) * r.0.min(r.1)
}

/// Capsule from `a` to `b`, radius `ra` at `a` tapering to `rb` at `b`.
fn capsule(p: Vec3, a: Vec3, b: Vec3, ra: f64, rb: f64) -> f64 {
    let ab = b - a;
    let t = ((p - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0);
    (p - (a + ab * t)).norm() - (ra + (rb - ra) * t)
}

/// Signed distance to a closed polygon in the plane (negative inside; any winding).
fn polygon(p: (f64, f64), poly: &[(f64, f64)]) -> f64 {
    let mut d2 = f64::INFINITY;
    let mut inside = false;
    for k in 0..poly.len() {
        let (a, b) = (poly[k], poly[(k + 1) % poly.len()]);
        let (ex, ey) = (b.0 - a.0, b.1 - a.1);
        let (wx, wy) = (p.0 - a.0, p.1 - a.1);
        let t = ((wx * ex + wy * ey) / (ex * ex + ey * ey)).clamp(0.0, 1.0);
        let (dx, dy) = (wx - ex * t, wy - ey * t);
        d2 = d2.min(dx * dx + dy * dy);
        if (a.1 > p.1) != (b.1 > p.1) && p.0 < a.0 + (p.1 - a.1) * ex / ey {
            inside = !inside;
        }
    }
    if inside {
        -d2.sqrt()
    } else {
        d2.sqrt()
    }
}

/// A planar region `d2` (distance in the section plane) extruded over `|w| ≤ half`, its
/// edges rounded by `round` (the solid shrinks by `round` and grows back).
fn extrude(d2: f64, w: f64, half: f64, round: f64) -> f64 {
    let (a, b) = (d2 + round, w.abs() - half + round);
    a.max(b).min(0.0) + (a.max(0.0).powi(2) + b.max(0.0).powi(2)).sqrt() - round
}

/// The femur's sagittal section of one condyle (x anterior, y proximal; mm): the component's
/// inner surface (its articular profile a shell thickness and `inset` in), continued up to the
/// metaphysis anteriorly and posteriorly.
fn condyle_section(p: &ImplantParams, inset: f64) -> Vec<(f64, f64)> {
    let mut poly = Vec::new();
    let last = p.posterior_angle.min(120.0);
    let n = ((last - p.anterior_angle) / 5.0).ceil() as usize;
    for i in 0..=n {
        let phi = p.anterior_angle + (last - p.anterior_angle) * i as f64 / n as f64;
        let ((x, y), (nx, ny)) = p.profile(phi);
        let d = p.thickness + inset;
        poly.push((x - d * nx, y - d * ny));
    }
    let s = p.posterior_radius / 22.0;
    let (post, ant) = (poly[n], poly[0]);
    // posteriorly up to the popliteal surface, anteriorly up the trochlea's flank
    // (the top inside the metaphysis's section, which carries the shape on)
    poly.push((post.0 + 1.5 * s, post.1 + 12.0 * s));
    poly.push((post.0 + 3.0 * s, post.1 + 20.0 * s));
    poly.push((ant.0 - 9.0 * s, ant.1 + 28.0 * s));
    poly.push((ant.0 - 2.0 * s, ant.1 + 14.0 * s));
    poly
}

/// Distal femur (femur frame, metres): see the module's documentation.
pub fn femur_bone(p: &ImplantParams) -> TriMesh {
    let w = p.condyle_spacing + p.condyle_width;
    let s = w / 68.0;
    let epicondylar = 1.1 * w;
    let shaft_r = 0.33 * epicondylar / 2.0;
    let section = condyle_section(p, 1.0);
    let half = p.condyle_width / 2.0 - 1.5 * s;
    let zc = p.condyle_spacing / 2.0;
    let (lo, hi) = section.iter().fold(
        (
            (f64::INFINITY, f64::INFINITY),
            (f64::NEG_INFINITY, f64::NEG_INFINITY),
        ),
        |(lo, hi), q| {
            (
                (lo.0.min(q.0), lo.1.min(q.1)),
                (hi.0.max(q.0), hi.1.max(q.1)),
            )
        },
    );
    let top = 220.0 * s;
    // the trochlea: an anterior bridge between the condyles, its groove 2–3 mm behind them
    let ant = section[0];
    let bridge = [
        (ant.0 - 16.0 * s, ant.1 + 4.0 * s),
        (ant.0 - 2.0 * s, ant.1 + 2.0 * s),
        (ant.0 - 5.0 * s, ant.1 + 22.0 * s),
        (ant.0 - 9.0 * s, ant.1 + 38.0 * s),
        (ant.0 - 22.0 * s, ant.1 + 38.0 * s),
    ];
    let f = |q: Vec3| {
        // the shaft and metaphysis: elliptical sections flaring from the shaft to the
        // epicondylar width over the distal 80 mm, capped at both ends
        let u = ((q.y - 8.0 * s) / (80.0 * s)).clamp(0.0, 1.0);
        let e = 1.0 - (1.0 - u) * (1.0 - u);
        let (a, b) = (
            16.0 * s + (shaft_r - 16.0 * s) * e,
            0.42 * epicondylar + (shaft_r - 0.42 * epicondylar) * e,
        );
        let cx = 7.5 * s + (2.0 * s - 7.5 * s) * e;
        let sec = ((q.x - cx) / a).hypot(q.z / b);
        let mut d = ((sec - 1.0) * a.min(b)).max(8.0 * s - q.y).max(q.y - top);
        // both condyles, under the component
        for side in [1.0, -1.0] {
            let dz = q.z - side * zc;
            // beyond 12 mm of the section's box, a bound (the blends reach 5 mm)
            let d2 =
                if q.x < lo.0 - 12.0 || q.x > hi.0 + 12.0 || q.y < lo.1 - 12.0 || q.y > hi.1 + 12.0
                {
                    12.0
                } else {
                    polygon((q.x, q.y), &section)
                };
            d = smin(d, extrude(d2, dz, half, 4.0 * s), 6.0 * s);
        }
        let d2 = polygon((q.x, q.y), &bridge);
        d = smin(d, extrude(d2, q.z, zc, 6.0 * s), 6.0 * s);
        // the groove: a shallow furrow down the trochlea's middle, a wide cylinder's cut
        let groove = capsule(
            q,
            Vec3::new(ant.0 + 14.0 * s, ant.1 + 2.0 * s, 0.0),
            Vec3::new(ant.0 + 7.0 * s, ant.1 + 38.0 * s, 0.0),
            16.0 * s,
            16.0 * s,
        );
        d = smax(d, -groove, 3.0 * s);
        // the epicondyles on either side near the flexion axis, the medial the larger
        d = smin(
            d,
            ellipsoid(
                q,
                Vec3::new(s, 6.0 * s, epicondylar / 2.0 - 7.0 * s),
                Vec3::new(11.0, 13.0, 7.0) * s,
            ),
            4.0 * s,
        );
        d = smin(
            d,
            ellipsoid(
                q,
                Vec3::new(-s, 5.0 * s, -(epicondylar / 2.0 - 6.0 * s)),
                Vec3::new(9.0, 11.0, 6.0) * s,
            ),
            4.0 * s,
        );
        d
    };
    let pad = 4.0 * s;
    let xs = nodes(
        lo.0.min(-15.0 * s) - pad,
        hi.0.max(24.0 * s) + pad,
        FINE_MM * s,
    );
    let zs = nodes(
        -epicondylar / 2.0 - pad,
        epicondylar / 2.0 + pad,
        FINE_MM * s,
    );
    let fine_top = 110.0 * s;
    let mut ys = nodes(lo.1 - pad, fine_top, FINE_MM * s);
    ys.extend(nodes(fine_top, top + pad, SHAFT_MM * s).into_iter().skip(1));
    let m = surface_nets(f, &xs, &ys, &zs);
    m.transformed(&(crate::math::Mat3::identity() * 1e-3), &Vec3::zeros())
}

/// Proximal tibia and fibula (tibia frame, metres): see the module's documentation.
pub fn tibia_bone(p: &ImplantParams) -> TriMesh {
    let (ap, ml) = (p.insert_ap + 2.0, p.insert_ml + 2.0);
    let (sx, sz) = (ap / 48.0, ml / 72.0);
    let top = -p.tray_thickness - 0.3;
    let bottom = -300.0 * sz;
    let shaft_r = 0.3 * ml / 2.0;
    // the cut: medial and lateral plateaus, the posterior notch between them
    let plateau = |x: f64, z: f64| {
        let med = ellipse((x, z), (-0.5 * sx, 17.0 * sz), (24.0 * sx, 19.0 * sz));
        let lat = ellipse((x, z), (0.5 * sx, -17.5 * sz), (22.0 * sx, 18.5 * sz));
        let notch = (x + 27.0 * sx).hypot(z) - 9.0 * sx;
        smax(smin(med, lat, 6.0 * sx), -notch, 3.0 * sx)
    };
    let f = |q: Vec3| {
        // sections from the cut's outline to the shaft's circle over the proximal 75 mm
        let u = ((top - q.y) / (75.0 * sz)).clamp(0.0, 1.0);
        let e = u * u * (3.0 - 2.0 * u);
        let shaft = (q.x + 1.0 * sx).hypot(q.z + 1.0 * sz) - shaft_r;
        let sec = plateau(q.x, q.z) * (1.0 - e) + shaft * e;
        let mut d = extrude(sec, q.y - (top + bottom) / 2.0, (top - bottom) / 2.0, 1.0);
        // the tuberosity, anterior and a little lateral, below the cut
        d = smin(
            d,
            ellipsoid(
                q,
                Vec3::new(16.0 * sx, top - 24.0 * sz, -4.0 * sz),
                Vec3::new(8.0 * sx, 15.0 * sz, 10.0 * sz),
            ),
            6.0 * sz,
        );
        // the fibula: its head posterolateral under the lateral plateau, joined to it (a
        // fillet wider than the grid's cells: no thin gap), its shaft down
        let head = Vec3::new(-17.0 * sx, top - 24.0 * sz, -29.0 * sz);
        let fib = smin(
            ellipsoid(q, head, Vec3::new(10.0, 11.0, 10.0) * sz),
            capsule(
                q,
                head,
                Vec3::new(-12.0 * sx, bottom + 20.0 * sz, -31.0 * sz),
                6.5 * sz,
                5.5 * sz,
            ),
            5.0 * sz,
        );
        smin(d, fib, 8.0 * sz)
    };
    let pad = 4.0;
    let xs = nodes(-ap / 2.0 - 24.0 * sx, ap / 2.0 + 12.0 * sx, FINE_MM * sx);
    let zs = nodes(-ml / 2.0 - 14.0 * sz, ml / 2.0 + pad, FINE_MM * sz);
    let fine_bottom = top - 90.0 * sz;
    let mut ys = nodes(bottom - pad, fine_bottom, SHAFT_MM * sz);
    ys.pop();
    ys.extend(nodes(fine_bottom, top + pad, FINE_MM * sz));
    let m = surface_nets(f, &xs, &ys, &zs);
    m.transformed(&(crate::math::Mat3::identity() * 1e-3), &Vec3::zeros())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    /// Both bones are closed and wound outward, at the standard implant's size and scaled
    /// ×1.21 (the squat's).
    #[test]
    fn the_bones_are_closed_and_outward() {
        for p in [
            ImplantParams::default(),
            ImplantParams::default().scaled(1.21),
        ] {
            for (name, m) in [("femur", femur_bone(&p)), ("tibia", tibia_bone(&p))] {
                m.check_closed(Path::new(name)).unwrap();
                assert!(m.signed_volume() > 0.0, "{name}");
            }
        }
    }

    /// The femur stays under the femoral component: over each condyle's articular footprint
    /// (its width; the profile's angles but the last 3° at either end, where the bone
    /// continues beyond the component's cut ends) no bone vertex lies within 3 mm outside the
    /// articular surface (it would show through it); the epicondyles reach 1.1 × the
    /// component's width (±4 %), beyond its sides.
    #[test]
    fn the_femur_stays_under_the_component_and_its_epicondyles_stand_out() {
        let p = ImplantParams::default();
        let m = femur_bone(&p);
        let (bx, by) = p.distal_centre();
        let (rc, hw) = (p.coronal_radius, p.condyle_width / 2.0);
        let mut checked = 0;
        for v in &m.vertices {
            let q = v * 1e3;
            for side in [1.0, -1.0] {
                let dz = q.z - side * p.condyle_spacing / 2.0;
                if dz.abs() > hw {
                    continue;
                }
                let drop = rc - (rc * rc - dz * dz).sqrt();
                let post = (-q.x).atan2(-q.y).to_degrees();
                let dist = (-(q.x - bx)).atan2(-(q.y - by)).to_degrees();
                let (r, outer) = if (p.transition_angle..=p.posterior_angle - 3.0).contains(&post) {
                    (q.x.hypot(q.y), p.posterior_radius - drop)
                } else if (p.anterior_angle + 3.0..=p.transition_angle).contains(&dist) {
                    ((q.x - bx).hypot(q.y - by), p.distal_radius - drop)
                } else {
                    continue;
                };
                checked += 1;
                assert!(
                    !(r > outer && r < outer + 3.0),
                    "bone through the articular surface at {q:?}: {r} mm from the arc's \
                     centre, the surface at {outer} mm"
                );
            }
        }
        assert!(checked > 1000, "{checked}");
        let (lo, hi) = m.bounding_box().unwrap();
        let width = (hi.z - lo.z) * 1e3;
        let component = p.condyle_spacing + p.condyle_width;
        assert!((width / (1.1 * component) - 1.0).abs() < 0.04, "{width}");
    }

    /// The tibia lies under the tray, its cut 0.3 mm below the tray's underside and as large
    /// as the tray's outline (within 2 mm each way); the fibula reaches as far down, apart.
    #[test]
    fn the_tibia_is_cut_under_the_tray() {
        let p = ImplantParams::default();
        let m = tibia_bone(&p);
        let top = -p.tray_thickness - 0.3;
        let (lo, hi) = m.bounding_box().unwrap();
        assert!((hi.y * 1e3 - top).abs() < 0.05, "{}", hi.y * 1e3);
        let cut: Vec<Vec3> = m
            .vertices
            .iter()
            .map(|v| v * 1e3)
            .filter(|v| v.y > top - 1.0)
            .collect();
        let ext = |f: fn(&Vec3) -> f64| {
            let (a, b) = cut
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                    (a.min(f(v)), b.max(f(v)))
                });
            b - a
        };
        let (ap, ml) = (ext(|v| v.x), ext(|v| v.z));
        assert!((ap - p.insert_ap).abs() < 2.0, "AP {ap}");
        assert!((ml - p.insert_ml).abs() < 2.0, "ML {ml}");
        assert!(lo.y * 1e3 < -290.0, "{}", lo.y);
    }
}
