//! The planning app, in two tabs: TKA ligament balancing (the default) and the squat with
//! the MP and UC inserts ([`SquatTab`]). Ligament balancing, live: controls on the left (implant position,
//! soft-tissue release, units), plots in the middle (bundle and compartment forces over the
//! flexion, the balanced baseline faint behind), the summary on the right. Moving a control
//! re-simulates off the UI thread; the newest request wins; a failed run shows its error and
//! keeps the last good result.

mod bench;
mod controls;
mod export;
mod planning;
mod plots;
mod squat;
mod summary;

pub use planning::PlanningTab;
pub use squat::SquatTab;

pub use summary::configuration;

use crate::render::Scene;
use crate::runner::{simulate_with, Request, Runner};
use crate::source::Source;

/// A finished run as the app gets it: its table and its 3D scene.
type Outcome = crate::runner::Outcome<Scene>;

/// A run of the balanced or current configuration, with its scene made off the UI thread.
fn simulate(source: &Source, req: &Request) -> Result<crate::runner::Run<Scene>, String> {
    simulate_with(source, req, &|| false, &|_| {}, &Scene::new)
}
use controls::{Command, Controls};
use genu_core::record::Record;
use std::sync::Arc;

/// A run going on for longer than this shows its progress in the status row.
const LONG_RUN: std::time::Duration = std::time::Duration::from_millis(300);

/// The status row while a run is going on: which solver, at which angle, when known.
fn status_text(p: Option<crate::runner::Progress>) -> String {
    use genu_core::scenario::passive_flexion::Solver;
    match p.and_then(|p| Some((p.phase?, p.driver_deg?))) {
        Some((ph, deg)) if ph.solver == Solver::Dynamic => {
            format!("quasi-static solver stalled; dynamic solver at {deg:.0}°…")
        }
        Some((_, deg)) => format!("simulating… {deg:.0}°"),
        None => "simulating…".to_string(),
    }
}

/// The frame that lets a control go waits at most this long for its run to finish (a result
/// drawn in this frame instead of the next comes a software-rendered frame sooner).
const RELEASE_WAIT: std::time::Duration = std::time::Duration::from_millis(16);

/// The frame that changes a control waits at most this long for its run, if the recent runs
/// took no longer (their median, [`Runner::wait_if_quick`](crate::runner::Runner::wait_if_quick);
/// a quasi-static flexion of the built-in knee is well within it), so that it draws the result itself
/// instead of leaving it to the next frame.
const LIVE_WAIT: std::time::Duration = std::time::Duration::from_millis(8);

/// Force unit shown to the user.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ForceUnit {
    /// Newtons.
    Newton,
    /// Pound-force (load-sensor users think in lbf).
    PoundForce,
}

impl ForceUnit {
    /// Factor from N.
    pub fn per_newton(self) -> f64 {
        match self {
            ForceUnit::Newton => 1.0,
            ForceUnit::PoundForce => 1.0 / 4.448_221_615_260_5,
        }
    }
    /// Symbol.
    pub fn symbol(self) -> &'static str {
        match self {
            ForceUnit::Newton => "N",
            ForceUnit::PoundForce => "lbf",
        }
    }
}

/// A shown result.
#[derive(Clone)]
pub struct Shown {
    /// The request it answers.
    pub request: Request,
    /// Its table.
    pub record: Arc<Record>,
    /// Its configuration's 3D scene.
    pub scene: Arc<Scene>,
    /// Simulation time (ms).
    pub ms: f64,
    /// The solver that produced it.
    pub solver: genu_core::scenario::passive_flexion::Solver,
    /// The quasi-static solver's error, when the dynamic one stood in for it.
    pub fallback: Option<String>,
}

impl Shown {
    /// A finished run of `request`, computed in `ms`.
    fn of(request: Request, run: crate::runner::Run<Scene>, ms: f64) -> Shown {
        Shown {
            request,
            record: run.record,
            scene: run.view,
            ms,
            solver: run.solver,
            fallback: run.fallback,
        }
    }
}

