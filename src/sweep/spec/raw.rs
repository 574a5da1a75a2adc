//! The raw form of a spec, as written: every value with its byte span ([`toml::Spanned`]),
//! and the errors that point at one ([`Located`]).

use std::ops::Range as Span;
use std::path::Path;

use serde::Deserialize;
use toml::Spanned;

use crate::error::{line_col, Error, Result};
use crate::model::Var;

/// What each key of a spec takes, and an example: the message for a value of the wrong type
/// (the ranges are checked, with their own messages, in [`super::Spec::from_toml`]).
pub(super) fn takes(key: &str) -> Option<(&'static str, &'static str)> {
    let grid = "an integer number of levels, at least 1";
    let bound = "a list of two numbers [lo, hi] in the variable's unit";
    Some(match key {
        "name" => ("a non-empty string", "name = \"my-sweep\""),
        "sampler" => (
            "\"lhs\", \"sobol\", \"grid\" or \"table\"",
            "sampler = \"lhs\"",
        ),
        "samples" => (
            "an integer, at least 1 (designs per material and placement)",
            "samples = 2000",
        ),
        "seed" => ("an integer, 0 or more", "seed = 1"),
        "materials" => (
            "a list of material names (leave the key out for all seven)",
            "materials = [\"pvc\", \"aluminum\"]",
        ),
        "placements" => (
            "a list of placements (\"behind\", \"under\")",
            "placements = [\"behind\"]",
        ),
        "dt_s" => ("a number of seconds above 0", "dt_s = 0.006"),
        "confirm_large" => ("true or false", "confirm_large = true"),
        "design_id" => ("true or false", "design_id = true"),
        "output.screen" => ("true or false", "screen = true"),
        "designs" => (
            "the path of a CSV design table",
            "designs = \"designs.csv\"",
        ),
        "designs_hash" => (
            "the design table's hash, a string",
            "designs_hash = \"...\"",
        ),
        k if k.starts_with("grid.") => (grid, "tank_length_m = 5 under [grid]"),
        k if k.starts_with("bounds.") => (bound, "tank_length_m = [0.2, 0.3] under [bounds]"),
        "output.dir" => ("a directory path, a string", "dir = \"out/my-sweep\""),
        "output.keep" => ("\"all\", \"feasible\" or \"top\"", "keep = \"feasible\""),
        "output.top_k" => ("an integer in 1 ..= 1000000", "top_k = 100"),
        "output.infeasible_k" => ("an integer in 0 ..= 1000000", "infeasible_k = 0"),
        "output.row_group_rows" => (
            "an integer, at least 1 (rows per row group)",
            "row_group_rows = 262144",
        ),
        "output.chunk_rows" => (
            "an integer, at least 1 (designs per file)",
            "chunk_rows = 4194304",
        ),
        "output.compression" => ("\"zstd\" or \"none\"", "compression = \"zstd\""),
        "output.zstd_level" => ("an integer in -50 ..= 22", "zstd_level = -1"),
        _ => return None,
    })
}

/// A spec file's top-level keys and tables (the field order is the order in which an unknown
/// key's message lists the valid ones).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawSpec {
    pub(super) name: Option<Spanned<String>>,
    pub(super) sampler: Option<Spanned<String>>,
    pub(super) samples: Option<Spanned<i64>>,
    pub(super) seed: Option<Spanned<i64>>,
    pub(super) materials: Option<Spanned<Vec<Spanned<String>>>>,
    pub(super) placements: Option<Spanned<Vec<Spanned<String>>>>,
    pub(super) dt_s: Option<Spanned<f64>>,
    pub(super) confirm_large: Option<bool>,
    pub(super) designs: Option<Spanned<String>>,
    pub(super) designs_hash: Option<Spanned<String>>,
    pub(super) design_id: Option<Spanned<bool>>,
    pub(super) grid: Option<Spanned<RawGrid>>,
    pub(super) bounds: Option<RawBounds>,
    pub(super) output: Option<RawOutput>,
}

