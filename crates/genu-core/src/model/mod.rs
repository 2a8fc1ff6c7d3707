//! Model files: [`spec`] (serde types) → validation (errors with `file:line:col: field:`) →
//! a built [`Model`]: the [`System`], its initial state, and the map from the file's bodies
//! (parts) to the welded rigid bodies.
//!
//! Units are the file's (mm, deg, N, s, kg, MPa) and become SI here, once (see [`crate::units`]).

pub mod spec;

use crate::error::{Error, Result};
use crate::force::bushing::Bushing;
use crate::force::contact_analytic::AnalyticHertz;
use crate::force::contact_ef::{foundation_modulus, FoundationContact};
use crate::force::contact_hertz::{HertzContact, HertzParams};
use crate::force::friction::Friction;
use crate::force::gravity::Gravity;
use crate::force::ligament::{zero_load_length, Ligament};
use crate::force::{Attachment, EvalContext, ForceElement};
use crate::geometry::height_grid::HeightGrid;
use crate::geometry::implant::{femur_bone, tibia_bone, ImplantParams, Side};
use crate::geometry::implant_surface::{CondyleSurface, InsertSurface};
use crate::geometry::mesh::{EdgeTable, MeshUnit, TriMesh};
use crate::geometry::primitives::ellipsoid_mesh;
use crate::geometry::query::MeshSdf;
use crate::geometry::search::SampleSearch;
use crate::geometry::target::Target;
use crate::math::{exp_so3, Mat3, Vec3};
use crate::mech::body::PrescribedFn;
use crate::mech::joint::{perpendiculars, Constraint, Planar, Prismatic, Revolute, Spherical};
use crate::mech::{Body, BodyState, EvalOptions, Motion, Pose, System, Workspace};
use crate::units;
use spec::*;
use std::collections::HashMap;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use toml::Spanned;

/// A body of the file after welding: which rigid body it is part of, and where.
#[derive(Debug, Clone)]
pub struct Part {
    /// Name in the file.
    pub name: String,
    /// Index of the rigid body in the system.
    pub body: usize,
    /// Part frame → rigid body's COM frame.
    pub in_body: Pose,
    /// Geometry in the part's frame (m), if any.
    pub mesh: Option<Arc<TriMesh>>,
    /// Whether the geometry is a real shape to show (a `mesh`), not an `ellipsoid_mm` stand-in
    /// for mass.
    pub shown: bool,
}

/// A prescribed joint angle as a function of time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Drive {
    /// Angle at the start (rad) — the assembly pose.
    pub from: f64,
    /// Angle at the end (rad).
    pub to: f64,
    /// Start time (s).
    pub t0: f64,
    /// End time (s).
    pub t1: f64,
}

impl Drive {
    /// Quintic 10s³ − 15s⁴ + 6s⁵ from `from` to `to` over [t0, t1] ([`crate::control::trajectory::Quintic`]):
    /// (angle, rate).
    pub fn at(&self, t: f64) -> (f64, f64) {
        let (angle, rate, _) = crate::control::trajectory::Quintic {
            from: self.from,
            to: self.to,
            t0: self.t0,
            t1: self.t1,
        }
        .at(t);
        (angle, rate)
    }

    /// The time at which the drive reaches `angle` (rad), by bisection on the monotone
    /// profile.
    pub fn time_of(&self, angle: f64) -> f64 {
        let (mut lo, mut hi) = (self.t0, self.t1);
        let up = self.to >= self.from;
        for _ in 0..80 {
            let mid = 0.5 * (lo + hi);
            if (self.at(mid).0 < angle) == up {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    }
}

/// A driven revolute joint to the ground.
#[derive(Debug, Clone)]
pub struct DrivenJoint {
    /// Joint name.
    pub name: String,
    /// Driven rigid body.
    pub body: usize,
    /// Joint centre (m, world).
    pub origin: Vec3,
    /// Axis (unit, world).
    pub axis: Vec3,
    /// Its drive.
    pub drive: Drive,
    /// The body's pose at assembly.
    pub assembly: Pose,
}

impl DrivenJoint {
    /// The driven body's state when the joint angle is `angle` (rad) turning at `rate` (rad/s).
    pub fn state_at_angle(&self, angle: f64, rate: f64) -> BodyState {
        let rot = exp_so3(&(self.axis * (angle - self.drive.from)));
        let p = self.origin + rot * (self.assembly.p - self.origin);
        let w = self.axis * rate;
        BodyState {
            pose: Pose {
                r: rot * self.assembly.r,
                p,
            },
            v: w.cross(&(p - self.origin)),
            w,
        }
    }
}

/// An implant variation from the model's baseline, in the clinical convention: positive
/// `varus_deg` = varus tray (its medial side lower), positive `slope_deg` = more posterior
/// slope, positive `thickness_mm` = thicker insert.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct Variation {
    /// Varus (+) / valgus (−) tilt of the tibial component (deg).
    pub varus_deg: f64,
    /// Posterior (+) / anterior (−) slope (deg).
    pub slope_deg: f64,
    /// Insert thickness change (mm).
    pub thickness_mm: f64,
}

impl Variation {
    /// Largest tilt accepted (deg).
    pub const MAX_TILT_DEG: f64 = 6.0;
    /// Largest thickness change accepted (mm).
    pub const MAX_THICKNESS_MM: f64 = 3.0;

    /// Refuses values outside ±6° / ±3 mm (and non-finite ones).
    pub fn validate(&self) -> Result<()> {
        for (name, v, max, unit) in [
            ("varus_deg", self.varus_deg, Self::MAX_TILT_DEG, "°"),
            ("slope_deg", self.slope_deg, Self::MAX_TILT_DEG, "°"),
            (
                "thickness_mm",
                self.thickness_mm,
                Self::MAX_THICKNESS_MM,
                " mm",
            ),
        ] {
            if !v.is_finite() || v.abs() > max {
                return Err(Error::InvalidParameter {
                    name: name.into(),
                    message: format!(
                        "{v}{unit} is outside the supported range −{max}{unit} … +{max}{unit}"
                    ),
                });
            }
        }
        Ok(())
    }

    /// Whether this is the baseline.
    pub fn is_neutral(&self) -> bool {
        self.varus_deg == 0.0 && self.slope_deg == 0.0 && self.thickness_mm == 0.0
    }
}

/// A loaded, validated, built model.
pub struct Model {
    /// Name.
    pub name: String,
    /// Where it came from (file path or `<built-in …>`).
    pub source: String,
    /// FNV-1a hash of the file's text.
    pub source_hash: u64,
    /// `left` or `right`.
    pub side: String,
    /// The system.
    pub system: System,
    /// Rigid-body states at assembly.
    pub assembly: Vec<BodyState>,
    /// The file's bodies.
    pub parts: Vec<Part>,
    /// Driven joints.
    pub drives: Vec<DrivenJoint>,
    /// Rigid body with the femoral frame, and that frame in its COM frame.
    pub femur_frame: (usize, Pose),
    /// Rigid body with the tibial frame, and that frame in its COM frame.
    pub tibia_frame: (usize, Pose),
    /// The scenario settings.
    pub scenario: Option<ScenarioSpec>,
    /// The implant variation applied.
    pub variation: Variation,
    /// Tray normal (world, at assembly) if the file has an `[implant]` section.
    pub tray_normal: Option<Vec3>,
    /// The file's text (for writing a tuned copy).
    pub text: String,
    /// Name of the tray body (for the touch-down assembly).
    pub implant_tray: String,
    /// Per ligament: its name and the byte range of the file line that sets its zero-load
    /// length (`zero_load_length_mm` or `reference_strain`), for writing a tuned copy.
    pub l0_lines: Vec<(String, Range<usize>)>,
}

impl Model {
    /// The model file's text with every ligament's zero-load length set explicitly
    /// (`zero_load_length_mm = …`, 6 decimals) from this model's current values.
    pub fn text_with_zero_load_lengths(&self, comment: &str) -> String {
        let mut out = String::new();
        let mut last = 0;
        for (name, range) in &self.l0_lines {
            let Some(i) = self.system.force_index(name) else {
                continue;
            };
            let Some(l0) = self.system.forces[i].zero_load_length() else {
                continue;
            };
            out.push_str(&self.text[last..range.start]);
            out.push_str(&format!(
                "zero_load_length_mm = {:.6}   # {comment}",
                l0 * 1e3
            ));
            last = range.end;
        }
        out.push_str(&self.text[last..]);
        out
    }
}

impl Model {
    /// Loads a model file.
    pub fn load(path: &Path) -> Result<Model> {
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Self::from_str(&text, &path.display().to_string(), &base)
    }

