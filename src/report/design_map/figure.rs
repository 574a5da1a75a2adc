//! Drawing one map: the feasible region, the finish-time contours, the zero-margin curves, the
//! optimum, their labels and the legend, in that order.

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;

use super::contour::{contour, levels};
use super::grid::Slice;
use super::labels::{label_places, place, Marks, Pending, Spot};
use super::GRID;
use crate::model::{Constraint, Var};
use crate::sim::Status;

const FONT: &str = "sans-serif";
const FEASIBLE_FILL: RGBColor = RGBColor(198, 236, 198);
const CONTOUR: RGBColor = RGBColor(150, 150, 150);

/// The chart of a map: data coordinates in the displayed units ([`display`]).
type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;
/// What a drawing step returns.
type Drawn<T, DB> = std::result::Result<T, DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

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

/// A finish time as a contour's label: `5.6 s`.
fn fmt_t(t: f64) -> String {
    let s = format!("{t:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    format!("{s} s")
}

/// One map, ready to draw.
pub(super) struct Figure<'a> {
    pub(super) slice: &'a Slice,
    pub(super) title: String,
}

impl crate::report::plot::Drawing for Figure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        self.draw_inner(root).map_err(|e| e.to_string())
    }
}

impl Figure<'_> {
    fn draw_inner<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Drawn<(), DB> {
        let s = self.slice;
        let (kx, _) = display(s.x);
        let (ky, _) = display(s.y);
        let xs: Vec<f64> = s.xs.iter().map(|v| v * kx).collect();
        let ys: Vec<f64> = s.ys.iter().map(|v| v * ky).collect();
        root.fill(&WHITE)?;
        let mut chart = self.chart(root, &xs, &ys)?;
        let mut marks = Marks::default();
        self.draw_feasible(&mut chart, &xs, &ys, &mut marks)?;
        self.draw_finish_times(&mut chart, &xs, &ys, &mut marks)?;
        self.draw_zero_margins(&mut chart, &xs, &ys, &mut marks)?;
        let optimum = (s.best.design.get(s.x) * kx, s.best.design.get(s.y) * ky);
        self.draw_optimum(&mut chart, optimum, &mut marks)?;
        let placed = place_labels(&chart, &marks, optimum);
        draw_labels(&mut chart, &marks.pending, placed)?;
        draw_legend(&mut chart)
    }

    /// The chart over the window (`xs`, `ys` in displayed units), with its title and axes.
    fn chart<'a, DB: DrawingBackend>(
        &self,
        root: &'a DrawingArea<DB, Shift>,
        xs: &[f64],
        ys: &[f64],
    ) -> Drawn<Chart<'a, DB>, DB> {
        let s = self.slice;
        let (x0, x1) = (xs[0], xs[GRID - 1]);
        let (y0, y1) = (ys[0], ys[GRID - 1]);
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
        Ok(chart)
    }

    /// The feasible region: runs of feasible grid points, one rectangle per run and row.
    fn draw_feasible<DB: DrawingBackend>(
        &self,
        chart: &mut Chart<'_, DB>,
        xs: &[f64],
        ys: &[f64],
        marks: &mut Marks,
    ) -> Drawn<(), DB> {
        let s = self.slice;
        let (x0, x1) = (xs[0], xs[GRID - 1]);
        let (y0, y1) = (ys[0], ys[GRID - 1]);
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
                .label(marks.entry("feasible".into()))
                .legend(|(x, y)| {
                    Rectangle::new([(x, y - 6), (x + 22, y + 6)], FEASIBLE_FILL.filled())
                });
        }
        Ok(())
    }

    /// Finish-time contours (grey, their levels labelled) and the optimum's own finish time
    /// (black): the feasible region touches it only at the optimum.
    fn draw_finish_times<DB: DrawingBackend>(
        &self,
        chart: &mut Chart<'_, DB>,
        xs: &[f64],
        ys: &[f64],
        marks: &mut Marks,
    ) -> Drawn<(), DB> {
        let s = self.slice;
        let t = s.field(|e| {
            if e.outcome.status == Status::Ok {
                e.outcome.t_finish_s.unwrap_or(f64::NAN)
            } else {
                f64::NAN
            }
        });
        let mut first = true;
        for level in levels(&t) {
            let segs = contour(xs, ys, &t, level);
            if segs.is_empty() {
                continue;
            }
            let series = chart.draw_series(
                segs.iter()
                    .map(|sg| PathElement::new(sg.to_vec(), CONTOUR.stroke_width(1))),
            )?;
            if first {
                series
                    .label(marks.entry("finish time t_finish (s)".into()))
                    .legend(|(x, y)| {
                        PathElement::new([(x, y), (x + 22, y)], CONTOUR.stroke_width(1))
                    });
                first = false;
            }
            marks.pending.push(Pending {
                text: fmt_t(level),
                size: 13.0,
                bold: false,
                color: RGBColor(110, 110, 110),
                at: label_places(&segs, 0.35),
                offset: (3, 2),
                curve: marks.curves.len(),
                required: false,
            });
            marks.curves.push(segs);
        }
        if let Some(tb) = s.best.outcome.t_finish_s {
            let segs = contour(xs, ys, &t, tb);
            chart
                .draw_series(
                    segs.iter()
                        .map(|sg| PathElement::new(sg.to_vec(), BLACK.stroke_width(2))),
                )?
                .label(marks.entry(format!("t_finish = {} (the optimum's)", fmt_t(tb))))
                .legend(|(x, y)| PathElement::new([(x, y), (x + 22, y)], BLACK.stroke_width(2)));
            marks.curves.push(segs);
        }
        Ok(())
    }

    /// The zero-margin curve of every constraint that changes sign in the window, in its own
    /// colour, its name to be labelled.
    fn draw_zero_margins<DB: DrawingBackend>(
        &self,
        chart: &mut Chart<'_, DB>,
        xs: &[f64],
        ys: &[f64],
        marks: &mut Marks,
    ) -> Drawn<(), DB> {
        let s = self.slice;
        for (k, c) in s.crossing().into_iter().enumerate() {
            let m = s.field(|e| e.margins.get(c));
            let segs = contour(xs, ys, &m, 0.0);
            if segs.is_empty() {
                continue;
            }
            let col = color(c);
            chart
                .draw_series(
                    segs.iter()
                        .map(|sg| PathElement::new(sg.to_vec(), col.stroke_width(3))),
                )?
                .label(marks.entry(format!("{} margin = 0", c.name())))
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 22, y)], col.stroke_width(3)));
            // The curves' names first: they matter more than the contours' levels.
            let pending = &mut marks.pending;
            pending.insert(
                pending.iter().take_while(|p| p.required).count(),
                Pending {
                    text: c.name().to_string(),
                    size: 17.0,
                    bold: true,
                    color: col,
                    at: label_places(&segs, 0.2 + 0.2 * (k % 4) as f64),
                    offset: (6, -20),
                    curve: marks.curves.len(),
                    required: true,
                },
            );
            marks.curves.push(segs);
        }
        Ok(())
    }

    /// The optimum, a black dot at `(bx, by)` (displayed units).
    fn draw_optimum<DB: DrawingBackend>(
        &self,
        chart: &mut Chart<'_, DB>,
        (bx, by): (f64, f64),
        marks: &mut Marks,
    ) -> Drawn<(), DB> {
        let s = self.slice;
        chart
            .draw_series(std::iter::once(Circle::new((bx, by), 7, BLACK.filled())))?
            .label(marks.entry(format!(
                "optimum, t_finish = {:.4} s",
                s.best.outcome.t_finish_s.unwrap_or(f64::NAN)
            )))
            .legend(|(x, y)| Circle::new((x + 11, y), 5, BLACK.filled()));
        Ok(())
    }
}

/// Where the labels go on `chart` ([`place`] in its pixels), the optimum at `optimum`.
fn place_labels<DB: DrawingBackend>(
    chart: &Chart<'_, DB>,
    marks: &Marks,
    optimum: (f64, f64),
) -> Vec<(usize, Spot)> {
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
    place(marks, area, px(optimum), px)
}

/// Draws the labels that found a place.
fn draw_labels<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    pending: &[Pending],
    placed: Vec<(usize, Spot)>,
) -> Drawn<(), DB> {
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
    Ok(())
}

/// The legend, upper right.
fn draw_legend<'a, DB: DrawingBackend + 'a>(chart: &mut Chart<'a, DB>) -> Drawn<(), DB> {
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
