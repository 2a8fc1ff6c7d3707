//! The `[[bushing]]` entries: six-component linear spring-dampers between two bodies
//! ([`crate::force::bushing`]), their axes given at assembly.

use super::build::{Assembly, Builder, Forces};
use crate::error::Result;
use crate::force::bushing::Bushing;
use crate::force::Attachment;
use crate::math::Vec3;
use crate::units;

/// Adds the file's bushings to `forces`.
pub(super) fn add(bld: &Builder, asm: &Assembly, forces: &mut Forces) -> Result<()> {
    let (ctx, spec) = (bld.ctx, bld.spec);
    for (i, b) in spec.bushing.iter().enumerate() {
        let f = |k: &str| format!("bushing[{i}].{k}");
        forces.claim(ctx, &b.name, &f("name"))?;
        let b1 = asm.body_of(bld, &b.body1, &f("body1"))?;
        let b2 = asm.body_of(bld, &b.body2, &f("body2"))?;
        let o = units::mm(ctx.v3(&b.origin_mm, &f("origin_mm"))?);
        let rot = units::rotation_xyz_deg(
            b.rotation_deg
                .as_ref()
                .map(|r| ctx.v3(r, &f("rotation_deg")))
                .transpose()?
                .unwrap_or([0.0; 3]),
        );
        let kt = ctx.v3_non_negative(&b.stiffness_n_per_mm, &f("stiffness_n_per_mm"))?;
        let ct = ctx.v3_non_negative(&b.damping_ns_per_mm, &f("damping_ns_per_mm"))?;
        let kr = ctx.v3_non_negative(
            &b.rot_stiffness_nmm_per_deg,
            &f("rot_stiffness_nmm_per_deg"),
        )?;
        let cr =
            ctx.v3_non_negative(&b.rot_damping_nmms_per_deg, &f("rot_damping_nmms_per_deg"))?;
        let per_rad = 1e-3 * 180.0 / std::f64::consts::PI; // N·mm/deg → N·m/rad
        let (p1, p2) = (
            &asm.states[b1].world_from_body,
            &asm.states[b2].world_from_body,
        );
        forces.list.push(Box::new(Bushing {
            name: b.name.get_ref().clone(),
            frame1: Attachment {
                body: b1,
                local: p1.inverse_apply(&o),
            },
            axes1: p1.r.transpose() * rot,
            frame2: Attachment {
                body: b2,
                local: p2.inverse_apply(&o),
            },
            axes2: p2.r.transpose() * rot,
            k_t: Vec3::from(kt) * 1e3,
            k_r: Vec3::from(kr) * per_rad,
            c_t: Vec3::from(ct) * 1e3,
            c_r: Vec3::from(cr) * per_rad,
        }));
    }
    Ok(())
}