    /// Loads a model from text; `name` is used in errors, `base` resolves mesh paths.
    pub fn from_str(text: &str, name: &str, base: &Path) -> Result<Model> {
        Self::from_str_with(text, name, base, &Variation::default())
    }

    /// Loads a model with an implant variation applied (needs the file's `[implant]` section
    /// unless the variation is neutral).
    pub fn from_str_with(
        text: &str,
        name: &str,
        base: &Path,
        variation: &Variation,
    ) -> Result<Model> {
        variation.validate()?;
        let ctx = Ctx {
            file: name,
            text,
            base,
        };
        // parsed once per text (a sweep builds every configuration from the same one)
        let spec = cache::spec(text, || {
            let de = toml::Deserializer::parse(text).map_err(|e| ctx.toml_error(&e, ""))?;
            serde_path_to_error::deserialize(de).map_err(|e| {
                let path = e
                    .path()
                    .to_string()
                    .replace(".$__serde_spanned_private_value", "");
                ctx.toml_error(e.inner(), &path)
            })
        })?;
        let mut model = build(&ctx, spec, variation)?;
        model.touch_down();
        Ok(model)
    }

    /// Moves the body carrying the sampled contact surfaces along the tray normal until the
    /// closest sample just touches (zero penetration, zero gap): the assembly for any implant
    /// variation. A no-op without an `[implant]` section.
    pub fn touch_down(&mut self) {
        let Some(n) = self.tray_normal else { return };
        let Some(body) = self
            .parts
            .iter()
            .find(|p| p.name == self.implant_tray)
            .map(|p| p.body)
        else {
            return;
        };
        // start clear of the target: an insert made thicker (or tilted) may begin millimetres
        // deep, where a thin femoral shell's inner surface would answer the distance query
        self.assembly[body].pose.p -= n * 5e-3;
        // the touch-down's own warm starts, dropped with it
        let mut workspace = Workspace::new(&self.system);
        // the clearance c(s) as the tibia moves proximally by s: c' ≈ −1 (normals ≈ the tray
        // normal); steps of −c/c', with c' from the last two iterates once there are two (a
        // secant: superlinear, where the plain step closed only a few % of the remainder per
        // iteration for surfaces meeting the tray normal at an angle)
        let mut last: Option<(f64, f64)> = None;
        let mut s = 0.0;
        // the contacts, nearest (at the last iterate) first: each one after it is measured only
        // as far as it could be nearer
        let mut order: Vec<(f64, usize)> =
            (0..self.system.forces.len()).map(|i| (0.0, i)).collect();
        for _ in 0..12 {
            let ctx = EvalContext::new(&self.system.bodies, &self.assembly, EvalOptions::DYNAMIC);
            let mut clear = f64::INFINITY;
            for (c, i) in order.iter_mut() {
                let scratch = workspace.scratch(*i);
                if let Some(d) = self.system.forces[*i].clearance(&ctx, scratch, clear) {
                    *c = d;
                    clear = clear.min(d);
                }
            }
            order.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            if !clear.is_finite() || clear.abs() < 1e-10 {
                break;
            }
            let slope = match last {
                Some((s0, c0)) if s != s0 => ((clear - c0) / (s - s0)).clamp(-1.5, -0.5),
                _ => -1.0,
            };
            last = Some((s, clear));
            let step = -clear / slope;
            s += step;
            self.assembly[body].pose.p += n * step;
        }
    }

    /// Index of the part named `name`.
    pub fn part(&self, name: &str) -> Option<&Part> {
        self.parts.iter().find(|p| p.name == name)
    }

    /// Evaluation context for states.
    pub fn context<'a>(&'a self, states: &'a [BodyState]) -> EvalContext<'a> {
        EvalContext::new(&self.system.bodies, states, EvalOptions::DYNAMIC)
    }
}

struct Ctx<'a> {
    file: &'a str,
    text: &'a str,
    base: &'a Path,
}

impl Ctx<'_> {
    fn line_col(&self, offset: usize) -> (usize, usize) {
        let before = &self.text[..offset.min(self.text.len())];
        let line = before.matches('\n').count() + 1;
        let col = before.rfind('\n').map(|i| offset - i).unwrap_or(offset + 1);
        (line, col)
    }

    fn err(&self, span: Range<usize>, field: &str, message: impl Into<String>) -> Error {
        let (line, col) = self.line_col(span.start);
        Error::Model {
            file: self.file.into(),
            line,
            col,
            field: field.into(),
            message: message.into(),
        }
    }

    fn toml_error(&self, e: &toml::de::Error, path: &str) -> Error {
        let span = e.span().unwrap_or(0..0);
        let field = if path.is_empty() || path == "." {
            "(file)".to_string()
        } else {
            path.to_string()
        };
        self.err(span, &field, e.message().trim().to_string())
    }

    fn finite(&self, v: &Spanned<f64>, field: &str) -> Result<f64> {
        let x = *v.get_ref();
        if !x.is_finite() {
            return Err(self.err(
                v.span(),
                field,
                format!("expected a finite number, found {x}"),
            ));
        }
        Ok(x)
    }

    fn positive(&self, v: &Spanned<f64>, field: &str) -> Result<f64> {
        let x = self.finite(v, field)?;
        if x <= 0.0 {
            return Err(self.err(
                v.span(),
                field,
                format!("expected a positive number, found {x}"),
            ));
        }
        Ok(x)
    }

    fn non_negative(&self, v: &Spanned<f64>, field: &str) -> Result<f64> {
        let x = self.finite(v, field)?;
        if x < 0.0 {
            return Err(self.err(
                v.span(),
                field,
                format!("expected zero or a positive number, found {x}"),
            ));
        }
        Ok(x)
    }

    fn v3(&self, v: &V3, field: &str) -> Result<[f64; 3]> {
        let a = *v.get_ref();
        if let Some(x) = a.iter().find(|x| !x.is_finite()) {
            return Err(self.err(
                v.span(),
                field,
                format!("expected finite numbers, found {x}"),
            ));
        }
        Ok(a)
    }

    fn v3_non_negative(&self, v: &Option<V3>, field: &str) -> Result<[f64; 3]> {
        let Some(v) = v else { return Ok([0.0; 3]) };
        let a = self.v3(v, field)?;
        if let Some(x) = a.iter().find(|x| **x < 0.0) {
            return Err(self.err(v.span(), field, format!("expected values ≥ 0, found {x}")));
        }
        Ok(a)
    }
}

/// Meshes genu generates itself: `builtin:<name>` (the same meshes `genu mesh` writes).
pub fn builtin_mesh(name: &str) -> Option<TriMesh> {
    let p = ImplantParams::default();
    Some(match name {
        "femoral_component" => p.femoral_component(),
        "insert_medial" => p.insert_half(Side::Medial),
        "insert_lateral" => p.insert_half(Side::Lateral),
        "tibial_tray" => p.tray(),
        "femur" => femur_bone(&p),
        "tibia" => tibia_bone(&p),
        _ => return None,
    })
}

/// Process-wide caches of immutable geometry, so that the many configurations of a sweep
/// share meshes, their closedness checks and their distance structures instead of rebuilding
/// them (results are unaffected: the cached values are pure functions of their keys).
mod cache {
    use super::*;
    use std::hash::Hash;
    use std::sync::{Mutex, OnceLock, Weak};

    /// A process-wide memo keyed by a mesh's allocation (and more). Each entry keeps a weak
    /// reference to its mesh: while the entry exists the allocation cannot be reused by
    /// another mesh, and an entry whose mesh has been dropped is recomputed.
    struct Memo<K, V>(OnceLock<Entries<K, V>>);

    /// A memo's entries: per key, the mesh (weakly) and the value.
    type Entries<K, V> = Mutex<HashMap<K, (Weak<TriMesh>, V)>>;

    impl<K: Hash + Eq, V: Clone> Memo<K, V> {
        const fn new() -> Self {
            Memo(OnceLock::new())
        }
        fn get(&self, mesh: &Arc<TriMesh>, key: K, make: impl FnOnce() -> V) -> V {
            let map = self.0.get_or_init(Default::default);
            if let Some(v) = map.lock().ok().and_then(|m| {
                m.get(&key)
                    .filter(|(w, _)| w.strong_count() > 0)
                    .map(|(_, v)| v.clone())
            }) {
                return v;
            }
            let v = make();
            if let Ok(mut m) = map.lock() {
                m.retain(|_, (w, _)| w.strong_count() > 0);
                m.insert(key, (Arc::downgrade(mesh), v.clone()));
            }
            v
        }
    }

