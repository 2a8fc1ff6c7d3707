//! Changes to a model file's numbers by path, for designs of experiments and tuning runs:
//! `contact.pf.max_damping_ns_per_mm = 30` sets the field `max_damping_ns_per_mm` of the
//! `[[contact]]` named `pf`; `scenario.end_s = 2.5` a field of a plain table;
//! `contact.pf.friction.static = 0.05` a field of an inline table.
//!
//! A path is `<section>[.<name>].<field>[.<field>…]`: `<section>` a top-level table or an
//! array of tables (`[[contact]]`, `[[ligament]]`, `[[controller]]`, …), whose element is then
//! the one with `name = "<name>"`. The edited text keeps every other line as it was (comments
//! included), so the model's own errors still point to the user's lines; a field the file did
//! not set is added to its table (the model's loader then refuses one it does not know). Only
//! numbers are set, and only over a number or a missing field.

use crate::error::{Error, Result};
use std::str::FromStr;

/// One change: the number at `path` (see the module doc).
#[derive(Debug, Clone, PartialEq)]
pub struct Override {
    /// The dotted path, e.g. `contact.pf.stiffness_n_per_mm_e`.
    pub path: String,
    /// The number set there.
    pub value: f64,
}

impl FromStr for Override {
    type Err = Error;

    /// `path=value`, e.g. `controller.quadriceps.kp_n_per_mm=400`.
    fn from_str(s: &str) -> Result<Override> {
        let bad = |message: String| Error::InvalidParameter {
            name: format!("override '{s}'"),
            message,
        };
        let (path, value) = s.split_once('=').ok_or_else(|| {
            bad("expected path=number, e.g. contact.pf.max_damping_ns_per_mm=30".into())
        })?;
        let value: f64 = value
            .trim()
            .parse()
            .ok()
            .filter(|v: &f64| v.is_finite())
            .ok_or_else(|| {
                bad(format!(
                    "expected a finite number after '=', got '{}'",
                    value.trim()
                ))
            })?;
        check_path(path.trim()).map_err(bad)?;
        Ok(Override {
            path: path.trim().to_string(),
            value,
        })
    }
}

/// That a path has a section and a field, and no empty part.
fn check_path(path: &str) -> std::result::Result<(), String> {
    let parts: Vec<&str> = path.split('.').collect();
    if parts.len() < 2 || parts.iter().any(|p| p.trim().is_empty()) {
        return Err(format!(
            "expected a path <section>[.<name>].<field>, e.g. contact.pf.max_damping_ns_per_mm or scenario.end_s, got '{path}'"
        ));
    }
    Ok(())
}

/// The model file `text` (named `file` in messages) with each override applied in turn.
pub fn apply(text: &str, file: &str, overrides: &[Override]) -> Result<String> {
    if overrides.is_empty() {
        return Ok(text.to_string());
    }
    let mut doc: toml_edit::DocumentMut =
        text.parse()
            .map_err(|e: toml_edit::TomlError| Error::InvalidParameter {
                name: file.to_string(),
                message: format!("cannot apply overrides to a file that does not parse: {e}"),
            })?;
    for o in overrides {
        set(&mut doc, o).map_err(|message| Error::InvalidParameter {
            name: format!("{file}: override {}", o.path),
            message,
        })?;
    }
    Ok(doc.to_string())
}

