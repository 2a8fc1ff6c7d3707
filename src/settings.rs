//! The app's choices that persist between sessions (the layout), in a small JSON file in the
//! user's configuration directory: `$XDG_CONFIG_HOME/genu/app.json`, else
//! `$HOME/.config/genu/app.json`. Only the window reads and writes it; offscreen renders and
//! tests start from the defaults (deterministic), unless given a file.

use crate::output::write_atomic;
use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// What the app remembers.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct Settings {
    /// The balancing tab's layout with the 3D view large and the plots beside it.
    pub large_view: bool,
}

impl Settings {
    /// Where the window keeps them, if a configuration directory can be named.
    pub fn default_path() -> Option<PathBuf> {
        let base = std::env::var_os("XDG_CONFIG_HOME")
            .filter(|d| !d.is_empty())
            .map(PathBuf::from)
            .or_else(|| {
                std::env::var_os("HOME")
                    .filter(|d| !d.is_empty())
                    .map(|h| PathBuf::from(h).join(".config"))
            })?;
        Some(base.join("genu").join("app.json"))
    }

    /// The settings in `path`: the defaults where there is no file; where it cannot be read or
    /// parsed, the defaults and why (the app says so and carries on).
    pub fn load(path: &Path) -> (Settings, Option<String>) {
        let bytes = match std::fs::read(path) {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                return (Settings::default(), None)
            }
            Err(e) => {
                return (
                    Settings::default(),
                    Some(format!("{}: cannot read the settings: {e}", path.display())),
                )
            }
        };
        match serde_json::from_slice(&bytes) {
            Ok(s) => (s, None),
            Err(e) => (
                Settings::default(),
                Some(format!(
                    "{}:{}:{}: settings not understood ({e}); the defaults are used",
                    path.display(),
                    e.line(),
                    e.column()
                )),
            ),
        }
    }

    /// Writes them to `path` whole (its folder made if need be).
    pub fn save(&self, path: &Path) -> Result<()> {
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir)
                .with_context(|| format!("cannot make the folder {}", dir.display()))?;
        }
        let mut text = serde_json::to_string_pretty(self)?;
        text.push('\n');
        write_atomic(path, text.as_bytes())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Saved and loaded back; no file gives the defaults; a broken file gives the defaults and
    /// a message with its file, line and column; unknown fields are ignored (a newer genu's).
    #[test]
    fn settings_round_trip_and_bad_files_fall_back() {
        let dir = std::env::temp_dir().join(format!("genu-settings-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let path = dir.join("genu").join("app.json");
        assert_eq!(Settings::load(&path), (Settings::default(), None));
        let s = Settings { large_view: true };
        s.save(&path).unwrap();
        assert_eq!(Settings::load(&path), (s, None));
        std::fs::write(&path, "{\"large_view\": true, \"later\": 3}").unwrap();
        assert_eq!(Settings::load(&path).0, s);
        std::fs::write(&path, "{\n  \"large_view\": yes\n}").unwrap();
        let (got, why) = Settings::load(&path);
        assert_eq!(got, Settings::default());
        let why = why.unwrap();
        assert!(why.contains("app.json:2:"), "{why}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
