//! The 3D viewport widget: the knee posed at the flexion cursor's angle, drawn by
//! [`crate::render`] into the viewport's own colour + depth texture, which egui shows as an
//! image — so it renders the same in a window, in `genu render` and in the offscreen tests
//! (whose targets have no depth buffer). Drag to orbit, right-drag to pan, scroll to zoom.

use crate::render::gpu::{Gpu, View};
use crate::render::lod::COARSE_MAX_PX_PER_MM;
use crate::render::{Camera, Scene, ViewPreset};
use eframe::egui_wgpu;
use genu_core::record::Record;

/// At most this often a new result alone is drawn in a window's 3D view.
const RESULT_INTERVAL: std::time::Duration = std::time::Duration::from_millis(100);

/// Whether a window's 3D view keeps its texture for a new result (`only_result`: nothing else
/// changed), and how long until it draws it: not in the frame that brings the result
/// (`fresh`; the next frame, [`Duration::ZERO`](std::time::Duration::ZERO)), nor sooner
/// than [`RESULT_INTERVAL`] after the last redraw (`since_drawn`). `None`: draw now.
fn hold_result(
    only_result: bool,
    fresh: bool,
    since_drawn: Option<std::time::Duration>,
) -> Option<std::time::Duration> {
    if !only_result {
        return None;
    }
    if fresh {
        return Some(std::time::Duration::ZERO);
    }
    since_drawn
        .map(|s| RESULT_INTERVAL.saturating_sub(s))
        .filter(|w| !w.is_zero())
}

/// What a drawn texture shows: the camera (a framing preset's own while it frames), the
/// cursor's bits, the result's address, the size (px), and whether the femoral parts are
/// drawn, whether the inserts are see-through, the highlighted bundle, the level of detail,
/// whether the view moves (drawn without multisampling), whether the inserts show the gap.
type DrawnKey = (
    Camera,
    usize,
    usize,
    [u32; 2],
    (bool, bool, Option<String>, usize, bool, bool),
);

/// The inserts' gap paint last made: for a scene, a result (its address) and a row.
type GapMemo = (
    std::sync::Arc<Scene>,
    usize,
    usize,
    std::sync::Arc<crate::render::scene::GapPaint>,
);

/// While the view is orbited, panned or zoomed, and this long after, it draws the coarse
/// meshes (a software rasterizer keeps its frame rate with a fraction of the triangles); then
/// it draws the level of detail its scale asks for.
const MOVING_HOLD: std::time::Duration = std::time::Duration::from_millis(200);

/// A see-through insert's opacity.
pub const SEE_THROUGH_OPACITY: f32 = 0.45;

/// The viewport's state in the app.
pub struct Viewport3d {
    /// Camera.
    pub camera: Camera,
    /// The preset whose framing follows the flexion cursor (the camera fitted to the joint at
    /// each drawn angle), until the view is orbited, panned or zoomed.
    pub framing: Option<ViewPreset>,
    /// Fit the camera to the joint once, at the next draw, keeping its direction.
    pub fit_once: bool,
    /// Whether the femoral parts are drawn (not in the axial view, which looks down on the
    /// insert).
    pub show_femoral: bool,
    /// Whether the inserts are drawn see-through ([`SEE_THROUGH_OPACITY`]), the femoral
    /// component and the contact tracks showing through them.
    pub see_through_insert: bool,
    /// Whether the inserts are painted by their gap to the femoral component
    /// ([`crate::render::gap`]), with the gap's colour bar.
    pub gap_on_insert: bool,
    /// Whether the flexion animates.
    pub playing: bool,
    gpu: Option<Gpu>,
    /// What the texture shows (camera, cursor, result, size): an unchanged view is not drawn
    /// again (a software rasterizer pays for every frame).
    drawn: Option<DrawnKey>,
    /// When the texture was last drawn.
    drawn_at: Option<std::time::Instant>,
    /// Draw a new result (and its configuration's scene) at most every 100 ms (in a window;
    /// offscreen renders draw each).
    pub throttle_results: bool,
    /// The last new result seen while throttled (its table's address): drawn from the frame
    /// after.
    seen_result: Option<usize>,
    /// The bundle drawn highlighted (thicker): the one hovered here or in the plots, or the
    /// one clicked here. The app sets it each frame.
    pub highlight: Option<String>,
    /// The bundle under the pointer in the view, as of this frame.
    pub hovered: Option<String>,
    /// The bundle clicked in the view, highlighted until a click elsewhere in it.
    pub pinned: Option<String>,
    /// The projection the texture was drawn with (for finding the bundle under the pointer).
    drawn_view_proj: Option<nalgebra::Matrix4<f32>>,
    /// When the user last orbited, panned or zoomed the view.
    moved_at: Option<std::time::Instant>,
    /// The gap paint of the row drawn last (made again only for another row or result).
    gap_memo: Option<GapMemo>,
}

