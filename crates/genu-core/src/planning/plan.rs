//! A plan: a configuration of the knee (the levers and the per-bundle releases) on one model,
//! with the objective and uncertainty settings that go with it, and notes; read from and
//! written to a TOML file (docs/model-format.md, "Plan files").
//!
//! ```toml
//! [plan]
//! format = 1
//! model = "<built-in tka_balancing.toml>"
//! model_fnv1a64 = "8c5b…"          # the model file's text, as its sidecars give it
//! notes = "2° varus tray, MCL released 3 %"
//!
//! [levers]                          # the Variation's fields; absent = 0
//! varus_deg = 2.0
//!
//! [releases_pct]                    # zero-load length change per bundle, % (±10)
//! aMCL = 3.0
//!
//! [objective]                       # objective::Weights; absent = defaults
//! [uncertainty]                     # bands::Spreads; absent = defaults
//! ```

use super::bands::Spreads;
use super::objective::Weights;
use crate::error::{Error, Result};
use crate::force::Category;
use crate::model::{Model, Variation};
use std::collections::BTreeMap;
use std::path::Path;

/// The plan file format this version reads and writes.
pub const FORMAT: u32 = 1;

/// The largest release or tightening of a bundle's zero-load length (%).
pub const MAX_RELEASE_PCT: f64 = 10.0;

/// The knee as the surgeon would leave it: the implant's placement and each bundle's release
/// (its zero-load length lengthened by a percentage; negative tightens).
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Configuration {
    /// The implant's placement.
    pub levers: Variation,
    /// Per bundle (by name): its zero-load length change (%, −10…10; positive = released).
    pub releases_pct: BTreeMap<String, f64>,
}

impl Configuration {
    /// The configuration with only `levers`.
    pub fn of(levers: Variation) -> Configuration {
        Configuration {
            levers,
            releases_pct: BTreeMap::new(),
        }
    }

    /// The model of `text` (named `name`, meshes from `base`) in this configuration.
    pub fn build(&self, text: &str, name: &str, base: &Path) -> Result<Model> {
        let mut model = Model::from_str_with(text, name, base, &self.levers)?;
        self.release(&mut model)?;
        Ok(model)
    }

    /// Applies the releases to `model`: each named bundle's zero-load length times
    /// (1 + pct/100). A name that is not one of the model's bundles, or a release beyond
    /// ±10 %, is refused, naming the bundles there are.
    pub fn release(&self, model: &mut Model) -> Result<()> {
        for (bundle, &pct) in &self.releases_pct {
            if !pct.is_finite() || pct.abs() > MAX_RELEASE_PCT {
                return Err(Error::InvalidParameter {
                    name: format!("releases_pct.{bundle}"),
                    message: format!(
                        "{pct} % is outside the supported range −{MAX_RELEASE_PCT} … +{MAX_RELEASE_PCT} %"
                    ),
                });
            }
            let i = model
                .system
                .force_index(bundle)
                .filter(|&i| model.system.forces[i].category() == Category::Ligament)
                .ok_or_else(|| Error::InvalidParameter {
                    name: format!("releases_pct.{bundle}"),
                    message: format!(
                        "model '{}' has no bundle '{bundle}'; its bundles: {}",
                        model.name,
                        bundles(model).join(", ")
                    ),
                })?;
            let force = &mut model.system.forces[i];
            if let Some(l0) = force.zero_load_length() {
                force.set_zero_load_length(l0 * (1.0 + pct / 100.0));
            }
        }
        Ok(())
    }

    /// What differs from the baseline, as `varus 2°, release aMCL 3 %` (`baseline` for none).
    pub fn describe(&self) -> String {
        let mut parts: Vec<String> = Vec::new();
        if !self.levers.is_neutral() {
            parts.push(self.levers.describe());
        }
        for (b, p) in self.releases_pct.iter().filter(|(_, p)| **p != 0.0) {
            parts.push(format!("release {b} {p} %"));
        }
        if parts.is_empty() {
            "baseline".into()
        } else {
            parts.join(", ")
        }
    }
}

