//! The file's `[[body]]` entries: their geometry, mass properties and pose at assembly
//! ([`raw_bodies`]), then welded by fixed joints into the system's rigid bodies ([`weld`]).

use super::build::{Assembly, Builder};
use super::cache;
use super::spec::{BodySpec, ModelSpec};
use super::validate::Ctx;
use super::Part;
use crate::error::Result;
use crate::geometry::mesh::{MeshUnit, TriMesh};
use crate::geometry::mesh_report::{unit_for_extent, unit_name, unit_symbol};
use crate::math::{Mat3, Vec3};
use crate::mech::{Body, BodyId, BodyState, Motion, Pose};
use crate::units;
use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

/// A body of the file as given, before welding.
pub(super) struct RawBody {
    pub name: String,
    pub motion: Motion,
    pub fixed: bool,
    /// Body frame in the world at assembly.
    pub world_from_body: Pose,
    pub mesh: Option<Arc<TriMesh>>,
    pub mass: f64,
    /// Centre of mass in the body frame (m).
    pub com: Vec3,
    /// Inertia about the centre of mass, body axes (kg·m²).
    pub inertia: Mat3,
    /// Whether the geometry is a shape to show (a `mesh`, not an `ellipsoid_mm`).
    pub shown: bool,
}

/// Every `[[body]]` of the file, and the map from their names to their indices.
pub(super) fn raw_bodies(
    ctx: &Ctx,
    spec: &ModelSpec,
) -> Result<(Vec<RawBody>, HashMap<String, usize>)> {
    let mut raws: Vec<RawBody> = Vec::new();
    let mut index: HashMap<String, usize> = HashMap::new();
    for (i, b) in spec.body.iter().enumerate() {
        let raw = raw_body(ctx, i, b, &index)?;
        index.insert(raw.name.clone(), i);
        raws.push(raw);
    }
    Ok((raws, index))
}

/// `body[i]`, checked against the names before it.
fn raw_body(ctx: &Ctx, i: usize, b: &BodySpec, index: &HashMap<String, usize>) -> Result<RawBody> {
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
    let mut mesh = mesh_of(ctx, i, b, unit)?;
    if b.mesh_mirror.as_ref().is_some_and(|m| *m.get_ref()) {
        mesh = match mesh {
            Some(m) => Some(cache::mirrored(&m)),
            None => {
                return Err(ctx.err(
                    b.mesh_mirror.as_ref().map_or(0..0, |m| m.span()),
                    &f("mesh_mirror"),
                    "mesh_mirror mirrors a mesh: give the body a mesh",
                ))
            }
        };
    }
    if let Some(sv) = &b.mesh_scale {
        let scale = ctx.v3(sv, &f("mesh_scale"))?;
        if let Some(x) = scale.iter().find(|x| !(**x > 0.0 && **x <= 1e3)) {
            return Err(ctx.err(
                sv.span(),
                &f("mesh_scale"),
                format!("expected three factors in (0, 1000], found {x}"),
            ));
        }
        mesh = match (mesh, &b.mesh) {
            (Some(m), Some(_)) => Some(cache::scaled(&m, scale)),
            _ => return Err(ctx.err(
                sv.span(),
                &f("mesh_scale"),
                "mesh_scale scales a mesh: give the body a mesh (an ellipsoid takes its semi-axes)",
            )),
        };
    }
    let (mass, com, inertia) = mass_of(ctx, i, b, &mesh)?;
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
    Ok(RawBody {
        name,
        motion: if fixed { Motion::Fixed } else { Motion::Free },
        fixed,
        world_from_body: pose,
        shown: b.mesh.is_some(),
        mesh,
        mass,
        com,
        inertia,
    })
}

