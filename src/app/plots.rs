//! Plots: bundle forces and compartment forces over the flexion, the balanced baseline faint
//! behind, the 50 N calibration limit, lift-off ranges and the flexion cursor.

use super::{ForceUnit, Shown};
use egui::Color32;
use egui_plot::{HLine, HoverPosition, Line, Plot, PlotPoints, VLine};

const BUNDLE_COLOURS: [Color32; 6] = [
    Color32::from_rgb(31, 119, 180),
    Color32::from_rgb(255, 127, 14),
    Color32::from_rgb(44, 160, 44),
    Color32::from_rgb(214, 39, 40),
    Color32::from_rgb(148, 103, 189),
    Color32::from_rgb(140, 86, 75),
];

fn points(s: &Shown, col: &str, k: f64) -> Vec<[f64; 2]> {
    let x = s.record.values("flexion_deg").unwrap_or_default();
    let y = s.record.values(col).unwrap_or_default();
    x.into_iter().zip(y).map(|(a, b)| [a, b * k]).collect()
}

/// Hover read-out with units: `name: 12.3 N at 45.0°`.
fn readout(unit: &'static str) -> impl Fn(&HoverPosition<'_>) -> Option<String> {
    move |pos| match pos {
        HoverPosition::NearDataPoint {
            plot_name,
            position,
            ..
        } if !plot_name.is_empty() => Some(format!(
            "{plot_name}: {:.1} {unit} at {:.1}°",
            position.y, position.x
        )),
        _ => None,
    }
}

/// Grid lines closer than this (points) are not drawn (egui_plot's default, 8, draws three
/// levels of faint lines; a software rasterizer pays for every one of them).
const GRID_MIN_SPACING: f32 = 24.0;

