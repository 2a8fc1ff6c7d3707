//! `genu render`: the whole app drawn headless into a PNG (egui_kittest on wgpu; Mesa's
//! software renderer will do).

use super::args::{ModelArg, PlanArgs};
use crate::output::{check_writable, write_atomic};
use crate::platform::{catch_panic, check_render_adapter, RuntimeDir};
use anyhow::{anyhow, Result};
use clap::Args;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub(super) struct RenderArgs {
    #[command(flatten)]
    pub(super) model: ModelArg,
    /// Output PNG.
    #[arg(long)]
    pub(super) out: PathBuf,
    #[command(flatten)]
    pub(super) plan: PlanArgs,
    /// Image size in pixels, WxH.
    #[arg(long, default_value = "1280x800")]
    pub(super) size: String,
    /// 3D view: `sagittal` (from the lateral side), `coronal` (from the front) or `axial`
    /// (down on the insert, the femoral parts hidden), each framing the joint at the angle.
    #[arg(long, default_value = "sagittal", value_parser = ["sagittal", "coronal", "axial"])]
    pub(super) view: String,
    /// Driver angle (deg, 5…110) at which the 3D view poses the knee and the plots' cursor
    /// stands.
    #[arg(long, default_value_t = 45.0)]
    pub(super) at: f64,
    /// The tab drawn: `balancing` (TKA ligament balancing on the model), `planning` (the
    /// proposal beside the plan, the bands, gaps and tornado) or `squat` (the built-in squat
    /// on both inserts, its maps and numbers at --at degrees of flexion, 5…90).
    #[arg(long, default_value = "balancing", value_parser = ["balancing", "planning", "squat"])]
    pub(super) tab: String,
    /// `view3d`: the 3D view alone, filling the image (the balancing tab's).
    #[arg(long, value_parser = ["view3d"])]
    pub(super) only: Option<String>,
    /// The balancing tab's layout: `standard` (the plots in the middle, the 3D view under
    /// the controls) or `large` (the 3D view large in the middle, the plots beside it; the
    /// app's Enlarge button).
    #[arg(long, default_value = "standard", value_parser = ["standard", "large"])]
    pub(super) layout: String,
    /// Replace an existing file.
    #[arg(long)]
    pub(super) force: bool,
}

/// Renders the app offscreen (egui_kittest on wgpu; Mesa's software renderer will do).
pub(super) fn run(a: RenderArgs) -> Result<()> {
    check_writable(&a.out, a.force)?;
    let (w, h) = a
        .size
        .split_once('x')
        .and_then(|(w, h)| Some((w.trim().parse::<u32>().ok()?, h.trim().parse::<u32>().ok()?)))
        .filter(|&(w, h)| (200..=8192).contains(&w) && (200..=8192).contains(&h))
        .ok_or_else(|| {
            anyhow!(
                "--size '{}': expected WxH in pixels, each 200…8192, e.g. 1280x800",
                a.size
            )
        })?;
    let squat = a.tab == "squat";
    let only_view3d = a.only.is_some();
    if only_view3d && a.tab != "balancing" {
        return Err(anyhow!(
            "--only view3d draws the balancing tab's 3D view: leave out --tab {}",
            a.tab
        ));
    }
    if squat && !(5.0..=90.0).contains(&a.at) {
        return Err(anyhow!(
            "--at {}: expected a flexion within 5…90° for the squat tab",
            a.at
        ));
    }
    if !(5.0..=110.0).contains(&a.at) {
        return Err(anyhow!(
            "--at {}: expected a driver angle within 5…110°",
            a.at
        ));
    }
    let view = crate::render::ViewPreset::parse(&a.view)
        .ok_or_else(|| anyhow!("--view '{}': expected sagittal, coronal or axial", a.view))?;
    let source = std::sync::Arc::new(super::app::checked_source(&a.model)?);
    let configuration = a.plan.resolve(&source)?.configuration;
    let _runtime = RuntimeDir::ensure();
    check_render_adapter()?;
    let mut harness = catch_panic("the offscreen renderer", || {
        egui_kittest::Harness::builder()
            .with_size(egui::vec2(w as f32, h as f32))
            .with_theme(egui::Theme::Light)
            .wgpu()
            .build_eframe(|cc| crate::app::GenuApp::new(source, &cc.egui_ctx, true))
    })?;
    harness.state_mut().set_view(view);
    harness.state_mut().set_cursor(a.at);
    harness.state_mut().only_view3d = only_view3d;
    harness.state_mut().large_view = a.layout == "large";
    if a.tab == "planning" {
        harness.state_mut().tab = crate::app::Tab::Planning;
    }
    if squat {
        harness.state_mut().tab = crate::app::Tab::Squat;
        harness.state_mut().squat.flexion_deg = a.at;
    }
    harness.run();
    if configuration != genu_core::planning::Configuration::default() {
        harness.state_mut().set_configuration(&configuration)?;
        harness.run();
    }
    let image = harness
        .render()
        .map_err(|e| anyhow!("offscreen rendering failed: {e}"))?;
    let configuration = harness
        .state()
        .current()
        .map(|s| crate::app::configuration(&s.request))
        .unwrap_or_default();
    let text = crate::output::png_text(&if a.tab == "planning" {
        format!("{configuration} · planning tab")
    } else if squat {
        format!("squat, MP and UC inserts · at {:.0}° flexion", a.at)
    } else if only_view3d {
        format!(
            "{configuration} · {} view at {:.0}° · the 3D view alone",
            a.view, a.at
        )
    } else if a.layout == "large" {
        format!(
            "{configuration} · {} view at {:.0}° · the 3D view large",
            a.view, a.at
        )
    } else {
        format!("{configuration} · {} view at {:.0}°", a.view, a.at)
    });
    let png = crate::output::png_with_text(image.as_raw(), image.width(), image.height(), &text)?;
    write_atomic(&a.out, &png)?;
    eprintln!("wrote {} ({w}×{h})", a.out.display());
    Ok(())
}
