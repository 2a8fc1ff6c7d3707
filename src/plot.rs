//! `genu plot`: the validation figures (the thesis's Figs. 29–34) drawn by genu itself, as
//! PNG, from passive flexions it runs, plus a CSV of the figures' key numbers; and the insert
//! designs' sections (Fig. 40, [`crate::insert_sections`]).

use anyhow::{anyhow, Result};
use genu_core::model::{Model, Variation};
use genu_core::record::Record;
use genu_core::scenario::passive_flexion::{FlexionOptions, Solver};
use genu_core::scenario::variations::{Sweep, SweepObserver};
use plotters::prelude::*;
use std::path::Path;

const BUNDLES: [&str; 6] = ["aMCL", "iMCL", "pMCL", "aLCL", "sLCL", "pLCL"];
const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];
const FAMILY: [RGBColor; 5] = [
    RGBColor(5, 48, 97),
    RGBColor(67, 147, 195),
    RGBColor(0, 0, 0),
    RGBColor(214, 96, 77),
    RGBColor(103, 0, 31),
];

pub(crate) fn register_font() {
    let _ = plotters::style::register_font(
        "sans-serif",
        FontStyle::Normal,
        epaint_default_fonts::UBUNTU_LIGHT,
    );
}

type Curve = (String, RGBColor, Vec<(f64, f64)>);

fn series(r: &Record, col: &str) -> Result<Vec<(f64, f64)>> {
    let x = r
        .values("flexion_deg")
        .ok_or_else(|| anyhow!("no flexion_deg column"))?;
    let y = r.values(col).ok_or_else(|| anyhow!("no column {col}"))?;
    Ok(x.into_iter().zip(y).collect())
}

fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    ylabel: &str,
    curves: &[Curve],
    ymax: f64,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 18))
        .margin(8)
        .x_label_area_size(34)
        .y_label_area_size(48)
        .build_cartesian_2d(0f64..112f64, 0f64..ymax)
        .map_err(|e| anyhow!("{e}"))?;
    chart
        .configure_mesh()
        .x_desc("flexion (deg)")
        .y_desc(ylabel)
        .label_style(("sans-serif", 13))
        .draw()
        .map_err(|e| anyhow!("{e}"))?;
    for (name, color, pts) in curves {
        let c = *color;
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), c.stroke_width(2)))
            .map_err(|e| anyhow!("{e}"))?
            .label(name.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 13))
        .draw()
        .map_err(|e| anyhow!("{e}"))?;
    Ok(())
}

fn ymax(curves: &[Curve]) -> f64 {
    let m = curves
        .iter()
        .flat_map(|c| c.2.iter().map(|p| p.1))
        .fold(0.0, f64::max);
    (m * 1.15 / 10.0).ceil().max(1.0) * 10.0
}

/// Every configuration's quasi-static flexion, through the one sweep (a dot per finished
/// configuration on stderr).
fn run_all(
    model_text: &str,
    name: &str,
    base: &Path,
    configs: &[Variation],
) -> Result<Vec<Record>> {
    struct Dots;
    impl SweepObserver for Dots {
        fn finished(&self, _done: usize, _total: usize) {
            eprint!(".");
        }
    }
    let probe = Model::from_str(model_text, name, base)?;
    let sweep = Sweep {
        text: model_text,
        name,
        base,
        configurations: configs,
        first: FlexionOptions::from_model(&probe, Solver::QuasiStatic),
        standin: None,
        threads: std::thread::available_parallelism().map_or(1, |n| n.get()),
        releases_pct: &Default::default(),
    };
    let outcomes = sweep.run(&Dots);
    eprintln!();
    outcomes
        .into_iter()
        .map(|o| {
            o.flexion
                .and_then(|f| f.into_record())
                .map_err(|e| anyhow!("variation {:?}: {e}", o.variation))
        })
        .collect()
}

/// The force elements the thesis's figures follow — its six collateral bundles and the
/// `medial` and `lateral` contacts — or the error naming those `model` lacks (before any
/// flexion runs or file is written).
fn thesis_elements(model: &Model, name: &str) -> Result<()> {
    let has = |n: &str| model.system.forces.iter().any(|f| f.name() == n);
    let missing: Vec<&str> = BUNDLES
        .iter()
        .chain(&["medial", "lateral"])
        .copied()
        .filter(|n| !has(n))
        .collect();
    if missing.is_empty() {
        return Ok(());
    }
    Err(anyhow!(
        "{name}: `genu plot` draws the thesis's Figs. 29–34, which follow its six collateral \
         bundles ({}) and the `medial` and `lateral` contacts; this model has no force element \
         named {} — `genu simulate --model {name}` writes its flexion's CSV, and `genu app \
         --model {name}` plots it",
        BUNDLES.join(", "),
        missing.join(", ")
    ))
}

