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
    /// The implant's placement (every lever).
    pub levers: Variation,
    /// Per-bundle zero-load length change (%).
    pub release: Vec<(String, f64)>,
    /// Force unit.
    pub unit: ForceUnit,
    /// Flexion angle marked in the plots (deg).
    pub cursor_deg: f64,
    /// The size steps the model's catalogue has (none: no size control).
    pub size_steps: Option<(i64, i64)>,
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
            levers: Variation::default(),
            release: bundles.into_iter().map(|b| (b, 0.0)).collect(),
            unit: ForceUnit::Newton,
            cursor_deg: 45.0,
            size_steps: None,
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
            variation: self.levers,
            release_pct: self.release.clone(),
        }
    }

    /// Draws the panel; returns a command when the user changed the configuration.
    pub fn ui(&mut self, ui: &mut egui::Ui, status: &str) -> Option<Command> {
        let Controls {
            levers,
            release,
            unit,
            cursor_deg,
            size_steps,
        } = self;
        let Variation {
            varus_deg,
            slope_deg,
            thickness_mm,
            ..
        } = levers;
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
        let r = ui
            .add(
                egui::Slider::new(&mut levers.tibial_rotation_deg, -10.0..=10.0)
                    .step_by(0.5)
                    .fixed_decimals(1)
                    .suffix("°")
                    .text("Tibial rotation: ext + / int −"),
            )
            .on_hover_text("Tibial component rotation about the tray normal. External: its anterior edge turned laterally.");
        changed |= r.changed();
        if let Some((lo, hi)) = *size_steps {
            let mut step = levers.size_step as i64;
            let r = ui
                .add(egui::Slider::new(&mut step, lo..=hi).text("Size: larger + / smaller −"))
                .on_hover_text("Implant size in the model's catalogue, in steps from its own: the femoral component and the inserts scaled alike (the tray in its plane).");
            if r.changed() {
                levers.size_step = step as f64;
                changed = true;
            }
        }
        changed |= ui
            .checkbox(&mut levers.other_side, "The other knee (mirrored)")
            .on_hover_text("Run the model as the other knee: a left knee's file as a right knee (or the reverse), mirrored through the sagittal plane; the levers keep their clinical signs")
            .changed();
        egui::CollapsingHeader::new("Femoral component")
            .id_salt("femoral_levers")
            .show(ui, |ui| {
                for (value, range, suffix, text, hover) in [
                    (&mut levers.femoral_rotation_deg, 6.0, "°", "Rotation: ext + / int −", "About the femur's long axis. External: the anterior flange turned laterally; the posterior medial condyle moves anteriorly (the medial flexion gap opens)."),
                    (&mut levers.femoral_flexion_deg, 5.0, "°", "Flexion: flexed + / ext −", "About the medial–lateral axis through the flexion axis's centre, as the femur turns in knee flexion: the distal condyles move anteriorly."),
                    (&mut levers.distal_resection_mm, 3.0, " mm", "Distal resection: more +", "More distal bone resected: the component and the extension joint line move proximally (a looser extension gap)."),
                    (&mut levers.posterior_resection_mm, 3.0, " mm", "Posterior resection: more +", "More posterior bone resected: the component moves anteriorly (a looser flexion gap)."),
                ] {
                    changed |= ui
                        .add(
                            egui::Slider::new(value, -range..=range)
                                .step_by(0.1)
                                .fixed_decimals(1)
                                .suffix(suffix)
                                .text(text),
                        )
                        .on_hover_text(hover)
                        .changed();
                }
            });
        ui.horizontal(|ui| {
            if ui.button("Reset to balanced").clicked() {
                *levers = Variation::default();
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
                        *levers = Variation {
                            varus_deg: v,
                            slope_deg: s,
                            thickness_mm: t,
                            ..Default::default()
                        };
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
