//! The squat tab (case study 3, thesis §3.3): the built-in squat on both inserts, run off the
//! UI thread the first time the tab is shown (on it, at once, in tests and offscreen renders),
//! their curves overlaid as Figs. 43–45 (MP dashed, UC solid), their tibiofemoral pressure maps
//! side by side on one MPa scale at the flexion slider's degree (Fig. 46), and the numbers at
//! that degree.

use super::ForceUnit;
use egui::{Color32, Pos2, Rect, Stroke, Vec2};
use egui_plot::{Line, LineStyle, Plot, PlotPoints, VLine};
use genu_core::record::Record;
use genu_core::scenario::squat::Squat;
use std::sync::mpsc::Receiver;
use std::time::Instant;

/// Both designs' runs, in [`crate::squats::DESIGNS`]' order.
type Runs = Vec<Result<Squat, String>>;

/// Where the tab's runs are.
enum State {
    /// Not asked for yet.
    Idle,
    /// On their thread since `started`.
    Running {
        rx: Receiver<Runs>,
        started: Instant,
    },
    /// Finished: the runs, each one's rows at each whole degree, the pressure scale's top (MPa,
    /// the largest over both squats) and the wall time (ms).
    Done {
        runs: Runs,
        degrees: Vec<Option<Record>>,
        top_mpa: f64,
        ms: f64,
    },
}

/// The squat tab's state.
pub struct SquatTab {
    state: State,
    /// The flexion (deg) the maps and the numbers are at, and the plots' cursor.
    pub flexion_deg: f64,
    inline: bool,
}

/// The map's frame on the tibial plateau (mm): z mediolateral (medial to the right), x
/// anteroposterior (anterior up).
const MAP_Z_MM: f64 = 45.0;
const MAP_X_MM: f64 = 30.0;
/// Each element's square on the map (mm; the elements are 4 mm² triangles).
const CELL_MM: f64 = 2.8;

/// A colour for a pressure's share `t` of the scale (the PNG maps' colours).
fn colour(t: f64) -> Color32 {
    let c = crate::pressure_map::colour(t);
    Color32::from_rgb(c.0, c.1, c.2)
}

impl SquatTab {
    /// The tab, its runs not started; `inline` runs them on the UI thread when first shown.
    pub fn new(inline: bool) -> SquatTab {
        SquatTab {
            state: State::Idle,
            flexion_deg: 45.0,
            inline,
        }
    }

    /// Both designs' runs, once finished.
    pub fn runs(&self) -> Option<&[Result<Squat, String>]> {
        match &self.state {
            State::Done { runs, .. } => Some(runs),
            _ => None,
        }
    }

    /// Starts the runs if they have not been (inline: runs them now), and takes them when
    /// their thread has finished.
    pub fn ensure_started(&mut self, ctx: &egui::Context) {
        if matches!(self.state, State::Idle) {
            if self.inline {
                let t = Instant::now();
                let runs = crate::squats::run_builtin();
                self.finish(runs, t.elapsed().as_secs_f64() * 1e3);
            } else {
                let (tx, rx) = std::sync::mpsc::channel();
                let c = ctx.clone();
                std::thread::spawn(move || {
                    let _ = tx.send(crate::squats::run_builtin());
                    c.request_repaint();
                });
                self.state = State::Running {
                    rx,
                    started: Instant::now(),
                };
            }
        }
        if let State::Running { rx, started } = &self.state {
            match rx.try_recv() {
                Ok(runs) => {
                    let ms = started.elapsed().as_secs_f64() * 1e3;
                    self.finish(runs, ms);
                }
                Err(std::sync::mpsc::TryRecvError::Empty) => {
                    ctx.request_repaint_after(std::time::Duration::from_millis(100));
                }
                Err(std::sync::mpsc::TryRecvError::Disconnected) => {
                    self.finish(
                        vec![Err("the squat's thread ended without a result".into()); 2],
                        0.0,
                    );
                }
            }
        }
    }

    fn finish(&mut self, runs: Runs, ms: f64) {
        let degrees = runs
            .iter()
            .map(|r| r.as_ref().ok().map(Squat::by_degree))
            .collect();
        let top_mpa = runs
            .iter()
            .filter_map(|r| r.as_ref().ok())
            .flat_map(|s| s.pressures.iter().map(|p| p.pressure_mpa))
            .fold(0.0, f64::max);
        self.state = State::Done {
            runs,
            degrees,
            top_mpa,
            ms,
        };
    }

