//! The squat case study (thesis §3.3; assets/models/squat_mp.toml and squat_uc.toml): the
//! dynamic squat to 90° on both inserts, against the thesis's findings (§3.3.3; trends and
//! magnitudes, not its numbers: genu's implant, bones and attachments are its own).

use genu_core::model::Model;
use genu_core::record::Record;
use genu_core::scenario::squat::{run, Squat, SquatOptions};

mod common;

fn squat(design: &str) -> Squat {
    let name = format!("squat_{design}.toml");
    let (text, base) = common::shipped_model(&name);
    let model = Model::from_str(&text, &name, &base).unwrap();
    run(&model, &SquatOptions::from_model(&model).unwrap()).unwrap()
}

/// The value of `col` in the last row (the stop at 90°).
fn last(r: &Record, col: &str) -> f64 {
    *r.values(col).unwrap().last().unwrap()
}

/// Mean of `col` over the rows whose flexion lies in [lo, hi] (deg).
fn mean_between(r: &Record, col: &str, lo: f64, hi: f64) -> f64 {
    let (f, v) = (r.values("flexion_deg").unwrap(), r.values(col).unwrap());
    let sel: Vec<f64> = f
        .iter()
        .zip(&v)
        .filter(|(f, _)| **f >= lo && **f <= hi)
        .map(|(_, v)| *v)
        .collect();
    sel.iter().sum::<f64>() / sel.len() as f64
}

/// Both squats reach 90° of flexion before the end time, the quadriceps below their F_max; at 90° the
/// tibiofemoral force is 3–5 body weights (thesis 4.2; literature 2.3–7.3, Mizu-uchi 2015),
/// the medial-pivot insert's peak pressure below the ultra-congruent's (thesis 20 against 33
/// MPa), both in 15–45 MPa (Fregly 2003: 25–35 MPa at 3000 N), and the medial-pivot tibia
/// rotates internally earlier (over 10–45° its mean exceeds UC's by more than 1°; thesis: MP
/// 3° by 45°, UC ≈ 0° to 30°).
#[test]
fn the_squats_follow_the_thesis_trends() {
    let (mps, ucs) = (squat("mp"), squat("uc"));
    pressure_maps_are_whole_and_round_trip(&mps);
    let (mp, uc) = (mps.record, ucs.record);
    for (name, r) in [("mp", &mp), ("uc", &uc)] {
        let flex = last(r, "flexion_deg");
        assert!((90.0..91.0).contains(&flex), "{name}: stopped at {flex}°");
        assert!(
            last(r, "time_s") < 2.6,
            "{name}: reached 90° before the end"
        );
        // never at the output's top (the four heads' F_max: 8 590 N); at the bottom only
        // before the descent, where the error is nil
        let (q, c, t) = (
            r.values("quad_total_N").unwrap(),
            r.values("pid_clamped").unwrap(),
            r.values("time_s").unwrap(),
        );
        for k in 0..q.len() {
            assert!(
                q[k] < 0.99 * 8590.0,
                "{name}: the quadriceps at F_max at {} s",
                t[k]
            );
            assert!(c[k] == 0.0 || t[k] < 0.2, "{name}: clamped at {} s", t[k]);
        }
        let bw = last(r, "tf_force_filt_N") / (66.7 * 9.81);
        assert!((3.0..5.0).contains(&bw), "{name}: TF {bw:.2} BW at 90°");
        let finite = r
            .rows
            .iter()
            .flatten()
            .all(|v| v.is_none_or(f64::is_finite));
        assert!(finite, "{name}: a non-finite value");
    }
    let peak = |r: &Record| last(r, "tf_medial_peak_MPa").max(last(r, "tf_lateral_peak_MPa"));
    let (pm, pu) = (peak(&mp), peak(&uc));
    assert!(pm < pu, "peak pressure MP {pm:.1} MPa, UC {pu:.1} MPa");
    for p in [pm, pu] {
        assert!((15.0..45.0).contains(&p), "peak {p:.1} MPa");
    }
    let (rm, ru) = (
        mean_between(&mp, "internal_rotation_deg", 10.0, 45.0),
        mean_between(&uc, "internal_rotation_deg", 10.0, 45.0),
    );
    assert!(
        rm > ru + 1.0,
        "internal rotation over 10–45°: MP {rm:.2}°, UC {ru:.2}°"
    );
}