/// Grid steps from the 1–2–5 series: the smallest at least `base` (egui_plot's smallest step
/// that keeps lines `GRID_MIN_SPACING` apart), then two coarser ones that it divides (1, 5,
/// 10; 2, 10, 20; 5, 10, 50 — times a power of ten). Forces are labelled at every such step,
/// where powers of ten alone would label only 0, 100 and 200 N on a plot that reaches 220 N.
pub fn nice_steps(base: f64) -> [f64; 3] {
    let base = if base.is_finite() && base > 0.0 {
        base
    } else {
        1.0
    };
    let decade = 10f64.powf(base.log10().floor());
    let m = [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .find(|m| m * decade >= base * (1.0 - 1e-12))
        .unwrap_or(10.0);
    let s0 = m * decade;
    match m as u32 {
        2 => [s0, 5.0 * s0, 10.0 * s0],
        5 => [s0, 2.0 * s0, 10.0 * s0],
        _ => [s0, 5.0 * s0, 10.0 * s0],
    }
}

/// The legend name of the vertical line at the flexion angle the 3D view shows.
const CURSOR: &str = "flexion cursor";

/// The flexion cursor: a vertical line at `deg`, unless its legend entry is hidden.
fn cursor(p: &mut egui_plot::PlotUi, shown: bool, deg: f64) {
    if shown {
        p.vline(VLine::new(CURSOR, deg).color(Color32::DARK_GRAY));
    }
}

/// A force-over-flexion plot with axis labels, units and hover read-outs (its legend is a
/// row above it: [`legend_row`]).
fn force_plot(id: &str, height: f32, unit: &'static str) -> Plot<'static> {
    Plot::new(id)
        .show_background(false)
        .grid_spacing(GRID_MIN_SPACING..=300.0)
        // flexion marks every 10°, labelled every 20° (the default powers of ten label only 100°)
        .x_grid_spacer(egui_plot::uniform_grid_spacer(|_| [10.0, 20.0, 100.0]))
        .y_grid_spacer(egui_plot::uniform_grid_spacer(|g| {
            nice_steps(g.base_step_size)
        }))
        .height(height)
        .label_formatter(readout(unit))
        .x_axis_label("flexion (deg)")
        .y_axis_label(format!("force ({unit})"))
        .include_y(0.0)
}

/// The bundles of a result: its `<name>_force_N` columns (not the residual).
pub fn bundle_names(r: &genu_core::record::Record) -> Vec<String> {
    r.columns
        .iter()
        .filter(|c| c.ends_with("_force_N") && !c.starts_with("residual"))
        .map(|c| c.trim_end_matches("_force_N").to_string())
        .collect()
}

/// Flexion ranges (deg) where a compartment carries less than 1 N.
pub fn liftoff_ranges(s: &Shown, col: &str) -> Vec<(f64, f64)> {
    let x = s.record.values("flexion_deg").unwrap_or_default();
    let y = s.record.values(col).unwrap_or_default();
    let mut out = Vec::new();
    let mut start = None;
    for (i, (&a, &f)) in x.iter().zip(&y).enumerate() {
        match (f < 1.0, start) {
            (true, None) => start = Some(a),
            (false, Some(s0)) => {
                out.push((s0, x[i - 1]));
                start = None;
            }
            _ => {}
        }
    }
    if let Some(s0) = start {
        out.push((s0, *x.last().unwrap_or(&s0)));
    }
    out
}

/// How a legend entry is drawn: a line, a vertical line (the cursor), a band (lift-off).
#[derive(Clone, Copy)]
enum Mark {
    Line,
    Vertical,
    Band,
}

/// A legend entry: the series' `name` (what hiding it is remembered by), the text shown,
/// its colour and mark.
struct Entry {
    name: String,
    label: String,
    colour: Color32,
    mark: Mark,
}

impl Entry {
    fn new(name: impl Into<String>, colour: Color32, mark: Mark) -> Entry {
        let name = name.into();
        Entry {
            label: name.clone(),
            name,
            colour,
            mark,
        }
    }
}

/// A legend row above a plot: coloured names, each clickable to hide or show its series
/// (hidden ones struck through). Returns the hidden names. A row of text, not egui_plot's
/// legend box over the data: it never covers a curve, and a software rasterizer shades far
/// fewer pixels for it.
fn legend_row(
    ui: &mut egui::Ui,
    id: &str,
    entries: &[Entry],
) -> std::collections::BTreeSet<String> {
    if !legend_scrolls(entries.len()) {
        return legend_rows(ui, id, entries);
    }
    // a model of many strands (sixty fibres): the legend scrolls within `LEGEND_ROWS` rows,
    // so the plots below keep their room in the window
    egui::ScrollArea::vertical()
        .id_salt(("legend_scroll", id))
        .max_height(LEGEND_ROWS as f32 * legend_row_height(ui))
        .show(ui, |ui| legend_rows(ui, id, entries))
        .inner
}

/// Legend entries shown without scrolling (the thesis's six bundles and a dozen more).
const LEGEND_ENTRIES: usize = 20;

/// Rows a scrolling legend shows.
const LEGEND_ROWS: usize = 3;

/// Whether a legend of `entries` scrolls.
fn legend_scrolls(entries: usize) -> bool {
    entries > LEGEND_ENTRIES
}

/// The height of one legend row (its labels and their spacing).
fn legend_row_height(ui: &egui::Ui) -> f32 {
    ui.text_style_height(&egui::TextStyle::Body) + ui.spacing().item_spacing.y
}

fn legend_rows(
    ui: &mut egui::Ui,
    id: &str,
    entries: &[Entry],
) -> std::collections::BTreeSet<String> {
    let key = egui::Id::unique(("genu_legend", id));
    let mut hidden: std::collections::BTreeSet<String> =
        ui.data(|d| d.get_temp(key)).unwrap_or_default();
    ui.horizontal_wrapped(|ui| {
        ui.spacing_mut().item_spacing.x = 3.0;
        for Entry {
            name,
            label,
            colour,
            mark,
        } in entries
        {
            let off = hidden.contains(name);
            // the swatch: a short stroke as the series is drawn (painted, not a font glyph)
            let (rect, sw) = ui.allocate_exact_size(egui::vec2(16.0, 12.0), egui::Sense::click());
            let c = if off {
                colour.gamma_multiply(0.3)
            } else {
                *colour
            };
            let painter = ui.painter();
            match mark {
                Mark::Line => painter.line_segment(
                    [rect.left_center(), rect.right_center()],
                    egui::Stroke::new(2.0, c),
                ),
                Mark::Vertical => painter.line_segment(
                    [rect.center_top(), rect.center_bottom()],
                    egui::Stroke::new(1.5, c),
                ),
                Mark::Band => painter.line_segment(
                    [rect.left_center(), rect.right_center()],
                    egui::Stroke::new(7.0, c),
                ),
            };
            let mut text = egui::RichText::new(label.as_str()).color(*colour);
            if off {
                text = text.weak().strikethrough();
            }
            // an entry moves to the next row whole, never split inside its label
            let lb = ui.add(egui::Label::new(text).sense(egui::Sense::click()).extend());
            let tip = if off {
                "click to show"
            } else {
                "click to hide"
            };
            let (sw, lb) = (sw.on_hover_text(tip), lb.on_hover_text(tip));
            if sw.clicked() || lb.clicked() {
                if off {
                    hidden.remove(name);
                } else {
                    hidden.insert(name.clone());
                }
            }
            ui.add_space(6.0);
        }
    });
    ui.data_mut(|d| d.insert_temp(key, hidden.clone()));
    hidden
}

/// Flexion ranges as text: `6–27°, 93–109°`.
pub fn ranges_text(ranges: &[(f64, f64)]) -> String {
    ranges
        .iter()
        .map(|(a, b)| format!("{a:.0}–{b:.0}°"))
        .collect::<Vec<_>>()
        .join(", ")
}

const MEDIAL: Color32 = Color32::from_rgb(31, 119, 180);
const LATERAL: Color32 = Color32::from_rgb(214, 39, 40);
const TOTAL: Color32 = Color32::from_rgb(40, 40, 40);

/// Draws both plots; returns their screen rectangles (for PNG exports).
pub fn ui(
    ui: &mut egui::Ui,
    current: Option<&Shown>,
    baseline: Option<&Shown>,
    unit: ForceUnit,
    cursor_deg: f64,
    highlight: Option<&str>,
) -> Plots {
    let Some(cur) = current else {
        ui.label("No result yet.");
        return Plots::default();
    };
    let k = unit.per_newton();
    let u = unit.symbol();
    let bundles = bundle_names(&cur.record);
    // the plots share the height left by their titles and legends, measured as laid out (a
    // narrow column wraps them into more rows; a scrolling legend takes more rows)
    let top = ui.available_height();
    // the balanced baseline's lines carry no name: no hover read-out of their own (the caption
    // says what the faint lines are)
    let title = ui.label(format!(
        "Bundle forces ({u}) over flexion (deg); faint: the balanced baseline"
    ));
    let limit = "calibration limit 50 N".to_string();
    let mut entries: Vec<Entry> = bundles
        .iter()
        .enumerate()
        .map(|(i, n)| Entry::new(n.clone(), BUNDLE_COLOURS[i % 6], Mark::Line))
        .collect();
    entries.push(Entry::new(limit.clone(), Color32::GRAY, Mark::Line));
    entries.push(Entry::new(CURSOR, Color32::DARK_GRAY, Mark::Vertical));
    let hidden = legend_row(ui, "bundle_forces", &entries);
    let shown = |n: &str| !hidden.contains(n);
    // the second plot's title and legend take about as much as the first's
    let above = top - ui.available_height();
    let h = ((top - 2.0 * above - 8.0) / 2.0).max(80.0);
    let plot1 = force_plot("bundle_forces", h, u)
        .include_y(55.0 * k)
        .show(ui, |p| {
            if let Some(b) = baseline {
                for (i, name) in bundles.iter().enumerate().filter(|(_, n)| shown(n)) {
                    let c = BUNDLE_COLOURS[i % 6].gamma_multiply(0.25);
                    p.line(
                        Line::new(
                            "",
                            PlotPoints::from(points(b, &format!("{name}_force_N"), k)),
                        )
                        .color(c)
                        .width(1.0),
                    );
                }
            }
            for (i, name) in bundles.iter().enumerate().filter(|(_, n)| shown(n)) {
                let pts = points(cur, &format!("{name}_force_N"), k);
                let lit = highlight == Some(name.as_str());
                if lit {
                    // its force at the cursor, marked
                    if let Some(at) = pts.iter().min_by(|a, b| {
                        (a[0] - cursor_deg)
                            .abs()
                            .total_cmp(&(b[0] - cursor_deg).abs())
                    }) {
                        p.points(
                            egui_plot::Points::new("", vec![*at])
                                .color(BUNDLE_COLOURS[i % 6])
                                .radius(5.0),
                        );
                    }
                }
                p.line(
                    Line::new(name.clone(), PlotPoints::from(pts))
                        .id(bundle_item(name))
                        .color(BUNDLE_COLOURS[i % 6])
                        .width(if lit { 4.5 } else { 2.0 }),
                );
            }
            if shown(&limit) {
                p.hline(HLine::new(limit.clone(), 50.0 * k).color(Color32::GRAY));
            }
            cursor(p, shown(CURSOR), cursor_deg);
        });
    let hovered = plot1.hovered_plot_item.and_then(|id| {
        bundles
            .iter()
            .find(|n| egui_plot::ItemId::new(bundle_item(n)) == id)
            .cloned()
    });
    let r1 = plot1.response.rect.union(title.rect);
    let title = ui.label(format!(
        "Compartment contact forces ({u}) over flexion (deg); faint: balanced"
    ));
    let series = [
        ("medial", "medial_contact_N", MEDIAL),
        ("lateral", "lateral_contact_N", LATERAL),
        ("total", "total_contact_N", TOTAL),
    ];
    let mut entries: Vec<Entry> = series
        .iter()
        .map(|(n, _, c)| Entry::new(*n, *c, Mark::Line))
        .collect();
    // lift-off ranges: a band along the zero line under the compartment's curve (a band, not a
    // shaded span over the plot's height: a software rasterizer pays for every pixel of it),
    // remembered as hidden by its side whatever its ranges
    let mut bands = Vec::new();
    for (side, col, c) in &series[..2] {
        let ranges = liftoff_ranges(cur, col);
        if ranges.is_empty() {
            continue;
        }
        let name = format!("{side} lift-off");
        let colour = c.gamma_multiply(0.4);
        entries.push(Entry {
            label: format!("{name} {}", ranges_text(&ranges)),
            ..Entry::new(name.clone(), colour, Mark::Band)
        });
        bands.push((name, colour, ranges));
    }
    entries.push(Entry::new(CURSOR, Color32::DARK_GRAY, Mark::Vertical));
    let hidden = legend_row(ui, "contact_forces", &entries);
    let shown = |n: &str| !hidden.contains(n);
    let h = (ui.available_height() - 8.0).max(80.0);
    let r2 = force_plot("contact_forces", h, u)
        .show(ui, |p| {
            for (name, c, ranges) in bands.iter().filter(|b| shown(&b.0)) {
                for (a, b) in ranges {
                    p.line(
                        Line::new(name.clone(), PlotPoints::from(vec![[*a, 0.0], [*b, 0.0]]))
                            .color(*c)
                            .width(7.0),
                    );
                }
            }
            if let Some(b) = baseline {
                for (_, col, c) in series.iter().filter(|s| shown(s.0)) {
                    p.line(
                        Line::new("", PlotPoints::from(points(b, col, k)))
                            .color(c.gamma_multiply(0.25))
                            .width(1.0),
                    );
                }
            }
            for (name, col, c) in series.iter().filter(|s| shown(s.0)) {
                p.line(
                    Line::new(*name, PlotPoints::from(points(cur, col, k)))
                        .color(*c)
                        .width(2.0),
                );
            }
            cursor(p, shown(CURSOR), cursor_deg);
        })
        .response
        .rect
        .union(title.rect);
    Plots {
        regions: vec![("bundles", r1), ("compartments", r2)],
        hovered,
        bundle_transform: Some(plot1.transform),
    }
}

/// What the plots' frame gives back.
#[derive(Default)]
pub struct Plots {
    /// The plots' screen rectangles (named as their PNG exports are).
    pub regions: Vec<(&'static str, egui::Rect)>,
    /// The bundle whose curve the pointer is over.
    pub hovered: Option<String>,
    /// The bundle plot's mapping between flexion–force and the screen.
    pub bundle_transform: Option<egui_plot::PlotTransform>,
}

/// A bundle's line's id in the bundle plot (hovering it highlights the bundle in 3D).
fn bundle_item(name: &str) -> (&'static str, &str) {
    ("bundle", name)
}

/// Top view of the insert: the medial and lateral contact points over the flexion (AP vs
/// ML, mm, in the tibia frame; ML positive medially), the point at the cursor marked.
pub fn top_view_ui(
    ui: &mut egui::Ui,
    current: Option<&Shown>,
    cursor_deg: f64,
) -> Option<egui::Rect> {
    let cur = current?;
    let r = &cur.record;
    let flex = r.values("flexion_deg").unwrap_or_default();
    let k = flex
        .iter()
        .enumerate()
        .min_by(|a, b| {
            (a.1 - cursor_deg)
                .abs()
                .total_cmp(&(b.1 - cursor_deg).abs())
        })
        .map(|(k, _)| k)
        .unwrap_or(0);
    let title = ui.label("Insert top view: contact-point tracks (ML mm, AP mm)");
    let sides = [("medial", MEDIAL), ("lateral", LATERAL)];
    let mut entries: Vec<Entry> = sides
        .iter()
        .map(|(side, c)| Entry::new(format!("{side} track"), *c, Mark::Line))
        .collect();
    entries.push(Entry::new("insert outline", Color32::GRAY, Mark::Line));
    let hidden = legend_row(ui, "insert_top_view", &entries);
    let resp = Plot::new("insert_top_view")
        .show_background(false)
        .grid_spacing(GRID_MIN_SPACING..=300.0)
        .height(ui.available_height().max(120.0))
        .data_aspect(1.0)
        .x_axis_label("ML (mm, + medial)")
        .y_axis_label("AP (mm, + anterior)")
        .include_x(-36.0)
        .include_x(36.0)
        .include_y(-24.0)
        .include_y(24.0)
        .show(ui, |p| {
            for (side, c) in sides {
                let track = format!("{side} track");
                if hidden.contains(&track) {
                    continue;
                }
                let ap = r.column(&format!("{side}_ap_mm")).unwrap_or_default();
                let ml = r.column(&format!("{side}_ml_mm")).unwrap_or_default();
                let pts: Vec<[f64; 2]> = ap
                    .iter()
                    .zip(&ml)
                    .filter_map(|(a, m)| Some([(*m)?, (*a)?]))
                    .collect();
                p.line(Line::new(track, PlotPoints::from(pts)).color(c).width(2.0));
                if let (Some(Some(a)), Some(Some(m))) = (ap.get(k), ml.get(k)) {
                    p.points(
                        egui_plot::Points::new(
                            format!("{side} at cursor"),
                            PlotPoints::from(vec![[*m, *a]]),
                        )
                        .radius(5.0)
                        .color(c),
                    );
                }
            }
            // the insert's outline (genu's built-in insert: 46 × 70 mm)
            if !hidden.contains("insert outline") {
                let outline = vec![
                    [-35.0, -23.0],
                    [35.0, -23.0],
                    [35.0, 23.0],
                    [-35.0, 23.0],
                    [-35.0, -23.0],
                ];
                p.line(
                    Line::new("insert outline", PlotPoints::from(outline))
                        .color(Color32::GRAY)
                        .width(1.0),
                );
            }
        });
    Some(resp.response.rect.union(title.rect))
}

#[cfg(test)]
mod tests {
    use super::nice_steps;

    #[test]
    fn grid_steps_are_the_next_1_2_5_value_and_nest() {
        let close =
            |a: [f64; 3], b: [f64; 3]| a.iter().zip(&b).all(|(x, y)| (x - y).abs() <= 1e-9 * y);
        assert!(close(nice_steps(4.0), [5.0, 10.0, 50.0]));
        assert!(close(nice_steps(16.0), [20.0, 100.0, 200.0]));
        assert!(close(nice_steps(1.0), [1.0, 5.0, 10.0]));
        assert!(close(nice_steps(0.3), [0.5, 1.0, 5.0]));
        assert!(close(nice_steps(7.0), [10.0, 50.0, 100.0]));
        for k in 0..400 {
            let base = 10f64.powf(-3.0 + k as f64 * 0.0173);
            let s = nice_steps(base);
            // the smallest step is at least the base and less than 2.5 times it
            assert!(
                s[0] >= base * (1.0 - 1e-12) && s[0] < 2.5 * base,
                "{base}: {s:?}"
            );
            // each step divides the next
            for w in s.windows(2) {
                let r = w[1] / w[0];
                assert!(
                    (r - r.round()).abs() < 1e-9 && r >= 2.0 - 1e-9,
                    "{base}: {s:?}"
                );
            }
        }
        // degenerate input falls back to unit steps
        assert!(close(nice_steps(0.0), [1.0, 5.0, 10.0]));
        assert!(close(nice_steps(f64::NAN), [1.0, 5.0, 10.0]));
    }
}
