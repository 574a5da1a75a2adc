//! The race on one figure, like the handout's Figure 7: position x(t) on the left axis and
//! speed v(t) on the right axis, with dashed markers for the finish line (x = finish line),
//! the end of the track (x = track end) and the end of thrust (t = t_thrust_end), a dot where
//! the train crosses the finish line, and a legend.
//!
//! Every figure is drawn once, as SVG; the PNG is that SVG rasterised by resvg
//! ([`svg_to_png`]), anti-aliased, so the two files are the same picture. Text uses the
//! embedded DejaVu Sans font: registered as `sans-serif` for plotters' text layout and loaded
//! into resvg's font database as its `sans-serif` family, so no system fonts or fontconfig are
//! needed and the PNG's text has the metrics the layout assumed.

use std::ops::Range;
use std::path::Path;
use std::sync::{Arc, Once, OnceLock};

use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::FontStyle;

use crate::error::{Error, Result};
use crate::model::Params;
use crate::sim::{Evaluation, Trajectory};

/// Figure size in pixels (width, height).
pub const FIGURE_SIZE: (u32, u32) = (1000, 600);

pub(crate) const FONT: &str = "sans-serif";
/// Most points drawn per curve: a segment every few pixels is smooth for these curves.
const MAX_POINTS: usize = 250;
/// Plotters works in whole pixels, so the figure is drawn on a canvas `SCALE` times
/// [`FIGURE_SIZE`] (every length below is multiplied by it) and the SVG's `viewBox` maps it
/// back onto [`FIGURE_SIZE`]: curve points land on a quarter-pixel grid instead of whole
/// pixels, so the anti-aliased lines are smooth rather than stepped.
const SCALE: i32 = 4;

/// A length in figure pixels on the drawing canvas.
const fn px(n: i32) -> i32 {
    n * SCALE
}

/// A stroke of `n` figure pixels.
fn stroke(c: RGBColor, n: u32) -> ShapeStyle {
    c.stroke_width(n * SCALE as u32)
}
const X_COLOR: RGBColor = RGBColor(31, 119, 180);
const V_COLOR: RGBColor = RGBColor(214, 39, 40);
const FINISH_COLOR: RGBColor = RGBColor(44, 160, 44);
const TRACK_END_COLOR: RGBColor = RGBColor(90, 90, 90);
const THRUST_COLOR: RGBColor = RGBColor(255, 127, 14);

/// Registers the embedded DejaVu Sans as `sans-serif` (once per process).
pub(crate) fn register_fonts() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The embedded font always parses; if it did not, text would be missing, not wrong.
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular());
        let _ = plotters::style::register_font(FONT, FontStyle::Bold, dejavu::sans::bold());
    });
}

/// Writes the x(t)/v(t) figure of a recorded run to `png` and `svg`, both
/// [`FIGURE_SIZE`]. Each file is drawn under a temporary name in its directory and renamed
/// into place, so a failed plot leaves no partial file. The directories must exist.
pub fn plot_trajectory(
    traj: &Trajectory,
    eval: &Evaluation,
    params: &Params,
    title: &str,
    png: &Path,
    svg: &Path,
) -> Result<()> {
    let fig = Figure::new(traj, eval, params, title);
    write_figure(&fig, png, svg)
}

/// A figure that can draw itself on any plotters backend.
pub(crate) trait Drawing {
    /// The drawing canvas is `SCALE` times [`FIGURE_SIZE`]; the figure's lengths are in canvas
    /// pixels. A figure drawn at 4 puts its curve points on a quarter-pixel grid.
    const SCALE: i32 = 1;
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String>;
}

/// Writes a figure to `svg` (drawn by plotters' SVG backend on its canvas, shown at
/// [`FIGURE_SIZE`]) and to `png` (that SVG rasterised by [`svg_to_png`], so the two are the
/// same picture), each under a temporary name and renamed into place. Every plot of the crate
/// goes through here.
pub(crate) fn write_figure<F: Drawing>(fig: &F, png: &Path, svg: &Path) -> Result<()> {
    register_fonts();
    let scale = F::SCALE as u32;
    let canvas = (FIGURE_SIZE.0 * scale, FIGURE_SIZE.1 * scale);
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, canvas).into_drawing_area();
        fig.draw(&root)
            .and_then(|()| root.present().map_err(|e| e.to_string()))
            .map_err(|msg| plot_error(svg, msg))?;
    }
    // The canvas keeps its coordinates (the viewBox); the document has the figure's size.
    let drawn = format!("<svg width=\"{}\" height=\"{}\" ", canvas.0, canvas.1);
    let shown = format!(
        "<svg width=\"{}\" height=\"{}\" ",
        FIGURE_SIZE.0, FIGURE_SIZE.1
    );
    if !text.starts_with(&drawn) {
        return Err(plot_error(
            svg,
            "unexpected SVG header from plotters".into(),
        ));
    }
    let text = text.replacen(&drawn, &shown, 1);
    svg_to_png(&text, png)?;
    crate::io::write_atomic(svg, text.as_bytes())
}