/// The names of a model's ligament bundles, in its order.
pub fn bundles(model: &Model) -> Vec<String> {
    model
        .system
        .forces
        .iter()
        .filter(|f| f.category() == Category::Ligament)
        .map(|f| f.name().to_string())
        .collect()
}

/// The `[plan]` table: what the plan is of.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Header {
    /// The file format ([`FORMAT`]).
    pub format: u32,
    /// The model it was made on (its path, or the built-in model's name): for people.
    pub model: String,
    /// The FNV-1a hash of that model file's text, 16 hex digits: a plan opened on another
    /// model is refused.
    pub model_fnv1a64: String,
    /// Free text.
    #[serde(default)]
    pub notes: String,
}

/// A plan file.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Plan {
    /// What it is of.
    pub plan: Header,
    /// The levers (absent = the baseline).
    #[serde(default)]
    pub levers: Variation,
    /// The releases (absent = none).
    #[serde(default)]
    pub releases_pct: BTreeMap<String, f64>,
    /// The objective auto-balance minimises (absent = the defaults).
    #[serde(default)]
    pub objective: Weights,
    /// The uncertainty settings of the bands (absent = the defaults).
    #[serde(default)]
    pub uncertainty: Spreads,
}

impl Plan {
    /// A plan of `configuration` on `model`, with the default objective and spreads.
    pub fn new(model: &Model, configuration: &Configuration, notes: &str) -> Plan {
        Plan {
            plan: Header {
                format: FORMAT,
                model: model.source.clone(),
                model_fnv1a64: format!("{:016x}", model.source_hash),
                notes: notes.to_string(),
            },
            levers: configuration.levers,
            releases_pct: configuration.releases_pct.clone(),
            objective: Weights::default(),
            uncertainty: Spreads::default(),
        }
    }

    /// Its configuration.
    pub fn configuration(&self) -> Configuration {
        Configuration {
            levers: self.levers,
            releases_pct: self.releases_pct.clone(),
        }
    }

    /// Reads a plan from `text` (named `file` in errors): every error says
    /// `file:line:col: field: what was expected`; values are checked (the levers' ranges,
    /// releases within ±10 %, weights and spreads) as well as their types.
    pub fn parse(text: &str, file: &str) -> Result<Plan> {
        let at = |span: Option<std::ops::Range<usize>>, field: &str, message: String| {
            let (line, col) = line_col(text, span.map_or(0, |s| s.start));
            Error::Model {
                file: file.into(),
                line,
                col,
                field: if field.is_empty() {
                    "(file)".into()
                } else {
                    field.into()
                },
                message,
            }
        };
        let de = toml::Deserializer::parse(text)
            .map_err(|e| at(e.span(), "", e.message().trim().to_string()))?;
        let plan: Plan = serde_path_to_error::deserialize(de).map_err(|e| {
            let path = e.path().to_string();
            let inner = e.into_inner();
            at(inner.span(), &path, inner.message().trim().to_string())
        })?;
        // the values, each at its key's line
        let span_of = |key: &str| find_key(text, key);
        if plan.plan.format != FORMAT {
            return Err(at(
                span_of("format"),
                "plan.format",
                format!(
                    "this genu reads plan format {FORMAT}, the file has {}",
                    plan.plan.format
                ),
            ));
        }
        let hex = &plan.plan.model_fnv1a64;
        if hex.len() != 16 || !hex.chars().all(|c| c.is_ascii_hexdigit()) {
            return Err(at(
                span_of("model_fnv1a64"),
                "plan.model_fnv1a64",
                format!("expected 16 hex digits (the model's hash, as its CSV sidecar gives it), found '{hex}'"),
            ));
        }
        if let Err(Error::InvalidParameter { name, message }) = plan.levers.validate() {
            return Err(at(span_of(&name), &format!("levers.{name}"), message));
        }
        for (b, &p) in &plan.releases_pct {
            if !p.is_finite() || p.abs() > MAX_RELEASE_PCT {
                return Err(at(
                    span_of(b),
                    &format!("releases_pct.{b}"),
                    format!("{p} % is outside the supported range −{MAX_RELEASE_PCT} … +{MAX_RELEASE_PCT} %"),
                ));
            }
        }
        if let Err((field, message)) = plan.objective.check() {
            return Err(at(span_of(field), &format!("objective.{field}"), message));
        }
        if let Err((field, message)) = plan.uncertainty.check() {
            return Err(at(span_of(field), &format!("uncertainty.{field}"), message));
        }
        Ok(plan)
    }

