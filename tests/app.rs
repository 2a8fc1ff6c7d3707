//! The planning app, offscreen (egui_kittest on wgpu, Mesa's software renderer, no GPU and no
//! display): reference snapshots, and driving it like a user — find a slider by its label,
//! change it, and check that the results and the summary change the way the physics says.
//! Results are computed on the UI thread here and timings hidden, so images are
//! deterministic.

use egui::accesskit::Role;
use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;
use genu::app::GenuApp;
use genu::cli::{BUILTIN_MODEL, BUILTIN_NAME};
use std::sync::Arc;

fn harness() -> Harness<'static, GenuApp> {
    Harness::builder()
        .with_size(egui::vec2(1280.0, 800.0))
        .with_theme(egui::Theme::Light)
        .wgpu()
        .build_eframe(|cc| GenuApp::new(Arc::new(BUILTIN_MODEL.to_string()), BUILTIN_NAME.to_string(), &cc.egui_ctx, true))
}

fn peak(h: &Harness<'static, GenuApp>, col: &str) -> f64 {
    h.state().current().unwrap().record.values(col).unwrap().into_iter().fold(0.0, f64::max)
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
    h.get_by_role_and_label(Role::Slider, "Varus + / valgus −").set_value_accesskit(4.0);
    h.run();
    let v = h.state().current().unwrap().request.variation;
    assert_eq!(v.varus_deg, 4.0);
    assert!(peak(&h, "lateral_contact_N") > lateral0 + 50.0, "lateral {} vs {lateral0}", peak(&h, "lateral_contact_N"));
    assert!(peak(&h, "pLCL_force_N") > lcl0);
    // the summary follows: the varus tray unloads the medial side and fails the balance check
    h.get_by_label_contains("Clinical balance");
    assert!(h.query_by_label_contains("at 10°, 45°, 90°): not met").is_some());
    h.snapshot("app_varus_4");
}

#[test]
fn thicker_insert_raises_the_total_contact() {
    let mut h = harness();
    h.run();
    let total0 = peak(&h, "total_contact_N");
    h.get_by_role_and_label(Role::Slider, "Insert thickness").set_value_accesskit(2.0);
    h.run();
    assert!(peak(&h, "total_contact_N") > 2.0 * total0, "{} vs {total0}", peak(&h, "total_contact_N"));
    h.snapshot("app_insert_plus_2mm");
}

#[test]
fn genu_render_writes_the_app_headless() {
    let dir = std::env::temp_dir().join(format!("genu-render-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("app.png");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_genu"))
        .args(["render", "--thickness", "2", "--size", "1000x700", "--out"])
        .arg(&out)
        .env_remove("DISPLAY")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let img = image::open(&out).unwrap();
    assert_eq!((img.width(), img.height()), (1000, 700));
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_genu")).args(["render", "--size", "10x10", "--out"]).arg(dir.join("x.png")).output().unwrap();
    assert!(String::from_utf8_lossy(&o.stderr).contains("--size '10x10': expected WxH in pixels"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn export_writes_the_current_run_like_genu_simulate() {
    let dir = std::env::temp_dir().join(format!("genu-app-export-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("run.csv");
    let mut h = harness();
    h.run();
    h.get_by_role(Role::TextInput).set_text_value_accesskit(out.to_str().unwrap());
    h.run();
    h.get_by_label("Current run (CSV)").click();
    h.run();
    let csv = std::fs::read_to_string(&out).unwrap();
    assert!(csv.starts_with("driver_deg,flexion_deg,aMCL_force_N,"));
    assert_eq!(csv.lines().count(), 107);
    let meta: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("run.csv.json")).unwrap()).unwrap();
    assert_eq!(meta["run"]["exported_from"], "app");
    // a second export refuses to overwrite
    h.get_by_label("Current run (CSV)").click();
    h.run();
    assert!(h.query_by_label_contains("exists; pass --force").is_some());
    std::fs::remove_dir_all(&dir).unwrap();
}