/// The app's tabs: which model it shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Tab {
    /// TKA ligament balancing on the app's model (passive flexion, live).
    Balancing,
    /// Planning on the app's model: auto-balance's proposal beside the current plan, the
    /// uncertainty bands, the gaps and the tornado.
    Planning,
    /// The built-in squat with the MP and UC inserts (thesis §3.3).
    Squat,
}

/// How results are computed.
pub enum Backend {
    /// A worker thread (the app).
    Thread(Runner<Scene>),
    /// On the UI thread, at once (deterministic tests and offscreen renders).
    Inline,
}

/// The application state.
pub struct GenuApp {
    source: Arc<Source>,
    controls: Controls,
    backend: Backend,
    current: Option<Shown>,
    baseline: Option<Shown>,
    error: Option<String>,
    waiting: bool,
    /// Hide wall-clock figures (deterministic snapshots).
    pub hide_timing: bool,
    /// Draw the 3D view alone, filling the window (`genu render --only view3d`).
    pub only_view3d: bool,
    export: export::Export,
    /// The 3D viewport.
    pub view: crate::view3d::Viewport3d,
    view_rect: Option<egui::Rect>,
    /// Last frame's plot and view rectangles (for the per-plot PNGs).
    regions: Vec<(&'static str, egui::Rect)>,
    /// The self-driving measurement of the real window (`GENU_UI_BENCH`).
    bench: Option<bench::UiBench>,
    /// The self-driving orbit measurement of the real window (`GENU_UI_BENCH_ORBIT`).
    orbit_bench: Option<bench::OrbitBench>,
    last_request: Option<Request>,
    /// Whether the last request's run has been told to go at full speed.
    settled_sent: bool,
    feathering_checked: bool,
    /// The tab shown.
    pub tab: Tab,
    /// The squat tab.
    pub squat: SquatTab,
    /// The planning tab.
    pub planning: PlanningTab,
    /// The balancing tab's layout: the 3D view large in the middle, the plots beside it.
    pub large_view: bool,
    /// Where the layout choice is kept ([`crate::settings`]; the window's, none offscreen).
    settings_path: Option<std::path::PathBuf>,
    /// Why the layout choice could not be kept, if it could not.
    settings_error: Option<String>,
    /// The bundle whose curve the pointer is over in the bundle plot, as of the last frame.
    plot_hovered: Option<String>,
    /// The bundle plot's mapping to the screen, as of the last frame.
    bundle_plot: Option<egui_plot::PlotTransform>,
}

impl GenuApp {
    /// The app on a model; `inline` computes on the UI thread.
    pub fn new(source: Arc<Source>, ctx: &egui::Context, inline: bool) -> GenuApp {
        ctx.set_theme(egui::Theme::Light);
        // the model's bundles (the release controls) and its size catalogue, from one build
        let probe = source.model(&genu_core::model::Variation::default()).ok();
        let mut controls = Controls::new(
            probe
                .as_ref()
                .map(genu_core::planning::plan::bundles)
                .unwrap_or_default(),
        );
        controls.size_steps = probe.and_then(|m| m.catalogue.size_steps);
        let source_for_planning = source.clone();
        let backend = if inline {
            Backend::Inline
        } else {
            let c = ctx.clone();
            Backend::Thread(Runner::spawn(source.clone(), Scene::new, move || {
                c.request_repaint()
            }))
        };
        let mut app = GenuApp {
            source,
            controls,
            backend,
            current: None,
            baseline: None,
            error: None,
            waiting: false,
            hide_timing: inline,
            only_view3d: false,
            large_view: false,
            settings_path: None,
            settings_error: None,
            plot_hovered: None,
            bundle_plot: None,
            export: export::Export::default(),
            view: crate::view3d::Viewport3d::throttled(!inline),
            view_rect: None,
            regions: Vec::new(),
            bench: if inline {
                None
            } else {
                bench::UiBench::from_env()
            },
            orbit_bench: if inline {
                None
            } else {
                bench::OrbitBench::from_env()
            },
            last_request: None,
            settled_sent: false,
            feathering_checked: false,
            tab: Tab::Balancing,
            squat: SquatTab::new(inline),
            planning: PlanningTab::new(&source_for_planning, ctx, inline),
        };
        // the balanced baseline, always computed first
        let base = app.controls.balanced_request();
        let t = std::time::Instant::now();
        match simulate(&app.source, &base) {
            Ok(r) => {
                let shown = Shown::of(base, r, t.elapsed().as_secs_f64() * 1e3);
                app.baseline = Some(shown.clone());
                app.current = Some(shown);
            }
            Err(e) => app.error = Some(e),
        }
        app
    }

