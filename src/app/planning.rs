//! The planning tab: what to change and how sure it is. The same controls as the balancing
//! tab on the left (the levers and releases, shared), with which levers auto-balance may move,
//! the Monte Carlo's size and seed, plan files and the report; the current and the proposed
//! plan side by side on the right (the criteria with their probabilities, the objective, the
//! gaps, each lever's change) with one click to take the proposal; in the middle the
//! compartment forces of both plans overlaid, the medial–lateral difference's 5–95 % band, the
//! gap graph and the tornado. Computed by [`crate::planner`] off the UI thread (on it, at
//! once, in tests and offscreen renders), the newest request winning.

use super::controls::Controls;
use super::ForceUnit;
use crate::planner::{plan, PlanRequest, Planned, Planner};
use crate::source::Source;
use egui::Color32;
use egui_plot::{FilledArea, HLine, Line, LineStyle, Plot, PlotPoints};
use genu_core::model::Variation;
use genu_core::planning::balance::{Free, Knob};
use genu_core::planning::bands::Spreads;
use genu_core::planning::criteria::Verdict;
use genu_core::planning::objective::Weights;
use genu_core::planning::{Configuration, Plan};
use std::sync::Arc;

const MEDIAL: Color32 = Color32::from_rgb(31, 119, 180);
const LATERAL: Color32 = Color32::from_rgb(214, 39, 40);

/// What the tab asks the app to do.
pub enum Action {
    /// Set the controls to this configuration (the proposal taken, a plan opened).
    Set(Configuration),
}

/// The planning tab's state.
pub struct PlanningTab {
    /// Which levers auto-balance may move ([`Variation::LEVERS`]' order).
    pub free: [bool; 9],
    /// The Monte Carlo's spreads, size and seed.
    pub spreads: Spreads,
    /// The objective.
    pub weights: Weights,
    worker: Option<Planner>,
    generation: u64,
    asked: Option<PlanRequest>,
    /// The newest result shown (possibly partial while the worker goes on).
    pub planned: Planned,
    /// The plan file's path (save and open).
    pub plan_path: String,
    /// The report's path.
    pub report_path: String,
    /// The last file action's outcome (ok, text).
    pub message: Option<(bool, String)>,
}

/// The controls' configuration: their levers and the releases that are not 0.
pub fn configuration_of(c: &Controls) -> Configuration {
    Configuration {
        levers: c.levers,
        releases_pct: c
            .release
            .iter()
            .filter(|(_, p)| *p != 0.0)
            .map(|(b, p)| (b.clone(), *p))
            .collect(),
    }
}

impl PlanningTab {
    /// The tab on `source`; `inline` computes on the UI thread.
    pub fn new(source: &Arc<Source>, ctx: &egui::Context, inline: bool) -> PlanningTab {
        let worker = (!inline).then(|| {
            let c = ctx.clone();
            Planner::spawn(source.clone(), move || c.request_repaint())
        });
        PlanningTab {
            // varus, slope and femoral rotation: the levers a surgeon adjusts most
            free: [true, true, false, false, true, false, false, false, false],
            spreads: Spreads::default(),
            weights: Weights::default(),
            worker,
            generation: 0,
            asked: None,
            planned: Planned::default(),
            plan_path: "genu_plan.toml".into(),
            report_path: "genu_report.html".into(),
            message: None,
        }
    }

    /// The free levers.
    fn free_levers(&self) -> Vec<Free> {
        Variation::LEVERS
            .iter()
            .zip(self.free)
            .filter(|(_, f)| *f)
            .map(|(l, _)| Free {
                knob: Knob::Lever(l),
                lo: -l.max,
                hi: l.max,
            })
            .collect()
    }