    /// A model text's parsed form, memoised for the last few texts (a parse failure is not
    /// kept: it is reported again). The spans in it point into the same text, so its errors
    /// name the same lines.
    pub fn spec(text: &str, parse: impl FnOnce() -> Result<ModelSpec>) -> Result<ModelSpec> {
        const KEEP: usize = 4;
        static M: Mutex<Vec<(Arc<str>, Arc<ModelSpec>)>> = Mutex::new(Vec::new());
        if let Some(s) = M
            .lock()
            .ok()
            .and_then(|m| m.iter().find(|(t, _)| **t == *text).map(|(_, s)| s.clone()))
        {
            return Ok((*s).clone());
        }
        let spec = parse()?;
        if let Ok(mut m) = M.lock() {
            if m.len() >= KEEP {
                m.remove(0);
            }
            m.push((Arc::from(text), Arc::new(spec.clone())));
        }
        Ok(spec)
    }

    fn ptr(mesh: &Arc<TriMesh>) -> usize {
        Arc::as_ptr(mesh) as usize
    }

    fn meshes() -> &'static Mutex<HashMap<String, Arc<TriMesh>>> {
        static M: OnceLock<Mutex<HashMap<String, Arc<TriMesh>>>> = OnceLock::new();
        M.get_or_init(Default::default)
    }

    /// A mesh file's mesh, read and parsed once per process while the file stays the same, so
    /// that a sweep's configurations and the app's runs (a model is built again for each) share
    /// it and everything memoised for it here. The file is read again when its length or
    /// modification time has changed, or when it was modified less than `RACY` before it was
    /// last read (an edit in the same tick of the file system's clock keeps the time stamp),
    /// and parsed again only if its bytes differ from those parsed.
    pub fn file_mesh(path: &Path, unit: MeshUnit) -> Result<Arc<TriMesh>> {
        /// Per file: what it was, and its mesh.
        struct Entry {
            path: PathBuf,
            unit: MeshUnit,
            len: u64,
            modified: Option<std::time::SystemTime>,
            /// Whether the time stamp alone can tell a change (not modified within `RACY` of
            /// the read).
            settled: bool,
            bytes: Arc<[u8]>,
            mesh: Arc<TriMesh>,
        }
        const RACY: std::time::Duration = std::time::Duration::from_secs(2);
        const KEEP: usize = 32;
        static M: Mutex<Vec<Entry>> = Mutex::new(Vec::new());
        let io = |source| Error::Io {
            path: path.to_path_buf(),
            source,
        };
        let meta = std::fs::metadata(path).map_err(io)?;
        let (len, modified) = (meta.len(), meta.modified().ok());
        let same = |e: &Entry| e.path == path && e.unit == unit;
        if let Some(m) = M.lock().ok().and_then(|m| {
            m.iter()
                .find(|e| same(e) && e.settled && e.len == len && e.modified == modified)
                .map(|e| e.mesh.clone())
        }) {
            return Ok(m);
        }
        let read_at = std::time::SystemTime::now();
        let bytes: Arc<[u8]> = std::fs::read(path).map_err(io)?.into();
        let settled = modified.is_some_and(|t| read_at.duration_since(t).is_ok_and(|d| d >= RACY));
        let known = M.lock().ok().and_then(|m| {
            m.iter()
                .find(|e| same(e) && e.bytes == bytes)
                .map(|e| e.mesh.clone())
        });
        let mesh = match known {
            Some(m) => m,
            None => Arc::new(TriMesh::from_file_bytes(&bytes, path, unit)?),
        };
        if let Ok(mut m) = M.lock() {
            m.retain(|e| !same(e));
            if m.len() >= KEEP {
                m.remove(0);
            }
            m.push(Entry {
                path: path.to_path_buf(),
                unit,
                len,
                modified,
                settled,
                bytes,
                mesh: mesh.clone(),
            });
        }
        Ok(mesh)
    }

    /// A built-in mesh, generated once per process.
    pub fn builtin(name: &str) -> Option<Arc<TriMesh>> {
        if let Some(m) = meshes().lock().ok()?.get(name) {
            return Some(m.clone());
        }
        let m = Arc::new(builtin_mesh(name)?);
        meshes().lock().ok()?.insert(name.to_string(), m.clone());
        Some(m)
    }

    /// An ellipsoid's mesh (semi-axes in m), generated once per process and size, so that its
    /// closedness and mass properties are computed once too.
    pub fn ellipsoid(r: &Vec3) -> Arc<TriMesh> {
        static M: OnceLock<Mutex<HashMap<[u64; 3], Arc<TriMesh>>>> = OnceLock::new();
        let key = [r.x.to_bits(), r.y.to_bits(), r.z.to_bits()];
        let map = M.get_or_init(Default::default);
        if let Some(m) = map.lock().ok().and_then(|m| m.get(&key).cloned()) {
            return m;
        }
        let m = Arc::new(ellipsoid_mesh(*r, 24, 48));
        if let Ok(mut g) = map.lock() {
            g.insert(key, m.clone());
        }
        m
    }

    /// A mesh's edge table, built once per mesh: the closedness check and the distance
    /// structures of the mesh placed anywhere share it (it depends on the faces only).
    fn edges(mesh: &Arc<TriMesh>) -> Arc<EdgeTable> {
        static M: Memo<usize, Arc<EdgeTable>> = Memo::new();
        M.get(mesh, ptr(mesh), || Arc::new(EdgeTable::new(&mesh.faces)))
    }

    /// The closedness check of a mesh, done once per mesh.
    pub fn check_closed(mesh: &Arc<TriMesh>, name: &Path) -> Result<()> {
        static M: Memo<usize, std::result::Result<(), String>> = Memo::new();
        let r = M.get(mesh, ptr(mesh), || {
            mesh.check_closed_with(&edges(mesh), Path::new(""))
                .map_err(|e| match e {
                    Error::Mesh { message, .. } => message,
                    other => other.to_string(),
                })
        });
        r.map_err(|message| Error::Mesh {
            file: name.to_path_buf(),
            message,
        })
    }

    /// A mesh's mass properties at unit density, computed once per mesh.
    pub fn unit_mass(mesh: &Arc<TriMesh>) -> crate::geometry::mesh::MassProperties {
        static M: Memo<usize, crate::geometry::mesh::MassProperties> = Memo::new();
        M.get(mesh, ptr(mesh), || mesh.mass_properties(1.0))
    }

    /// The triangles of a mesh whose centroid c lies on the positive side of a plane,
    /// (c − point)·normal > 0, with only the vertices they use (in their first use's order):
    /// one compartment of a one-piece insert. Built once per (mesh, plane), so that what is
    /// built on it (a height grid) is built once too.
    pub fn side_of(mesh: &Arc<TriMesh>, point: &Vec3, normal: &Vec3) -> Arc<TriMesh> {
        static M: Memo<(usize, [u64; 6]), Arc<TriMesh>> = Memo::new();
        let key = (
            ptr(mesh),
            [point.x, point.y, point.z, normal.x, normal.y, normal.z].map(f64::to_bits),
        );
        M.get(mesh, key, || {
            let mut map = vec![u32::MAX; mesh.vertices.len()];
            let mut part = TriMesh {
                vertices: Vec::new(),
                faces: Vec::new(),
            };
            for (t, f) in mesh.faces.iter().enumerate() {
                let c = mesh.tri(t).iter().sum::<Vec3>() / 3.0;
                if (c - point).dot(normal) > 0.0 {
                    part.faces.push(f.map(|v| {
                        if map[v as usize] == u32::MAX {
                            map[v as usize] = part.vertices.len() as u32;
                            part.vertices.push(mesh.vertices[v as usize]);
                        }
                        map[v as usize]
                    }));
                }
            }
            Arc::new(part)
        })
    }

    /// A sampled surface's height grid and the candidate search over its nodes, in its mesh's
    /// frame, or why the mesh cannot be sampled.
    pub type Surface = std::result::Result<Arc<(HeightGrid, SampleSearch)>, String>;

    /// A mesh's height grid along `dir` at `spacing` and its nodes' candidate search (mesh frame),
    /// built once per key.
    pub fn hertz_surface(mesh: &Arc<TriMesh>, dir: &Vec3, spacing: f64) -> Surface {
        static M: Memo<(usize, [u64; 4]), Surface> = Memo::new();
        let key = (
            ptr(mesh),
            [
                dir.x.to_bits(),
                dir.y.to_bits(),
                dir.z.to_bits(),
                spacing.to_bits(),
            ],
        );
        M.get(mesh, key, || {
            HeightGrid::from_mesh(mesh, dir, spacing).map(|g| {
                let search = HertzContact::search_for(&g);
                Arc::new((g, search))
            })
        })
    }

    /// The distance structure of a mesh placed by `pose`, built once per (mesh, pose).
    pub fn sdf(mesh: &Arc<TriMesh>, pose: &Pose) -> Arc<MeshSdf> {
        static M: Memo<(usize, [u64; 12]), Arc<MeshSdf>> = Memo::new();
        let mut bits = [0u64; 12];
        for (k, v) in pose.r.iter().chain(pose.p.iter()).enumerate() {
            bits[k] = v.to_bits();
        }
        M.get(mesh, (ptr(mesh), bits), || {
            Arc::new(MeshSdf::with_edges(
                mesh.transformed(&pose.r, &pose.p),
                30.0,
                Some(&edges(mesh)),
            ))
        })
    }
}

