"""Read a trainsweep dataset with Polars: feasibility per material, the best designs, and a map.

    python analysis/sweep_analysis.py out/smoke
    python analysis/sweep_analysis.py out/default --x p0_gauge_pa --y piston_radius_m \
        --png out/default-map.png --top 15

The dataset is the directory `trainsweep sweep` writes: Parquet files hive-partitioned by
material (`DIR/material=pvc/part-00000.parquet`). The map bins the designs over two design
variables and shows, per bin, the share of feasible designs, the fastest feasible finish time,
and the constraint broken most often (why the designs there fail).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only, no display

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import polars as pl  # noqa: E402

DESIGN_VARIABLES = [
    "tank_length_m",
    "tank_radius_m",
    "p0_gauge_pa",
    "gear_radius_m",
    "stroke_m",
    "piston_radius_m",
]
CONSTRAINTS = [
    "height",
    "width",
    "length",
    "gear",
    "wheel_slip",
    "finish",
    "track_end",
    "bounds",
]


def load(directory: str | Path) -> pl.LazyFrame:
    """The whole dataset, lazily, with `material` from the directory names."""
    return pl.scan_parquet(f"{directory}/**/*.parquet", hive_partitioning=True)


def feasibility_table(lf: pl.LazyFrame, by: tuple[str, ...] = ("material", "placement")) -> pl.DataFrame:
    """Designs, feasible count and rate, and the count breaking each constraint, per group."""
    broken = [pl.col("violations").list.contains(c).sum().alias(c) for c in CONSTRAINTS]
    return (
        lf.group_by(list(by))
        .agg(
            pl.len().alias("designs"),
            pl.col("feasible").sum().alias("feasible"),
            *broken,
        )
        .with_columns((pl.col("feasible") / pl.col("designs")).alias("feasible_rate"))
        .select(*by, "designs", "feasible", "feasible_rate", *CONSTRAINTS)
        .sort(list(by))
        .collect()
    )


def best_designs(lf: pl.LazyFrame, top: int = 10) -> pl.DataFrame:
    """The `top` fastest feasible designs over every material and placement."""
    return (
        lf.filter(pl.col("feasible"))
        .sort(["t_finish_s", "material", "placement", "sample_id"])
        .select("material", "placement", "sample_id", "t_finish_s", *DESIGN_VARIABLES, "x_stop_m", "mass_kg")
        .head(top)
        .collect()
    )


def binned(lf: pl.LazyFrame, x: str, y: str, bins: int) -> tuple[dict[str, np.ndarray], tuple[float, float, float, float]]:
    """Per-bin feasible share, best finish time and most frequent violation over (x, y)."""
    ranges = lf.select(
        pl.col(x).min().alias("x0"), pl.col(x).max().alias("x1"),
        pl.col(y).min().alias("y0"), pl.col(y).max().alias("y1"),
    ).collect().row(0)
    x0, x1, y0, y1 = (float(v) for v in ranges)
    dx = (x1 - x0) or 1.0
    dy = (y1 - y0) or 1.0
    ix = ((pl.col(x) - x0) / dx * bins).floor().clip(0, bins - 1).cast(pl.Int32).alias("ix")
    iy = ((pl.col(y) - y0) / dy * bins).floor().clip(0, bins - 1).cast(pl.Int32).alias("iy")
    counts = [pl.col("violations").list.contains(c).sum().alias(c) for c in CONSTRAINTS]
    cells = (
        lf.with_columns(ix, iy)
        .group_by("ix", "iy")
        .agg(
            pl.len().alias("n"),
            pl.col("feasible").mean().alias("rate"),
            pl.col("t_finish_s").filter(pl.col("feasible")).min().alias("best"),
            *counts,
        )
        .collect()
    )
    rate = np.full((bins, bins), np.nan)
    best = np.full((bins, bins), np.nan)
    why = np.full((bins, bins), np.nan)
    for row in cells.iter_rows(named=True):
        i, j = row["iy"], row["ix"]
        rate[i, j] = row["rate"]
        if row["best"] is not None:
            best[i, j] = row["best"]
        broken = [row[c] for c in CONSTRAINTS]
        if max(broken) > 0:
            why[i, j] = int(np.argmax(broken))
    return {"rate": rate, "best": best, "why": why}, (x0, x1, y0, y1)


# Axis labels of the design variables (the columns are named with their unit as a suffix).
LABELS = {
    "tank_length_m": "tank length L_t (m)",
    "tank_radius_m": "tank outer radius r_o (m)",
    "p0_gauge_pa": "initial gauge pressure P0 (Pa)",
    "gear_radius_m": "pinion radius r_g (m)",
    "stroke_m": "piston stroke L_r (m)",
    "piston_radius_m": "piston radius r_p (m)",
}
UNITS = {"_m": "m", "_pa": "Pa", "_s": "s", "_m_s": "m/s", "_kg": "kg", "_n": "N"}


def label(column: str) -> str:
    """A column as an axis label with its unit."""
    if column in LABELS:
        return LABELS[column]
    for suffix in sorted(UNITS, key=len, reverse=True):
        if column.endswith(suffix):
            return f"{column.removesuffix(suffix).replace('_', ' ')} ({UNITS[suffix]})"
    return column


def draw_map(lf: pl.LazyFrame, x: str, y: str, png: str | Path, bins: int = 40, title: str = "") -> Path:
    """Three panels over (x, y): feasible share, fastest feasible finish, most broken constraint."""
    grids, extent = binned(lf, x, y, bins)
    fig, axes = plt.subplots(1, 3, figsize=(17, 5.2), constrained_layout=True)
    kw = dict(origin="lower", aspect="auto", extent=extent, interpolation="nearest")

    im = axes[0].imshow(grids["rate"] * 100.0, cmap="viridis", vmin=0, **kw)
    fig.colorbar(im, ax=axes[0], label="feasible designs (%)")
    axes[0].set_title("share of feasible designs")

    im = axes[1].imshow(grids["best"], cmap="plasma_r", **kw)
    fig.colorbar(im, ax=axes[1], label="fastest feasible t_finish (s)")
    axes[1].set_title("fastest feasible finish time (blank: none feasible)")

    cmap = plt.get_cmap("tab10", len(CONSTRAINTS))
    im = axes[2].imshow(grids["why"], cmap=cmap, vmin=-0.5, vmax=len(CONSTRAINTS) - 0.5, **kw)
    bar = fig.colorbar(im, ax=axes[2], ticks=range(len(CONSTRAINTS)))
    bar.ax.set_yticklabels(CONSTRAINTS)
    axes[2].set_title("constraint broken most often")

    for ax in axes:
        ax.set_xlabel(label(x))
        ax.set_ylabel(label(y))
    fig.suptitle(title or f"{x} vs {y}")
    png = Path(png)
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=110)
    plt.close(fig)
    return png


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("dataset", help="the dataset directory written by trainsweep sweep")
    ap.add_argument("--x", default="p0_gauge_pa", choices=DESIGN_VARIABLES, help="map x axis")
    ap.add_argument("--y", default="piston_radius_m", choices=DESIGN_VARIABLES, help="map y axis")
    ap.add_argument("--material", help="map only this material (default: all)")
    ap.add_argument("--bins", type=int, default=40, help="bins per axis of the map")
    ap.add_argument("--top", type=int, default=10, help="how many best designs to list")
    ap.add_argument("--png", help="where to draw the map [default: DIR.map.png beside the dataset]")
    args = ap.parse_args(argv)

    directory = Path(args.dataset)
    if not any(directory.glob("material=*/*.parquet")):
        print(f"error: {directory} holds no trainsweep dataset (material=*/part-*.parquet)", file=sys.stderr)
        return 2
    lf = load(directory)

    pl.Config.set_tbl_rows(100)
    pl.Config.set_tbl_cols(20)
    pl.Config.set_tbl_width_chars(200)
    print("feasibility per material:")
    print(feasibility_table(lf, by=("material",)))
    print("\nfeasibility per material and placement:")
    print(feasibility_table(lf))
    print(f"\n{args.top} fastest feasible designs:")
    best = best_designs(lf, args.top)
    print(best if best.height else "(no feasible design)")

    mapped = lf.filter(pl.col("material") == args.material) if args.material else lf
    png = Path(args.png) if args.png else directory.with_name(directory.name + ".map.png")
    title = f"{directory.name}: {args.material or 'all materials'}, both placements"
    draw_map(mapped, args.x, args.y, png, bins=args.bins, title=title)
    print(f"\nmap: {png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