/// resvg's font database: the embedded DejaVu Sans (regular and bold) as every generic
/// family, loaded once per process. Nothing is read from the system.
fn font_db() -> Arc<resvg::usvg::fontdb::Database> {
    static DB: OnceLock<Arc<resvg::usvg::fontdb::Database>> = OnceLock::new();
    DB.get_or_init(|| {
        let mut db = resvg::usvg::fontdb::Database::new();
        db.load_font_data(dejavu::sans::regular().to_vec());
        db.load_font_data(dejavu::sans::bold().to_vec());
        let family = "DejaVu Sans";
        db.set_sans_serif_family(family);
        db.set_serif_family(family);
        db.set_monospace_family(family);
        db.set_cursive_family(family);
        db.set_fantasy_family(family);
        Arc::new(db)
    })
    .clone()
}

/// Rasterises an SVG document (as drawn by plotters' SVG backend, or any SVG) to the PNG file
/// `png`, at the document's own size in pixels, anti-aliased, with text in the embedded DejaVu
/// Sans. Every plot's PNG comes from here, so a PNG is always the picture of its SVG. The file
/// is written under a temporary name and renamed, so a failure leaves no partial file; the
/// directory must exist.
pub fn svg_to_png(svg: &str, png: &Path) -> Result<()> {
    use resvg::{tiny_skia, usvg};
    let options = usvg::Options {
        font_family: "DejaVu Sans".into(),
        fontdb: font_db(),
        ..usvg::Options::default()
    };
    let tree = usvg::Tree::from_str(svg, &options)
        .map_err(|e| plot_error(png, format!("the SVG does not parse: {e}")))?;
    let size = tree.size().to_int_size();
    let mut pixmap = tiny_skia::Pixmap::new(size.width(), size.height()).ok_or_else(|| {
        plot_error(
            png,
            format!("the SVG's size {}x{} is empty", size.width(), size.height()),
        )
    })?;
    resvg::render(&tree, tiny_skia::Transform::default(), &mut pixmap.as_mut());
    let bytes = pixmap
        .encode_png()
        .map_err(|e| plot_error(png, format!("cannot encode the PNG: {e}")))?;
    crate::io::write_atomic(png, &bytes)
}

pub(crate) fn plot_error(path: &Path, msg: String) -> Error {
    Error::io(
        path,
        std::io::Error::other(format!("cannot draw the plot: {msg}")),
    )
}

/// Everything the figure shows, with its axis ranges worked out once for both backends.
struct Figure<'a> {
    traj: &'a Trajectory,
    title: &'a str,
    t_range: Range<f64>,
    x_range: Range<f64>,
    v_range: Range<f64>,
    finish_m: f64,
    track_end_m: f64,
    t_thrust_end_s: Option<f64>,
    t_finish_s: Option<f64>,
}

/// Largest finite value of a series (or `None`).
fn finite_max(v: &[f64]) -> Option<f64> {
    v.iter().copied().filter(|x| x.is_finite()).reduce(f64::max)
}

fn finite_min(v: &[f64]) -> Option<f64> {
    v.iter().copied().filter(|x| x.is_finite()).reduce(f64::min)
}

