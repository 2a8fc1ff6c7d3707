//! The `[[ligament]]` entries: bundles along a path of attachment points
//! ([`crate::force::ligament`]), one segment of which may wrap a cylinder (as a muscle's), each
//! zero-load length given or found from a reference strain at assembly (along the wrapped path).

use super::build::{Assembly, Builder, Forces};
use crate::error::Result;
use crate::force::ligament::{zero_load_length, Ligament};
use crate::force::EvalContext;
use crate::mech::EvalOptions;
use crate::units;
use std::ops::Range;

/// Adds the file's ligaments to `forces`; returns, per ligament, its name and the byte range
/// of the line that sets its zero-load length (for writing a tuned copy of the file).
pub(super) fn add(
    b: &Builder,
    asm: &Assembly,
    forces: &mut Forces,
) -> Result<Vec<(String, Range<usize>)>> {
    let (ctx, spec) = (b.ctx, b.spec);
    let mut l0_lines = Vec::new();
    for (i, l) in spec.ligament.iter().enumerate() {
        if let Some(sp) = l
            .zero_load_length_mm
            .as_ref()
            .map(|z| z.span())
            .or(l.reference_strain.as_ref().map(|r| r.span()))
        {
            l0_lines.push((l.name.get_ref().clone(), ctx.line_of(sp)));
        }
        let f = |k: &str| format!("ligament[{i}].{k}");
        forces.claim(ctx, &l.name, &f("name"))?;
        let k = ctx.positive(&l.stiffness_n_per_strain, &f("stiffness_n_per_strain"))?;
        let mut path = vec![asm.attach(b, &l.origin, &f("origin"))?];
        for (v, p) in l.via.iter().enumerate() {
            path.push(asm.attach(b, p, &f(&format!("via[{v}]")))?);
        }
        path.push(asm.attach(b, &l.insertion, &f("insertion"))?);
        let mut lig = Ligament {
            name: l.name.get_ref().clone(),
            k,
            l0: 1.0,
            eps_l: l
                .toe_strain
                .as_ref()
                .map(|s| ctx.positive(s, &f("toe_strain")))
                .transpose()?
                .unwrap_or(0.03),
            damping: units::ns_per_mm(
                l.damping_ns_per_mm
                    .as_ref()
                    .map(|s| ctx.non_negative(s, &f("damping_ns_per_mm")))
                    .transpose()?
                    .unwrap_or(0.5),
            ),
            eps_damp: 0.01,
            path,
            wrap: None,
        };
        let ectx = EvalContext::new(&asm.bodies, &asm.states, EvalOptions::DYNAMIC);
        if let Some(w) = &l.wrap {
            lig.wrap = Some(super::muscles::wrap(
                b,
                asm,
                &ectx,
                w,
                &lig.path,
                &f("wrap"),
            )?);
        }
        let length = lig.length(&ectx);
        if length < 1e-6 {
            return Err(ctx.err(
                l.name.span(),
                &f("insertion"),
                "origin and insertion coincide at assembly",
            ));
        }
        lig.l0 = match (&l.zero_load_length_mm, &l.reference_strain) {
            (Some(z), None) => ctx.positive(z, &f("zero_load_length_mm"))? * units::MM,
            (None, Some(e)) => {
                let e = ctx.finite(e, &f("reference_strain"))?;
                if e <= -1.0 {
                    return Err(ctx.err(
                        l.reference_strain
                            .as_ref()
                            .map(|s| s.span())
                            .unwrap_or(0..0),
                        &f("reference_strain"),
                        "expected a strain above −1",
                    ));
                }
                zero_load_length(length, e)
            }
            _ => {
                return Err(ctx.err(
                    l.name.span(),
                    &f("zero_load_length_mm"),
                    "expected exactly one of zero_load_length_mm or reference_strain",
                ))
            }
        };
        forces.list.push(Box::new(lig));
    }
    Ok(l0_lines)
}
