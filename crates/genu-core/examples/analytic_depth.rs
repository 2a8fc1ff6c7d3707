//! Feasibility study (development aid, docs/performance.md "sixteenth session"): the built-in
//! implant's deepest penetration computed analytically — each femoral condyle as a surface of
//! revolution about its sagittal arc's centre (articular arc, rounded edges), the insert half
//! as its height field, the deepest point by a projected Newton ascent on the insert's surface
//! coordinates — against the Hertz contact's sampled-and-interpolated penetration at the same
//! poses, and what the analytic solve costs.
//!
//! Arguments: `varus D`, `slope D`, `thickness MM` (an implant variation), `depth UM` (the
//! deeper compartment's penetration to set, default 50 µm). Poses: the assembled knee turned
//! about the flexion axis to θ, then moved along the tibial axis until the deeper
//! compartment's contact penetrates by that depth. Columns: the contact's penetration (µm), the
//! analytic one (negative: the clearance of a lifted-off side), their difference, the distance
//! between the two contact points (mm; meaningless for a lifted-off side), the analytic solve's
//! field evaluations and its point's ML distance from the dish centre (mm: the dish is circular
//! to 12 mm, the insert's rim at 13 mm).
use genu_core::geometry::implant::{ImplantParams, Side};
use genu_core::geometry::implant_surface::{CondyleSurface, InsertSurface};
use genu_core::math::Vec3;
use genu_core::mech::{Loads, Pose};
use genu_core::model::Model;
use std::path::Path;
use std::time::Instant;

/// The deepest point by `implant_surface::deepest`: (depth, maximiser, field evaluations).
fn deepest(
    c: &CondyleSurface,
    ins: &InsertSurface,
    t: &Pose,
    s: [f64; 2],
) -> (f64, [f64; 2], usize) {
    let d = genu_core::geometry::implant_surface::deepest(c, ins, t, s);
    (d.field.depth, d.s, d.evaluations)
}