fn fnv1a(text: &str) -> u64 {
    text.bytes().fold(0xcbf29ce484222325u64, |h, b| {
        (h ^ b as u64).wrapping_mul(0x100000001b3)
    })
}

struct RawBody {
    name: String,
    motion: Motion,
    fixed: bool,
    pose: Pose, // body frame in the world at assembly
    mesh: Option<Arc<TriMesh>>,
    mass: f64,
    com: Vec3,     // in body frame
    inertia: Mat3, // about COM, body axes
    shown: bool,
}

fn build(ctx: &Ctx, spec: ModelSpec, variation: &Variation) -> Result<Model> {
    // ---- bodies
    let mut raws: Vec<RawBody> = Vec::new();
    let mut index: HashMap<String, usize> = HashMap::new();
    for (i, b) in spec.body.iter().enumerate() {
        let f = |k: &str| format!("body[{i}].{k}");
        let name = b.name.get_ref().clone();
        if name == "ground" || name.is_empty() {
            return Err(ctx.err(
                b.name.span(),
                &f("name"),
                "the name 'ground' (or an empty name) is reserved",
            ));
        }
        if index.contains_key(&name) {
            return Err(ctx.err(
                b.name.span(),
                &f("name"),
                format!("duplicate body name '{name}'"),
            ));
        }
        let fixed = match b.motion.as_ref().map(|m| m.get_ref().as_str()) {
            None | Some("free") => false,
            Some("fixed") => true,
            Some(other) => {
                return Err(ctx.err(
                    b.motion.as_ref().map(|m| m.span()).unwrap_or(0..0),
                    &f("motion"),
                    format!("expected 'free' or 'fixed', found '{other}'"),
                ))
            }
        };
        let unit = match b.mesh_unit.as_ref().map(|m| m.get_ref().as_str()) {
            None | Some("mm") => MeshUnit::Mm,
            Some("m") => MeshUnit::M,
            Some(other) => {
                return Err(ctx.err(
                    b.mesh_unit.as_ref().map(|m| m.span()).unwrap_or(0..0),
                    &f("mesh_unit"),
                    format!("expected 'mm' or 'm', found '{other}'"),
                ))
            }
        };
        let mesh: Option<Arc<TriMesh>> = match (&b.mesh, &b.ellipsoid_mm) {
            (Some(_), Some(e)) => {
                return Err(ctx.err(
                    e.span(),
                    &f("ellipsoid_mm"),
                    "give either mesh or ellipsoid_mm, not both",
                ))
            }
            (Some(m), None) => {
                // both kinds are shared process-wide (`cache`), so a mesh named twice is one
                let s = m.get_ref();
                Some(if let Some(bname) = s.strip_prefix("builtin:") {
                    cache::builtin(bname).ok_or_else(|| {
                        ctx.err(m.span(), &f("mesh"), format!("unknown built-in mesh '{bname}': expected one of femoral_component, insert_medial, insert_lateral, tibial_tray, femur, tibia"))
                    })?
                } else {
                    cache::file_mesh(&ctx.base.join(s), unit)
                        .map_err(|e| ctx.err(m.span(), &f("mesh"), e.to_string()))?
                })
            }
            (None, Some(e)) => {
                let r = ctx.v3(e, &f("ellipsoid_mm"))?;
                if r.iter().any(|x| *x <= 0.0) {
                    return Err(ctx.err(
                        e.span(),
                        &f("ellipsoid_mm"),
                        "expected three positive semi-axes",
                    ));
                }
                Some(cache::ellipsoid(&units::mm(r)))
            }
            (None, None) => None,
        };
        let (mass, com, inertia) = if b.visual {
            (0.0, Vec3::zeros(), Mat3::zeros())
        } else {
            let need_closed = |m: &Arc<TriMesh>| {
                cache::check_closed(
                    m,
                    Path::new(
                        b.mesh
                            .as_ref()
                            .map(|s| s.get_ref().as_str())
                            .unwrap_or("ellipsoid"),
                    ),
                )
                .map_err(|e| {
                    ctx.err(
                        b.mesh.as_ref().map(|s| s.span()).unwrap_or(b.name.span()),
                        &f("mesh"),
                        format!("{e} (needed for mass properties)"),
                    )
                })
            };
            match (&b.density_kg_m3, &b.mass_kg, &mesh) {
                (_, Some(m), Some(mesh)) => {
                    let mass = ctx.positive(m, &f("mass_kg"))?;
                    need_closed(mesh)?;
                    let p = cache::unit_mass(mesh);
                    (mass, p.com_m, p.inertia_kg_m2 * (mass / p.mass_kg))
                }
                (Some(d), None, Some(mesh)) => {
                    let rho = ctx.positive(d, &f("density_kg_m3"))?;
                    need_closed(mesh)?;
                    let p = cache::unit_mass(mesh);
                    (p.mass_kg * rho, p.com_m, p.inertia_kg_m2 * rho)
                }
                (_, Some(m), None) => {
                    return Err(ctx.err(
                        m.span(),
                        &f("mass_kg"),
                        "a mass needs geometry (mesh or ellipsoid_mm) for its inertia",
                    ))
                }
                (Some(d), None, None) => {
                    return Err(ctx.err(
                        d.span(),
                        &f("density_kg_m3"),
                        "a density needs geometry (mesh or ellipsoid_mm)",
                    ))
                }
                (None, None, _) => {
                    return Err(ctx.err(
                        b.name.span(),
                        &f("density_kg_m3"),
                        "expected density_kg_m3 or mass_kg (or visual = true)",
                    ))
                }
            }
        };
        let position = b
            .position_mm
            .as_ref()
            .map(|p| ctx.v3(p, &f("position_mm")))
            .transpose()?
            .unwrap_or([0.0; 3]);
        let rotation = b
            .rotation_deg
            .as_ref()
            .map(|p| ctx.v3(p, &f("rotation_deg")))
            .transpose()?
            .unwrap_or([0.0; 3]);
        let pose = Pose {
            r: units::rotation_xyz_deg(rotation),
            p: units::mm(position),
        };
        index.insert(name.clone(), i);
        raws.push(RawBody {
            name,
            motion: if fixed { Motion::Fixed } else { Motion::Free },
            fixed,
            pose,
            shown: b.mesh.is_some(),
            mesh,
            mass,
            com,
            inertia,
        });
    }
    let lookup = |s: &Spanned<String>, field: &str| -> Result<usize> {
        index.get(s.get_ref()).copied().ok_or_else(|| {
            let mut known: Vec<&str> = index.keys().map(|k| k.as_str()).collect();
            known.sort();
            ctx.err(
                s.span(),
                field,
                format!(
                    "unknown body '{}': the file defines {}",
                    s.get_ref(),
                    known.join(", ")
                ),
            )
        })
    };
    // ---- implant variation: insert along the normal, then slope about the ML axis, then
    // varus about the AP axis, both about the tray centre
    let mut tray_normal = None;
    let mut implant_tray = String::new();
    if let Some(im) = &spec.implant {
        let tray = lookup(&im.tray, "implant.tray")?;
        let inserts = im
            .inserts
            .iter()
            .enumerate()
            .map(|(k, s)| lookup(s, &format!("implant.inserts[{k}]")))
            .collect::<Result<Vec<_>>>()?;
        let c = units::mm(ctx.v3(&im.tray_centre_mm, "implant.tray_centre_mm")?);
        let unit = |v: &V3, field: &str| -> Result<Vec3> {
            let a = Vec3::from(ctx.v3(v, field)?);
            a.try_normalize(1e-12)
                .ok_or_else(|| ctx.err(v.span(), field, "expected a non-zero direction"))
        };
        let n = unit(&im.tray_normal, "implant.tray_normal")?;
        let a = unit(&im.anterior, "implant.anterior")?;
        let side = if spec.model.side.get_ref() == "right" {
            -1.0
        } else {
            1.0
        };
        // medial = +z for a left knee in the model's convention: m = side · (a × n)ᵀ… computed
        // from the frame: z = x × y
        let m = side * a.cross(&n);
        // varus lowers the medial side: rotation about u = n × m; slope lowers the posterior
        // side: rotation about a × n
        let r_slope = exp_so3(&(a.cross(&n).normalize() * units::deg(variation.slope_deg)));
        let r_varus = exp_so3(&(n.cross(&m).normalize() * units::deg(variation.varus_deg)));
        let r = r_varus * r_slope;
        let mut move_part = |i: usize, lift: f64| {
            let p = &mut raws[i].pose;
            let shifted = p.p + n * lift;
            *p = Pose {
                r: r * p.r,
                p: c + r * (shifted - c),
            };
        };
        move_part(tray, 0.0);
        for &i in &inserts {
            move_part(i, variation.thickness_mm * units::MM);
        }
        tray_normal = Some(n);
        implant_tray = raws[tray].name.clone();
    } else if !variation.is_neutral() {
        return Err(ctx.err(
            0..0,
            "implant",
            "implant variations need an [implant] section naming the tray and inserts",
        ));
    }
    // ---- joints: weld fixed ones, collect revolutes
    let mut parent_of: Vec<Option<usize>> = vec![None; raws.len()];
    let mut joint_names: HashMap<String, ()> = HashMap::new();
    for (i, j) in spec.joint.iter().enumerate() {
        let f = |k: &str| format!("joint[{i}].{k}");
        if joint_names.insert(j.name.get_ref().clone(), ()).is_some() {
            return Err(ctx.err(
                j.name.span(),
                &f("name"),
                format!("duplicate joint name '{}'", j.name.get_ref()),
            ));
        }
        match j.kind.get_ref().as_str() {
            "fixed" => {
                let p = lookup(&j.parent, &f("parent"))?;
                let c = lookup(&j.child, &f("child"))?;
                if parent_of[c].is_some() || p == c {
                    return Err(ctx.err(j.child.span(), &f("child"), format!("body '{}' is already welded to another body", j.child.get_ref())));
                }
                parent_of[c] = Some(p);
            }
            "revolute" | "spherical" | "prismatic" | "planar" => {}
            other => return Err(ctx.err(j.kind.span(), &f("type"), format!("expected 'fixed', 'revolute', 'spherical', 'prismatic' or 'planar', found '{other}'"))),
        }
    }
    let root_of = |mut b: usize| {
        let mut guard = 0;
        while let Some(p) = parent_of[b] {
            b = p;
            guard += 1;
            if guard > raws.len() {
                break;
            }
        }
        b
    };
    // composites: root → list of members
    let mut roots: Vec<usize> = Vec::new();
    let mut body_of_raw = vec![0usize; raws.len()];
    for (i, slot) in body_of_raw.iter_mut().enumerate() {
        let r = root_of(i);
        if parent_of[r].is_some() {
            return Err(ctx.err(
                spec.body[i].name.span(),
                &format!("body[{i}].name"),
                "fixed joints form a loop",
            ));
        }
        let k = roots.iter().position(|&x| x == r).unwrap_or_else(|| {
            roots.push(r);
            roots.len() - 1
        });
        *slot = k;
    }
    let mut bodies = Vec::new();
    let mut assembly = Vec::new();
    let mut parts = vec![None; raws.len()];
    for (k, &r) in roots.iter().enumerate() {
        let members: Vec<usize> = (0..raws.len()).filter(|&i| body_of_raw[i] == k).collect();
        let mass: f64 = members.iter().map(|&i| raws[i].mass).sum();
        let com_w: Vec3 = if mass > 0.0 {
            members
                .iter()
                .map(|&i| raws[i].mass * raws[i].pose.apply(&raws[i].com))
                .sum::<Vec3>()
                / mass
        } else {
            raws[r].pose.p
        };
        let rot = raws[r].pose.r;
        let mut inertia_w = Mat3::zeros();
        for &i in &members {
            let b = &raws[i];
            let iw = b.pose.r * b.inertia * b.pose.r.transpose();
            let d = b.pose.apply(&b.com) - com_w;
            inertia_w += iw + b.mass * (d.norm_squared() * Mat3::identity() - d * d.transpose());
            if b.fixed && !raws[r].fixed {
                return Err(ctx.err(
                    spec.body[i].name.span(),
                    &format!("body[{i}].motion"),
                    format!(
                        "'{}' is fixed but welded to the free body '{}'",
                        b.name, raws[r].name
                    ),
                ));
            }
        }
        let pose = Pose { r: rot, p: com_w };
        for &i in &members {
            let in_body = pose.inverse().compose(&raws[i].pose);
            parts[i] = Some(Part {
                name: raws[i].name.clone(),
                body: k,
                in_body,
                mesh: raws[i].mesh.clone(),
                shown: raws[i].shown,
            });
        }
        bodies.push(Body {
            name: raws[r].name.clone(),
            mass_kg: mass,
            inertia_kg_m2: rot.transpose() * inertia_w * rot,
            motion: raws[r].motion.clone(),
            dof: None,
        });
        assembly.push(BodyState::at_rest(pose));
    }
    let parts: Vec<Part> = parts
        .into_iter()
        .map(|p| p.expect("every body is in a composite"))
        .collect();
    // ground
    let ground = bodies.len();
    bodies.push(Body {
        name: "ground".into(),
        mass_kg: 0.0,
        inertia_kg_m2: Mat3::zeros(),
        motion: Motion::Fixed,
        dof: None,
    });
    assembly.push(BodyState::at_rest(Pose::identity()));
    let body_of = |s: &Spanned<String>, field: &str| -> Result<usize> {
        if s.get_ref() == "ground" {
            return Ok(ground);
        }
        Ok(parts[lookup(s, field)?].body)
    };
    let attach = |p: &PointSpec, field: &str| -> Result<Attachment> {
        let i = lookup(&p.body, &format!("{field}.body"))?;
        let y = ctx.v3(&p.point_mm, &format!("{field}.point_mm"))?;
        Ok(Attachment {
            body: parts[i].body,
            local: parts[i].in_body.apply(&units::mm(y)),
        })
    };
    // joints that are not welds: drives and constraints
    let mut constraints: Vec<Box<dyn Constraint>> = Vec::new();
    let mut drives = Vec::new();
    for (i, j) in spec.joint.iter().enumerate() {
        let kind = j.kind.get_ref().as_str();
        if kind == "fixed" {
            continue;
        }
        let f = |k: &str| format!("joint[{i}].{k}");
        let p = body_of(&j.parent, &f("parent"))?;
        let c = body_of(&j.child, &f("child"))?;
        if p == c {
            return Err(ctx.err(j.child.span(), &f("child"), format!("parent '{}' and child '{}' are one rigid body (the same body, or welded by fixed joints): a {kind} joint needs two", j.parent.get_ref(), j.child.get_ref())));
        }
        let origin = units::mm(ctx.v3(
            j.origin_mm.as_ref().ok_or_else(|| {
                ctx.err(
                    j.name.span(),
                    &f("origin_mm"),
                    format!("a {kind} joint needs origin_mm"),
                )
            })?,
            &f("origin_mm"),
        )?);
        let on_parent = Attachment {
            body: p,
            local: assembly[p].pose.inverse_apply(&origin),
        };
        let on_child = Attachment {
            body: c,
            local: assembly[c].pose.inverse_apply(&origin),
        };
        if kind != "revolute" {
            if let Some(d) = &j.drive {
                return Err(ctx.err(
                    d.profile.span(),
                    &format!("joint[{i}].drive"),
                    format!("only a revolute joint can be driven, this one is {kind}"),
                ));
            }
        }
        if kind == "spherical" {
            if let Some(a) = &j.axis {
                return Err(ctx.err(a.span(), &f("axis"), "a spherical joint has no axis"));
            }
            constraints.push(Box::new(Spherical {
                name: j.name.get_ref().clone(),
                on_parent,
                on_child,
            }));
            continue;
        }
        let what = if kind == "planar" {
            "the plane's normal"
        } else {
            "an axis"
        };
        let axis_v = j.axis.as_ref().ok_or_else(|| {
            ctx.err(
                j.name.span(),
                &f("axis"),
                format!("a {kind} joint needs {what} (axis)"),
            )
        })?;
        let a = ctx.v3(axis_v, &f("axis"))?;
        let axis = Vec3::new(a[0], a[1], a[2]);
        if axis.norm() < 1e-12 {
            return Err(ctx.err(axis_v.span(), &f("axis"), "expected a non-zero axis"));
        }
        let axis = axis.normalize();
        if let Some(d) = &j.drive {
            if d.profile.get_ref() != "quintic" {
                return Err(ctx.err(
                    d.profile.span(),
                    &format!("joint[{i}].drive.profile"),
                    format!("expected 'quintic', found '{}'", d.profile.get_ref()),
                ));
            }
            if !matches!(bodies[p].motion, Motion::Fixed) {
                return Err(ctx.err(
                    j.parent.span(),
                    &f("parent"),
                    "a driven revolute needs a fixed parent (ground or a fixed body)",
                ));
            }
            let t0 = ctx.non_negative(&d.start_s, &format!("joint[{i}].drive.start_s"))?;
            let t1 = ctx.finite(&d.end_s, &format!("joint[{i}].drive.end_s"))?;
            if t1 <= t0 {
                return Err(ctx.err(
                    d.end_s.span(),
                    &format!("joint[{i}].drive.end_s"),
                    format!("expected a time after start_s ({t0} s), found {t1} s"),
                ));
            }
            let drive = Drive {
                from: units::deg(ctx.finite(&d.from_deg, &format!("joint[{i}].drive.from_deg"))?),
                to: units::deg(ctx.finite(&d.to_deg, &format!("joint[{i}].drive.to_deg"))?),
                t0,
                t1,
            };
            let dj = DrivenJoint {
                name: j.name.get_ref().clone(),
                body: c,
                origin,
                axis,
                drive,
                assembly: assembly[c].pose,
            };
            let djc = dj.clone();
            let f: PrescribedFn = Arc::new(move |t| {
                let (a, r) = djc.drive.at(t);
                djc.state_at_angle(a, r)
            });
            bodies[c].motion = Motion::Prescribed(f);
            drives.push(dj);
        } else {
            let [perp, perp2] = perpendiculars(&axis);
            let (rp, rc) = (
                assembly[p].pose.r.transpose(),
                assembly[c].pose.r.transpose(),
            );
            let name = j.name.get_ref().clone();
            constraints.push(match kind {
                "revolute" => Box::new(Revolute {
                    name,
                    on_parent,
                    on_child,
                    axis_parent: rp * axis,
                    perp_child: [rc * perp, rc * perp2],
                }),
                "planar" => Box::new(Planar {
                    name,
                    on_parent,
                    on_child,
                    normal_parent: rp * axis,
                    perp_child: [rc * perp, rc * perp2],
                }),
                _ => Box::new(Prismatic {
                    name,
                    on_parent,
                    on_child,
                    triad_parent: [rp * axis, rp * perp, rp * perp2],
                    triad_child: [rc * axis, rc * perp, rc * perp2],
                }),
            });
        }
    }
    for (k, b) in bodies.iter().enumerate() {
        if matches!(b.motion, Motion::Free) && b.mass_kg <= 0.0 {
            let i = roots[k];
            return Err(ctx.err(spec.body[i].name.span(), &format!("body[{i}].mass_kg"), format!("free body '{}' has no mass: give it density_kg_m3 or mass_kg, or weld it to a body that has", b.name)));
        }
    }
    // ---- force elements
    let mut forces: Vec<Box<dyn ForceElement>> = Vec::new();
    let mut names: HashMap<String, ()> = HashMap::new();
    let mut unique = |s: &Spanned<String>, field: &str| -> Result<()> {
        if names.insert(s.get_ref().clone(), ()).is_some() {
            return Err(ctx.err(
                s.span(),
                field,
                format!("duplicate force element name '{}'", s.get_ref()),
            ));
        }
        Ok(())
    };
    if let Some(g) = &spec.world.gravity_m_s2 {
        let g = ctx.v3(g, "world.gravity_m_s2")?;
        forces.push(Box::new(Gravity {
            g: Vec3::new(g[0], g[1], g[2]),
        }));
    }
    let ctx_states = assembly.clone();
    let mut l0_lines = Vec::new();
    let line_of = |span: Range<usize>| {
        let start = ctx.text[..span.start]
            .rfind('\n')
            .map(|i| i + 1)
            .unwrap_or(0);
        let end = ctx.text[span.end..]
            .find('\n')
            .map(|i| span.end + i)
            .unwrap_or(ctx.text.len());
        start..end
    };
    for (i, l) in spec.ligament.iter().enumerate() {
        if let Some(sp) = l
            .zero_load_length_mm
            .as_ref()
            .map(|z| z.span())
            .or(l.reference_strain.as_ref().map(|r| r.span()))
        {
            l0_lines.push((l.name.get_ref().clone(), line_of(sp)));
        }
        let f = |k: &str| format!("ligament[{i}].{k}");
        unique(&l.name, &f("name"))?;
        let k = ctx.positive(&l.stiffness_n_per_strain, &f("stiffness_n_per_strain"))?;
        let mut path = vec![attach(&l.origin, &f("origin"))?];
        for (v, p) in l.via.iter().enumerate() {
            path.push(attach(p, &f(&format!("via[{v}]")))?);
        }
        path.push(attach(&l.insertion, &f("insertion"))?);
        let mut lig = Ligament {
            name: l.name.get_ref().clone(),
            k,
            l0: 1.0,
            eps_l: l
                .toe_strain
                .as_ref()
                .map(|s| ctx.positive(s, &f("toe_strain")))
                .transpose()?
                .unwrap_or(0.03),
            damping: units::ns_per_mm(
                l.damping_ns_per_mm
                    .as_ref()
                    .map(|s| ctx.non_negative(s, &f("damping_ns_per_mm")))
                    .transpose()?
                    .unwrap_or(0.5),
            ),
            eps_damp: 0.01,
            path,
        };
        let ectx = EvalContext::new(&bodies, &ctx_states, EvalOptions::DYNAMIC);
        let length = lig.length(&ectx);
        if length < 1e-6 {
            return Err(ctx.err(
                l.name.span(),
                &f("insertion"),
                "origin and insertion coincide at assembly",
            ));
        }
        lig.l0 = match (&l.zero_load_length_mm, &l.reference_strain) {
            (Some(z), None) => ctx.positive(z, &f("zero_load_length_mm"))? * units::MM,
            (None, Some(e)) => {
                let e = ctx.finite(e, &f("reference_strain"))?;
                if e <= -1.0 {
                    return Err(ctx.err(
                        l.reference_strain
                            .as_ref()
                            .map(|s| s.span())
                            .unwrap_or(0..0),
                        &f("reference_strain"),
                        "expected a strain above −1",
                    ));
                }
                zero_load_length(length, e)
            }
            _ => {
                return Err(ctx.err(
                    l.name.span(),
                    &f("zero_load_length_mm"),
                    "expected exactly one of zero_load_length_mm or reference_strain",
                ))
            }
        };
        forces.push(Box::new(lig));
    }
    for (i, b) in spec.bushing.iter().enumerate() {
        let f = |k: &str| format!("bushing[{i}].{k}");
        unique(&b.name, &f("name"))?;
        let b1 = body_of(&b.body1, &f("body1"))?;
        let b2 = body_of(&b.body2, &f("body2"))?;
        let o = units::mm(ctx.v3(&b.origin_mm, &f("origin_mm"))?);
        let rot = units::rotation_xyz_deg(
            b.rotation_deg
                .as_ref()
                .map(|r| ctx.v3(r, &f("rotation_deg")))
                .transpose()?
                .unwrap_or([0.0; 3]),
        );
        let kt = ctx.v3_non_negative(&b.stiffness_n_per_mm, &f("stiffness_n_per_mm"))?;
        let ct = ctx.v3_non_negative(&b.damping_ns_per_mm, &f("damping_ns_per_mm"))?;
        let kr = ctx.v3_non_negative(
            &b.rot_stiffness_nmm_per_deg,
            &f("rot_stiffness_nmm_per_deg"),
        )?;
        let cr =
            ctx.v3_non_negative(&b.rot_damping_nmms_per_deg, &f("rot_damping_nmms_per_deg"))?;
        let per_rad = 1e-3 * 180.0 / std::f64::consts::PI; // N·mm/deg → N·m/rad
        let (p1, p2) = (&assembly[b1].pose, &assembly[b2].pose);
        forces.push(Box::new(Bushing {
            name: b.name.get_ref().clone(),
            frame1: Attachment {
                body: b1,
                local: p1.inverse_apply(&o),
            },
            axes1: p1.r.transpose() * rot,
            frame2: Attachment {
                body: b2,
                local: p2.inverse_apply(&o),
            },
            axes2: p2.r.transpose() * rot,
            k_t: Vec3::from(kt) * 1e3,
            k_r: Vec3::from(kr) * per_rad,
            c_t: Vec3::from(ct) * 1e3,
            c_r: Vec3::from(cr) * per_rad,
        }));
    }
    for (i, c) in spec.contact.iter().enumerate() {
        let f = |k: &str| format!("contact[{i}].{k}");
        unique(&c.name, &f("name"))?;
        let si = lookup(&c.sampled, &f("sampled"))?;
        let ti = lookup(&c.target, &f("target"))?;
        if parts[si].body == parts[ti].body {
            return Err(ctx.err(
                c.target.span(),
                &f("target"),
                "sampled and target bodies are welded together: they cannot touch",
            ));
        }
        let smesh = parts[si].mesh.clone().ok_or_else(|| {
            ctx.err(
                c.sampled.span(),
                &f("sampled"),
                format!("body '{}' has no mesh to sample", c.sampled.get_ref()),
            )
        })?;
        // one compartment of a one-piece insert: the triangles on one side of a plane
        let smesh = match &c.sampled_side {
            None => smesh,
            Some(side) => {
                let point = units::mm(ctx.v3(&side.point_mm, &f("sampled_side.point_mm"))?);
                let normal = Vec3::from(ctx.v3(&side.normal, &f("sampled_side.normal"))?);
                if normal.norm() < 1e-12 {
                    return Err(ctx.err(
                        side.normal.span(),
                        &f("sampled_side.normal"),
                        "expected a non-zero direction",
                    ));
                }
                let part = cache::side_of(&smesh, &point, &normal.normalize());
                if part.faces.is_empty() {
                    return Err(ctx.err(side.point_mm.span(), &f("sampled_side"), format!("no triangle of body '{}' lies on the normal's side of this plane (its own frame, mm)", c.sampled.get_ref())));
                }
                part
            }
        };
        let tmesh = parts[ti].mesh.clone().ok_or_else(|| {
            ctx.err(
                c.target.span(),
                &f("target"),
                format!("body '{}' has no mesh", c.target.get_ref()),
            )
        })?;
        let target_path = spec.body[ti]
            .mesh
            .as_ref()
            .map(|m| m.get_ref().clone())
            .unwrap_or_default();
        // the target's distance structure, for the sampled contacts (the analytic one needs
        // none): a closed mesh, or an open surface (real implant CAD often ships only the
        // articular surface) consistently oriented and facing the sampled body
        let target_sdf = || -> Result<Arc<MeshSdf>> {
            let sdf = cache::sdf(&tmesh, &parts[ti].in_body);
            if cache::check_closed(&tmesh, Path::new(&target_path)).is_err() {
                tmesh.check_oriented(Path::new(&target_path)).map_err(|e| ctx.err(c.target.span(), &f("target"), format!("{e} (a contact target must be closed, or an open surface with consistent orientation)")))?;
                // the sampled surface must lie on the surface's outward side: most of its vertices
                // (up to 256 of them, evenly spread) are outside. Not its centre: a conforming
                // insert's dish wraps the condyle, so the mean of its points can lie inside it.
                let step = (smesh.vertices.len() / 256).max(1);
                let (mut outside, mut inside) = (0usize, 0usize);
                for v in smesh.vertices.iter().step_by(step) {
                    let world = assembly[parts[si].body]
                        .pose
                        .apply(&parts[si].in_body.apply(v));
                    let local = assembly[parts[ti].body].pose.inverse_apply(&world);
                    match sdf.query(&local, f64::INFINITY, None, false) {
                        Some(q) if q.sd > 0.0 => outside += 1,
                        Some(_) => inside += 1,
                        None => {}
                    }
                }
                if outside <= inside {
                    return Err(ctx.err(
                        c.target.span(),
                        &f("target"),
                        format!("the open surface of '{}' faces away from '{}' (its triangles' normals point away from it): reverse the triangles' winding", c.target.get_ref(), c.sampled.get_ref()),
                    ));
                }
            }
            Ok(sdf)
        };
        let dir = ctx.v3(&c.sample_direction, &f("sample_direction"))?;
        let dir = Vec3::from(dir);
        if dir.norm() < 1e-12 {
            return Err(ctx.err(
                c.sample_direction.span(),
                &f("sample_direction"),
                "expected a non-zero direction",
            ));
        }
        let dir = dir.normalize();
        let friction = c
            .friction
            .as_ref()
            .map(|fr| -> Result<Friction> {
                Ok(Friction {
                    mu_static: ctx.non_negative(&fr.mu_static, &f("friction.static"))?,
                    mu_dynamic: ctx.non_negative(&fr.mu_dynamic, &f("friction.dynamic"))?,
                    v_static: fr
                        .stiction_mm_s
                        .as_ref()
                        .map(|v| ctx.positive(v, &f("friction.stiction_mm_s")))
                        .transpose()?
                        .unwrap_or(1.0)
                        * 1e-3,
                    v_dynamic: fr
                        .transition_mm_s
                        .as_ref()
                        .map(|v| ctx.positive(v, &f("friction.transition_mm_s")))
                        .transpose()?
                        .unwrap_or(10.0)
                        * 1e-3,
                })
            })
            .transpose()?;
        let c_max = units::ns_per_mm(
            c.max_damping_ns_per_mm
                .as_ref()
                .map(|v| ctx.non_negative(v, &f("max_damping_ns_per_mm")))
                .transpose()?
                .unwrap_or(0.0),
        );
        let d_max = c
            .damping_ramp_mm
            .as_ref()
            .map(|v| ctx.positive(v, &f("damping_ramp_mm")))
            .transpose()?
            .unwrap_or(0.01)
            * units::MM;
        let in_body = parts[si].in_body;
        let sb = parts[si].body;
        let tb = parts[ti].body;
        let required = |v: &Option<Spanned<f64>>, name: &str| -> Result<Spanned<f64>> {
            v.clone().ok_or_else(|| {
                ctx.err(
                    c.law.span(),
                    &f(name),
                    format!("the {} law needs {name}", c.law.get_ref()),
                )
            })
        };
        match c.law.get_ref().as_str() {
            "hertz" => {
                let k = ctx.positive(
                    &required(&c.stiffness_n_per_mm_e, "stiffness_n_per_mm_e")?,
                    &f("stiffness_n_per_mm_e"),
                )?;
                let e = ctx.positive(&required(&c.exponent, "exponent")?, &f("exponent"))?;
                let params = HertzParams {
                    k: units::n_per_mm_pow(k, e),
                    e,
                    c_max,
                    d_max,
                };
                let analytic = match &c.geometry {
                    None => false,
                    Some(g) if g.get_ref() == "sampled" => false,
                    Some(g) if g.get_ref() == "analytic" => true,
                    Some(g) => {
                        return Err(ctx.err(
                            g.span(),
                            &f("geometry"),
                            format!("expected 'sampled' or 'analytic', found '{}'", g.get_ref()),
                        ))
                    }
                };
                if analytic {
                    let geometry = c.geometry.as_ref().expect("analytic is set by the key");
                    let mesh_of = |i: usize| {
                        spec.body[i]
                            .mesh
                            .as_ref()
                            .map(|m| m.get_ref().as_str())
                            .unwrap_or("")
                    };
                    let side = match mesh_of(si) {
                        "builtin:insert_medial" => Side::Medial,
                        "builtin:insert_lateral" => Side::Lateral,
                        other => return Err(ctx.err(geometry.span(), &f("geometry"), format!("'analytic' needs a built-in insert half (builtin:insert_medial or builtin:insert_lateral) as the sampled body; '{}' has '{other}' (geometry = \"sampled\" samples any mesh)", c.sampled.get_ref()))),
                    };
                    if mesh_of(ti) != "builtin:femoral_component" {
                        return Err(ctx.err(geometry.span(), &f("geometry"), format!("'analytic' needs the built-in femoral component (builtin:femoral_component) as the target; '{}' has '{}' (geometry = \"sampled\" samples any mesh)", c.target.get_ref(), mesh_of(ti))));
                    }
                    if !matches!(bodies[tb].motion, Motion::Fixed) {
                        return Err(ctx.err(
                            geometry.span(),
                            &f("geometry"),
                            format!(
                                "'analytic' needs a fixed target body ('{}' moves)",
                                c.target.get_ref()
                            ),
                        ));
                    }
                    if c.sampled_side.is_some() || c.grid_mm.is_some() {
                        return Err(ctx.err(geometry.span(), &f("geometry"), "'analytic' takes the insert half whole: sampled_side and grid_mm are for the sampled geometry"));
                    }
                    let ip = ImplantParams::default();
                    forces.push(Box::new(AnalyticHertz::new(
                        c.name.get_ref().clone(),
                        sb,
                        in_body,
                        tb,
                        parts[ti].in_body,
                        CondyleSurface::new(&ip, side),
                        InsertSurface::new(&ip, side),
                        params,
                        friction,
                    )));
                    continue;
                }
                let grid_mm = c
                    .grid_mm
                    .as_ref()
                    .map(|v| ctx.positive(v, &f("grid_mm")))
                    .transpose()?
                    .unwrap_or(1.0);
                // the grid and its candidate search are built once per insert surface, in its
                // mesh's frame, and moved rigidly to the part's place in its body
                let surface =
                    cache::hertz_surface(&smesh, &dir, grid_mm * units::MM).map_err(|m| {
                        ctx.err(
                            c.sampled.span(),
                            &f("sampled"),
                            format!("body '{}': {m}", c.sampled.get_ref()),
                        )
                    })?;
                let grid = surface.0.clone().mapped(|p| in_body.apply(p));
                let search = surface.1.moved(&in_body);
                let hc = HertzContact::new(
                    c.name.get_ref().clone(),
                    sb,
                    grid,
                    Some(search),
                    tb,
                    Target::Mesh(target_sdf()?),
                    Vec3::zeros(),
                    params,
                    friction,
                );
                forces.push(Box::new(hc));
            }
            "foundation" => {
                let e_mod =
                    ctx.positive(&required(&c.modulus_mpa, "modulus_mpa")?, &f("modulus_mpa"))?;
                let nu_s = required(&c.poisson, "poisson")?;
                let nu = ctx.finite(&nu_s, &f("poisson"))?;
                if !(0.0..0.5).contains(&nu) {
                    return Err(ctx.err(
                        nu_s.span(),
                        &f("poisson"),
                        format!("expected 0 ≤ ν < 0.5, found {nu}"),
                    ));
                }
                let h = ctx.positive(
                    &required(&c.layer_thickness_mm, "layer_thickness_mm")?,
                    &f("layer_thickness_mm"),
                )?;
                let mut centres = Vec::new();
                let mut areas = Vec::new();
                for t in 0..smesh.faces.len() {
                    let [a, b, cc] = smesh.tri(t);
                    let cr = (b - a).cross(&(cc - a));
                    if cr.normalize().dot(&dir) > 0.5 {
                        centres.push(in_body.apply(&((a + b + cc) / 3.0)));
                        areas.push(0.5 * cr.norm());
                    }
                }
                let mut fc = FoundationContact::new(
                    c.name.get_ref().clone(),
                    sb,
                    centres,
                    areas,
                    foundation_modulus(units::mpa(e_mod), nu, h * units::MM),
                    tb,
                    Target::Mesh(target_sdf()?),
                    Vec3::zeros(),
                );
                fc.c_max = c_max;
                fc.d_max = d_max;
                fc.friction = friction;
                forces.push(Box::new(fc));
            }
            other => {
                return Err(ctx.err(
                    c.law.span(),
                    &f("law"),
                    format!("expected 'hertz' or 'foundation', found '{other}'"),
                ))
            }
        }
    }
    // ---- frames and scenario
    let frame = |s: &Spanned<String>, field: &str| -> Result<(usize, Pose)> {
        let i = lookup(s, field)?;
        Ok((parts[i].body, parts[i].in_body))
    };
    let femur_frame = frame(&spec.model.femur_frame, "model.femur_frame")?;
    let tibia_frame = frame(&spec.model.tibia_frame, "model.tibia_frame")?;
    let side = spec.model.side.get_ref().clone();
    if side != "left" && side != "right" {
        return Err(ctx.err(
            spec.model.side.span(),
            "model.side",
            format!("expected 'left' or 'right', found '{side}'"),
        ));
    }
    if let Some(s) = &spec.scenario {
        if s.kind.get_ref() != "passive_flexion" {
            return Err(ctx.err(
                s.kind.span(),
                "scenario.kind",
                format!("expected 'passive_flexion', found '{}'", s.kind.get_ref()),
            ));
        }
        if !drives.iter().any(|d| &d.name == s.drive_joint.get_ref()) {
            return Err(ctx.err(
                s.drive_joint.span(),
                "scenario.drive_joint",
                format!(
                    "no driven revolute joint named '{}'",
                    s.drive_joint.get_ref()
                ),
            ));
        }
        ctx.positive(&s.step_deg, "scenario.step_deg")?;
        ctx.finite(&s.start_deg, "scenario.start_deg")?;
        ctx.finite(&s.end_deg, "scenario.end_deg")?;
    }
    let system = System::new(bodies, forces, constraints);
    system.prescribe(&mut assembly, 0.0);
    Ok(Model {
        l0_lines,
        variation: *variation,
        tray_normal,
        implant_tray,
        text: ctx.text.to_string(),
        name: spec.model.name.clone(),
        source: ctx.file.to_string(),
        source_hash: fnv1a(ctx.text),
        side,
        system,
        assembly,
        parts,
        drives,
        femur_frame,
        tibia_frame,
        scenario: spec.scenario.clone(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn geometry_caches_never_answer_for_a_dropped_mesh() {
        // many meshes created and dropped in turn: allocations get reused, the caches must not
        // hand one mesh's answers to another
        for k in 0..50 {
            let closed = Arc::new(crate::geometry::primitives::box_mesh(Vec3::repeat(
                0.01 + k as f64 * 1e-4,
            )));
            assert!(cache::check_closed(&closed, Path::new("box")).is_ok());
            let m = cache::unit_mass(&closed);
            let side = 0.01 + k as f64 * 1e-4;
            assert!(
                (m.mass_kg - side.powi(3)).abs() < 1e-15,
                "{k}: {} vs {}",
                m.mass_kg,
                side.powi(3)
            );
            drop(closed);
            let mut open = crate::geometry::primitives::box_mesh(Vec3::repeat(0.01));
            open.faces.pop();
            let open = Arc::new(open);
            assert!(
                cache::check_closed(&open, Path::new("open")).is_err(),
                "{k}: an open mesh passed as closed"
            );
        }
    }

    #[test]
    fn a_mesh_file_is_parsed_once_while_it_stays_the_same() {
        let dir = std::env::temp_dir().join(format!("genu-mesh-cache-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("box.obj");
        let obj = |side_mm: u32| {
            crate::geometry::primitives::box_mesh(Vec3::repeat(side_mm as f64 * 1e-3))
                .to_obj_mm("box")
        };
        let side = |m: &TriMesh| {
            m.vertices
                .iter()
                .map(|v| v.x)
                .fold(f64::NEG_INFINITY, f64::max)
                * 2.0
        };
        std::fs::write(&path, obj(10)).unwrap();
        let a = cache::file_mesh(&path, MeshUnit::Mm).unwrap();
        let b = cache::file_mesh(&path, MeshUnit::Mm).unwrap();
        assert!(Arc::ptr_eq(&a, &b), "the same file was parsed twice");
        assert!((side(&a) - 0.010).abs() < 1e-9, "{}", side(&a));
        // rewritten at once (the same clock tick: the time stamp cannot tell) with other bytes
        // of the same length: read and parsed again
        let other = obj(12);
        assert_eq!(
            other.len(),
            obj(10).len(),
            "test setup: the two files should have one length"
        );
        std::fs::write(&path, &other).unwrap();
        let c = cache::file_mesh(&path, MeshUnit::Mm).unwrap();
        assert!(
            (side(&c) - 0.012).abs() < 1e-9,
            "a changed file gave the old mesh: side {} m",
            side(&c)
        );
        // the same bytes written again: the mesh parsed before
        std::fs::write(&path, &other).unwrap();
        assert!(Arc::ptr_eq(
            &c,
            &cache::file_mesh(&path, MeshUnit::Mm).unwrap()
        ));
        // another unit is another mesh
        let m = cache::file_mesh(&path, MeshUnit::M).unwrap();
        assert!((side(&m) - 12.0).abs() < 1e-6, "{}", side(&m));
        // a file gone is an error, not the mesh it held
        std::fs::remove_file(&path).unwrap();
        assert!(cache::file_mesh(&path, MeshUnit::Mm).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