impl Default for Viewport3d {
    fn default() -> Self {
        Viewport3d {
            camera: Camera::preset(ViewPreset::Sagittal, true),
            framing: Some(ViewPreset::Sagittal),
            fit_once: false,
            show_femoral: true,
            see_through_insert: false,
            gap_on_insert: true,
            playing: false,
            gpu: None,
            drawn: None,
            drawn_at: None,
            throttle_results: false,
            seen_result: None,
            highlight: None,
            hovered: None,
            pinned: None,
            drawn_view_proj: None,
            moved_at: None,
            gap_memo: None,
        }
    }
}

impl Viewport3d {
    /// Takes a preset: its direction, its framing following the cursor, and the femoral
    /// parts hidden in the axial view.
    pub fn set_preset(&mut self, v: ViewPreset, left: bool) {
        self.camera = Camera::preset(v, left);
        self.framing = Some(v);
        self.show_femoral = v != ViewPreset::Axial;
    }

    /// A viewport; `throttle` draws a new result at most every 100 ms, and not in the frame
    /// that brings it (for a window).
    pub fn throttled(throttle: bool) -> Viewport3d {
        Viewport3d {
            throttle_results: throttle,
            ..Default::default()
        }
    }

    /// Shows a configuration's scene posed at the result row whose flexion is nearest to
    /// `cursor_deg` (the plots' cursor), with the bundles' colour bar in `unit`; handles orbit
    /// (drag), pan (right or middle drag), zoom (scroll), hovering a bundle (its name and
    /// force at the cursor; [`hovered`](Self::hovered)) and clicking one
    /// ([`pinned`](Self::pinned)). Returns the view's screen rectangle.
    #[allow(clippy::too_many_arguments)]
    pub fn ui(
        &mut self,
        ui: &mut egui::Ui,
        rs: Option<&egui_wgpu::RenderState>,
        scene: &std::sync::Arc<Scene>,
        rec: &Record,
        cursor_deg: f64,
        height: f32,
        unit: crate::app::ForceUnit,
    ) -> Option<egui::Rect> {
        let Some(rs) = rs else {
            ui.label("The 3D view needs the wgpu renderer.");
            return None;
        };
        let gpu = self.gpu.get_or_insert_with(|| Gpu::new(rs));
        let row = row_at(rec, cursor_deg);
        let size_pt = egui::vec2(ui.available_width(), height);
        let ppp = ui.ctx().pixels_per_point();
        let size_px = [
            (size_pt.x * ppp).round().max(16.0) as u32,
            (size_pt.y * ppp).round().max(16.0) as u32,
        ];
        let aspect = size_px[0] as f32 / size_px[1] as f32;
        if self.fit_once {
            let points = scene.joint_points(Some(rec), row, self.show_femoral);
            self.camera.fit(&points, aspect);
            self.fit_once = false;
        }
        // the coarse meshes while a millimetre is a pixel or so (the default views), and while
        // the view moves under the user's hand or the flexion plays
        let moving = self.playing || self.moved_at.is_some_and(|t| t.elapsed() < MOVING_HOLD);
        if !moving {
            self.moved_at = None;
        }
        let lod =
            usize::from(moving || self.camera.pixels_per_mm(size_px[1]) <= COARSE_MAX_PX_PER_MM);
        // keyed by the cursor, not the row: a new result can put another row nearest to it
        // a preset's framing is refitted when the view is drawn: the view is keyed by the
        // preset, so that a new result alone is throttled as with a camera the user holds
        let key = (
            match self.framing {
                Some(v) => Camera::preset(v, true),
                None => self.camera,
            },
            cursor_deg.to_bits() as usize,
            rec as *const Record as usize,
            size_px,
            (
                self.show_femoral,
                self.see_through_insert,
                self.highlight.clone(),
                lod,
                moving,
                self.gap_on_insert,
            ),
        );
        // A new result alone (same camera, row and size; its scene may be another
        // configuration's) is drawn at most every 100 ms: while a slider is dragged results
        // arrive every few tens of ms, and on a software rasterizer each redraw costs a frame's
        // worth of time. The last one is always drawn. And never in the frame that brings it:
        // that frame shows it in the plots, sooner by the redraw (8–30 ms on llvmpipe); the
        // view follows a frame later.
        let only_result = self.throttle_results
            && self.drawn.as_ref().is_some_and(|d| {
                (d.0, d.1, d.3, &d.4) == (key.0, key.1, key.3, &key.4) && d.2 != key.2
            });
        let fresh = only_result && self.seen_result != Some(key.2);
        if only_result {
            self.seen_result = Some(key.2);
        }
        let held = hold_result(only_result, fresh, self.drawn_at.map(|t| t.elapsed()));
        if let Some(w) = held {
            ui.ctx().request_repaint_after(w);
        }
        let throttled = held.is_some();
        let id = match (
            gpu.drawn_texture(),
            self.drawn.as_ref() == Some(&key) || throttled,
        ) {
            (Some(id), true) => id,
            _ => {
                self.drawn_at = Some(std::time::Instant::now());
                if let Some(v) = self.framing {
                    if v == ViewPreset::Axial {
                        // down the tibia's axis at this angle
                        let (eye, up) = scene.axial_eye(Some(rec), row);
                        self.camera.look_from(eye, up);
                    }
                    let points = scene.joint_points(Some(rec), row, self.show_femoral);
                    self.camera.fit(&points, aspect);
                }
                let (view_proj, view_dir) = self
                    .camera
                    .view_proj(&scene.femur_frame, size_px[0] as f32 / size_px[1] as f32);
                let (tibia_model, flat) = scene.frame(
                    Some(rec),
                    row,
                    &view_dir,
                    self.highlight.as_deref(),
                    self.gap_on_insert,
                );
                let inserts = self
                    .gap_on_insert
                    .then(|| gap_paint(&mut self.gap_memo, scene, rec, row))
                    .flatten()
                    .map(|p| p.parts.clone());
                self.drawn = Some(key);
                self.drawn_view_proj = Some(view_proj);
                let view = View {
                    size: size_px,
                    view_proj,
                    view_dir,
                    tibia_model,
                    flat,
                    lod,
                    femoral: self.show_femoral,
                    insert_opacity: if self.see_through_insert {
                        SEE_THROUGH_OPACITY
                    } else {
                        1.0
                    },
                    // at rest, antialiased (a still image is drawn once); moving, not
                    antialias: !moving,
                    inserts,
                };
                gpu.render(rs, scene, &view)
            }
        };
        let image = egui::Image::new(egui::load::SizedTexture::new(id, size_pt))
            .sense(egui::Sense::click_and_drag())
            .alt_text("3D view of the knee");
        let resp = ui.add(image);
        let below = colour_bar(ui, resp.rect, unit);
        if let Some(g) = self.min_gaps() {
            gap_bar(ui, resp.rect, below, g);
        }
        arrow_legend(
            ui,
            resp.rect,
            self.camera.pixels_per_mm(size_px[1]) / ppp as f64,
            crate::render::scene::arrow_scale(Some(rec)),
            unit,
        );
        // the bundle under the pointer: its name and force at the cursor; a click pins it
        self.hovered = match resp.hover_pos() {
            Some(pos) if !resp.dragged() => {
                let paths = self.bundle_screen_paths(scene, rec, cursor_deg, resp.rect);
                let screen: Vec<Vec<egui::Pos2>> = paths.iter().map(|p| p.2.clone()).collect();
                nearest_path(&screen, pos, PICK_PT).map(|k| {
                    let (name, force, _) = &paths[k];
                    resp.clone().on_hover_text_at_pointer(format!(
                        "{name}: {:.1} {} at {:.0}° (click to keep it highlighted)",
                        force * unit.per_newton(),
                        unit.symbol(),
                        rec.index("flexion_deg")
                            .and_then(|i| rec.rows.get(row).and_then(|r| r[i]))
                            .unwrap_or(cursor_deg)
                    ));
                    name.clone()
                })
            }
            _ => None,
        };
        if let (None, Some(pos), false) = (&self.hovered, resp.hover_pos(), resp.dragged()) {
            if let Some((name, gap)) = self.gap_at(resp.rect, pos) {
                resp.clone().on_hover_text_at_pointer(gap_text(&name, gap));
            }
        }
        if resp.clicked() {
            self.pinned = self.hovered.clone();
        }
        // the user's own view: the preset's framing stops following the cursor
        let mut moved = false;
        if resp.dragged_by(egui::PointerButton::Primary) {
            let d = resp.drag_delta();
            self.camera.orbit(d.x, d.y);
            moved = true;
        } else if resp.dragged_by(egui::PointerButton::Secondary)
            || resp.dragged_by(egui::PointerButton::Middle)
        {
            let d = resp.drag_delta();
            self.camera.pan(d.x, d.y);
            moved = true;
        }
        if resp.hovered() {
            let scroll = ui.input(|i| i.smooth_scroll_delta.y);
            if scroll != 0.0 {
                self.camera.zoom(scroll);
                moved = true;
            }
        }
        if moved {
            self.moved_by_hand();
            // the fine meshes once the hand rests
            ui.ctx().request_repaint_after(MOVING_HOLD);
        }
        Some(resp.rect)
    }
}

