//! `[output]`: where the dataset goes, which rows it keeps and how its files are written.

use std::path::PathBuf;

use toml::Spanned;

use super::raw::{Located, RawOutput};
use super::{
    Compression, Keep, OutputSpec, DEFAULT_CHUNK_ROWS, DEFAULT_ROW_GROUP_ROWS, DEFAULT_ZSTD_LEVEL,
    ZSTD_LEVELS,
};
use crate::error::Result;

/// The `[output]` table with every default filled in (the dataset in `out/NAME` without one).
pub(super) fn parse(loc: &Located<'_>, raw: Option<&RawOutput>, name: &str) -> Result<OutputSpec> {
    let mut out = OutputSpec {
        dir: PathBuf::from("out").join(name),
        keep: Keep::All,
        infeasible_k: 0,
        row_group_rows: DEFAULT_ROW_GROUP_ROWS,
        chunk_rows: DEFAULT_CHUNK_ROWS,
        compression: Compression::Zstd(DEFAULT_ZSTD_LEVEL),
        screen: true,
    };
    let Some(raw) = raw else { return Ok(out) };
    out.screen = raw.screen.unwrap_or(true);
    if let Some(d) = &raw.dir {
        if d.get_ref().trim().is_empty() {
            return Err(loc.err(d.span(), "output.dir = \"\" must not be empty".into()));
        }
        out.dir = PathBuf::from(d.get_ref());
    }
    out.keep = keep(loc, raw)?;
    out.infeasible_k = infeasible_k(loc, raw, out.keep)?;
    if let Some(n) = positive(
        loc,
        &raw.row_group_rows,
        "row_group_rows",
        "rows per row group",
    )? {
        out.row_group_rows = n;
    }
    if let Some(n) = positive(loc, &raw.chunk_rows, "chunk_rows", "designs per file")? {
        out.chunk_rows = n;
    }
    out.compression = compression(loc, raw)?;
    Ok(out)
}

/// `keep`, with `top_k` for `keep = "top"`.
fn keep(loc: &Located<'_>, raw: &RawOutput) -> Result<Keep> {
    let mut keep = Keep::All;
    if let Some(k) = &raw.keep {
        keep = k
            .get_ref()
            .parse()
            .map_err(|e| loc.err(k.span(), format!("output.keep = {e}")))?;
    }
    let Some(t) = &raw.top_k else {
        return Ok(keep);
    };
    let v = *t.get_ref();
    if !matches!(keep, Keep::Top(_)) {
        return Err(loc.err(
            t.span(),
            format!(
                "output.top_k = {v} only applies to keep = \"top\"; set keep = \"top\" or \
                 remove top_k"
            ),
        ));
    }
    if !(1..=1_000_000).contains(&v) {
        return Err(loc.err(
            t.span(),
            format!(
                "output.top_k = {v} must be in 1 ..= 1000000 (designs kept per chunk, material \
                 and placement)"
            ),
        ));
    }
    Ok(Keep::Top(v as u64))
}

/// `infeasible_k` of `keep = "top"` (0 when not given).
fn infeasible_k(loc: &Located<'_>, raw: &RawOutput, keep: Keep) -> Result<u64> {
    let Some(t) = &raw.infeasible_k else {
        return Ok(0);
    };
    let v = *t.get_ref();
    if !matches!(keep, Keep::Top(_)) {
        return Err(loc.err(
            t.span(),
            format!(
                "output.infeasible_k = {v} only applies to keep = \"top\"; set keep = \"top\" \
                 or remove infeasible_k"
            ),
        ));
    }
    if !(0..=1_000_000).contains(&v) {
        return Err(loc.err(
            t.span(),
            format!(
                "output.infeasible_k = {v} must be in 0 ..= 1000000 (least infeasible designs \
                 kept per chunk, material and placement)"
            ),
        ));
    }
    Ok(v as u64)
}

/// A count of at least 1 (`output.KEY`, counting `what`), if given.
fn positive(
    loc: &Located<'_>,
    v: &Option<Spanned<i64>>,
    key: &str,
    what: &str,
) -> Result<Option<u64>> {
    match v {
        None => Ok(None),
        Some(s) if *s.get_ref() < 1 => Err(loc.err(
            s.span(),
            format!("output.{key} = {} must be at least 1 ({what})", s.get_ref()),
        )),
        Some(s) => Ok(Some(*s.get_ref() as u64)),
    }
}

/// `compression`, with `zstd_level` for zstd (zstd at [`DEFAULT_ZSTD_LEVEL`] by default).
fn compression(loc: &Located<'_>, raw: &RawOutput) -> Result<Compression> {
    let level = match &raw.zstd_level {
        None => DEFAULT_ZSTD_LEVEL,
        Some(l) => {
            let v = *l.get_ref();
            if !(ZSTD_LEVELS).contains(&v) {
                return Err(loc.err(
                    l.span(),
                    format!(
                        "output.zstd_level = {v} must be in {} ..= {} (higher is smaller and \
                         slower; negative levels are zstd's fast modes)",
                        ZSTD_LEVELS.start(),
                        ZSTD_LEVELS.end()
                    ),
                ));
            }
            v as i32
        }
    };
    match raw.compression.as_ref().map(|c| (c, c.get_ref().as_str())) {
        None | Some((_, "zstd")) => Ok(Compression::Zstd(level)),
        Some((_, "none")) => match &raw.zstd_level {
            Some(l) => Err(loc.err(
                l.span(),
                format!(
                    "output.zstd_level = {} needs compression = \"zstd\"",
                    l.get_ref()
                ),
            )),
            None => Ok(Compression::None),
        },
        Some((c, other)) => Err(loc.err(
            c.span(),
            format!("output.compression = {other:?} is not known; use one of: zstd, none"),
        )),
    }
}
