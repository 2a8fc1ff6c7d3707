//! The planning figures, as PNG bytes (for the report, the README and `genu bands --png`):
//! the gap graph, the uncertainty bands, the tornado and a configuration's compartment
//! forces. Drawn by plotters on the app's font.

use crate::output::{png_bytes, Canvas};
use anyhow::{anyhow, Result};
use genu_core::planning::bands::Bands;
use genu_core::planning::sensitivity::Tornado;
use genu_core::record::Record;
use genu_core::scenario::gaps::Gaps;
use plotters::prelude::*;

const MEDIAL: RGBColor = RGBColor(31, 119, 180);
const LATERAL: RGBColor = RGBColor(214, 39, 40);
const DIFFERENCE: RGBColor = RGBColor(60, 60, 60);

/// A chart of numbers against numbers on a figure's canvas.
type Chart<'a, 'b> = ChartContext<
    'a,
    BitMapBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

fn e(x: impl std::fmt::Display) -> anyhow::Error {
    anyhow!("{x}")
}

/// A chart of driver angle (deg) against `ylabel` over `y`.
fn axes<'a, 'b: 'a>(
    area: &'a Canvas<'b>,
    title: &str,
    ylabel: &str,
    y: std::ops::Range<f64>,
) -> Result<Chart<'a, 'b>> {
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(36)
        .y_label_area_size(54)
        .build_cartesian_2d(0f64..112f64, y)
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc("flexion (driver, deg)")
        .y_desc(ylabel)
        .label_style(("sans-serif", 13))
        .draw()
        .map_err(e)?;
    Ok(chart)
}

/// Rounds a plot's top up to a tidy value above `m` (×1.15).
fn top(m: f64, step: f64) -> f64 {
    ((m * 1.15) / step).ceil().max(1.0) * step
}

/// The legend box.
fn legend<'a, 'b: 'a>(chart: &mut Chart<'a, 'b>) -> Result<()> {
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 13))
        .draw()
        .map_err(e)
}

/// The gap graph: each compartment's gap (mm) over the flexion under the distraction.
pub fn gap_graph(g: &Gaps) -> Result<Vec<u8>> {
    crate::plot::register_font();
    png_bytes((800, 420), |root| {
        let m = g
            .rows
            .iter()
            .map(|r| r.medial_gap_mm.max(r.lateral_gap_mm))
            .fold(0.0, f64::max);
        let mut chart = axes(
            root,
            &format!("Gaps under {:.0} N a compartment", g.distraction_n),
            "gap (mm)",
            0.0..top(m, 0.1).max(0.5),
        )?;
        for (name, color, pick) in [("medial", MEDIAL, 0usize), ("lateral", LATERAL, 1)] {
            let pts: Vec<(f64, f64)> = g
                .rows
                .iter()
                .map(|r| (r.driver_deg, [r.medial_gap_mm, r.lateral_gap_mm][pick]))
                .collect();
            chart
                .draw_series(LineSeries::new(pts, color.stroke_width(2)))
                .map_err(e)?
                .label(name)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
                });
        }
        legend(&mut chart)
    })
}

/// One band (p5–p95 shaded, the median dashed-thin, the nominal curve bold) on `chart`.
fn band<'a, 'b: 'a>(
    chart: &mut Chart<'a, 'b>,
    x: &[f64],
    b: &genu_core::planning::bands::Band,
    color: RGBColor,
    label: &str,
) -> Result<()> {
    let mut poly: Vec<(f64, f64)> = x.iter().copied().zip(b.p95.iter().copied()).collect();
    poly.extend(x.iter().copied().zip(b.p5.iter().copied()).rev());
    chart
        .draw_series(std::iter::once(Polygon::new(
            poly,
            color.mix(0.22).filled(),
        )))
        .map_err(e)?;
    chart
        .draw_series(LineSeries::new(
            x.iter().copied().zip(b.p50.iter().copied()),
            color.mix(0.8).stroke_width(1),
        ))
        .map_err(e)?;
    chart
        .draw_series(LineSeries::new(
            x.iter().copied().zip(b.nominal.iter().copied()),
            color.stroke_width(2),
        ))
        .map_err(e)?
        .label(label)
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2)));
    Ok(())
}