/// Sets one override in `doc`.
fn set(doc: &mut toml_edit::DocumentMut, o: &Override) -> std::result::Result<(), String> {
    check_path(&o.path)?;
    let parts: Vec<&str> = o.path.split('.').map(str::trim).collect();
    let section = parts[0];
    let item = doc
        .get_mut(section)
        .ok_or_else(|| format!("the file has no section '{section}'"))?;
    let (mut table, rest): (&mut dyn toml_edit::TableLike, &[&str]) = match item {
        toml_edit::Item::ArrayOfTables(aot) => {
            let name = parts[1];
            let names: Vec<String> = aot
                .iter()
                .filter_map(|t| t.get("name").and_then(|n| n.as_str()).map(str::to_string))
                .collect();
            let t = aot
                .iter_mut()
                .find(|t| t.get("name").and_then(|n| n.as_str()) == Some(name))
                .ok_or_else(|| {
                    format!(
                        "no [[{section}]] is named '{name}' (the file's: {})",
                        names.join(", ")
                    )
                })?;
            if parts.len() < 3 {
                return Err(format!(
                    "expected a field after [[{section}]] '{name}', e.g. {section}.{name}.<field>"
                ));
            }
            (t, &parts[2..])
        }
        other => match other.as_table_like_mut() {
            Some(t) => (t, &parts[1..]),
            None => return Err(format!("'{section}' is not a table")),
        },
    };
    let (last, inner) = rest
        .split_last()
        .expect("a path has a field after its section");
    for key in inner {
        table = table
            .get_mut(key)
            .and_then(|i| i.as_table_like_mut())
            .ok_or_else(|| format!("'{key}' is not a table of the file"))?;
    }
    match table.get_mut(last) {
        Some(toml_edit::Item::Value(v)) if v.is_float() || v.is_integer() => {
            let decor = v.decor().clone();
            *v = toml_edit::Value::from(o.value);
            *v.decor_mut() = decor;
            Ok(())
        }
        Some(other) => Err(format!(
            "the field '{last}' holds {}, not a number",
            other.type_name()
        )),
        None => {
            table.insert(last, toml_edit::value(o.value));
            Ok(())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "name = \"m\"\n\n[scenario]\nend_s = 2.0   # the end\n\n[[contact]]\nname = \"a\"\nk = 5\nfriction = { static = 0.03, dynamic = 0.01 }\n\n[[contact]]\nname = \"b\"\nk = 7.5\nlaw = \"hertz\"\n";

    fn o(s: &str) -> Override {
        s.parse().unwrap()
    }

    #[test]
    fn a_number_is_set_in_place_and_every_other_line_kept() {
        let t = apply(TEXT, "f", &[o("contact.b.k=12.25"), o("scenario.end_s=3")]).unwrap();
        let expected = TEXT
            .replace("k = 7.5", "k = 12.25")
            .replace("end_s = 2.0   # the end", "end_s = 3.0   # the end");
        assert_eq!(t, expected);
        let t = apply(TEXT, "f", &[o("contact.a.friction.static=0.05")]).unwrap();
        assert!(
            t.contains("friction = { static = 0.05, dynamic = 0.01 }"),
            "{t}"
        );
        // a field not set is added to its own table, not another's
        let t = apply(TEXT, "f", &[o("contact.a.c_max=60")]).unwrap();
        let v: toml::Table = t.parse().unwrap();
        let c = v["contact"].as_array().unwrap();
        assert_eq!(c[0]["c_max"].as_float(), Some(60.0));
        assert!(c[1].get("c_max").is_none());
        assert_eq!(apply(TEXT, "f", &[]).unwrap(), TEXT);
    }

    #[test]
    fn a_wrong_path_or_value_says_what_was_expected() {
        let err = |s: &str| apply(TEXT, "f.toml", &[o(s)]).unwrap_err().to_string();
        assert!(err("contact.c.k=1").contains("no [[contact]] is named 'c' (the file's: a, b)"));
        assert!(err("contact.b.law=1").contains("the field 'law' holds string, not a number"));
        assert!(err("nothing.x=1").contains("the file has no section 'nothing'"));
        assert!(err("contact.b=1").contains("expected a field after [[contact]] 'b'"));
        assert!(err("contact.b.k.x=1").contains("'k' is not a table"));
        for (s, what) in [
            ("contact.b.k", "expected path=number"),
            (
                "contact.b.k=x",
                "expected a finite number after '=', got 'x'",
            ),
            ("contact.b.k=inf", "expected a finite number"),
            ("k=1", "expected a path <section>[.<name>].<field>"),
            ("contact..k=1", "expected a path"),
        ] {
            let e = s.parse::<Override>().unwrap_err().to_string();
            assert!(e.contains(what), "{s}: {e}");
        }
    }
}