/// `[grid]`: levels per variable.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawGrid {
    pub(super) tank_length_m: Option<Spanned<i64>>,
    pub(super) tank_radius_m: Option<Spanned<i64>>,
    pub(super) p0_gauge_pa: Option<Spanned<i64>>,
    pub(super) gear_radius_m: Option<Spanned<i64>>,
    pub(super) stroke_m: Option<Spanned<i64>>,
    pub(super) piston_radius_m: Option<Spanned<i64>>,
}

impl RawGrid {
    pub(super) fn get(&self, var: Var) -> &Option<Spanned<i64>> {
        match var {
            Var::TankLength => &self.tank_length_m,
            Var::TankRadius => &self.tank_radius_m,
            Var::P0Gauge => &self.p0_gauge_pa,
            Var::GearRadius => &self.gear_radius_m,
            Var::Stroke => &self.stroke_m,
            Var::PistonRadius => &self.piston_radius_m,
        }
    }
}

/// A bound as written: a list of numbers, each with its span.
pub(super) type RawRange = Spanned<Vec<Spanned<f64>>>;

/// `[bounds]`: `[lo, hi]` per variable.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawBounds {
    pub(super) tank_length_m: Option<RawRange>,
    pub(super) tank_radius_m: Option<RawRange>,
    pub(super) p0_gauge_pa: Option<RawRange>,
    pub(super) gear_radius_m: Option<RawRange>,
    pub(super) stroke_m: Option<RawRange>,
    pub(super) piston_radius_m: Option<RawRange>,
}

impl RawBounds {
    pub(super) fn get(&self, var: Var) -> &Option<RawRange> {
        match var {
            Var::TankLength => &self.tank_length_m,
            Var::TankRadius => &self.tank_radius_m,
            Var::P0Gauge => &self.p0_gauge_pa,
            Var::GearRadius => &self.gear_radius_m,
            Var::Stroke => &self.stroke_m,
            Var::PistonRadius => &self.piston_radius_m,
        }
    }
}

/// `[output]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawOutput {
    pub(super) dir: Option<Spanned<String>>,
    pub(super) keep: Option<Spanned<String>>,
    pub(super) top_k: Option<Spanned<i64>>,
    pub(super) infeasible_k: Option<Spanned<i64>>,
    pub(super) row_group_rows: Option<Spanned<i64>>,
    pub(super) chunk_rows: Option<Spanned<i64>>,
    pub(super) compression: Option<Spanned<String>>,
    pub(super) zstd_level: Option<Spanned<i64>>,
    pub(super) screen: Option<bool>,
}

/// Builds validation errors that point at a value in the spec text.
pub(super) struct Located<'a> {
    pub(super) path: &'a Path,
    pub(super) text: &'a str,
}

impl Located<'_> {
    pub(super) fn at(&self, span: Span<usize>) -> (usize, usize) {
        line_col(self.text, span.start)
    }

    pub(super) fn err(&self, span: Span<usize>, message: String) -> Error {
        let (line, column) = self.at(span);
        Error::Toml {
            path: self.path.to_path_buf(),
            line,
            column,
            message,
        }
    }

    /// A list of names (`materials`, `placements`): each known and at most once, returned in
    /// their natural order; `all` when the key is left out.
    pub(super) fn set<T>(
        &self,
        list: Option<&Spanned<Vec<Spanned<String>>>>,
        key: &str,
        all: &[T],
        empty: &str,
    ) -> Result<Vec<T>>
    where
        T: std::str::FromStr<Err = Error> + Ord + Copy,
    {
        let Some(list) = list else {
            return Ok(all.to_vec());
        };
        if list.get_ref().is_empty() {
            return Err(self.err(list.span(), format!("{key} = [] {empty}")));
        }
        let mut out: Vec<T> = Vec::new();
        for item in list.get_ref() {
            let v: T = item
                .get_ref()
                .parse()
                .map_err(|e: Error| self.err(item.span(), format!("{key}: {e}")))?;
            if out.contains(&v) {
                return Err(self.err(
                    item.span(),
                    format!("{key}: {:?} is listed twice", item.get_ref()),
                ));
            }
            out.push(v);
        }
        out.sort();
        Ok(out)
    }
}