/// The bands: the compartment forces (above) and their difference with the ±67 N clinical
/// balance limits (below), each as its 5–95 % band, median and the nominal curve.
pub fn band_plot(b: &Bands, medial: &str, lateral: &str) -> Result<Vec<u8>> {
    crate::plot::register_font();
    let (m, l, d) = (
        b.band(medial).ok_or_else(|| anyhow!("no band {medial}"))?,
        b.band(lateral)
            .ok_or_else(|| anyhow!("no band {lateral}"))?,
        b.band("ml_difference_N")
            .ok_or_else(|| anyhow!("no difference band"))?,
    );
    let x = &b.driver_deg;
    png_bytes((800, 760), |root| {
        let (upper, lower) = root.split_vertically(380);
        let ymax = top(
            m.p95.iter().chain(&l.p95).copied().fold(0.0, f64::max),
            10.0,
        );
        let mut chart = axes(
            &upper,
            &format!(
                "Compartment forces: 5–95 % of {} samples (shaded), nominal (bold)",
                b.spreads.samples
            ),
            "force (N)",
            0.0..ymax,
        )?;
        band(&mut chart, x, m, MEDIAL, "medial")?;
        band(&mut chart, x, l, LATERAL, "lateral")?;
        legend(&mut chart)?;
        let reach = d
            .p95
            .iter()
            .chain(&d.p5)
            .map(|v| v.abs())
            .fold(80.0, f64::max);
        let r = top(reach, 20.0);
        let mut chart = axes(
            &lower,
            "Medial − lateral: 5–95 % band; clinical balance ±67 N",
            "difference (N)",
            -r..r,
        )?;
        for lim in [67.0, -67.0] {
            chart
                .draw_series(LineSeries::new(
                    [(0.0, lim), (112.0, lim)],
                    RGBColor(150, 150, 150).stroke_width(1),
                ))
                .map_err(e)?;
        }
        band(&mut chart, x, d, DIFFERENCE, "medial − lateral")?;
        legend(&mut chart)
    })
}

/// The tornado: the `shown` factors of largest effect (largest at the top), each a bar from
/// the plan's RMS medial–lateral difference to its low (light) and high (dark) value.
pub fn tornado_chart(t: &Tornado, shown: usize) -> Result<Vec<u8>> {
    crate::plot::register_font();
    let bars: Vec<_> = t.bars.iter().take(shown).collect();
    let n = bars.len() as u32;
    let h = 90 + 30 * n;
    png_bytes((800, h), |root| {
        let max = bars
            .iter()
            .flat_map(|b| [b.low_n, b.high_n])
            .chain([t.nominal_n])
            .filter(|v| v.is_finite())
            .fold(0.0, f64::max);
        let labels: Vec<String> = bars.iter().map(|b| b.factor.clone()).collect();
        let mut chart = ChartBuilder::on(root)
            .caption(
                "What moves the medial–lateral balance most",
                ("sans-serif", 18),
            )
            .margin(10)
            .x_label_area_size(36)
            .y_label_area_size(200)
            .build_cartesian_2d(0f64..top(max, 10.0), (0u32..n.max(1) - 1).into_segmented())
            .map_err(e)?;
        chart
            .configure_mesh()
            .disable_y_mesh()
            .y_labels(bars.len().max(1))
            .y_label_formatter(&|v| match v {
                SegmentValue::CenterOf(k) if (*k as usize) < labels.len() => {
                    labels[labels.len() - 1 - *k as usize].clone()
                }
                _ => String::new(),
            })
            .x_desc("RMS of medial − lateral over the flexion (N); light: factor low, dark: high")
            .label_style(("sans-serif", 13))
            .draw()
            .map_err(e)?;
        let (light, dark) = (RGBColor(158, 202, 225), RGBColor(33, 113, 181));
        for (k, b) in bars.iter().enumerate() {
            let row = n - 1 - k as u32;
            let mut parts = [(b.low_n, light), (b.high_n, dark)];
            // the longer part first: the shorter stays visible on top of it
            parts.sort_by(|p, q| {
                (q.0 - t.nominal_n)
                    .abs()
                    .total_cmp(&(p.0 - t.nominal_n).abs())
            });
            for (v, color) in parts {
                if !v.is_finite() {
                    continue;
                }
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [
                            (t.nominal_n.min(v), SegmentValue::Exact(row)),
                            (t.nominal_n.max(v), SegmentValue::Exact(row + 1)),
                        ],
                        color.filled(),
                    )))
                    .map_err(e)?;
            }
        }
        chart
            .draw_series(LineSeries::new(
                [
                    (t.nominal_n, SegmentValue::Exact(0)),
                    (t.nominal_n, SegmentValue::Exact(n)),
                ],
                BLACK.stroke_width(1),
            ))
            .map_err(e)?;
        Ok(())
    })
}

