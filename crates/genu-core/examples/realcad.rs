//! Development aid (a hand check that genu copes with real implant CAD): loads a femoral
//! component's and a tibial insert's articular surfaces (STL/OBJ, metres with `--m`), reports
//! their orientation and openness, samples each half of the insert (split at the ML midline,
//! `--ml-axis x|z`) as genu's Hertz contact does, places the insert just under the component
//! along +y and pushes it 50 µm further, and prints each compartment's clearance, penetration,
//! force (thesis parameters) and contact point.
//!
//! `cargo run --release -p genu-core --example realcad -- --m femoral.stl insert.stl`
use genu_core::force::contact_hertz::{HertzContact, HertzParams};
use genu_core::force::ContactPair;
use genu_core::geometry::height_grid::HeightGrid;
use genu_core::geometry::mesh::{MeshUnit, TriMesh};
use genu_core::geometry::query::MeshSdf;
use genu_core::geometry::target::Target;
use genu_core::math::{Mat3, Vec3};
use genu_core::mech::BodyId;
use genu_core::mech::{Body, BodyState, Loads, Motion, Pose, System};
use genu_core::mech::{EvalOptions, Workspace};
use std::path::Path;
use std::sync::Arc;

fn main() {
    let mut ws = Workspace::default();
    let args: Vec<String> = std::env::args().collect();
    let unit = if args.iter().any(|a| a == "--m") {
        MeshUnit::M
    } else {
        MeshUnit::Mm
    };
    let ml_x = args.windows(2).any(|w| w[0] == "--ml-axis" && w[1] == "x");
    let files: Vec<&String> = args
        .iter()
        .skip(1)
        .filter(|a| a.ends_with(".stl") || a.ends_with(".obj"))
        .collect();
    let [fem, ins] = [files[0], files[1]]
        .map(|f| TriMesh::load(Path::new(f), unit).unwrap_or_else(|e| panic!("{e}")));
    for (name, m) in [(files[0], &fem), (files[1], &ins)] {
        let (lo, hi) = m.bounding_box().unwrap();
        println!(
            "{name}: {} triangles, {:.1} × {:.1} × {:.1} mm; closed: {}; orientation: {}",
            m.faces.len(),
            (hi - lo).x * 1e3,
            (hi - lo).y * 1e3,
            (hi - lo).z * 1e3,
            m.check_closed(Path::new(name))
                .map(|_| "yes".to_string())
                .unwrap_or_else(|e| e.to_string()),
            m.check_oriented(Path::new(name))
                .map(|b| format!("consistent, {b} boundary edges"))
                .unwrap_or_else(|e| e.to_string())
        );
    }
    let t = std::time::Instant::now();
    let sdf = Arc::new(MeshSdf::new(fem.clone(), 30.0));
    println!(
        "femoral distance structure: {:?}; smooth-distance slack {:.1} µm",
        t.elapsed(),
        sdf.smooth_slack(0.0) * 1e6
    );
    // the insert's two halves, split at the midline of its ML extent
    let (lo, hi) = ins.bounding_box().unwrap();
    let mid = if ml_x {
        (lo.x + hi.x) / 2.0
    } else {
        (lo.z + hi.z) / 2.0
    };
    let half = |sign: f64| {
        let mut m = TriMesh {
            vertices: ins.vertices.clone(),
            faces: Vec::new(),
        };
        m.faces = ins
            .faces
            .iter()
            .enumerate()
            .filter(|(t, _)| {
                let c = ins.tri(*t).iter().sum::<Vec3>() / 3.0;
                sign * ((if ml_x { c.x } else { c.z }) - mid) > 0.0
            })
            .map(|(_, f)| *f)
            .collect();
        m
    };
    let params = HertzParams {
        k: 72800.0 * 1000f64.powf(2.5),
        e: 2.5,
        c_max: 0.0,
        d_max: 1e-5,
    };
    let fixed = Body {
        name: "femoral".into(),
        mass_kg: 0.0,
        inertia_kg_m2: Mat3::zeros(),
        motion: Motion::Fixed,
        dof: None,
    };
    let free = Body {
        name: "insert".into(),
        mass_kg: 1.0,
        inertia_kg_m2: Mat3::identity() * 1e-3,
        motion: Motion::Free,
        dof: None,
    };
    for (label, sign) in [("half +", 1.0), ("half −", -1.0)] {
        let t = std::time::Instant::now();
        let grid = match HeightGrid::from_mesh(&half(sign), &Vec3::y(), 1e-3) {
            Ok(g) => g,
            Err(e) => {
                println!("{label}: {e}");
                continue;
            }
        };
        let outside = grid.outside.iter().filter(|o| **o).count();
        println!(
            "{label}: height grid {} × {} nodes at 1 mm ({outside} beyond the outline), {:?}",
            grid.nu,
            grid.nv,
            t.elapsed()
        );
        let c = HertzContact::new(
            ContactPair {
                name: label.into(),
                body_a: BodyId(1),
                body_b: BodyId(0),
            },
            grid,
            None,
            Target::Mesh(sdf.clone()),
            Vec3::zeros(),
            params,
            None,
        );
        let sys = System::new(vec![fixed.clone(), free.clone()], vec![Box::new(c)], vec![]);
        let mut states = vec![
            BodyState::at_rest(Pose::identity()),
            BodyState::at_rest(Pose::identity()),
        ];
        let mut touch = Workspace::new(&sys);
        let mut ctx = |s: &[BodyState]| {
            sys.clearance(&mut touch, s)
                .expect("the system has a contact")
        };
        // touch down along +y, then 50 µm in
        for _ in 0..12 {
            let g = ctx(&states);
            if g.abs() < 1e-10 {
                break;
            }
            states[1].world_from_body.p.y += g;
        }
        let gap0 = -states[1].world_from_body.p.y;
        states[1].world_from_body.p.y += 50e-6;
        let mut loads = Loads::new(sys.ndof, true);
        let mut out = vec![0.0; *sys.output_offsets.last().unwrap()];
        let t = std::time::Instant::now();
        sys.evaluate(&mut ws, &states, EvalOptions::DYNAMIC, &mut loads, &mut out);
        println!(
            "{label}: as placed the insert is {:.3} mm below contact; 50 µm in: penetration {:.4} mm, force {:.1} N at ({:.1}, {:.1}, {:.1}) mm, normal ({:.3}, {:.3}, {:.3}); one evaluation {:?}",
            gap0 * 1e3, out[1], out[0], out[2], out[3], out[4], out[6], out[7], out[8], t.elapsed()
        );
    }
}
