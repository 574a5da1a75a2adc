//! `[bounds]`: overrides of the model's ranges, `[lo, hi]` per variable.

use super::raw::{Located, RawBounds, RawRange};
use crate::error::Result;
use crate::model::{Range, Var};

/// The overrides `[bounds]` gives, in [`Var::ALL`] order (none without the table).
pub(super) fn parse(loc: &Located<'_>, raw: Option<&RawBounds>) -> Result<[Option<Range>; 6]> {
    let mut bounds = [None; 6];
    if let Some(b) = raw {
        for (v, var) in Var::ALL.into_iter().enumerate() {
            if let Some(r) = b.get(var) {
                bounds[v] = Some(range(loc, var, r)?);
            }
        }
    }
    Ok(bounds)
}

/// `bounds.VAR = [lo, hi]`: two finite numbers with 0 < lo <= hi.
fn range(loc: &Located<'_>, var: Var, r: &RawRange) -> Result<Range> {
    let items = r.get_ref();
    let shown = format!(
        "[{}]",
        items
            .iter()
            .map(|x| x.get_ref().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    if items.len() != 2 {
        return Err(loc.err(
            r.span(),
            format!(
                "bounds.{} = {shown} {}; give [lo, hi] in {}",
                var.name(),
                if items.is_empty() {
                    "is empty"
                } else {
                    "must have exactly two numbers"
                },
                var.unit()
            ),
        ));
    }
    let (lo, hi) = (*items[0].get_ref(), *items[1].get_ref());
    let problem = if !(lo.is_finite() && hi.is_finite()) {
        Some("must be finite")
    } else if lo <= 0.0 {
        Some("must be above 0")
    } else if lo > hi {
        Some("is reversed (lo > hi)")
    } else {
        None
    };
    if let Some(p) = problem {
        return Err(loc.err(
            r.span(),
            format!(
                "bounds.{} = {shown} {p}; give [lo, hi] with 0 < lo <= hi in {}",
                var.name(),
                var.unit()
            ),
        ));
    }
    Ok(Range::new(lo, hi))
}