    /// Asks for the plan of `c` if it (or the tab's settings) changed since the last request;
    /// inline, computes it now.
    pub fn update(&mut self, source: &Source, c: &Configuration) {
        let req = PlanRequest {
            configuration: c.clone(),
            free: self.free_levers(),
            weights: self.weights,
            spreads: self.spreads,
        };
        if self.asked.as_ref() != Some(&req) {
            self.generation += 1;
            self.asked = Some(req.clone());
            match &self.worker {
                Some(w) => w.request(self.generation, req),
                None => {
                    self.planned = plan(source, &req, 2, &|| false, &|_| {}, &|_| {});
                    self.planned.generation = self.generation;
                }
            }
        }
        if let Some(w) = &self.worker {
            let r = w.result();
            if r.generation >= self.planned.generation {
                self.planned = r;
            }
        }
    }

    /// Whether the shown result is the newest request's, complete.
    pub fn done(&self) -> bool {
        self.planned.generation == self.generation && self.planned.complete()
    }

    /// The status line: what is being computed.
    fn status(&self) -> String {
        if self.done() {
            return String::new();
        }
        let p = &self.planned;
        let samples = self.worker.as_ref().map_or(0, |w| w.samples_done());
        if p.generation != self.generation || p.proposal.is_none() {
            "planning: gaps and proposal…".into()
        } else if p.bands.is_none() {
            format!(
                "planning: uncertainty bands, {samples} of {} samples…",
                self.spreads.samples
            )
        } else {
            "planning: sensitivity…".into()
        }
    }

    /// The left panel's part below the shared controls.
    pub fn controls_ui(
        &mut self,
        ui: &mut egui::Ui,
        source: &Source,
        current: &Configuration,
    ) -> Option<Action> {
        let mut action = None;
        ui.heading("Auto-balance");
        ui.label("Levers it may move (each over its whole range):");
        ui.horizontal_wrapped(|ui| {
            for (l, f) in Variation::LEVERS.iter().zip(self.free.iter_mut()) {
                ui.checkbox(f, l.name)
                    .on_hover_text(format!("positive: {}", l.positive));
            }
        });
        ui.horizontal(|ui| {
            ui.label("Monte Carlo:");
            ui.add(
                egui::DragValue::new(&mut self.spreads.samples)
                    .range(10..=5000)
                    .suffix(" samples"),
            );
            ui.add(
                egui::DragValue::new(&mut self.spreads.seed)
                    .range(0..=u32::MAX as u64)
                    .prefix("seed "),
            );
        })
        .response
        .on_hover_text("The same seed gives the same bands, bit for bit");
        ui.horizontal(|ui| {
            ui.label("Spreads ±");
            ui.add(egui::DragValue::new(&mut self.spreads.l0_pct).range(0.0..=50.0).speed(0.1).suffix(" % l0"))
                .on_hover_text("Each bundle's zero-load length, the 95 % range of a normal (default 5 %: the size probabilistic knee studies use)");
            ui.add(egui::DragValue::new(&mut self.spreads.stiffness_pct).range(0.0..=50.0).speed(0.1).suffix(" % k"))
                .on_hover_text("Each bundle's stiffness, 95 % range (default 10 %)");
            ui.add(egui::DragValue::new(&mut self.spreads.attachment_mm).range(0.0..=10.0).speed(0.05).suffix(" mm"))
                .on_hover_text("Each attachment coordinate, 95 % range (default 2 mm: the scatter of attachment sites located on images)");
        });
        ui.separator();
        ui.horizontal(|ui| {
            let l = ui.label("Plan file");
            ui.add(egui::TextEdit::singleline(&mut self.plan_path).desired_width(140.0))
                .labelled_by(l.id);
            if ui.button("Save").clicked() {
                self.message = Some(self.save(source, current));
            }
            if ui.button("Open").clicked() {
                match self.open(source) {
                    Ok(c) => {
                        self.message = Some((true, format!("opened {}", self.plan_path)));
                        action = Some(Action::Set(c));
                    }
                    Err(e) => self.message = Some((false, e)),
                }
            }
        });
        ui.horizontal(|ui| {
            let l = ui.label("Report file");
            ui.add(egui::TextEdit::singleline(&mut self.report_path).desired_width(140.0))
                .labelled_by(l.id);
            if ui.button("Write report").clicked() {
                self.message = Some(self.report(source, current));
            }
        });
        if let Some((ok, m)) = &self.message {
            ui.colored_label(
                if *ok {
                    Color32::DARK_GREEN
                } else {
                    Color32::DARK_RED
                },
                m,
            );
        }
        let s = self.status();
        ui.label(if s.is_empty() { " " } else { &s });
        action
    }

