//! The `[[contact]]` entries: a sampled body against a target body, under the Hertz law
//! ([`crate::force::contact_hertz`] on a height grid of the sampled mesh, or
//! [`crate::force::contact_analytic`] on the built-in implant's surfaces in closed form) or
//! the elastic-foundation law ([`crate::force::contact_ef`] on the sampled mesh's triangles).

use super::build::{Assembly, Builder, Forces};
use super::cache;
use super::spec::ContactSpec;
use super::validate::Ctx;
use crate::error::Result;
use crate::force::contact_analytic::AnalyticHertz;
use crate::force::contact_ef::{foundation_modulus, FoundationContact, MeshDistance};
use crate::force::contact_hertz::{HertzContact, HertzParams};
use crate::force::contact_sphere::SphereContact;
use crate::force::friction::Friction;
use crate::force::{ContactPair, ForceElement};
use crate::geometry::implant::{ImplantParams, Side};
use crate::geometry::implant_surface::{CondyleSurface, InsertSurface};
use crate::geometry::mesh::{edge_adjacency, TriMesh};
use crate::geometry::query::MeshSdf;
use crate::geometry::target::Target;
use crate::geometry::trochlea::TrochleaSurface;
use crate::math::Vec3;
use crate::mech::{BodyId, Motion, Pose};
use crate::units;
use std::path::Path;
use std::sync::Arc;
use toml::Spanned;

/// A contact entry with what every law shares resolved: its bodies, meshes, sampling
/// direction, friction and damping.
struct Pair<'a> {
    /// `contact[i]`.
    i: usize,
    c: &'a ContactSpec,
    /// The sampled and target file bodies (indices in `spec.body`).
    si: usize,
    ti: usize,
    /// Their rigid bodies.
    sb: BodyId,
    tb: BodyId,
    /// The sampled mesh (one side of a plane, if `sampled_side` says so) and the target's.
    smesh: Arc<TriMesh>,
    tmesh: Arc<TriMesh>,
    /// The sampled part's frame in its rigid body's.
    body_from_part: Pose,
    /// The sampling direction (unit, the sampled mesh's frame).
    dir: Vec3,
    friction: Option<Friction>,
    /// Largest damping coefficient (N·s/m) and the depth over which it ramps in (m).
    c_max: f64,
    d_max: f64,
}

impl Pair<'_> {
    fn field(&self, k: &str) -> String {
        format!("contact[{}].{k}", self.i)
    }

    /// The element's name and bodies.
    fn contact_pair(&self) -> ContactPair {
        ContactPair {
            name: self.c.name.get_ref().clone(),
            body_a: self.sb,
            body_b: self.tb,
        }
    }
}

/// Adds the file's contacts to `forces`.
pub(super) fn add(b: &Builder, asm: &Assembly, forces: &mut Forces) -> Result<()> {
    let ctx = b.ctx;
    for (i, c) in b.spec.contact.iter().enumerate() {
        forces.claim(ctx, &c.name, &format!("contact[{i}].name"))?;
        if c.geometry.as_ref().is_some_and(|g| g.get_ref() == "sphere") {
            forces.list.push(sphere(b, asm, i, c)?);
            continue;
        }
        let p = pair(b, asm, i, c)?;
        let element = match c.law.get_ref().as_str() {
            "hertz" => hertz(b, asm, &p)?,
            "foundation" => foundation(b, asm, &p)?,
            other => {
                return Err(ctx.err(
                    c.law.span(),
                    &p.field("law"),
                    format!("expected 'hertz' or 'foundation', found '{other}'"),
                ))
            }
        };
        forces.list.push(element);
    }
    Ok(())
}

