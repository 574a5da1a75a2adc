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

use std::fmt::Write as _;
use std::ops::Range as Span;
use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;
use rayon::prelude::*;

use crate::error::Result;
use crate::model::{Constraint, Design, Params, Var};
use crate::sim::{evaluate, Evaluation, SimOptions, Status};

/// Grid points per axis.
pub const GRID: usize = 161;
/// The narrowest window on each axis, as a share of the variable's Table 2 range.
pub const MIN_WINDOW: f64 = 0.1;
/// Points per axis of the coarse grid that finds the feasible region.
const COARSE: usize = 81;

const FONT: &str = "sans-serif";
const FEASIBLE_FILL: RGBColor = RGBColor(198, 236, 198);
const CONTOUR: RGBColor = RGBColor(150, 150, 150);

/// The colour of a constraint's zero-margin curve.
fn color(c: Constraint) -> RGBColor {
    match c {
        Constraint::Height => RGBColor(31, 119, 180),
        Constraint::Width => RGBColor(23, 190, 207),
        Constraint::Length => RGBColor(148, 103, 189),
        Constraint::Gear => RGBColor(140, 86, 75),
        Constraint::WheelSlip => RGBColor(214, 39, 40),
        Constraint::Finish => RGBColor(255, 127, 14),
        Constraint::TrackEnd => RGBColor(227, 119, 194),
        Constraint::Bounds => RGBColor(90, 90, 90),
    }
}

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

/// How a variable is shown on an axis: scale and unit.
fn display(var: Var) -> (f64, &'static str) {
    match var {
        Var::P0Gauge => (1e-3, "kPa"),
        _ => (1e3, "mm"),
    }
}

fn axis_label(var: Var) -> String {
    let (_, unit) = display(var);
    let name = var.name().trim_end_matches("_pa").trim_end_matches("_m");
    if name.eq_ignore_ascii_case(var.symbol()) {
        format!("{} ({unit})", var.symbol())
    } else {
        format!("{name} {} ({unit})", var.symbol())
    }
}

/// The variables ranked by `|dt_finish/du|` at the optimum (strongest first).
pub fn ranked_variables(params: &Params, sim: &SimOptions, best: &Design) -> Vec<(Var, f64)> {
    let t0 = evaluate(params, best, sim)
        .outcome
        .t_finish_s
        .unwrap_or(f64::NAN);
    let mut out: Vec<(Var, f64)> = Var::ALL
        .into_iter()
        .map(|v| {
            let r = params.bounds.get(v);
            let h = 1e-3 * (r.hi - r.lo);
            let at = |x: f64| {
                let mut d = *best;
                d.set(v, x);
                evaluate(params, &d, sim).outcome.t_finish_s
            };
            let x = best.get(v);
            let (lo, hi) = ((x - h).max(r.lo), (x + h).min(r.hi));
            let slope = match (at(lo), at(hi)) {
                (Some(a), Some(b)) if hi > lo => (b - a) / ((hi - lo) / (r.hi - r.lo)),
                (Some(a), None) if x > lo => (t0 - a) / ((x - lo) / (r.hi - r.lo)),
                (None, Some(b)) if hi > x => (b - t0) / ((hi - x) / (r.hi - r.lo)),
                _ => 0.0,
            };
            (v, slope.abs())
        })
        .collect();
    out.sort_by(|a, b| b.1.total_cmp(&a.1));
    out
}

/// A window of width `w` (at least [`MIN_WINDOW`] of the range, at most all of it) centred on
/// `c` where possible, moved inside the range of `var`.
fn window(params: &Params, var: Var, c: f64, w: f64) -> Span<f64> {
    let r = params.bounds.get(var);
    let w = w.clamp(MIN_WINDOW * (r.hi - r.lo), r.hi - r.lo);
    let lo = (c - w / 2.0).min(r.hi - w).max(r.lo);
    // 4 % of room on each side, so an optimum on a bound of the range (often: it is where
    // the limits bind) is drawn whole, not cut by the frame. Beyond the range the designs
    // break `bounds` and are not shaded feasible.
    let pad = 0.04 * w;
    lo - pad..lo + w + pad
}

