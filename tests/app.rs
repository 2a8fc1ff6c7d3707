//! The planning app, offscreen (egui_kittest on wgpu, Mesa's software renderer, no GPU and no
//! display): reference snapshots, and driving it like a user — find a slider by its label,
//! change it, and check that the results and the summary change the way the physics says.
//! Results are computed on the UI thread here and timings hidden, so images are
//! deterministic.

mod common;
use egui::accesskit::Role;
use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;
use genu::app::GenuApp;
use genu::source::Source;
use std::sync::Arc;

fn harness() -> Harness<'static, GenuApp> {
    harness_on(Source::builtin())
}

/// [`common::stall_model`] written into `dir`, as the app opens a model file.
fn stall_source(dir: &std::path::Path) -> Source {
    Source::from_file(&common::stall_model(dir)).unwrap()
}

fn sampled_builtin() -> Source {
    let b = Source::builtin();
    Source {
        text: genu_core::model::variants::with_geometry(&b.text, "sampled").unwrap(),
        ..b
    }
}

fn harness_on(source: Source) -> Harness<'static, GenuApp> {
    Harness::builder()
        .with_size(egui::vec2(1280.0, 800.0))
        .with_theme(egui::Theme::Light)
        .wgpu()
        .build_eframe(|cc| GenuApp::new(Arc::new(source), &cc.egui_ctx, true))
}

/// A fresh temporary folder `genu-<tag>-<pid>` and the app with its export file set to
/// `<folder>/<file>`.
fn exporting(tag: &str, file: &str) -> (std::path::PathBuf, Harness<'static, GenuApp>) {
    let dir = std::env::temp_dir().join(format!("genu-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut h = harness();
    h.run();
    h.get_by_role(Role::TextInput)
        .set_text_value_accesskit(dir.join(file).to_str().unwrap());
    (dir, h)
}

/// The window's region `name` as last laid out (the app's own record of its layout).
fn region(h: &Harness<'static, GenuApp>, name: &str) -> egui::Rect {
    h.state()
        .regions()
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, r)| *r)
        .unwrap_or_else(|| panic!("no region {name}"))
}

/// How many pixels of `r` differ between two renders of the window, and `r`'s area (px).
fn pixels_changed(a: &image::RgbaImage, b: &image::RgbaImage, r: egui::Rect) -> (usize, usize) {
    let changed = (r.top() as u32..r.bottom() as u32)
        .flat_map(|y| (r.left() as u32..r.right() as u32).map(move |x| (x, y)))
        .filter(|&(x, y)| a.get_pixel(x, y) != b.get_pixel(x, y))
        .count();
    (changed, (r.width() * r.height()) as usize)
}

fn peak(h: &Harness<'static, GenuApp>, col: &str) -> f64 {
    h.state()
        .current()
        .unwrap()
        .record
        .values(col)
        .unwrap()
        .into_iter()
        .fold(0.0, f64::max)
}

#[test]
fn balanced_app_snapshot() {
    let mut h = harness();
    h.run();
    h.snapshot("app_balanced");
}

#[test]
fn varus_slider_tightens_the_lateral_side() {
    let mut h = harness();
    h.run();
    let lateral0 = peak(&h, "lateral_contact_N");
    let lcl0 = peak(&h, "pLCL_force_N");
    h.get_by_role_and_label(Role::Slider, "Varus + / valgus −")
        .set_value_accesskit(4.0);
    h.run();
    let v = h.state().current().unwrap().request.variation;
    assert_eq!(v.varus_deg, 4.0);
    assert!(
        peak(&h, "lateral_contact_N") > lateral0 + 50.0,
        "lateral {} vs {lateral0}",
        peak(&h, "lateral_contact_N")
    );
    assert!(peak(&h, "pLCL_force_N") > lcl0);
    // the summary follows: the varus tray unloads the medial side and fails the balance check
    h.get_by_label_contains("Clinical balance");
    assert!(h
        .query_by_label_contains("at 10°, 45°, 90°): not met")
        .is_some());
    h.snapshot("app_varus_4");
}

#[test]
fn thicker_insert_raises_the_total_contact() {
    let mut h = harness();
    h.run();
    let total0 = peak(&h, "total_contact_N");
    h.get_by_role_and_label(Role::Slider, "Insert thickness")
        .set_value_accesskit(2.0);
    h.run();
    assert!(
        peak(&h, "total_contact_N") > 2.0 * total0,
        "{} vs {total0}",
        peak(&h, "total_contact_N")
    );
    h.snapshot("app_insert_plus_2mm");
}