    /// The tab: its controls and numbers left, the pressure maps right, the curves between.
    pub fn ui(
        &mut self,
        ui: &mut egui::Ui,
        (side, central): (egui::Frame, egui::Frame),
        unit: ForceUnit,
        hide_timing: bool,
    ) {
        self.ensure_started(ui.ctx());
        egui::Panel::left("squat_controls")
            .resizable(false)
            .exact_size(340.0)
            .frame(side)
            .show(ui, |ui| self.controls_ui(ui, unit, hide_timing));
        egui::Panel::right("squat_maps")
            .resizable(false)
            .exact_size(330.0)
            .frame(side)
            .show(ui, |ui| self.maps_ui(ui));
        egui::CentralPanel::default()
            .frame(central)
            .show(ui, |ui| self.plots_ui(ui, unit));
    }

    fn controls_ui(&mut self, ui: &mut egui::Ui, unit: ForceUnit, hide_timing: bool) {
        ui.heading("Squat: MP vs UC insert");
        ui.label(
            "Thesis §3.3: a 66.7 kg leg squats to 90° of knee flexion, the quadriceps driven by \
             a PID holding the hip to its descent; the same TKA with a medial-pivot (MP) or an \
             ultra-congruent (UC) insert. `genu compare-squat` writes the same runs.",
        );
        ui.separator();
        match &self.state {
            State::Idle | State::Running { .. } => {
                let secs = match &self.state {
                    State::Running { started, .. } => started.elapsed().as_secs_f64(),
                    _ => 0.0,
                };
                ui.horizontal(|ui| {
                    ui.spinner();
                    if hide_timing {
                        ui.label("simulating both squats…");
                    } else {
                        ui.label(format!("simulating both squats… {secs:.1} s"));
                    }
                });
                return;
            }
            State::Done { runs, ms, .. } => {
                for ((_, label), r) in crate::squats::DESIGNS.iter().zip(runs) {
                    if let Err(e) = r {
                        ui.colored_label(
                            Color32::from_rgb(190, 30, 30),
                            format!("The {label} squat failed: {e}"),
                        );
                    }
                }
                if hide_timing {
                    ui.label("Both squats dynamic (BDF2), to 90°; simulation time: (hidden)");
                } else {
                    ui.label(format!(
                        "Both squats dynamic (BDF2), to 90°, in {:.1} s",
                        ms / 1e3
                    ));
                }
            }
        }
        ui.separator();
        ui.horizontal(|ui| {
            ui.add(
                egui::Slider::new(&mut self.flexion_deg, 5.0..=90.0)
                    .step_by(1.0)
                    .suffix("°")
                    .text("Flexion"),
            );
        });
        ui.small("the pressure maps, the numbers below and the plots' cursor");
        ui.separator();
        let State::Done { degrees, .. } = &self.state else {
            return;
        };
        let (k, u) = (unit.per_newton(), unit.symbol());
        let rows: [(&str, &str, f64, &str); 9] = [
            ("tibiofemoral force", "tf_force_filt_N", k, u),
            ("  in body weights", "tf_force_bw", 1.0, "BW"),
            ("peak pressure, medial", "tf_medial_peak_MPa", 1.0, "MPa"),
            ("peak pressure, lateral", "tf_lateral_peak_MPa", 1.0, "MPa"),
            ("contact area", "contact_area_mm2", 1.0, "mm²"),
            ("internal rotation", "internal_rotation_deg", 1.0, "°"),
            ("medial condyle AP", "medial_ap_mm", 1.0, "mm"),
            ("lateral condyle AP", "lateral_ap_mm", 1.0, "mm"),
            ("quadriceps", "quad_total_N", k, u),
        ];
        let at: Vec<Option<&Vec<Option<f64>>>> = degrees
            .iter()
            .map(|d| d.as_ref().and_then(|r| row_near(r, self.flexion_deg)))
            .collect();
        let flexions: Vec<String> = degrees
            .iter()
            .zip(&at)
            .map(|(d, row)| match (d, row) {
                (Some(r), Some(row)) => r
                    .index("flexion_deg")
                    .and_then(|i| row[i])
                    .map_or("–".into(), |f| format!("{f:.1}°")),
                _ => "–".into(),
            })
            .collect();
        egui::Grid::new("squat_numbers")
            .striped(true)
            .num_columns(3)
            .show(ui, |ui| {
                ui.strong("at flexion");
                for f in &flexions {
                    ui.strong(f);
                }
                ui.end_row();
                ui.label("");
                for (_, label) in crate::squats::DESIGNS {
                    ui.strong(label);
                }
                ui.end_row();
                for (name, col, scale, unit) in rows {
                    ui.label(name);
                    for (d, row) in degrees.iter().zip(&at) {
                        let v = d
                            .as_ref()
                            .zip(*row)
                            .and_then(|(r, row)| r.index(col).and_then(|i| row[i]));
                        ui.label(v.map_or("–".into(), |v| {
                            let digits = if unit == "BW" { 2 } else { 1 };
                            let space = if unit == "°" { "" } else { " " };
                            format!("{:.digits$}{space}{unit}", v * scale)
                        }));
                    }
                    ui.end_row();
                }
            });
        ui.small(
            "AP: the condyle's centre on the tray from its anterior edge (negative: posterior)",
        );
    }