/// The squat's `[scenario]` is checked at load: a setpoint that cannot reach the stop (the
/// hinge pre-solve names the angle it reaches and the descent that would), an unknown
/// controller, an ankle that is no ankle, a missing field.
#[test]
fn a_squat_that_cannot_reach_its_stop_is_refused_at_load() {
    let (text, base) = common::shipped_model("squat_uc.toml");
    let err = |from: &str, to: &str| {
        assert!(text.contains(from), "test setup: {from}");
        Model::from_str(&text.replacen(from, to, 1), "squat_uc.toml", &base)
            .err()
            .expect("an error")
            .to_string()
    };
    let e = err("by_mm = -285.0", "by_mm = -252.0");
    assert!(
        e.contains("controller 'quadriceps' setpoint.by_mm: the setpoint descends 252.0 mm, which flexes the knee to 86.0° as a hinge (from 5.0°), short of the 90° the squat stops at: give by_mm below -274.0"),
        "{e}"
    );
    let e = err(
        "controller = \"quadriceps\"\nankle",
        "controller = \"quads\"\nankle",
    );
    assert!(
        e.contains("scenario.controller: no [[controller]] named 'quads'"),
        "{e}"
    );
    let e = err("ankle_joint = \"ankle\"", "ankle_joint = \"slider\"");
    assert!(
        e.contains("scenario.ankle_joint: the ankle must be a point_on_line, spherical or revolute joint with an origin; 'slider' is prismatic"),
        "{e}"
    );
    let e = err("ankle_joint = \"ankle\"\n", "");
    assert!(
        e.contains("scenario.ankle_joint: a squat needs ankle_joint"),
        "{e}"
    );
    let e = err("record_every_ms = 5.0", "record_every_ms = 0.000001");
    assert!(
        e.contains("scenario.record_every_ms: 2.6 s every 0.000001 ms would be 2600000000 rows; at most 1000000"),
        "{e}"
    );
}