/// What each of the file's contacts samples (see [`super::ContactSide`]).
pub(super) fn sides(b: &Builder) -> Result<Vec<super::ContactSide>> {
    let ctx = b.ctx;
    b.spec
        .contact
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let f = |k: &str| format!("contact[{i}].{k}");
            let side = match &c.sampled_side {
                None => None,
                Some(s) => {
                    let point = units::mm(ctx.v3(&s.point_mm, &f("sampled_side.point_mm"))?);
                    let normal = Vec3::from(ctx.v3(&s.normal, &f("sampled_side.normal"))?);
                    Some((point, normal.normalize()))
                }
            };
            Ok(super::ContactSide {
                contact: c.name.get_ref().clone(),
                sampled: c.sampled.get_ref().clone(),
                side,
            })
        })
        .collect()
}

/// The file parts of `c`'s sampled and target bodies, refused when they are welded into one
/// body (they could not touch).
fn bodies_apart(
    b: &Builder,
    asm: &Assembly,
    c: &ContactSpec,
    f: &dyn Fn(&str) -> String,
) -> Result<(usize, usize)> {
    let si = b.lookup(&c.sampled, &f("sampled"))?;
    let ti = b.lookup(&c.target, &f("target"))?;
    if asm.parts[si].body == asm.parts[ti].body {
        return Err(b.ctx.err(
            c.target.span(),
            &f("target"),
            "sampled and target bodies are welded together: they cannot touch",
        ));
    }
    Ok((si, ti))
}

/// That a target mesh is closed, or an open surface consistently oriented (which side is
/// outside is then its winding's); `path` names it in the message. Returns whether it is
/// closed.
fn check_target_surface(
    b: &Builder,
    c: &ContactSpec,
    field: &str,
    tmesh: &Arc<crate::geometry::mesh::TriMesh>,
    path: &str,
) -> Result<bool> {
    if cache::check_closed(tmesh, Path::new(path)).is_ok() {
        return Ok(true);
    }
    cache::check_oriented(tmesh, Path::new(path)).map_err(|e| {
        b.ctx.err(
            c.target.span(),
            field,
            format!("{e} (a contact target must be closed, or an open surface with consistent orientation)"),
        )
    })?;
    Ok(false)
}