/// Draws every validation figure into `out`.
pub fn validation_figures(model_text: &str, name: &str, base: &Path, out: &Path) -> Result<()> {
    register_font();
    thesis_elements(&Model::from_str(model_text, name, base)?, name)?;
    crate::output::ensure_folder(out)?;
    let steps = [-4.0, -2.0, 0.0, 2.0, 4.0];
    let steps_t = [-2.0, -1.0, 0.0, 1.0, 2.0];
    let mut configs = vec![Variation::default()];
    for &v in &steps {
        configs.push(Variation {
            varus_deg: v,
            ..Default::default()
        });
    }
    for &s in &steps {
        configs.push(Variation {
            slope_deg: s,
            ..Default::default()
        });
    }
    for &t in &steps_t {
        configs.push(Variation {
            thickness_mm: t,
            ..Default::default()
        });
    }
    eprintln!("running {} passive flexions", configs.len());
    let recs = run_all(model_text, name, base, &configs)?;
    let base_rec = &recs[0];
    let caption = format!("genu {} · {}", env!("CARGO_PKG_VERSION"), name);

    balanced_figures(base_rec, &caption, out)?;
    family_figures(&recs, &caption, out, &steps, &steps_t)?;
    let csv = key_numbers(&configs, &recs);
    crate::output::write_atomic(&out.join("validation_numbers.csv"), csv.as_bytes())?;
    crate::insert_sections::insert_sections(out)?;
    planning_figures(model_text, name, base, out)?;
    eprintln!(
        "wrote the figures and validation_numbers.csv to {}",
        out.display()
    );
    Ok(())
}

/// Figs. 29 and 30: the balanced knee's bundle and compartment forces.
fn balanced_figures(base_rec: &Record, caption: &str, out: &Path) -> Result<()> {
    // Fig. 29: balanced bundle forces
    let curves: Vec<Curve> = BUNDLES
        .iter()
        .zip(PALETTE)
        .map(|(b, c)| Ok((b.to_string(), c, series(base_rec, &format!("{b}_force_N"))?)))
        .collect::<Result<_>>()?;
    let path = out.join("fig29_balanced_bundles.png");
    crate::output::draw_png(&path, (900, 560), |root| {
        panel(
            root,
            &format!("Balanced bundle forces — {caption}"),
            "force (N)",
            &curves,
            ymax(&curves).max(60.0),
        )?;
        Ok(())
    })?;
    // Fig. 30: balanced compartment forces
    let curves: Vec<Curve> = vec![
        (
            "medial".into(),
            PALETTE[0],
            series(base_rec, "medial_contact_N")?,
        ),
        (
            "lateral".into(),
            PALETTE[3],
            series(base_rec, "lateral_contact_N")?,
        ),
        (
            "total".into(),
            RGBColor(0, 0, 0),
            series(base_rec, "total_contact_N")?,
        ),
    ];
    let path = out.join("fig30_balanced_contacts.png");
    crate::output::draw_png(&path, (900, 560), |root| {
        panel(
            root,
            &format!("Balanced contact forces — {caption}"),
            "force (N)",
            &curves,
            ymax(&curves),
        )?;
        Ok(())
    })?;
    Ok(())
}

/// Figs. 31–34: each family of variations' bundle forces, and their compartment forces
/// (`recs` in the order of [`validation_figures`]'s configurations).
fn family_figures(
    recs: &[Record],
    caption: &str,
    out: &Path,
    steps: &[f64],
    steps_t: &[f64],
) -> Result<()> {
    // Figs. 31–33: each family's bundle forces
    let families: [(&str, &str, &[f64], usize, &str); 3] = [
        (
            "fig31_varus_ligaments.png",
            "varus (+) / valgus (−) tilt",
            steps,
            1,
            "°",
        ),
        (
            "fig32_slope_ligaments.png",
            "posterior (+) / anterior (−) slope",
            steps,
            6,
            "°",
        ),
        (
            "fig33_thickness_ligaments.png",
            "insert thickness change",
            steps_t,
            11,
            " mm",
        ),
    ];
    for (file, what, values, first, unit) in families {
        let path = out.join(file);
        crate::output::draw_png(&path, (1350, 760), |root| {
            let (top, body) = root.split_vertically(30);
            top.draw_text(
                &format!("Bundle forces vs {what} — {caption}"),
                &("sans-serif", 20).into_text_style(&top),
                (10, 6),
            )
            .map_err(|e| anyhow!("{e}"))?;
            let cells = body.split_evenly((2, 3));
            let all: Vec<Vec<Curve>> = BUNDLES
                .iter()
                .map(|b| {
                    values
                        .iter()
                        .enumerate()
                        .map(|(k, v)| {
                            Ok((
                                format!("{v:+}{unit}"),
                                FAMILY[k],
                                series(&recs[first + k], &format!("{b}_force_N"))?,
                            ))
                        })
                        .collect::<Result<Vec<_>>>()
                })
                .collect::<Result<_>>()?;
            let y = all.iter().map(|c| ymax(c)).fold(0.0, f64::max);
            for ((cell, b), curves) in cells.iter().zip(BUNDLES).zip(&all) {
                panel(cell, b, "force (N)", curves, y)?;
            }
            Ok(())
        })?;
    }
    // Fig. 34: compartment forces of each family
    let path = out.join("fig34_contacts.png");
    crate::output::draw_png(&path, (1100, 1150), |root| {
        let (top, body) = root.split_vertically(30);
        top.draw_text(
            &format!("Lateral and medial contact forces — {caption}"),
            &("sans-serif", 20).into_text_style(&top),
            (10, 6),
        )
        .map_err(|e| anyhow!("{e}"))?;
        let cells = body.split_evenly((3, 2));
        let rows: [(&str, &[f64], usize, &str); 3] = [
            ("tilt", steps, 1, "°"),
            ("slope", steps, 6, "°"),
            ("thickness", steps_t, 11, " mm"),
        ];
        let mut k = 0;
        for (what, values, first, unit) in rows {
            for side in ["lateral", "medial"] {
                let curves: Vec<Curve> = values
                    .iter()
                    .enumerate()
                    .map(|(i, v)| {
                        Ok((
                            format!("{v:+}{unit}"),
                            FAMILY[i],
                            series(&recs[first + i], &format!("{side}_contact_N"))?,
                        ))
                    })
                    .collect::<Result<_>>()?;
                panel(
                    &cells[k],
                    &format!("{side}, {what}"),
                    "force (N)",
                    &curves,
                    ymax(&curves),
                )?;
                k += 1;
            }
        }
        Ok(())
    })?;
    Ok(())
}

