//! Every WGSL shader in `shaders/` parses and validates with naga (CPU only: no GPU, no
//! display), with the entry points the viewport's pipelines name, and the binary embeds the
//! same text.

use naga::valid::{Capabilities, ValidationFlags, Validator};
use std::path::Path;

fn validate(name: &str, text: &str) -> naga::Module {
    let module = naga::front::wgsl::parse_str(text)
        .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(text)));
    Validator::new(ValidationFlags::all(), Capabilities::empty())
        .validate(&module)
        .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(text)));
    module
}

#[test]
fn every_shader_validates_with_its_entry_points() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
    let mut seen = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "wgsl") {
            let name = path.file_name().unwrap().to_string_lossy().to_string();
            let text = std::fs::read_to_string(&path).unwrap();
            let module = validate(&name, &text);
            let stages: Vec<(String, naga::ShaderStage)> = module
                .entry_points
                .iter()
                .map(|e| (e.name.clone(), e.stage))
                .collect();
            assert!(
                stages.contains(&("vs_main".into(), naga::ShaderStage::Vertex)),
                "{name}: {stages:?}"
            );
            assert!(
                stages.contains(&("fs_main".into(), naga::ShaderStage::Fragment)),
                "{name}: {stages:?}"
            );
            seen += 1;
        }
    }
    assert_eq!(seen, 2, "expected mesh.wgsl and lines.wgsl");
    // what the binary compiles is what is on disk
    assert_eq!(
        genu::render::MESH_WGSL,
        std::fs::read_to_string(dir.join("mesh.wgsl")).unwrap()
    );
    assert_eq!(
        genu::render::LINES_WGSL,
        std::fs::read_to_string(dir.join("lines.wgsl")).unwrap()
    );
}

#[test]
fn a_broken_shader_is_caught() {
    // the check is real: a type error fails validation
    let bad =
        genu::render::LINES_WGSL.replace("return vec4<f32>(v.color, 1.0);", "return v.color;");
    let module = naga::front::wgsl::parse_str(&bad);
    let failed = match module {
        Err(_) => true,
        Ok(m) => Validator::new(ValidationFlags::all(), Capabilities::empty())
            .validate(&m)
            .is_err(),
    };
    assert!(failed);
}

/// The vendored egui-wgpu (vendor/egui-wgpu/PATCH.md) chooses its texture filtering by a
/// pipeline-overridable constant, which the renderer sets, instead of by a uniform: a software
/// rasterizer runs both sides of a branch on a uniform.
#[test]
fn the_vendored_egui_shader_chooses_its_filtering_per_pipeline() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("vendor/egui-wgpu/src");
    let text = std::fs::read_to_string(dir.join("egui.wgsl")).unwrap();
    let module = validate("egui.wgsl", &text);
    let filtering: Vec<_> = module
        .overrides
        .iter()
        .filter(|(_, o)| o.name.as_deref() == Some("PREDICTABLE_TEXTURE_FILTERING"))
        .collect();
    assert_eq!(filtering.len(), 1, "egui.wgsl declares the constant once");
    assert_eq!(
        module.types[filtering[0].1.ty].inner,
        naga::TypeInner::Scalar(naga::Scalar::BOOL)
    );
    assert!(
        !text.contains("r_locals.predictable_texture_filtering"),
        "no branch on the uniform is left"
    );
    let renderer = std::fs::read_to_string(dir.join("renderer.rs")).unwrap();
    assert!(
        renderer.contains("\"PREDICTABLE_TEXTURE_FILTERING\""),
        "the renderer sets the constant"
    );
}

/// The vendored copy is the one built: Cargo.lock's egui-wgpu comes from the path, not from
/// crates.io (a `[patch.crates-io]` whose version no longer matches is dropped with only a
/// warning, e.g. after eframe moves to a newer egui-wgpu).
#[test]
fn the_build_uses_the_vendored_egui_wgpu() {
    let lock =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("Cargo.lock")).unwrap();
    let entries: Vec<&str> = lock
        .split("[[package]]")
        .filter(|p| p.contains("\nname = \"egui-wgpu\"\n"))
        .collect();
    assert_eq!(entries.len(), 1, "one egui-wgpu in the build: {entries:?}");
    assert!(
        !entries[0].contains("source = "),
        "egui-wgpu is taken from its registry, not from vendor/egui-wgpu: {}",
        entries[0]
    );
    let manifest = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("vendor/egui-wgpu/Cargo.toml"),
    )
    .unwrap();
    let version = entries[0]
        .lines()
        .find_map(|l| l.strip_prefix("version = "))
        .unwrap();
    assert!(
        manifest.contains(&format!("\nversion = {version}\n")),
        "the vendored manifest is egui-wgpu {version}"
    );
}
