//! Where a model comes from: the built-in balanced TKA model, or a model file with its mesh
//! paths relative to its folder.

use genu_core::model::{Model, Variation};
use std::path::{Path, PathBuf};

/// The built-in, balanced TKA model.
pub const BUILTIN_MODEL: &str = include_str!("../assets/models/tka_balancing.toml");
/// Its name in messages.
pub const BUILTIN_NAME: &str = "<built-in tka_balancing.toml>";
/// The built-in squat models (thesis §3.3), by insert design.
pub const BUILTIN_SQUATS: [(&str, &str); 2] = [
    ("uc", include_str!("../assets/models/squat_uc.toml")),
    ("mp", include_str!("../assets/models/squat_mp.toml")),
];

/// A model's text, the name its messages give it (the file's path) and the folder its mesh
/// paths are relative to.
#[derive(Debug, Clone, PartialEq)]
pub struct Source {
    /// The model file's text.
    pub text: String,
    /// Its name in messages (the file's path, or the built-in model's name).
    pub name: String,
    /// The folder its mesh paths are relative to.
    pub base: PathBuf,
}

impl Source {
    /// The built-in balanced TKA model.
    pub fn builtin() -> Source {
        Source {
            text: BUILTIN_MODEL.to_string(),
            name: BUILTIN_NAME.to_string(),
            base: ".".into(),
        }
    }

    /// The built-in squat model with the insert `design` (`uc`, `mp`), if there is one.
    pub fn builtin_squat(design: &str) -> Option<Source> {
        BUILTIN_SQUATS
            .iter()
            .find(|(d, _)| *d == design)
            .map(|(d, text)| Source {
                text: text.to_string(),
                name: format!("<built-in squat_{d}.toml>"),
                base: ".".into(),
            })
    }

    /// A model file (read whole; its errors name the path).
    pub fn from_file(path: &Path) -> anyhow::Result<Source> {
        let text =
            genu_core::budget::read_text(path, genu_core::budget::MAX_MODEL_BYTES, "model file")
                .map_err(|e| anyhow::anyhow!("cannot read the model file {e}"))?;
        Ok(Source {
            text,
            name: path.display().to_string(),
            base: path.parent().map(Path::to_path_buf).unwrap_or_default(),
        })
    }

    /// The model file `path`, or the built-in model without one.
    pub fn from_option(path: Option<&Path>) -> anyhow::Result<Source> {
        path.map_or_else(|| Ok(Source::builtin()), Source::from_file)
    }

    /// Whether this is the built-in model.
    pub fn is_builtin(&self) -> bool {
        self.name == BUILTIN_NAME
    }

    /// The model with an implant variation.
    pub fn model(&self, variation: &Variation) -> genu_core::Result<Model> {
        Model::from_str_with(&self.text, &self.name, &self.base, variation)
    }
}
