//! The `[implant]` section: the tibial component's variation applied to the tray and insert
//! bodies before welding — the insert raised along the tray normal by the thickness change,
//! then the slope about the medial–lateral axis and the varus tilt about the anterior–
//! posterior axis, both about the tray centre.

use super::bodies::RawBody;
use super::build::Builder;
use super::spec::V3;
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
        if !variation.is_neutral() {
            return Err(ctx.err(
                0..0,
                "implant",
                "implant variations need an [implant] section naming the tray and inserts",
            ));
        }
        return Ok(Placed::default());
    };
    let tray = b.lookup(&im.tray, "implant.tray")?;
    let inserts = im
        .inserts
        .iter()
        .enumerate()
        .map(|(k, s)| b.lookup(s, &format!("implant.inserts[{k}]")))
        .collect::<Result<Vec<_>>>()?;
    let c = units::mm(ctx.v3(&im.tray_centre_mm, "implant.tray_centre_mm")?);
    let unit = |v: &V3, field: &str| -> Result<Vec3> {
        let a = Vec3::from(ctx.v3(v, field)?);
        a.try_normalize(1e-12)
            .ok_or_else(|| ctx.err(v.span(), field, "expected a non-zero direction"))
    };
    let n = unit(&im.tray_normal, "implant.tray_normal")?;
    let a = unit(&im.anterior, "implant.anterior")?;
    // the medial–lateral axis is a × n: an anterior along the normal leaves none (the
    // variations' rotation axes would be NaN, and the run fail far from here)
    if a.cross(&n).norm() < 1e-6 {
        return Err(ctx.err(
            im.anterior.span(),
            "implant.anterior",
            "expected a direction across implant.tray_normal, found one along it",
        ));
    }
    let side = if spec.model.side.get_ref() == "right" {
        -1.0
    } else {
        1.0
    };
    // medial = +z for a left knee in the model's convention: m = side · (a × n)ᵀ… computed
    // from the frame: z = x × y
    let m = side * a.cross(&n);
    // varus lowers the medial side: rotation about u = n × m; slope lowers the posterior
    // side: rotation about a × n
    let r_slope = exp_so3(&(a.cross(&n).normalize() * units::deg(variation.slope_deg)));
    let r_varus = exp_so3(&(n.cross(&m).normalize() * units::deg(variation.varus_deg)));
    let r = r_varus * r_slope;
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
