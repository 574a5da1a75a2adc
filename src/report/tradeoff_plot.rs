//! The price of robustness on one figure: the robust optimum's worst-case finish time against
//! the gauge error (left panel, psi) and against the C_r error (right panel, %), with the
//! nominal optimum of the same material and placement as a dashed reference line. Where no
//! design survives, the panel's title says from which error on.
//!
//! Drawn through `plot::write_figure`, like every plot of the
//! crate: PNG and SVG, the embedded font, atomic files.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;

use super::plot::{dash_glyph, dashed, write_figure, Drawing, FONT};
use crate::error::Result;
use crate::robust::{TradeOff, TradeOffAxis};

const LINE: RGBColor = RGBColor(31, 119, 180);
const NOMINAL: RGBColor = RGBColor(90, 90, 90);
const NONE: RGBColor = RGBColor(214, 39, 40);

struct TradeOffFigure<'a> {
    tr: &'a TradeOff,
    nominal_t_s: Option<f64>,
    title: &'a str,
}

/// One panel's points `(error, worst t)`, the errors with no robust design, and the largest
/// error.
fn panel(tr: &TradeOff, axis: TradeOffAxis) -> (Vec<(f64, f64)>, Vec<f64>, f64) {
    let scale = match axis {
        TradeOffAxis::Gauge => 1.0,
        TradeOffAxis::RollingResistance => 100.0,
    };
    let mut pts = Vec::new();
    let mut none = Vec::new();
    let mut x_max: f64 = 0.0;
    for p in tr.axis(axis) {
        let x = p.value * scale;
        x_max = x_max.max(x);
        match p.worst_t_finish_s() {
            Some(t) => pts.push((x, t)),
            None => none.push(x),
        }
    }
    (pts, none, x_max)
}

impl TradeOffFigure<'_> {
    fn draw_panel<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        axis: TradeOffAxis,
        y: std::ops::Range<f64>,
        y_mark: f64,
    ) -> std::result::Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        let (pts, none, x_max) = panel(self.tr, axis);
        let (desc, unit) = match axis {
            TradeOffAxis::Gauge => ("gauge error E (psi)", "psi"),
            TradeOffAxis::RollingResistance => ("C_r error (%)", "%"),
        };
        let caption = match none.first() {
            Some(x) => format!("{desc}: no robust design from {x} {unit}"),
            None => desc.to_string(),
        };
        let mut chart = ChartBuilder::on(area)
            .caption(caption, (FONT, 18).into_font())
            .margin(14)
            .x_label_area_size(46)
            .y_label_area_size(70)
            // 5 % of room past the last error, so its marker is not clipped by the frame.
            .build_cartesian_2d(0.0..x_max.max(1e-9) * 1.05, y.clone())?;
        chart
            .configure_mesh()
            .x_desc(desc)
            .y_desc("worst-case t_finish (s)")
            .axis_desc_style((FONT, 17).into_font())
            .label_style((FONT, 14).into_font())
            .light_line_style(RGBColor(244, 244, 244))
            .bold_line_style(RGBColor(215, 215, 215))
            .y_label_formatter(&|v| format!("{v:.3}"))
            .draw()?;
        if let Some(t) = self.nominal_t_s {
            chart
                .draw_series(DashedLineSeries::new(
                    [(0.0, t), (x_max, t)],
                    10,
                    6,
                    dashed(NOMINAL),
                ))?
                .label(format!("nominal optimum of this group {t:.3} s"))
                .legend(|(x, y)| dash_glyph(x, y, NOMINAL));
        }
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), LINE.stroke_width(3)))?
            .label("robust optimum, worst case")
            .legend(|(x, y)| PathElement::new([(x, y), (x + 24, y)], LINE.stroke_width(3)));
        chart.draw_series(
            pts.iter()
                .map(|&(x, t)| Circle::new((x, t), 5, LINE.filled())),
        )?;
        if !none.is_empty() {
            chart
                .draw_series(
                    none.iter()
                        .map(|&x| Cross::new((x, y_mark), 7, NONE.stroke_width(3))),
                )?
                .label("no robust design")
                .legend(|(x, y)| Cross::new((x + 12, y), 6, NONE.stroke_width(3)));
        }
        // Upper left, in the band above the data (see `draw_inner`).
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .margin(10)
            .label_font((FONT, 15).into_font())
            .background_style(WHITE.mix(0.9))
            .border_style(RGBColor(160, 160, 160))
            .draw()?;
        Ok(())
    }

    fn draw_inner<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> std::result::Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        root.fill(&WHITE)?;
        let root = root.titled(self.title, (FONT, 22).into_font().style(FontStyle::Bold))?;
        let ts: Vec<f64> = self
            .tr
            .points
            .iter()
            .filter_map(|p| p.worst_t_finish_s())
            .chain(self.nominal_t_s)
            .collect();
        let lo = ts.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = ts.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let (lo, hi) = if lo.is_finite() && hi.is_finite() {
            let pad = ((hi - lo) * 0.08).max(0.005);
            (lo - pad, hi + pad)
        } else {
            (0.0, 1.0)
        };
        // Room above the data for the legend: the crosses of "no robust design" mark the top
        // of the data (`hi`), the legend sits in the band above it.
        let top = hi + 0.4 * (hi - lo);
        let panels = root.split_evenly((1, 2));
        self.draw_panel(&panels[0], TradeOffAxis::Gauge, lo..top, hi)?;
        self.draw_panel(&panels[1], TradeOffAxis::RollingResistance, lo..top, hi)?;
        Ok(())
    }
}

impl Drawing for TradeOffFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        self.draw_inner(root).map_err(|e| e.to_string())
    }
}

/// Writes the trade-off figure to `png` and `svg`. `nominal_t_s` is the nominal optimum of the
/// same material and placement (a dashed reference line).
pub fn plot_tradeoff(
    tr: &TradeOff,
    nominal_t_s: Option<f64>,
    title: &str,
    png: &Path,
    svg: &Path,
) -> Result<()> {
    write_figure(
        &TradeOffFigure {
            tr,
            nominal_t_s,
            title,
        },
        png,
        svg,
    )
}

#[cfg(test)]
mod tests {
    #[allow(unused_imports)]
    use super::*;

    /// `plot_tradeoff` by example: compiled, not run (it writes files).
    #[allow(dead_code)]
    fn example_plot_tradeoff() {
        fn f(tr: &crate::robust::TradeOff) -> crate::Result<()> {
            use std::path::Path;
            crate::report::plot_tradeoff(
                tr,
                Some(5.445),
                "Trade-off",
                Path::new("t.png"),
                Path::new("t.svg"),
            )
        }
    }
}