/// A flexion's compartment forces (N) over the driver angle.
pub fn compartments(rec: &Record, medial: &str, lateral: &str, title: &str) -> Result<Vec<u8>> {
    crate::plot::register_font();
    let x = rec
        .values("driver_deg")
        .ok_or_else(|| anyhow!("no driver_deg"))?;
    let (m, l) = (
        rec.values(medial).ok_or_else(|| anyhow!("no {medial}"))?,
        rec.values(lateral).ok_or_else(|| anyhow!("no {lateral}"))?,
    );
    png_bytes((800, 400), |root| {
        let ymax = top(m.iter().chain(&l).copied().fold(0.0, f64::max), 10.0);
        let mut chart = axes(root, title, "force (N)", 0.0..ymax)?;
        for (name, color, y) in [("medial", MEDIAL, &m), ("lateral", LATERAL, &l)] {
            chart
                .draw_series(LineSeries::new(
                    x.iter().copied().zip(y.iter().copied()),
                    color.stroke_width(2),
                ))
                .map_err(e)?
                .label(name)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
                });
        }
        legend(&mut chart)
    })
}

/// Two plans' compartment forces (N) over the driver angle: `a` solid, `b` dashed.
pub fn compartments_pair(
    a: &Record,
    b: &Record,
    medial: &str,
    lateral: &str,
    labels: (&str, &str),
) -> Result<Vec<u8>> {
    crate::plot::register_font();
    let get = |r: &Record, c: &str| r.values(c).ok_or_else(|| anyhow!("no {c}"));
    let (xa, xb) = (get(a, "driver_deg")?, get(b, "driver_deg")?);
    let series = [
        (
            format!("medial, {}", labels.0),
            MEDIAL,
            xa.clone(),
            get(a, medial)?,
            false,
        ),
        (
            format!("lateral, {}", labels.0),
            LATERAL,
            xa,
            get(a, lateral)?,
            false,
        ),
        (
            format!("medial, {}", labels.1),
            MEDIAL,
            xb.clone(),
            get(b, medial)?,
            true,
        ),
        (
            format!("lateral, {}", labels.1),
            LATERAL,
            xb,
            get(b, lateral)?,
            true,
        ),
    ];
    png_bytes((800, 420), |root| {
        let ymax = top(
            series
                .iter()
                .flat_map(|s| s.3.iter().copied())
                .fold(0.0, f64::max),
            10.0,
        );
        let mut chart = axes(
            root,
            "Compartment contact forces (N): both plans",
            "force (N)",
            0.0..ymax,
        )?;
        for (name, color, x, y, dashed) in &series {
            let pts: Vec<(f64, f64)> = x.iter().copied().zip(y.iter().copied()).collect();
            let c = *color;
            let style = if *dashed {
                c.mix(0.6).stroke_width(2)
            } else {
                c.stroke_width(2)
            };
            let drawn = if *dashed {
                // dashes: every other 2° of the curve
                chart
                    .draw_series(
                        pts.chunks(4)
                            .step_by(2)
                            .map(|seg| PathElement::new(seg.to_vec(), style)),
                    )
                    .map_err(e)?
            } else {
                chart.draw_series(LineSeries::new(pts, style)).map_err(e)?
            };
            drawn
                .label(name.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], style));
        }
        legend(&mut chart)
    })
}