    /// Writes the current plan to the plan path (never over an existing file of another kind:
    /// whole or not at all).
    fn save(&self, source: &Source, c: &Configuration) -> (bool, String) {
        let model = match source.model(&Variation::default()) {
            Ok(m) => m,
            Err(e) => return (false, e.to_string()),
        };
        let mut p = Plan::new(&model, c, "saved from the genu app");
        p.objective = self.weights;
        p.uncertainty = self.spreads;
        match crate::output::write_atomic(
            std::path::Path::new(&self.plan_path),
            p.to_toml().as_bytes(),
        ) {
            Ok(()) => (true, format!("saved {}", self.plan_path)),
            Err(e) => (false, format!("{e}")),
        }
    }

    /// Reads the plan path: its configuration (and takes its objective and spreads).
    fn open(&mut self, source: &Source) -> Result<Configuration, String> {
        let p = Plan::load(std::path::Path::new(&self.plan_path)).map_err(|e| e.to_string())?;
        let hash = format!("{:016x}", genu_core::model::text_hash(&source.text));
        if hash != p.plan.model_fnv1a64 {
            return Err(format!(
                "{}: made on model '{}' (hash {}), not this one (hash {hash})",
                self.plan_path, p.plan.model, p.plan.model_fnv1a64
            ));
        }
        self.weights = p.objective;
        self.spreads = p.uncertainty;
        Ok(p.configuration())
    }

    /// Writes the report of the current plan (the same as `genu report`).
    fn report(&self, source: &Source, c: &Configuration) -> (bool, String) {
        let proposed = self
            .planned
            .proposal
            .as_ref()
            .and_then(|p| p.as_ref().ok())
            .map(|p| p.proposed.configuration.clone())
            .filter(|p| p != c);
        let model = match source.model(&Variation::default()) {
            Ok(m) => m,
            Err(e) => return (false, e.to_string()),
        };
        let mut p = Plan::new(&model, c, "from the genu app");
        p.objective = self.weights;
        p.uncertainty = self.spreads;
        let input = crate::report::Input {
            source,
            configuration: c,
            plan: Some((&p, "(the app's current plan)".into())),
            threads: std::thread::available_parallelism().map_or(1, |n| n.get()),
            // the report from the tab compares with the proposal, when there is one
            compare: proposed
                .as_ref()
                .map(|c| (c, "the proposed plan (auto-balance)".to_string())),
        };
        match crate::report::build(&input, &|_| {}).and_then(|html| {
            crate::output::write_atomic(std::path::Path::new(&self.report_path), html.as_bytes())
        }) {
            Ok(()) => (true, format!("wrote {}", self.report_path)),
            Err(e) => (false, format!("{e}")),
        }
    }

