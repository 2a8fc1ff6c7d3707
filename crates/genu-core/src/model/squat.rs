//! The `[scenario] kind = "squat"` settings (run by [`crate::scenario::squat`]), checked
//! against the model: its controller, its ankle, and — by a kinematic pre-solve with the knee
//! as a hinge — that the controller's setpoint descends far enough to reach the flexion the
//! squat stops at.
//!
//! Pre-solve: the hip H (the controller's sensor point), the knee K (the femoral frame's
//! origin, on the flexion axis) and the ankle A (the ankle joint's origin) at assembly; thigh
//! L_f = |H − K|, shank L_s = |K − A|, the angle at the knee ψ₀ between them. Flexing the
//! hinge by Δ closes it to ψ₀ − Δ, and the hip, above the ankle, comes down to
//! `d(ψ) = √(L_f² + L_s² − 2 L_f L_s cos ψ)`: the setpoint's descent D reaches
//! `θ₀ + ψ₀ − ψ` where d(ψ) = d(ψ₀) − D. A real knee rolls back and its tibia slides, so it
//! flexes a few degrees less than the hinge for the same descent: the setpoint should reach
//! beyond the stop.

use super::build::{Assembly, Builder};
use super::spec::ScenarioSpec;
use crate::analysis::jcs::grood_suntay;
use crate::budget::MAX_SIMULATED_S;
use crate::error::Result;
use crate::force::EvalContext;
use crate::mech::EvalOptions;
use crate::units;

/// A squat's checked settings.
#[derive(Debug, Clone, PartialEq)]
pub struct SquatSettings {
    /// The controller holding the hip to its setpoint.
    pub controller: String,
    /// End time (s).
    pub end_s: f64,
    /// The knee flexion at which the squat stops (deg).
    pub stop_flexion_deg: f64,
    /// Interval of the rows (s).
    pub record_every_s: f64,
    /// The body weight forces are also given in multiples of (kg).
    pub body_weight_kg: f64,
    /// The flexion at assembly (deg, Grood–Suntay).
    pub start_flexion_deg: f64,
    /// The flexion the setpoint's descent reaches with the knee as a hinge (deg).
    pub hinge_reach_deg: f64,
    /// The medial and lateral condyle spheres' centres (femoral frame, m) and the tray's
    /// anterior edge (tibial x, m), for the condyles' anteroposterior positions (Fig. 42).
    pub condyles: Option<([crate::math::Vec3; 2], f64)>,
}

/// The most rows a squat may record.
pub const MAX_SQUAT_ROWS: f64 = 1e6;

/// The knee's hinge angle ψ (rad) at which the hip–ankle distance is `d`, for a thigh `lf`
/// and shank `ls`, and the distance at angle `psi` (see the module doc).
pub fn hinge_distance(lf: f64, ls: f64, psi: f64) -> f64 {
    (lf * lf + ls * ls - 2.0 * lf * ls * psi.cos()).sqrt()
}

/// The hinge angle (rad, in [0, π]) at which the hip–ankle distance is `d`.
pub fn hinge_angle(lf: f64, ls: f64, d: f64) -> f64 {
    ((lf * lf + ls * ls - d * d) / (2.0 * lf * ls))
        .clamp(-1.0, 1.0)
        .acos()
}