impl Viewport3d {
    /// The user moved the view (orbit, pan, zoom): the preset's framing stops following the
    /// cursor, and the coarse meshes are drawn until the hand rests (200 ms after).
    pub fn moved_by_hand(&mut self) {
        self.framing = None;
        self.moved_at = Some(std::time::Instant::now());
    }

    /// The gap under `pos` in the view's last texture (`rect`, the view's): the insert vertex
    /// drawn within [`PICK_PT`] of it nearest the eye — its compartment and gap (mm; as
    /// [`GapPaint::min_gap_mm`](crate::render::scene::GapPaint::min_gap_mm)'s) — while the
    /// inserts show the gap and the femoral parts are hidden (drawn, the component covers the
    /// insert's top).
    pub fn gap_at(&self, rect: egui::Rect, pos: egui::Pos2) -> Option<(String, f64)> {
        let (_, _, gap, half) = self
            .gap_screen_points(rect)
            .into_iter()
            .filter(|p| p.0.distance(pos) <= PICK_PT)
            .min_by(|a, b| a.1.total_cmp(&b.1))?;
        let memo = self.gap_memo.as_ref()?;
        Some((memo.3.min_gap_mm[half].0.clone(), gap))
    }

    /// Every insert vertex of the gap paint drawn last, on the screen (`rect`, the view's):
    /// where it is drawn, how far from the eye (clip w), its gap (mm) and its compartment (an
    /// index into [`GapPaint::min_gap_mm`](crate::render::scene::GapPaint::min_gap_mm)); none
    /// while the femoral parts are drawn (they cover the insert's top) or without the paint.
    pub fn gap_screen_points(&self, rect: egui::Rect) -> Vec<(egui::Pos2, f32, f64, usize)> {
        let (Some(vp), Some(memo)) = (self.drawn_view_proj, &self.gap_memo) else {
            return Vec::new();
        };
        if self.show_femoral || !self.gap_on_insert {
            return Vec::new();
        }
        memo.3
            .points
            .iter()
            .filter_map(|(p, gap, half)| {
                project_with_depth(&vp, p, rect).map(|(at, w)| (at, w, *gap, *half))
            })
            .collect()
    }

