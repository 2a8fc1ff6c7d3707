//! The `[[controller]]` and `[[muscle]]` entries: each controller and the muscles that name it
//! become one muscle group ([`crate::force::muscle`]), its integral an auxiliary ODE state.

use super::build::{Assembly, Builder, Forces};
use crate::budget::MAX_SIMULATED_S;
use crate::control::controller::{Controller, Sensor};
use crate::control::pid::{Pid, PidGains};
use crate::control::trajectory::Quintic;
use crate::error::Result;
use crate::force::muscle::{Muscle, MuscleGroup};
use crate::force::EvalContext;
use crate::math::Vec3;
use crate::mech::EvalOptions;
use crate::units;

/// Adds a muscle group per controller to `forces`.
pub(super) fn add(b: &Builder, asm: &Assembly, forces: &mut Forces) -> Result<()> {
    let (ctx, spec) = (b.ctx, b.spec);
    // every muscle names a controller of the file
    for (i, m) in spec.muscle.iter().enumerate() {
        if !spec
            .controller
            .iter()
            .any(|c| c.name.get_ref() == m.controller.get_ref())
        {
            return Err(ctx.err(
                m.controller.span(),
                &format!("muscle[{i}].controller"),
                format!(
                    "no controller named '{}' (a muscle is driven by a [[controller]] of the file)",
                    m.controller.get_ref()
                ),
            ));
        }
    }
    // the assembly, where paths are checked and the setpoints start
    let ectx = EvalContext::new(&asm.bodies, &asm.states, EvalOptions::DYNAMIC);
    for (ci, c) in spec.controller.iter().enumerate() {
        let f = |k: &str| format!("controller[{ci}].{k}");
        forces.claim(ctx, &c.name, &f("name"))?;
        let mut muscles = Vec::new();
        for (i, m) in spec.muscle.iter().enumerate() {
            if m.controller.get_ref() != c.name.get_ref() {
                continue;
            }
            let g = |k: &str| format!("muscle[{i}].{k}");
            forces.claim(ctx, &m.name, &g("name"))?;
            let mut path = vec![asm.attach(b, &m.origin, &g("origin"))?];
            for (v, p) in m.via.iter().enumerate() {
                path.push(asm.attach(b, p, &g(&format!("via[{v}]")))?);
            }
            path.push(asm.attach(b, &m.insertion, &g("insertion"))?);
            let pts: Vec<Vec3> = path.iter().map(|a| ectx.point(a).0).collect();
            if pts.windows(2).any(|w| (w[1] - w[0]).norm() < 1e-6) {
                return Err(ctx.err(
                    m.name.span(),
                    &g("insertion"),
                    "two consecutive points of the path coincide at assembly",
                ));
            }
            muscles.push(Muscle {
                name: m.name.get_ref().clone(),
                path,
                pcsa_mm2: ctx.positive(&m.pcsa_mm2, &g("pcsa_mm2"))?,
            });
        }
        if muscles.is_empty() {
            return Err(ctx.err(
                c.name.span(),
                &f("name"),
                format!(
                    "controller '{}' drives no muscle (give a [[muscle]] controller = \"{}\")",
                    c.name.get_ref(),
                    c.name.get_ref()
                ),
            ));
        }
        let point = asm.attach(b, &c.sensor, &f("sensor"))?;
        let axis = match &c.axis {
            None => Vec3::y(),
            Some(a) => {
                let v = Vec3::from(ctx.v3(a, &f("axis"))?);
                if v.norm() < 1e-12 {
                    return Err(ctx.err(a.span(), &f("axis"), "expected a non-zero direction"));
                }
                v.normalize()
            }
        };
        let sp = &c.setpoint;
        if sp.profile.get_ref() != "quintic" {
            return Err(ctx.err(
                sp.profile.span(),
                &f("setpoint.profile"),
                format!("expected 'quintic', found '{}'", sp.profile.get_ref()),
            ));
        }
        let t0 = ctx.non_negative(&sp.start_s, &f("setpoint.start_s"))?;
        let t1 = ctx.finite(&sp.end_s, &f("setpoint.end_s"))?;
        if t1 <= t0 || t1 > MAX_SIMULATED_S {
            return Err(ctx.err(
                sp.end_s.span(),
                &f("setpoint.end_s"),
                format!("expected a time after start_s ({t0} s) and at most {MAX_SIMULATED_S} s, found {t1} s"),
            ));
        }
        let by = ctx.finite(&sp.by_mm, &f("setpoint.by_mm"))? * units::MM;
        let h0 = axis.dot(&ectx.point(&point).0);
        let pcsa_ref = match &c.pcsa_ref_mm2 {
            Some(p) => ctx.positive(p, &f("pcsa_ref_mm2"))?,
            None => muscles.iter().map(|m| m.pcsa_mm2).sum::<f64>() / muscles.len() as f64,
        };
        let gains = PidGains {
            kp_n_per_mm: ctx.non_negative(&c.kp_n_per_mm, &f("kp_n_per_mm"))?,
            ki_n_per_mm_s: ctx.non_negative(&c.ki_n_per_mm_s, &f("ki_n_per_mm_s"))?,
            kd_n_s_per_mm: ctx.non_negative(&c.kd_n_s_per_mm, &f("kd_n_s_per_mm"))?,
        };
        let pid = Pid::new(gains, pcsa_ref)
            .map_err(|e| ctx.err(c.name.span(), &f("kp_n_per_mm"), e.to_string()))?;
        forces.list.push(Box::new(MuscleGroup {
            name: c.name.get_ref().clone(),
            controller: Controller {
                sensor: Sensor { point, axis },
                setpoint: Quintic {
                    from: h0,
                    to: h0 + by,
                    t0,
                    t1,
                },
                pid,
            },
            pcsa_ref_mm2: pcsa_ref,
            muscles,
        }));
    }
    Ok(())
}
