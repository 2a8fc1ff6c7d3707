//! The insert designs' sections (thesis Fig. 40) as a PNG — sagittal and frontal sections of
//! each compartment, the medial-pivot dashed and the ultra-congruent solid, under the femoral
//! condyle seated in extension — and their radii, conformity and lip heights as CSV.

use anyhow::{anyhow, Result};
use genu_core::geometry::implant::{ImplantParams, Side};
use genu_core::geometry::insert_design::InsertDesign;
use plotters::prelude::*;
use std::path::Path;

const MP: RGBColor = RGBColor(214, 39, 40);
const UC: RGBColor = RGBColor(31, 119, 180);
const FEMUR: RGBColor = RGBColor(110, 110, 110);

/// One section's curves: (label, colour, dashed, points (mm)).
type Section = Vec<(&'static str, RGBColor, bool, Vec<(f64, f64)>)>;

/// The femoral condyle's section seated in extension (its distal point at the dwell point),
/// height above the dwell (mm): sagittal over x, frontal over z − z_c.
fn condyle_sagittal(p: &ImplantParams) -> Vec<(f64, f64)> {
    let ((x0, y0), _) = p.profile(0.0);
    (-40..=40)
        .map(|k| {
            let ((x, y), _) = p.profile(k as f64 * 1.5);
            (x - x0, y - y0)
        })
        .filter(|(x, _)| x.abs() <= 24.0)
        .collect()
}

fn condyle_frontal(p: &ImplantParams) -> Vec<(f64, f64)> {
    let r = p.coronal_radius;
    let w = p.condyle_width / 2.0;
    (0..=60)
        .map(|k| {
            let z = -w + 2.0 * w * k as f64 / 60.0;
            (z, r - (r * r - z * z).sqrt())
        })
        .collect()
}

/// Draws the figure into `out/fig40_insert_sections.png` and writes `out/insert_designs.csv`.
pub fn insert_sections(out: &Path) -> Result<()> {
    let femur = ImplantParams::default();
    let designs = [
        (InsertDesign::medial_pivot(), MP, true),
        (InsertDesign::ultra_congruent(), UC, false),
    ];
    let rim = femur.insert_ap / 2.0;
    let path = out.join("fig40_insert_sections.png");
    crate::output::draw_png(&path, (1200, 760), |root| {
        let areas = root.split_evenly((2, 2));
        for (k, side) in [Side::Medial, Side::Lateral].into_iter().enumerate() {
            let name = match side {
                Side::Medial => "medial",
                Side::Lateral => "lateral",
            };
            let mut sagittal: Section =
                vec![("femoral condyle", FEMUR, false, condyle_sagittal(&femur))];
            let mut frontal: Section =
                vec![("femoral condyle", FEMUR, false, condyle_frontal(&femur))];
            for (d, colour, dashed) in &designs {
                let c = d.compartment(side);
                let label = if *dashed {
                    "medial-pivot"
                } else {
                    "ultra-congruent"
                };
                sagittal.push((
                    label,
                    *colour,
                    *dashed,
                    (0..=460)
                        .map(|i| {
                            let x = -rim + 2.0 * rim * i as f64 / 460.0;
                            (x, c.sagittal.at(x).0)
                        })
                        .collect(),
                ));
                frontal.push((
                    label,
                    *colour,
                    *dashed,
                    (0..=360)
                        .map(|i| {
                            let dz = -18.0 + 36.0 * i as f64 / 360.0;
                            (dz, c.height(0.0, dz))
                        })
                        .collect(),
                ));
            }
            section(
                &areas[k],
                &format!("{name} compartment, sagittal (anterior to the right)"),
                "x from the dwell point (mm)",
                (-rim, rim),
                &sagittal,
            )?;
            section(
                &areas[2 + k],
                &format!("{name} compartment, frontal"),
                "z from the compartment centre (mm)",
                (-18.0, 18.0),
                &frontal,
            )?;
        }
        Ok(())
    })?;
    crate::output::write_atomic(
        &out.join("insert_designs.csv"),
        designs_csv(&femur, rim).as_bytes(),
    )?;
    Ok(())
}

/// One panel: height above the dwell point (mm) over `xs`.
fn section<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    xlabel: &str,
    xs: (f64, f64),
    curves: &Section,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 17))
        .margin(10)
        .x_label_area_size(34)
        .y_label_area_size(44)
        .build_cartesian_2d(xs.0..xs.1, -0.5f64..10.0f64)
        .map_err(|e| anyhow!("{e}"))?;
    chart
        .configure_mesh()
        .x_desc(xlabel)
        .y_desc("height above the dwell (mm)")
        .label_style(("sans-serif", 12))
        .draw()
        .map_err(|e| anyhow!("{e}"))?;
    for (label, colour, dashed, pts) in curves {
        let c = *colour;
        let style = c.stroke_width(2);
        let anno = if *dashed {
            chart
                .draw_series(DashedLineSeries::new(pts.iter().copied(), 8, 5, style))
                .map_err(|e| anyhow!("{e}"))?
        } else {
            chart
                .draw_series(LineSeries::new(pts.iter().copied(), style))
                .map_err(|e| anyhow!("{e}"))?
        };
        anno.label(*label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperMiddle)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 12))
        .draw()
        .map_err(|e| anyhow!("{e}"))?;
    Ok(())
}