    /// Each compartment's smallest gap at the row drawn last (mm; see
    /// [`GapPaint::min_gap_mm`](crate::render::scene::GapPaint::min_gap_mm)), while the
    /// inserts show the gap.
    pub fn min_gaps(&self) -> Option<&[(String, f64)]> {
        self.gap_memo
            .as_ref()
            .filter(|_| self.gap_on_insert)
            .map(|m| m.3.min_gap_mm.as_slice())
    }

    /// The level of detail the last texture was drawn with (0 the meshes, 1 the coarse ones).
    pub fn drawn_lod(&self) -> Option<usize> {
        self.drawn.as_ref().map(|d| d.4 .3)
    }

    /// Each bundle as drawn in the view's last texture at `cursor_deg`: its name, force (N)
    /// and path on the screen (`rect`, the view's); none before the first draw.
    pub fn bundle_screen_paths(
        &self,
        scene: &Scene,
        rec: &Record,
        cursor_deg: f64,
        rect: egui::Rect,
    ) -> Vec<(String, f64, Vec<egui::Pos2>)> {
        let Some(vp) = self.drawn_view_proj else {
            return Vec::new();
        };
        scene
            .bundle_paths(Some(rec), row_at(rec, cursor_deg))
            .into_iter()
            .map(|(name, force, pts)| {
                let screen = pts.iter().filter_map(|p| project(&vp, p, rect)).collect();
                (name, force, screen)
            })
            .collect()
    }
}