    fn maps_ui(&mut self, ui: &mut egui::Ui) {
        ui.heading("Tibiofemoral pressure");
        let State::Done { runs, top_mpa, .. } = &self.state else {
            ui.label("…");
            return;
        };
        let top = top_mpa.max(1e-9);
        ui.label(format!(
            "at {:.0}° flexion, seen from above; one scale over both squats",
            self.flexion_deg
        ));
        for ((_, label), r) in crate::squats::DESIGNS.iter().zip(runs) {
            ui.add_space(4.0);
            let Ok(s) = r else {
                ui.label(format!("{label}: no result"));
                continue;
            };
            let map = s.map_near(self.flexion_deg);
            let peak = map.iter().map(|p| p.pressure_mpa).fold(0.0, f64::max);
            ui.label(format!(
                "{}: peak {peak:.1} MPa at {:.1}°",
                if *label == "MP" {
                    "medial-pivot (MP)"
                } else {
                    "ultra-congruent (UC)"
                },
                map.first().map_or(f64::NAN, |p| p.flexion_deg)
            ));
            let w = ui.available_width();
            let (rect, _) = ui.allocate_exact_size(
                Vec2::new(w, w * (MAP_X_MM / MAP_Z_MM) as f32),
                egui::Sense::hover(),
            );
            let p = ui.painter_at(rect);
            p.rect_filled(rect, 2.0, Color32::from_gray(245));
            let to_screen = |z: f64, x: f64| {
                Pos2::new(
                    rect.center().x + (z / MAP_Z_MM) as f32 * rect.width() / 2.0,
                    rect.center().y - (x / MAP_X_MM) as f32 * rect.height() / 2.0,
                )
            };
            let grid = Stroke::new(1.0, Color32::from_gray(210));
            p.line_segment([to_screen(0.0, -MAP_X_MM), to_screen(0.0, MAP_X_MM)], grid);
            p.line_segment([to_screen(-MAP_Z_MM, 0.0), to_screen(MAP_Z_MM, 0.0)], grid);
            let half = CELL_MM / 2.0;
            for e in &map {
                let r = Rect::from_two_pos(
                    to_screen(e.z_mm - half, e.x_mm - half),
                    to_screen(e.z_mm + half, e.x_mm + half),
                );
                p.rect_filled(r, 0.0, colour(e.pressure_mpa / top));
            }
            let small = egui::FontId::proportional(11.0);
            p.text(
                rect.right_top() + Vec2::new(-4.0, 2.0),
                egui::Align2::RIGHT_TOP,
                "medial: right",
                small.clone(),
                Color32::DARK_GRAY,
            );
            p.text(
                rect.left_top() + Vec2::new(4.0, 2.0),
                egui::Align2::LEFT_TOP,
                "anterior: up",
                small,
                Color32::DARK_GRAY,
            );
        }
        ui.add_space(6.0);
        // the colour bar
        let w = ui.available_width();
        let (rect, _) = ui.allocate_exact_size(Vec2::new(w, 14.0), egui::Sense::hover());
        let p = ui.painter_at(rect);
        let n = 64;
        for i in 0..n {
            let x0 = rect.left() + rect.width() * i as f32 / n as f32;
            let x1 = rect.left() + rect.width() * (i + 1) as f32 / n as f32;
            p.rect_filled(
                Rect::from_min_max(
                    Pos2::new(x0, rect.top()),
                    Pos2::new(x1 + 0.5, rect.bottom()),
                ),
                0.0,
                colour((i as f64 + 0.5) / n as f64),
            );
        }
        ui.horizontal(|ui| {
            ui.small("0 MPa");
            ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
                ui.small(format!("{top:.1} MPa"));
            });
        });
        ui.small("each element's normal force over its 4 mm²; elements out of contact not drawn");
    }

    fn plots_ui(&mut self, ui: &mut egui::Ui, unit: ForceUnit) {
        let State::Done { runs, .. } = &self.state else {
            ui.label("simulating both squats…");
            return;
        };
        ui.label("MP dashed, UC solid · blue medial, red lateral · dark grey: the flexion slider · from the descent's start");
        let k = unit.per_newton();
        let panels: [SquatPlot; 3] = [
            (
                "squat_rotation",
                "Internal tibial rotation (deg) over flexion (thesis Fig. 43)",
                "rotation (deg)",
                vec![(
                    "internal_rotation_deg",
                    Color32::from_rgb(31, 119, 180),
                    1.0,
                )],
            ),
            (
                "squat_ap",
                "Condyles on the tray from its anterior edge (mm; Fig. 44)",
                "AP (mm)",
                vec![
                    ("medial_ap_mm", Color32::from_rgb(31, 119, 180), 1.0),
                    ("lateral_ap_mm", Color32::from_rgb(214, 39, 40), 1.0),
                ],
            ),
            (
                "squat_tf",
                "Tibiofemoral force, 5 Hz zero-phase (Fig. 45)",
                "force",
                vec![("tf_force_filt_N", Color32::BLACK, k)],
            ),
        ];
        let height = ((ui.available_height()
            - 3.0 * 2.2 * ui.text_style_height(&egui::TextStyle::Body))
            / 3.0)
            .max(80.0);
        for (id, title, y_label, cols) in panels {
            ui.label(title);
            let y_label = if id == "squat_tf" {
                format!("force ({})", unit.symbol())
            } else {
                y_label.to_string()
            };
            Plot::new(id)
                .show_background(false)
                .height(height)
                .x_axis_label("flexion (deg)")
                .y_axis_label(y_label)
                .include_x(0.0)
                .include_x(90.0)
                .grid_spacing(24.0..=300.0)
                // flexion marked every 10°, labelled every 20°
                .x_grid_spacer(egui_plot::uniform_grid_spacer(|_| [10.0, 20.0, 100.0]))
                .allow_scroll(false)
                .show(ui, |p| {
                    for ((_, label), run) in crate::squats::DESIGNS.iter().zip(runs) {
                        let Ok(s) = run else { continue };
                        let r = &s.record;
                        let (t, f) = (
                            r.values("time_s").unwrap_or_default(),
                            r.values("flexion_deg").unwrap_or_default(),
                        );
                        for (col, c, scale) in &cols {
                            let y = r.values(col).unwrap_or_default();
                            // from the descent's start: the settling from the assembly left out
                            let pts: Vec<[f64; 2]> = t
                                .iter()
                                .zip(&f)
                                .zip(&y)
                                .filter(|((t, _), _)| **t >= crate::squats::DESCENT_START_S)
                                .map(|((_, a), b)| [*a, b * scale])
                                .collect();
                            let style = if *label == "MP" {
                                LineStyle::dashed_loose()
                            } else {
                                LineStyle::Solid
                            };
                            p.line(
                                Line::new(format!("{label} {col}"), PlotPoints::from(pts))
                                    .color(*c)
                                    .style(style),
                            );
                        }
                    }
                    p.vline(VLine::new("flexion", self.flexion_deg).color(Color32::DARK_GRAY));
                });
        }
    }
}

/// A plot of the tab: its id, its title, its y axis's label and its columns (name, colour,
/// scale from the record's unit).
type SquatPlot = (
    &'static str,
    &'static str,
    &'static str,
    Vec<(&'static str, Color32, f64)>,
);

/// The row of `r` whose flexion is nearest `deg`.
fn row_near(r: &Record, deg: f64) -> Option<&Vec<Option<f64>>> {
    let i = r.index("flexion_deg")?;
    r.rows.iter().min_by(|a, b| {
        let d = |row: &Vec<Option<f64>>| (row[i].unwrap_or(f64::INFINITY) - deg).abs();
        d(a).total_cmp(&d(b))
    })
}
