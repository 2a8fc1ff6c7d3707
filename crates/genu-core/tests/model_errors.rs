//! Model-file validation: every kind of mistake is reported as `file:line:col: field: what
//! was expected`, one test per kind, asserting the message.

use genu_core::model::Model;
use std::path::Path;

const BASE: &str = r#"[model]
name = "small"
side = "left"
femur_frame = "femur"
tibia_frame = "tibia"

[world]
gravity_m_s2 = [0.0, -9.81, 0.0]

[[body]]
name = "femur"
motion = "fixed"
ellipsoid_mm = [20.0, 20.0, 20.0]
density_kg_m3 = 1000

[[body]]
name = "tibia"
ellipsoid_mm = [30.0, 5.0, 30.0]
mass_kg = 1.0
position_mm = [0.0, -25.0, 0.0]

[[ligament]]
name = "lig"
stiffness_n_per_strain = 2000.0
origin = { body = "femur", point_mm = [0.0, 0.0, 20.0] }
insertion = { body = "tibia", point_mm = [0.0, -20.0, 20.0] }
reference_strain = 0.03

[[contact]]
name = "c"
law = "hertz"
sampled = "tibia"
target = "femur"
sample_direction = [0.0, 1.0, 0.0]
stiffness_n_per_mm_e = 1000.0
exponent = 1.5
"#;

fn load(text: &str) -> Result<Model, String> {
    Model::from_str(text, "small.toml", Path::new(".")).map_err(|e| e.to_string())
}

fn err(from: &str, to: &str) -> String {
    assert!(BASE.contains(from), "test setup: {from}");
    load(&BASE.replacen(from, to, 1))
        .err()
        .expect("expected an error")
}

/// The error of the shipped model (as `tka.toml`) with its first `from` replaced by `to`.
fn shipped_err(from: &str, to: &str) -> String {
    let shipped = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/models/tka_balancing.toml"),
    )
    .unwrap();
    assert!(shipped.contains(from), "test setup: {from}");
    Model::from_str(&shipped.replacen(from, to, 1), "tka.toml", Path::new("."))
        .err()
        .map(|e| e.to_string())
        .expect("expected an error")
}

/// A temporary folder of mesh files for a test, removed when dropped (also when an assertion
/// fails).
struct MeshFolder(std::path::PathBuf);

