//! `genu app` (and `genu` without a subcommand): the planning app's window.

use super::args::ModelArg;
use crate::platform::{catch_panic, check_window, RuntimeDir};
use crate::source::Source;
use anyhow::{anyhow, Result};
use genu_core::scenario::passive_flexion::{self, FlexionOptions, Solver};
use std::time::Instant;

/// `genu` without a subcommand: the app on the built-in model, or without a display its
/// passive flexion printed every 15°.
pub(super) fn default_run() -> Result<()> {
    let has_display =
        std::env::var_os("DISPLAY").is_some() || std::env::var_os("WAYLAND_DISPLAY").is_some();
    if has_display {
        return open(Source::builtin());
    }
    eprintln!("genu: no display (DISPLAY is not set): printing the built-in model's passive flexion instead of opening the app.");
    eprintln!("genu {}: passive flexion of the built-in balanced TKA model (`genu render --out app.png` draws the app without a display; see `genu --help`).", env!("CARGO_PKG_VERSION"));
    let model = Source::builtin().model(&Default::default())?;
    let opts = FlexionOptions::from_model(&model, Solver::QuasiStatic);
    let t = Instant::now();
    let rec = passive_flexion::run(&model, &opts)?;
    let cols = [
        "flexion_deg",
        "aMCL_force_N",
        "iMCL_force_N",
        "pMCL_force_N",
        "aLCL_force_N",
        "sLCL_force_N",
        "pLCL_force_N",
        "medial_contact_N",
        "lateral_contact_N",
        "total_contact_N",
    ];
    println!(
        "{}",
        ["driver_deg"]
            .iter()
            .chain(cols.iter())
            .copied()
            .collect::<Vec<_>>()
            .join("  ")
    );
    for r in rec.rows.iter().step_by(15) {
        let mut line = format!("{:>10.0}", r[0].unwrap_or(f64::NAN));
        for c in cols {
            line.push_str(&format!(
                "  {:>w$.1}",
                r[rec.index(c).unwrap_or(0)].unwrap_or(0.0),
                w = c.len()
            ));
        }
        println!("{line}");
    }
    println!(
        "{} angles in {:.0} ms",
        rec.rows.len(),
        t.elapsed().as_secs_f64() * 1e3
    );
    Ok(())
}

/// The app's model from `--model`: read, and checked to load (its errors said here, with
/// file, line and field, before any window opens).
pub(super) fn checked_source(arg: &ModelArg) -> Result<Source> {
    let source = arg.source()?;
    let model = source.model(&Default::default())?;
    // the app shows a passive flexion: a model that cannot run one is refused here
    passive_flexion::check(
        &model,
        &FlexionOptions::from_model(&model, Solver::QuasiStatic),
    )?;
    Ok(source)
}

/// Opens the planning app on a model: the window's libraries are checked first, and a panic
/// of the windowing libraries is reported as an error.
pub(super) fn open(source: Source) -> Result<()> {
    open_with(source, None)
}

/// Opens the app on a model with a configuration set (`genu app --plan`), its plan's
/// objective and spreads taken by the planning tab.
pub(super) fn open_with(
    source: Source,
    start: Option<(
        genu_core::planning::Configuration,
        Option<genu_core::planning::Plan>,
    )>,
) -> Result<()> {
    check_window()?;
    let _runtime = RuntimeDir::ensure();
    let title = if source.is_builtin() {
        "genu — TKA ligament balancing".to_string()
    } else {
        format!("genu — {}", source.name)
    };
    let source = std::sync::Arc::new(source);
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_inner_size([1280.0, 800.0])
            .with_title(title),
        ..Default::default()
    };
    let run = || {
        eframe::run_native(
            "genu",
            options,
            Box::new(move |cc| {
                let mut app = crate::app::GenuApp::new(source, &cc.egui_ctx, false);
                if let Some(path) = crate::settings::Settings::default_path() {
                    if let Some(why) = app.use_settings(path) {
                        eprintln!("genu: {why}");
                    }
                }
                if let Some((c, plan)) = start {
                    if let Some(p) = plan {
                        app.planning.weights = p.objective;
                        app.planning.spreads = p.uncertainty;
                    }
                    app.set_configuration(&c)?;
                }
                Ok(Box::new(app))
            }),
        )
    };
    catch_panic("the window", run)?.map_err(|e| {
        let e = e.to_string();
        if e.contains("connection to X server") {
            let display = std::env::var("DISPLAY").unwrap_or_default();
            anyhow!(
                "cannot open the display {display} (no X server answers there): run under an X \
                 server, e.g. `xvfb-run genu`, or draw the app into a PNG with \
                 `genu render --out app.png`"
            )
        } else {
            anyhow!("the app could not start: {e}")
        }
    })
}