impl<'a> Figure<'a> {
    fn new(traj: &'a Trajectory, eval: &Evaluation, params: &Params, title: &'a str) -> Self {
        // A run that never moves has one point at t = 0: show a unit box rather than a sliver.
        let t_end = finite_max(&traj.t_s).filter(|t| *t > 0.0).unwrap_or(1.0);
        let x_hi = finite_max(&traj.x_m)
            .unwrap_or(0.0)
            .max(params.track_end_m)
            .max(params.finish_line_m);
        let x_lo = finite_min(&traj.x_m).unwrap_or(0.0).min(0.0);
        let v_hi = finite_max(&traj.v_m_s)
            .unwrap_or(0.0)
            .max(eval.outcome.v_max_m_s);
        let v_hi = if v_hi > 0.0 { v_hi } else { 1.0 };
        let v_lo = finite_min(&traj.v_m_s).unwrap_or(0.0).min(0.0);
        let t_finish_s = eval.outcome.t_finish_s.filter(|t| t.is_finite());
        Figure {
            traj,
            title,
            t_range: 0.0..t_end * 1.03,
            x_range: x_lo..x_hi * 1.08,
            // Head room above the speed peak keeps it clear of the title and the markers.
            v_range: v_lo..v_hi * 1.25,
            finish_m: params.finish_line_m,
            track_end_m: params.track_end_m,
            t_thrust_end_s: eval.outcome.t_thrust_end_s.filter(|t| t.is_finite()),
            t_finish_s,
        }
    }

    /// The finite points of one series, thinned to about [`MAX_POINTS`] (thick lines drawn
    /// from thousands of sub-pixel segments look ragged), always keeping the first and last
    /// points and the end of thrust, where v has its kink.
    fn points<'b>(&'b self, y: &'b [f64]) -> impl Iterator<Item = (f64, f64)> + Clone + 'b {
        let n = self.traj.t_s.len().min(y.len());
        let every = n.div_ceil(MAX_POINTS).max(1);
        let kink = self.t_thrust_end_s;
        self.traj
            .t_s
            .iter()
            .zip(y)
            .enumerate()
            .filter(move |(i, (&t, _))| {
                i % every == 0 || i + 1 == n || kink.is_some_and(|k| (t - k).abs() <= 1e-12)
            })
            .map(|(_, (&t, &y))| (t, y))
            .filter(|(t, y)| t.is_finite() && y.is_finite())
    }

    /// The legend corner that hides the fewest curve points (ties go to the middle right,
    /// which is empty for a typical race: x is high and v low late in the run).
    fn legend_position(&self) -> SeriesLabelPosition {
        let entries =
            4 + usize::from(self.t_thrust_end_s.is_some()) + usize::from(self.t_finish_s.is_some());
        let (w, h) = (0.36, 0.045 * entries as f64 + 0.04);
        let (l, r) = (0.02, 0.98 - w);
        let candidates = [
            (SeriesLabelPosition::MiddleRight, r, 0.5 - h / 2.0),
            (SeriesLabelPosition::LowerRight, r, 0.02),
            (SeriesLabelPosition::UpperLeft, l, 0.98 - h),
            (SeriesLabelPosition::UpperRight, r, 0.98 - h),
            (SeriesLabelPosition::MiddleLeft, l, 0.5 - h / 2.0),
            (SeriesLabelPosition::LowerLeft, l, 0.02),
        ];
        let unit = |v: f64, r: &Range<f64>| (v - r.start) / (r.end - r.start);
        let mut pts: Vec<(f64, f64)> = Vec::new();
        for (series, range) in [
            (&self.traj.x_m, &self.x_range),
            (&self.traj.v_m_s, &self.v_range),
        ] {
            pts.extend(
                self.points(series)
                    .map(|(t, y)| (unit(t, &self.t_range), unit(y, range))),
            );
        }
        candidates
            .into_iter()
            .map(|(pos, u0, y0)| {
                let hidden = pts
                    .iter()
                    .filter(|(u, y)| *u >= u0 && *u <= u0 + w && *y >= y0 && *y <= y0 + h)
                    .count();
                (hidden, pos)
            })
            .min_by_key(|(hidden, _)| *hidden)
            .map_or(SeriesLabelPosition::MiddleRight, |(_, pos)| pos)
    }