/// The windows of the pair `(x, y)`: three times the box of the feasible points (found on a
/// coarse grid over the whole range) and the optimum.
fn windows(
    params: &Params,
    sim: &SimOptions,
    best: &Design,
    x: Var,
    y: Var,
) -> (Span<f64>, Span<f64>) {
    let (rx, ry) = (params.bounds.get(x), params.bounds.get(y));
    let at =
        |r: crate::model::Range, i: usize| r.lo + (r.hi - r.lo) * i as f64 / (COARSE - 1) as f64;
    let feasible: Vec<(f64, f64)> = (0..COARSE * COARSE)
        .into_par_iter()
        .filter_map(|k| {
            let (px, py) = (at(rx, k % COARSE), at(ry, k / COARSE));
            let mut d = *best;
            d.set(x, px);
            d.set(y, py);
            evaluate(params, &d, sim).feasible().then_some((px, py))
        })
        .collect();
    let (mut x0, mut x1, mut y0, mut y1) = (best.get(x), best.get(x), best.get(y), best.get(y));
    for (px, py) in feasible {
        x0 = x0.min(px);
        x1 = x1.max(px);
        y0 = y0.min(py);
        y1 = y1.max(py);
    }
    (
        window(params, x, (x0 + x1) / 2.0, 3.0 * (x1 - x0)),
        window(params, y, (y0 + y1) / 2.0, 3.0 * (y1 - y0)),
    )
}

/// The evaluated slice.
struct Slice {
    x: Var,
    y: Var,
    xs: Vec<f64>,
    ys: Vec<f64>,
    /// Row-major (`j * GRID + i` is `xs[i], ys[j]`).
    evals: Vec<Evaluation>,
    best: Evaluation,
}

impl Slice {
    /// Whether a grid point within `cells` of the optimum (on both axes) is feasible.
    fn feasible_near_best(&self, cells: usize) -> bool {
        let nearest = |grid: &[f64], v: f64| {
            let step = (grid[GRID - 1] - grid[0]) / (GRID - 1) as f64;
            (((v - grid[0]) / step).round().max(0.0) as usize).min(GRID - 1)
        };
        let i = nearest(&self.xs, self.best.design.get(self.x));
        let j = nearest(&self.ys, self.best.design.get(self.y));
        let span = |k: usize| k.saturating_sub(cells)..=(k + cells).min(GRID - 1);
        span(j).any(|jj| span(i).any(|ii| self.evals[jj * GRID + ii].feasible()))
    }

    fn new(params: &Params, sim: &SimOptions, best: &Design, x: Var, y: Var) -> Self {
        let (wx, wy) = windows(params, sim, best, x, y);
        let lin = |w: &Span<f64>| -> Vec<f64> {
            (0..GRID)
                .map(|i| w.start + (w.end - w.start) * i as f64 / (GRID - 1) as f64)
                .collect()
        };
        let (xs, ys) = (lin(&wx), lin(&wy));
        let evals: Vec<Evaluation> = (0..GRID * GRID)
            .into_par_iter()
            .map(|k| {
                let mut d = *best;
                d.set(x, xs[k % GRID]);
                d.set(y, ys[k / GRID]);
                evaluate(params, &d, sim)
            })
            .collect();
        Slice {
            x,
            y,
            xs,
            ys,
            evals,
            best: evaluate(params, best, sim),
        }
    }

    fn field(&self, f: impl Fn(&Evaluation) -> f64) -> Vec<f64> {
        self.evals.iter().map(f).collect()
    }

