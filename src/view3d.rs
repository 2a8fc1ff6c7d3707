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
    /// Whether the flexion animates.
    pub playing: bool,
    gpu: Option<Gpu>,
    /// What the texture shows (camera, cursor, result, size): an unchanged view is not drawn
    /// again (a software rasterizer pays for every frame).
    drawn: Option<(Camera, usize, usize, [u32; 2], bool)>,
    /// When the texture was last drawn.
    drawn_at: Option<std::time::Instant>,
    /// Draw a new result (and its configuration's scene) at most every 100 ms (in a window;
    /// offscreen renders draw each).
    pub throttle_results: bool,
    /// The last new result seen while throttled (its table's address): drawn from the frame
    /// after.
    seen_result: Option<usize>,
}

impl Default for Viewport3d {
    fn default() -> Self {
        Viewport3d {
            camera: Camera::preset(ViewPreset::Sagittal, true),
            framing: Some(ViewPreset::Sagittal),
            fit_once: false,
            show_femoral: true,
            playing: false,
            gpu: None,
            drawn: None,
            drawn_at: None,
            throttle_results: false,
            seen_result: None,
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
    /// `cursor_deg` (the plots' cursor); handles orbit (drag), pan (right or middle drag) and
    /// zoom (scroll). Returns the view's screen rectangle.
    pub fn ui(
        &mut self,
        ui: &mut egui::Ui,
        rs: Option<&egui_wgpu::RenderState>,
        scene: &std::sync::Arc<Scene>,
        rec: &Record,
        cursor_deg: f64,
        height: f32,
    ) -> Option<egui::Rect> {
        let Some(rs) = rs else {
            ui.label("The 3D view needs the wgpu renderer.");
            return None;
        };
        let gpu = self.gpu.get_or_insert_with(|| Gpu::new(rs));
        let row = rec
            .index("flexion_deg")
            .and_then(|i| {
                rec.rows
                    .iter()
                    .enumerate()
                    .filter_map(|(k, x)| x[i].map(|v| (k, (v - cursor_deg).abs())))
                    .min_by(|a, b| a.1.total_cmp(&b.1))
                    .map(|(k, _)| k)
            })
            .unwrap_or(0);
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
            self.show_femoral,
        );
        // A new result alone (same camera, row and size; its scene may be another
        // configuration's) is drawn at most every 100 ms: while a slider is dragged results
        // arrive every few tens of ms, and on a software rasterizer each redraw costs a frame's
        // worth of time. The last one is always drawn. And never in the frame that brings it:
        // that frame shows it in the plots, sooner by the redraw (8–30 ms on llvmpipe); the
        // view follows a frame later.
        let only_result = self.throttle_results
            && self.drawn.is_some_and(|d| {
                (d.0, d.1, d.3, d.4) == (key.0, key.1, key.3, key.4) && d.2 != key.2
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
        let id = match (gpu.drawn_texture(), self.drawn == Some(key) || throttled) {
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
                let (tibia_model, flat) = scene.frame(Some(rec), row, &view_dir);
                self.drawn = Some(key);
                // the coarse meshes while a millimetre is a pixel or so (the default views)
                let lod =
                    usize::from(self.camera.pixels_per_mm(size_px[1]) <= COARSE_MAX_PX_PER_MM);
                let view = View {
                    size: size_px,
                    view_proj,
                    view_dir,
                    tibia_model,
                    flat,
                    lod,
                    femoral: self.show_femoral,
                };
                gpu.render(rs, scene, &view)
            }
        };
        let image = egui::Image::new(egui::load::SizedTexture::new(id, size_pt))
            .sense(egui::Sense::click_and_drag())
            .alt_text("3D view of the knee");
        let resp = ui.add(image);
        // the user's own view: the preset's framing stops following the cursor
        if resp.dragged_by(egui::PointerButton::Primary) {
            let d = resp.drag_delta();
            self.camera.orbit(d.x, d.y);
            self.framing = None;
        } else if resp.dragged_by(egui::PointerButton::Secondary)
            || resp.dragged_by(egui::PointerButton::Middle)
        {
            let d = resp.drag_delta();
            self.camera.pan(d.x, d.y);
            self.framing = None;
        }
        if resp.hovered() {
            let scroll = ui.input(|i| i.smooth_scroll_delta.y);
            if scroll != 0.0 {
                self.camera.zoom(scroll);
                self.framing = None;
            }
        }
        Some(resp.rect)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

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