    fn draw_inner<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
    ) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(root)
            .caption(
                self.title,
                (FONT, px(24)).into_font().style(FontStyle::Bold),
            )
            .margin(px(16))
            .x_label_area_size(px(52))
            .y_label_area_size(px(68))
            .right_y_label_area_size(px(68))
            .build_cartesian_2d(self.t_range.clone(), self.x_range.clone())?
            .set_secondary_coord(self.t_range.clone(), self.v_range.clone());

        let label_font = (FONT, px(19)).into_font();
        let tick_font = (FONT, px(15)).into_font();
        chart
            .configure_mesh()
            .x_desc("time t (s)")
            .y_desc("position x (m)")
            .axis_desc_style(label_font.clone())
            .label_style(tick_font.clone())
            .y_label_style(tick_font.clone().color(&X_COLOR))
            .axis_style(stroke(BLACK, 1))
            .set_all_tick_mark_size(px(5))
            .light_line_style(stroke(RGBColor(244, 244, 244), 1))
            .bold_line_style(stroke(RGBColor(215, 215, 215), 1))
            .x_labels(12)
            .y_labels(10)
            .draw()?;
        chart
            .configure_secondary_axes()
            .y_desc("speed v (m/s)")
            .axis_desc_style(label_font)
            .label_style(tick_font.color(&V_COLOR))
            .axis_style(stroke(BLACK, 1))
            .set_all_tick_mark_size(px(5))
            .y_labels(10)
            .draw()?;

        let (t0, t1) = (self.t_range.start, self.t_range.end);
        chart
            .draw_series(DashedLineSeries::new(
                [(t0, self.finish_m), (t1, self.finish_m)],
                px(10),
                px(6),
                dashed_scaled(FINISH_COLOR),
            ))?
            .label(format!("finish line, x = {} m", trim(self.finish_m)))
            .legend(|(x, y)| dash_glyph_scaled(x, y, FINISH_COLOR));
        chart
            .draw_series(DashedLineSeries::new(
                [(t0, self.track_end_m), (t1, self.track_end_m)],
                px(10),
                px(6),
                dashed_scaled(TRACK_END_COLOR),
            ))?
            .label(format!("end of track, x = {} m", trim(self.track_end_m)))
            .legend(|(x, y)| dash_glyph_scaled(x, y, TRACK_END_COLOR));
        if let Some(te) = self.t_thrust_end_s {
            chart
                .draw_series(DashedLineSeries::new(
                    [(te, self.x_range.start), (te, self.x_range.end)],
                    px(10),
                    px(6),
                    dashed_scaled(THRUST_COLOR),
                ))?
                .label(format!("end of thrust, t = {te:.3} s"))
                .legend(|(x, y)| dash_glyph_scaled(x, y, THRUST_COLOR));
        }

        chart
            .draw_series(LineSeries::new(
                self.points(&self.traj.x_m),
                stroke(X_COLOR, 3),
            ))?
            .label("position x(t), left axis")
            .legend(|(x, y)| PathElement::new([(x, y), (x + px(24), y)], stroke(X_COLOR, 3)));
        chart
            .draw_secondary_series(LineSeries::new(
                self.points(&self.traj.v_m_s),
                stroke(V_COLOR, 3),
            ))?
            .label("speed v(t), right axis")
            .legend(|(x, y)| PathElement::new([(x, y), (x + px(24), y)], stroke(V_COLOR, 3)));

        if let Some(tf) = self.t_finish_s {
            chart
                .draw_series(std::iter::once(Circle::new(
                    (tf, self.finish_m),
                    px(6),
                    FINISH_COLOR.filled(),
                )))?
                .label(format!("crosses the finish at t = {tf:.3} s"))
                .legend(|(x, y)| Circle::new((x + px(12), y), px(5), FINISH_COLOR.filled()));
        }

        chart
            .configure_series_labels()
            .position(self.legend_position())
            .margin(px(14))
            .legend_area_size(px(34))
            .label_font((FONT, px(16)).into_font())
            .background_style(WHITE.mix(0.9))
            .border_style(stroke(RGBColor(160, 160, 160), 1))
            .draw()?;
        Ok(())
    }
}

impl Drawing for Figure<'_> {
    const SCALE: i32 = SCALE;
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        self.draw_inner(root).map_err(|e| e.to_string())
    }
}

/// A short dashed line for a marker's legend entry.
fn dash_glyph_scaled(
    x: i32,
    y: i32,
    c: RGBColor,
) -> DashedPathElement<std::array::IntoIter<(i32, i32), 2>, i32> {
    DashedPathElement::new([(x, y), (x + px(26), y)], px(7), px(4), dashed_scaled(c))
}

/// A short dashed line for a marker's legend entry, on a figure drawn at scale 1.
pub(crate) fn dash_glyph(
    x: i32,
    y: i32,
    c: RGBColor,
) -> DashedPathElement<std::array::IntoIter<(i32, i32), 2>, i32> {
    DashedPathElement::new([(x, y), (x + 26, y)], 7, 4, dashed(c))
}

/// The style of a marker line on a figure drawn at [`SCALE`].
fn dashed_scaled(c: RGBColor) -> ShapeStyle {
    stroke(c, 2)
}