/// The figures' key numbers per configuration, as CSV.
fn key_numbers(configs: &[Variation], recs: &[Record]) -> String {
    let mut csv = String::from("configuration,varus_deg,slope_deg,thickness_mm,total_at_5deg_N,medial_at_5deg_N,lateral_at_5deg_N,max_total_N,max_ml_difference_N,max_ml_difference_at_deg");
    for b in BUNDLES {
        csv.push_str(&format!(",{b}_max_N,{b}_max_at_deg"));
    }
    csv.push('\n');
    for (c, r) in configs.iter().zip(recs) {
        let flex = r.values("flexion_deg").unwrap_or_default();
        let drv = r.values("driver_deg").unwrap_or_default();
        let m = r.values("medial_contact_N").unwrap_or_default();
        let l = r.values("lateral_contact_N").unwrap_or_default();
        let t = r.values("total_contact_N").unwrap_or_default();
        let (dk, dmax) = m
            .iter()
            .zip(&l)
            .map(|(a, b)| (a - b).abs())
            .enumerate()
            .fold((0, 0.0), |acc, (k, d)| if d > acc.1 { (k, d) } else { acc });
        let label = if c.is_neutral() {
            "balanced".to_string()
        } else {
            format!(
                "varus {:+} slope {:+} thickness {:+}",
                c.varus_deg, c.slope_deg, c.thickness_mm
            )
        };
        csv.push_str(&format!(
            "{label},{},{},{},{:.1},{:.1},{:.1},{:.1},{:.1},{:.0}",
            c.varus_deg,
            c.slope_deg,
            c.thickness_mm,
            t[0],
            m[0],
            l[0],
            t.iter().copied().fold(0.0, f64::max),
            dmax,
            flex.get(dk).copied().unwrap_or(0.0)
        ));
        for b in BUNDLES {
            let f = r.values(&format!("{b}_force_N")).unwrap_or_default();
            let (k, v) = f.iter().enumerate().fold(
                (0, 0.0),
                |acc, (k, &x)| if x > acc.1 { (k, x) } else { acc },
            );
            csv.push_str(&format!(
                ",{v:.1},{:.0}",
                drv.get(k).copied().unwrap_or(0.0)
            ));
        }
        csv.push('\n');
    }
    csv
}

/// The planning figures of the model's baseline: the gap graph under 100 N a compartment
/// (`planning_gaps.png`), the uncertainty bands of 500 samples at the default spreads, seed 1
/// (`planning_bands.png`) and the tornado (`planning_tornado.png`).
fn planning_figures(model_text: &str, name: &str, base: &Path, out: &Path) -> Result<()> {
    use genu_core::planning::{bands, criteria::Columns, sensitivity, Configuration};
    let c = Configuration::default();
    let build = || c.build(model_text, name, base);
    let cols = Columns::of(&build()?)?;
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let g = genu_core::scenario::gaps::run(&build, 100.0)?;
    let spreads = bands::Spreads::default();
    let b = bands::run(model_text, name, base, &c, &spreads, threads, &bands::Quiet)?;
    let t = sensitivity::tornado(model_text, name, base, &c, &spreads, threads)?;
    for (file, png) in [
        ("planning_gaps.png", crate::planning_figures::gap_graph(&g)?),
        (
            "planning_bands.png",
            crate::planning_figures::band_plot(&b, &cols.medial, &cols.lateral)?,
        ),
        (
            "planning_tornado.png",
            crate::planning_figures::tornado_chart(&t, 12)?,
        ),
    ] {
        crate::output::write_atomic(&out.join(file), &png)?;
    }
    Ok(())
}
