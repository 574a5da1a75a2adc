//! The top-level keys besides the sampler's: `name`, `seed`, `materials`, `placements` and
//! `dt_s`.

use std::path::Path;

use toml::Spanned;

use super::raw::{Located, RawSpec};
use crate::error::Result;
use crate::model::{Material, Placement};
use crate::sim::DEFAULT_DT_S;

/// `name`, by default the file name of `path` without `.toml`.
pub(super) fn name(
    loc: &Located<'_>,
    name: Option<&Spanned<String>>,
    path: &Path,
) -> Result<String> {
    match name {
        Some(n) if n.get_ref().trim().is_empty() => {
            Err(loc.err(n.span(), "name = \"\" must not be empty".into()))
        }
        Some(n) => Ok(n.get_ref().clone()),
        None => Ok(path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "sweep".into())),
    }
}

/// `seed`, 0 by default.
pub(super) fn seed(loc: &Located<'_>, seed: Option<&Spanned<i64>>) -> Result<u64> {
    match seed {
        Some(s) if *s.get_ref() < 0 => Err(loc.err(
            s.span(),
            format!(
                "seed = {} must be a whole number at or above 0",
                s.get_ref()
            ),
        )),
        Some(s) => Ok(*s.get_ref() as u64),
        None => Ok(0),
    }
}

/// `materials` (in Table 3 order) and `placements`, each by default all of them.
pub(super) fn materials_and_placements(
    loc: &Located<'_>,
    raw: &RawSpec,
) -> Result<(Vec<Material>, Vec<Placement>)> {
    let materials = loc.set(
        raw.materials.as_ref(),
        "materials",
        &Material::ALL,
        "lists no material; list some or leave the key out for all seven",
    )?;
    let placements = loc.set(
        raw.placements.as_ref(),
        "placements",
        &Placement::ALL,
        "lists no placement; list some or leave the key out for both",
    )?;
    Ok((materials, placements))
}

/// `dt_s`, checked on its own (`Plan::new` checks it with the model's time limit).
pub(super) fn dt_s(loc: &Located<'_>, dt_s: Option<&Spanned<f64>>) -> Result<f64> {
    let Some(d) = dt_s else {
        return Ok(DEFAULT_DT_S);
    };
    let v = *d.get_ref();
    if let Err(why) = crate::sim::check_dt(v) {
        return Err(loc.err(
            d.span(),
            format!("dt_s = {}: {why}", crate::sim::fmt_step(v)),
        ));
    }
    Ok(v)
}