/// The pressure maps: one at each whole degree from 5° to 90°, both compartments at 10°, 45°
/// and 90°, every element inside the insert's footprint (±27.8 mm anteroposterior, ±42.4 mm
/// mediolateral: ×1.21), every pressure positive, each map's largest its row's peak output
/// (to 1e-9); the CSV reads back to the same numbers, bit for bit.
fn pressure_maps_are_whole_and_round_trip(s: &Squat) {
    let mut degrees: Vec<i64> = s
        .pressures
        .iter()
        .map(|p| p.flexion_deg.floor() as i64)
        .collect();
    degrees.dedup();
    assert_eq!(
        degrees,
        (5..=90).collect::<Vec<i64>>(),
        "a map at each degree"
    );
    for d in [10.0, 45.0, 90.0] {
        let map = s.map_near(d);
        assert!(
            (map[0].flexion_deg - d).abs() < 1.0,
            "{d}°: {}",
            map[0].flexion_deg
        );
        for c in ["tf_medial", "tf_lateral"] {
            assert!(map.iter().any(|p| p.contact == c), "{c} at {d}°");
        }
    }
    for p in &s.pressures {
        assert!(p.pressure_mpa > 0.0, "{p:?}");
        assert!(p.x_mm.abs() <= 27.9 && p.z_mm.abs() <= 42.4, "{p:?}");
    }
    // each map's largest pressure is its row's peak output (the same state, the same law)
    let (flex, t) = (
        s.record.values("flexion_deg").unwrap(),
        s.record.values("time_s").unwrap(),
    );
    let mut maps: Vec<f64> = s.pressures.iter().map(|p| p.flexion_deg).collect();
    maps.dedup();
    for c in ["tf_medial", "tf_lateral"] {
        let peak = s.record.values(&format!("{c}_peak_MPa")).unwrap();
        for &m in &maps {
            let row = flex.iter().position(|f| *f == m).unwrap();
            let largest = s
                .pressures
                .iter()
                .filter(|p| p.flexion_deg == m && p.contact == c)
                .map(|p| p.pressure_mpa)
                .fold(0.0, f64::max);
            assert!(
                (largest - peak[row]).abs() <= 1e-9 * peak[row].max(1.0),
                "{c} at {} s: map {largest} MPa, output {} MPa",
                t[row],
                peak[row]
            );
        }
    }
    // the rows at each degree: one per whole degree, at or beyond it; the compartments' mean
    // pressures below their peaks, the total area their sum, the centre of pressure on the
    // insert
    let by = s.by_degree();
    let f = by.values("flexion_deg").unwrap();
    for (k, x) in f.iter().enumerate() {
        assert_eq!(x.floor() as usize, 5 + k, "row {k} at {x}°");
    }
    for r in &s.record.rows {
        let v = |c: &str| r[s.record.index(c).unwrap()];
        for c in ["tf_medial", "tf_lateral"] {
            if let (Some(m), Some(p)) = (v(&format!("{c}_mean_MPa")), v(&format!("{c}_peak_MPa"))) {
                assert!(m <= p + 1e-9, "{c}: mean {m} above peak {p}");
            }
        }
        let sum = v("tf_medial_area_mm2").unwrap() + v("tf_lateral_area_mm2").unwrap();
        assert!((v("contact_area_mm2").unwrap() - sum).abs() < 1e-9);
        let (x, z) = (v("cop_x_mm").unwrap(), v("cop_z_mm").unwrap());
        assert!(x.abs() < 27.9 && z.abs() < 42.4, "COP ({x}, {z}) mm");
    }
    let csv = s.pressure_csv();
    let back: Vec<Vec<&str>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert_eq!(back.len(), s.pressures.len());
    for (r, p) in back.iter().zip(&s.pressures) {
        assert_eq!(r[0].parse::<f64>().unwrap(), p.flexion_deg);
        assert_eq!(r[1], p.contact);
        assert_eq!(r[2].parse::<usize>().unwrap(), p.element);
        assert_eq!(r[3].parse::<f64>().unwrap(), p.x_mm);
        assert_eq!(r[4].parse::<f64>().unwrap(), p.z_mm);
        assert_eq!(r[5].parse::<f64>().unwrap(), p.pressure_mpa);
    }
}

/// A squat that leaves its model's range stops with where and what: the foundation's layer
/// thinner than the assembly's overlap (an element through it at once), and quadriceps of a
/// twentieth of their cross-sections (their F_max asked for more than 0.1 s).
#[test]
fn a_squat_out_of_its_models_range_says_where_and_what() {
    let (text, base) = common::shipped_model("squat_uc.toml");
    let run_err = |t: String| {
        let m = Model::from_str(&t, "squat_uc.toml", &base).unwrap();
        run(&m, &SquatOptions::from_model(&m).unwrap())
            .map(|_| ())
            .expect_err("an error")
            .to_string()
    };
    let e = run_err(text.replace("layer_thickness_mm = 10", "layer_thickness_mm = 0.01"));
    assert!(
        e.contains("squat (squat_uc): stopped at t = 0.000 s: an element of 'tf_medial' is")
            && e.contains("mm deep, through its 0.01 mm layer"),
        "{e}"
    );
    let mut weak = text.clone();
    for (from, to) in [
        ("2060.0", "103.0"),
        ("1670.0", "83.5"),
        ("3510.0", "175.5"),
        ("1350.0", "67.5"),
    ] {
        weak = weak.replace(&format!("pcsa_mm2 = {from}"), &format!("pcsa_mm2 = {to}"));
    }
    let e = run_err(weak);
    assert!(
        e.contains("controller 'quadriceps' has asked more than its F_max (2147 N for its reference cross-section; the muscles vmed 103 N, vint 84 N, vlat 176 N, rf 68 N)"),
        "{e}"
    );
}

