//! Exports: the current run as CSV with the same format and metadata sidecar as
//! `genu simulate`, and all of the thesis's variations as one long CSV (as `genu sweep`),
//! computed on a thread with its progress shown. Files are written whole or not at all and
//! never replace an existing file unless asked.

use super::Shown;
use crate::output::{check_writable, sidecar, write_atomic};
use genu_core::model::Variation;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

/// The export panel's state.
pub struct Export {
    path: String,
    overwrite: bool,
    message: Arc<Mutex<String>>,
    progress: Arc<AtomicUsize>,
    busy: Arc<AtomicUsize>,
}

impl Default for Export {
    fn default() -> Self {
        Export {
            path: "genu_run.csv".into(),
            overwrite: false,
            message: Default::default(),
            progress: Default::default(),
            busy: Default::default(),
        }
    }
}

/// The thesis's variations (genu's clinical convention).
pub fn thesis_variations() -> Vec<Variation> {
    let mut v = vec![Variation::default()];
    for x in [-4.0, -2.0, 2.0, 4.0] {
        v.push(Variation { varus_deg: x, ..Default::default() });
    }
    for x in [-4.0, -2.0, 2.0, 4.0] {
        v.push(Variation { slope_deg: x, ..Default::default() });
    }
    for x in [-2.0, -1.0, 1.0, 2.0] {
        v.push(Variation { thickness_mm: x, ..Default::default() });
    }
    v
}

impl Export {
    /// Draws the panel.
    pub fn ui(&mut self, ui: &mut egui::Ui, current: Option<&Shown>, model_text: &Arc<String>, model_name: &str) {
        let Export { path, overwrite, message, progress, busy } = self;
        ui.heading("Export");
        ui.horizontal(|ui| {
            let label = ui.label("File");
            ui.add(egui::TextEdit::singleline(path).desired_width(200.0)).labelled_by(label.id);
        });
        ui.checkbox(overwrite, "Replace existing files");
        ui.horizontal(|ui| {
            if ui.button("Current run (CSV)").clicked() {
                let msg = match current {
                    Some(s) => write_run(&PathBuf::from(path.as_str()), *overwrite, s, model_text, model_name),
                    None => "no result to export".into(),
                };
                *message.lock().unwrap_or_else(|e| e.into_inner()) = msg;
            }
            let running = busy.load(Ordering::Relaxed) > 0;
            if ui.add_enabled(!running, egui::Button::new("All thesis variations (CSV)")).clicked() {
                let (out, text, name, msg, prog, flag, force) =
                    (PathBuf::from(path.as_str()), model_text.clone(), model_name.to_string(), message.clone(), progress.clone(), busy.clone(), *overwrite);
                flag.store(1, Ordering::Relaxed);
                prog.store(0, Ordering::Relaxed);
                let ctx = ui.ctx().clone();
                std::thread::spawn(move || {
                    let m = write_variations(&out, force, &text, &name, &prog, &ctx);
                    *msg.lock().unwrap_or_else(|e| e.into_inner()) = m;
                    flag.store(0, Ordering::Relaxed);
                    ctx.request_repaint();
                });
            }
        });
        if busy.load(Ordering::Relaxed) > 0 {
            let n = thesis_variations().len();
            let done = progress.load(Ordering::Relaxed);
            ui.add(egui::ProgressBar::new(done as f32 / n as f32).text(format!("{done}/{n} variations")));
        }
        let m = message.lock().unwrap_or_else(|e| e.into_inner()).clone();
        if !m.is_empty() {
            ui.label(m);
        }
    }
}

fn write_run(out: &PathBuf, force: bool, s: &Shown, model_text: &str, model_name: &str) -> String {
    let r = (|| -> anyhow::Result<()> {
        check_writable(out, force)?;
        check_writable(&sidecar(out), force)?;
        let model = genu_core::model::Model::from_str_with(model_text, model_name, std::path::Path::new("."), &s.request.variation)?;
        let opts = genu_core::scenario::passive_flexion::FlexionOptions::from_model(&model, genu_core::scenario::passive_flexion::Solver::QuasiStatic);
        write_atomic(out, s.record.to_csv().as_bytes())?;
        let meta = crate::cli::metadata(&model, &opts, serde_json::json!({ "variation": s.request.variation, "release_pct": s.request.release_pct, "exported_from": "app" }));
        write_atomic(&sidecar(out), serde_json::to_string_pretty(&meta)?.as_bytes())?;
        Ok(())
    })();
    match r {
        Ok(()) => format!("wrote {} and its .json", out.display()),
        Err(e) => format!("export failed: {e:#}"),
    }
}

fn write_variations(out: &PathBuf, force: bool, text: &str, name: &str, progress: &AtomicUsize, ctx: &egui::Context) -> String {
    let r = (|| -> anyhow::Result<usize> {
        check_writable(out, force)?;
        let configs = thesis_variations();
        let mut csv = String::new();
        for (k, v) in configs.iter().enumerate() {
            let req = crate::runner::Request { variation: *v, release_pct: Vec::new() };
            let rec = crate::runner::simulate(text, name, &req, &|| false).map_err(anyhow::Error::msg)?;
            if k == 0 {
                csv.push_str("varus_deg,slope_deg,thickness_mm,status,");
                csv.push_str(&rec.columns.join(","));
                csv.push('\n');
            }
            for line in rec.to_csv().lines().skip(1) {
                csv.push_str(&format!("{},{},{},ok,{line}\n", v.varus_deg, v.slope_deg, v.thickness_mm));
            }
            progress.store(k + 1, Ordering::Relaxed);
            ctx.request_repaint();
        }
        write_atomic(out, csv.as_bytes())?;
        Ok(configs.len())
    })();
    match r {
        Ok(n) => format!("wrote {} ({n} variations)", out.display()),
        Err(e) => format!("export failed: {e:#}"),
    }
}