/// `body[i]`'s geometry: a mesh (built-in or a file, shared process-wide), an ellipsoid, or
/// none.
fn mesh_of(ctx: &Ctx, i: usize, b: &BodySpec, unit: MeshUnit) -> Result<Option<Arc<TriMesh>>> {
    let f = |k: &str| format!("body[{i}].{k}");
    Ok(match (&b.mesh, &b.ellipsoid_mm) {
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
                    ctx.err(
                        m.span(),
                        &f("mesh"),
                        format!(
                            "unknown built-in mesh '{bname}': expected one of {}",
                            super::BUILTIN_MESHES.join(", ")
                        ),
                    )
                })?
            } else {
                let mesh = cache::file_mesh(&ctx.base.join(s), unit)
                    .map_err(|e| ctx.err(m.span(), &f("mesh"), e.to_string()))?;
                // a file in metres read as mm (or the other way) is a thousandfold off in
                // every length, force and mass: refused where its size says so
                let across = mesh
                    .bounding_box()
                    .map_or(0.0, |(lo, hi)| (hi - lo).max() / unit.to_m());
                if let Some(guess) = unit_for_extent(across).filter(|&g| g != unit) {
                    return Err(ctx.err(m.span(), &f("mesh"), format!(
                        "'{s}' is {across:.3} {} across: a knee part that size is in {}, and read in {} it would be a thousandfold off; give the body mesh_unit = \"{}\" (`genu check-mesh` reports on a mesh)",
                        unit_symbol(unit),
                        unit_name(guess),
                        unit_name(unit),
                        unit_symbol(guess)
                    )));
                }
                mesh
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
    })
}

/// `body[i]`'s mass (kg), centre of mass (m) and inertia (kg·m²), from its geometry and its
/// mass or density; none for a visual body.
fn mass_of(
    ctx: &Ctx,
    i: usize,
    b: &BodySpec,
    mesh: &Option<Arc<TriMesh>>,
) -> Result<(f64, Vec3, Mat3)> {
    let f = |k: &str| format!("body[{i}].{k}");
    Ok(if b.visual {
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
        match (&b.density_kg_m3, &b.mass_kg, mesh) {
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
    })
}

/// The rigid bodies: each file body welded to its root by fixed joints (`parent_of`), the
/// composite's mass, centre of mass and inertia summed over its members, its frame the
/// root's axes at the composite's centre of mass; then the ground.
pub(super) fn weld(b: &Builder, raws: &[RawBody], parent_of: &[Option<usize>]) -> Result<Assembly> {
    let (ctx, spec) = (b.ctx, b.spec);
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
                .map(|&i| raws[i].mass * raws[i].world_from_body.apply(&raws[i].com))
                .sum::<Vec3>()
                / mass
        } else {
            raws[r].world_from_body.p
        };
        let rot = raws[r].world_from_body.r;
        let mut inertia_w = Mat3::zeros();
        for &i in &members {
            let b = &raws[i];
            let iw = b.world_from_body.r * b.inertia * b.world_from_body.r.transpose();
            let d = b.world_from_body.apply(&b.com) - com_w;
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
            let body_from_part = pose.inverse().compose(&raws[i].world_from_body);
            parts[i] = Some(Part {
                name: raws[i].name.clone(),
                body: BodyId(k),
                body_from_part,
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
    let ground = BodyId(bodies.len());
    bodies.push(Body {
        name: "ground".into(),
        mass_kg: 0.0,
        inertia_kg_m2: Mat3::zeros(),
        motion: Motion::Fixed,
        dof: None,
    });
    assembly.push(BodyState::at_rest(Pose::identity()));
    Ok(Assembly {
        parts,
        bodies,
        states: assembly,
        ground,
        roots,
    })
}

/// Refuses a free rigid body without mass (once the drives have made their bodies
/// prescribed).
pub(super) fn check_free_masses(b: &Builder, asm: &Assembly) -> Result<()> {
    for (k, body) in asm.bodies.iter().enumerate() {
        if matches!(body.motion, Motion::Free) && body.mass_kg <= 0.0 {
            let i = asm.roots[k];
            return Err(b.ctx.err(
                b.spec.body[i].name.span(),
                &format!("body[{i}].mass_kg"),
                format!(
                    "free body '{}' has no mass: give it density_kg_m3 or mass_kg, or weld it \
                     to a body that has",
                    body.name
                ),
            ));
        }
    }
    Ok(())
}
