//! A model mirrored to the other knee: a left knee's file made a right knee's (or the
//! reverse), through the plane z = 0 of its world (genu's frames: z to the right, so the
//! medial side changes sign). Applied to the parsed file before it is built, every position
//! and direction mirrored, M = diag(1, 1, −1):
//!
//! * points and directions (positions, attachments, origins, normals, sample directions,
//!   gravity, the implant's axes): v → M v — attachments too, each in its body's frame, since
//!   each body's frame becomes M R M (rotation_deg [rx, ry, rz] → [−rx, −ry, rz]: R = Rz Ry Rx);
//! * joint axes, which carry a sense of rotation (a drive's positive angle): a → −M a, so a
//!   flexion stays a flexion;
//! * meshes, in their bodies' frames: the built-in insert halves swap (the standard and
//!   ultra-congruent designs are mirror-symmetric: the medial half mirrored is the lateral
//!   one), the symmetric built-in implant parts stay, every other mesh is mirrored
//!   (`mesh_mirror`);
//! * `[model] side` swaps.
//!
//! The squat's scenario carries points of its own and is not mirrored (refused).

use super::spec::{ModelSpec, PointSpec, Triple, V3};
use super::validate::Ctx;
use crate::error::Result;
use toml::Spanned;

/// z → −z.
fn point(v: &mut V3) {
    let [x, y, z] = v.get_ref().0;
    *v = Spanned::new(v.span(), Triple([x, y, -z]));
}

/// An axis that carries a sense of rotation: a → −M a.
fn axis(v: &mut V3) {
    let [x, y, z] = v.get_ref().0;
    *v = Spanned::new(v.span(), Triple([-x, -y, z]));
}

/// rotation_deg [rx, ry, rz] → [−rx, −ry, rz].
fn rotation(v: &mut V3) {
    axis(v)
}

fn opt(v: &mut Option<V3>, f: fn(&mut V3)) {
    if let Some(v) = v {
        f(v)
    }
}

fn attachment(p: &mut PointSpec) {
    point(&mut p.point_mm)
}

/// The built-in meshes a mirror swaps (each the other's mirror image).
const SWAPPED: [(&str, &str); 2] = [
    ("builtin:insert_medial", "builtin:insert_lateral"),
    ("builtin:insert_uc_medial", "builtin:insert_uc_lateral"),
];

/// The built-in meshes symmetric about their z = 0 plane (they stay as they are).
const SYMMETRIC: [&str; 4] = [
    "builtin:femoral_component",
    "builtin:tibial_tray",
    "builtin:trochlea",
    "builtin:insert_uc",
];

/// `spec` mirrored to the other knee.
pub(super) fn mirrored(ctx: &Ctx, mut spec: ModelSpec) -> Result<ModelSpec> {
    if let Some(sc) = &spec.scenario {
        if sc.kind.get_ref() == "squat" {
            return Err(ctx.err(
                sc.kind.span(),
                "scenario.kind",
                "the other knee: a squat model is not mirrored (its scenario's points are its own); write the other knee's file",
            ));
        }
    }
    let side = &mut spec.model.side;
    let other = if side.get_ref() == "right" {
        "left"
    } else {
        "right"
    };
    *side = Spanned::new(side.span(), other.to_string());
    opt(&mut spec.world.gravity_m_s2, point);
    for b in &mut spec.body {
        opt(&mut b.position_mm, point);
        opt(&mut b.rotation_deg, rotation);
        if let Some(m) = &mut b.mesh {
            let name = m.get_ref().clone();
            if let Some(swap) = SWAPPED
                .iter()
                .find_map(|(a, c)| (name == *a).then_some(*c).or((name == *c).then_some(*a)))
            {
                *m = Spanned::new(m.span(), swap.to_string());
            } else if !SYMMETRIC.contains(&name.as_str()) {
                let was = b.mesh_mirror.as_ref().is_some_and(|x| *x.get_ref());
                let span = b.mesh_mirror.as_ref().map_or(m.span(), |x| x.span());
                b.mesh_mirror = Some(Spanned::new(span, !was));
            }
        }
    }
    for j in &mut spec.joint {
        opt(&mut j.origin_mm, point);
        opt(&mut j.axis, axis);
    }
    for c in &mut spec.controller {
        attachment(&mut c.sensor);
        opt(&mut c.axis, point);
    }
    for m in &mut spec.muscle {
        attachment(&mut m.origin);
        attachment(&mut m.insertion);
        m.via.iter_mut().for_each(attachment);
        if let Some(w) = &mut m.wrap {
            point(&mut w.centre_mm);
            opt(&mut w.axis, point);
            opt(&mut w.rotation_deg, rotation);
        }
    }
    for l in &mut spec.ligament {
        attachment(&mut l.origin);
        attachment(&mut l.insertion);
        l.via.iter_mut().for_each(attachment);
        if let Some(w) = &mut l.wrap {
            point(&mut w.centre_mm);
            opt(&mut w.axis, point);
            opt(&mut w.rotation_deg, rotation);
        }
    }
    for b in &mut spec.bushing {
        point(&mut b.origin_mm);
        opt(&mut b.rotation_deg, rotation);
    }
    for c in &mut spec.contact {
        opt(&mut c.sample_direction, point);
        if let Some(s) = &mut c.sphere {
            point(&mut s.centre_mm);
        }
        if let Some(s) = &mut c.sampled_side {
            point(&mut s.point_mm);
            point(&mut s.normal);
        }
    }
    if let Some(im) = &mut spec.implant {
        point(&mut im.tray_centre_mm);
        point(&mut im.tray_normal);
        point(&mut im.anterior);
        if let Some(f) = &mut im.femoral {
            point(&mut f.centre_mm);
            point(&mut f.proximal);
            point(&mut f.anterior);
        }
    }
    Ok(spec)
}