    /// Whether the last request's control has been let go (no pointer `held`, the bench not
    /// dragging) with its run still going and not yet told to go at full speed.
    fn let_go(&self, held: bool, bench_dragging: bool) -> bool {
        self.waiting && !self.settled_sent && !held && !bench_dragging
    }

    /// Applies a control change: ask for a new run.
    fn submit(&mut self, req: Request, settled: bool) {
        self.last_request = Some(req.clone());
        self.settled_sent = settled;
        match &self.backend {
            Backend::Thread(r) => {
                r.request(req, settled);
                self.waiting = true;
            }
            Backend::Inline => {
                let t = std::time::Instant::now();
                let result = simulate(&self.source, &req);
                self.accept(Outcome {
                    request: req,
                    result,
                    ms: t.elapsed().as_secs_f64() * 1e3,
                    generation: 0,
                });
            }
        }
    }

    /// Takes a finished run's outcome from the worker, whose newest request is `newest`:
    /// shows it, and waits no longer if it answers that request. Returns whether it does.
    fn receive(&mut self, o: Outcome, newest: u64) -> bool {
        let answers = o.generation == newest;
        self.accept(o);
        self.waiting = !answers;
        answers
    }

    /// Whether the result on screen answers the last request.
    fn shown(&self) -> bool {
        !self.waiting
            && self
                .last_request
                .as_ref()
                .is_none_or(|r| self.current.as_ref().is_some_and(|c| &c.request == r))
    }

    fn accept(&mut self, o: Outcome) {
        match o.result {
            Ok(run) => {
                self.current = Some(Shown::of(o.request, run, o.ms));
                self.error = None;
            }
            Err(e) => self.error = Some(e),
        }
    }

    /// Sets the implant variation as the controls would and re-simulates.
    pub fn set_variation(&mut self, v: genu_core::model::Variation) {
        self.controls.levers = v;
        let req = self.controls.current_request();
        self.submit(req, true);
    }

    /// Sets a whole configuration (levers and releases, as a plan gives them) as the controls
    /// would and re-simulates; a release of a bundle the model does not have is refused, naming
    /// the bundles it has.
    pub fn set_configuration(
        &mut self,
        c: &genu_core::planning::Configuration,
    ) -> anyhow::Result<()> {
        for b in c.releases_pct.keys() {
            if !self.controls.release.iter().any(|(n, _)| n == b) {
                let names: Vec<&str> = self
                    .controls
                    .release
                    .iter()
                    .map(|(n, _)| n.as_str())
                    .collect();
                anyhow::bail!(
                    "release of '{b}': the model has no such bundle; its bundles: {}",
                    names.join(", ")
                );
            }
        }
        for (name, pct) in self.controls.release.iter_mut() {
            *pct = c.releases_pct.get(name).copied().unwrap_or(0.0);
        }
        self.set_variation(c.levers);
        Ok(())
    }

