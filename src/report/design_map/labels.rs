//! Where the labels go: each curve's name and each contour's level beside a point of its curve,
//! where it overlaps neither another label, nor the other curves, the optimum or the legend.

use plotters::style::RGBColor;

/// A label waiting for its place: its text, style and the points it may sit at (in order of
/// preference), with the curve it names (whose own segments it may touch).
pub(super) struct Pending {
    pub(super) text: String,
    /// Font size (px) and weight.
    pub(super) size: f64,
    pub(super) bold: bool,
    pub(super) color: RGBColor,
    /// Points of its curve (data coordinates), the preferred first.
    pub(super) at: Vec<(f64, f64)>,
    /// The preferred offset from the point (px).
    pub(super) offset: (i32, i32),
    /// The index of its curve in [`Marks::curves`].
    pub(super) curve: usize,
    /// A curve's name is drawn even where no free place is found; a contour's level is not.
    pub(super) required: bool,
}

/// What the drawn curves leave for the labels: labels are placed last, where they overlap
/// neither each other, nor the other curves, the optimum or the legend, so every curve's
/// segments are kept for that.
#[derive(Default)]
pub(super) struct Marks {
    /// The labels, the curves' names first (they matter more than the contours' levels).
    pub(super) pending: Vec<Pending>,
    /// Every curve's segments (data coordinates).
    pub(super) curves: Vec<Vec<[(f64, f64); 2]>>,
    /// The legend's entries, for its size: each as it is labelled.
    pub(super) legend: Vec<String>,
}

impl Marks {
    /// Records a legend entry and returns it, for the series' label.
    pub(super) fn entry(&mut self, name: String) -> String {
        self.legend.push(name.clone());
        name
    }
}

/// A point in pixels.
pub(super) type Px = (f64, f64);
/// Where a label goes: a point of its curve (data coordinates) and its offset in pixels.
pub(super) type Spot = ((f64, f64), (i32, i32));

/// Places of labels along a curve: its segments' midpoints by x, tried from `first` outwards.
pub(super) fn label_places(segs: &[[(f64, f64); 2]], first: f64) -> Vec<(f64, f64)> {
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

/// Where the labels go, in pixels (`px` maps data coordinates to pixels; `area` is the plotting
/// area `[x0, y0, x1, y1]`): the label's index in [`Marks::pending`] and its spot, for each
/// label that found one. Taken from the start: the optimum's dot (at `optimum`, pixels) and the
/// legend (upper right, sized from its entries as drawn with a 15 px font).
pub(super) fn place(
    marks: &Marks,
    area: [f64; 4],
    optimum: Px,
    px: impl Fn((f64, f64)) -> Px,
) -> Vec<(usize, Spot)> {
    let (ox, oy) = optimum;
    let legend = &marks.legend;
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
    let lines: Vec<(usize, Px, Px)> = marks
        .curves
        .iter()
        .enumerate()
        .flat_map(|(i, segs)| segs.iter().map(move |sg| (i, sg[0], sg[1])))
        .map(|(i, a, b)| (i, px(a), px(b)))
        .collect();
    let mut placed: Vec<(usize, Spot)> = Vec::new();
    for (n, l) in marks.pending.iter().enumerate() {
        let Some((c, boxed)) = spot(l, area, &taken, &lines, &px) else {
            continue;
        };
        taken.push(boxed);
        placed.push((n, c));
    }
    placed
}

/// The first spot of `l` whose box is inside `area`, overlaps nothing `taken` and crosses no
/// other curve's `lines`; else the first that only overlaps nothing; else, for a required
/// label, its first spot. With the spot's box.
fn spot(
    l: &Pending,
    area: [f64; 4],
    taken: &[[f64; 4]],
    lines: &[(usize, Px, Px)],
    px: &impl Fn((f64, f64)) -> Px,
) -> Option<(Spot, [f64; 4])> {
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
    let inside =
        |b: &[f64; 4]| b[0] >= area[0] && b[1] >= area[1] && b[2] <= area[2] && b[3] <= area[3];
    let free =
        |b: &[f64; 4], taken: &[[f64; 4]]| inside(b) && !taken.iter().any(|t| overlaps(b, t));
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
        .find(|&c| free(&boxed(c), taken) && clear(&boxed(c)))
        .or_else(|| spots().find(|&c| free(&boxed(c), taken)))
        .or_else(|| spots().next().filter(|_| l.required))?;
    Some((spot, boxed(spot)))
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
}
