//! The implant family's catalogue in `[implant]`: its sizes (`size_scales`, the model's own
//! `size`) and its insert thicknesses (`insert_thicknesses_mm` about the model's
//! `insert_thickness_mm`). The size lever scales the femoral component and the inserts alike
//! and the tray in its plane (x, z of its mesh) by the ratio of the new size's scale to the
//! model's, before the bodies are built (their `mesh_scale`s multiplied: the analytic surfaces
//! follow); the thickness lever, with a catalogue, takes only the catalogue's thicknesses.

use super::spec::{ModelSpec, Triple};
use super::validate::Ctx;
use super::Variation;
use crate::error::Result;
use toml::Spanned;

/// What the catalogue allows, as the levers see it.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Catalogue {
    /// The size steps the catalogue has about the model's size (e.g. −3…+3), if it lists sizes.
    pub size_steps: Option<(i64, i64)>,
    /// The thickness changes the catalogue lists (mm, each a thickness less the model's), if
    /// it lists thicknesses.
    pub thickness_steps_mm: Option<Vec<f64>>,
}

impl Catalogue {
    /// The nearest value of the catalogue to `x` for `lever` (by its field), or `x` where the
    /// catalogue says nothing about it.
    pub fn nearest(&self, field: &str, x: f64) -> f64 {
        match (field, &self.size_steps, &self.thickness_steps_mm) {
            ("size_step", Some((lo, hi)), _) => x.round().clamp(*lo as f64, *hi as f64),
            ("thickness_mm", _, Some(t)) => t
                .iter()
                .copied()
                .min_by(|a, b| (a - x).abs().total_cmp(&(b - x).abs()))
                .unwrap_or(x),
            _ => x,
        }
    }
}

/// The catalogue of `spec`'s `[implant]`, checked (scales positive and increasing, the size
/// within them; thicknesses positive, the model's among them).
pub(super) fn read(ctx: &Ctx, spec: &ModelSpec) -> Result<Catalogue> {
    let Some(im) = &spec.implant else {
        return Ok(Catalogue::default());
    };
    let mut c = Catalogue::default();
    match (&im.size_scales, &im.size) {
        (None, None) => {}
        (Some(scales), Some(size)) => {
            let v: Vec<f64> = scales
                .iter()
                .map(|s| ctx.positive(s, "implant.size_scales"))
                .collect::<Result<_>>()?;
            if v.windows(2).any(|w| w[1] <= w[0]) {
                return Err(ctx.err(scales[0].span(), "implant.size_scales", "expected scales from the smallest size to the largest, each larger than the one before"));
            }
            let n = v.len() as i64;
            let own = *size.get_ref();
            if !(1..=n).contains(&own) {
                return Err(ctx.err(
                    size.span(),
                    "implant.size",
                    format!(
                        "expected a size from 1 to {n} (the sizes size_scales lists), found {own}"
                    ),
                ));
            }
            c.size_steps = Some((1 - own, n - own));
        }
        (Some(s), None) => {
            return Err(ctx.err(
                s[0].span(),
                "implant.size",
                "size_scales needs size: which of them the model is",
            ))
        }
        (None, Some(s)) => {
            return Err(ctx.err(
                s.span(),
                "implant.size_scales",
                "size needs size_scales: the family's scales",
            ))
        }
    }
    match (&im.insert_thicknesses_mm, &im.insert_thickness_mm) {
        (None, None) => {}
        (Some(list), Some(own)) => {
            let own_mm = ctx.positive(own, "implant.insert_thickness_mm")?;
            let v: Vec<f64> = list
                .iter()
                .map(|s| ctx.positive(s, "implant.insert_thicknesses_mm"))
                .collect::<Result<_>>()?;
            if !v.iter().any(|t| (t - own_mm).abs() < 1e-9) {
                return Err(ctx.err(
                    own.span(),
                    "implant.insert_thickness_mm",
                    format!("{own_mm} mm is not among the catalogue's insert_thicknesses_mm"),
                ));
            }
            c.thickness_steps_mm = Some(v.iter().map(|t| t - own_mm).collect());
        }
        (Some(s), None) => {
            return Err(ctx.err(
                s[0].span(),
                "implant.insert_thickness_mm",
                "insert_thicknesses_mm needs insert_thickness_mm: the model's own",
            ))
        }
        (None, Some(s)) => {
            return Err(ctx.err(
                s.span(),
                "implant.insert_thicknesses_mm",
                "insert_thickness_mm needs insert_thicknesses_mm: the catalogue",
            ))
        }
    }
    Ok(c)
}

/// `spec` with `variation`'s size applied to the implant's bodies' `mesh_scale`, after the
/// catalogue's check of the size and thickness levers.
pub(super) fn apply(
    ctx: &Ctx,
    mut spec: ModelSpec,
    variation: &Variation,
    cat: &Catalogue,
) -> Result<ModelSpec> {
    let step = variation.size_step;
    if let Some(t) = &cat.thickness_steps_mm {
        if !t.iter().any(|x| (x - variation.thickness_mm).abs() < 1e-9) {
            let own = spec
                .implant
                .as_ref()
                .and_then(|i| i.insert_thickness_mm.as_ref())
                .map_or(0.0, |s| *s.get_ref());
            let list: Vec<String> = t.iter().map(|x| format!("{:+}", x)).collect();
            return Err(crate::Error::InvalidParameter {
                name: "thickness_mm".into(),
                message: format!(
                    "{:+} mm is not in the model's insert catalogue: its thicknesses are {} mm about its own {own} mm",
                    variation.thickness_mm,
                    list.join(", ")
                ),
            });
        }
    }
    if step == 0.0 {
        return Ok(spec);
    }
    let Some((lo, hi)) = cat.size_steps else {
        return Err(ctx.err(0..0, "implant.size_scales", format!("the size lever ({}) needs the model's size catalogue: size_scales and size in [implant]", variation.describe())));
    };
    if step < lo as f64 || step > hi as f64 {
        return Err(crate::Error::InvalidParameter {
            name: "size_step".into(),
            message: format!(
                "{step:+}: the model's catalogue has size steps {lo:+} … {hi:+} about its own size"
            ),
        });
    }
    let im = spec.implant.clone().expect("a catalogue is in [implant]");
    let scales = im.size_scales.as_ref().expect("checked");
    let own = *im.size.as_ref().expect("checked").get_ref() as usize;
    let new = (own as i64 - 1 + step as i64) as usize;
    let ratio = *scales[new].get_ref() / *scales[own - 1].get_ref();
    let Some(fm) = &im.femoral else {
        return Err(ctx.err(
            0..0,
            "implant.femoral",
            "the size lever needs [implant.femoral] naming the femoral component",
        ));
    };
    let mut scale = |name: &str, by: [f64; 3]| {
        for b in spec.body.iter_mut().filter(|b| b.name.get_ref() == name) {
            let old = b.mesh_scale.as_ref().map_or([1.0; 3], |v| v.get_ref().0);
            let span = b.mesh_scale.as_ref().map_or(0..0, |v| v.span());
            b.mesh_scale = Some(Spanned::new(
                span,
                Triple([old[0] * by[0], old[1] * by[1], old[2] * by[2]]),
            ));
        }
    };
    scale(fm.component.get_ref(), [ratio; 3]);
    for i in &im.inserts {
        scale(i.get_ref(), [ratio; 3]);
    }
    scale(im.tray.get_ref(), [ratio, 1.0, ratio]);
    Ok(spec)
}