    /// The planning tab: the shared controls and the tab's own on the left, the plots in the
    /// middle, both plans on the right.
    fn planning_ui(
        &mut self,
        ui: &mut egui::Ui,
        (side, central): (egui::Frame, egui::Frame),
        status: &str,
    ) {
        let mut command = None;
        let mut action = None;
        let current = planning::configuration_of(&self.controls);
        egui::Panel::left("plan_controls")
            .resizable(false)
            .exact_size(340.0)
            .frame(side)
            .show(ui, |ui| {
                egui::ScrollArea::vertical()
                    .id_salt("plan_controls_scroll")
                    .show(ui, |ui| {
                        command = self.controls.ui(ui, status);
                        ui.separator();
                        action = self.planning.controls_ui(ui, &self.source, &current);
                    });
            });
        let held = ui.input(|i| i.pointer.any_down());
        self.apply(ui, command.take(), held);
        let current = planning::configuration_of(&self.controls);
        self.planning.update(&self.source, &current);
        egui::Panel::right("plan_summary")
            .resizable(false)
            .exact_size(380.0)
            .frame(side)
            .show(ui, |ui| {
                if let Some(a) = self.planning.summary_ui(ui, self.controls.unit) {
                    action = Some(a);
                }
            });
        egui::CentralPanel::default().frame(central).show(ui, |ui| {
            self.planning.plots_ui(ui, self.controls.unit);
        });
        if let Some(planning::Action::Set(c)) = action {
            if let Err(e) = self.set_configuration(&c) {
                self.planning.message = Some((false, e.to_string()));
            }
        }
        if !self.planning.done() {
            ui.ctx()
                .request_repaint_after(std::time::Duration::from_millis(100));
        }
    }

    /// The result on screen.
    pub fn current(&self) -> Option<&Shown> {
        self.current.as_ref()
    }

    /// The screen rectangles of the plots, the insert's top view and the 3D view, as the last
    /// frame laid them out (named as their PNG exports are).
    pub fn regions(&self) -> &[(&'static str, egui::Rect)] {
        &self.regions
    }

    /// Sets the 3D view to a preset (sagittal from lateral, coronal from anterior, axial from
    /// proximal), its framing following the cursor.
    pub fn set_view(&mut self, v: crate::render::ViewPreset) {
        self.view.set_preset(v, true);
    }

    /// Keeps the layout choice in `path` from now on, taking the one kept there; returns why
    /// the file could not be read, if it could not (the defaults are used then).
    pub fn use_settings(&mut self, path: std::path::PathBuf) -> Option<String> {
        let (s, why) = crate::settings::Settings::load(&path);
        self.large_view = s.large_view;
        self.settings_path = Some(path);
        why
    }

    /// Switches the balancing tab between the standard layout and the large 3D view, and
    /// keeps the choice (where [`use_settings`](Self::use_settings) named a file).
    pub fn set_large_view(&mut self, large: bool) {
        self.large_view = large;
        if let Some(path) = &self.settings_path {
            let s = crate::settings::Settings { large_view: large };
            self.settings_error = s
                .save(path)
                .err()
                .map(|e| format!("the layout choice is not kept: {e:#}"));
        }
    }

    /// Where the bundle plot drew flexion `deg` and force `force_n` (N, in the shown unit's
    /// scale) as of the last frame (for driving the app by pointer).
    pub fn bundle_plot_pos(&self, deg: f64, force_n: f64) -> Option<egui::Pos2> {
        let t = self.bundle_plot.as_ref()?;
        Some(t.position_from_point(&egui_plot::PlotPoint::new(
            deg,
            force_n * self.controls.unit.per_newton(),
        )))
    }

    /// The bundle highlighted in the 3D view and the bundle plot.
    pub fn highlighted(&self) -> Option<&str> {
        self.view.highlight.as_deref()
    }

    /// The flexion cursor (driver angle, deg).
    pub fn cursor(&self) -> f64 {
        self.controls.cursor_deg
    }

    /// Moves the flexion cursor (driver angle, deg) that poses the 3D view and marks the plots.
    pub fn set_cursor(&mut self, deg: f64) {
        self.controls.cursor_deg = deg.clamp(5.0, 110.0);
    }
}

impl GenuApp {
    /// The 3D view of the current run, `height` points tall (its rectangle kept for the
    /// window's regions), or a line saying there is none yet.
    fn draw_view(&mut self, ui: &mut egui::Ui, frame: &eframe::Frame, height: f32) {
        let shown = self
            .current
            .as_ref()
            .map(|s| (s.scene.clone(), s.record.clone()));
        self.view_rect = match &shown {
            Some((scene, rec)) => self.view.ui(
                ui,
                frame.wgpu_render_state(),
                scene,
                rec,
                self.controls.cursor_deg,
                height,
                self.controls.unit,
            ),
            None => {
                ui.label("The 3D view shows a simulated configuration: none yet.");
                None
            }
        };
    }