/// The style of a marker line on a figure drawn at scale 1.
pub(crate) fn dashed(c: RGBColor) -> ShapeStyle {
    c.stroke_width(2)
}

/// A number for a legend label: up to 4 significant digits, no trailing zeros.
fn trim(v: f64) -> String {
    crate::view::fmt_sig(v, 4)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{record, Design, SimOptions};

    #[test]
    fn the_png_is_the_svg_rasterised_at_the_figure_size_with_sub_pixel_curves() {
        let p = Params::default();
        let (e, traj) = record(&p, &Design::TABLE4, &SimOptions::default());
        let dir = tempfile::tempdir().unwrap();
        let (png, svg) = (dir.path().join("t.png"), dir.path().join("t.svg"));
        plot_trajectory(&traj, &e, &p, "Table 4", &png, &svg).unwrap();

        let bytes = std::fs::read(&png).unwrap();
        let pixmap = resvg::tiny_skia::Pixmap::decode_png(&bytes).unwrap();
        assert_eq!((pixmap.width(), pixmap.height()), FIGURE_SIZE);
        // Rasterising the SVG file again gives the same PNG, byte for byte.
        let text = std::fs::read_to_string(&svg).unwrap();
        let again = dir.path().join("again.png");
        svg_to_png(&text, &again).unwrap();
        assert_eq!(std::fs::read(&again).unwrap(), bytes);

        // The x(t) curve's points sit between whole figure pixels (a stepped line would not).
        let line = text
            .lines()
            .find(|l| l.starts_with("<polyline") && l.contains("stroke=\"#1F77B4\""))
            .expect("the x(t) polyline");
        let points = line.split("points=\"").nth(1).unwrap();
        let coords: Vec<f64> = points
            .split(['"', ' ', ','])
            .map_while(|c| c.parse().ok())
            .collect();
        assert!(coords.len() > 100, "{} coordinates", coords.len());
        let fractional = coords.iter().filter(|c| *c % SCALE as f64 != 0.0).count();
        assert!(
            fractional > coords.len() / 2,
            "{fractional} of {} coordinates between whole pixels",
            coords.len()
        );
        // Anti-aliased: the curve's edges blend into the white background.
        let blended = pixmap
            .pixels()
            .iter()
            .filter(|c| {
                let (r, g, b) = (c.red(), c.green(), c.blue());
                b > r && b > 180 && r > 31 && r < 250 && (r, g, b) != (31, 119, 180)
            })
            .count();
        assert!(blended > 500, "{blended} blended pixels");
    }

    #[test]
    fn an_svg_that_does_not_parse_is_an_error_naming_the_png_and_writes_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let png = dir.path().join("bad.png");
        let err = svg_to_png("<svg", &png).unwrap_err().to_string();
        assert!(
            err.contains("bad.png") && err.contains("the SVG does not parse"),
            "{err}"
        );
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }
    /// `plot_trajectory` by example.
    #[test]
    fn example_plot_trajectory() {
        use crate::{record, report::plot_trajectory, Design, Params, SimOptions};
        let p = Params::default();
        let (e, traj) = record(&p, &Design::TABLE4, &SimOptions::default());
        let dir = std::env::temp_dir().join(format!("trainsweep-plot-doc-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (png, svg) = (dir.join("t.png"), dir.join("t.svg"));
        plot_trajectory(&traj, &e, &p, "Table 4", &png, &svg).unwrap();
        assert!(std::fs::read(&png).unwrap().starts_with(b"\x89PNG"));
        assert!(std::fs::read_to_string(&svg).unwrap().starts_with("<svg"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// `svg_to_png` by example.
    #[test]
    fn example_svg_to_png() {
        let dir = std::env::temp_dir().join(format!("trainsweep-svg-doc-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let png = dir.join("dot.png");
        let svg = r#"<svg xmlns="http://www.w3.org/2000/svg" width="40" height="20">
          <circle cx="10" cy="10" r="8" fill="red"/>
          <text x="22" y="15" font-family="sans-serif" font-size="12">x</text></svg>"#;
        crate::report::plot::svg_to_png(svg, &png).unwrap();
        let bytes = std::fs::read(&png).unwrap();
        assert!(bytes.starts_with(b"\x89PNG"));
        assert_eq!(&bytes[16..24], &[0, 0, 0, 40, 0, 0, 0, 20]); // width, height
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