fn main() {
    let path = "assets/models/tka_balancing.toml";
    let text = std::fs::read_to_string(path).unwrap();
    let arg = |k: &str| {
        let a: Vec<String> = std::env::args().collect();
        a.iter()
            .position(|x| x == k)
            .and_then(|i| a.get(i + 1))
            .and_then(|v| v.parse::<f64>().ok())
            .unwrap_or(0.0)
    };
    let v = genu_core::model::Variation {
        varus_deg: arg("varus"),
        slope_deg: arg("slope"),
        thickness_mm: arg("thickness"),
    };
    let model = Model::from_str_with(&text, path, Path::new("assets/models"), &v).unwrap();
    let p = ImplantParams::default();
    let sys = &model.system;
    let part = |n: &str| model.part(n).unwrap_or_else(|| panic!("no part {n}"));
    let tibia = model.tibia_frame.0;
    let contacts: Vec<(usize, &str, f64)> = sys
        .forces
        .iter()
        .enumerate()
        .filter(|(_, f)| f.name() == "medial" || f.name() == "lateral")
        .map(|(i, f)| {
            (
                sys.output_offsets[i],
                if f.name() == "medial" {
                    "insert_medial"
                } else {
                    "insert_lateral"
                },
                if f.name() == "medial" { 1.0 } else { -1.0 },
            )
        })
        .collect();
    let target_depth_um: f64 = Some(arg("depth")).filter(|d| *d > 0.0).unwrap_or(50.0);
    println!("theta_deg  side  mesh_um  analytic_um  diff_um  point_diff_mm  evaluations  from_dish_centre_ml_mm");
    let mut worst: f64 = 0.0;
    for theta in [5.0, 15.0, 30.0, 45.0, 60.0, 75.0, 90.0, 110.0f64] {
        // turn about the flexion axis (femur z, foot posterior: −z), then lift along the
        // tibial axis until the deeper compartment penetrates by the target depth
        let rot =
            genu_core::math::exp_so3(&(Vec3::new(0.0, 0.0, -1.0) * (theta - 5.0).to_radians()));
        let turned = |lift: f64| -> Vec<genu_core::mech::BodyState> {
            let mut st = model.assembly.clone();
            let axis = rot * model.assembly[tibia].pose.r * Vec3::y();
            for (b, s) in st.iter_mut().enumerate() {
                if sys.bodies[b].dof.is_some() || b == tibia {
                    s.pose = Pose {
                        r: rot * s.pose.r,
                        p: rot * s.pose.p + axis * lift,
                    };
                }
            }
            st
        };
        let mesh_depths = |st: &[genu_core::mech::BodyState]| -> Vec<(f64, Vec3)> {
            let mut loads = Loads::new(sys.ndof, false);
            let mut out = vec![0.0; *sys.output_offsets.last().unwrap()];
            for f in &sys.forces {
                f.reset();
            }
            sys.evaluate(st, &mut loads, &mut out);
            contacts
                .iter()
                .map(|(o, _, _)| (out[o + 1], Vec3::new(out[o + 2], out[o + 3], out[o + 4])))
                .collect()
        };
        // lift by secant on the deeper mesh penetration (mm)
        let (mut a, mut b) = (0.0, 0.2e-3);
        let f = |l: f64| {
            mesh_depths(&turned(l))
                .iter()
                .map(|d| d.0)
                .fold(f64::NEG_INFINITY, f64::max)
                * 1e3
                - target_depth_um
        };
        let (mut fa, mut fb) = (f(a), f(b));
        for _ in 0..30 {
            if (fb - fa).abs() < 1e-12 {
                break;
            }
            let c = b - fb * (b - a) / (fb - fa);
            a = b;
            fa = fb;
            b = c;
            fb = f(b);
            if fb.abs() < 1e-3 {
                break;
            }
        }
        let st = turned(b);
        let mesh = mesh_depths(&st);
        for ((_, name, sign), (dm, pm)) in contacts.iter().zip(&mesh) {
            let pt = part(name);
            // insert part frame (m) → world (m); the femur frame is the world
            let tp = st[pt.body].pose.compose(&pt.in_body);
            let side = if *sign > 0.0 {
                Side::Medial
            } else {
                Side::Lateral
            };
            let (c, ins) = (CondyleSurface::new(&p, side), InsertSurface::new(&p, side));
            let (da, s, it) = deepest(&c, &ins, &tp, [0.0, ins.zc]);
            // contact points in the sampled body's COM frame (mm): the analytic point
            let (h, ..) = ins.height(s[0], s[1]);
            let x_world = tp.apply(&Vec3::new(s[0], h, s[1]));
            let x_com_mm = st[pt.body].pose.inverse_apply(&x_world) * 1e3;
            let diff = (x_com_mm - pm).norm();
            let (mesh_um, analytic_um) = (dm * 1e3, da * 1e6);
            if *dm > 0.0 {
                worst = worst.max((analytic_um - mesh_um).abs());
            }
            println!("{theta:9.1}  {:>4}  {mesh_um:7.3}  {analytic_um:11.3}  {:7.3}  {diff:13.3}  {it:11}  {:8.2}", if *sign > 0.0 { "med" } else { "lat" }, analytic_um - mesh_um, sign * (s[1] - ins.zc) * 1e3);
        }
    }
    println!("largest |analytic − mesh| where the mesh contact penetrates: {worst:.3} µm");
    // cost: the deepest point from a warm start at a nearby pose, per compartment
    let st = model.assembly.clone();
    let pt = part("insert_medial");
    let tp = st[pt.body].pose.compose(&pt.in_body);
    let (c, ins) = (
        CondyleSurface::new(&p, Side::Medial),
        InsertSurface::new(&p, Side::Medial),
    );
    let mut s = [0.0, ins.zc];
    let n = 200_000;
    let t0 = Instant::now();
    let mut acc = 0.0;
    let mut iters = 0;
    for k in 0..n {
        // a pose moving by ≈ 1 µm per call, as between Newton iterates
        let dp = Vec3::new(
            1e-6 * ((k % 7) as f64 - 3.0),
            1e-6 * ((k % 5) as f64 - 2.0),
            0.0,
        );
        let t = Pose {
            r: tp.r,
            p: tp.p + dp,
        };
        let (d, s2, it) = deepest(&c, &ins, &t, s);
        s = s2;
        acc += d;
        iters += it;
    }
    let el = t0.elapsed();
    println!(
        "deepest point, warm: {:.0} ns per solve, {:.2} evaluations each (checksum {acc:.3e})",
        el.as_nanos() as f64 / n as f64,
        iters as f64 / n as f64
    );
}
