//! The `[[controller]]` and `[[muscle]]` entries: each controller and the muscles that name it
//! become one muscle group ([`crate::force::muscle`]), its integral an auxiliary ODE state.

use super::build::{Assembly, Builder, Forces};
use super::spec::WrapSpec;
use crate::budget::MAX_SIMULATED_S;
use crate::control::controller::{Controller, Sensor};
use crate::control::pid::{Pid, PidGains};
use crate::control::trajectory::Quintic;
use crate::error::Result;
use crate::force::muscle::{Muscle, MuscleGroup};
use crate::force::path::Wrap;
use crate::force::{Attachment, EvalContext};
use crate::geometry::wrap::{WrapCylinder, WrapEllipsoid, WrapObstacle};
use crate::math::Vec3;
use crate::mech::{EvalOptions, Pose};
use crate::units;

/// Adds a muscle group per controller to `forces`; returns the controllers by name (what a
/// scenario reads: the sensor and the setpoint).
pub(super) fn add(
    b: &Builder,
    asm: &Assembly,
    forces: &mut Forces,
) -> Result<Vec<(String, Controller)>> {
    let mut controllers = Vec::new();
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
            let wrap = match &m.wrap {
                Some(w) => Some(wrap(b, asm, &ectx, w, &path, &g("wrap"))?),
                None => None,
            };
            muscles.push(Muscle {
                name: m.name.get_ref().clone(),
                path,
                wrap,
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
        let controller = Controller {
            sensor: Sensor { point, axis },
            setpoint: Quintic {
                from: h0,
                to: h0 + by,
                t0,
                t1,
            },
            pid,
        };
        controllers.push((c.name.get_ref().clone(), controller));
        forces.list.push(Box::new(MuscleGroup {
            name: c.name.get_ref().clone(),
            controller,
            pcsa_ref_mm2: pcsa_ref,
            muscles,
        }));
    }
    Ok(controllers)
}

/// A path's `wrap` entry (a muscle's or a ligament's): the obstacle in its body's COM frame,
/// the segment it wraps, both ends of that segment outside it at assembly.
pub(super) fn wrap(
    b: &Builder,
    asm: &Assembly,
    ectx: &EvalContext,
    w: &WrapSpec,
    path: &[Attachment],
    field: &str,
) -> Result<Wrap> {
    let ctx = b.ctx;
    let f = |k: &str| format!("{field}.{k}");
    let i = b.lookup(&w.body, &f("body"))?;
    let part = &asm.parts[i];
    let centre = part
        .body_from_part
        .apply(&units::mm(ctx.v3(&w.centre_mm, &f("centre_mm"))?));
    let shape = w
        .shape
        .as_ref()
        .map_or("cylinder", |s| s.get_ref().as_str());
    let article = if shape == "ellipsoid" { "an" } else { "a" };
    let given = [
        ("axis", w.axis.as_ref().map(|v| v.span())),
        ("radius_mm", w.radius_mm.as_ref().map(|v| v.span())),
        ("sense", w.sense.as_ref().map(|v| v.span())),
        ("semi_axes_mm", w.semi_axes_mm.as_ref().map(|v| v.span())),
        ("rotation_deg", w.rotation_deg.as_ref().map(|v| v.span())),
    ];
    let takes: &[&str] = match shape {
        "cylinder" => &["axis", "radius_mm", "sense"],
        "ellipsoid" => &["semi_axes_mm", "rotation_deg"],
        other => {
            let span = w.shape.as_ref().map(|s| s.span()).unwrap_or(0..0);
            return Err(ctx.err(
                span,
                &f("shape"),
                format!("expected \"cylinder\" or \"ellipsoid\", found '{other}'"),
            ));
        }
    };
    for (name, span) in &given {
        if let (Some(span), false) = (span, takes.contains(name)) {
            return Err(ctx.err(
                span.clone(),
                &f(name),
                format!(
                    "{article} {shape} takes {}: {name} is for the other shape",
                    takes.join(", ")
                ),
            ));
        }
    }
    let missing = |name: &str, needs: &str| {
        ctx.err(
            w.body.span(),
            &f(name),
            format!("{article} {shape} needs {needs}"),
        )
    };
    // the obstacle, its frame, and the field an end inside it is reported at
    let (body_from_obstacle, obstacle, size_span, size_field) = if shape == "cylinder" {
        let needs = "axis, radius_mm and sense";
        let axis_spec = w.axis.as_ref().ok_or_else(|| missing("axis", needs))?;
        let radius_spec = w
            .radius_mm
            .as_ref()
            .ok_or_else(|| missing("radius_mm", needs))?;
        let sense_spec = w.sense.as_ref().ok_or_else(|| missing("sense", needs))?;
        let axis = Vec3::from(ctx.v3(axis_spec, &f("axis"))?);
        let Some(axis) = axis.try_normalize(1e-12) else {
            return Err(ctx.err(
                axis_spec.span(),
                &f("axis"),
                "expected a non-zero direction",
            ));
        };
        let axis = part.body_from_part.r * axis;
        let radius = ctx.positive(radius_spec, &f("radius_mm"))? * units::MM;
        let sense = match sense_spec.get_ref().as_str() {
            "+axis" => 1.0,
            "-axis" => -1.0,
            other => {
                return Err(ctx.err(
                    sense_spec.span(),
                    &f("sense"),
                    format!("expected \"+axis\" or \"-axis\", found '{other}'"),
                ))
            }
        };
        // the obstacle's frame: its z along the axis
        let [e1, e2] = crate::mech::joint::perpendiculars(&axis);
        let r = crate::math::Mat3::from_columns(&[e1, e2, axis]);
        (
            Pose { r, p: centre },
            WrapObstacle::Cylinder(WrapCylinder { radius, sense }),
            radius_spec.span(),
            "radius_mm",
        )
    } else {
        let axes_spec = w
            .semi_axes_mm
            .as_ref()
            .ok_or_else(|| missing("semi_axes_mm", "semi_axes_mm"))?;
        let axes = ctx.v3(axes_spec, &f("semi_axes_mm"))?;
        if let Some(x) = axes.iter().find(|x| **x <= 0.0) {
            return Err(ctx.err(
                axes_spec.span(),
                &f("semi_axes_mm"),
                format!("expected three positive lengths, found {x}"),
            ));
        }
        let rotation = w
            .rotation_deg
            .as_ref()
            .map(|r| ctx.v3(r, &f("rotation_deg")))
            .transpose()?
            .unwrap_or([0.0; 3]);
        let r = part.body_from_part.r * units::rotation_xyz_deg(rotation);
        (
            Pose { r, p: centre },
            WrapObstacle::Ellipsoid(WrapEllipsoid {
                semi_axes: units::mm(axes),
            }),
            axes_spec.span(),
            "semi_axes_mm",
        )
    };
    let segments = path.len() - 1;
    let segment = match &w.segment {
        None => segments - 1,
        Some(s) if *s.get_ref() < segments => *s.get_ref(),
        Some(s) => {
            return Err(ctx.err(
                s.span(),
                &f("segment"),
                format!(
                    "expected a segment from 0 to {} (the path has {segments}), found {}",
                    segments - 1,
                    s.get_ref()
                ),
            ))
        }
    };
    let wrap = Wrap {
        segment,
        body: part.body,
        body_from_obstacle,
        obstacle,
    };
    // both ends of the wrapping segment outside the obstacle at assembly
    let s = &ectx.states[part.body];
    let world_from_obstacle = s.world_from_body.compose(&wrap.body_from_obstacle);
    for (k, name) in [(segment, "start"), (segment + 1, "end")] {
        let x = world_from_obstacle.inverse_apply(&ectx.point(&path[k]).0);
        if !wrap.obstacle.contains(&x) {
            continue;
        }
        let detail = match &wrap.obstacle {
            WrapObstacle::Cylinder(c) => format!(
                "{:.2} mm from its axis, radius {:.2} mm",
                x.x.hypot(x.y) * 1e3,
                c.radius * 1e3
            ),
            WrapObstacle::Ellipsoid(e) => format!(
                "at [{:.2}, {:.2}, {:.2}] mm in its frame, (x/a)² + (y/b)² + (z/c)² = {:.3} (outside > 1)",
                x.x * 1e3,
                x.y * 1e3,
                x.z * 1e3,
                e.level(&x)
            ),
        };
        return Err(ctx.err(
            size_span,
            &f(size_field),
            format!(
                "the wrapping segment's {name} (path point {k}) lies inside the {shape} at assembly: {detail}"
            ),
        ));
    }
    Ok(wrap)
}
