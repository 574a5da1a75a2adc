//! The sampler and its size: `sampler`, `samples` (lhs, sobol), `[grid]` (grid) and the design
//! table's keys `designs`, `designs_hash` and `design_id` (table).

use std::path::{Path, PathBuf};
use std::sync::Arc;

use toml::Spanned;

use super::raw::{Located, RawSpec};
use super::SamplerSpec;
use crate::error::Result;
use crate::model::Var;
use crate::sample::DesignTable;

/// The sampler the spec names, sized and checked; keys of another sampler are refused.
pub(super) fn parse(loc: &Located<'_>, raw: &RawSpec, path: &Path) -> Result<SamplerSpec> {
    let sampler_name = raw.sampler.as_ref().ok_or_else(|| {
        loc.err(
            0..0,
            "sampler is missing; add sampler = \"lhs\", \"sobol\", \"grid\" or \"table\"".into(),
        )
    })?;
    let sampler = match sampler_name.get_ref().as_str() {
        kind @ ("lhs" | "sobol") => sized_by_samples(loc, raw, sampler_name, kind)?,
        "grid" => grid(loc, raw, sampler_name)?,
        "table" => table(loc, raw, sampler_name, path)?,
        other => {
            return Err(loc.err(
                sampler_name.span(),
                format!("sampler = {other:?} is not known; use one of: grid, lhs, sobol, table"),
            ))
        }
    };
    if !matches!(sampler, SamplerSpec::Table { .. }) {
        let span = (raw.designs.as_ref().map(|d| d.span()))
            .or(raw.designs_hash.as_ref().map(|d| d.span()))
            .or(raw.design_id.as_ref().map(|d| d.span()));
        if let Some(span) = span {
            return Err(loc.err(
                span,
                "designs, designs_hash and design_id are for sampler = \"table\"".into(),
            ));
        }
    }
    Ok(sampler)
}

/// Where the key that sizes the sweep is (`samples` or `[grid]`), for the size check.
pub(super) fn size_at(loc: &Located<'_>, raw: &RawSpec) -> (usize, usize) {
    match (&raw.samples, &raw.grid) {
        (Some(s), _) => loc.at(s.span()),
        (None, Some(g)) => loc.at(g.span()),
        _ => (1, 1),
    }
}

/// `sampler = "lhs"` or `"sobol"` (`kind`), sized by `samples`.
fn sized_by_samples(
    loc: &Located<'_>,
    raw: &RawSpec,
    sampler_name: &Spanned<String>,
    kind: &str,
) -> Result<SamplerSpec> {
    if let Some(g) = &raw.grid {
        return Err(loc.err(
            g.span(),
            format!("[grid] is for sampler = \"grid\"; sampler = \"{kind}\" is sized by samples"),
        ));
    }
    let s = raw.samples.as_ref().ok_or_else(|| {
        loc.err(
            sampler_name.span(),
            format!("sampler = \"{kind}\" needs samples = N (designs per material and placement)"),
        )
    })?;
    let n = *s.get_ref();
    if n < 1 {
        return Err(loc.err(
            s.span(),
            format!("samples = {n} must be at least 1 (designs per material and placement)"),
        ));
    }
    if kind == "lhs" {
        return Ok(SamplerSpec::Lhs { samples: n as u64 });
    }
    if n as u64 > crate::sample::MAX_SOBOL_SAMPLES {
        return Err(loc.err(
            s.span(),
            format!(
                "samples = {n} is more than a Sobol sequence of 32-bit fractions serves \
                 (2^32 = 4294967296); use at most that, or sampler = \"lhs\""
            ),
        ));
    }
    Ok(SamplerSpec::Sobol { samples: n as u64 })
}