    /// The 3D view's header (presets, fit, femur, player, the layout) and, in the standard
    /// layout, the view below it.
    fn view_ui(&mut self, ui: &mut egui::Ui, frame: &eframe::Frame) {
        self.view_header_ui(ui);
        if !self.large_view {
            // the caption's two lines below
            let height = (ui.available_height() - 30.0).max(120.0);
            self.view_body_ui(ui, frame, height);
        }
    }

    /// The 3D view's presets, fit, femur switch, flexion player and layout switch.
    fn view_header_ui(&mut self, ui: &mut egui::Ui) {
        use crate::render::ViewPreset;
        ui.horizontal_wrapped(|ui| {
            ui.strong("3D view");
            for (v, label, hint) in [
                (
                    ViewPreset::Sagittal,
                    "Sagittal",
                    "View from the lateral side, the joint framed",
                ),
                (
                    ViewPreset::Coronal,
                    "Coronal",
                    "View from the front, the joint framed",
                ),
                (
                    ViewPreset::Axial,
                    "Axial",
                    "Look down on the insert (the femoral parts hidden), the joint framed",
                ),
            ] {
                if ui
                    .selectable_label(self.view.framing == Some(v), label)
                    .on_hover_text(hint)
                    .clicked()
                {
                    self.view.set_preset(v, true);
                }
            }
            if ui
                .button("Fit")
                .on_hover_text("Frame the joint in the view from where it looks now")
                .clicked()
            {
                self.view.fit_once = true;
            }
            ui.checkbox(&mut self.view.show_femoral, "Femur")
                .on_hover_text("Draw the femoral parts");
            ui.checkbox(&mut self.view.see_through_insert, "See-through insert")
                .on_hover_text(
                    "Draw the insert see-through: the femoral component and the contact tracks show through it",
                );
            ui.checkbox(&mut self.view.gap_on_insert, "Gap on insert").on_hover_text(
                "Paint the insert by its gap to the femoral component at the cursor: crimson in contact, orange just clear, to the insert's colour at 2 mm and more",
            );
            let label = if self.view.playing { "Pause" } else { "Play" };
            if ui
                .button(label)
                .on_hover_text("Animate the flexion cursor over 5–110°")
                .clicked()
            {
                self.view.playing = !self.view.playing;
            }
            let (label, hint) = if self.large_view {
                ("Restore", "Back to the standard layout: the plots in the middle")
            } else {
                (
                    "Enlarge",
                    "The 3D view large in the middle, the plots beside it (kept for the next session)",
                )
            };
            if ui.button(label).on_hover_text(hint).clicked() {
                self.set_large_view(!self.large_view);
            }
        });
        if let Some(e) = &self.settings_error {
            ui.colored_label(ui.visuals().error_fg_color, e);
        }
        if self.view.playing {
            let dt = ui.input(|i| i.stable_dt).min(0.1) as f64;
            let next = self.controls.cursor_deg + 30.0 * dt;
            self.controls.cursor_deg = if next > 110.0 { 5.0 } else { next };
            ui.ctx().request_repaint();
        }
    }

