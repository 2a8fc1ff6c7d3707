//! What the machine must have for genu's window and for its offscreen renderer, checked
//! before either starts: a missing piece is a `genu: error:` line that names it and the
//! Debian package that provides it, not a panic deep inside the windowing or GPU libraries.

use anyhow::{anyhow, Result};
use std::path::{Path, PathBuf};

/// The shared libraries the window loads at run time (winit's X11 backend and xkbcommon load
/// them by name, so a missing one shows only when the window opens) and the Debian package
/// of each.
pub const WINDOW_LIBRARIES: [(&str, &str); 8] = [
    ("libX11.so.6", "libx11-6"),
    ("libX11-xcb.so.1", "libx11-xcb1"),
    ("libxcb.so.1", "libxcb1"),
    ("libXcursor.so.1", "libxcursor1"),
    ("libXrandr.so.2", "libxrandr2"),
    ("libXi.so.6", "libxi6"),
    ("libxkbcommon.so.0", "libxkbcommon0"),
    ("libxkbcommon-x11.so.0", "libxkbcommon-x11-0"),
];

/// The folders the dynamic loader searches besides its cache and `LD_LIBRARY_PATH`.
const SYSTEM_LIBRARY_DIRS: [&str; 6] = [
    "/lib",
    "/usr/lib",
    "/lib64",
    "/usr/lib64",
    "/lib/x86_64-linux-gnu",
    "/usr/lib/x86_64-linux-gnu",
];

/// The libraries of `wanted` that `present` does not know, as an error naming each and the
/// packages to install; `Ok` when all are there.
pub fn require_libraries(wanted: &[(&str, &str)], present: impl Fn(&str) -> bool) -> Result<()> {
    let missing: Vec<&(&str, &str)> = wanted.iter().filter(|(lib, _)| !present(lib)).collect();
    if missing.is_empty() {
        return Ok(());
    }
    let libs: Vec<&str> = missing.iter().map(|(l, _)| *l).collect();
    let packages: Vec<&str> = missing.iter().map(|(_, p)| *p).collect();
    Err(anyhow!(
        "the window needs {} (not found); on Debian: apt-get install {} (or, without a display, \
         `genu render --out app.png` draws the app into a PNG)",
        libs.join(", "),
        packages.join(" ")
    ))
}

/// The library names in `ldconfig -p`'s listing (`\tlibX11.so.6 (libc6,x86-64) => /lib/…`).
pub fn ldconfig_names(listing: &str) -> Vec<String> {
    listing
        .lines()
        .filter(|l| l.contains("=>"))
        .filter_map(|l| l.split_whitespace().next())
        .map(str::to_string)
        .collect()
}

/// A predicate telling whether the dynamic loader can find a library by name: in its cache
/// (`ldconfig -p`), in `LD_LIBRARY_PATH` or in the system folders. `None` when the cache
/// cannot be read (no `ldconfig`): then nothing can be told.
fn loader_lookup() -> Option<impl Fn(&str) -> bool> {
    let listing = ["/sbin/ldconfig", "/usr/sbin/ldconfig", "ldconfig"]
        .iter()
        .find_map(|exe| std::process::Command::new(exe).arg("-p").output().ok())
        .filter(|o| o.status.success())?;
    let cached = ldconfig_names(&String::from_utf8_lossy(&listing.stdout));
    let mut dirs: Vec<PathBuf> = std::env::var_os("LD_LIBRARY_PATH")
        .map(|p| std::env::split_paths(&p).collect())
        .unwrap_or_default();
    dirs.extend(SYSTEM_LIBRARY_DIRS.iter().map(PathBuf::from));
    Some(move |lib: &str| {
        cached.iter().any(|c| c == lib) || dirs.iter().any(|d| d.join(lib).exists())
    })
}

/// Checks that the window's libraries are there (a no-op where the loader's cache cannot be
/// read).
pub fn check_window() -> Result<()> {
    match loader_lookup() {
        Some(present) => require_libraries(&WINDOW_LIBRARIES, present),
        None => Ok(()),
    }
}

/// Checks that wgpu finds a graphics adapter for the offscreen renderer (a GPU, or Mesa's
/// software renderers).
pub fn check_render_adapter() -> Result<()> {
    use eframe::egui_wgpu::wgpu;
    let setup = egui_kittest::wgpu::default_wgpu_setup();
    let instance = pollster::block_on(setup.new_instance());
    let adapters = pollster::block_on(instance.enumerate_adapters(wgpu::Backends::all()));
    let usable = adapters
        .iter()
        .any(|a| a.get_info().backend != wgpu::Backend::Noop);
    if usable {
        Ok(())
    } else {
        Err(anyhow!(
            "no graphics adapter found for the offscreen renderer: it needs a GPU driver or \
             Mesa's software renderer (on Debian: apt-get install mesa-vulkan-drivers)"
        ))
    }
}

