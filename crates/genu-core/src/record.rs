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
        Record {
            columns,
            rows: Vec::new(),
        }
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
        Some(
            self.column(name)?
                .into_iter()
                .map(|v| v.unwrap_or(0.0))
                .collect(),
        )
    }

    /// CSV text: a header line, then rows; empty cells are empty; numbers are written as
    /// Rust's `Display` writes them (the shortest digits that read back to the same number,
    /// never an exponent; [`push_f64`]), so the text is deterministic.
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
                    push_f64(s, *v);
                }
            }
            s.push('\n');
        }
    }
}

/// Appends `v` exactly as `write!(s, "{v}")` would (Rust's `Display` for `f64`: the shortest
/// digits that read back to the same number, laid out without an exponent), in a fraction of
/// the time: the digits come from `zmij` (Schubfach: the shortest digits, and of those the
/// closest, as the standard library's Grisu/Dragon finds them), and only their layout is done
/// here (`write!` was a measurable part of a sweep's time).
///
/// The two differ only where `v` lies exactly halfway between the two closest candidates of
/// the shortest length (zmij rounds such a tie to even, the standard library up). That needs
/// `v`'s exact decimal expansion to be at most 18 digits long, which `short_expansion`
/// tells from its bits; such numbers (and not-finite ones) go through `write!`. They are
/// rare in a table: integers and halves, not computed forces.
pub fn push_f64(s: &mut String, v: f64) {
    if !v.is_finite() || short_expansion(v) {
        let _ = write!(s, "{v}");
        return;
    }
    let mut buffer = zmij::Buffer::new();
    let t = buffer.format_finite(v);
    let Some(e) = t.find('e') else {
        // plain digits: `Display` drops an integer's ".0" ("0.0" and "-0.0" too)
        s.push_str(t.strip_suffix(".0").unwrap_or(t));
        return;
    };
    let (mantissa, exponent) = (&t[..e], &t[e + 1..]);
    let Ok(exponent) = exponent.parse::<i64>() else {
        let _ = write!(s, "{v}");
        return;
    };
    let (negative, mantissa) = match mantissa.strip_prefix('-') {
        Some(m) => (true, m),
        None => (false, mantissa),
    };
    if negative {
        s.push('-');
    }
    // d[.ddd]e±x: one digit before the point, the rest after it; the layout puts the point
    // after `point` digits
    let (first, rest) = mantissa.split_once('.').unwrap_or((mantissa, ""));
    let count = (first.len() + rest.len()) as i64;
    let point = 1 + exponent;
    if point <= 0 {
        s.push_str("0.");
        s.extend(std::iter::repeat_n('0', (-point) as usize));
        s.push_str(first);
        s.push_str(rest);
    } else if point >= count {
        s.push_str(first);
        s.push_str(rest);
        s.extend(std::iter::repeat_n('0', (point - count) as usize));
    } else {
        // 1 ≤ point < count: the point falls inside `rest`
        let (a, b) = rest.split_at(point as usize - first.len());
        s.push_str(first);
        s.push_str(a);
        s.push('.');
        s.push_str(b);
    }
}

/// Whether `v`'s exact decimal expansion has at most 18 significant digits (or `v` is an
/// integer of 2⁵³ or more): the only numbers that can be an exact tie between two shortest
/// candidates of at most 17 digits. `v = m·2^q` with `m` odd has, for `q < 0`, the exact
/// expansion `m·5^(−q)·10^q`, so its digits are those of `m·5^(−q)`.
fn short_expansion(v: f64) -> bool {
    let bits = v.to_bits();
    let field = ((bits >> 52) & 0x7ff) as i64;
    let fraction = bits & ((1 << 52) - 1);
    let (m, q) = if field == 0 {
        (fraction, -1074)
    } else {
        (fraction | (1 << 52), field - 1075)
    };
    if m == 0 {
        return false;
    }
    let (m, q) = (m >> m.trailing_zeros(), q + i64::from(m.trailing_zeros()));
    if q >= 0 {
        // an integer: written exactly (so no tie) below 2⁵³
        return q + 64 - i64::from(m.leading_zeros()) > 53;
    }
    // 5²⁶ · 1 already has 19 digits
    q >= -26 && u128::from(m) * 5u128.pow((-q) as u32) < 1_000_000_000_000_000_000
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(v: f64) {
        let mut s = String::new();
        push_f64(&mut s, v);
        assert_eq!(s, format!("{v}"), "bits {:#018x}", v.to_bits());
    }

    /// The fast layout writes what `Display` writes, for the numbers a table holds and for
    /// every kind of f64: zeros, integers, powers of ten at both ends of the exponent range,
    /// subnormals, the extremes, and a million bit patterns drawn at random (a fixed seed).
    #[test]
    #[allow(
        clippy::excessive_precision,
        reason = "the literals are the digits of exact ties and of neighbours of round numbers, as written"
    )]
    fn push_f64_writes_what_display_writes() {
        for v in [
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.5,
            100.0,
            1e15,
            1e16,
            1e17,
            1e21,
            1e22,
            1e23,
            123456789012345680.0,
            1e-4,
            1e-5,
            1e-6,
            1e-7,
            0.1 + 0.2,
            5e-324,
            -5e-324,
            2.2250738585072014e-308,
            f64::MAX,
            f64::MIN,
            f64::EPSILON,
            110.0,
            4.9999999999999996,
            0.30000000000000004,
            1.5e300,
            9.999999999999999e22,
        ] {
            check(v);
        }
        // exact ties between two 17-digit candidates: 100 + 2⁻¹⁵ is 100.000030517578125
        for k in 1..40 {
            check(100.0 + (2.0f64).powi(-k));
            check(662936471232937.25 + f64::from(k));
        }
        for e in -324..=308 {
            check(format!("1e{e}").parse().unwrap());
            check(format!("-3.25e{e}").parse().unwrap());
        }
        let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
        let mut n = 0;
        while n < 1_000_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let v = f64::from_bits(x);
            if v.is_finite() {
                check(v);
                // and numbers of a table's size: a few digits, a few decimals
                check(((x >> 11) % 2_000_000) as f64 * 1e-3 - 1000.0);
                n += 1;
            }
        }
        let mut s = String::new();
        for v in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            s.clear();
            push_f64(&mut s, v);
            assert_eq!(s, format!("{v}"));
        }
    }
}