    /// The margin's spread over the window (for a scale-free "is it zero" test).
    fn spread(&self, c: Constraint) -> f64 {
        let v = self.field(|e| e.margins.get(c));
        let (lo, hi) = v
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                (a.min(x), b.max(x))
            });
        hi - lo
    }

    /// Constraints whose margin changes sign in the window (the curves drawn), `bounds` aside.
    fn crossing(&self) -> Vec<Constraint> {
        Constraint::ALL
            .into_iter()
            .filter(|&c| c != Constraint::Bounds)
            .filter(|&c| {
                let v = self.field(|e| e.margins.get(c));
                v.iter().any(|&m| m >= 0.0) && v.iter().any(|&m| m < 0.0)
            })
            .collect()
    }

    /// Constraints that bind at the optimum in this slice.
    fn binding(&self) -> Vec<Constraint> {
        self.crossing()
            .into_iter()
            .filter(|&c| self.best.margins.get(c).abs() <= 1e-3 * self.spread(c))
            .collect()
    }
}

/// Marching squares: the segments where `f` crosses `level` (cells with a NaN corner are
/// skipped; saddles are split by the cell's mean).
fn contour(xs: &[f64], ys: &[f64], f: &[f64], level: f64) -> Vec<[(f64, f64); 2]> {
    let n = xs.len();
    let mut out = Vec::new();
    let interp = |a: (f64, f64, f64), b: (f64, f64, f64)| -> (f64, f64) {
        let t = ((level - a.2) / (b.2 - a.2)).clamp(0.0, 1.0);
        (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1))
    };
    for j in 0..ys.len() - 1 {
        for i in 0..n - 1 {
            // corners counter-clockwise from the lower left
            let c = [
                (xs[i], ys[j], f[j * n + i]),
                (xs[i + 1], ys[j], f[j * n + i + 1]),
                (xs[i + 1], ys[j + 1], f[(j + 1) * n + i + 1]),
                (xs[i], ys[j + 1], f[(j + 1) * n + i]),
            ];
            if c.iter().any(|p| !p.2.is_finite()) {
                continue;
            }
            let above: Vec<bool> = c.iter().map(|p| p.2 >= level).collect();
            // the crossing points on the edges (k, k+1)
            let cross: Vec<(usize, (f64, f64))> = (0..4)
                .filter(|&k| above[k] != above[(k + 1) % 4])
                .map(|k| (k, interp(c[k], c[(k + 1) % 4])))
                .collect();
            match cross.len() {
                2 => out.push([cross[0].1, cross[1].1]),
                4 => {
                    let mean = c.iter().map(|p| p.2).sum::<f64>() / 4.0;
                    // corner 0's region joins its neighbours' edges 3 and 0 unless the centre
                    // sides with corner 0's opposite
                    if (mean >= level) == above[0] {
                        out.push([cross[0].1, cross[1].1]);
                        out.push([cross[2].1, cross[3].1]);
                    } else {
                        out.push([cross[3].1, cross[0].1]);
                        out.push([cross[1].1, cross[2].1]);
                    }
                }
                _ => {}
            }
        }
    }
    out
}

/// Finish-time contour levels: a "nice" step giving about eight levels over the window.
fn levels(t: &[f64]) -> Vec<f64> {
    let finite: Vec<f64> = t.iter().copied().filter(|x| x.is_finite()).collect();
    let (Some(lo), Some(hi)) = (
        finite.iter().copied().reduce(f64::min),
        finite.iter().copied().reduce(f64::max),
    ) else {
        return Vec::new();
    };
    if hi <= lo {
        return Vec::new();
    }
    let raw = (hi - lo) / 8.0;
    let p = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0]
        .into_iter()
        .map(|m| m * p)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * p);
    let first = (lo / step).ceil() * step;
    (0..)
        .map(|k| first + k as f64 * step)
        .take_while(|l| *l < hi)
        .collect()
}