/// The designs' radii, conformity to the medium femoral component and lip heights (mm):
/// `design, compartment, dwell_radius_mm, sagittal_conformity, coronal_radius_mm,
/// coronal_conformity, anterior_lip_mm, posterior_lip_mm` (lips: the height at the rim above
/// the dwell point; a flat dwell's radius is empty and its conformity 0).
fn designs_csv(femur: &ImplantParams, rim: f64) -> String {
    let mut s = String::from(
        "design,compartment,dwell_radius_mm,sagittal_conformity,coronal_radius_mm,coronal_conformity,anterior_lip_mm,posterior_lip_mm\n",
    );
    for d in [
        None,
        Some(InsertDesign::medial_pivot()),
        Some(InsertDesign::ultra_congruent()),
    ] {
        let name = d.as_ref().map_or("standard", |d| d.name);
        let p = ImplantParams {
            insert_design: d,
            ..femur.clone()
        };
        for (side, cname) in [(Side::Medial, "medial"), (Side::Lateral, "lateral")] {
            let c = p.compartment(side);
            let (cc, cs) = p.compartment_conformity(side);
            let dwell = c
                .sagittal
                .dwell_radius()
                .map_or(String::new(), |r| format!("{r:.1}"));
            s += &format!(
                "{name},{cname},{dwell},{cs:.3},{:.1},{cc:.3},{:.2},{:.2}\n",
                c.coronal_radius,
                c.sagittal.at(rim).0,
                c.sagittal.at(-rim).0
            );
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The CSV's numbers are the designs' own: MP medial more congruent than UC, MP lateral
    /// flat (conformity 0) with a lower anterior lip; one row per design and compartment.
    #[test]
    fn the_designs_table_states_the_designs() {
        let csv = designs_csv(&ImplantParams::default(), 23.0);
        let rows: Vec<Vec<&str>> = csv
            .lines()
            .skip(1)
            .map(|l| l.split(',').collect())
            .collect();
        assert_eq!(rows.len(), 6);
        let get = |d: &str, c: &str, k: usize| -> f64 {
            rows.iter()
                .find(|r| r[0] == d && r[1] == c)
                .map(|r| r[k].parse().unwrap_or(f64::NAN))
                .unwrap()
        };
        assert!(get("mp", "medial", 3) > get("uc", "medial", 3));
        assert_eq!(get("mp", "lateral", 3), 0.0);
        assert!(get("mp", "lateral", 6) < 0.5 * get("uc", "lateral", 6));
        assert!((get("standard", "medial", 3) - 42.0 / 60.0).abs() < 1e-3);
    }
}
