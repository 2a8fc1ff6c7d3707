//! The result table: named, unit-suffixed columns (`flexion_deg`, `aMCL_force_N`, …) and one
//! row per step. It feeds CSV files, plots and tests. An empty cell (`None`) means "not
//! defined here" (e.g. the contact point of a compartment that has lifted off).

use std::fmt::Write as _;

/// A table of results.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Record {
    /// Column names, each ending in its unit.
    pub columns: Vec<String>,
    /// Rows of cells.
    pub rows: Vec<Vec<Option<f64>>>,
}

impl Record {
    /// An empty table with these columns.
    pub fn new(columns: Vec<String>) -> Record {
        Record { columns, rows: Vec::new() }
    }

    /// Index of a column.
    pub fn index(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c == name)
    }

    /// A column's values (None where empty); `None` if there is no such column.
    pub fn column(&self, name: &str) -> Option<Vec<Option<f64>>> {
        let i = self.index(name)?;
        Some(self.rows.iter().map(|r| r[i]).collect())
    }

    /// A column with empty cells read as 0.
    pub fn values(&self, name: &str) -> Option<Vec<f64>> {
        Some(self.column(name)?.into_iter().map(|v| v.unwrap_or(0.0)).collect())
    }

    /// CSV text: a header line, then rows; empty cells are empty; numbers are written with
    /// Rust's shortest round-trip formatting, so the text is deterministic.
    pub fn to_csv(&self) -> String {
        let mut s = self.columns.join(",");
        s.push('\n');
        self.write_rows(&mut s, "");
        s
    }

    /// Appends the rows as CSV lines (as [`Record::to_csv`] writes them), each after `prefix`.
    pub fn write_rows(&self, s: &mut String, prefix: &str) {
        for r in &self.rows {
            s.push_str(prefix);
            for (i, c) in r.iter().enumerate() {
                if i > 0 {
                    s.push(',');
                }
                if let Some(v) = c {
                    let _ = write!(s, "{v}");
                }
            }
            s.push('\n');
        }
    }
}
