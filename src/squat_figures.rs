//! The squat's curves for two insert designs overlaid (thesis Figs. 43–45): internal tibial
//! rotation, the condyles' anteroposterior positions and the tibiofemoral force over flexion,
//! the medial-pivot dashed and the ultra-congruent solid.

use anyhow::{anyhow, Result};
use genu_core::record::Record;
use plotters::prelude::*;
use std::path::Path;

/// One design's run: its label and record.
pub type Run<'a> = (&'a str, &'a Record);

/// A panel: its title, its y axis's label, and the columns it draws with their colours.
type Panel = (&'static str, &'static str, Vec<(&'static str, RGBColor)>);

/// `(flexion, col)` pairs of a record from the descent's start (`t ≥ t0`, the settled leg).
fn curve(r: &Record, col: &str, t0: f64) -> Result<Vec<(f64, f64)>> {
    let f = r
        .values("flexion_deg")
        .ok_or_else(|| anyhow!("no flexion_deg column"))?;
    let t = r
        .values("time_s")
        .ok_or_else(|| anyhow!("no time_s column"))?;
    let y = r.values(col).ok_or_else(|| anyhow!("no column {col}"))?;
    Ok(f.iter()
        .zip(&t)
        .zip(&y)
        .filter(|((_, t), _)| **t >= t0)
        .map(|((f, _), y)| (*f, *y))
        .collect())
}

/// Draws Figs. 43–45 for `runs` (the first dashed) into `path` (PNG, written whole), from time
/// `t0` (s) on.
pub fn draw(runs: &[Run], t0: f64, path: &Path) -> Result<()> {
    crate::plot::register_font();
    let panels: [Panel; 3] = [
        (
            "Fig. 43 — internal tibial rotation",
            "rotation (deg)",
            vec![("internal_rotation_deg", RGBColor(31, 119, 180))],
        ),
        (
            "Fig. 44 — condyles on the tray from its anterior edge",
            "AP position (mm)",
            vec![
                ("medial_ap_mm", RGBColor(31, 119, 180)),
                ("lateral_ap_mm", RGBColor(214, 39, 40)),
            ],
        ),
        (
            "Fig. 45 — tibiofemoral force (5 Hz, zero phase)",
            "force (N)",
            vec![("tf_force_filt_N", RGBColor(0, 0, 0))],
        ),
    ];
    let (w, h) = (1500u32, 520u32);
    crate::output::draw_png(path, (w, h), |root| {
        let areas = root.split_evenly((1, 3));
        for (area, (title, ylabel, cols)) in areas.iter().zip(&panels) {
            let mut series = Vec::new();
            for (k, (label, r)) in runs.iter().enumerate() {
                for (col, colour) in cols {
                    if r.index(col).is_some() {
                        series.push((
                            k == 0,
                            format!("{label} {col}"),
                            *colour,
                            curve(r, col, t0)?,
                        ));
                    }
                }
            }
            let ys = series.iter().flat_map(|s| s.3.iter().map(|p| p.1));
            let (lo, hi) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| {
                (a.min(y), b.max(y))
            });
            let pad = ((hi - lo) * 0.1).max(0.5);
            let (lo, hi) = if lo.is_finite() {
                (lo - pad, hi + pad)
            } else {
                (0.0, 1.0)
            };
            let mut chart = ChartBuilder::on(area)
                .caption(*title, ("sans-serif", 15))
                .margin(10)
                .x_label_area_size(32)
                .y_label_area_size(50)
                .build_cartesian_2d(0f64..92f64, lo..hi)
                .map_err(|e| anyhow!("{e}"))?;
            chart
                .configure_mesh()
                .x_desc("flexion (deg)")
                .y_desc(*ylabel)
                .label_style(("sans-serif", 12))
                .draw()
                .map_err(|e| anyhow!("{e}"))?;
            for (dashed, label, colour, pts) in series {
                let style = colour.stroke_width(2);
                let anno = if dashed {
                    chart
                        .draw_series(DashedLineSeries::new(pts, 7, 5, style))
                        .map_err(|e| anyhow!("{e}"))?
                } else {
                    chart
                        .draw_series(LineSeries::new(pts, style))
                        .map_err(|e| anyhow!("{e}"))?
                };
                // the legend's sample dashed as its curve: two short strokes
                anno.label(label).legend(move |(x, y)| {
                    let stroke = |a: i32, b: i32| {
                        // relative to the anchor at (x, y)
                        PathElement::new(vec![(a, 0), (b, 0)], colour.stroke_width(2))
                    };
                    // solid: the two strokes meet
                    let gap = if dashed { (7, 11) } else { (9, 9) };
                    EmptyElement::at((x, y)) + stroke(0, gap.0) + stroke(gap.1, 18)
                });
            }
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperLeft)
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 11))
                .draw()
                .map_err(|e| anyhow!("{e}"))?;
        }
        Ok(())
    })
}