/// Checks a squat's `[scenario]` against the model (see the module doc).
pub(super) fn settings(b: &Builder, asm: &Assembly, s: &ScenarioSpec) -> Result<SquatSettings> {
    let (ctx, spec) = (b.ctx, b.spec);
    let need = |name: &str| {
        ctx.err(
            s.kind.span(),
            &format!("scenario.{name}"),
            format!("a squat needs {name}"),
        )
    };
    let cname = s.controller.as_ref().ok_or_else(|| need("controller"))?;
    let Some(c) = spec
        .controller
        .iter()
        .find(|c| c.name.get_ref() == cname.get_ref())
    else {
        return Err(ctx.err(
            cname.span(),
            "scenario.controller",
            format!("no [[controller]] named '{}'", cname.get_ref()),
        ));
    };
    let jname = s.ankle_joint.as_ref().ok_or_else(|| need("ankle_joint"))?;
    let Some(j) = spec
        .joint
        .iter()
        .find(|j| j.name.get_ref() == jname.get_ref())
    else {
        return Err(ctx.err(
            jname.span(),
            "scenario.ankle_joint",
            format!("no joint named '{}'", jname.get_ref()),
        ));
    };
    let ankle = match (&j.origin_mm, j.kind.get_ref().as_str()) {
        (Some(o), "point_on_line" | "spherical" | "revolute") => {
            units::mm(ctx.v3(o, "scenario.ankle_joint")?)
        }
        _ => {
            return Err(ctx.err(
                jname.span(),
                "scenario.ankle_joint",
                format!(
                    "the ankle must be a point_on_line, spherical or revolute joint with an origin; '{}' is {}",
                    jname.get_ref(),
                    j.kind.get_ref()
                ),
            ))
        }
    };
    let positive_or = |v: &Option<toml::Spanned<f64>>, field: &str, default: f64| -> Result<f64> {
        v.as_ref()
            .map(|x| ctx.positive(x, &format!("scenario.{field}")))
            .transpose()
            .map(|x| x.unwrap_or(default))
    };
    let setpoint_end = *c.setpoint.end_s.get_ref();
    let end_s = positive_or(&s.end_s, "end_s", setpoint_end + 0.2)?;
    if end_s > MAX_SIMULATED_S {
        let span = s.end_s.as_ref().map_or(s.kind.span(), |e| e.span());
        return Err(ctx.err(
            span,
            "scenario.end_s",
            format!("expected at most {MAX_SIMULATED_S} s, found {end_s} s"),
        ));
    }
    let every_ms = positive_or(&s.record_every_ms, "record_every_ms", 5.0)?;
    let record_every_s = every_ms * 1e-3;
    if end_s / record_every_s > MAX_SQUAT_ROWS {
        let span = s
            .record_every_ms
            .as_ref()
            .map_or(s.kind.span(), |e| e.span());
        return Err(ctx.err(
            span,
            "scenario.record_every_ms",
            format!(
                "{end_s} s every {every_ms} ms would be {:.0} rows; at most {MAX_SQUAT_ROWS:.0}",
                end_s / record_every_s
            ),
        ));
    }
    let stop = positive_or(&s.stop_flexion_deg, "stop_flexion_deg", 90.0)?;
    let body_weight_kg = positive_or(&s.body_weight_kg, "body_weight_kg", 66.7)?;
    // the pre-solve at assembly
    let frame = |name: &toml::Spanned<String>, field: &str| -> Result<crate::mech::Pose> {
        let i = b.lookup(name, field)?;
        let p = &asm.parts[i];
        Ok(asm.states[p.body]
            .world_from_body
            .compose(&p.body_from_part))
    };
    let femur = frame(&spec.model.femur_frame, "model.femur_frame")?;
    let tibia = frame(&spec.model.tibia_frame, "model.tibia_frame")?;
    let start = grood_suntay(&femur, &tibia, spec.model.side.get_ref() == "left").flexion_deg;
    let sensor = asm.attach(b, &c.sensor, "scenario.controller")?;
    let ectx = EvalContext::new(&asm.bodies, &asm.states, EvalOptions::DYNAMIC);
    let hip = ectx.point(&sensor).0;
    let knee = femur.p;
    let (lf, ls) = ((hip - knee).norm(), (knee - ankle).norm());
    let psi0 = (hip - knee).angle(&(ankle - knee));
    let descent = -*c.setpoint.by_mm.get_ref() * units::MM;
    let d_end = hinge_distance(lf, ls, psi0) - descent;
    let reach = start + (psi0 - hinge_angle(lf, ls, d_end.max(0.0))).to_degrees();
    if reach.is_nan() || reach < stop {
        let psi_stop = psi0 - (stop - start).to_radians();
        let needed = hinge_distance(lf, ls, psi0) - hinge_distance(lf, ls, psi_stop);
        return Err(ctx.err(
            c.setpoint.by_mm.span(),
            &format!("controller '{}' setpoint.by_mm", c.name.get_ref()),
            format!(
                "the setpoint descends {:.1} mm, which flexes the knee to {reach:.1}° as a hinge (from {start:.1}°), short of the {stop}° the squat stops at: give by_mm below {:.1} (a real knee rolls back and flexes a few degrees less than the hinge)",
                descent * 1e3,
                -needed * 1e3
            ),
        ));
    }
    let condyles = match (&s.condyle_centres_mm, &s.tray_anterior_mm) {
        (None, None) => None,
        (Some([m, l]), Some(edge)) => Some((
            [
                crate::math::Vec3::from(units::mm(ctx.v3(m, "scenario.condyle_centres_mm")?)),
                crate::math::Vec3::from(units::mm(ctx.v3(l, "scenario.condyle_centres_mm")?)),
            ],
            ctx.finite(edge, "scenario.tray_anterior_mm")? * units::MM,
        )),
        (Some(m), None) => {
            return Err(ctx.err(m[0].span(), "scenario.tray_anterior_mm", "condyle_centres_mm measures from the tray's anterior edge: give tray_anterior_mm too"))
        }
        (None, Some(e)) => {
            return Err(ctx.err(e.span(), "scenario.condyle_centres_mm", "tray_anterior_mm is the origin of the condyles' positions: give condyle_centres_mm too"))
        }
    };
    Ok(SquatSettings {
        condyles,
        controller: cname.get_ref().clone(),
        end_s,
        stop_flexion_deg: stop,
        record_every_s,
        body_weight_kg,
        start_flexion_deg: start,
        hinge_reach_deg: reach,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The hinge's distance and angle are inverse, and a straight leg is the sum of its parts.
    #[test]
    fn the_hinge_pre_solve_is_the_triangle() {
        let (lf, ls) = (0.43, 0.44);
        assert!((hinge_distance(lf, ls, std::f64::consts::PI) - 0.87).abs() < 1e-15);
        assert!((hinge_distance(lf, ls, std::f64::consts::FRAC_PI_2) - lf.hypot(ls)).abs() < 1e-15);
        for k in 1..30 {
            let psi = k as f64 * 0.1;
            assert!((hinge_angle(lf, ls, hinge_distance(lf, ls, psi)) - psi).abs() < 1e-9);
        }
    }
}
