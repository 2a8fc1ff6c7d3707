//! `genu report` as a user opens it: one self-contained HTML file that headless Chromium
//! (Debian's `chromium`, which tests/run.sh installs) renders with every figure decoded; the
//! same bytes for any thread count; a second plan compared side by side.

use std::path::{Path, PathBuf};
use std::process::Command;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("genu-report-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The report of varus 1° with aMCL released 2 %, compared with the plan `compare`.
fn report(out: &Path, threads: &str, compare: &Path) {
    let o = Command::new(env!("CARGO_BIN_EXE_genu"))
        .args([
            "report",
            "--varus",
            "1",
            "--release",
            "aMCL=2",
            "--threads",
            threads,
        ])
        .arg("--compare")
        .arg(compare)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// Headless Chromium with the flags a closed network needs (no background connections).
fn chromium(profile: &Path) -> Command {
    let exe = ["/usr/bin/chromium", "/usr/bin/chromium-browser"]
        .into_iter()
        .find(|p| Path::new(p).exists())
        .expect(
            "Debian's chromium is missing: tests/run.sh installs it (apt-get install chromium)",
        );
    let mut c = Command::new(exe);
    c.args([
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
    ])
    .arg(format!("--user-data-dir={}", profile.display()));
    c
}

#[test]
fn the_report_is_whole_and_renders_in_chromium() {
    let d = tmp("html");
    // the plan compared with: auto-balance's from the same start
    let other = d.join("balanced.toml");
    let o = Command::new(env!("CARGO_BIN_EXE_genu"))
        .args([
            "balance",
            "--varus",
            "1",
            "--release",
            "aMCL=2",
            "--free",
            "varus,release:aMCL",
            "--out",
        ])
        .arg(&other)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (one, two) = (d.join("r1.html"), d.join("r2.html"));
    report(&one, "1", &other);
    report(&two, "2", &other);
    let html = std::fs::read_to_string(&one).unwrap();
    assert_eq!(
        html,
        std::fs::read_to_string(&two).unwrap(),
        "the same report for any thread count"
    );
    for needle in [
        "not a medical device",
        "<h2>Plan</h2>",
        "<td>varus</td><td>+1.0°</td>",
        "aMCL +2.0 %",
        "<h2>Criteria</h2>",
        "clinical balance",
        "probability (Monte Carlo)",
        "<h2>Gaps</h2>",
        "extension (5–10°)",
        "<h2>Varus/valgus stress test</h2>",
        "<h2>Uncertainty</h2>",
        "<h2>Sensitivity</h2>",
        "FNV-1a",
        "<h2>Compared with",
        "<td>release aMCL</td><td>+2.0 %</td>",
    ] {
        assert!(html.contains(needle), "the report lacks {needle:?}");
    }
    assert!(
        !html.contains("NaN") && !html.contains("inf "),
        "a number is not finite"
    );
    assert!(
        !html.contains("src=\"http") && !html.contains("href=\"http"),
        "not self-contained"
    );
    assert_eq!(html.matches("data:image/png;base64,").count(), 5);
    // the browser: every figure decodes (the page's own check marks its body), and it paints
    let url = format!("file://{}", one.display());
    let o = chromium(&d.join("profile"))
        .args(["--virtual-time-budget=5000", "--dump-dom", &url])
        .output()
        .unwrap();
    let dom = String::from_utf8_lossy(&o.stdout);
    assert!(
        dom.contains("data-figures=\"5 of 5\""),
        "{}",
        &dom[..dom.len().min(400)]
    );
    let shot = d.join("shot.png");
    let o = chromium(&d.join("profile2"))
        .args(["--window-size=1000,1600"])
        .arg(format!("--screenshot={}", shot.display()))
        .arg(&url)
        .output()
        .unwrap();
    assert!(shot.exists(), "{}", String::from_utf8_lossy(&o.stderr));
    let img = image::open(&shot).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), (1000, 1600));
    // text and figures: a good share of the page is not white, and the intended-use box's
    // red border is there
    let ink = img
        .pixels()
        .filter(|p| p.0.iter().any(|&c| c < 200))
        .count();
    assert!(ink > 1000 * 1600 / 50, "{ink} dark pixels");
    let red = img
        .pixels()
        .filter(|p| p.0[0] > 150 && p.0[1] < 40 && p.0[2] < 40)
        .count();
    assert!(red > 500, "{red} red pixels");
    let _ = std::fs::remove_dir_all(&d);
}