fn fmt_t(t: f64) -> String {
    let s = format!("{t:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    format!("{s} s")
}

/// A label waiting for its place: its text, style and the points it may sit at (in order of
/// preference), with the curve it names (whose own segments it may touch).
struct Pending {
    text: String,
    size: f64,
    bold: bool,
    color: RGBColor,
    at: Vec<(f64, f64)>,
    offset: (i32, i32),
    curve: usize,
    /// A curve's name is drawn even where no free place is found; a contour's level is not.
    required: bool,
}

/// A point in pixels.
type Px = (f64, f64);
/// Where a label goes: a point of its curve (data coordinates) and its offset in pixels.
type Spot = ((f64, f64), (i32, i32));

/// Places of labels along a curve: its segments' midpoints by x, tried from `first` outwards.
fn label_places(segs: &[[(f64, f64); 2]], first: f64) -> Vec<(f64, f64)> {
    if segs.is_empty() {
        return Vec::new();
    }
    let mut mids: Vec<(f64, f64)> = segs
        .iter()
        .map(|s| ((s[0].0 + s[1].0) / 2.0, (s[0].1 + s[1].1) / 2.0))
        .collect();
    mids.sort_by(|a, b| a.0.total_cmp(&b.0));
    let n = mids.len() - 1;
    let mut picks = vec![first];
    for k in 1..10 {
        let d = 0.05 * k as f64;
        picks.extend([first - d, first + d, first - 2.0 * d, first + 2.0 * d]);
    }
    let mut out: Vec<(f64, f64)> = Vec::new();
    for f in picks.into_iter().filter(|f| (0.02..=0.98).contains(f)) {
        let p = mids[(n as f64 * f).round() as usize];
        if !out.contains(&p) {
            out.push(p);
        }
    }
    out
}

/// Pixel boxes `[x0, y0, x1, y1]`.
fn overlaps(a: &[f64; 4], b: &[f64; 4]) -> bool {
    a[0] < b[2] && b[0] < a[2] && a[1] < b[3] && b[1] < a[3]
}

/// Whether the segment from `p` to `q` (pixels) crosses the box.
fn crosses(bx: &[f64; 4], p: (f64, f64), q: (f64, f64)) -> bool {
    // Liang-Barsky clipping: the segment meets the box if some part of it survives.
    let (dx, dy) = (q.0 - p.0, q.1 - p.1);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (num, den) in [
        (p.0 - bx[0], -dx),
        (bx[2] - p.0, dx),
        (p.1 - bx[1], -dy),
        (bx[3] - p.1, dy),
    ] {
        if den == 0.0 {
            if num < 0.0 {
                return false;
            }
        } else {
            let t = num / den;
            if den < 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
        }
    }
    t0 <= t1
}

struct Figure<'a> {
    slice: &'a Slice,
    title: String,
}

impl super::plot::Drawing for Figure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        self.draw_inner(root).map_err(|e| e.to_string())
    }
}