    /// The two plots of the current run, the bundle highlighted in 3D highlighted in them;
    /// keeps the bundle hovered in them and the bundle plot's transform for the next frame.
    /// Returns their regions.
    fn plots_ui(&mut self, ui: &mut egui::Ui) -> Vec<(&'static str, egui::Rect)> {
        let out = plots::ui(
            ui,
            self.current.as_ref(),
            self.baseline.as_ref(),
            self.controls.unit,
            self.controls.cursor_deg,
            self.view.highlight.as_deref(),
        );
        self.plot_hovered = out.hovered;
        self.bundle_plot = out.bundle_transform;
        out.regions
    }

    /// The 3D view `height` points tall with its caption below.
    fn view_body_ui(&mut self, ui: &mut egui::Ui, frame: &eframe::Frame, height: f32) {
        self.draw_view(ui, frame, height);
        let scale = crate::render::scene::arrow_scale(self.current.as_ref().map(|s| &*s.record));
        ui.small(format!(
            "drag: orbit · right-drag: pan · scroll: zoom · hover or click a bundle: its force; arrows: contact force, {scale:.2} mm/N"
        ));
    }
}

impl GenuApp {
    /// The frame's start: the software renderer's tessellation (once), the bench's frame,
    /// and a finished run's result (waited for a little in the frame that lets a control go).
    fn begin_frame(&mut self, ui: &mut egui::Ui, frame: &mut eframe::Frame) {
        if !self.feathering_checked {
            // a software rasterizer pays per triangle: without the anti-aliasing feather
            // strips a frame has far fewer
            self.feathering_checked = true;
            if frame.wgpu_render_state().is_some_and(|rs| {
                rs.adapter.get_info().device_type == eframe::wgpu::DeviceType::Cpu
            }) && !self.hide_timing
            {
                ui.ctx().tessellation_options_mut(|o| o.feathering = false);
            }
        }
        if let Some(b) = self.bench.as_mut() {
            b.begin_frame();
        }
        if self.current.is_some() && self.orbit_bench.as_mut().is_some_and(|o| o.frame(ui.ctx())) {
            self.view.camera.orbit(4.0, 0.0);
            self.view.moved_by_hand();
        }
        if let Backend::Thread(r) = &self.backend {
            // a control let go with its result still to come: its run goes on at full speed,
            // and this frame waits for it if it is nearly done (else it comes a frame later)
            let outcome = if self.let_go(
                ui.input(|i| i.pointer.any_down()),
                self.bench.as_ref().is_some_and(|b| b.drags()),
            ) {
                self.settled_sent = true;
                r.settle_and_wait(RELEASE_WAIT)
            } else {
                r.poll()
            };
            if let Some(o) = outcome {
                let newest = r.generation();
                self.receive(o, newest);
            }
        }
    }

    /// The status row's text: how far a long run has come (redrawn as it goes).
    fn status(&self, ui: &egui::Ui) -> String {
        match (&self.backend, self.waiting) {
            (_, false) => String::new(),
            (Backend::Thread(r), true) => {
                // a long run (the dynamic solver standing in takes up to seconds) says how far
                // it has come, and the status is redrawn as it goes
                let p = r.progress().filter(|p| p.elapsed > LONG_RUN);
                if p.is_some() {
                    ui.ctx()
                        .request_repaint_after(std::time::Duration::from_millis(100));
                }
                status_text(p)
            }
            (Backend::Inline, true) => status_text(None),
        }
    }