    /// The right panel: the current plan beside the proposal.
    pub fn summary_ui(&self, ui: &mut egui::Ui, unit: ForceUnit) -> Option<Action> {
        let mut action = None;
        let k = unit.per_newton();
        let u = unit.symbol();
        ui.heading("Current and proposed plan");
        let p = &self.planned;
        let Some(proposal) = &p.proposal else {
            ui.label("planning…");
            return None;
        };
        let proposal = match proposal {
            Ok(x) => x,
            Err(e) => {
                ui.colored_label(Color32::DARK_RED, e);
                return None;
            }
        };
        let (cur, pro) = (&proposal.start, &proposal.proposed);
        let probability = |name: &str| {
            p.bands
                .as_ref()
                .and_then(|b| b.as_ref().ok())
                .and_then(|b| b.probabilities.iter().find(|(n, _)| n == name).map(|x| x.1))
        };
        let verdict = |ui: &mut egui::Ui, v: &Verdict| {
            ui.colored_label(
                if v.met {
                    Color32::DARK_GREEN
                } else {
                    Color32::DARK_RED
                },
                if v.met { "met" } else { "not met" },
            )
            .on_hover_text(&v.detail);
        };
        egui::Grid::new("plans").striped(true).show(ui, |ui| {
            ui.label("criterion");
            ui.label("current");
            ui.label("P(current)");
            ui.label("proposed");
            ui.end_row();
            for (a, b) in cur.verdicts.iter().zip(&pro.verdicts) {
                ui.label(a.name);
                verdict(ui, a);
                ui.label(probability(a.name).map_or("…".into(), |x| format!("{:.0} %", x * 100.0)));
                verdict(ui, b);
                ui.end_row();
            }
            ui.label("objective");
            ui.label(format!("{:.1} N", cur.terms.total));
            ui.label("");
            ui.label(format!("{:.1} N", pro.terms.total));
            ui.end_row();
            ui.label("ML RMS");
            ui.label(format!("{:.1} {u}", cur.terms.ml_rms_n * k));
            ui.label("");
            ui.label(format!("{:.1} {u}", pro.terms.ml_rms_n * k));
            ui.end_row();
            let gaps = |g: &Option<Result<genu_core::scenario::gaps::Gaps, String>>,
                        which: usize| {
                g.as_ref()
                    .and_then(|g| g.as_ref().ok())
                    .and_then(|g| [g.summary().0, g.summary().1][which])
                    .map_or("…".into(), |(m, l)| format!("{m:.2} / {l:.2}"))
            };
            // medial − lateral in extension (5–10°) / at 90°
            let delta = |g: &Option<Result<genu_core::scenario::gaps::Gaps, String>>| {
                g.as_ref()
                    .and_then(|g| g.as_ref().ok())
                    .map_or("…".into(), |g| {
                        let d = |p: Option<(f64, f64)>| p.map_or(f64::NAN, |(m, l)| m - l);
                        format!("{:+.2} / {:+.2}", d(g.summary().0), d(g.summary().1))
                    })
            };
            ui.label("gap M−L ext./90°");
            ui.label(delta(&p.gaps));
            ui.label("");
            ui.label(delta(&p.proposed_gaps));
            ui.end_row();
            for (name, which) in [("gap ext. M/L mm", 0), ("gap 90° M/L mm", 1)] {
                ui.label(name);
                ui.label(gaps(&p.gaps, which));
                ui.label("");
                ui.label(gaps(&p.proposed_gaps, which));
                ui.end_row();
            }
        });
        ui.add_space(4.0);
        egui::Grid::new("levers").striped(true).show(ui, |ui| {
            ui.label("lever");
            ui.label("current");
            ui.label("proposed");
            ui.label("change");
            ui.end_row();
            for l in &Variation::LEVERS {
                let (a, b) = (
                    l.get(&cur.configuration.levers),
                    l.get(&pro.configuration.levers),
                );
                if a == 0.0 && b == 0.0 {
                    continue;
                }
                let sp = if l.unit == "mm" { " " } else { "" };
                ui.label(l.name);
                ui.label(format!("{a:+.1}{sp}{}", l.unit));
                ui.label(format!("{b:+.1}{sp}{}", l.unit));
                ui.label(format!("{:+.1}{sp}{}", b - a, l.unit));
                ui.end_row();
            }
        });
        let same = pro.configuration == cur.configuration;
        if ui
            .add_enabled(!same, egui::Button::new("Take proposed plan"))
            .on_hover_text("Set the levers to the proposal (the balancing tab follows)")
            .clicked()
        {
            action = Some(Action::Set(pro.configuration.clone()));
        }
        if !proposal.unmet().is_empty() {
            ui.colored_label(
                Color32::DARK_RED,
                format!(
                    "No plan within the free levers' ranges meets {}",
                    proposal
                        .unmet()
                        .iter()
                        .map(|v| v.name)
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            );
        }
        ui.label(format!(
            "{} flexions for the proposal",
            proposal.evaluations
        ));
        action
    }

    /// The middle: both plans' compartment forces, the difference's band, the gaps, the
    /// tornado.
    pub fn plots_ui(&self, ui: &mut egui::Ui, unit: ForceUnit) {
        let k = unit.per_newton();
        let u = unit.symbol();
        let h = (ui.available_height() - 4.0 * 24.0) / 4.0;
        let p = &self.planned;
        let proposal = p.proposal.as_ref().and_then(|x| x.as_ref().ok());
        ui.label(format!(
            "Compartment forces ({u}), medial blue, lateral red: current solid, proposed dashed"
        ));
        Plot::new("plan_forces")
            .height(h)
            .include_y(0.0)
            .x_axis_label("flexion (driver, deg)")
            .show(ui, |pu| {
                let Some(pr) = proposal else { return };
                for (rec, style, tag) in [
                    (&pr.start.record, LineStyle::Solid, "current"),
                    (&pr.proposed.record, LineStyle::dashed_dense(), "proposed"),
                ] {
                    let x = rec.values("driver_deg").unwrap_or_default();
                    for (col, color, side) in [
                        ("medial_contact_N", MEDIAL, "medial"),
                        ("lateral_contact_N", LATERAL, "lateral"),
                    ] {
                        let y = rec.values(col).unwrap_or_default();
                        let pts: PlotPoints = x.iter().zip(&y).map(|(a, b)| [*a, b * k]).collect();
                        pu.line(
                            Line::new(format!("{side} ({tag})"), pts)
                                .color(color)
                                .style(style),
                        );
                    }
                }
            });
        let bands = p.bands.as_ref().and_then(|b| b.as_ref().ok());
        ui.label(match bands {
            Some(b) => format!(
                "Medial − lateral ({u}): 5–95 % of {} samples, nominal; ±67 N",
                b.spreads.samples
            ),
            None => format!("Medial − lateral ({u}): bands computing…"),
        });
        Plot::new("plan_bands")
            .height(h)
            .x_axis_label("flexion (driver, deg)")
            .show(ui, |pu| {
                let Some(b) = bands else { return };
                let Some(d) = b.band("ml_difference_N") else {
                    return;
                };
                let s = |v: &[f64]| v.iter().map(|x| x * k).collect::<Vec<_>>();
                pu.add(
                    FilledArea::new("5–95 %", &b.driver_deg, &s(&d.p5), &s(&d.p95))
                        .fill_color(Color32::from_gray(200)),
                );
                let pts: PlotPoints = b
                    .driver_deg
                    .iter()
                    .zip(&d.nominal)
                    .map(|(a, v)| [*a, v * k])
                    .collect();
                pu.line(
                    Line::new("nominal", pts)
                        .color(Color32::from_gray(40))
                        .width(2.0),
                );
                for lim in [67.0, -67.0] {
                    pu.hline(HLine::new("±67 N", lim * k).color(Color32::from_gray(140)));
                }
            });
        ui.label(format!(
            "Gaps (mm) under {:.0} N a compartment: current solid, proposed dashed",
            self.weights.gap_distraction_n
        ));
        Plot::new("plan_gaps")
            .height(h)
            .include_y(0.0)
            .x_axis_label("flexion (driver, deg)")
            .show(ui, |pu| {
                for (g, style, tag) in [
                    (&p.gaps, LineStyle::Solid, "current"),
                    (&p.proposed_gaps, LineStyle::dashed_dense(), "proposed"),
                ] {
                    let Some(Ok(g)) = g else { continue };
                    for (color, side, pick) in [(MEDIAL, "medial", 0usize), (LATERAL, "lateral", 1)]
                    {
                        let pts: PlotPoints = g
                            .rows
                            .iter()
                            .map(|r| [r.driver_deg, [r.medial_gap_mm, r.lateral_gap_mm][pick]])
                            .collect();
                        pu.line(
                            Line::new(format!("{side} gap ({tag})"), pts)
                                .color(color)
                                .style(style),
                        );
                    }
                }
            });
        let tornado = p.tornado.as_ref().and_then(|t| t.as_ref().ok());
        ui.label(format!(
            "What moves the balance most: RMS medial − lateral ({u}); light: factor low, dark: high"
        ));
        let (rect, _) =
            ui.allocate_exact_size(egui::vec2(ui.available_width(), h), egui::Sense::hover());
        if let Some(t) = tornado {
            tornado_painter(ui, rect, t, k);
        }
    }
}

/// The tornado drawn in `rect`: a row per factor (the largest effect at the top, as many as
/// fit), its name on the left, a bar from the plan's value to the factor's low (light) and
/// high (dark) value, the plan's value as a vertical line, and the scale below.
fn tornado_painter(
    ui: &egui::Ui,
    rect: egui::Rect,
    t: &genu_core::planning::sensitivity::Tornado,
    k: f64,
) {
    let painter = ui.painter_at(rect);
    let font = egui::FontId::proportional(11.0);
    let text = ui.visuals().text_color();
    let label_w = 150.0;
    let rows = (((rect.height() - 16.0) / 16.0).floor() as usize).min(t.bars.len());
    let bars = &t.bars[..rows];
    let max = bars
        .iter()
        .flat_map(|b| [b.low_n, b.high_n])
        .chain([t.nominal_n])
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max)
        * k;
    let step = [1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0, 1000.0]
        .into_iter()
        .find(|s| max / s <= 5.0)
        .unwrap_or(1000.0);
    let top = (max / step).ceil().max(1.0) * step;
    let x0 = rect.left() + label_w;
    let w = rect.right() - 8.0 - x0;
    let x = |v: f64| x0 + (v * k / top) as f32 * w;
    let row_h = 16.0;
    for (i, b) in bars.iter().enumerate() {
        let y = rect.top() + i as f32 * row_h;
        painter.text(
            egui::pos2(x0 - 6.0, y + row_h / 2.0),
            egui::Align2::RIGHT_CENTER,
            &b.factor,
            font.clone(),
            text,
        );
        let mut parts = [
            (b.low_n, Color32::from_rgb(158, 202, 225)),
            (b.high_n, Color32::from_rgb(33, 113, 181)),
        ];
        parts.sort_by(|p, q| {
            (q.0 - t.nominal_n)
                .abs()
                .total_cmp(&(p.0 - t.nominal_n).abs())
        });
        for (v, c) in parts {
            if v.is_finite() {
                let (a, z) = (x(t.nominal_n.min(v)), x(t.nominal_n.max(v)));
                painter.rect_filled(
                    egui::Rect::from_min_max(
                        egui::pos2(a, y + 2.0),
                        egui::pos2(z.max(a + 1.0), y + row_h - 2.0),
                    ),
                    0.0,
                    c,
                );
            }
        }
    }
    let bottom = rect.top() + rows as f32 * row_h;
    painter.line_segment(
        [
            egui::pos2(x(t.nominal_n), rect.top()),
            egui::pos2(x(t.nominal_n), bottom),
        ],
        egui::Stroke::new(1.0, text),
    );
    let mut v = 0.0;
    while v <= top + 1e-9 {
        let px = x0 + (v / top) as f32 * w;
        painter.line_segment(
            [egui::pos2(px, bottom), egui::pos2(px, bottom + 3.0)],
            egui::Stroke::new(1.0, text),
        );
        painter.text(
            egui::pos2(px, bottom + 3.0),
            egui::Align2::CENTER_TOP,
            format!("{v:.0}"),
            font.clone(),
            text,
        );
        v += step;
    }
}