impl Figure<'_> {
    fn draw_inner<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> std::result::Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        let s = self.slice;
        let (kx, _) = display(s.x);
        let (ky, _) = display(s.y);
        let xs: Vec<f64> = s.xs.iter().map(|v| v * kx).collect();
        let ys: Vec<f64> = s.ys.iter().map(|v| v * ky).collect();
        let (x0, x1) = (xs[0], xs[GRID - 1]);
        let (y0, y1) = (ys[0], ys[GRID - 1]);
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, (FONT, 21).into_font().style(FontStyle::Bold))
            .margin(16)
            .margin_top(24)
            .x_label_area_size(52)
            .y_label_area_size(78)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        chart
            .configure_mesh()
            .x_desc(axis_label(s.x))
            .y_desc(axis_label(s.y))
            .axis_desc_style((FONT, 18).into_font())
            .label_style((FONT, 14).into_font())
            .disable_mesh()
            .draw()?;

        // feasible region: runs of feasible grid points, one rectangle per run and row
        let (dx, dy) = ((x1 - x0) / (GRID - 1) as f64, (y1 - y0) / (GRID - 1) as f64);
        let mut rects = Vec::new();
        for (j, &yj) in ys.iter().enumerate() {
            let mut i = 0;
            while i < GRID {
                if !s.evals[j * GRID + i].feasible() {
                    i += 1;
                    continue;
                }
                let start = i;
                while i < GRID && s.evals[j * GRID + i].feasible() {
                    i += 1;
                }
                let xa = (xs[start] - dx / 2.0).max(x0);
                let xb = (xs[i - 1] + dx / 2.0).min(x1);
                let ya = (yj - dy / 2.0).max(y0);
                let yb = (yj + dy / 2.0).min(y1);
                rects.push(Rectangle::new([(xa, ya), (xb, yb)], FEASIBLE_FILL.filled()));
            }
        }
        let any_feasible = !rects.is_empty();
        chart.draw_series(rects)?;
        if any_feasible {
            chart
                .draw_series(std::iter::empty::<Rectangle<(f64, f64)>>())?
                .label("feasible")
                .legend(|(x, y)| {
                    Rectangle::new([(x, y - 6), (x + 22, y + 6)], FEASIBLE_FILL.filled())
                });
        }

        // finish-time contours
        let t = s.field(|e| {
            if e.outcome.status == Status::Ok {
                e.outcome.t_finish_s.unwrap_or(f64::NAN)
            } else {
                f64::NAN
            }
        });
        // Labels are placed last, where they overlap neither each other, nor the other
        // curves, the optimum or the legend; every curve's segments are kept for that.
        let mut pending: Vec<Pending> = Vec::new();
        let mut curves: Vec<Vec<[(f64, f64); 2]>> = Vec::new();
        // The legend's entries, for its size: each as it is labelled.
        let mut legend: Vec<String> = Vec::new();
        let mut entry = |name: String| {
            legend.push(name.clone());
            name
        };
        if any_feasible {
            entry("feasible".into());
        }
        let mut first = true;
        for level in levels(&t) {
            let segs = contour(&xs, &ys, &t, level);
            if segs.is_empty() {
                continue;
            }
            let series = chart.draw_series(
                segs.iter()
                    .map(|sg| PathElement::new(sg.to_vec(), CONTOUR.stroke_width(1))),
            )?;
            if first {
                series
                    .label(entry("finish time t_finish (s)".into()))
                    .legend(|(x, y)| {
                        PathElement::new([(x, y), (x + 22, y)], CONTOUR.stroke_width(1))
                    });
                first = false;
            }
            pending.push(Pending {
                text: fmt_t(level),
                size: 13.0,
                bold: false,
                color: RGBColor(110, 110, 110),
                at: label_places(&segs, 0.35),
                offset: (3, 2),
                curve: curves.len(),
                required: false,
            });
            curves.push(segs);
        }
        // the optimum's finish time: the feasible region touches it only at the optimum
        if let Some(tb) = s.best.outcome.t_finish_s {
            let segs = contour(&xs, &ys, &t, tb);
            chart
                .draw_series(
                    segs.iter()
                        .map(|sg| PathElement::new(sg.to_vec(), BLACK.stroke_width(2))),
                )?
                .label(entry(format!("t_finish = {} (the optimum's)", fmt_t(tb))))
                .legend(|(x, y)| PathElement::new([(x, y), (x + 22, y)], BLACK.stroke_width(2)));
            curves.push(segs);
        }

        // zero-margin curves, labelled
        for (k, c) in s.crossing().into_iter().enumerate() {
            let m = s.field(|e| e.margins.get(c));
            let segs = contour(&xs, &ys, &m, 0.0);
            if segs.is_empty() {
                continue;
            }
            let col = color(c);
            chart
                .draw_series(
                    segs.iter()
                        .map(|sg| PathElement::new(sg.to_vec(), col.stroke_width(3))),
                )?
                .label(entry(format!("{} margin = 0", c.name())))
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 22, y)], col.stroke_width(3)));
            // The curves' names first: they matter more than the contours' levels.
            pending.insert(
                pending.iter().take_while(|p| p.required).count(),
                Pending {
                    text: c.name().to_string(),
                    size: 17.0,
                    bold: true,
                    color: col,
                    at: label_places(&segs, 0.2 + 0.2 * (k % 4) as f64),
                    offset: (6, -20),
                    curve: curves.len(),
                    required: true,
                },
            );
            curves.push(segs);
        }

        // the optimum
        let bx = s.best.design.get(s.x) * kx;
        let by = s.best.design.get(s.y) * ky;
        chart
            .draw_series(std::iter::once(Circle::new((bx, by), 7, BLACK.filled())))?
            .label(entry(format!(
                "optimum, t_finish = {:.4} s",
                s.best.outcome.t_finish_s.unwrap_or(f64::NAN)
            )))
            .legend(|(x, y)| Circle::new((x + 11, y), 5, BLACK.filled()));

        // Where the labels go, in pixels. Taken: the optimum's dot and the legend (upper
        // right, sized from its entries as drawn with the 15 px font below).
        let mut placed: Vec<(usize, Spot)> = Vec::new();
        {
            let px = |p: (f64, f64)| {
                let (x, y) = chart.backend_coord(&p);
                (f64::from(x), f64::from(y))
            };
            let (ax, ay) = chart.plotting_area().get_pixel_range();
            let area = [
                f64::from(ax.start),
                f64::from(ay.start),
                f64::from(ax.end),
                f64::from(ay.end),
            ];
            let (ox, oy) = px((bx, by));
            let widest = legend.iter().map(|l| l.chars().count()).max().unwrap_or(0) as f64;
            let (lw, lh) = (54.0 + 7.6 * widest, 24.0 + 23.0 * legend.len() as f64);
            let mut taken = vec![
                [ox - 10.0, oy - 10.0, ox + 10.0, oy + 10.0],
                [
                    area[2] - 12.0 - lw,
                    area[1] + 12.0,
                    area[2] - 12.0,
                    area[1] + 12.0 + lh,
                ],
            ];
            let lines: Vec<(usize, Px, Px)> = curves
                .iter()
                .enumerate()
                .flat_map(|(i, segs)| segs.iter().map(move |sg| (i, sg[0], sg[1])))
                .map(|(i, a, b)| (i, px(a), px(b)))
                .collect();
            for (n, l) in pending.iter().enumerate() {
                let (w, h) = (
                    l.text.chars().count() as f64 * l.size * if l.bold { 0.66 } else { 0.58 },
                    l.size * 1.15,
                );
                // Beside the point: the preferred side first, then the other side, then
                // below the point if it was above (and the other way round).
                let (ox, oy) = l.offset;
                let (wl, hl) = (w.round() as i32, h.round() as i32);
                let flip = if oy < 0 { 6 } else { -hl - 2 };
                let sides = [(ox, oy), (-wl - ox, oy), (ox, flip), (-wl - ox, flip)];
                let boxed = |(p, (dx, dy)): ((f64, f64), (i32, i32))| {
                    let (x, y) = px(p);
                    let (x, y) = (x + f64::from(dx), y + f64::from(dy));
                    [x - 2.0, y - 2.0, x + w + 2.0, y + h + 2.0]
                };
                let inside = |b: &[f64; 4]| {
                    b[0] >= area[0] && b[1] >= area[1] && b[2] <= area[2] && b[3] <= area[3]
                };
                let free = |b: &[f64; 4], taken: &[[f64; 4]]| {
                    inside(b) && !taken.iter().any(|t| overlaps(b, t))
                };
                let clear = |b: &[f64; 4]| {
                    !lines
                        .iter()
                        .any(|&(i, p, q)| i != l.curve && crosses(b, p, q))
                };
                let spots = || {
                    l.at.iter()
                        .flat_map(|&p| sides.iter().map(move |&d| (p, d)))
                };
                let spot = spots()
                    .find(|&c| free(&boxed(c), &taken) && clear(&boxed(c)))
                    .or_else(|| spots().find(|&c| free(&boxed(c), &taken)))
                    .or_else(|| spots().next().filter(|_| l.required));
                let Some(c) = spot else { continue };
                taken.push(boxed(c));
                placed.push((n, c));
            }
        }
        for (n, (p, offset)) in placed {
            let l = &pending[n];
            let mut font = (FONT, l.size).into_font();
            if l.bold {
                font = font.style(FontStyle::Bold);
            }
            chart.draw_series(std::iter::once(
                EmptyElement::at(p) + Text::new(l.text.clone(), offset, font.color(&l.color)),
            ))?;
        }

        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .margin(12)
            .legend_area_size(30)
            .label_font((FONT, 15).into_font())
            .background_style(WHITE.mix(0.88))
            .border_style(RGBColor(160, 160, 160))
            .draw()?;
        Ok(())
    }
}

