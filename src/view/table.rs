//! A plain aligned text table and number formatting: what every stage fills to show its
//! results, in the terminal (`render`) or in the report (`to_markdown`).

use std::fmt::Write as _;

/// Formats `v` with `sig` significant digits, without trailing zeros; very large or small
/// magnitudes switch to scientific notation.
pub fn fmt_sig(v: f64, sig: usize) -> String {
    if !v.is_finite() {
        return v.to_string();
    }
    if v == 0.0 {
        return "0".into();
    }
    let sig = sig.max(1);
    let mag = v.abs().log10().floor() as i32;
    if (-4..10).contains(&mag) {
        let decimals = (sig as i32 - 1 - mag).max(0) as usize;
        let s = format!("{v:.decimals$}");
        let s = trim_zeros(&s);
        if s == "-0" {
            "0".into()
        } else {
            s
        }
    } else {
        let s = format!("{:.*e}", sig - 1, v);
        match s.split_once('e') {
            Some((mantissa, exp)) => format!("{}e{exp}", trim_zeros(mantissa)),
            None => s,
        }
    }
}

fn trim_zeros(s: &str) -> String {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s.to_string()
    }
}

/// Formats a value with a fixed number of decimals, or `-` when absent.
pub fn fixed(v: Option<f64>, decimals: usize) -> String {
    match v {
        Some(v) if v.is_finite() => format!("{v:.decimals$}"),
        Some(v) => v.to_string(),
        None => "-".into(),
    }
}

/// A small aligned text table: a header row, then rows of cells, columns separated by two
/// spaces, some columns right-aligned.
#[derive(Debug, Clone, Default)]
pub struct Table {
    header: Vec<String>,
    rows: Vec<Vec<String>>,
    right: Vec<bool>,
}

impl Table {
    /// A table with these column headers.
    pub fn new(header: &[&str]) -> Self {
        Table {
            header: header.iter().map(|h| h.to_string()).collect(),
            rows: Vec::new(),
            right: vec![false; header.len()],
        }
    }

    /// Right-aligns column `col` (numbers).
    pub fn right_align(mut self, col: usize) -> Self {
        if let Some(r) = self.right.get_mut(col) {
            *r = true;
        }
        self
    }

    /// Appends a row; missing cells are blank, extra cells are kept.
    pub fn row<I, S>(&mut self, cells: I)
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        self.rows.push(cells.into_iter().map(Into::into).collect());
    }

    /// The table as a GitHub-flavoured markdown table (pipes in cells escaped).
    pub fn to_markdown(&self) -> String {
        let ncol = self
            .rows
            .iter()
            .map(Vec::len)
            .chain([self.header.len()])
            .max()
            .unwrap_or(0);
        let line = |cells: &[String]| {
            let mut l = String::from("|");
            for i in 0..ncol {
                let c = cells.get(i).map_or("", String::as_str).replace('|', "\\|");
                let _ = write!(l, " {c} |");
            }
            l.push('\n');
            l
        };
        let mut out = line(&self.header);
        out.push('|');
        for i in 0..ncol {
            out.push_str(if self.right.get(i).copied().unwrap_or(false) {
                "---:|"
            } else {
                "---|"
            });
        }
        out.push('\n');
        for r in &self.rows {
            out.push_str(&line(r));
        }
        out
    }

    /// The table as text, one line per row, trailing spaces trimmed.
    pub fn render(&self) -> String {
        let ncol = self
            .rows
            .iter()
            .map(Vec::len)
            .chain([self.header.len()])
            .max()
            .unwrap_or(0);
        let mut width = vec![0usize; ncol];
        for r in std::iter::once(&self.header).chain(&self.rows) {
            for (i, c) in r.iter().enumerate() {
                width[i] = width[i].max(c.chars().count());
            }
        }
        let mut out = String::new();
        for r in std::iter::once(&self.header).chain(&self.rows) {
            let mut line = String::new();
            for (i, w) in width.iter().enumerate() {
                let c = r.get(i).map_or("", String::as_str);
                if i > 0 {
                    line.push_str("  ");
                }
                if self.right.get(i).copied().unwrap_or(false) {
                    let _ = write!(line, "{c:>w$}");
                } else {
                    let _ = write!(line, "{c:<w$}");
                }
            }
            out.push_str(line.trim_end());
            out.push('\n');
        }
        out
    }
}

#[cfg(test)]
mod tests {
    #[allow(unused_imports)]
    use super::*;

    /// `fmt_sig` by example.
    #[test]
    fn example_fmt_sig() {
        use crate::view::fmt_sig;
        assert_eq!(fmt_sig(0.25, 7), "0.25");
        assert_eq!(fmt_sig(22.172834, 7), "22.17283");
        assert_eq!(fmt_sig(0.23 - 0.27, 7), "-0.04");
        assert_eq!(fmt_sig(96000.0, 7), "96000");
        assert_eq!(fmt_sig(0.007853982, 7), "0.007853982");
        assert_eq!(fmt_sig(1.5e-9, 3), "1.5e-9");
        assert_eq!(fmt_sig(f64::NAN, 3), "NaN");
    }

    /// `fixed` by example.
    #[test]
    fn example_fixed() {
        use crate::view::fixed;
        assert_eq!(fixed(Some(5.4449451), 6), "5.444945");
        assert_eq!(fixed(None, 6), "-");
    }

    /// `table` by example.
    #[test]
    fn example_table() {
        use crate::view::Table;
        let mut t = Table::new(&["name", "value"]).right_align(1);
        t.row(["a", "1.5"]);
        t.row(["long name", "10"]);
        assert_eq!(
            t.render(),
            "name       value\n\
             a            1.5\n\
             long name     10\n"
        );
    }

    /// `to_markdown` by example.
    #[test]
    fn example_to_markdown() {
        use crate::view::table::Table;
        let mut t = Table::new(&["name", "value"]).right_align(1);
        t.row(["a|b", "1"]);
        assert_eq!(
            t.to_markdown(),
            "| name | value |\n|---|---:|\n| a\\|b | 1 |\n"
        );
    }
}