/// A panic's message (its payload, when it is text).
pub fn panic_message(info: &std::panic::PanicHookInfo) -> String {
    info.payload()
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| info.payload().downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown cause".into())
}

/// Runs `f`, turning a panic inside it into an error that says `what` failed and why (for
/// the windowing and GPU libraries, which panic on some missing system pieces that
/// [`check_window`] and [`check_render_adapter`] cannot foresee). The panic's own report is
/// kept off stderr.
pub fn catch_panic<T>(what: &str, f: impl FnOnce() -> T) -> Result<T> {
    let message = std::sync::Arc::new(std::sync::Mutex::new(String::new()));
    let seen = message.clone();
    let previous = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        *genu_core::sync::lock(&seen) = panic_message(info);
    }));
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
    std::panic::set_hook(previous);
    result.map_err(|_| anyhow!("{what} failed: {}", genu_core::sync::lock(&message)))
}

/// A private runtime directory where the environment names none. Vulkan's device-selection
/// layer asks for a Wayland display, and without `XDG_RUNTIME_DIR` the Wayland client prints
/// "error: XDG_RUNTIME_DIR is invalid or not set in the environment." on a window or render
/// that is fine (a CI machine, a shell without a login session). The directory (0700, under
/// the temporary directory) is removed when this is dropped.
pub struct RuntimeDir(Option<PathBuf>);

impl RuntimeDir {
    /// Sets `XDG_RUNTIME_DIR` to a private directory unless it names one already. Call before
    /// any other thread starts (it changes the environment).
    pub fn ensure() -> RuntimeDir {
        let given = std::env::var_os("XDG_RUNTIME_DIR").map(PathBuf::from);
        if given.is_some_and(|d| d.is_absolute() && d.is_dir()) {
            return RuntimeDir(None);
        }
        let dir = std::env::temp_dir().join(format!("genu-runtime-{}", std::process::id()));
        let mut builder = std::fs::DirBuilder::new();
        #[cfg(unix)]
        std::os::unix::fs::DirBuilderExt::mode(&mut builder, 0o700);
        if builder.create(&dir).is_err() {
            return RuntimeDir(None);
        }
        std::env::set_var("XDG_RUNTIME_DIR", &dir);
        RuntimeDir(Some(dir))
    }

    /// The directory made, if one was.
    pub fn made(&self) -> Option<&Path> {
        self.0.as_deref()
    }
}

impl Drop for RuntimeDir {
    fn drop(&mut self) {
        if let Some(dir) = &self.0 {
            let _ = std::fs::remove_dir_all(dir);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_missing_window_library_is_named_with_its_package() {
        let present = |lib: &str| !lib.starts_with("libxkbcommon-x11") && lib != "libXi.so.6";
        let e = require_libraries(&WINDOW_LIBRARIES, present)
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("the window needs libXi.so.6, libxkbcommon-x11.so.0 (not found)"),
            "{e}"
        );
        assert!(
            e.contains("apt-get install libxi6 libxkbcommon-x11-0 "),
            "{e}"
        );
        assert!(require_libraries(&WINDOW_LIBRARIES, |_| true).is_ok());
    }

    #[test]
    fn ldconfig_listing_gives_the_library_names() {
        let listing = "612 libs found in cache `/etc/ld.so.cache'\n\
            \tlibxkbcommon-x11.so.0 (libc6,x86-64) => /lib/x86_64-linux-gnu/libxkbcommon-x11.so.0\n\
            \tlibX11.so.6 (libc6,x86-64) => /lib/x86_64-linux-gnu/libX11.so.6\n";
        assert_eq!(
            ldconfig_names(listing),
            vec!["libxkbcommon-x11.so.0", "libX11.so.6"]
        );
    }

    #[test]
    fn a_panic_becomes_an_error_that_says_what_failed() {
        let e = catch_panic("the renderer", || -> u8 { panic!("No adapter found") })
            .unwrap_err()
            .to_string();
        assert_eq!(e, "the renderer failed: No adapter found");
        assert_eq!(catch_panic("x", || 7).unwrap(), 7);
    }
}