/// `sampler = "grid"`, sized by the levels of every variable in `[grid]`.
fn grid(loc: &Located<'_>, raw: &RawSpec, sampler_name: &Spanned<String>) -> Result<SamplerSpec> {
    if let Some(s) = &raw.samples {
        return Err(loc.err(
            s.span(),
            format!(
                "samples = {} is for sampler = \"lhs\" or \"sobol\"; a grid is sized by the \
                 levels in [grid]",
                s.get_ref()
            ),
        ));
    }
    let g = raw.grid.as_ref().ok_or_else(|| {
        loc.err(
            sampler_name.span(),
            "sampler = \"grid\" needs a [grid] table with the levels of every variable \
             (tank_length_m, tank_radius_m, p0_gauge_pa, gear_radius_m, stroke_m, \
             piston_radius_m)"
                .into(),
        )
    })?;
    let mut levels = [0u64; 6];
    for (v, var) in Var::ALL.into_iter().enumerate() {
        let Some(l) = g.get_ref().get(var) else {
            return Err(loc.err(
                g.span(),
                format!(
                    "grid.{} is missing; give the levels of every variable (1 level fixes it \
                     at the middle of its range)",
                    var.name()
                ),
            ));
        };
        let n = *l.get_ref();
        if n < 1 {
            return Err(loc.err(
                l.span(),
                format!("grid.{} = {n} must be at least 1 level", var.name()),
            ));
        }
        levels[v] = n as u64;
    }
    Ok(SamplerSpec::Grid { levels })
}

/// `sampler = "table"`: the design table `designs` names, loaded and checked against
/// `designs_hash` and `design_id` when the spec gives them.
fn table(
    loc: &Located<'_>,
    raw: &RawSpec,
    sampler_name: &Spanned<String>,
    path: &Path,
) -> Result<SamplerSpec> {
    if let Some(s) = &raw.samples {
        return Err(loc.err(
            s.span(),
            format!(
                "samples = {} is for sampler = \"lhs\" or \"sobol\"; a table has one design \
                 per row of its designs file",
                s.get_ref()
            ),
        ));
    }
    if let Some(g) = &raw.grid {
        return Err(loc.err(
            g.span(),
            "[grid] is for sampler = \"grid\"; a table has one design per row of its designs \
             file"
                .into(),
        ));
    }
    let d = raw.designs.as_ref().ok_or_else(|| {
        loc.err(
            sampler_name.span(),
            "sampler = \"table\" needs designs = \"PATH\" (a CSV or Parquet file with one \
             design per row; a relative path is relative to the spec file)"
                .into(),
        )
    })?;
    let file = table_file(loc, d, path)?;
    let table = DesignTable::load(&file)?;
    check_table(loc, raw, &file, &table)?;
    Ok(SamplerSpec::Table {
        table: Arc::new(table),
    })
}

/// The file `designs = d` names (relative to the spec file `path`), made canonical.
fn table_file(loc: &Located<'_>, d: &Spanned<String>, path: &Path) -> Result<PathBuf> {
    let given = Path::new(d.get_ref());
    let file = if given.is_absolute() {
        given.to_path_buf()
    } else {
        path.parent().unwrap_or(Path::new("")).join(given)
    };
    if !file.is_file() {
        return Err(loc.err(
            d.span(),
            format!(
                "designs = {:?}: {} is not a file (a relative path is relative to the spec \
                 file)",
                d.get_ref(),
                file.display()
            ),
        ));
    }
    Ok(std::fs::canonicalize(&file).unwrap_or(file))
}

/// Whether the loaded `table` (from `file`) is what `designs_hash` and `design_id` record.
fn check_table(loc: &Located<'_>, raw: &RawSpec, file: &Path, table: &DesignTable) -> Result<()> {
    if let Some(h) = &raw.designs_hash {
        if *h.get_ref() != table.hash_hex() {
            return Err(loc.err(
                h.span(),
                format!(
                    "designs_hash = {:?}, but {} now hashes to {:?}: the table changed since \
                     this spec was written; restore it, or remove designs_hash to start a new \
                     sweep",
                    h.get_ref(),
                    file.display(),
                    table.hash_hex()
                ),
            ));
        }
    }
    if let Some(d) = &raw.design_id {
        if *d.get_ref() != table.has_design_id() {
            return Err(loc.err(
                d.span(),
                format!(
                    "design_id = {}, but {} {} a design_id column; remove the key (it only \
                     records what the file holds)",
                    d.get_ref(),
                    file.display(),
                    if table.has_design_id() {
                        "has"
                    } else {
                        "has no"
                    }
                ),
            ));
        }
    }
    Ok(())
}
