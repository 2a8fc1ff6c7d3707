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
/// whether the view moves (drawn without multisampling).
type DrawnKey = (
    Camera,
    usize,
    usize,
    [u32; 2],
    (bool, bool, Option<String>, usize, bool),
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
}

impl Default for Viewport3d {
    fn default() -> Self {
        Viewport3d {
            camera: Camera::preset(ViewPreset::Sagittal, true),
            framing: Some(ViewPreset::Sagittal),
            fit_once: false,
            show_femoral: true,
            see_through_insert: false,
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
                let (tibia_model, flat) =
                    scene.frame(Some(rec), row, &view_dir, self.highlight.as_deref());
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
                };
                gpu.render(rs, scene, &view)
            }
        };
        let image = egui::Image::new(egui::load::SizedTexture::new(id, size_pt))
            .sense(egui::Sense::click_and_drag())
            .alt_text("3D view of the knee");
        let resp = ui.add(image);
        colour_bar(ui, resp.rect, unit);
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
    /// cursor, and the coarse meshes are drawn until the hand rests ([`MOVING_HOLD`]).
    pub fn moved_by_hand(&mut self) {
        self.framing = None;
        self.moved_at = Some(std::time::Instant::now());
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
    let c = view_proj * nalgebra::Vector4::new(p.x as f32, p.y as f32, p.z as f32, 1.0);
    if c.w <= 0.0 {
        return None;
    }
    let (x, y) = (c.x / c.w, c.y / c.w);
    Some(egui::pos2(
        rect.left() + (x + 1.0) / 2.0 * rect.width(),
        rect.top() + (1.0 - y) / 2.0 * rect.height(),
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

/// The bundles' colour bar in the view's top right corner: slack grey to red at the
/// calibration limit (50 N), labelled in `unit`.
fn colour_bar(ui: &egui::Ui, rect: egui::Rect, unit: crate::app::ForceUnit) {
    use crate::render::scene::tension_colour;
    let (w, h) = (10.0, (rect.height() * 0.3).clamp(40.0, 140.0));
    let bar = egui::Rect::from_min_size(
        egui::pos2(rect.right() - w - 44.0, rect.top() + 10.0),
        egui::vec2(w, h),
    );
    if !rect.contains_rect(bar.expand(2.0)) {
        return;
    }
    let painter = ui.painter_at(rect);
    let mut mesh = egui::Mesh::default();
    let steps = 8;
    for k in 0..=steps {
        let f = 50.0 * k as f64 / steps as f64;
        let c = tension_colour(f).map(|x| (x * 255.0).round() as u8);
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
    let top = format!("≥ {:.0} {}", 50.0 * unit.per_newton(), unit.symbol());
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
        format!("0 {}", unit.symbol()),
        font,
        text,
    );
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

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
