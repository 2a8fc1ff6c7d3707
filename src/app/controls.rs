//! Controls: implant position (clinical convention, the CLI's ranges), presets of the
//! thesis's variations, per-bundle soft-tissue release, force units and the flexion cursor.

use super::ForceUnit;
use crate::runner::Request;
use genu_core::model::Variation;

/// What the controls ask the app to do.
pub enum Command {
    /// Re-simulate with this request.
    Simulate(Request),
}

/// The control panel.
pub struct Controls {
    /// Varus (+) / valgus (−) tilt (deg).
    pub varus_deg: f64,
    /// Posterior (+) / anterior (−) slope (deg).
    pub slope_deg: f64,
    /// Insert thickness change (mm).
    pub thickness_mm: f64,
    /// Per-bundle zero-load length change (%).
    pub release: Vec<(String, f64)>,
    /// Force unit.
    pub unit: ForceUnit,
    /// Flexion angle marked in the plots (deg).
    pub cursor_deg: f64,
}

const PRESETS: [(&str, f64, f64, f64); 13] = [
    ("balanced", 0.0, 0.0, 0.0),
    ("varus 2°", 2.0, 0.0, 0.0),
    ("varus 4°", 4.0, 0.0, 0.0),
    ("valgus 2°", -2.0, 0.0, 0.0),
    ("valgus 4°", -4.0, 0.0, 0.0),
    ("posterior slope 2°", 0.0, 2.0, 0.0),
    ("posterior slope 4°", 0.0, 4.0, 0.0),
    ("anterior slope 2°", 0.0, -2.0, 0.0),
    ("anterior slope 4°", 0.0, -4.0, 0.0),
    ("insert +1 mm", 0.0, 0.0, 1.0),
    ("insert +2 mm", 0.0, 0.0, 2.0),
    ("insert −1 mm", 0.0, 0.0, -1.0),
    ("insert −2 mm", 0.0, 0.0, -2.0),
];

impl Controls {
    /// Controls at the balanced state.
    pub fn new(bundles: Vec<String>) -> Controls {
        Controls {
            varus_deg: 0.0,
            slope_deg: 0.0,
            thickness_mm: 0.0,
            release: bundles.into_iter().map(|b| (b, 0.0)).collect(),
            unit: ForceUnit::Newton,
            cursor_deg: 45.0,
        }
    }

    /// The balanced request.
    pub fn balanced_request(&self) -> Request {
        Request {
            variation: Variation::default(),
            release_pct: self.release.iter().map(|(b, _)| (b.clone(), 0.0)).collect(),
        }
    }

    /// The request for the controls' current state.
    pub fn current_request(&self) -> Request {
        Request {
            variation: Variation {
                varus_deg: self.varus_deg,
                slope_deg: self.slope_deg,
                thickness_mm: self.thickness_mm,
                ..Default::default()
            },
            release_pct: self.release.clone(),
        }
    }