/// A gap's words: "in contact" inside the component, the gap in mm, or beyond the paint's
/// reach.
pub fn gap_text(compartment: &str, gap_mm: f64) -> String {
    use crate::render::gap::GAP_MAX_MM;
    if gap_mm < 0.0 {
        format!("{compartment}: in contact ({:.3} mm deep)", -gap_mm)
    } else if gap_mm.is_finite() {
        format!("{compartment}: gap {gap_mm:.2} mm")
    } else {
        format!("{compartment}: gap over {GAP_MAX_MM:.0} mm")
    }
}

/// The inserts painted by their gap at a row, made once per scene, result and row (`memo`:
/// the last one made).
fn gap_paint(
    memo: &mut Option<GapMemo>,
    scene: &std::sync::Arc<Scene>,
    rec: &Record,
    row: usize,
) -> Option<std::sync::Arc<crate::render::scene::GapPaint>> {
    let address = rec as *const Record as usize;
    if let Some((s, a, r, p)) = memo {
        if std::sync::Arc::ptr_eq(s, scene) && *a == address && *r == row {
            return Some(p.clone());
        }
    }
    // a scene without a component or insert has none (and the last one is forgotten)
    let Some(paint) = scene.gap_paint(Some(rec), row) else {
        *memo = None;
        return None;
    };
    let paint = std::sync::Arc::new(paint);
    *memo = Some((scene.clone(), address, row, paint.clone()));
    Some(paint)
}

/// The arrows' legend at `pt_per_n` (points an arrow is long per newton) in a unit of
/// `per_newton` units a newton: the first force of 1, 2, 5 × 10ⁿ of the unit (1…2000) whose
/// arrow is at least 40 points long, and that length; none where it would be longer than 100.
fn legend_force(pt_per_n: f64, per_newton: f64) -> Option<(f64, f32)> {
    if !(pt_per_n.is_finite() && pt_per_n > 0.0 && per_newton > 0.0) {
        return None;
    }
    let pt_per_unit = pt_per_n / per_newton;
    [
        1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0, 1000.0, 2000.0,
    ]
    .into_iter()
    .find(|f| f * pt_per_unit >= 40.0)
    .map(|f| (f, (f * pt_per_unit) as f32))
    .filter(|(_, len)| *len <= 100.0)
}

/// The result row whose flexion is nearest to `deg` (the first without flexions).
pub fn row_at(rec: &Record, deg: f64) -> usize {
    rec.index("flexion_deg")
        .and_then(|i| {
            rec.rows
                .iter()
                .enumerate()
                .filter_map(|(k, x)| x[i].map(|v| (k, (v - deg).abs())))
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .map(|(k, _)| k)
        })
        .unwrap_or(0)
}

/// A bundle is under the pointer within this distance of its drawn path (points).
pub const PICK_PT: f32 = 6.0;

/// Where a world point (mm) is drawn in the view's rectangle, if in front of the eye.
pub fn project(
    view_proj: &nalgebra::Matrix4<f32>,
    p: &genu_core::math::Vec3,
    rect: egui::Rect,
) -> Option<egui::Pos2> {
    project_with_depth(view_proj, p, rect).map(|(at, _)| at)
}