    /// Reads a plan file.
    pub fn load(path: &Path) -> Result<Plan> {
        let text = crate::budget::read_text(path, 1 << 20, "plan file")?;
        Plan::parse(&text, &path.display().to_string())
    }

    /// The plan as TOML (what [`Plan::parse`] reads back to the same plan).
    pub fn to_toml(&self) -> String {
        let body = toml::to_string(self).expect("a plan's fields are all TOML values");
        format!(
            "# genu plan (docs/model-format.md, \"Plan files\"): research and education, not a medical device\n{body}"
        )
    }

    /// Refuses `model` unless it is the one the plan was made on (its text's hash).
    pub fn check_model(&self, model: &Model) -> Result<()> {
        let hash = format!("{:016x}", model.source_hash);
        if hash != self.plan.model_fnv1a64 {
            return Err(Error::InvalidParameter {
                name: "plan.model_fnv1a64".into(),
                message: format!(
                    "the plan was made on model '{}' (hash {}), not on '{}' (hash {hash}): give the model it was made on (--model)",
                    self.plan.model, self.plan.model_fnv1a64, model.source
                ),
            });
        }
        Ok(())
    }
}

/// The 1-based line and column (in characters) of byte `offset` of `text`.
fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let mut end = offset.min(text.len());
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    let before = &text[..end];
    let line = before.matches('\n').count() + 1;
    let start = before.rfind('\n').map_or(0, |i| i + 1);
    (line, before[start..].chars().count() + 1)
}

