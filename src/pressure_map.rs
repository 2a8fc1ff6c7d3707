//! The squat's tibiofemoral pressure maps as a PNG (thesis Fig. 46): the insert seen from
//! above at chosen flexions, each element a square coloured by its pressure on one MPa scale
//! shared by every panel, with the scale's colour bar.

use anyhow::{anyhow, Result};
use genu_core::scenario::squat::Squat;
use plotters::prelude::*;
use std::path::Path;

/// A colour for `t` in [0, 1]: dark blue through green to yellow (viridis-like), monotone in
/// lightness, so that the map reads in grey too.
pub fn colour(t: f64) -> RGBColor {
    const STOPS: [(f64, [f64; 3]); 5] = [
        (0.0, [68.0, 1.0, 84.0]),
        (0.25, [59.0, 82.0, 139.0]),
        (0.5, [33.0, 145.0, 140.0]),
        (0.75, [94.0, 201.0, 98.0]),
        (1.0, [253.0, 231.0, 37.0]),
    ];
    let t = t.clamp(0.0, 1.0);
    let k = STOPS.iter().position(|s| s.0 >= t).unwrap_or(4).max(1);
    let (a, b) = (STOPS[k - 1], STOPS[k]);
    let u = (t - a.0) / (b.0 - a.0);
    let c = |i: usize| (a.1[i] + u * (b.1[i] - a.1[i])).round() as u8;
    RGBColor(c(0), c(1), c(2))
}

/// The largest pressure of the maps taken nearest `flexions` (MPa).
pub fn largest(s: &Squat, flexions: &[f64]) -> f64 {
    flexions
        .iter()
        .flat_map(|&d| s.map_near(d))
        .map(|p| p.pressure_mpa)
        .fold(0.0, f64::max)
}

/// Draws the maps taken nearest `flexions` (deg) into `path` (PNG, written whole or not at
/// all), `title` above them; the element squares `cell_mm` wide, the scale from 0 to `top`
/// (MPa; `None`: these maps' largest). Returns the scale's top.
pub fn draw(
    s: &Squat,
    flexions: &[f64],
    title: &str,
    cell_mm: f64,
    top: Option<f64>,
    path: &Path,
) -> Result<f64> {
    crate::plot::register_font();
    let maps: Vec<_> = flexions.iter().map(|&d| s.map_near(d)).collect();
    let top = top.unwrap_or_else(|| largest(s, flexions)).max(1e-9);
    let (w, h) = (420 * flexions.len() as u32 + 120, 520);
    crate::output::draw_png(path, (w, h), |root| {
        let (main, bar) = root.split_horizontally(w - 120);
        let main = main
            .titled(title, ("sans-serif", 18))
            .map_err(|e| anyhow!("{e}"))?;
        let panels = main.split_evenly((1, flexions.len()));
        for (panel, map) in panels.iter().zip(&maps) {
            let f = map.first().map_or(f64::NAN, |p| p.flexion_deg);
            let mut chart = ChartBuilder::on(panel)
                .caption(format!("{f:.1}° flexion"), ("sans-serif", 15))
                .margin(10)
                .x_label_area_size(30)
                .y_label_area_size(40)
                .build_cartesian_2d(-45f64..45f64, -30f64..30f64)
                .map_err(|e| anyhow!("{e}"))?;
            chart
                .configure_mesh()
                .x_desc("z, medial to the right (mm)")
                .y_desc("x: anterior (mm)")
                .disable_mesh()
                .label_style(("sans-serif", 11))
                .draw()
                .map_err(|e| anyhow!("{e}"))?;
            let half = cell_mm / 2.0;
            chart
                .draw_series(map.iter().map(|p| {
                    Rectangle::new(
                        [
                            (p.z_mm - half, p.x_mm - half),
                            (p.z_mm + half, p.x_mm + half),
                        ],
                        colour(p.pressure_mpa / top).filled(),
                    )
                }))
                .map_err(|e| anyhow!("{e}"))?;
        }
        // the colour bar
        let mut cb = ChartBuilder::on(&bar)
            .margin_top(60)
            .margin_bottom(50)
            .margin_right(50)
            .y_label_area_size(45)
            .caption("MPa", ("sans-serif", 14))
            .build_cartesian_2d(0f64..1f64, 0f64..top)
            .map_err(|e| anyhow!("{e}"))?;
        cb.configure_mesh()
            .disable_x_axis()
            .disable_mesh()
            .label_style(("sans-serif", 11))
            .draw()
            .map_err(|e| anyhow!("{e}"))?;
        let n = 100;
        cb.draw_series((0..n).map(|k| {
            let (a, b) = (top * k as f64 / n as f64, top * (k + 1) as f64 / n as f64);
            Rectangle::new([(0.0, a), (1.0, b)], colour((a + b) / 2.0 / top).filled())
        }))
        .map_err(|e| anyhow!("{e}"))?;
        Ok(())
    })?;
    Ok(top)
}

#[cfg(test)]
mod tests {
    use super::colour;

    /// The scale runs from dark to light, monotone in luminance.
    #[test]
    fn the_scale_grows_lighter() {
        let lum = |c: plotters::style::RGBColor| {
            0.2126 * c.0 as f64 + 0.7152 * c.1 as f64 + 0.0722 * c.2 as f64
        };
        let mut last = -1.0;
        for k in 0..=100 {
            let l = lum(colour(k as f64 / 100.0));
            assert!(l > last, "at {k}");
            last = l;
        }
    }
}
