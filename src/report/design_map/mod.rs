//! Design maps: 2-D slices of the design space through the optimum, showing why it sits where
//! it sits.
//!
//! For the winner, the variables are ranked by how strongly the finish time reacts to them at
//! the optimum (`|dt/du|`, u the variable scaled to its Table 2 range, by central differences);
//! the three strongest give three slices, one per pair. Each slice holds the other four
//! variables, the material and the placement at the optimum and evaluates a
//! [`GRID`] x [`GRID`] grid over a window around it. The window is found on a coarse grid over
//! the whole Table 2 range of the pair: the box around the feasible points and the optimum,
//! three times as wide (at least [`MIN_WINDOW`] of each range), moved inside Table 2. The
//! feasible region is a thin sliver of the box, so a fixed window would show it as a speck.
//! Drawn on it:
//! - finish-time contours (grey, labelled in seconds), from marching squares over `t_finish`
//!   where the train finishes, and the optimum's own finish time (black);
//! - the zero-margin curve of every constraint that changes sign in the window, in its own
//!   colour and labelled with its name (the frame itself is the `bounds` constraint when the
//!   window touches a Table 2 limit);
//! - the feasible region, shaded green;
//! - the optimum, a black dot.
//!
//! Each map comes with one generated sentence: which constraints bind at the optimum in that
//! slice (margin within 0.1 % of its spread over the window), which of the two variables sits
//! on a bound, and which constraints a step down the finish-time slope would break.
//!
//! One concept per file: `sensitivity` (the ranking), `window` (the window search), `grid`
//! (the evaluated slice), `contour` (marching squares and levels), `labels` (where labels
//! go), `figure` (the drawing) and `text` (the sentence).

mod contour;
mod figure;
mod grid;
mod labels;
mod sensitivity;
mod text;
mod window;

use std::fmt::Write as _;
use std::path::Path;

use crate::error::Result;
use crate::model::{Design, Params, Var};
use crate::sim::SimOptions;

use figure::Figure;
use grid::Slice;
pub use sensitivity::ranked_variables;
use text::sentence;

/// Grid points per axis.
pub const GRID: usize = 161;
/// The narrowest window on each axis, as a share of the variable's Table 2 range.
pub const MIN_WINDOW: f64 = 0.1;

/// One drawn map.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignMap {
    /// The horizontal and vertical variables.
    pub x: Var,
    pub y: Var,
    /// File names (relative to the report).
    pub png: String,
    pub svg: String,
    /// What binds there, in one sentence.
    pub sentence: String,
}

/// Draws the design maps of `best` into `dir` as `design_map_1.png` / `.svg`, ... and returns
/// what the report shows of them. `dir` must exist.
pub fn design_maps(
    params: &Params,
    sim: &SimOptions,
    best: &Design,
    dir: &Path,
) -> Result<Vec<DesignMap>> {
    let ranked = ranked_variables(params, sim, best);
    let top: Vec<Var> = ranked.iter().take(3).map(|(v, _)| *v).collect();
    let pairs = [(0, 1), (0, 2), (1, 2)];
    let mut maps = Vec::new();
    for (k, (a, b)) in pairs.into_iter().enumerate() {
        let (x, y) = (top[a], top[b]);
        let slice = Slice::new(params, sim, best, x, y);
        let fig = Figure {
            slice: &slice,
            title: format!(
                "{}, piston {}: {} against {}",
                best.material,
                best.placement,
                x.symbol(),
                y.symbol()
            ),
        };
        let png = format!("design_map_{}.png", k + 1);
        let svg = format!("design_map_{}.svg", k + 1);
        super::plot::write_figure(&fig, &dir.join(&png), &dir.join(&svg))?;
        maps.push(DesignMap {
            x,
            y,
            png,
            svg,
            sentence: sentence(params, sim, &slice),
        });
    }
    Ok(maps)
}

/// The report's section on the maps.
pub fn section_markdown(maps: &[DesignMap]) -> String {
    let mut s = String::new();
    if maps.is_empty() {
        return s;
    }
    let _ = writeln!(s, "## Design maps\n");
    let _ = writeln!(
        s,
        "Slices of the design space through the optimum, over the pairs of the three variables \
         the finish time is most sensitive to there; the other variables stay at the optimum. \
         Grey: finish-time contours. Coloured: the zero-margin curve of each constraint that \
         changes sign in the slice. Green: feasible. Black dot: the optimum; black line: \
         the contour of its finish time. Each window is zoomed onto the feasible region around the \
         optimum (three times its extent, at least {:.0} % of the Table 2 range).\n",
        MIN_WINDOW * 100.0
    );
    for m in maps {
        let _ = writeln!(
            s,
            "![design map: {} against {}]({})\n\n{} ([SVG]({}))\n",
            m.x.name(),
            m.y.name(),
            m.png,
            m.sentence,
            m.svg
        );
    }
    s
}