/// As [`project`], with the point's distance from the eye along the view (clip w).
fn project_with_depth(
    view_proj: &nalgebra::Matrix4<f32>,
    p: &genu_core::math::Vec3,
    rect: egui::Rect,
) -> Option<(egui::Pos2, f32)> {
    let c = view_proj * nalgebra::Vector4::new(p.x as f32, p.y as f32, p.z as f32, 1.0);
    if c.w <= 0.0 {
        return None;
    }
    let (x, y) = (c.x / c.w, c.y / c.w);
    Some((
        egui::pos2(
            rect.left() + (x + 1.0) / 2.0 * rect.width(),
            rect.top() + (1.0 - y) / 2.0 * rect.height(),
        ),
        c.w,
    ))
}

/// The path (a polyline on the screen) nearest to `pos`, if within `max` of it.
pub fn nearest_path(paths: &[Vec<egui::Pos2>], pos: egui::Pos2, max: f32) -> Option<usize> {
    let seg = |a: egui::Pos2, b: egui::Pos2| {
        let ab = b - a;
        let t = if ab.length_sq() > 0.0 {
            ((pos - a).dot(ab) / ab.length_sq()).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (a + ab * t).distance(pos)
    };
    paths
        .iter()
        .enumerate()
        .filter_map(|(k, p)| {
            let d = p
                .windows(2)
                .map(|w| seg(w[0], w[1]))
                .fold(f32::INFINITY, f32::min);
            (d <= max).then_some((k, d))
        })
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(k, _)| k)
}

/// A vertical colour bar in `rect` from `colour(0)` at the bottom to `colour(1)` at the top,
/// labelled `bottom` and `top` on its right and `title` above it.
fn bar(
    ui: &egui::Ui,
    rect: egui::Rect,
    bar: egui::Rect,
    colour: impl Fn(f64) -> [f32; 3],
    labels: [&str; 3],
) {
    let painter = ui.painter_at(rect);
    let mut mesh = egui::Mesh::default();
    let steps = 16;
    for k in 0..=steps {
        let c = colour(k as f64 / steps as f64).map(|x| (x * 255.0).round() as u8);
        let y = bar.bottom() - bar.height() * k as f32 / steps as f32;
        let colour = egui::Color32::from_rgb(c[0], c[1], c[2]);
        mesh.colored_vertex(egui::pos2(bar.left(), y), colour);
        mesh.colored_vertex(egui::pos2(bar.right(), y), colour);
        if k > 0 {
            let i = 2 * k as u32;
            mesh.add_triangle(i - 2, i - 1, i + 1);
            mesh.add_triangle(i - 2, i + 1, i);
        }
    }
    painter.add(mesh);
    let stroke = egui::Stroke::new(1.0, egui::Color32::from_gray(90));
    painter.rect_stroke(bar, 0.0, stroke, egui::StrokeKind::Outside);
    let font = egui::FontId::proportional(11.0);
    let text = egui::Color32::from_gray(40);
    let [title, top, bottom] = labels;
    painter.text(
        bar.center_top() - egui::vec2(0.0, 3.0),
        egui::Align2::CENTER_BOTTOM,
        title,
        font.clone(),
        text,
    );
    painter.text(
        bar.right_top() + egui::vec2(4.0, 0.0),
        egui::Align2::LEFT_TOP,
        top,
        font.clone(),
        text,
    );
    painter.text(
        bar.right_bottom() + egui::vec2(4.0, 0.0),
        egui::Align2::LEFT_BOTTOM,
        bottom,
        font,
        text,
    );
}

/// The colour bars' width and their distance from the view's right edge (points).
const BAR_W: f32 = 10.0;
/// See [`BAR_W`].
const BAR_RIGHT: f32 = 52.0;

/// The bundles' colour bar in the view's top right corner: slack grey to red at the
/// calibration limit (50 N), labelled in `unit`. Returns the bar's bottom (none where the
/// view has no room for it).
fn colour_bar(ui: &egui::Ui, rect: egui::Rect, unit: crate::app::ForceUnit) -> Option<f32> {
    use crate::render::scene::tension_colour;
    let h = (rect.height() * 0.2).clamp(24.0, 120.0);
    let b = egui::Rect::from_min_size(
        egui::pos2(rect.right() - BAR_W - BAR_RIGHT, rect.top() + 24.0),
        egui::vec2(BAR_W, h),
    );
    if !rect.contains_rect(b.expand(2.0)) {
        return None;
    }
    let top = format!("≥ {:.0} {}", 50.0 * unit.per_newton(), unit.symbol());
    let bottom = format!("0 {}", unit.symbol());
    bar(
        ui,
        rect,
        b,
        |t| tension_colour(50.0 * t),
        ["bundles", &top, &bottom],
    );
    Some(b.bottom())
}