/// Where the value of the first line setting `key` (`key = …`) starts, if any.
fn find_key(text: &str, key: &str) -> Option<std::ops::Range<usize>> {
    let mut offset = 0;
    for line in text.split_inclusive('\n') {
        let t = line.trim_start();
        if let Some(rest) = t.strip_prefix(key) {
            if rest.trim_start().starts_with('=') {
                let eq = line.find('=').unwrap_or(0);
                let value = line[eq + 1..].len() - line[eq + 1..].trim_start().len();
                let start = offset + eq + 1 + value;
                return Some(start..start);
            }
        }
        offset += line.len();
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shipped() -> Model {
        let text = include_str!("../../../../assets/models/tka_balancing.toml");
        Model::from_str(text, "tka.toml", Path::new(".")).unwrap()
    }

    /// A plan written and read back is the same plan; a minimal file takes the defaults.
    #[test]
    fn a_plan_round_trips_and_defaults_what_it_omits() {
        let model = shipped();
        let mut c = Configuration::of(Variation {
            varus_deg: 1.5,
            femoral_rotation_deg: -2.25,
            ..Default::default()
        });
        c.releases_pct.insert("aMCL".into(), 3.0);
        let mut plan = Plan::new(&model, &c, "a \"quoted\" note\nand a second line");
        plan.objective.movement_n = 2.5;
        plan.uncertainty.seed = 7;
        let text = plan.to_toml();
        let back = Plan::parse(&text, "p.toml").unwrap();
        assert_eq!(back, plan);
        assert_eq!(back.configuration(), c);
        back.check_model(&model).unwrap();
        let minimal = format!(
            "[plan]\nformat = 1\nmodel = \"m\"\nmodel_fnv1a64 = \"{:016x}\"\n",
            model.source_hash
        );
        let p = Plan::parse(&minimal, "m.toml").unwrap();
        assert_eq!(p.configuration(), Configuration::default());
        assert_eq!(p.objective, Weights::default());
        assert_eq!(p.uncertainty, Spreads::default());
    }

    /// Invalid plan files are refused at file:line:col with the field and what was expected.
    #[test]
    fn invalid_plans_are_refused_at_their_line() {
        let head = "[plan]\nformat = 1\nmodel = \"m\"\nmodel_fnv1a64 = \"0123456789abcdef\"\n";
        let err = |body: &str| {
            Plan::parse(&format!("{head}{body}"), "p.toml")
                .unwrap_err()
                .to_string()
        };
        assert_eq!(
            err("[levers]\nvarus_deg = 9.0\n"),
            "p.toml:6:13: levers.varus_deg: 9° is outside the supported range −6° … +6°"
        );
        assert_eq!(
            err("[levers]\nvarus = 1.0\n"),
            "p.toml:6:1: levers.varus: unknown field `varus`, expected one of `varus_deg`, `slope_deg`, `thickness_mm`, `tibial_rotation_deg`, `femoral_rotation_deg`, `femoral_flexion_deg`, `distal_resection_mm`, `posterior_resection_mm`, `size_step`, `other_side`"
        );
        assert_eq!(
            err("[releases_pct]\naMCL = 12\n"),
            "p.toml:6:8: releases_pct.aMCL: 12 % is outside the supported range −10 … +10 %"
        );
        assert_eq!(
            err("[releases_pct]\naMCL = \"x\"\n"),
            "p.toml:6:8: releases_pct.aMCL: invalid type: string \"x\", expected f64"
        );
        let e = Plan::parse(
            "[plan]\nformat = 2\nmodel = \"m\"\nmodel_fnv1a64 = \"0123456789abcdef\"\n",
            "p.toml",
        )
        .unwrap_err()
        .to_string();
        assert_eq!(
            e,
            "p.toml:2:10: plan.format: this genu reads plan format 1, the file has 2"
        );
        let e = Plan::parse(
            "[plan]\nformat = 1\nmodel = \"m\"\nmodel_fnv1a64 = \"xyz\"\n",
            "p.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.starts_with("p.toml:4:17: plan.model_fnv1a64: expected 16 hex digits"),
            "{e}"
        );
        let e = Plan::parse("[plan\n", "p.toml").unwrap_err().to_string();
        assert!(e.starts_with("p.toml:1:"), "{e}");
        // on another model
        let p = Plan::parse(head, "p.toml").unwrap();
        let e = p.check_model(&shipped()).unwrap_err().to_string();
        assert!(e.contains("not on 'tka.toml'"), "{e}");
    }

    /// Releases lengthen the named bundle's zero-load length; an unknown bundle is refused
    /// with the model's bundles listed.
    #[test]
    fn releases_lengthen_the_bundle_and_unknown_ones_are_refused() {
        let text = include_str!("../../../../assets/models/tka_balancing.toml");
        let base = Configuration::default()
            .build(text, "tka.toml", Path::new("."))
            .unwrap();
        let mut c = Configuration::default();
        c.releases_pct.insert("pMCL".into(), -4.0);
        let m = c.build(text, "tka.toml", Path::new(".")).unwrap();
        let l0 = |m: &Model| {
            let i = m.system.force_index("pMCL").unwrap();
            m.system.forces[i].zero_load_length().unwrap()
        };
        assert!((l0(&m) / l0(&base) - 0.96).abs() < 1e-15);
        c.releases_pct.insert("xMCL".into(), 1.0);
        let e = c
            .build(text, "tka.toml", Path::new("."))
            .err()
            .unwrap()
            .to_string();
        assert!(
            e.contains("no bundle 'xMCL'; its bundles: aMCL, iMCL, pMCL, aLCL, sLCL, pLCL"),
            "{e}"
        );
        assert_eq!(c.describe(), "release pMCL -4 %, release xMCL 1 %");
    }
}
