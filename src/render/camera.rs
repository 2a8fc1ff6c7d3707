//! The 3D view's camera: an orbit about a target point in the femur frame (mm), the
//! sagittal, coronal and axial presets, and the fit that frames a set of points.

use genu_core::mech::Pose;
use nalgebra::{Matrix4, Point3, Vector3};

/// Camera presets.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ViewPreset {
    /// From the lateral side (the sagittal plane).
    Sagittal,
    /// From the front (the coronal plane).
    Coronal,
    /// From proximal, down on the insert (the transverse plane; the femoral parts hidden).
    Axial,
}

impl ViewPreset {
    /// Every preset, in the order the app offers them.
    pub const ALL: [ViewPreset; 3] = [ViewPreset::Sagittal, ViewPreset::Coronal, ViewPreset::Axial];

    /// Parses `sagittal` / `coronal` / `axial`.
    pub fn parse(s: &str) -> Option<ViewPreset> {
        match s {
            "sagittal" => Some(ViewPreset::Sagittal),
            "coronal" => Some(ViewPreset::Coronal),
            "axial" => Some(ViewPreset::Axial),
            _ => None,
        }
    }

    /// The preset's name.
    pub fn name(self) -> &'static str {
        match self {
            ViewPreset::Sagittal => "sagittal",
            ViewPreset::Coronal => "coronal",
            ViewPreset::Axial => "axial",
        }
    }
}

/// The fraction of the view's half-width and half-height a fit leaves free at each side.
pub const FIT_MARGIN: f32 = 0.08;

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
    /// The direction shown up (femur frame): the femur's long axis but in the axial view,
    /// which shows the tibia's anterior up.
    pub up: [f32; 3],
}

impl Camera {
    /// A preset view of the left knee: sagittal from lateral (−z), coronal from anterior (+x),
    /// axial from proximal with anterior up, slightly anterior of the long axis (the view's
    /// up is the femur's); unfitted (see [`Camera::fit`]).
    pub fn preset(v: ViewPreset, left: bool) -> Camera {
        let lateral = if left { std::f32::consts::PI } else { 0.0 };
        let (yaw, pitch) = match v {
            ViewPreset::Sagittal => (lateral, 0.12),
            ViewPreset::Coronal => (std::f32::consts::FRAC_PI_2, 0.12),
            ViewPreset::Axial => (-std::f32::consts::FRAC_PI_2, 1.5),
        };
        Camera {
            yaw,
            pitch,
            distance: 640.0,
            target: [0.0, -70.0, 0.0],
            up: [0.0, 1.0, 0.0],
        }
    }

    /// Looks along `-eye` (`eye`: the direction from the target to the eye, femur frame)
    /// with `up` shown up: its azimuth and elevation, the elevation within the orbit's
    /// ±1.5 rad.
    pub fn look_from(&mut self, eye: [f32; 3], up: [f32; 3]) {
        self.up = up;
        let e = Vector3::from(eye);
        let Some(e) = e.try_normalize(1e-9) else {
            return;
        };
        self.pitch = e.y.clamp(-1.0, 1.0).asin().clamp(-1.5, 1.5);
        self.yaw = e.x.atan2(e.z);
    }

    /// Moves the target and the distance, keeping the direction, so that every point (mm,
    /// femur frame) projects inside a view of aspect `aspect` (width / height) with
    /// [`FIT_MARGIN`] to spare at each side, centred; the distance stays within the zoom's
    /// range (60–2000 mm). No points: unchanged.
    pub fn fit(&mut self, points: &[[f32; 3]], aspect: f32) {
        if points.is_empty() {
            return;
        }
        let (e, right, up) = self.axes();
        let tan_v = 15f32.to_radians().tan() * (1.0 - FIT_MARGIN);
        let tan_h = tan_v * aspect;
        let mut lo = Vector3::repeat(f32::INFINITY);
        let mut hi = Vector3::repeat(f32::NEG_INFINITY);
        for p in points {
            let v = Vector3::from(*p);
            lo = lo.inf(&v);
            hi = hi.sup(&v);
        }
        // the distance that holds every point for a target
        let needed = |target: &Vector3<f32>| {
            points
                .iter()
                .map(|p| {
                    let q = Vector3::from(*p) - target;
                    let (x, y, z) = (q.dot(&right), q.dot(&up), q.dot(&e));
                    z + (x.abs() / tan_h).max(y.abs() / tan_v)
                })
                .fold(0.0, f32::max)
                .clamp(60.0, 2000.0)
        };
        // then the target moved to the middle of the points' projected extent; a few rounds
        // settle both
        let mut target = (lo + hi) / 2.0;
        for _ in 0..4 {
            let distance = needed(&target);
            let (mut u0, mut u1, mut v0, mut v1) = (f32::MAX, f32::MIN, f32::MAX, f32::MIN);
            for p in points {
                let q = Vector3::from(*p) - target;
                let (x, y, z) = (q.dot(&right), q.dot(&up), q.dot(&e));
                let w = distance - z;
                u0 = u0.min(x / w);
                u1 = u1.max(x / w);
                v0 = v0.min(y / w);
                v1 = v1.max(y / w);
            }
            target += (right * (u0 + u1) / 2.0 + up * (v0 + v1) / 2.0) * distance;
        }
        let distance = needed(&target);
        self.target = [target.x, target.y, target.z];
        self.distance = distance;
    }

    fn eye_dir(&self) -> Vector3<f32> {
        Vector3::new(
            self.pitch.cos() * self.yaw.sin(),
            self.pitch.sin(),
            self.pitch.cos() * self.yaw.cos(),
        )
    }

    /// The view's right and up directions (femur frame), from `up` made normal to the eye.
    fn axes(&self) -> (Vector3<f32>, Vector3<f32>, Vector3<f32>) {
        let e = self.eye_dir();
        let right = Vector3::from(self.up)
            .cross(&e)
            .try_normalize(1e-6)
            .unwrap_or_else(|| Vector3::y().cross(&e).normalize());
        (e, right, e.cross(&right))
    }

    /// Orbits by a drag of (dx, dy) points (about the femur's long axis, which becomes up
    /// again).
    pub fn orbit(&mut self, dx: f32, dy: f32) {
        self.up = [0.0, 1.0, 0.0];
        self.yaw -= dx * 0.01;
        self.pitch = (self.pitch + dy * 0.01).clamp(-1.5, 1.5);
    }

    /// Pans by a drag of (dx, dy) points.
    pub fn pan(&mut self, dx: f32, dy: f32) {
        let (_, right, up) = self.axes();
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
        let (_, _, up) = self.axes();
        let view = Matrix4::look_at_rh(&eye, &target, &(r * up));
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