/// The gap's colour bar below the bundles' (`below`: that bar's bottom): just clear at the
/// bottom to the insert's colour at [`GAP_MAX_MM`](crate::render::gap::GAP_MAX_MM), the
/// contact's colour in a swatch under it, and each
/// compartment's closest gap (`min_gaps`, mm) in the view's bottom right corner; neither
/// where the view has no room for both.
fn gap_bar(ui: &egui::Ui, rect: egui::Rect, below: Option<f32>, min_gaps: &[(String, f64)]) {
    use crate::render::gap::{gap_colour, CONTACT_RGB, GAP_MAX_MM};
    let Some(below) = below else { return };
    let h = (rect.height() * 0.15).clamp(24.0, 100.0);
    let b = egui::Rect::from_min_size(
        egui::pos2(rect.right() - BAR_W - BAR_RIGHT, below + 26.0),
        egui::vec2(BAR_W, h),
    );
    // the closest gaps in the bottom right corner, a line each
    let lines = min_gaps.len() as f32;
    let swatch = egui::Rect::from_min_size(
        b.left_bottom() + egui::vec2(0.0, 6.0),
        egui::vec2(BAR_W, BAR_W),
    );
    if !rect.contains_rect(b.expand(2.0)) || swatch.bottom() + 8.0 > rect.bottom() - 14.0 * lines {
        return;
    }
    let top = format!("≥ {GAP_MAX_MM:.0} mm");
    bar(
        ui,
        rect,
        b,
        |t| gap_colour(GAP_MAX_MM * t),
        ["gap", &top, "0 mm"],
    );
    let painter = ui.painter_at(rect);
    let c = CONTACT_RGB.map(|x| (x * 255.0).round() as u8);
    painter.rect_filled(swatch, 0.0, egui::Color32::from_rgb(c[0], c[1], c[2]));
    painter.rect_stroke(
        swatch,
        0.0,
        egui::Stroke::new(1.0, egui::Color32::from_gray(90)),
        egui::StrokeKind::Outside,
    );
    painter.text(
        swatch.right_center() + egui::vec2(4.0, 0.0),
        egui::Align2::LEFT_CENTER,
        "contact",
        egui::FontId::proportional(11.0),
        egui::Color32::from_gray(40),
    );
    for (k, (name, d)) in min_gaps.iter().enumerate() {
        let value = if *d < 0.0 {
            "in contact".to_string()
        } else if d.is_finite() {
            format!("{d:.2} mm")
        } else {
            format!("> {GAP_MAX_MM:.0} mm")
        };
        painter.text(
            egui::pos2(
                rect.right() - 6.0,
                rect.bottom() - 6.0 - 14.0 * (lines - 1.0 - k as f32),
            ),
            egui::Align2::RIGHT_BOTTOM,
            format!("{name}: {value}"),
            egui::FontId::proportional(11.0),
            egui::Color32::from_gray(40),
        );
    }
}

