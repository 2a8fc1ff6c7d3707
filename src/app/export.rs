//! Exports: the current run as CSV with the same format and metadata sidecar as
//! `genu simulate`, and all of the thesis's variations as one long CSV (as `genu sweep`),
//! computed on a thread with its progress shown. Files are written whole or not at all and
//! never replace an existing file unless asked.

use super::Shown;
use crate::output::{check_writable, sidecar, write_atomic, write_with_sidecar};
use crate::source::Source;
use genu_core::model::Variation;
use genu_core::scenario::passive_flexion::{self, FlexionOptions, Solver};
use genu_core::scenario::variations::{Sweep, SweepObserver};
use genu_core::sync::lock;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

/// A screenshot asked of the window, to be written as PNGs when it arrives.
struct PendingPng {
    /// Whole window, or each plot cropped out of it.
    window: bool,
    image: Arc<Mutex<Option<Arc<egui::ColorImage>>>>,
    stem: PathBuf,
    regions: Vec<(&'static str, egui::Rect)>,
    pixels_per_point: f32,
    configuration: String,
    overwrite: bool,
}

/// The export panel's state.
pub struct Export {
    path: String,
    overwrite: bool,
    message: Arc<Mutex<String>>,
    progress: Arc<AtomicUsize>,
    busy: Arc<AtomicUsize>,
    /// Asks the running variations export to stop.
    cancel: Arc<AtomicBool>,
    png: Option<PendingPng>,
}

impl Default for Export {
    fn default() -> Self {
        Export {
            path: "genu_run.csv".into(),
            overwrite: false,
            message: Default::default(),
            progress: Default::default(),
            busy: Default::default(),
            cancel: Default::default(),
            png: None,
        }
    }
}

/// The thesis's variations (genu's clinical convention).
pub fn thesis_variations() -> Vec<Variation> {
    let mut v = vec![Variation::default()];
    for x in [-4.0, -2.0, 2.0, 4.0] {
        v.push(Variation {
            varus_deg: x,
            ..Default::default()
        });
    }
    for x in [-4.0, -2.0, 2.0, 4.0] {
        v.push(Variation {
            slope_deg: x,
            ..Default::default()
        });
    }
    for x in [-2.0, -1.0, 1.0, 2.0] {
        v.push(Variation {
            thickness_mm: x,
            ..Default::default()
        });
    }
    v
}

impl Export {
    /// Draws the panel. `regions` are the plots' and the 3D view's screen rectangles (for
    /// the per-plot PNGs), `configuration` the text every PNG carries.
    pub fn ui(
        &mut self,
        ui: &mut egui::Ui,
        current: Option<&Shown>,
        source: &Arc<Source>,
        regions: &[(&'static str, egui::Rect)],
        configuration: &str,
    ) {
        self.finish_png(ui.ctx());
        let Export {
            path,
            overwrite,
            message,
            progress,
            busy,
            cancel,
            png,
        } = self;
        ui.heading("Export");
        ui.horizontal(|ui| {
            let label = ui.label("File");
            ui.add(egui::TextEdit::singleline(path).desired_width(200.0))
                .labelled_by(label.id);
        });
        ui.checkbox(overwrite, "Replace existing files");
        ui.horizontal(|ui| {
            if ui.button("Current run (CSV)").clicked() {
                let msg = match current {
                    Some(s) => write_run(&PathBuf::from(path.as_str()), *overwrite, s, source),
                    None => "no result to export".into(),
                };
                *lock(message) = msg;
            }
            let running = busy.load(Ordering::Relaxed) > 0;
            if ui
                .add_enabled(!running, egui::Button::new("All thesis variations (CSV)"))
                .clicked()
            {
                let (out, src, msg, flag, force) = (
                    PathBuf::from(path.as_str()),
                    source.clone(),
                    message.clone(),
                    busy.clone(),
                    *overwrite,
                );
                flag.store(1, Ordering::Relaxed);
                progress.store(0, Ordering::Relaxed);
                cancel.store(false, Ordering::Relaxed);
                let ctx = ui.ctx().clone();
                let observer = ExportProgress {
                    done: progress.clone(),
                    cancel: cancel.clone(),
                    ctx: ctx.clone(),
                };
                std::thread::spawn(move || {
                    let m = write_variations(&out, force, &src, &observer);
                    *lock(&msg) = m;
                    flag.store(0, Ordering::Relaxed);
                    ctx.request_repaint();
                });
            }
        });
        ui.horizontal(|ui| {
            for (label, window) in [("Window (PNG)", true), ("Plots (PNG)", false)] {
                if ui
                    .add_enabled(png.is_none(), egui::Button::new(label))
                    .clicked()
                {
                    let slot: Arc<Mutex<Option<Arc<egui::ColorImage>>>> = Default::default();
                    let s2 = slot.clone();
                    let ctx = ui.ctx().clone();
                    ui.ctx()
                        .send_viewport_cmd(egui::ViewportCommand::Screenshot(
                            egui::ScreenshotCallback::new(move |img| {
                                *lock(&s2) = Some(img);
                                ctx.request_repaint();
                            }),
                        ));
                    *png = Some(PendingPng {
                        window,
                        image: slot,
                        stem: PathBuf::from(path.as_str()).with_extension(""),
                        regions: regions.to_vec(),
                        pixels_per_point: ui.ctx().pixels_per_point(),
                        configuration: configuration.to_string(),
                        overwrite: *overwrite,
                    });
                }
            }
        });
        if png.is_some() {
            ui.ctx().request_repaint();
        }
        if busy.load(Ordering::Relaxed) > 0 {
            let n = thesis_variations().len();
            let done = progress.load(Ordering::Relaxed);
            ui.horizontal(|ui| {
                ui.add(
                    egui::ProgressBar::new(done as f32 / n as f32)
                        .desired_width(200.0)
                        .text(format!("{done}/{n} variations")),
                );
                if ui.button("Cancel").clicked() {
                    cancel.store(true, Ordering::Relaxed);
                }
            });
        }
        let m = lock(message).clone();
        if !m.is_empty() {
            ui.label(m);
        }
    }
}

impl Export {
    /// Writes the PNGs of a screenshot that has arrived.
    fn finish_png(&mut self, _ctx: &egui::Context) {
        let Some(p) = &self.png else { return };
        let Some(img) = lock(&p.image).take() else {
            return;
        };
        let msg = match write_pngs(p, &img) {
            Ok(files) => format!("wrote {}", files.join(", ")),
            Err(e) => format!("export failed: {e:#}"),
        };
        *lock(&self.message) = msg;
        self.png = None;
    }
}

/// `<stem>_window.png`, or one `<stem>_<plot>.png` per region, each with genu's version and
/// the configuration as PNG text; nothing is written if any file exists (unless replacing).
fn write_pngs(p: &PendingPng, img: &egui::ColorImage) -> anyhow::Result<Vec<String>> {
    let [w, h] = img.size;
    let name = |suffix: &str| {
        let mut s = p.stem.as_os_str().to_owned();
        s.push(format!("_{suffix}.png"));
        PathBuf::from(s)
    };
    let text = crate::output::png_text(&p.configuration);
    let mut jobs: Vec<(PathBuf, [usize; 4])> = Vec::new();
    if p.window {
        jobs.push((name("window"), [0, 0, w, h]));
    } else {
        for (label, r) in &p.regions {
            let k = p.pixels_per_point;
            let x0 = ((r.min.x * k).floor().max(0.0) as usize).min(w);
            let y0 = ((r.min.y * k).floor().max(0.0) as usize).min(h);
            let x1 = ((r.max.x * k).ceil().max(0.0) as usize).min(w);
            let y1 = ((r.max.y * k).ceil().max(0.0) as usize).min(h);
            if x1 > x0 && y1 > y0 {
                jobs.push((name(label), [x0, y0, x1, y1]));
            }
        }
        if jobs.is_empty() {
            anyhow::bail!("no plot on screen to export");
        }
    }
    for (path, _) in &jobs {
        check_writable(path, p.overwrite)?;
    }
    let mut written = Vec::new();
    for (path, [x0, y0, x1, y1]) in jobs {
        let mut rgba = Vec::with_capacity((x1 - x0) * (y1 - y0) * 4);
        for y in y0..y1 {
            for px in &img.pixels[y * w + x0..y * w + x1] {
                rgba.extend_from_slice(&px.to_array());
            }
        }
        let bytes = crate::output::png_with_text(&rgba, (x1 - x0) as u32, (y1 - y0) as u32, &text)?;
        write_atomic(&path, &bytes)?;
        written.push(path.display().to_string());
    }
    Ok(written)
}

fn write_run(out: &std::path::Path, force: bool, s: &Shown, source: &Source) -> String {
    let r = (|| -> anyhow::Result<()> {
        check_writable(out, force)?;
        check_writable(&sidecar(out), force)?;
        let model = source.model(&s.request.variation)?;
        let opts = FlexionOptions::from_model(&model, s.solver);
        let meta = crate::metadata::metadata(
            &model,
            &opts,
            serde_json::json!({ "variation": s.request.variation, "release_pct": s.request.release_pct, "exported_from": "app", "quasi_static_error": s.fallback }),
        );
        write_with_sidecar(out, s.record.to_csv().as_bytes(), &meta)?;
        Ok(())
    })();
    match r {
        Ok(()) => format!("wrote {} and its .json", out.display()),
        Err(e) => format!("export failed: {e:#}"),
    }
}

/// The variations export's progress, shown in the panel, and its cancel button.
struct ExportProgress {
    done: Arc<AtomicUsize>,
    cancel: Arc<AtomicBool>,
    ctx: egui::Context,
}

impl SweepObserver for ExportProgress {
    fn finished(&self, done: usize, _total: usize) {
        self.done.store(done, Ordering::Relaxed);
        self.ctx.request_repaint();
    }
    fn cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }
}

/// All of the thesis's variations through the one sweep (`genu sweep`'s, the dynamic solver
/// standing in where the quasi-static one fails, as in the app), into one long CSV; nothing is
/// written if the export is cancelled or every variation fails.
fn write_variations(
    out: &std::path::Path,
    force: bool,
    source: &Source,
    observer: &ExportProgress,
) -> String {
    let r = (|| -> anyhow::Result<(usize, usize)> {
        check_writable(out, force)?;
        let configs = thesis_variations();
        let probe = source.model(&Variation::default())?;
        let sweep = Sweep {
            text: &source.text,
            name: &source.name,
            base: &source.base,
            configurations: &configs,
            first: FlexionOptions::from_model(&probe, Solver::QuasiStatic),
            standin: Some(FlexionOptions::from_model(&probe, Solver::Dynamic)),
            threads: std::thread::available_parallelism().map_or(1, |n| n.get()),
            releases_pct: &Default::default(),
        };
        let outcomes = sweep.run(observer);
        if observer.cancelled() {
            anyhow::bail!("cancelled; nothing written");
        }
        let (csv, failures) =
            crate::output::sweep_csv(&passive_flexion::columns(&probe), &outcomes);
        if failures == configs.len() {
            anyhow::bail!("every variation failed; nothing written");
        }
        write_atomic(out, csv.as_bytes())?;
        Ok((configs.len(), failures))
    })();
    match r {
        Ok((n, 0)) => format!("wrote {} ({n} variations)", out.display()),
        Ok((n, f)) => format!(
            "wrote {} ({n} variations, {f} failed: see their status column)",
            out.display()
        ),
        Err(e) => format!("export failed: {e:#}"),
    }
}