/// `contact[i]`'s bodies, meshes, direction, friction and damping.
fn pair<'a>(b: &Builder, asm: &Assembly, i: usize, c: &'a ContactSpec) -> Result<Pair<'a>> {
    let ctx = b.ctx;
    let f = |k: &str| format!("contact[{i}].{k}");
    let (si, ti) = bodies_apart(b, asm, c, &f)?;
    let smesh = asm.parts[si].mesh.clone().ok_or_else(|| {
        ctx.err(
            c.sampled.span(),
            &f("sampled"),
            format!("body '{}' has no mesh to sample", c.sampled.get_ref()),
        )
    })?;
    // a surface wound inconsistently samples the wrong side where its triangles face away
    // from the sample direction (they are skipped), and an edge of three triangles has no side
    let sampled_path = b.spec.body[si]
        .mesh
        .as_ref()
        .map(|m| m.get_ref().clone())
        .unwrap_or_default();
    cache::check_oriented(&smesh, Path::new(&sampled_path)).map_err(|e| {
        ctx.err(
            c.sampled.span(),
            &f("sampled"),
            format!("{e} (a sampled surface must be consistently oriented, its triangles facing the target)"),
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
    let tmesh = asm.parts[ti].mesh.clone().ok_or_else(|| {
        ctx.err(
            c.target.span(),
            &f("target"),
            format!("body '{}' has no mesh", c.target.get_ref()),
        )
    })?;
    let Some(sd) = &c.sample_direction else {
        return Err(ctx.err(
            c.sampled.span(),
            &f("sample_direction"),
            "a sampled contact needs sample_direction (the sampled surface's side facing the target)",
        ));
    };
    let dir = Vec3::from(ctx.v3(sd, &f("sample_direction"))?);
    if dir.norm() < 1e-12 {
        return Err(ctx.err(
            sd.span(),
            &f("sample_direction"),
            "expected a non-zero direction",
        ));
    }
    let dir = dir.normalize();
    let (friction, c_max, d_max) = law_terms(ctx, c, &f)?;
    Ok(Pair {
        i,
        c,
        si,
        ti,
        sb: asm.parts[si].body,
        tb: asm.parts[ti].body,
        smesh,
        tmesh,
        body_from_part: asm.parts[si].body_from_part,
        dir,
        friction,
        c_max,
        d_max,
    })
}

/// A contact's friction, C_max and δ_max (SI).
fn law_terms(
    ctx: &Ctx,
    c: &ContactSpec,
    f: &dyn Fn(&str) -> String,
) -> Result<(Option<Friction>, f64, f64)> {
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
    Ok((friction, c_max, d_max))
}

/// A law's parameter that the file must give.
fn required(ctx: &Ctx, p: &Pair, v: &Option<Spanned<f64>>, name: &str) -> Result<Spanned<f64>> {
    v.clone().ok_or_else(|| {
        ctx.err(
            p.c.law.span(),
            &p.field(name),
            format!("the {} law needs {name}", p.c.law.get_ref()),
        )
    })
}

/// The target's distance structure, for the sampled contacts (the analytic one needs none): a
/// closed mesh, or an open surface (real implant CAD often ships only the articular surface)
/// consistently oriented and facing the sampled body.
fn target_sdf(b: &Builder, asm: &Assembly, p: &Pair) -> Result<Arc<MeshSdf>> {
    let (ctx, c) = (b.ctx, p.c);
    let f = |k: &str| p.field(k);
    let target_path = b.spec.body[p.ti]
        .mesh
        .as_ref()
        .map(|m| m.get_ref().clone())
        .unwrap_or_default();
    let sdf = cache::sdf(&p.tmesh, &asm.parts[p.ti].body_from_part);
    if !check_target_surface(b, c, &f("target"), &p.tmesh, &target_path)? {
        // the sampled surface must lie on the surface's outward side: most of its vertices
        // (up to 256 of them, evenly spread) are outside. Not its centre: a conforming
        // insert's dish wraps the condyle, so the mean of its points can lie inside it.
        let step = (p.smesh.vertices.len() / 256).max(1);
        let (mut outside, mut inside) = (0usize, 0usize);
        for v in p.smesh.vertices.iter().step_by(step) {
            let world = asm.states[asm.parts[p.si].body]
                .world_from_body
                .apply(&asm.parts[p.si].body_from_part.apply(v));
            let local = asm.states[asm.parts[p.ti].body]
                .world_from_body
                .inverse_apply(&world);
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
}

/// A Hertz contact: on the built-in implant's analytic surfaces, or on the sampled mesh's
/// height grid against the target mesh.
fn hertz(b: &Builder, asm: &Assembly, p: &Pair) -> Result<Box<dyn ForceElement>> {
    let (ctx, c) = (b.ctx, p.c);
    let f = |k: &str| p.field(k);
    let k = ctx.positive(
        &required(ctx, p, &c.stiffness_n_per_mm_e, "stiffness_n_per_mm_e")?,
        &f("stiffness_n_per_mm_e"),
    )?;
    let e = ctx.positive(&required(ctx, p, &c.exponent, "exponent")?, &f("exponent"))?;
    let params = HertzParams {
        k: units::n_per_mm_pow(k, e),
        e,
        c_max: p.c_max,
        d_max: p.d_max,
    };
    let analytic_key = match &c.geometry {
        None => None,
        Some(g) if g.get_ref() == "sampled" => None,
        Some(g) if g.get_ref() == "analytic" => Some(g),
        Some(g) => {
            return Err(ctx.err(
                g.span(),
                &f("geometry"),
                format!("expected 'sampled' or 'analytic', found '{}'", g.get_ref()),
            ))
        }
    };
    if let Some(d) = &c.distance {
        return Err(ctx.err(d.span(), &f("distance"), "distance is the foundation's: the hertz law's sampled depth is the smooth distance already"));
    }
    if let (Some(g), Some(_)) = (&c.island_guard, analytic_key) {
        return Err(ctx.err(g.span(), &f("island_guard"), "island_guard guards a mesh contact's candidate lists (geometry = \"sampled\", or the foundation law): the analytic geometry has none"));
    }
    if let Some(geometry) = analytic_key {
        return analytic(b, asm, p, params, geometry);
    }
    let grid_mm = c
        .grid_mm
        .as_ref()
        .map(|v| ctx.positive(v, &f("grid_mm")))
        .transpose()?
        .unwrap_or(1.0);
    // the grid and its candidate search are built once per insert surface, in its
    // mesh's frame, and moved rigidly to the part's place in its body
    let surface = cache::hertz_surface(&p.smesh, &p.dir, grid_mm * units::MM).map_err(|m| {
        // a grid too coarse or too fine is the grid_mm's to change, where one is given
        match c.grid_mm.as_ref().filter(|_| m.contains("grid_mm")) {
            Some(g) => ctx.err(
                g.span(),
                &f("grid_mm"),
                format!("body '{}': {m}", c.sampled.get_ref()),
            ),
            None => ctx.err(
                c.sampled.span(),
                &f("sampled"),
                format!("body '{}': {m}", c.sampled.get_ref()),
            ),
        }
    })?;
    let grid = surface.0.clone().mapped(|x| p.body_from_part.apply(x));
    let search = surface.1.moved(&p.body_from_part);
    let search = match c.island_guard.as_ref().is_some_and(|g| *g.get_ref()) {
        true => search.with_island_guard(),
        false => search,
    };
    let hc = HertzContact::new(
        p.contact_pair(),
        grid,
        Some(search),
        Target::Mesh(target_sdf(b, asm, p)?),
        Vec3::zeros(),
        params,
        p.friction,
    );
    Ok(Box::new(hc))
}

/// The Hertz law on the built-in insert half's and femoral component's closed forms.
/// `geometry` is the entry's `geometry = "analytic"` (its errors point there).
fn analytic(
    b: &Builder,
    asm: &Assembly,
    p: &Pair,
    params: HertzParams,
    geometry: &Spanned<String>,
) -> Result<Box<dyn ForceElement>> {
    let (ctx, c, spec) = (b.ctx, p.c, b.spec);
    let f = |k: &str| p.field(k);
    let mesh_of = |i: usize| {
        spec.body[i]
            .mesh
            .as_ref()
            .map(|m| m.get_ref().as_str())
            .unwrap_or("")
    };
    let (design, side) = match mesh_of(p.si)
        .strip_prefix("builtin:")
        .and_then(crate::model::builtin_insert)
    {
        Some((design, Some(side))) => (design, side),
        _ => return Err(ctx.err(geometry.span(), &f("geometry"), format!("'analytic' needs a built-in insert half (builtin:insert_medial or builtin:insert_lateral, or a design's: builtin:insert_mp_medial, builtin:insert_uc_lateral, …) as the sampled body; '{}' has '{}' (geometry = \"sampled\" samples any mesh)", c.sampled.get_ref(), mesh_of(p.si)))),
    };
    if mesh_of(p.ti) != "builtin:femoral_component" {
        return Err(ctx.err(geometry.span(), &f("geometry"), format!("'analytic' needs the built-in femoral component (builtin:femoral_component) as the target; '{}' has '{}' (geometry = \"sampled\" samples any mesh)", c.target.get_ref(), mesh_of(p.ti))));
    }
    if !matches!(asm.bodies[p.tb].motion, Motion::Fixed) {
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
    for i in [p.si, p.ti] {
        if b.spec.body[i]
            .mesh_mirror
            .as_ref()
            .is_some_and(|m| *m.get_ref())
        {
            return Err(ctx.err(geometry.span(), &f("geometry"), format!("'analytic' takes the built-in parts as they are: body '{}' is mirrored (mesh_mirror; a mirrored model's medial-pivot insert has no closed form), use geometry = \"sampled\"", b.spec.body[i].name.get_ref())));
        }
    }
    let scale = implant_scale(b, p.ti, geometry.span(), &f("geometry"), "'analytic'")?;
    if implant_scale(b, p.si, geometry.span(), &f("geometry"), "'analytic'")? != scale {
        return Err(ctx.err(geometry.span(), &f("geometry"), format!("'analytic' needs the insert half scaled as the femoral component ('{}' and '{}' have different mesh_scale)", c.sampled.get_ref(), c.target.get_ref())));
    }
    let ip = ImplantParams {
        insert_design: crate::geometry::insert_design::InsertDesign::named(design),
        ..ImplantParams::default()
    }
    .scaled(scale);
    Ok(Box::new(AnalyticHertz::new(
        p.contact_pair(),
        p.body_from_part,
        asm.parts[p.ti].body_from_part,
        CondyleSurface::new(&ip, side),
        InsertSurface::new(&ip, side),
        params,
        p.friction,
    )))
}

/// An elastic-foundation contact: a spring per sampled triangle facing the target.
fn foundation(b: &Builder, asm: &Assembly, p: &Pair) -> Result<Box<dyn ForceElement>> {
    let (ctx, c) = (b.ctx, p.c);
    let f = |k: &str| p.field(k);
    let e_mod = ctx.positive(
        &required(ctx, p, &c.modulus_mpa, "modulus_mpa")?,
        &f("modulus_mpa"),
    )?;
    let nu_s = required(ctx, p, &c.poisson, "poisson")?;
    let nu = ctx.finite(&nu_s, &f("poisson"))?;
    if !(0.0..0.5).contains(&nu) {
        return Err(ctx.err(
            nu_s.span(),
            &f("poisson"),
            format!("expected 0 ≤ ν < 0.5, found {nu}"),
        ));
    }
    let h = ctx.positive(
        &required(ctx, p, &c.layer_thickness_mm, "layer_thickness_mm")?,
        &f("layer_thickness_mm"),
    )?;
    let mut centres = Vec::new();
    let mut areas = Vec::new();
    let mut faces = Vec::new();
    for t in 0..p.smesh.faces.len() {
        let [a, b, cc] = p.smesh.tri(t);
        let cr = (b - a).cross(&(cc - a));
        if cr.normalize().dot(&p.dir) > 0.5 {
            centres.push(p.body_from_part.apply(&((a + b + cc) / 3.0)));
            areas.push(0.5 * cr.norm());
            faces.push(p.smesh.faces[t]);
        }
    }
    let distance = match c.distance.as_ref().map(|d| (d, d.get_ref().as_str())) {
        None | Some((_, "smooth")) => MeshDistance::Smooth,
        Some((_, "flat")) => MeshDistance::Flat,
        Some((d, other)) => {
            return Err(ctx.err(
                d.span(),
                &f("distance"),
                format!("expected 'smooth' or 'flat', found '{other}'"),
            ))
        }
    };
    let target = match c.geometry.as_ref().map(|g| (g, g.get_ref().as_str())) {
        None | Some((_, "sampled")) => Target::Mesh(target_sdf(b, asm, p)?),
        Some((g, "analytic")) => {
            if let Some(d) = &c.distance {
                return Err(ctx.err(d.span(), &f("distance"), "the condyle's closed form gives the exact depth: distance is for a mesh target (geometry = \"sampled\")"));
            }
            analytic_condyle(b, asm, p, g, &centres)?
        }
        Some((g, other)) => {
            return Err(ctx.err(
                g.span(),
                &f("geometry"),
                format!("expected 'sampled' or 'analytic', found '{other}'"),
            ))
        }
    };
    let mut fc = FoundationContact::new(
        p.contact_pair(),
        centres,
        areas,
        foundation_modulus(units::mpa(e_mod), nu, h * units::MM),
        target,
        Vec3::zeros(),
    )
    .with_neighbours(edge_adjacency(&faces))
    .with_distance(distance);
    if c.island_guard.as_ref().is_some_and(|g| *g.get_ref()) {
        fc = fc.with_island_guard();
    }
    fc.c_max = p.c_max;
    fc.d_max = p.d_max;
    fc.friction = p.friction;
    fc.layer = h * units::MM;
    Ok(Box::new(fc))
}

/// The foundation's target in closed form: the built-in femoral component's condyle on the
/// side of the sampled elements (their mean's z in the component's frame: + the `medial`
/// condyle of genu's left-knee frames), the depth the distance to its exact surface.
fn analytic_condyle(
    b: &Builder,
    asm: &Assembly,
    p: &Pair,
    geometry: &Spanned<String>,
    centres: &[Vec3],
) -> Result<Target> {
    let (ctx, c, spec) = (b.ctx, p.c, b.spec);
    let f = |k: &str| p.field(k);
    let target_mesh = spec.body[p.ti]
        .mesh
        .as_ref()
        .map(|m| format!("'{}'", m.get_ref()))
        .unwrap_or("no mesh".into());
    if target_mesh != "'builtin:femoral_component'" {
        return Err(ctx.err(geometry.span(), &f("geometry"), format!("'analytic' needs the built-in femoral component (builtin:femoral_component) as the target; '{}' has {target_mesh} (geometry = \"sampled\" measures against any mesh)", c.target.get_ref())));
    }
    if spec.body[p.ti]
        .mesh_mirror
        .as_ref()
        .is_some_and(|m| *m.get_ref())
    {
        return Err(ctx.err(geometry.span(), &f("geometry"), format!("'analytic' takes the built-in femoral component as it is: '{}' is mirrored (mesh_mirror; the component is symmetric: leave it unmirrored)", c.target.get_ref())));
    }
    if centres.is_empty() {
        return Err(ctx.err(
            c.sampled.span(),
            &f("sampled"),
            "no triangle of the sampled mesh faces sample_direction: no foundation elements",
        ));
    }
    // the elements' mean, from the sampled body's COM frame to the component's frame
    let mean = centres.iter().sum::<Vec3>() / centres.len() as f64;
    let world = asm.states[p.sb].world_from_body.apply(&mean);
    let in_target = asm.parts[p.ti]
        .body_from_part
        .inverse_apply(&asm.states[p.tb].world_from_body.inverse_apply(&world));
    let side = if in_target.z >= 0.0 {
        Side::Medial
    } else {
        Side::Lateral
    };
    let scale = implant_scale(b, p.ti, geometry.span(), &f("geometry"), "'analytic'")?;
    Ok(Target::Condyle {
        surface: CondyleSurface::new(&ImplantParams::default().scaled(scale), side),
        frame: asm.parts[p.ti].body_from_part,
    })
}

/// The isotropic scale of file body `i`'s built-in implant part (its `mesh_scale`, 1 without
/// one): the closed forms (`what`) scale with the mesh, so a scale that differs by axis is
/// refused at `span` (the contact's `geometry`, or its `target`).
fn implant_scale(
    b: &Builder,
    i: usize,
    span: std::ops::Range<usize>,
    field: &str,
    what: &str,
) -> Result<f64> {
    let Some(v) = &b.spec.body[i].mesh_scale else {
        return Ok(1.0);
    };
    let [x, y, z] = v.get_ref().0;
    if x == y && y == z {
        Ok(x)
    } else {
        Err(b.ctx.err(
            span,
            field,
            format!(
                "{what} takes an implant scaled alike along its three axes; body '{}' has mesh_scale [{x}, {y}, {z}]",
                b.spec.body[i].name.get_ref()
            ),
        ))
    }
}

/// A sphere on the sampled body against the target under the Hertz (IMPACT) law: the target
/// `builtin:trochlea` in closed form (at its mesh_scale), any other target's mesh as its
/// distance (closed, or an open surface facing the sphere).
fn sphere(b: &Builder, asm: &Assembly, i: usize, c: &ContactSpec) -> Result<Box<dyn ForceElement>> {
    let ctx = b.ctx;
    let f = |k: &str| format!("contact[{i}].{k}");
    if c.law.get_ref() != "hertz" {
        return Err(ctx.err(
            c.law.span(),
            &f("law"),
            format!(
                "a sphere contact takes the 'hertz' law, found '{}'",
                c.law.get_ref()
            ),
        ));
    }
    let Some(sp) = &c.sphere else {
        return Err(ctx.err(
            c.geometry.as_ref().map(|g| g.span()).unwrap_or(0..0),
            &f("sphere"),
            "geometry = \"sphere\" needs sphere = { centre_mm, radius_mm } on the sampled body",
        ));
    };
    for (given, name) in [
        (c.sample_direction.is_some(), "sample_direction"),
        (c.sampled_side.is_some(), "sampled_side"),
        (c.grid_mm.is_some(), "grid_mm"),
        (c.island_guard.is_some(), "island_guard"),
    ] {
        if given {
            return Err(ctx.err(
                c.name.span(),
                &f(name),
                format!(
                    "a sphere contact has no sampled surface: {name} is for the sampled geometry"
                ),
            ));
        }
    }
    let (si, ti) = bodies_apart(b, asm, c, &f)?;
    let (sb, tb) = (asm.parts[si].body, asm.parts[ti].body);
    let centre = asm.parts[si]
        .body_from_part
        .apply(&units::mm(ctx.v3(&sp.centre_mm, &f("sphere.centre_mm"))?));
    let radius = ctx.positive(&sp.radius_mm, &f("sphere.radius_mm"))? * units::MM;
    let k = ctx.positive(
        &c.stiffness_n_per_mm_e.clone().ok_or_else(|| {
            ctx.err(
                c.law.span(),
                &f("stiffness_n_per_mm_e"),
                "the hertz law needs stiffness_n_per_mm_e",
            )
        })?,
        &f("stiffness_n_per_mm_e"),
    )?;
    let e = ctx.positive(
        &c.exponent
            .clone()
            .ok_or_else(|| ctx.err(c.law.span(), &f("exponent"), "the hertz law needs exponent"))?,
        &f("exponent"),
    )?;
    let (friction, c_max, d_max) = law_terms(ctx, c, &f)?;
    let target_mesh = b.spec.body[ti].mesh.as_ref().map(|m| m.get_ref().as_str());
    let target = if target_mesh == Some("builtin:trochlea") {
        let s = implant_scale(
            b,
            ti,
            c.target.span(),
            &f("target"),
            "the trochlea's closed form",
        )?;
        Target::Trochlea {
            surface: TrochleaSurface::default().scaled(s),
            frame: asm.parts[ti].body_from_part,
        }
    } else {
        let tmesh = asm.parts[ti].mesh.clone().ok_or_else(|| {
            ctx.err(
                c.target.span(),
                &f("target"),
                format!("body '{}' has no mesh", c.target.get_ref()),
            )
        })?;
        check_target_surface(b, c, &f("target"), &tmesh, target_mesh.unwrap_or_default())?;
        Target::Mesh(cache::sdf(&tmesh, &asm.parts[ti].body_from_part))
    };
    // the sphere must start outside the target, or it would be pushed through
    let world = asm.states[sb].world_from_body.apply(&centre);
    let local = asm.states[tb].world_from_body.inverse_apply(&world);
    if let Some(q) = target.query(&local, f64::INFINITY, None, false) {
        if q.sd < 0.0 {
            return Err(ctx.err(
                sp.centre_mm.span(),
                &f("sphere.centre_mm"),
                format!(
                    "the sphere's centre lies {:.2} mm inside '{}' at assembly",
                    -q.sd * 1e3,
                    c.target.get_ref()
                ),
            ));
        }
    }
    Ok(Box::new(SphereContact {
        name: c.name.get_ref().clone(),
        body_a: sb,
        centre,
        radius,
        body_b: tb,
        target,
        k: units::n_per_mm_pow(k, e),
        e,
        c_max,
        d_max,
        friction,
    }))
}