#[test]
fn genu_render_writes_the_app_headless() {
    let dir = std::env::temp_dir().join(format!("genu-render-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("app.png");
    // without a display or a runtime directory (a CI machine, a shell without a login
    // session) it renders and says nothing but what it wrote: Vulkan's device-selection
    // layer asks for a Wayland display, whose client would print an error about the missing
    // runtime directory, so genu gives the render a private one and removes it afterwards
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_genu"))
        .args(["render", "--thickness", "2", "--size", "1000x700", "--out"])
        .arg(&out)
        .env_remove("DISPLAY")
        .env_remove("XDG_RUNTIME_DIR")
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let pid = child.id();
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(!err.to_lowercase().contains("error"), "{err}");
    assert!(!std::env::temp_dir()
        .join(format!("genu-runtime-{pid}"))
        .exists());
    let img = image::open(&out).unwrap();
    assert_eq!((img.width(), img.height()), (1000, 700));
    let (text, _) = png_text(&out);
    assert!(
        text.iter().any(|t| t.0 == "Description"
            && t.1.contains("insert +2.0 mm")
            && t.1.contains("sagittal view")),
        "{text:?}"
    );
    // the coronal view differs from the sagittal one only in the 3D view's corner
    let coronal = dir.join("coronal.png");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_genu"))
        .args([
            "render",
            "--thickness",
            "2",
            "--size",
            "1000x700",
            "--view",
            "coronal",
            "--out",
        ])
        .arg(&coronal)
        .env_remove("DISPLAY")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (a, b) = (img.to_rgba8(), image::open(&coronal).unwrap().to_rgba8());
    let differ = |x0: u32, y0: u32, x1: u32, y1: u32| {
        (y0..y1)
            .flat_map(|y| (x0..x1).map(move |x| (x, y)))
            .filter(|&(x, y)| a.get_pixel(x, y) != b.get_pixel(x, y))
            .count()
    };
    assert!(
        differ(0, 450, 330, 690) > 2000,
        "the 3D view did not change"
    );
    assert_eq!(
        differ(340, 0, 1000, 700),
        0,
        "plots and summary must not change with the view"
    );
    // the squat tab, at 30° of flexion
    let squat = dir.join("squat.png");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_genu"))
        .args(["render", "--tab", "squat", "--at", "30", "--out"])
        .arg(&squat)
        .env_remove("DISPLAY")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (text, size) = png_text(&squat);
    assert_eq!(size, (1280, 800));
    assert!(
        text.iter()
            .any(|t| t.0 == "Description"
                && t.1.contains("squat, MP and UC inserts · at 30° flexion")),
        "{text:?}"
    );
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_genu"))
        .args(["render", "--tab", "squat", "--at", "100", "--out"])
        .arg(dir.join("x.png"))
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr)
        .contains("expected a flexion within 5…90° for the squat tab"));
    for bad in [
        ["--size", "10x10"],
        ["--view", "top"],
        ["--at", "130"],
        ["--tab", "drawer"],
    ] {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_genu"))
            .arg("render")
            .args(bad)
            .arg("--out")
            .arg(dir.join("x.png"))
            .output()
            .unwrap();
        assert!(!o.status.success());
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains(bad[0]) || err.contains(bad[1]),
            "{bad:?}: {err}"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn export_writes_the_current_run_like_genu_simulate() {
    let (dir, mut h) = exporting("app-export", "run.csv");
    let out = dir.join("run.csv");
    h.run();
    h.get_by_label("Current run (CSV)").click();
    h.run();
    let csv = std::fs::read_to_string(&out).unwrap();
    assert!(csv.starts_with("driver_deg,flexion_deg,aMCL_force_N,"));
    assert_eq!(csv.lines().count(), 107);
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("run.csv.json")).unwrap()).unwrap();
    assert_eq!(meta["run"]["exported_from"], "app");
    // a second export refuses to overwrite
    h.get_by_label("Current run (CSV)").click();
    h.run();
    assert!(h.query_by_label_contains("exists; pass --force").is_some());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Whether the camera looks as the preset does (its direction; the fit moves the target and
/// the distance).
fn looks_as(cam: &genu::render::Camera, v: genu::render::ViewPreset) -> bool {
    let p = genu::render::Camera::preset(v, true);
    (cam.yaw - p.yaw).abs() < 1e-6 && (cam.pitch - p.pitch).abs() < 1e-6
}

#[test]
fn the_3d_view_scrubs_turns_and_plays() {
    use genu::render::ViewPreset;
    let mut h = harness();
    h.run();
    assert_eq!(h.state().view.framing, Some(ViewPreset::Sagittal));
    assert!(looks_as(&h.state().view.camera, ViewPreset::Sagittal));
    // at 10° from the side
    h.get_by_role_and_label(Role::Slider, "Flexion cursor")
        .set_value_accesskit(10.0);
    h.run();
    h.snapshot("app_sagittal_10");
    // scrub to 90°: the knee in the view is posed there (snapshot), from the side, the
    // framing following the cursor
    let at_10 = h.state().view.camera;
    h.get_by_role_and_label(Role::Slider, "Flexion cursor")
        .set_value_accesskit(90.0);
    h.run();
    assert_eq!(h.state().cursor(), 90.0);
    assert_ne!(
        h.state().view.camera.target,
        at_10.target,
        "the framing stayed at 10°"
    );
    h.snapshot("app_sagittal_90");
    // the coronal preset, from the front
    h.get_by_label("Coronal").click();
    h.run();
    assert_eq!(h.state().view.framing, Some(ViewPreset::Coronal));
    assert!(looks_as(&h.state().view.camera, ViewPreset::Coronal));
    h.get_by_role_and_label(Role::Slider, "Flexion cursor")
        .set_value_accesskit(10.0);
    h.run();
    h.snapshot("app_coronal_10");
    // the insert see-through: the component's runners and the contact tracks show through
    let opaque = h.render().unwrap();
    h.get_by_label("See-through insert").click();
    h.run();
    assert!(h.state().view.see_through_insert);
    let clear = h.render().unwrap();
    let (changed, area) = pixels_changed(&opaque, &clear, region(&h, "3d_view"));
    // the insert's share of the view (the rest drawn as before)
    assert!(
        changed > area / 50 && changed < area / 2,
        "{changed} of {area} pixels changed"
    );
    h.snapshot("app_coronal_10_see_through");
    h.get_by_label("See-through insert").click();
    h.run();
    // from the front at 90°
    h.get_by_role_and_label(Role::Slider, "Flexion cursor")
        .set_value_accesskit(90.0);
    h.run();
    h.snapshot("app_coronal_90");
    h.get_by_role_and_label(Role::Slider, "Flexion cursor")
        .set_value_accesskit(10.0);
    h.run();
    // the axial preset: down the tibia's axis, the femoral parts hidden
    h.get_by_label("Axial").click();
    h.run();
    assert_eq!(h.state().view.framing, Some(ViewPreset::Axial));
    assert!(!h.state().view.show_femoral);
    h.snapshot("app_axial_10");
    // the gap on the insert (on by default): without it the insert's own colour; the paint
    // changes a good part of the view (its contact patches: `render --only view3d`'s test)
    assert!(h.state().view.gap_on_insert);
    let painted = h.render().unwrap();
    h.get_by_label("Gap on insert").click();
    h.run();
    assert!(!h.state().view.gap_on_insert);
    let plain = h.render().unwrap();
    let (changed, area) = pixels_changed(&painted, &plain, region(&h, "3d_view"));
    assert!(
        changed > area / 20 && changed < area / 2,
        "{changed} of {area} pixels changed"
    );
    h.get_by_label("Gap on insert").click();
    h.run();
    h.get_by_role_and_label(Role::Slider, "Flexion cursor")
        .set_value_accesskit(90.0);
    h.run();
    h.snapshot("app_axial_90");
    // orbiting takes the view over; Fit frames the joint again from where it looks
    h.get_by_label("Sagittal").click();
    h.run();
    let framed = h.state().view.camera;
    h.state_mut().view.camera.zoom(-400.0);
    h.state_mut().view.framing = None;
    h.run();
    let zoomed = h.state().view.camera;
    assert!(zoomed.distance > framed.distance * 1.5, "{zoomed:?}");
    assert_eq!(
        h.state().view.camera,
        zoomed,
        "the framing went on after a zoom"
    );
    h.get_by_label("Fit").click();
    h.run();
    h.run();
    let refit = h.state().view.camera;
    assert!(
        (refit.distance - framed.distance).abs() < 0.01 * framed.distance,
        "Fit: {} mm against the preset's {} mm",
        refit.distance,
        framed.distance
    );
    assert_eq!(h.state().view.framing, None, "Fit frames once");
    // play animates the cursor until paused
    h.get_by_label("Play").click();
    for _ in 0..10 {
        h.step();
    }
    let moved = h.state().cursor();
    assert!(moved > 10.0, "the cursor did not advance: {moved}");
    h.get_by_label("Pause").click();
    h.step();
    let stopped = h.state().cursor();
    for _ in 0..5 {
        h.step();
    }
    assert_eq!(h.state().cursor(), stopped);
}

/// `genu render --only view3d`: the 3D view alone at the size asked for, framed (its
/// corners the view's background, the joint in the middle), with the metadata the other
/// PNGs carry; refused with another tab.
#[test]
fn render_only_view3d_draws_the_view_alone() {
    let dir = std::env::temp_dir().join(format!("genu-view3d-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("view.png");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_genu"))
        .args([
            "render", "--only", "view3d", "--view", "axial", "--at", "60", "--size", "900x600",
            "--out",
        ])
        .arg(&out)
        .env_remove("DISPLAY")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (text, size) = png_text(&out);
    assert_eq!(size, (900, 600));
    assert!(
        text.iter().any(|t| t.0 == "Description"
            && t.1.contains("axial view at 60°")
            && t.1.contains("the 3D view alone")),
        "{text:?}"
    );
    assert!(
        text.iter()
            .any(|t| t.0 == "Software" && t.1.contains("genu")),
        "{text:?}"
    );
    let img = image::open(&out).unwrap().to_rgba8();
    // the corners are background (no panel, no text), the middle is the knee
    let corner = *img.get_pixel(2, 2);
    let uniform = (0..40)
        .flat_map(|y| (0..40).map(move |x| (x, y)))
        .all(|(x, y)| *img.get_pixel(x, y) == corner);
    assert!(uniform, "the corner holds more than the background");
    let drawn = (200..400)
        .flat_map(|y| (300..600).map(move |x| (x, y)))
        .filter(|&(x, y)| *img.get_pixel(x, y) != corner)
        .count();
    assert!(
        drawn > 30_000,
        "only {drawn} pixels of the knee in the middle"
    );
    // at 60° both compartments carry load: the gap paint shows each one's contact patch in
    // the contact's crimson (red over twice the blue, blue over the green: no other part's
    // colour, the gap's orange and yellow have less blue than green), inside the ring around
    // the cursor's contact point, one on each side of the insert's middle
    let crimson = |p: &image::Rgba<u8>| {
        let [r, g, b, _] = p.0.map(i32::from);
        r > 100 && r > 2 * b && b > g + 12
    };
    let patch = |xs: std::ops::Range<u32>| {
        (0..600)
            .flat_map(|y| xs.clone().map(move |x| (x, y)))
            .filter(|&(x, y)| crimson(img.get_pixel(x, y)))
            .count()
    };
    let (left, right) = (patch(0..450), patch(450..900));
    assert!(
        left > 100 && right > 100,
        "contact patches of {left} and {right} pixels"
    );
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_genu"))
        .args(["render", "--only", "view3d", "--tab", "squat", "--out"])
        .arg(dir.join("x.png"))
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr)
        .contains("--only view3d draws the balancing tab's 3D view"));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The tEXt chunks of a PNG file, and its size.
fn png_text(path: &std::path::Path) -> (Vec<(String, String)>, (u32, u32)) {
    let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let reader = dec.read_info().unwrap();
    let info = reader.info();
    (
        info.uncompressed_latin1_text
            .iter()
            .map(|t| (t.keyword.clone(), t.text.clone()))
            .collect(),
        (info.width, info.height),
    )
}

#[test]
fn window_and_plot_pngs_carry_the_version_and_configuration() {
    let (dir, mut h) = exporting("app-png", "run.csv");
    h.get_by_role_and_label(Role::Slider, "Varus + / valgus −")
        .set_value_accesskit(2.0);
    h.run();
    h.get_by_label("Window (PNG)").click();
    h.run();
    let (text, size) = png_text(&dir.join("run_window.png"));
    assert_eq!(size, (1280, 800));
    let get = |k: &str| {
        text.iter()
            .find(|t| t.0 == k)
            .map(|t| t.1.clone())
            .unwrap_or_default()
    };
    assert_eq!(
        get("Software"),
        format!("genu {}", env!("CARGO_PKG_VERSION"))
    );
    assert!(get("Description").contains("varus +2.0°"), "{text:?}");
    h.get_by_label("Plots (PNG)").click();
    h.run();
    for name in ["bundles", "compartments", "insert_top", "3d_view"] {
        let (text, (w, hgt)) = png_text(&dir.join(format!("run_{name}.png")));
        assert!(
            w > 200 && w < 1280 && hgt > 100 && hgt < 800,
            "{name}: {w}×{hgt}"
        );
        assert!(
            text.iter()
                .any(|t| t.0 == "Description" && t.1.contains("varus +2.0°")),
            "{name}: {text:?}"
        );
    }
    // never replaced unless asked
    h.get_by_label("Window (PNG)").click();
    h.run();
    assert!(h.query_by_label_contains("exists; pass --force").is_some());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn all_thesis_variations_export_as_one_long_csv() {
    let (dir, mut h) = exporting("app-all", "all.csv");
    let out = dir.join("all.csv");
    h.run();
    h.get_by_label("All thesis variations (CSV)").click();
    h.step();
    // the export runs on a thread and asks for a frame after each variation, so the UI need
    // not settle while it runs: step frame by frame until its message (at most a minute)
    for _ in 0..1200 {
        h.step();
        if h.query_by_label_contains("wrote ").is_some() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    assert!(
        h.query_by_label_contains("(13 variations)").is_some(),
        "no completion message: {:?}",
        h.query_by_label_contains("wrote ")
            .map(|n| format!("{n:?}"))
    );
    let csv = std::fs::read_to_string(&out).unwrap();
    let mut lines = csv.lines();
    assert!(lines
        .next()
        .unwrap()
        .starts_with("varus_deg,slope_deg,thickness_mm,tibial_rotation_deg,femoral_rotation_deg,femoral_flexion_deg,distal_resection_mm,posterior_resection_mm,size_step,status,driver_deg,flexion_deg,"));
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 13 * 106);
    assert!(rows.iter().all(|r| r.split(',').nth(9) == Some("ok")));
    // the thesis's steps, in genu's convention: ±2/±4° varus and slope, ±1/±2 mm thickness
    assert!(
        rows.iter().any(|r| r.starts_with("-4,0,0,0,0,0,0,0,0,ok,"))
            && rows.iter().any(|r| r.starts_with("0,0,2,0,0,0,0,0,0,ok,"))
    );
    // the one sweep: byte for byte what `genu sweep` writes for the same variations
    let cli = dir.join("cli.csv");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_genu"))
        .args([
            "sweep",
            "--varus=-4,-2,2,4",
            "--slope=-4,-2,2,4",
            "--thickness=-2,-1,1,2",
            "--solver",
            "auto",
            "--out",
        ])
        .arg(&cli)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        std::fs::read_to_string(&cli).unwrap() == csv,
        "the app's export differs from genu sweep's CSV"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn where_the_quasi_static_solver_stalls_the_dynamic_one_stands_in_and_says_so() {
    // on the stalling model Newton stagnates in common::STALL; the app shows the dynamic
    // solver's flexion instead of an error
    let dir = std::env::temp_dir().join(format!("genu-app-stall-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut h = harness_on(stall_source(&dir));
    h.run();
    let ([varus, slope, thickness], _) = common::STALL;
    h.state_mut().set_variation(genu_core::model::Variation {
        varus_deg: varus,
        slope_deg: slope,
        thickness_mm: thickness,
        ..Default::default()
    });
    h.run();
    let s = h.state().current().unwrap();
    assert_eq!(
        s.request.variation.slope_deg, slope,
        "the result shown is not the new configuration's"
    );
    assert_eq!(
        s.solver,
        genu_core::scenario::passive_flexion::Solver::Dynamic
    );
    let why = s.fallback.as_deref().unwrap();
    assert!(why.contains("did not converge at driver"), "{why}");
    assert_eq!(s.record.rows.len(), 106);
    for col in ["total_contact_N", "aLCL_force_N", "aMCL_force_N"] {
        assert!(
            s.record
                .values(col)
                .unwrap()
                .iter()
                .all(|v| v.is_finite() && *v >= 0.0),
            "{col}"
        );
    }
    assert!(h.query_by_label_contains("Solver: dynamic").is_some());
    // back to a configuration the quasi-static solver handles: the note goes
    h.state_mut()
        .set_variation(genu_core::model::Variation::default());
    h.run();
    assert_eq!(
        h.state().current().unwrap().solver,
        genu_core::scenario::passive_flexion::Solver::QuasiStatic
    );
    assert!(h.query_by_label_contains("Solver: dynamic").is_none());
    drop(h);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn release_units_presets_and_reset_work_like_a_surgeon_expects() {
    let mut h = harness();
    h.run();
    let balanced = h.state().current().unwrap().record.clone();
    // a soft-tissue release of the aMCL (its zero-load length 5 % longer) slackens it
    let amcl0 = peak(&h, "aMCL_force_N");
    h.get_by_role_and_label(Role::Slider, "aMCL")
        .set_value_accesskit(5.0);
    h.run();
    let s = h.state().current().unwrap();
    assert!(
        s.request
            .release_pct
            .iter()
            .any(|(b, p)| b == "aMCL" && *p == 5.0),
        "{:?}",
        s.request.release_pct
    );
    assert!(
        peak(&h, "aMCL_force_N") < 0.5 * amcl0,
        "aMCL {} N after the release, {amcl0} N before",
        peak(&h, "aMCL_force_N")
    );
    // forces in lbf: the summary's largest bundle force is the same force divided by 4.448
    let largest_n = ["aMCL", "iMCL", "pMCL", "aLCL", "sLCL", "pLCL"]
        .iter()
        .map(|b| peak(&h, &format!("{b}_force_N")))
        .fold(0.0, f64::max);
    h.get_by_label("lbf").click();
    h.run();
    let lbf = format!("{:.1} lbf", largest_n / 4.448_221_615_260_5);
    assert!(
        h.query_by_label_contains(&lbf).is_some(),
        "no summary line with {lbf}"
    );
    h.get_by_label("N").click();
    h.run();
    // a preset of the thesis: the 4° valgus tray loads the medial side
    let medial0 = peak(&h, "medial_contact_N");
    h.get_by_label("Thesis variation").click();
    h.run();
    h.get_by_label("valgus 4°").click();
    h.run();
    let v = h.state().current().unwrap().request.variation;
    assert_eq!((v.varus_deg, v.slope_deg, v.thickness_mm), (-4.0, 0.0, 0.0));
    assert!(
        peak(&h, "medial_contact_N") > medial0 + 50.0,
        "medial {} vs {medial0}",
        peak(&h, "medial_contact_N")
    );
    // reset: the implant and the releases back to balanced, and the balanced result, bit for bit
    h.get_by_label("Reset to balanced").click();
    h.run();
    let s = h.state().current().unwrap();
    assert_eq!(s.request.variation, genu_core::model::Variation::default());
    assert!(s.request.release_pct.iter().all(|(_, p)| *p == 0.0));
    let bits = |r: &genu_core::record::Record| {
        r.rows
            .iter()
            .flatten()
            .map(|x| x.map(f64::to_bits))
            .collect::<Vec<_>>()
    };
    assert_eq!(bits(&s.record), bits(&balanced));
}

#[test]
fn a_failed_run_shows_its_error_and_keeps_the_last_good_result() {
    // the sliders cannot leave the allowed range; a request from elsewhere can (a 7° tray)
    let mut h = harness();
    h.run();
    h.state_mut().set_variation(genu_core::model::Variation {
        thickness_mm: 1.0,
        ..Default::default()
    });
    h.run();
    let good = h.state().current().unwrap().record.clone();
    h.state_mut().set_variation(genu_core::model::Variation {
        varus_deg: 7.0,
        ..Default::default()
    });
    h.run();
    assert!(
        h.query_by_label_contains("The last run failed").is_some(),
        "no error shown"
    );
    assert!(h
        .query_by_label_contains("outside the supported range")
        .is_some());
    assert!(h
        .query_by_label_contains("Showing the last good result.")
        .is_some());
    let s = h.state().current().unwrap();
    assert_eq!(
        s.request.variation.thickness_mm, 1.0,
        "the result shown is not the last good one"
    );
    assert_eq!(s.record.rows, good.rows);
    // a good run afterwards clears the error
    h.state_mut()
        .set_variation(genu_core::model::Variation::default());
    h.run();
    assert!(h.query_by_label_contains("The last run failed").is_none());
}

/// The app on a model file of the user's: its meshes are found next to it, not in the
/// working folder. Here the shipped knee with its medial insert half read from an OBJ file
/// beside the model (the mesh genu generates): the app shows the built-in model's results on
/// the same, sampled, geometry.
#[test]
fn the_app_runs_a_model_file_with_its_meshes_beside_it() {
    let dir = std::env::temp_dir().join(format!("genu-app-model-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let half = genu_core::model::builtin_mesh("insert_medial").unwrap();
    std::fs::write(dir.join("medial.obj"), half.to_obj_mm("medial insert half")).unwrap();
    // a mesh from a file is sampled (the closed form is the built-in implant's only)
    let text = sampled_builtin().text.replacen(
        "mesh = \"builtin:insert_medial\"",
        "mesh = \"medial.obj\"",
        1,
    );
    assert!(text.contains("medial.obj"));
    let file = dir.join("own.toml");
    let mut own = harness_on(Source {
        text,
        name: file.display().to_string(),
        base: dir.clone(),
    });
    own.run();
    let mut builtin = harness_on(sampled_builtin());
    builtin.run();
    let a = builtin.state().current().expect("a result").record.clone();
    let b = own
        .state()
        .current()
        .expect("the file's result, not an error")
        .record
        .clone();
    for col in [
        "medial_contact_N",
        "lateral_contact_N",
        "aMCL_force_N",
        "pLCL_force_N",
    ] {
        for (x, y) in a.values(col).unwrap().iter().zip(b.values(col).unwrap()) {
            // the OBJ's 6 decimals of a millimetre against the generated mesh's exact vertices
            assert!(
                (x - y).abs() <= 1e-3,
                "{col}: built-in {x} N, from the file {y} N"
            );
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A model whose runs can only fail (no driven joint: the CLI refuses to open it, the app's
/// API does not): the summary says so once, without a dynamic retry's repetition, and that no
/// run has succeeded yet rather than that the last good one is shown.
#[test]
fn a_model_that_cannot_flex_says_so_once_and_shows_no_result() {
    let shipped = Source::builtin().text;
    let text: String = shipped
        .lines()
        .filter(|l| !l.starts_with("drive = "))
        .take_while(|l| *l != "[scenario]")
        .map(|l| format!("{l}\n"))
        .collect();
    let mut h = harness_on(Source {
        text,
        name: "undriven.toml".into(),
        base: ".".into(),
    });
    h.run();
    assert!(h.state().current().is_none());
    assert!(h.query_by_label_contains("The last run failed: invalid parameter model: the model has no driven joint for a passive flexion").is_some());
    assert!(
        h.query_by_label_contains("tried instead").is_none(),
        "the dynamic solver was tried on a model error"
    );
    assert!(h
        .query_by_label_contains("No run has succeeded yet.")
        .is_some());
    assert!(h
        .query_by_label_contains("Showing the last good result.")
        .is_none());
}

/// A model of many strands (each of the six bundles as five parallel fibres, 30 in all, as the
/// Knee Grand Challenge CAD's 60): the bundle legend scrolls within three rows, so both plots
/// stay whole in the 1280 × 800 window, and the release list scrolls too.
#[test]
fn a_model_of_many_strands_keeps_its_plots_in_the_window() {
    let shipped = Source::builtin().text;
    let mut text = String::new();
    let mut blocks = shipped.split("\n[[ligament]]\n");
    text.push_str(blocks.next().unwrap());
    let mut strands = 0;
    for block in blocks {
        // a block runs to the next section: the last one holds what follows the ligaments
        let (lig, rest) = match block.find("\n[") {
            Some(i) => block.split_at(i),
            None => (block, ""),
        };
        for k in 1..=5 {
            let b = lig.replacen("name = \"", "name = \"s", 1).replacen(
                "\"\n",
                &format!("_{k}\"\n"),
                1,
            );
            text.push_str(&format!("\n[[ligament]]\n{b}\n"));
            strands += 1;
        }
        text.push_str(rest);
    }
    assert_eq!(strands, 30);
    let mut h = harness_on(Source {
        text,
        name: "strands.toml".into(),
        base: ".".into(),
    });
    h.run();
    let rec = &h.state().current().expect("a result").record;
    let names: Vec<&String> = rec
        .columns
        .iter()
        .filter(|c| c.ends_with("_strain"))
        .collect();
    assert_eq!(names.len(), 30, "{names:?}");
    for (name, r) in h.state().regions() {
        assert!(
            r.bottom() <= 800.0 + 0.5 && r.height() > 100.0,
            "{name}: {r:?}"
        );
    }
    assert!(h
        .state()
        .regions()
        .iter()
        .any(|(n, _)| *n == "compartments"));
}

/// The window's renderer takes the hardware-filtering path of egui's shader (the snapshots take
/// the manual one): it must draw the same app. The vendored egui-wgpu fixes that choice when
/// the pipeline is made (vendor/egui-wgpu/PATCH.md); a constant it did not know would fail
/// the pipeline here.
#[test]
fn the_windows_texture_filtering_draws_the_snapshot() {
    let options = eframe::egui_wgpu::RendererOptions {
        msaa_samples: 1,
        depth_stencil_format: None,
        dithering: false,
        predictable_texture_filtering: false,
    };
    let mut h = Harness::builder()
        .with_size(egui::vec2(1280.0, 800.0))
        .with_theme(egui::Theme::Light)
        .with_render_options(options)
        .wgpu()
        .build_eframe(|cc| GenuApp::new(Arc::new(Source::builtin()), &cc.egui_ctx, true));
    h.run();
    let drawn = h.render().expect("the app renders");
    let reference = image::open(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/snapshots/app_balanced.png"
    ))
    .unwrap()
    .to_rgba8();
    assert_eq!(drawn.dimensions(), reference.dimensions());
    // the two filterings differ by rounding only: measured 39 of 1 024 000 pixels, by one level
    let mut differing = 0;
    for (a, b) in drawn.pixels().zip(reference.pixels()) {
        let d =
            a.0.iter()
                .zip(b.0.iter())
                .map(|(x, y)| x.abs_diff(*y))
                .max()
                .unwrap();
        assert!(d <= 2, "a pixel differs by {d} levels");
        differing += usize::from(d > 0);
    }
    assert!(differing <= 1000, "{differing} pixels differ");
}

/// The squat tab: both inserts' squats (the same bit for bit as `genu compare-squat`'s), the
/// flexion slider moving the maps and the numbers, each map's stated peak its data's, and a
/// snapshot at 90°.
#[test]
fn the_squat_tab_shows_both_inserts_their_maps_and_numbers() {
    let mut h = harness();
    h.run();
    h.get_by_label("Squat: MP vs UC insert").click();
    h.run();
    let runs = h.state().squat.runs().expect("the inline runs are done");
    let reference = genu::squats::run_builtin();
    for (a, b) in runs.iter().zip(&reference) {
        let (a, b) = (a.as_ref().unwrap(), b.as_ref().unwrap());
        assert_eq!(a.record.to_csv(), b.record.to_csv());
    }
    h.get_by_role_and_label(Role::Slider, "Flexion")
        .set_value_accesskit(90.0);
    h.run();
    assert_eq!(h.state().squat.flexion_deg, 90.0);
    let runs = h.state().squat.runs().unwrap();
    for (r, name) in runs
        .iter()
        .zip(["medial-pivot (MP)", "ultra-congruent (UC)"])
    {
        let s = r.as_ref().unwrap();
        let map = s.map_near(90.0);
        let peak = map.iter().map(|p| p.pressure_mpa).fold(0.0, f64::max);
        let label = format!("{name}: peak {peak:.1} MPa at {:.1}°", map[0].flexion_deg);
        assert!(h.query_by_label(&label).is_some(), "no label '{label}'");
        assert!(peak > 15.0 && peak < 45.0, "{name}: {peak} MPa");
        // the tibiofemoral force at the slider's degree, in the table
        let deg = s.by_degree();
        let (f, tf) = (
            deg.values("flexion_deg").unwrap(),
            deg.values("tf_force_filt_N").unwrap(),
        );
        let i = (0..f.len())
            .min_by(|&a, &b| (f[a] - 90.0).abs().total_cmp(&(f[b] - 90.0).abs()))
            .unwrap();
        let cell = format!("{:.1} N", tf[i]);
        assert!(h.query_by_label(&cell).is_some(), "no cell '{cell}'");
    }
    h.snapshot("app_squat_90");
    // back to balancing: its result is still there
    h.get_by_label("TKA ligament balancing").click();
    h.run();
    assert!(h.state().current().is_some());
    assert!(h.query_by_label("Implant position").is_some());
}

/// The planning tab of `h` with a smaller Monte Carlo (the tests' time), shown.
fn planning(h: &mut Harness<'static, GenuApp>) {
    h.state_mut().planning.spreads.samples = 60;
    h.run();
    h.get_by_label("Planning: proposal and uncertainty").click();
    h.run();
}

/// Dragging varus in the planning tab: the proposal follows (it undoes most of the tilt and
/// meets every criterion), the bands follow (their nominal curve is the current run's
/// medial − lateral, bit for bit), and one click takes the proposal into the controls and the
/// balancing run.
#[test]
fn the_proposal_and_bands_follow_a_lever_and_one_click_takes_it() {
    let mut h = harness();
    planning(&mut h);
    h.get_by_role_and_label(Role::Slider, "Varus + / valgus −")
        .set_value_accesskit(2.0);
    h.run();
    let p = &h.state().planning.planned;
    let proposal = p.proposal.as_ref().unwrap().as_ref().unwrap();
    assert_eq!(proposal.start.configuration.levers.varus_deg, 2.0);
    let v = proposal.proposed.configuration.levers.varus_deg;
    assert!(v < 1.0, "the proposal keeps {v}° of varus");
    assert!(
        proposal.unmet().is_empty(),
        "{:?}",
        proposal.proposed.verdicts
    );
    let band = p.bands.as_ref().unwrap().as_ref().unwrap();
    let d = band.band("ml_difference_N").unwrap();
    let rec = &h.state().current().unwrap().record;
    let (m, l) = (
        rec.values("medial_contact_N").unwrap(),
        rec.values("lateral_contact_N").unwrap(),
    );
    let diff: Vec<f64> = m.iter().zip(&l).map(|(a, b)| a - b).collect();
    assert_eq!(d.nominal, diff, "the bands are of the current plan");
    // the summary shows each criterion's probability from these bands
    let (_, balance) = &band.probabilities[1];
    let shown = format!("{:.0} %", balance * 100.0);
    assert!(
        h.query_all_by_label(&shown).count() >= 1,
        "no '{shown}' in the summary"
    );
    let taken = proposal.proposed.configuration.clone();
    h.get_by_label("Take proposed plan").click();
    h.run();
    assert_eq!(h.state().current().unwrap().request.variation, taken.levers);
    let p = h
        .state()
        .planning
        .planned
        .proposal
        .as_ref()
        .unwrap()
        .as_ref()
        .unwrap();
    assert_eq!(p.start.configuration.levers, taken.levers);
    assert!(
        p.start.verdicts.iter().all(|v| v.met),
        "{:?}",
        p.start.verdicts
    );
}

/// A plan saved from the tab opens again to the same levers and releases; the report
/// button writes the HTML report.
#[test]
fn plans_save_and_open_and_the_report_is_written() {
    let dir = std::env::temp_dir().join(format!("genu-plan-tab-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut h = harness();
    planning(&mut h);
    h.get_by_role_and_label(Role::Slider, "Varus + / valgus −")
        .set_value_accesskit(1.5);
    h.get_by_role_and_label(Role::Slider, "aMCL")
        .set_value_accesskit(2.0);
    h.run();
    let plan = dir.join("p.toml");
    h.get_by_role_and_label(Role::TextInput, "Plan file")
        .set_text_value_accesskit(plan.to_str().unwrap());
    h.run();
    h.get_by_label("Save").click();
    h.run();
    assert!(h.query_by_label_contains("saved ").is_some());
    let text = std::fs::read_to_string(&plan).unwrap();
    assert!(
        text.contains("varus_deg = 1.5") && text.contains("aMCL = 2.0"),
        "{text}"
    );
    h.get_by_label("Reset to balanced").click();
    h.run();
    assert_eq!(
        h.state().current().unwrap().request.variation.varus_deg,
        0.0
    );
    h.get_by_label("Open").click();
    h.run();
    let req = &h.state().current().unwrap().request;
    assert_eq!(req.variation.varus_deg, 1.5);
    assert!(req.release_pct.contains(&("aMCL".to_string(), 2.0)));
    let report = dir.join("r.html");
    h.get_by_role_and_label(Role::TextInput, "Report file")
        .set_text_value_accesskit(report.to_str().unwrap());
    h.run();
    h.get_by_label("Write report").click();
    h.run();
    let html = std::fs::read_to_string(&report).unwrap();
    assert!(html.contains("not a medical device") && html.contains("aMCL +2.0 %"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// The planning tab at a 2° varus tray: the proposal beside the plan, the bands, the gap
/// graph and the tornado.
#[test]
fn planning_tab_snapshot() {
    let mut h = harness();
    planning(&mut h);
    h.state_mut().set_variation(genu_core::model::Variation {
        varus_deg: 2.0,
        ..Default::default()
    });
    h.run();
    h.run();
    h.snapshot("app_planning_varus_2");
}

/// Ticking "The other knee" runs the mirrored model: the same compartment forces (to 1e-6 N)
/// as the model's own knee, medial still medial.
#[test]
fn the_other_knee_checkbox_runs_the_mirror_image() {
    let mut h = harness();
    h.run();
    let left = h.state().current().unwrap().record.clone();
    h.get_by_label("The other knee (mirrored)").click();
    h.run();
    let shown = h.state().current().unwrap();
    assert!(shown.request.variation.other_side);
    for c in ["medial_contact_N", "lateral_contact_N", "aLCL_force_N"] {
        let (a, b) = (left.values(c).unwrap(), shown.record.values(c).unwrap());
        let worst = a
            .iter()
            .zip(&b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-6, "{c}: {worst:e} N");
    }
}

/// Enlarge: the 3D view large in the middle (over 2.5× its standard area, the full height),
/// the two plots beside it inside the window; the choice kept in the settings file and taken
/// by the next session; Restore goes back. Without a settings file (offscreen) nothing is
/// written.
#[test]
fn the_3d_view_enlarges_and_the_choice_is_kept() {
    let dir = std::env::temp_dir().join(format!("genu-layout-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let settings = dir.join("genu").join("app.json");
    let mut h = harness();
    assert_eq!(h.state_mut().use_settings(settings.clone()), None);
    h.run();
    let small = region(&h, "3d_view");
    h.get_by_label("Enlarge").click();
    h.run();
    assert!(h.state().large_view);
    let large = region(&h, "3d_view");
    assert!(
        large.area() > 2.5 * small.area() && large.height() > 700.0,
        "{small:?} → {large:?}"
    );
    for name in ["bundles", "compartments"] {
        let r = region(&h, name);
        assert!(
            r.left() >= large.right() && r.right() <= 1280.5 && r.bottom() <= 800.5,
            "{name}: {r:?} beside {large:?}"
        );
        assert!(r.height() > 150.0 && r.width() > 150.0, "{name}: {r:?}");
    }
    h.snapshot("app_large_view");
    // large, the joint is drawn with the full meshes; while the hand moves the view, with the
    // coarse ones, and the full ones again once it rests (200 ms)
    assert_eq!(h.state().view.drawn_lod(), Some(0));
    h.state_mut().view.camera.orbit(4.0, 0.0);
    h.state_mut().view.moved_by_hand();
    h.step();
    assert_eq!(h.state().view.drawn_lod(), Some(1));
    std::thread::sleep(std::time::Duration::from_millis(300));
    h.run();
    assert_eq!(h.state().view.drawn_lod(), Some(0));
    let kept: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&settings).unwrap()).unwrap();
    assert_eq!(kept["large_view"], true);
    // the next session starts large
    let mut next = harness();
    assert_eq!(next.state_mut().use_settings(settings.clone()), None);
    next.run();
    assert!(next.state().large_view);
    assert!(region(&next, "3d_view").area() > 2.5 * small.area());
    // Restore: back, and kept
    h.get_by_label("Restore").click();
    h.run();
    assert!(!h.state().large_view);
    assert!((region(&h, "3d_view").area() - small.area()).abs() < 1.0);
    assert!(std::fs::read_to_string(&settings)
        .unwrap()
        .contains("\"large_view\": false"));
    // offscreen without a settings file: nothing written anywhere
    let _ = std::fs::remove_dir_all(&dir);
    let mut plain = harness();
    plain.run();
    plain.get_by_label("Enlarge").click();
    plain.run();
    assert!(plain.state().large_view && !settings.exists());
}

/// Hovering a bundle in the 3D view names it with its force at the cursor and highlights it
/// in the view and its curve; a click keeps it highlighted after the pointer leaves, a click
/// on nothing lets it go; hovering a curve in the bundle plot highlights its bundle in 3D.
#[test]
fn bundles_link_the_3d_view_and_the_plot() {
    let mut h = harness();
    h.run();
    h.get_by_label("Enlarge").click();
    h.get_by_role_and_label(Role::Slider, "Flexion cursor")
        .set_value_accesskit(60.0);
    h.run();
    let view = region(&h, "3d_view");
    let shown = h.state().current().unwrap().clone();
    let paths = h
        .state()
        .view
        .bundle_screen_paths(&shown.scene, &shown.record, 60.0, view);
    assert_eq!(paths.len(), 6);
    // a point on a bundle's drawn path nearer to it than to any other
    let screen: Vec<Vec<egui::Pos2>> = paths.iter().map(|p| p.2.clone()).collect();
    let (k, at) = paths
        .iter()
        .enumerate()
        .flat_map(|(k, p)| {
            p.2.windows(2)
                .flat_map(|w| (1..10).map(move |i| w[0] + (w[1] - w[0]) * (i as f32 / 10.0)))
                .map(move |q| (k, q))
                .collect::<Vec<_>>()
        })
        .find(|&(k, q)| {
            view.shrink(20.0).contains(q)
                && genu::view3d::nearest_path(&screen, q, genu::view3d::PICK_PT) == Some(k)
                && screen
                    .iter()
                    .enumerate()
                    .filter(|(j, _)| *j != k)
                    .all(|(_, s)| {
                        genu::view3d::nearest_path(std::slice::from_ref(s), q, 10.0).is_none()
                    })
        })
        .expect("no bundle apart from the others in the view");
    let (name, force) = (paths[k].0.clone(), paths[k].1);
    h.hover_at(at);
    h.run();
    assert_eq!(h.state().view.hovered.as_deref(), Some(name.as_str()));
    assert_eq!(h.state().highlighted(), Some(name.as_str()));
    let tip = format!("{name}: {force:.1} N at 60°");
    assert!(
        h.query_by_label_contains(&tip).is_some(),
        "no tooltip '{tip}'"
    );
    h.snapshot("app_highlighted_bundle");
    // away from every bundle: nothing highlighted
    let empty = view.left_top() + egui::vec2(8.0, 8.0);
    h.hover_at(empty);
    h.run();
    assert_eq!(h.state().highlighted(), None);
    // a click keeps it
    let click = |h: &mut Harness<'static, GenuApp>, pos: egui::Pos2| {
        for pressed in [true, false] {
            h.event(egui::Event::PointerButton {
                pos,
                button: egui::PointerButton::Primary,
                pressed,
                modifiers: egui::Modifiers::NONE,
            });
            h.step();
        }
        h.run();
    };
    h.hover_at(at);
    h.run();
    click(&mut h, at);
    h.hover_at(empty);
    h.run();
    assert_eq!(h.state().view.pinned.as_deref(), Some(name.as_str()));
    assert_eq!(h.state().highlighted(), Some(name.as_str()));
    click(&mut h, empty);
    assert_eq!(h.state().highlighted(), None);
    // the plot: the pointer on aLCL's curve at 90° (41 N, 7 N above the next) highlights it
    let rec = &shown.record;
    let flex = rec.values("flexion_deg").unwrap();
    let alcl = rec.values("aLCL_force_N").unwrap();
    let row = (0..flex.len())
        .min_by(|&a, &b| (flex[a] - 90.0).abs().total_cmp(&(flex[b] - 90.0).abs()))
        .unwrap();
    let pos = h.state().bundle_plot_pos(flex[row], alcl[row]).unwrap();
    h.hover_at(pos);
    h.run();
    h.run();
    assert_eq!(h.state().highlighted(), Some("aLCL"));
}

/// In the axial view (the femoral parts hidden) the pointer on the painted insert reads the
/// gap there: at the compartments' closest vertex, in contact or within 0.1 mm (the contact's
/// neighbourhood within the pick's 6 points); on the insert away from it, a gap of more than
/// 1 mm; off the insert, nothing; with the femur drawn (it covers the insert), nothing.
#[test]
fn the_gap_under_the_pointer_reads_out_in_the_axial_view() {
    let mut h = harness();
    h.run();
    h.get_by_label("Enlarge").click();
    h.get_by_label("Axial").click();
    h.get_by_role_and_label(Role::Slider, "Flexion cursor")
        .set_value_accesskit(10.0);
    h.run();
    let view = region(&h, "3d_view");
    let points = h.state().view.gap_screen_points(view);
    assert!(points.len() > 1000, "{} points", points.len());
    let state = h.state();
    let paint_names: Vec<String> = ["medial", "lateral"].map(String::from).to_vec();
    for name in &paint_names {
        // the compartment's closest vertex on the screen
        let closest = points
            .iter()
            .filter(|p| {
                state.view.min_gaps().unwrap()[p.3].0 == *name && view.shrink(10.0).contains(p.0)
            })
            .min_by(|a, b| a.2.total_cmp(&b.2))
            .unwrap();
        let (got, gap) = state.view.gap_at(view, closest.0).unwrap();
        assert_eq!(&got, name);
        assert!(
            gap < 0.1,
            "{name}: {gap} mm at the closest vertex ({} mm)",
            closest.2
        );
    }
    // away from the contact, on the insert: a vertex drawn nearest the eye where it is, over
    // 1 mm clear
    let clear = points
        .iter()
        .filter(|p| view.shrink(10.0).contains(p.0))
        .find(|p| state.view.gap_at(view, p.0).is_some_and(|g| g.1 > 1.0))
        .map(|p| p.0)
        .expect("no point of the insert 1 mm clear");
    assert_eq!(
        state
            .view
            .gap_at(view, view.left_top() + egui::vec2(3.0, 3.0)),
        None
    );
    // the tooltip says it
    let (name, gap) = state.view.gap_at(view, clear).unwrap();
    h.hover_at(clear);
    h.run();
    let tip = genu::view3d::gap_text(&name, gap);
    assert!(
        h.query_by_label_contains(&tip).is_some(),
        "no tooltip '{tip}'"
    );
    // with the femur drawn the insert's top is covered: no reading
    h.get_by_label("Femur").click();
    h.run();
    assert!(h.state().view.gap_screen_points(view).is_empty());
    assert_eq!(h.state().view.gap_at(view, clear), None);
}
