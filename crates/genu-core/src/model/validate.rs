//! Validation: a model file's fields checked where they enter, each error naming the file,
//! line, column and field and saying what was expected.

use super::spec::V3;
use crate::error::{Error, Result};
use std::ops::Range;
use std::path::Path;
use toml::Spanned;

/// The largest magnitude a number in a model file may have (in its field's unit; positive
/// quantities are at least its inverse): beyond, products of a few of them (an ellipsoid's
/// volume times its density, an inertia) leave the floating-point range and the model's
/// loads become infinite.
pub const MAX_MAGNITUDE: f64 = 1e12;

/// The error for a number beyond [`MAX_MAGNITUDE`].
fn too_large(x: f64) -> String {
    format!("{x:e} is beyond ±1e12, larger than any quantity a knee model has (check its unit)")
}

/// A model file being read: its name in messages, its text (the spans point into it) and the
/// folder its mesh paths are relative to; and the checks every field's value goes through,
/// each failing with `file:line:col: field: what was expected`.
pub(super) struct Ctx<'a> {
    /// Name in messages (the path, or `<built-in …>`).
    pub file: &'a str,
    /// The file's text.
    pub text: &'a str,
    /// The folder mesh paths are relative to.
    pub base: &'a Path,
}

impl Ctx<'_> {
    /// The 1-based line and column (in characters, as an editor counts them) of the byte
    /// `offset`.
    pub(super) fn line_col(&self, offset: usize) -> (usize, usize) {
        let mut end = offset.min(self.text.len());
        while !self.text.is_char_boundary(end) {
            end -= 1;
        }
        let before = &self.text[..end];
        let line = before.matches('\n').count() + 1;
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        (line, before[line_start..].chars().count() + 1)
    }

    pub(super) fn err(&self, span: Range<usize>, field: &str, message: impl Into<String>) -> Error {
        let (line, col) = self.line_col(span.start);
        Error::Model {
            file: self.file.into(),
            line,
            col,
            field: field.into(),
            message: message.into(),
        }
    }

    /// The byte range of the whole line holding `span`'s start, without its line break.
    pub(super) fn line_of(&self, span: Range<usize>) -> Range<usize> {
        let start = self.text[..span.start]
            .rfind('\n')
            .map(|i| i + 1)
            .unwrap_or(0);
        let end = self.text[span.end..]
            .find('\n')
            .map(|i| span.end + i)
            .unwrap_or(self.text.len());
        start..end
    }

    pub(super) fn toml_error(&self, e: &toml::de::Error, path: &str) -> Error {
        let span = e.span().unwrap_or(0..0);
        let field = if path.is_empty() || path == "." {
            "(file)".to_string()
        } else {
            path.to_string()
        };
        self.err(span, &field, e.message().trim().to_string())
    }

    /// A number of the file: finite and at most [`MAX_MAGNITUDE`] in size.
    pub(super) fn finite(&self, v: &Spanned<f64>, field: &str) -> Result<f64> {
        let x = *v.get_ref();
        if !x.is_finite() {
            return Err(self.err(
                v.span(),
                field,
                format!("expected a finite number, found {x}"),
            ));
        }
        if x.abs() > MAX_MAGNITUDE {
            return Err(self.err(v.span(), field, too_large(x)));
        }
        Ok(x)
    }

    pub(super) fn positive(&self, v: &Spanned<f64>, field: &str) -> Result<f64> {
        let x = self.finite(v, field)?;
        if x <= 0.0 {
            return Err(self.err(
                v.span(),
                field,
                format!("expected a positive number, found {x}"),
            ));
        }
        if x < 1.0 / MAX_MAGNITUDE {
            return Err(self.err(
                v.span(),
                field,
                format!("{x:e} is smaller than any quantity a knee model has (at least 1e-12 in the field's unit)"),
            ));
        }
        Ok(x)
    }

    pub(super) fn non_negative(&self, v: &Spanned<f64>, field: &str) -> Result<f64> {
        let x = self.finite(v, field)?;
        if x < 0.0 {
            return Err(self.err(
                v.span(),
                field,
                format!("expected zero or a positive number, found {x}"),
            ));
        }
        Ok(x)
    }

    pub(super) fn v3(&self, v: &V3, field: &str) -> Result<[f64; 3]> {
        let a = v.get_ref().0;
        if let Some(x) = a.iter().find(|x| !x.is_finite()) {
            return Err(self.err(
                v.span(),
                field,
                format!("expected finite numbers, found {x}"),
            ));
        }
        if let Some(x) = a.iter().find(|x| x.abs() > MAX_MAGNITUDE) {
            return Err(self.err(v.span(), field, too_large(*x)));
        }
        Ok(a)
    }

    pub(super) fn v3_non_negative(&self, v: &Option<V3>, field: &str) -> Result<[f64; 3]> {
        let Some(v) = v else { return Ok([0.0; 3]) };
        let a = self.v3(v, field)?;
        if let Some(x) = a.iter().find(|x| **x < 0.0) {
            return Err(self.err(v.span(), field, format!("expected values ≥ 0, found {x}")));
        }
        Ok(a)
    }
}