    /// Applies the controls' `command` and the bench's hand: a control changed in this frame
    /// has its run asked for now, before the plots are built, and a quick one waited for, so
    /// that this frame draws its result (`held`: a pointer is down). Returns whether the
    /// bench is dragging.
    fn apply(&mut self, ui: &egui::Ui, command: Option<Command>, held: bool) -> bool {
        // a control changed in this frame (by the user, or by the bench's hand): its run is
        // asked for now, before the plots are built, and a quick one waited for, so that this
        // frame draws its result
        let mut asked = false;
        if let Some(Command::Simulate(req)) = command {
            self.submit(req, !held);
            asked = true;
        }
        let mut bench_dragging = false;
        let shown = self.shown();
        if let Some(v) = self.bench.as_mut().and_then(|b| b.frame(ui.ctx(), shown)) {
            bench_dragging = true;
            if v != self.controls.levers.varus_deg {
                self.controls.levers.varus_deg = v;
                let req = self.controls.current_request();
                self.submit(req, false);
                asked = true;
            }
        }
        if asked && self.waiting {
            if let Backend::Thread(r) = &self.backend {
                if let Some(o) = r.wait_if_quick(LIVE_WAIT) {
                    let newest = r.generation();
                    // a run let go at full speed counts as settled
                    self.settled_sent |= self.receive(o, newest);
                }
            }
        }
        if bench_dragging {
            let shown = self.shown();
            if let Some(b) = self.bench.as_mut() {
                b.set_value_shown(shown);
            }
        }
        bench_dragging
    }
}

impl eframe::App for GenuApp {
    fn clear_color(&self, visuals: &egui::Visuals) -> [f32; 4] {
        visuals.panel_fill.to_normalized_gamma_f32()
    }