/// The quasi-static squat (the hip held on the setpoint, the quadriceps' force the unknown:
/// the PID's ideal limit) against the dynamic one: at 30°, 45°, 60°, 75° and 90° of flexion
/// the tibiofemoral force agrees within 5 % (the dynamic one filtered, at the same flexion),
/// on both inserts; and the hip sits on its setpoint (to 1e-6 mm).
#[test]
fn the_quasi_static_squat_matches_the_dynamic_tf_force_within_5_percent() {
    use genu_core::scenario::squat::SquatSolver;
    for design in ["uc", "mp"] {
        let name = format!("squat_{design}.toml");
        let (text, base) = common::shipped_model(&name);
        let model = Model::from_str(&text, &name, &base).unwrap();
        let mut opts = SquatOptions::from_model(&model).unwrap();
        let dynamic = run(&model, &opts).unwrap().record;
        opts.solver = SquatSolver::QuasiStatic;
        let qs = run(&model, &opts).unwrap().record;
        let err = qs.values("pid_error_mm").unwrap();
        assert!(
            err.iter().all(|e| e.abs() < 1e-6),
            "{design}: the hip off its setpoint"
        );
        // the value of `col` at flexion `x`, linearly between rows
        let at = |r: &Record, col: &str, x: f64| {
            let (f, v) = (r.values("flexion_deg").unwrap(), r.values(col).unwrap());
            let k = f.iter().position(|f| *f >= x).unwrap();
            let u = (x - f[k - 1]) / (f[k] - f[k - 1]);
            v[k - 1] + u * (v[k] - v[k - 1])
        };
        for x in [30.0, 45.0, 60.0, 75.0, 89.9] {
            let (a, b) = (at(&qs, "tf_force_N", x), at(&dynamic, "tf_force_filt_N", x));
            assert!(
                (a - b).abs() < 0.05 * b,
                "{design} at {x}°: quasi-static {a:.0} N, dynamic {b:.0} N"
            );
        }
    }
}

/// The tendons over an ellipsoid (the geodesic by shooting, geometry/wrap/ellipsoid.rs) in
/// place of the shipped cylinder: one 100 times as long as its 34 mm radius is the cylinder
/// where the tendons cross it, so the quasi-static UC squat's tibiofemoral, quadriceps and
/// tendon–femur forces at 30°, 60° and 90° agree with the cylinder's within 1e-4 (measured
/// 3e-6; 0.01 N below 100 N: the tendons lift off the femur before 30°; the
/// generator's curvature over ±30 mm of a 3.4 m semi-axis moves a path by ≈ 1e-4 of it).
#[test]
fn tendons_over_a_long_ellipsoid_squat_as_over_the_cylinder() {
    use genu_core::scenario::squat::SquatSolver;
    let (text, base) = common::shipped_model("squat_uc.toml");
    let cylinder = "axis = [0.0, 0.0, 1.0], radius_mm = 34.0, sense = \"-axis\"";
    assert_eq!(
        text.matches(cylinder).count(),
        4,
        "test setup: four tendons wrap"
    );
    let ellipsoid = text.replace(
        cylinder,
        "shape = \"ellipsoid\", semi_axes_mm = [34.0, 34.0, 3400.0]",
    );
    let run_qs = |text: &str| {
        let model = Model::from_str(text, "squat_uc.toml", &base).unwrap();
        let mut opts = SquatOptions::from_model(&model).unwrap();
        opts.solver = SquatSolver::QuasiStatic;
        run(&model, &opts).unwrap().record
    };
    let (c, e) = (run_qs(&text), run_qs(&ellipsoid));
    let at = |r: &Record, col: &str, x: f64| {
        let (f, v) = (r.values("flexion_deg").unwrap(), r.values(col).unwrap());
        let k = f.iter().position(|f| *f >= x).unwrap();
        let u = (x - f[k - 1]) / (f[k] - f[k - 1]);
        v[k - 1] + u * (v[k] - v[k - 1])
    };
    for x in [30.0, 60.0, 89.9] {
        for col in ["tf_force_N", "quad_total_N", "tendon_femur_N"] {
            let (a, b) = (at(&e, col, x), at(&c, col, x));
            assert!(
                (a - b).abs() <= 1e-4 * b.max(100.0),
                "{col} at {x}°: ellipsoid {a:.2} N, cylinder {b:.2} N"
            );
        }
    }
}