    /// Draws the panel; returns a command when the user changed the configuration.
    pub fn ui(&mut self, ui: &mut egui::Ui, status: &str) -> Option<Command> {
        let Controls {
            varus_deg,
            slope_deg,
            thickness_mm,
            release,
            unit,
            cursor_deg,
        } = self;
        let mut changed = false;
        ui.heading("Implant position");
        ui.label("Clinical convention, as `genu simulate`.");
        ui.add_space(4.0);
        let r = ui
            .add(egui::Slider::new(varus_deg, -6.0..=6.0).step_by(0.1).fixed_decimals(1).suffix("°").text("Varus + / valgus −"))
            .on_hover_text("Tibial component tilt in the coronal plane. Varus: its medial side lower. Thesis steps (marked): ±2°, ±4°.");
        thesis_marks(ui, &r, -6.0..=6.0, &[-4.0, -2.0, 0.0, 2.0, 4.0]);
        changed |= r.changed();
        let r = ui
            .add(
                egui::Slider::new(slope_deg, -6.0..=6.0)
                    .step_by(0.1)
                    .fixed_decimals(1)
                    .suffix("°")
                    .text("Slope: posterior + / anterior −"),
            )
            .on_hover_text(
                "Tibial slope change in the sagittal plane. Thesis steps (marked): ±2°, ±4°.",
            );
        thesis_marks(ui, &r, -6.0..=6.0, &[-4.0, -2.0, 0.0, 2.0, 4.0]);
        changed |= r.changed();
        let r = ui
            .add(
                egui::Slider::new(thickness_mm, -3.0..=3.0)
                    .step_by(0.1)
                    .fixed_decimals(1)
                    .suffix(" mm")
                    .text("Insert thickness"),
            )
            .on_hover_text("Thicker (+) or thinner (−) insert. Thesis steps (marked): ±1, ±2 mm.");
        thesis_marks(ui, &r, -3.0..=3.0, &[-2.0, -1.0, 0.0, 1.0, 2.0]);
        changed |= r.changed();
        ui.horizontal(|ui| {
            if ui.button("Reset to balanced").clicked() {
                *varus_deg = 0.0;
                *slope_deg = 0.0;
                *thickness_mm = 0.0;
                for r in release.iter_mut() {
                    r.1 = 0.0;
                }
                changed = true;
            }
        });
        egui::ComboBox::from_label("Thesis variation")
            .selected_text("choose…")
            .show_ui(ui, |ui| {
                for (name, v, s, t) in PRESETS {
                    if ui.selectable_label(false, name).clicked() {
                        (*varus_deg, *slope_deg, *thickness_mm) = (v, s, t);
                        changed = true;
                    }
                }
            });
        ui.separator();
        ui.heading("Soft-tissue release");
        ui.label("Zero-load length change of each bundle (% of balanced).");
        let many = release.len() > RELEASE_ROWS;
        let mut sliders = |ui: &mut egui::Ui| {
            for (name, pct) in release.iter_mut() {
                changed |= ui
                    .add(
                        egui::Slider::new(pct, -10.0..=10.0)
                            .step_by(0.5)
                            .fixed_decimals(1)
                            .suffix(" %")
                            .text(name.as_str()),
                    )
                    .changed();
            }
        };
        if !many {
            sliders(ui);
        } else {
            // a model of many strands (a ligament as ten parallel fibres): the list scrolls, so
            // the 3D view below stays in the window
            let row = ui.spacing().interact_size.y + ui.spacing().item_spacing.y;
            egui::ScrollArea::vertical()
                .id_salt("release")
                .max_height(RELEASE_ROWS as f32 * row)
                .show(ui, sliders);
        }
        ui.separator();
        ui.horizontal(|ui| {
            ui.label("Forces in");
            ui.radio_value(unit, ForceUnit::Newton, "N");
            ui.radio_value(unit, ForceUnit::PoundForce, "lbf");
        });
        ui.add(
            egui::Slider::new(cursor_deg, 5.0..=110.0)
                .step_by(1.0)
                .suffix("°")
                .text("Flexion cursor"),
        );
        // the status row keeps its height when empty: the 3D view below would otherwise change
        // size (a new texture and a redraw) each time a run starts or ends while dragging
        ui.label(if status.is_empty() { " " } else { status });
        changed.then(|| Command::Simulate(self.current_request()))
    }
}

/// Release sliders shown without scrolling (the thesis's six bundles and a few more).
const RELEASE_ROWS: usize = 8;

/// Tick marks under a slider's rail at the thesis's steps. The rail is the first
/// `slider_width` points of the slider's response, its handle's centre inset by the handle's
/// radius (a fifth less than half the rail's height, as egui draws it).
fn thesis_marks(
    ui: &egui::Ui,
    r: &egui::Response,
    range: std::ops::RangeInclusive<f64>,
    at: &[f64],
) {
    let h = ui.spacing().interact_size.y;
    let rail =
        egui::Rect::from_min_size(r.rect.left_top(), egui::vec2(ui.spacing().slider_width, h));
    let inset = h / 2.5;
    let (x0, x1) = (rail.left() + inset, rail.right() - inset);
    let stroke = egui::Stroke::new(1.0, ui.visuals().weak_text_color());
    for &v in at {
        let x = x0 + ((v - range.start()) / (range.end() - range.start())) as f32 * (x1 - x0);
        ui.painter().line_segment(
            [
                egui::pos2(x, rail.bottom() - 2.0),
                egui::pos2(x, rail.bottom() + 1.0),
            ],
            stroke,
        );
    }
}
