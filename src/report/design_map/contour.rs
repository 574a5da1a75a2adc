//! Contours by marching squares, and the finish-time levels they are drawn at.

/// Marching squares: the segments where `f` crosses `level` (cells with a NaN corner are
/// skipped; saddles are split by the cell's mean).
pub(super) fn contour(xs: &[f64], ys: &[f64], f: &[f64], level: f64) -> Vec<[(f64, f64); 2]> {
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
pub(super) fn levels(t: &[f64]) -> Vec<f64> {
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

#[cfg(test)]
mod tests {
    use super::*;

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
}
