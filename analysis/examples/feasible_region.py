"""A notebook in a script: sweep, load with Polars, plot the feasible region.

    .venv/bin/python analysis/examples/feasible_region.py            # writes out/example-region/

Each `# %%` cell runs on its own in Jupyter or VS Code. The sweep is a Latin hypercube over
Table 2's box for two materials, every row kept; Polars reads the hive-partitioned Parquet
(`material=.../part-*.parquet`, with `placement` a column), and the plot shows, in the tank radius
and pressure plane, which designs obey every rule, coloured by finish time, with the
fastest one marked.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only, no display

import matplotlib.pyplot as plt  # noqa: E402
import polars as pl  # noqa: E402

import trainsweep  # noqa: E402


def main(argv: list[str] | None = None) -> pl.DataFrame:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--samples", type=int, default=200_000)
    ap.add_argument("--out", type=Path, default=Path("out/example-region"))
    args = ap.parse_args(argv)

    # %% The sweep: 2 materials x 2 placements x samples rows, every row kept.
    spec = {
        "name": "region",
        "sampler": "lhs",
        "samples": args.samples,
        "seed": 7,
        "materials": ["copper", "aluminum_6061"],
        "output": {"keep": "all"},
    }
    summary = trainsweep.sweep(spec, out=args.out / "data", resume=True)
    print(f"{summary['rows']:,} rows in {summary['dir']}")

    # %% Load with Polars: the partition columns come from the directory names.
    rows = pl.scan_parquet(args.out / "data" / "**" / "*.parquet", hive_partitioning=True)
    feasible = rows.filter(pl.col("feasible")).collect()
    fastest = (
        feasible.sort("t_finish_s")
        .group_by("material", "placement", maintain_order=True)
        .first()
        .select("material", "placement", "t_finish_s", "tank_radius_m", "p0_gauge_pa")
    )
    print(fastest)

    # %% Plot the feasible region of each material, piston behind.
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.6), sharey=True, layout="constrained")
    everything = rows.filter(pl.col("placement") == "behind").collect()
    # one colour scale for both panels: the colour bar holds for each
    shown = everything.filter(pl.col("feasible"))["t_finish_s"]
    scale = {"vmin": shown.min(), "vmax": shown.max()} if shown.len() else {}
    for ax, material in zip(axes, spec["materials"]):
        allrows = everything.filter(pl.col("material") == material)
        ok = allrows.filter(pl.col("feasible"))
        ax.scatter(allrows["tank_radius_m"], allrows["p0_gauge_pa"] / 1e3, s=1, c="0.85",
                   rasterized=True, label="breaks a rule")
        dots = ax.scatter(ok["tank_radius_m"], ok["p0_gauge_pa"] / 1e3, s=4,
                          c=ok["t_finish_s"], cmap="viridis_r", label="feasible", **scale)
        best = ok.sort("t_finish_s").head(1)
        if best.height:
            ax.scatter(best["tank_radius_m"], best["p0_gauge_pa"] / 1e3, s=120, marker="*",
                       c="red", edgecolors="black",
                       label=f"fastest, {best['t_finish_s'][0]:.3f} s")
        ax.set_title(f"{material}, piston behind\n{ok.height:,} of {allrows.height:,} designs feasible",
                     fontsize=10)
        ax.set_xlabel("tank radius (m)")
        legend = ax.legend(loc="upper right", fontsize=8)
        for handle in legend.legend_handles:
            handle.set_sizes([40])
    axes[0].set_ylabel("initial gauge pressure (kPa)")
    fig.colorbar(dots, ax=axes, label="finish time (s)")
    path = args.out / "feasible_region.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    print(f"wrote {path}")
    return fastest


if __name__ == "__main__":
    main()