    fn ui(&mut self, ui: &mut egui::Ui, frame: &mut eframe::Frame) {
        self.begin_frame(ui, frame);
        let status = self.status(ui);
        let mut command = None;
        // In a window the clear colour is the panels' background, so they draw no fill of
        // their own (a full-window layer less for a software rasterizer); offscreen (inline)
        // the target is cleared transparent, so they do.
        let style = ui.style().clone();
        let (side, central) = if matches!(self.backend, Backend::Inline) {
            (
                egui::Frame::side_top_panel(&style),
                egui::Frame::central_panel(&style),
            )
        } else {
            (
                egui::Frame::side_top_panel(&style).fill(egui::Color32::TRANSPARENT),
                egui::Frame::central_panel(&style).fill(egui::Color32::TRANSPARENT),
            )
        };
        if self.only_view3d {
            egui::CentralPanel::default()
                .frame(egui::Frame::NONE.fill(ui.visuals().panel_fill))
                .show(ui, |ui| {
                    let height = ui.available_height();
                    self.draw_view(ui, frame, height);
                });
            return;
        }
        egui::Panel::top("tabs").frame(side).show(ui, |ui| {
            ui.horizontal(|ui| {
                ui.selectable_value(&mut self.tab, Tab::Balancing, "TKA ligament balancing")
                    .on_hover_text("Passive flexion of the app's model, live as the controls move");
                ui.selectable_value(
                    &mut self.tab,
                    Tab::Planning,
                    "Planning: proposal and uncertainty",
                )
                .on_hover_text(
                    "What to change (auto-balance) and how sure it is (Monte Carlo bands, tornado)",
                );
                ui.selectable_value(&mut self.tab, Tab::Squat, "Squat: MP vs UC insert")
                    .on_hover_text("The lower-limb squat of thesis §3.3 on both insert designs");
            });
        });
        if self.tab == Tab::Squat {
            self.squat
                .ui(ui, (side, central), self.controls.unit, self.hide_timing);
            return;
        }
        if self.tab == Tab::Planning {
            self.planning_ui(ui, (side, central), &status);
            return;
        }
        egui::Panel::left("controls")
            .resizable(false)
            .exact_size(340.0)
            .frame(side)
            .show(ui, |ui| {
                command = self.controls.ui(ui, &status);
                ui.separator();
                self.view_ui(ui, frame);
            });
        let held = ui.input(|i| i.pointer.any_down());
        let bench_dragging = self.apply(ui, command.take(), held);
        let configuration = self
            .current
            .as_ref()
            .map(|s| summary::configuration(&s.request))
            .unwrap_or_default();
        let regions = std::mem::take(&mut self.regions);
        let mut next_regions = Vec::new();
        egui::Panel::right("summary")
            .resizable(false)
            .exact_size(330.0)
            .frame(side)
            .show(ui, |ui| {
                summary::ui(
                    ui,
                    self.current.as_ref(),
                    self.baseline.as_ref(),
                    self.error.as_deref(),
                    self.controls.unit,
                    self.hide_timing,
                );
                ui.separator();
                self.export.ui(
                    ui,
                    self.current.as_ref(),
                    &self.source,
                    &regions,
                    &configuration,
                );
                ui.separator();
                if let Some(r) =
                    plots::top_view_ui(ui, self.current.as_ref(), self.controls.cursor_deg)
                {
                    next_regions.push(("insert_top", r));
                }
            });
        egui::CentralPanel::default().frame(central).show(ui, |ui| {
            if !self.large_view {
                next_regions.extend(self.plots_ui(ui));
                return;
            }
            // the view on the left 55 %, the plots stacked beside it
            let size = ui.available_size();
            let gap = ui.spacing().item_spacing.x;
            let view_w = ((size.x - gap) * 0.55).max(200.0);
            ui.horizontal_top(|ui| {
                ui.allocate_ui_with_layout(
                    egui::vec2(view_w, size.y),
                    egui::Layout::top_down(egui::Align::Min),
                    |ui| {
                        ui.set_width(view_w);
                        let height = (size.y - 30.0).max(120.0);
                        self.view_body_ui(ui, frame, height);
                    },
                );
                ui.allocate_ui_with_layout(
                    egui::vec2(ui.available_width(), size.y),
                    egui::Layout::top_down(egui::Align::Min),
                    |ui| {
                        next_regions.extend(self.plots_ui(ui));
                    },
                );
            });
        });
        if let Some(r) = self.view_rect {
            next_regions.push(("3d_view", r));
        }
        self.regions = next_regions;
        // the bundle highlighted in both: hovered in the view or a plot, else the one clicked
        // in the view (the view drew this frame's before the plots said theirs: the next
        // frame draws it)
        let highlight = self
            .view
            .hovered
            .clone()
            .or_else(|| self.plot_hovered.clone())
            .or_else(|| self.view.pinned.clone());
        if highlight != self.view.highlight {
            self.view.highlight = highlight;
            ui.ctx().request_repaint();
        }
        // let go in this frame (the bench's drag can end between the frame's start and here):
        // the run goes on at full speed
        if self.let_go(held, bench_dragging) {
            if let Backend::Thread(r) = &self.backend {
                r.settle();
                self.settled_sent = true;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::runner::{Phase, Progress};
    use genu_core::scenario::passive_flexion::Solver;

    /// The status row names the solver and the angle of a long run, and says only
    /// "simulating…" while neither is known.
    #[test]
    fn the_status_row_says_which_solver_is_at_which_angle() {
        let at = |solver, deg| {
            Some(Progress {
                phase: Some(Phase {
                    solver,
                    start_deg: 5.0,
                    step_deg: 1.0,
                }),
                driver_deg: deg,
                elapsed: std::time::Duration::from_secs(1),
            })
        };
        assert_eq!(
            status_text(at(Solver::QuasiStatic, Some(45.0))),
            "simulating… 45°"
        );
        assert_eq!(
            status_text(at(Solver::Dynamic, Some(64.4))),
            "quasi-static solver stalled; dynamic solver at 64°…"
        );
        assert_eq!(status_text(at(Solver::Dynamic, None)), "simulating…");
        assert_eq!(status_text(None), "simulating…");
    }
}
