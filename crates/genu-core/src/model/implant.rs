//! The `[implant]` section: the levers ([`Variation`]) applied to the parts before welding.
//! Tibial: the insert raised along the tray normal by the thickness change, then tray and
//! inserts turned about the tray centre — rotation about the tray normal, the slope about the
//! medial–lateral axis, the varus tilt about the anterior–posterior axis, in that order.
//! Femoral (`[implant.femoral]`): the component turned about its centre — flexion about the
//! medial–lateral axis, then rotation about the femur's long axis — and shifted by the
//! resections (proximally by the distal one, anteriorly by the posterior one).

use super::bodies::RawBody;
use super::build::Builder;
use super::spec::{FemoralSpec, V3};
use super::Variation;
use crate::error::Result;
use crate::math::{exp_so3, Vec3};
use crate::mech::Pose;
use crate::units;

/// Where the implant was placed: the tray normal (world, at assembly) and the tray body's
/// name, for the touch-down; none without an `[implant]` section.
#[derive(Default)]
pub(super) struct Placed {
    pub tray_normal: Option<Vec3>,
    pub tray: String,
}

/// Moves the tray and inserts of `raws` by `variation` (a variation needs the section).
pub(super) fn place(b: &Builder, raws: &mut [RawBody], variation: &Variation) -> Result<Placed> {
    let (ctx, spec) = (b.ctx, b.spec);
    let Some(im) = &spec.implant else {
        if !variation.levers_neutral() {
            return Err(ctx.err(
                0..0,
                "implant",
                "implant variations need an [implant] section naming the tray and inserts",
            ));
        }
        return Ok(Placed::default());
    };
    if let Some(fm) = &im.femoral {
        place_femoral(b, raws, fm, variation, side_sign(b))?;
    } else if variation.moves_femoral() {
        return Err(ctx.err(
            0..0,
            "implant.femoral",
            format!(
                "the femoral levers ({}) need an [implant.femoral] section naming the femoral component and its axes",
                variation.describe()
            ),
        ));
    }
    let tray = b.lookup(&im.tray, "implant.tray")?;
    let inserts = im
        .inserts
        .iter()
        .enumerate()
        .map(|(k, s)| b.lookup(s, &format!("implant.inserts[{k}]")))
        .collect::<Result<Vec<_>>>()?;
    let c = units::mm(ctx.v3(&im.tray_centre_mm, "implant.tray_centre_mm")?);
    let (n, a) = axes(
        b,
        &im.tray_normal,
        "implant.tray_normal",
        &im.anterior,
        "implant.anterior",
    )?;
    let side = side_sign(b);
    // medial = +z for a left knee in the model's convention: m = side · (a × n)ᵀ… computed
    // from the frame: z = x × y
    let m = side * a.cross(&n);
    // varus lowers the medial side: rotation about u = n × m; slope lowers the posterior
    // side: rotation about a × n
    let r_slope = exp_so3(&(a.cross(&n).normalize() * units::deg(variation.slope_deg)));
    let r_varus = exp_so3(&(n.cross(&m).normalize() * units::deg(variation.varus_deg)));
    // external rotation turns the anterior edge towards lateral (−m): about side · n
    let r_rotation = exp_so3(&(n * side * units::deg(variation.tibial_rotation_deg)));
    let r = r_varus * r_slope * r_rotation;
    let mut move_part = |i: usize, lift: f64| {
        let p = &mut raws[i].world_from_body;
        let shifted = p.p + n * lift;
        *p = Pose {
            r: r * p.r,
            p: c + r * (shifted - c),
        };
    };
    move_part(tray, 0.0);
    for &i in &inserts {
        move_part(i, variation.thickness_mm * units::MM);
    }
    Ok(Placed {
        tray_normal: Some(n),
        tray: raws[tray].name.clone(),
    })
}

/// +1 for a left knee, −1 for a right one (the model's `side`): medial is `side · (a × n)`.
fn side_sign(b: &Builder) -> f64 {
    if b.spec.model.side.get_ref() == "right" {
        -1.0
    } else {
        1.0
    }
}

/// A pair of unit axes (a long axis and an anterior direction across it) from the file.
fn axes(
    b: &Builder,
    long: &V3,
    long_field: &str,
    anterior: &V3,
    anterior_field: &str,
) -> Result<(Vec3, Vec3)> {
    let ctx = b.ctx;
    let unit = |v: &V3, field: &str| -> Result<Vec3> {
        let a = Vec3::from(ctx.v3(v, field)?);
        a.try_normalize(1e-12)
            .ok_or_else(|| ctx.err(v.span(), field, "expected a non-zero direction"))
    };
    let n = unit(long, long_field)?;
    let a = unit(anterior, anterior_field)?;
    // the medial–lateral axis is a × n: an anterior along the long axis leaves none (the
    // levers' rotation axes would be NaN, and the run fail far from here)
    if a.cross(&n).norm() < 1e-6 {
        return Err(ctx.err(
            anterior.span(),
            anterior_field,
            format!("expected a direction across {long_field}, found one along it"),
        ));
    }
    Ok((n, a))
}

/// Moves the femoral component of `fm` by the femoral levers of `variation`.
fn place_femoral(
    b: &Builder,
    raws: &mut [RawBody],
    fm: &FemoralSpec,
    variation: &Variation,
    side: f64,
) -> Result<()> {
    let ctx = b.ctx;
    let i = b.lookup(&fm.component, "implant.femoral.component")?;
    let c = units::mm(ctx.v3(&fm.centre_mm, "implant.femoral.centre_mm")?);
    let (p, a) = axes(
        b,
        &fm.proximal,
        "implant.femoral.proximal",
        &fm.anterior,
        "implant.femoral.anterior",
    )?;
    // flexion turns the anterior towards proximal: about a × p; external rotation turns the
    // anterior towards lateral (−side · (a × p)): about side · p
    let r_flexion = exp_so3(&(a.cross(&p).normalize() * units::deg(variation.femoral_flexion_deg)));
    let r_rotation = exp_so3(&(p * side * units::deg(variation.femoral_rotation_deg)));
    let r = r_rotation * r_flexion;
    let shift =
        (p * variation.distal_resection_mm + a * variation.posterior_resection_mm) * units::MM;
    let w = &mut raws[i].world_from_body;
    *w = Pose {
        r: r * w.r,
        p: c + shift + r * (w.p - c),
    };
    Ok(())
}