/// The contact arrows' scale legend in the view's bottom left corner: a bar as long as an
/// arrow of a round force drawn at the camera's target (`pt_per_mm` there, the arrows'
/// `mm_per_n`), between 40 and 100 points long where the view allows, labelled in `unit`.
fn arrow_legend(
    ui: &egui::Ui,
    rect: egui::Rect,
    pt_per_mm: f64,
    mm_per_n: f64,
    unit: crate::app::ForceUnit,
) {
    let Some((force, len)) = legend_force(pt_per_mm * mm_per_n, unit.per_newton()) else {
        return;
    };
    let start = rect.left_bottom() + egui::vec2(12.0, -14.0);
    if !rect.contains(start + egui::vec2(len + 90.0, -10.0)) {
        return;
    }
    let painter = ui.painter_at(rect);
    let stroke = egui::Stroke::new(2.0, egui::Color32::from_gray(60));
    let end = start + egui::vec2(len, 0.0);
    painter.line_segment([start, end], stroke);
    for x in [start, end] {
        painter.line_segment([x - egui::vec2(0.0, 4.0), x + egui::vec2(0.0, 4.0)], stroke);
    }
    painter.text(
        end + egui::vec2(6.0, 0.0),
        egui::Align2::LEFT_CENTER,
        format!("{force:.0} {} contact force", unit.symbol()),
        egui::FontId::proportional(11.0),
        egui::Color32::from_gray(40),
    );
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    /// The legend's bar is as long as an arrow of its force drawn at the camera's target: 40
    /// to 100 points; a round force in the unit shown.
    #[test]
    fn the_arrow_legend_is_as_long_as_its_arrow() {
        // 1 pt/N: 50 N is the first round force of 40 pt or more
        assert_eq!(legend_force(1.0, 1.0), Some((50.0, 50.0)));
        // in lbf (4.448 N): 10 lbf, 44.5 pt
        let (f, len) = legend_force(1.0, 0.224_809).unwrap();
        assert_eq!(f, 10.0);
        assert!((len - 44.482).abs() < 0.01, "{len}");
        // no round force fits: none
        assert_eq!(legend_force(0.01, 1.0), None);
        assert_eq!(legend_force(f64::NAN, 1.0), None);
        // the camera's scale at its target is the projection's: a segment across the view
        // at the target of 10 mm spans 10 × pixels_per_mm pixels
        use crate::render::{Camera, ViewPreset};
        for v in ViewPreset::ALL {
            let cam = Camera::preset(v, true);
            let (vp, dir) = cam.view_proj(&genu_core::mech::Pose::identity(), 1.5);
            let across = dir
                .cross(&nalgebra::Vector3::y())
                .try_normalize(1e-6)
                .unwrap_or_else(nalgebra::Vector3::x);
            let t = nalgebra::Vector3::from(cam.target);
            let rect = egui::Rect::from_min_size(egui::Pos2::ZERO, egui::vec2(900.0, 600.0));
            let at = |p: nalgebra::Vector3<f32>| {
                project(
                    &vp,
                    &genu_core::math::Vec3::new(p.x as f64, p.y as f64, p.z as f64),
                    rect,
                )
                .unwrap()
            };
            let px = at(t).distance(at(t + across * 10.0));
            let want = 10.0 * cam.pixels_per_mm(600) as f32;
            assert!(
                (px - want).abs() < 0.01 * want,
                "{}: {px} against {want}",
                v.name()
            );
        }
    }

    /// The nearest path within reach, by its segments (not its points): none beyond reach.
    #[test]
    fn the_bundle_under_the_pointer_is_the_nearest_path_within_reach() {
        let p = |x: f32, y: f32| egui::pos2(x, y);
        let paths = vec![
            vec![p(0.0, 0.0), p(100.0, 0.0)],
            vec![p(0.0, 10.0), p(100.0, 10.0)],
        ];
        assert_eq!(nearest_path(&paths, p(50.0, 3.0), 6.0), Some(0));
        assert_eq!(nearest_path(&paths, p(50.0, 7.0), 6.0), Some(1));
        assert_eq!(nearest_path(&paths, p(50.0, 30.0), 6.0), None);
        assert_eq!(nearest_path(&paths, p(105.0, 0.0), 6.0), Some(0));
        assert_eq!(nearest_path(&paths, p(107.0, 0.0), 6.0), None);
        assert_eq!(nearest_path(&[], p(0.0, 0.0), 6.0), None);
    }

    /// In a window a new result is never drawn in the frame that brings it (the plots show it
    /// there first), then at most every 100 ms; anything else that changed the view (camera,
    /// cursor, size: `only_result` false) draws at once.
    #[test]
    fn a_new_result_waits_a_frame_then_the_interval() {
        let ms = Duration::from_millis;
        // the frame bringing it: the next frame, even long after the last redraw
        assert_eq!(hold_result(true, true, Some(ms(500))), Some(Duration::ZERO));
        assert_eq!(hold_result(true, true, None), Some(Duration::ZERO));
        // the frames after: the rest of the interval, then drawn
        assert_eq!(hold_result(true, false, Some(ms(30))), Some(ms(70)));
        assert_eq!(hold_result(true, false, Some(ms(100))), None);
        assert_eq!(hold_result(true, false, None), None);
        // the camera moved (or nothing is throttled): drawn now
        assert_eq!(hold_result(false, true, Some(ms(5))), None);
        assert_eq!(hold_result(false, false, Some(ms(5))), None);
    }
}