fn list(names: &[&str]) -> String {
    match names {
        [] => String::new(),
        [a] => a.to_string(),
        [a, b] => format!("{a} and {b}"),
        [rest @ .., last] => format!("{} and {last}", rest.join(", ")),
    }
}

/// The sentence of one slice.
fn sentence(params: &Params, sim: &SimOptions, s: &Slice) -> String {
    let names = |cs: &[Constraint]| cs.iter().map(|c| c.name()).collect::<Vec<_>>();
    let binding = s.binding();
    let mut out = format!("**{} against {}**: ", s.x.name(), s.y.name());
    if binding.is_empty() {
        out.push_str("no constraint curve runs through the optimum in this slice");
    } else {
        let _ = write!(
            out,
            "the optimum sits on the {} curve{}",
            list(&names(&binding)),
            if binding.len() > 1 { "s" } else { "" }
        );
    }
    let mut at_bound = Vec::new();
    for v in [s.x, s.y] {
        let r = params.bounds.get(v);
        let x = s.best.design.get(v);
        let tol = 1e-6 * (r.hi - r.lo);
        if x <= r.lo + tol {
            at_bound.push(format!("{} at its lower bound", v.name()));
        } else if x >= r.hi - tol {
            at_bound.push(format!("{} at its upper bound", v.name()));
        }
    }
    if !at_bound.is_empty() {
        let refs: Vec<&str> = at_bound.iter().map(String::as_str).collect();
        let _ = write!(out, ", with {}", list(&refs));
    }
    if !s.feasible_near_best(3) {
        out.push_str(
            " (no green around it: in this slice the feasible set near the optimum is \
             thinner than the grid's spacing)",
        );
    }
    // a step down the finish-time slope in this plane: which constraints would it break?
    let h = 0.02;
    let step = |v: Var, sign: f64| {
        let r = params.bounds.get(v);
        let mut d = s.best.design;
        d.set(v, s.best.design.get(v) + sign * h * (r.hi - r.lo));
        evaluate(params, &d, sim)
    };
    let t = |e: &Evaluation| e.outcome.t_finish_s.unwrap_or(f64::INFINITY);
    let t0 = t(&s.best);
    let mut dirs = Vec::new();
    let mut d = s.best.design;
    for v in [s.x, s.y] {
        let (up, down) = (t(&step(v, 1.0)), t(&step(v, -1.0)));
        let r = params.bounds.get(v);
        if up < t0 && up <= down {
            dirs.push(format!("larger {}", v.name()));
            d.set(v, s.best.design.get(v) + h * (r.hi - r.lo));
        } else if down < t0 {
            dirs.push(format!("smaller {}", v.name()));
            d.set(v, s.best.design.get(v) - h * (r.hi - r.lo));
        }
    }
    if dirs.is_empty() {
        out.push_str("; the finish time rises in every direction of this plane.");
    } else {
        let e = evaluate(params, &d, sim);
        let broken: Vec<&str> = e.violations.iter().map(|c| c.name()).collect();
        let refs: Vec<&str> = dirs.iter().map(String::as_str).collect();
        let _ = write!(out, "; the finish time falls toward {}", list(&refs));
        if broken.is_empty() {
            out.push('.');
        } else {
            let _ = write!(out, ", where {} would be broken.", list(&broken));
        }
    }
    out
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn label_boxes_and_segments_meet_only_where_they_do() {
        let b = [10.0, 10.0, 50.0, 20.0];
        assert!(overlaps(&b, &[40.0, 15.0, 60.0, 30.0]));
        assert!(
            !overlaps(&b, &[50.0, 10.0, 60.0, 20.0]),
            "touching edges are free"
        );
        assert!(
            crosses(&b, (0.0, 0.0), (60.0, 30.0)),
            "a diagonal through it"
        );
        assert!(
            crosses(&b, (20.0, 12.0), (30.0, 18.0)),
            "a segment inside it"
        );
        assert!(!crosses(&b, (0.0, 0.0), (60.0, 5.0)), "a segment above it");
        assert!(!crosses(&b, (0.0, 30.0), (5.0, 0.0)), "a segment beside it");
        assert!(
            !crosses(&b, (70.0, 15.0), (80.0, 15.0)),
            "on its line, past its end"
        );
        let segs: Vec<[(f64, f64); 2]> = (0..100)
            .map(|i| [(f64::from(i), 0.0), (f64::from(i + 1), 1.0)])
            .collect();
        let places = label_places(&segs, 0.2);
        assert_eq!(places[0], (20.5, 0.5), "the preferred place first");
        let mut unique = places.clone();
        unique.dedup();
        assert_eq!(unique.len(), places.len());
        assert!(places.len() > 10 && places.iter().all(|p| (2.0..98.0).contains(&p.0)));
    }

    #[test]
    fn marching_squares_find_a_circle() {
        let xs: Vec<f64> = (0..41).map(|i| -1.0 + i as f64 / 20.0).collect();
        let f: Vec<f64> = (0..41 * 41)
            .map(|k| {
                let (x, y) = (xs[k % 41], xs[k / 41]);
                x * x + y * y
            })
            .collect();
        let segs = contour(&xs, &xs, &f, 0.25);
        assert!(segs.len() > 40, "{}", segs.len());
        for s in &segs {
            for p in s {
                let r = (p.0 * p.0 + p.1 * p.1).sqrt();
                assert!((r - 0.5).abs() < 0.01, "{r}");
            }
        }
        let length: f64 = segs
            .iter()
            .map(|s| ((s[1].0 - s[0].0).powi(2) + (s[1].1 - s[0].1).powi(2)).sqrt())
            .sum();
        assert!((length - std::f64::consts::PI).abs() < 0.02, "{length}");
    }

    #[test]
    fn contour_levels_are_round_and_inside_the_range() {
        let l = levels(&[5.44, f64::NAN, 6.3]);
        let want = [5.6, 5.8, 6.0, 6.2]; // a range of 0.86 s: a step of 0.2 s
        assert_eq!(l.len(), want.len(), "{l:?}");
        for (a, b) in l.iter().zip(want) {
            assert!((a - b).abs() < 1e-12, "{l:?}");
        }
        assert!(levels(&[1.0, 1.0]).is_empty());
        assert!(levels(&[f64::NAN]).is_empty());
    }

    #[test]
    fn the_window_lies_inside_table_2_with_a_margin_of_4_percent_each_side() {
        let p = Params::default();
        // The window without its margins: width / 1.08, 4 % of it on each side.
        let inner = |w: std::ops::Range<f64>| {
            let pad = (w.end - w.start) / 1.08 * 0.04;
            (w.start + pad, w.end - pad)
        };
        let (lo, hi) = inner(window(&p, Var::Stroke, 0.5, 0.2));
        assert!(
            (hi - 0.5).abs() < 1e-12 && (lo - 0.3).abs() < 1e-12,
            "{lo} {hi}"
        );
        let (lo, _) = inner(window(&p, Var::Stroke, 0.3, 0.2));
        assert!((lo - 0.2).abs() < 1e-12, "{lo}");
        let (lo, hi) = inner(window(&p, Var::Stroke, 0.3, 0.0)); // at least a tenth of the range
        assert!((hi - lo - 0.04).abs() < 1e-12, "{lo} {hi}");
        let (lo, hi) = inner(window(&p, Var::Stroke, 0.3, 9.0)); // at most all of it
        assert!(
            (lo - 0.1).abs() < 1e-12 && (hi - 0.5).abs() < 1e-12,
            "{lo} {hi}"
        );
    }
}