impl MeshFolder {
    /// A folder named after the test holding `files` (name, contents).
    fn new(test: &str, files: &[(&str, &[u8])]) -> MeshFolder {
        let dir = std::env::temp_dir().join(format!("genu-{test}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for (name, bytes) in files {
            std::fs::write(dir.join(name), bytes).unwrap();
        }
        MeshFolder(dir)
    }

    /// `text` loaded with its mesh paths relative to the folder.
    fn load(&self, text: &str) -> Result<Model, String> {
        Model::from_str(text, "small.toml", &self.0).map_err(|e| e.to_string())
    }
}

impl Drop for MeshFolder {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// BASE with the femur's ellipsoid replaced by `mesh`, shown only (no mass properties, so it
/// may be open).
fn femur_surface(mesh: &str) -> String {
    BASE.replacen(
        "ellipsoid_mm = [20.0, 20.0, 20.0]\ndensity_kg_m3 = 1000",
        &format!("mesh = \"{mesh}\"\nvisual = true"),
        1,
    )
}

/// The smallest clearance of the model's contacts at its assembly (m).
fn clearance(m: &Model) -> f64 {
    let mut workspace = genu_core::mech::Workspace::new(&m.system);
    m.system
        .clearance(&mut workspace, &m.assembly)
        .unwrap_or(f64::INFINITY)
}

#[test]
fn the_base_model_loads() {
    let m = load(BASE).unwrap();
    assert_eq!(m.system.ndof, 6);
    assert_eq!(m.system.forces.len(), 3);
}

#[test]
fn unknown_body_name() {
    let e = err(
        r#"insertion = { body = "tibia""#,
        r#"insertion = { body = "tibai""#,
    );
    assert_eq!(e, "small.toml:26:22: ligament[0].insertion.body: unknown body 'tibai': the file defines femur, tibia");
}

#[test]
fn duplicate_names() {
    let e = err(r#"name = "tibia""#, r#"name = "femur""#);
    assert_eq!(
        e,
        "small.toml:17:8: body[1].name: duplicate body name 'femur'"
    );
    let e = err(r#"name = "c""#, r#"name = "lig""#);
    assert_eq!(
        e,
        "small.toml:30:8: contact[0].name: duplicate force element name 'lig'"
    );
}

#[test]
fn missing_mesh_file() {
    let e = err(
        r#"ellipsoid_mm = [20.0, 20.0, 20.0]"#,
        r#"mesh = "no/such.obj""#,
    );
    assert!(
        e.starts_with("small.toml:13:8: body[0].mesh: ") && e.contains("no/such.obj: No such file"),
        "{e}"
    );
    assert!(e.contains("No such file"), "{e}");
}

#[test]
fn unknown_builtin_mesh() {
    let e = err(
        r#"ellipsoid_mm = [20.0, 20.0, 20.0]"#,
        r#"mesh = "builtin:patella""#,
    );
    assert!(
        e.starts_with(
            "small.toml:13:8: body[0].mesh: unknown built-in mesh 'patella': expected one of"
        ),
        "{e}"
    );
}

#[test]
fn unreadable_and_open_meshes() {
    let folder = MeshFolder::new(
        "model-errors",
        &[
            ("bad.stl", b"not an stl at all"),
            // a single triangle: readable but open
            ("open.obj", b"v 0 0 0\nv 10 0 0\nv 0 10 0\nf 1 2 3\n"),
            ("flat.obj", b"v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n"),
        ],
    );
    let with = |mesh: &str| {
        folder
            .load(&BASE.replacen(
                "ellipsoid_mm = [20.0, 20.0, 20.0]",
                &format!("mesh = \"{mesh}\""),
                1,
            ))
            .err()
            .unwrap()
    };
    let e = with("bad.stl");
    assert!(
        e.starts_with("small.toml:13:8: body[0].mesh: ")
            && e.contains("bad.stl: not an STL file: 17 bytes"),
        "{e}"
    );
    let e = with("open.obj");
    assert!(
        e.starts_with("small.toml:13:8: body[0].mesh: open.obj: mesh is open: 3 boundary edges"),
        "{e}"
    );
    assert!(e.ends_with("(needed for mass properties)"), "{e}");
    let e = with("flat.obj");
    assert!(
        e.contains("triangle 1 is degenerate (zero area, vertices 1 2 3)"),
        "{e}"
    );
}

#[test]
fn non_finite_numbers() {
    let e = err(
        "stiffness_n_per_strain = 2000.0",
        "stiffness_n_per_strain = nan",
    );
    assert_eq!(
        e,
        "small.toml:24:26: ligament[0].stiffness_n_per_strain: expected a finite number, found NaN"
    );
    let e = err(
        "position_mm = [0.0, -25.0, 0.0]",
        "position_mm = [0.0, inf, 0.0]",
    );
    assert_eq!(
        e,
        "small.toml:20:15: body[1].position_mm: expected finite numbers, found inf"
    );
}

#[test]
fn non_positive_stiffness_mass_density() {
    let e = err(
        "stiffness_n_per_strain = 2000.0",
        "stiffness_n_per_strain = -5.0",
    );
    assert_eq!(e, "small.toml:24:26: ligament[0].stiffness_n_per_strain: expected a positive number, found -5");
    let e = err("mass_kg = 1.0", "mass_kg = 0.0");
    assert_eq!(
        e,
        "small.toml:19:11: body[1].mass_kg: expected a positive number, found 0"
    );
    let e = err("density_kg_m3 = 1000", "density_kg_m3 = -1000.0");
    assert_eq!(
        e,
        "small.toml:14:17: body[0].density_kg_m3: expected a positive number, found -1000"
    );
    let e = err(
        "stiffness_n_per_mm_e = 1000.0",
        "stiffness_n_per_mm_e = 0.0",
    );
    assert_eq!(
        e,
        "small.toml:35:24: contact[0].stiffness_n_per_mm_e: expected a positive number, found 0"
    );
}

#[test]
fn wrong_types_unknown_and_missing_fields() {
    let e = err("mass_kg = 1.0", "mass_kg = \"heavy\"");
    assert!(
        e.starts_with(
            "small.toml:19:11: body[1].mass_kg: invalid type: string \"heavy\", expected f64"
        ),
        "{e}"
    );
    let e = err("mass_kg = 1.0", "mass_g = 1.0");
    assert!(
        e.starts_with(
            "small.toml:19:1: body[1].mass_g: unknown field `mass_g`, expected one of `name`"
        ),
        "{e}"
    );
    let e = err("law = \"hertz\"\n", "");
    assert!(
        e.starts_with("small.toml:29:1: contact[0]: missing field `law`"),
        "{e}"
    );
    let e = err("[[body]]\nname = \"tibia\"", "[[body]\nname = \"tibia\"");
    assert!(e.starts_with("small.toml:16:"), "{e}");
}

#[test]
fn semantic_mistakes() {
    let e = err("motion = \"fixed\"", "motion = \"glued\"");
    assert_eq!(
        e,
        "small.toml:12:10: body[0].motion: expected 'free' or 'fixed', found 'glued'"
    );
    let e = err(
        "reference_strain = 0.03",
        "zero_load_length_mm = 20.0\nreference_strain = 0.03",
    );
    assert_eq!(e, "small.toml:23:8: ligament[0].zero_load_length_mm: expected exactly one of zero_load_length_mm or reference_strain");
    let e = err("law = \"hertz\"", "law = \"glue\"");
    assert_eq!(
        e,
        "small.toml:31:7: contact[0].law: expected 'hertz' or 'foundation', found 'glue'"
    );
    let e = err(
        "ellipsoid_mm = [30.0, 5.0, 30.0]\nmass_kg = 1.0",
        "visual = true",
    );
    assert_eq!(e, "small.toml:17:8: body[1].mass_kg: free body 'tibia' has no mass: give it density_kg_m3 or mass_kg, or weld it to a body that has");
}

/// A UV sphere of radius `r` mm as OBJ text (one vertex per pole); `lower_only` keeps only
/// the triangles below the equator (an open cap); `flip` gives outward normals.
fn sphere_obj(r: f64, lower_only: bool, flip: bool) -> String {
    let (nt, np) = (24usize, 48usize);
    let mut s = format!("v 0 {r} 0\n");
    for i in 1..nt {
        let th = std::f64::consts::PI * i as f64 / nt as f64;
        for j in 0..np {
            let ph = 2.0 * std::f64::consts::PI * j as f64 / np as f64;
            s.push_str(&format!(
                "v {} {} {}\n",
                r * th.sin() * ph.cos(),
                r * th.cos(),
                r * th.sin() * ph.sin()
            ));
        }
    }
    s.push_str(&format!("v 0 {} 0\n", -r));
    let (top, bottom) = (1, 2 + (nt - 1) * np);
    let ring = |i: usize, j: usize| 2 + (i - 1) * np + (j % np);
    let mut tris = Vec::new();
    for j in 0..np {
        if !lower_only {
            tris.push([top, ring(1, j), ring(1, j + 1)]);
        }
        tris.push([bottom, ring(nt - 1, j + 1), ring(nt - 1, j)]);
    }
    for i in 1..nt - 1 {
        if lower_only && i < nt / 2 {
            continue;
        }
        for j in 0..np {
            let (a, b, c, d) = (
                ring(i, j),
                ring(i + 1, j),
                ring(i + 1, j + 1),
                ring(i, j + 1),
            );
            tris.push([a, b, c]);
            tris.push([a, c, d]);
        }
    }
    for t in tris {
        let t = if flip { [t[0], t[2], t[1]] } else { t };
        s.push_str(&format!("f {} {} {}\n", t[0], t[1], t[2]));
    }
    s
}

#[test]
fn an_open_target_surface_works_like_the_closed_one_and_must_face_the_sampled_body() {
    let (ball, cap, inward) = (
        sphere_obj(20.0, false, true),
        sphere_obj(20.0, true, true),
        sphere_obj(20.0, true, false),
    );
    let folder = MeshFolder::new(
        "open-target",
        &[
            ("ball.obj", ball.as_bytes()),
            ("cap.obj", cap.as_bytes()),
            ("cap_inward.obj", inward.as_bytes()),
        ],
    );
    let with = |mesh: &str| folder.load(&femur_surface(mesh));
    let (closed, open) = (with("ball.obj").unwrap(), with("cap.obj").unwrap());
    let (c0, c1) = (clearance(&closed), clearance(&open));
    // the tibia's top sits 20 mm below the centre: 0 gap at the pole less the facet sagitta
    assert!(
        c0.abs() < 1e-3 && (c0 - c1).abs() < 1e-12,
        "closed {c0} vs open {c1}"
    );
    let e = with("cap_inward.obj").err().unwrap();
    assert!(
        e.contains("faces away from 'tibia'") && e.contains("reverse the triangles' winding"),
        "{e}"
    );
}

#[test]
fn a_sampled_side_that_keeps_nothing_or_has_no_normal() {
    let at = "sample_direction = [0.0, 1.0, 0.0]\nstiffness";
    // the tibia's ellipsoid spans ±30 mm along x: nothing lies beyond x = 40 mm
    let e = err(at, "sample_direction = [0.0, 1.0, 0.0]\nsampled_side = { point_mm = [40.0, 0.0, 0.0], normal = [1.0, 0.0, 0.0] }\nstiffness");
    assert_eq!(e, "small.toml:35:29: contact[0].sampled_side: no triangle of body 'tibia' lies on the normal's side of this plane (its own frame, mm)");
    let e = err(at, "sample_direction = [0.0, 1.0, 0.0]\nsampled_side = { point_mm = [0.0, 0.0, 0.0], normal = [0.0, 0.0, 0.0] }\nstiffness");
    assert_eq!(
        e,
        "small.toml:35:55: contact[0].sampled_side.normal: expected a non-zero direction"
    );
    // half of the ellipsoid samples (the contact loads)
    let text = BASE.replacen(at, "sample_direction = [0.0, 1.0, 0.0]\nsampled_side = { point_mm = [0.0, 0.0, 0.0], normal = [1.0, 0.0, 0.0] }\nstiffness", 1);
    assert!(load(&text).is_ok());
}

/// An open target's orientation is judged by the sampled surface's points, not by their
/// mean: a dish conforming to a ball (an insert under a condyle) has its mean point inside
/// the ball, 1 mm under its surface all over.
#[test]
fn an_open_target_is_checked_against_the_sampled_surface_not_its_centre() {
    // the dish: the lower half of a 21 mm sphere, its normals towards the centre (up)
    let (cap, inward, dish) = (
        sphere_obj(20.0, true, true),
        sphere_obj(20.0, true, false),
        sphere_obj(21.0, true, false),
    );
    let folder = MeshFolder::new(
        "open-dish",
        &[
            ("cap.obj", cap.as_bytes()),
            ("cap_inward.obj", inward.as_bytes()),
            ("dish.obj", dish.as_bytes()),
        ],
    );
    let with = |cap: &str| {
        let text = femur_surface(cap)
            .replacen("[[ligament]]", "[[body]]\nname = \"dish\"\nmesh = \"dish.obj\"\nvisual = true\n\n[[joint]]\nname = \"dish_on_tibia\"\ntype = \"fixed\"\nparent = \"tibia\"\nchild = \"dish\"\n\n[[ligament]]", 1)
            .replacen("sampled = \"tibia\"", "sampled = \"dish\"", 1);
        folder.load(&text)
    };
    let m = with("cap.obj").unwrap_or_else(|e| panic!("{e}"));
    // 1 mm clear at the bottom, less the facets' sagitta
    let clear = clearance(&m);
    assert!((clear - 1e-3).abs() < 0.1e-3, "clearance {clear} m");
    let e = with("cap_inward.obj").err().unwrap();
    assert!(e.contains("faces away from 'dish'"), "{e}");
}

/// `[[joint]]` between the femur and the tibia of the base model, before its ligament.
fn with_joint(joint: &str) -> String {
    BASE.replacen("[[ligament]]", &format!("[[joint]]\nname = \"j\"\nparent = \"femur\"\nchild = \"tibia\"\n{joint}\n\n[[ligament]]"), 1)
}

#[test]
fn each_joint_type_builds_its_equations() {
    for (kind, extra, equations) in [
        ("spherical", "", 3),
        ("revolute", "axis = [0.0, 0.0, 1.0]\n", 5),
        ("prismatic", "axis = [0.0, 1.0, 0.0]\n", 5),
        ("planar", "axis = [0.0, 0.0, 1.0]\n", 3),
        ("point_on_line", "axis = [0.0, 0.0, 1.0]\n", 2),
    ] {
        let text = with_joint(&format!(
            "type = \"{kind}\"\norigin_mm = [0.0, -10.0, 0.0]\n{extra}"
        ));
        let model = load(&text).unwrap_or_else(|e| panic!("{kind}: {e}"));
        assert_eq!(model.system.constraint_count(), equations, "{kind}");
    }
}

fn err_of(text: &str) -> String {
    load(text).err().expect("expected an error")
}

#[test]
fn joint_mistakes_are_reported_with_line_and_field() {
    let e = err_of(&with_joint(
        "type = \"hinge\"\norigin_mm = [0.0, -10.0, 0.0]",
    ));
    assert!(
        e.contains("joint[0].type")
            && e.contains(
                "expected 'fixed', 'revolute', 'spherical', 'prismatic', 'planar' or 'point_on_line', found 'hinge'"
            ),
        "{e}"
    );
    assert!(e.starts_with("small.toml:"), "{e}");
    let e = err_of(&with_joint(
        "type = \"planar\"\norigin_mm = [0.0, -10.0, 0.0]",
    ));
    assert!(
        e.contains("joint[0].axis") && e.contains("a planar joint needs the plane's normal (axis)"),
        "{e}"
    );
    let e = err_of(&with_joint("type = \"prismatic\""));
    assert!(
        e.contains("joint[0].origin_mm") && e.contains("a prismatic joint needs origin_mm"),
        "{e}"
    );
    let e = err_of(&with_joint(
        "type = \"spherical\"\norigin_mm = [0.0, -10.0, 0.0]\naxis = [0.0, 0.0, 1.0]",
    ));
    assert!(
        e.contains("joint[0].axis") && e.contains("a spherical joint has no axis"),
        "{e}"
    );
    let e = err_of(&with_joint("type = \"prismatic\"\norigin_mm = [0.0, -10.0, 0.0]\naxis = [0.0, 1.0, 0.0]\ndrive = { profile = \"quintic\", from_deg = 0.0, to_deg = 10.0, start_s = 0.0, end_s = 1.0 }"));
    assert!(
        e.contains("joint[0].drive")
            && e.contains("only a revolute joint can be driven, this one is prismatic"),
        "{e}"
    );
    let e = err_of(&with_joint(
        "type = \"planar\"\norigin_mm = [0.0, -10.0, 0.0]\naxis = [0.0, 0.0, 0.0]",
    ));
    assert!(
        e.contains("joint[0].axis") && e.contains("expected a non-zero axis"),
        "{e}"
    );
}

/// A scenario whose angles a run could not hold (a step so small, or an end so far, that the
/// rows would fill memory), or that runs backwards, is refused where the file says so, before
/// anything is allocated.
#[test]
fn a_scenario_too_long_or_backwards_is_refused_at_its_line() {
    let load = shipped_err;
    assert_eq!(
        load("step_deg = 1.0", "step_deg = 1e-9"),
        "tka.toml:210:12: scenario.step_deg: 5° to 110° by 1e-9° would be 1.05e11 rows; at most 100000: take a larger step"
    );
    let e = load("end_deg = 110.0", "end_deg = 1e11");
    assert!(
        e == "tka.toml:210:12: scenario.step_deg: 5° to 1e11° by 1° would be 1e11 rows; at most 100000: take a larger step",
        "{e}"
    );
    // beyond any number a model has, before any count
    let e = load("step_deg = 1.0", "step_deg = 1e-300");
    assert!(
        e.contains("1e-300 is smaller than any quantity a knee model has"),
        "{e}"
    );
    assert_eq!(
        load("end_deg = 110.0", "end_deg = 4.0"),
        "tka.toml:209:11: scenario.end_deg: expected an end at or above start_deg (5°), found 4°"
    );
}

/// A 3-vector with more (or fewer) than three entries is refused where it stands; it used to
/// be read as its first three.
#[test]
fn a_three_vector_of_another_length_is_refused() {
    assert_eq!(
        err(
            "gravity_m_s2 = [0.0, -9.81, 0.0]",
            "gravity_m_s2 = [-9.81, 0, 0, 7, \"junk\"]"
        ),
        "small.toml:8:16: world.gravity_m_s2: invalid length 5, expected an array of three numbers"
    );
    assert_eq!(
        err(
            "position_mm = [0.0, -25.0, 0.0]",
            "position_mm = [0.0, -25.0]"
        ),
        "small.toml:20:15: body[1].position_mm: invalid length 2, expected an array of three numbers"
    );
}

/// An `anterior` along the tray normal leaves no medial–lateral axis: refused at its value
/// (it was accepted, and the run failed later as a "non-finite state" with no location).
#[test]
fn an_anterior_along_the_tray_normal_is_refused() {
    let e = shipped_err(
        "anterior = [0.9961947, -0.0871557, 0.0]",
        "anterior = [0.0871557, 0.9961947, 0.0]",
    );
    assert_eq!(
        e,
        "tka.toml:220:12: implant.anterior: expected a direction across implant.tray_normal, found one along it"
    );
}

/// A drive longer than the simulated-time budget is refused at its `end_s` (a run would
/// otherwise integrate on for days with no output).
#[test]
fn a_drive_beyond_the_time_budget_is_refused() {
    let e = shipped_err("end_s = 10.5 }", "end_s = 1e9 }");
    assert_eq!(
        e,
        "tka.toml:122:87: joint[5].drive.end_s: 1e9 s is more simulated time than a run may have (at most 3600 s)"
    );
}

/// A sampled grid too fine for its budget is refused at its `grid_mm`, before the grid is
/// allocated (1e-9 mm asked for ≈ 10¹⁵ nodes).
#[test]
fn a_grid_beyond_its_budget_is_refused_at_grid_mm() {
    let e = err("exponent = 1.5\n", "exponent = 1.5\ngrid_mm = 1e-9\n");
    assert!(
        e.starts_with("small.toml:37:11: contact[0].grid_mm: body 'tibia': the sampled surface"),
        "{e}"
    );
    assert!(
        e.contains("grid nodes; at most 4e6: take a larger grid_mm"),
        "{e}"
    );
}

/// Columns count characters, not bytes: an error after a non-ASCII name points at the
/// character an editor shows.
#[test]
fn columns_count_characters() {
    let line = "insertion = { body = \"tïbïa\", point_mm = [0.0, -20.0, 20.0], x = 1 }";
    let e = err(
        "insertion = { body = \"tibia\", point_mm = [0.0, -20.0, 20.0] }",
        line,
    );
    let col = line[..line.find("x =").unwrap()].chars().count() + 1;
    // two characters of two bytes each before it
    assert_eq!((col, line.find("x =").unwrap() + 1), (62, 64));
    assert!(
        e.starts_with(&format!(
            "small.toml:26:{col}: ligament[0].insertion.x: unknown field"
        )),
        "{e}"
    );
}

/// A finite number beyond any a knee model has (a fuzzer's 2.9e204 mm ellipsoid, whose mass
/// properties overflowed to infinite loads) or a positive one too small is refused where it
/// stands.
#[test]
fn numbers_beyond_a_knee_model_s_range_are_refused() {
    assert_eq!(
        err(
            "ellipsoid_mm = [20.0, 20.0, 20.0]",
            "ellipsoid_mm = [2.9e204, 20.0, 20.0]"
        ),
        "small.toml:13:16: body[0].ellipsoid_mm: 2.9e204 is beyond ±1e12, larger than any quantity a knee model has (check its unit)"
    );
    assert_eq!(
        err("mass_kg = 1.0", "mass_kg = 1e-300"),
        "small.toml:19:11: body[1].mass_kg: 1e-300 is smaller than any quantity a knee model has (at least 1e-12 in the field's unit)"
    );
    let e = err(
        "stiffness_n_per_strain = 2000.0",
        "stiffness_n_per_strain = 5e15",
    );
    assert!(
        e.ends_with(
            "5e15 is beyond ±1e12, larger than any quantity a knee model has (check its unit)"
        ),
        "{e}"
    );
}

/// A mesh whose size says it is in the other unit — a 40 mm ball written in metres and read
/// as mm, or written in mm and read as metres — is refused at its `mesh` field with the unit
/// to give; read in its unit it loads.
#[test]
fn a_mesh_in_the_other_unit_is_refused() {
    let (metres, mm) = (sphere_obj(0.02, false, true), sphere_obj(20.0, false, true));
    let folder = MeshFolder::new(
        "mesh-unit",
        &[
            ("ball_m.obj", metres.as_bytes()),
            ("ball_mm.obj", mm.as_bytes()),
        ],
    );
    let with = |mesh: &str, unit: &str| {
        folder.load(&femur_surface(mesh).replacen(
            "visual = true",
            &format!("visual = true\nmesh_unit = \"{unit}\""),
            1,
        ))
    };
    assert_eq!(
        with("ball_m.obj", "mm").err().unwrap(),
        "small.toml:13:8: body[0].mesh: 'ball_m.obj' is 0.040 mm across: a knee part that size is in metres, and read in mm it would be a thousandfold off; give the body mesh_unit = \"m\" (`genu check-mesh` reports on a mesh)"
    );
    let e = with("ball_mm.obj", "m").err().unwrap();
    assert!(
        e.contains("'ball_mm.obj' is 40.000 m across: a knee part that size is in mm")
            && e.ends_with(
                "give the body mesh_unit = \"mm\" (`genu check-mesh` reports on a mesh)"
            ),
        "{e}"
    );
    let (a, b) = (
        with("ball_m.obj", "m").unwrap(),
        with("ball_mm.obj", "mm").unwrap(),
    );
    assert!((clearance(&a) - clearance(&b)).abs() < 1e-12);
}

/// A sampled surface with a triangle wound against its neighbours (it would face away from
/// the sample direction and be skipped) is refused at the contact's `sampled` field; wound
/// consistently it loads and touches.
#[test]
fn a_sampled_surface_wound_inconsistently_is_refused() {
    // a 40 × 40 mm plate of 4 × 4 quads facing +y, 5 mm above its frame
    let plate = |flip_one: bool| {
        let mut s = String::new();
        for i in 0..5 {
            for j in 0..5 {
                s.push_str(&format!(
                    "v {} 5 {}\n",
                    -20.0 + 10.0 * i as f64,
                    -20.0 + 10.0 * j as f64
                ));
            }
        }
        let v = |i: usize, j: usize| 1 + 5 * i + j;
        let mut first = true;
        for i in 0..4 {
            for j in 0..4 {
                let (a, b, c, d) = (v(i, j), v(i + 1, j), v(i + 1, j + 1), v(i, j + 1));
                if flip_one && first {
                    s.push_str(&format!("f {a} {c} {d}\n"));
                    first = false;
                } else {
                    s.push_str(&format!("f {a} {d} {c}\n"));
                }
                s.push_str(&format!("f {a} {c} {b}\n"));
            }
        }
        s
    };
    let (good, bad) = (plate(false), plate(true));
    let folder = MeshFolder::new(
        "sampled-winding",
        &[
            ("plate.obj", good.as_bytes()),
            ("plate_bad.obj", bad.as_bytes()),
        ],
    );
    let with = |mesh: &str| {
        let text = BASE
            .replacen("[[ligament]]", &format!("[[body]]\nname = \"plate\"\nmesh = \"{mesh}\"\nvisual = true\nposition_mm = [0.0, -25.0, 0.0]\n\n[[joint]]\nname = \"weld\"\ntype = \"fixed\"\nparent = \"tibia\"\nchild = \"plate\"\n\n[[ligament]]"), 1)
            .replacen("sampled = \"tibia\"", "sampled = \"plate\"", 1);
        folder.load(&text)
    };
    let e = with("plate_bad.obj").err().unwrap();
    assert!(
        e.contains(": contact[0].sampled: plate_bad.obj: edge between vertices")
            && e.contains("is used twice in the same direction")
            && e.ends_with("(a sampled surface must be consistently oriented, its triangles facing the target)"),
        "{e}"
    );
    let m = with("plate.obj").unwrap();
    // the plate's top is at y = −20 mm, the femur's ball reaches down to −20 mm
    assert!(clearance(&m).abs() < 1e-4, "{}", clearance(&m));
}

/// BASE with a controller holding the tibia's centre 2 mm lower over a second, through one
/// muscle from the femur to the tibia.
fn with_muscle(controller: &str, muscle: &str) -> String {
    format!(
        "{BASE}\n[[controller]]\nname = \"quad\"\nsensor = {{ body = \"tibia\", point_mm = [0.0, 0.0, 0.0] }}\nsetpoint = {{ profile = \"quintic\", by_mm = -2.0, start_s = 0.0, end_s = 1.0 }}\nkp_n_per_mm = 1.0\nki_n_per_mm_s = 0.5\nkd_n_s_per_mm = 0.1\n{controller}\n[[muscle]]\nname = \"m1\"\ncontroller = \"quad\"\npcsa_mm2 = 500.0\norigin = {{ body = \"femur\", point_mm = [0.0, 15.0, 0.0] }}\ninsertion = {{ body = \"tibia\", point_mm = [0.0, 3.0, 0.0] }}\n{muscle}"
    )
}

#[test]
fn a_controller_and_its_muscles_build_one_group_with_its_integral() {
    let m = load(&with_muscle("", "")).unwrap();
    assert_eq!(m.system.naux(), 1);
    let names = m.system.output_names();
    for n in [
        "quad_pid_error_mm",
        "quad_pid_force_N",
        "quad_pid_clamped",
        "quad_wrap_N",
        "quad_m1_N",
    ] {
        assert!(names.iter().any(|x| x == n), "{n} in {names:?}");
    }
    // the dynamic integrator takes it (a short run; the quasi-static solver refuses it)
    let mut it = genu_core::solve::dynamic::Integrator::new(
        &m.system,
        0.0,
        m.assembly.clone(),
        genu_core::solve::dynamic::DynamicOptions::default(),
    );
    it.advance_to(&m.system, 0.05, "muscle").unwrap();
    assert!(it.aux[0].is_finite());
}

#[test]
fn muscle_and_controller_mistakes_are_reported_at_their_fields() {
    let e =
        load(&with_muscle("", "").replacen("controller = \"quad\"", "controller = \"quads\"", 1))
            .err()
            .expect("expected an error");
    assert!(
        e.contains("muscle[0].controller: no controller named 'quads'"),
        "{e}"
    );
    let e = load(&with_muscle("", "").replacen("pcsa_mm2 = 500.0", "pcsa_mm2 = 0.0", 1))
        .err()
        .expect("expected an error");
    assert!(
        e.contains("muscle[0].pcsa_mm2: ") && e.contains("positive"),
        "{e}"
    );
    let e = load(&with_muscle("", "").replacen(
        "sensor = { body = \"tibia\"",
        "sensor = { body = \"pelvis\"",
        1,
    ))
    .err()
    .expect("expected an error");
    assert!(
        e.contains("controller[0].sensor.body: ") && e.contains("pelvis"),
        "{e}"
    );
    // a second controller that no muscle names
    let idle = "[[controller]]\nname = \"idle\"\nsensor = { body = \"tibia\", point_mm = [0.0, 0.0, 0.0] }\nsetpoint = { profile = \"quintic\", by_mm = 1.0, start_s = 0.0, end_s = 1.0 }\nkp_n_per_mm = 1.0\nki_n_per_mm_s = 0.0\nkd_n_s_per_mm = 0.0\n";
    let e = load(&with_muscle(idle, ""))
        .err()
        .expect("expected an error");
    assert!(
        e.contains("controller[1].name: controller 'idle' drives no muscle"),
        "{e}"
    );
    let e = load(&with_muscle("", "").replacen("end_s = 1.0 }", "end_s = 0.0 }", 1))
        .err()
        .expect("expected an error");
    assert!(
        e.contains("controller[0].setpoint.end_s: expected a time after start_s"),
        "{e}"
    );
    let e = load(&with_muscle("", "").replacen("kp_n_per_mm = 1.0", "kp_n_per_mm = -1.0", 1))
        .err()
        .expect("expected an error");
    assert!(e.contains("controller[0].kp_n_per_mm: "), "{e}");
}

/// A muscle's wrapping cylinder: built when its segment's ends lie outside it; its mistakes
/// (an end inside at assembly, an unknown sense, a segment the path lacks, a zero axis) are
/// reported at their fields.
#[test]
fn a_muscles_wrap_is_checked_at_its_fields() {
    let wrap = |r: &str, sense: &str, extra: &str| {
        with_muscle(
            "",
            &format!("wrap = {{ body = \"femur\", centre_mm = [10.0, -5.0, 0.0], axis = [0.0, 0.0, 1.0], radius_mm = {r}, sense = \"{sense}\"{extra} }}\n"),
        )
    };
    assert!(load(&wrap("5.0", "+axis", "")).is_ok());
    let e = load(&wrap("21.0", "+axis", "")).err().expect("an error");
    assert!(
        e.contains("muscle[0].wrap.radius_mm: the wrapping segment's end (path point 1) lies inside the cylinder at assembly: 19.72 mm from its axis, radius 21.00 mm"),
        "{e}"
    );
    let e = load(&wrap("5.0", "cw", "")).err().expect("an error");
    assert!(
        e.contains("muscle[0].wrap.sense: expected \"+axis\" or \"-axis\", found 'cw'"),
        "{e}"
    );
    let e = load(&wrap("5.0", "-axis", ", segment = 1"))
        .err()
        .expect("an error");
    assert!(
        e.contains(
            "muscle[0].wrap.segment: expected a segment from 0 to 0 (the path has 1), found 1"
        ),
        "{e}"
    );
    let e =
        load(&wrap("5.0", "-axis", "").replace("axis = [0.0, 0.0, 1.0]", "axis = [0.0, 0.0, 0.0]"))
            .err()
            .expect("an error");
    assert!(
        e.contains("muscle[0].wrap.axis: expected a non-zero direction"),
        "{e}"
    );
}

/// A muscle's wrapping ellipsoid: built from its centre and semi-axes (a frame of its own
/// optional); its mistakes — an unknown shape, a cylinder's field on it, no semi-axes, one
/// not positive, an end inside at assembly — are reported at their fields.
#[test]
fn a_muscles_wrapping_ellipsoid_is_checked_at_its_fields() {
    let wrap = |fields: &str| {
        with_muscle(
            "",
            &format!("wrap = {{ body = \"femur\", centre_mm = [10.0, -5.0, 0.0]{fields} }}\n"),
        )
    };
    let m = load(&wrap(
        ", shape = \"ellipsoid\", semi_axes_mm = [5.0, 6.0, 7.0], rotation_deg = [0.0, 0.0, 30.0]",
    ))
    .unwrap();
    assert!(m.system.output_names().iter().any(|n| n == "quad_wrap_N"));
    let refused = |fields: &str, message: &str| {
        let e = load(&wrap(fields)).err().expect("an error");
        assert!(e.contains(&format!("muscle[0].wrap.{message}")), "{e}");
    };
    let ell = ", shape = \"ellipsoid\"";
    refused(
        ", shape = \"torus\", semi_axes_mm = [5.0, 6.0, 7.0]",
        "shape: expected \"cylinder\" or \"ellipsoid\", found 'torus'",
    );
    refused(
        &format!("{ell}, semi_axes_mm = [5.0, 6.0, 7.0], radius_mm = 5.0"),
        "radius_mm: an ellipsoid takes semi_axes_mm, rotation_deg: radius_mm is for the other shape",
    );
    refused(ell, "semi_axes_mm: an ellipsoid needs semi_axes_mm");
    refused(
        ", semi_axes_mm = [5.0, 6.0, 7.0]",
        "semi_axes_mm: a cylinder takes axis, radius_mm, sense: semi_axes_mm is for the other shape",
    );
    refused(
        &format!("{ell}, semi_axes_mm = [5.0, 0.0, 7.0]"),
        "semi_axes_mm: expected three positive lengths, found 0",
    );
    refused(
        &format!("{ell}, semi_axes_mm = [25.0, 25.0, 25.0]"),
        "semi_axes_mm: the wrapping segment's start (path point 0) lies inside the ellipsoid at assembly: at [-10.00, 20.00, 0.00] mm in its frame, (x/a)² + (y/b)² + (z/c)² = 0.800 (outside > 1)",
    );
    // a cylinder without its radius
    refused(
        ", axis = [0.0, 0.0, 1.0], sense = \"+axis\"",
        "radius_mm: a cylinder needs axis, radius_mm and sense",
    );
}

/// A foundation's `geometry`: an unknown value is refused (it was once ignored), and the
/// closed form needs the built-in femoral component as the target.
#[test]
fn a_foundations_geometry_is_checked() {
    let ef = "law = \"foundation\"\nmodulus_mpa = 648\npoisson = 0.46\nlayer_thickness_mm = 10";
    let e = err("law = \"hertz\"", &format!("{ef}\ngeometry = \"exact\""));
    assert!(
        e.contains("contact[0].geometry: expected 'sampled' or 'analytic', found 'exact'"),
        "{e}"
    );
    let e = err("law = \"hertz\"", &format!("{ef}\ngeometry = \"analytic\""));
    assert!(
        e.contains("contact[0].geometry: 'analytic' needs the built-in femoral component (builtin:femoral_component) as the target; 'femur' has no mesh"),
        "{e}"
    );
}

/// A foundation's `distance`: `smooth` or `flat`, nothing else, and not on the hertz law
/// (whose sampled depth is the smooth distance already); so is its island guard.
#[test]
fn a_foundations_distance_is_checked() {
    let ef = "law = \"foundation\"\nmodulus_mpa = 648\npoisson = 0.46\nlayer_thickness_mm = 10";
    let e = err("law = \"hertz\"", &format!("{ef}\ndistance = \"exact\""));
    assert!(
        e.contains("contact[0].distance: expected 'smooth' or 'flat', found 'exact'"),
        "{e}"
    );
    assert!(e.starts_with("small.toml:35:12: "), "the place: {e}");
    let e = err("law = \"hertz\"", "law = \"hertz\"\ndistance = \"flat\"");
    assert!(
        e.contains("contact[0].distance: distance is the foundation's"),
        "{e}"
    );
    // the island guard: a mesh contact's (foundation or sampled hertz), not the analytic
    // geometry's; a boolean
    load(&BASE.replacen("law = \"hertz\"", "law = \"hertz\"\nisland_guard = true", 1))
        .expect("the sampled hertz contact takes the island guard");
    let e = shipped_err(
        "geometry = \"analytic\"",
        "geometry = \"analytic\"\nisland_guard = true",
    );
    assert!(
        e.contains("island_guard: island_guard guards a mesh contact's candidate lists")
            && e.contains("the analytic geometry has none"),
        "{e}"
    );
    let e = err("law = \"hertz\"", &format!("{ef}\nisland_guard = 1"));
    assert!(e.contains("island_guard"), "{e}");
}

/// `mesh_scale`: three positive factors on a body with a mesh; an ellipsoid is refused, and
/// an analytic contact refuses an implant scaled differently along its axes.
#[test]
fn mesh_scale_is_checked() {
    let e = err(
        "ellipsoid_mm = [30.0, 5.0, 30.0]",
        "ellipsoid_mm = [30.0, 5.0, 30.0]\nmesh_scale = [1.0, 1.0, 1.0]",
    );
    assert!(
        e.contains("body[1].mesh_scale: mesh_scale scales a mesh"),
        "{e}"
    );
    let e = shipped_err(
        "mesh = \"builtin:femoral_component\"",
        "mesh = \"builtin:femoral_component\"\nmesh_scale = [1.2, 0.0, 1.2]",
    );
    assert!(
        e.contains("mesh_scale: expected three factors in (0, 1000], found 0"),
        "{e}"
    );
    let e = shipped_err(
        "mesh = \"builtin:femoral_component\"",
        "mesh = \"builtin:femoral_component\"\nmesh_scale = [1.2, 1.0, 1.2]",
    );
    assert!(
        e.contains("contact[0].geometry: 'analytic' takes an implant scaled alike along its three axes; body 'femoral_component' has mesh_scale [1.2, 1, 1.2]"),
        "{e}"
    );
    let e = shipped_err(
        "mesh = \"builtin:femoral_component\"",
        "mesh = \"builtin:femoral_component\"\nmesh_scale = [1.2, 1.2, 1.2]",
    );
    assert!(
        e.contains(
            "contact[0].geometry: 'analytic' needs the insert half scaled as the femoral component"
        ),
        "{e}"
    );
}

/// A ligament's `wrap` (the muscles' cylinder, on the femur here): its zero-load length from
/// the reference strain is along the wrapped path (3 % at assembly, the path longer than the
/// straight 45 mm), and a cylinder holding the path's start is refused at its field.
#[test]
fn a_ligaments_wrap_sets_its_length_and_is_checked() {
    use genu_core::mech::{EvalOptions, Loads, Workspace};
    let wrap = |r: &str| {
        BASE.replacen(
            "insertion = { body = \"tibia\", point_mm = [0.0, -20.0, 20.0] }\n",
            &format!("insertion = {{ body = \"tibia\", point_mm = [0.0, -20.0, 20.0] }}\nwrap = {{ body = \"femur\", centre_mm = [3.0, -22.0, 0.0], axis = [0.0, 0.0, 1.0], radius_mm = {r}, sense = \"+axis\" }}\n"),
            1,
        )
    };
    let m = load(&wrap("8.0")).unwrap_or_else(|e| panic!("{e}"));
    let sys = &m.system;
    let mut out = vec![0.0; *sys.output_offsets.last().unwrap()];
    sys.evaluate(
        &mut Workspace::new(sys),
        &m.assembly,
        EvalOptions::QUASI_STATIC,
        &mut Loads::new(sys.ndof, false),
        &mut out,
    );
    let names = sys.output_names();
    let at = |n: &str| out[names.iter().position(|x| x == n).unwrap()];
    assert!(
        (at("lig_strain") - 0.03).abs() < 1e-12,
        "{}",
        at("lig_strain")
    );
    assert!(
        at("lig_length_mm") > 45.0 + 0.1,
        "{} mm",
        at("lig_length_mm")
    );
    let e = load(&wrap("25.0")).err().expect("an error");
    assert!(
        e.contains("ligament[0].wrap.radius_mm: the wrapping segment's start (path point 0) lies inside the cylinder at assembly: 22.20 mm from its axis, radius 25.00 mm"),
        "{e}"
    );
}

/// The femoral levers need `[implant.femoral]`; its axes and body are checked at their
/// fields.
#[test]
fn the_femoral_levers_need_their_section_and_valid_axes() {
    let shipped = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/models/tka_balancing.toml"),
    )
    .unwrap();
    let v = genu_core::model::Variation {
        femoral_rotation_deg: 2.0,
        ..Default::default()
    };
    let with = |from: &str, to: &str| {
        assert!(shipped.contains(from), "test setup: {from}");
        Model::from_str_with(
            &shipped.replacen(from, to, 1),
            "tka.toml",
            Path::new("."),
            &v,
        )
        .err()
        .map(|e| e.to_string())
        .expect("expected an error")
    };
    let cut = &shipped[..shipped.find("[implant.femoral]").unwrap()];
    let e = Model::from_str_with(cut, "tka.toml", Path::new("."), &v)
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains("implant.femoral") && e.contains("femoral-rotation 2°"),
        "{e}"
    );
    let e = with("anterior = [1.0, 0.0, 0.0]", "anterior = [0.0, 2.0, 0.0]");
    assert!(
        e.contains(
            "implant.femoral.anterior: expected a direction across implant.femoral.proximal"
        ),
        "{e}"
    );
    let e = with(
        "component = \"femoral_component\"",
        "component = \"femoral\"",
    );
    assert!(
        e.contains("implant.femoral.component: unknown body 'femoral'"),
        "{e}"
    );
}
