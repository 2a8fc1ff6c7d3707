//! The 3D view's camera: an orbit about a target point in the femur frame (mm), and the
//! sagittal and coronal presets.

use genu_core::mech::Pose;
use nalgebra::{Matrix4, Point3, Vector3};

/// Camera presets.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ViewPreset {
    /// From the lateral side (the sagittal plane).
    Sagittal,
    /// From the front (the coronal plane).
    Coronal,
}

impl ViewPreset {
    /// Parses `sagittal` / `coronal`.
    pub fn parse(s: &str) -> Option<ViewPreset> {
        match s {
            "sagittal" => Some(ViewPreset::Sagittal),
            "coronal" => Some(ViewPreset::Coronal),
            _ => None,
        }
    }
}

/// An orbit camera about a target point (mm, femur frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Azimuth about the femoral long axis (rad); 0 looks from medial (+z).
    pub yaw: f32,
    /// Elevation (rad).
    pub pitch: f32,
    /// Distance from the target (mm).
    pub distance: f32,
    /// The point looked at (mm).
    pub target: [f32; 3],
}

impl Camera {
    /// A preset view of the left knee: sagittal from lateral (−z), coronal from anterior (+x).
    pub fn preset(v: ViewPreset, left: bool) -> Camera {
        let lateral = if left { std::f32::consts::PI } else { 0.0 };
        let yaw = match v {
            ViewPreset::Sagittal => lateral,
            ViewPreset::Coronal => std::f32::consts::FRAC_PI_2,
        };
        Camera {
            yaw,
            pitch: 0.12,
            distance: 640.0,
            target: [0.0, -70.0, 0.0],
        }
    }

    fn eye_dir(&self) -> Vector3<f32> {
        Vector3::new(
            self.pitch.cos() * self.yaw.sin(),
            self.pitch.sin(),
            self.pitch.cos() * self.yaw.cos(),
        )
    }

    /// Orbits by a drag of (dx, dy) points.
    pub fn orbit(&mut self, dx: f32, dy: f32) {
        self.yaw -= dx * 0.01;
        self.pitch = (self.pitch + dy * 0.01).clamp(-1.5, 1.5);
    }

    /// Pans by a drag of (dx, dy) points.
    pub fn pan(&mut self, dx: f32, dy: f32) {
        let e = self.eye_dir();
        let right = Vector3::y().cross(&e).normalize();
        let up = e.cross(&right);
        let k = self.distance * 0.0015;
        let t = Vector3::from(self.target) - right * dx * k + up * dy * k;
        self.target = [t.x, t.y, t.z];
    }

    /// Zooms by a scroll of `dy` points (positive: closer).
    pub fn zoom(&mut self, dy: f32) {
        self.distance = (self.distance * (-dy * 0.002).exp()).clamp(60.0, 2000.0);
    }

    /// Pixels per millimetre at the target for a view `height_px` tall (the 30° field of view).
    pub fn pixels_per_mm(&self, height_px: u32) -> f64 {
        height_px as f64 / (2.0 * self.distance as f64 * 15f64.to_radians().tan())
    }

    /// The view-projection matrix (wgpu clip space, depth 0…1) and the view direction, both in
    /// the world, for a camera whose target and axes are in the femur frame `femur` (a model's
    /// world need not be its femur frame: one built from an OpenSim model has its origin at the
    /// hip).
    pub fn view_proj(&self, femur: &Pose, aspect: f32) -> (Matrix4<f32>, Vector3<f32>) {
        let r = femur.r.cast::<f32>();
        let o = (femur.p * 1e3).cast::<f32>();
        let target = Point3::from(r * Vector3::from(self.target) + o);
        let e = r * self.eye_dir();
        let eye = target + e * self.distance;
        let view = Matrix4::look_at_rh(&eye, &target, &(r * Vector3::y()));
        let proj = Matrix4::new_perspective(aspect, 30f32.to_radians(), 10.0, 5000.0);
        // OpenGL depth −1…1 → wgpu 0…1
        let gl_to_wgpu = Matrix4::new(
            1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.5, 0.5, 0.0, 0.0, 0.0, 1.0,
        );
        (gl_to_wgpu * proj * view, e)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use genu_core::math::Vec3;

    /// The camera's target and view presets are in the femur frame: a model whose world has
    /// the femur frame elsewhere (an OpenSim model's origin is at the hip) and turned shows its
    /// knee the same, and the ribbons face the same eye.
    #[test]
    fn the_camera_frames_the_femur_frame_wherever_the_world_puts_it() {
        let cam = Camera::preset(ViewPreset::Coronal, false);
        let (a, da) = cam.view_proj(&Pose::identity(), 1.5);
        let femur = Pose {
            r: genu_core::math::exp_so3(&Vec3::new(0.1, 0.3, -0.2)),
            p: Vec3::new(-0.006, -0.427, -0.001),
        };
        let (b, db) = cam.view_proj(&femur, 1.5);
        for q in [[0.0, 0.0, 0.0], [10.0, -70.0, 5.0], [-20.0, -200.0, 30.0]] {
            let local = Vec3::new(q[0], q[1], q[2]);
            let world = femur.apply(&(local * 1e-3)) * 1e3;
            let (pa, pb) = (
                a * nalgebra::Vector4::new(q[0] as f32, q[1] as f32, q[2] as f32, 1.0),
                b * nalgebra::Vector4::new(world.x as f32, world.y as f32, world.z as f32, 1.0),
            );
            let (sa, sb) = (pa.xyz() / pa.w, pb.xyz() / pb.w);
            assert!((sa - sb).norm() < 1e-4, "{q:?}: {sa:?} against {sb:?}");
        }
        let turned = femur.r.cast::<f32>() * da;
        assert!((turned - db).norm() < 1e-6);
    }
}
