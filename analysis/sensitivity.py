"""Which design variables matter? Sobol sensitivity indices with SALib, evaluated by trainsweep.

    python analysis/sensitivity.py                          # 1,024 base samples, all materials
    python analysis/sensitivity.py --samples 256 --materials pvc copper --out out/sens

1. A Saltelli sample (SALib's `sample.sobol`, first-order and total indices only, so
   N x (D + 2) rows) over the Table 2 box of the six design variables.
2. `trainsweep.evaluate` (the Python package, python/) runs the sample through the engine's
   batch kernel for every material, with one piston placement (`--placement`, default
   `behind`: the placement of the model's optimum), with no file in between: the rows a
   sweep of the same designs would write (`sampler = "table"`), in the sample's order.
3. Per material, SALib's `analyze.sobol` gives the first-order (S1) and total (ST) indices,
   with 95 % bootstrap confidence half-widths, of `t_finish_s`, `x_stop_m`, every constraint
   margin and `feasible` (0 or 1).

`t_finish_s` is undefined for a design that never reaches the finish line. Such a design gets
the slowest finish time of its material in the sample (the output is censored at the slowest
finisher): it is at least that slow, the output stays on the finishers' scale, and its
variance is not swamped by an arbitrary penalty. (The handout's flat 100 s would be 20 times
the spread of real finish times, and its indices would mostly repeat those of "finishes or
not", which `margin_finish_m` and `feasible` already measure.) A material with no finisher in
the sample, or an output that does not vary, has no indices: they are written as null.

Writes:
- `DIR/sensitivity.json`: `{material: {output: {variable: {"S1", "ST", "S1_conf", "ST_conf"}}}}`;
- `DIR/sensitivity.png`: bars of S1 and ST for feasibility and finish time, per material;
- `DIR/run.json`: the settings, the timing and, per material, the variable with the largest
  total index for feasibility and for finish time (also printed as a table).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only, no display

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import trainsweep  # noqa: E402
from SALib.analyze import sobol as sobol_analyze  # noqa: E402
from SALib.sample import sobol as sobol_sample  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent

VARIABLES = list(trainsweep.DESIGN_COLUMNS)
MATERIALS = list(trainsweep.MATERIALS)
MARGINS = [
    "margin_height_m",
    "margin_width_m",
    "margin_length_m",
    "margin_gear_m",
    "margin_wheel_slip_n",
    "margin_finish_m",
    "margin_track_end_m",
    "margin_bounds",
]
OUTPUTS = ["t_finish_s", "x_stop_m", *MARGINS, "feasible"]


def problem(model: str | None = None) -> dict:
    """The SALib problem: the six variables over the model's box (Table 2 by default), read
    from the engine with the model file applied."""
    bounds = trainsweep.params(model)["bounds"]
    return {
        "num_vars": len(VARIABLES),
        "names": VARIABLES,
        "bounds": [list(bounds[v]) for v in VARIABLES],
    }


def saltelli(prob: dict, n: int, seed: int) -> np.ndarray:
    """The Saltelli sample of `n` base samples (first and total order): n (D + 2) rows."""
    return sobol_sample.sample(prob, n, calc_second_order=False, seed=seed)


def indices(prob: dict, y: np.ndarray, seed: int) -> dict | None:
    """S1, ST and their confidence half-widths per variable, or None when `y` is constant."""
    y = np.asarray(y, dtype=float)
    if not np.all(np.isfinite(y)) or np.ptp(y) == 0.0:
        return None
    # SALib seeds its bootstrap only for a seed that is truthy (`if seed:`) and otherwise draws
    # from NumPy's global generator, so seed that too: every seed, 0 included, reproduces.
    np.random.seed(seed)
    si = sobol_analyze.analyze(prob, y, calc_second_order=False, seed=seed)
    return {
        name: {
            "S1": float(si["S1"][i]),
            "ST": float(si["ST"][i]),
            "S1_conf": float(si["S1_conf"][i]),
            "ST_conf": float(si["ST_conf"][i]),
        }
        for i, name in enumerate(prob["names"])
    }


def finish_time(t: np.ndarray) -> np.ndarray | None:
    """t_finish_s with non-finishers (NaN) censored at the slowest finisher; None if none."""
    t = np.asarray(t, dtype=float)
    done = np.isfinite(t)
    if not done.any():
        return None
    return np.where(done, t, t[done].max())


def evaluate(x: np.ndarray, materials: list[str], placement: str,
             model: str | None = None) -> dict[str, dict[str, np.ndarray]]:
    """The sample through the engine: per material, each output by row (in the sample's order)."""
    designs = {name: x[:, k] for k, name in enumerate(VARIABLES)}
    res: dict[str, dict[str, np.ndarray]] = {}
    for m in materials:
        t = trainsweep.evaluate(designs, material=m, placement=placement, model=model)
        res[m] = {c: t.column(c).to_numpy().astype(float) for c in OUTPUTS}
    return res


# Feasibility indices need at least this many feasible (and as many infeasible) designs: with
# fewer, the indicator's whole variance rests on a handful of points and the bootstrap
# intervals span [0, 1], so such a material gets no indices for it (null), as for one that
# has no feasible design at all.
MIN_FEASIBLE = 10


def too_few(y: np.ndarray) -> int | None:
    """The rarer class's count of a 0/1 output when it is above 0 and below MIN_FEASIBLE."""
    k = int(np.sum(np.asarray(y) != 0))
    rare = min(k, len(y) - k)
    return rare if 0 < rare < MIN_FEASIBLE else None


def analyse(prob: dict, outputs: dict[str, np.ndarray], seed: int) -> dict:
    """Indices of every output of one material (None for those without, and for feasibility
    carried by fewer than MIN_FEASIBLE designs)."""
    out = {}
    for name in OUTPUTS:
        y = outputs[name]
        if name == "t_finish_s":
            y = finish_time(y)
        if name == "feasible" and too_few(y) is not None:
            y = None
        out[name] = None if y is None else indices(prob, y, seed)
    return out


def no_indices(out: str, feasible_designs: int) -> str:
    """Why an output has no indices."""
    if out == "feasible" and 0 < feasible_designs < MIN_FEASIBLE:
        s = "" if feasible_designs == 1 else "s"
        return f"{feasible_designs} feasible design{s}: no information"
    return "does not vary"


def top_variable(result: dict | None) -> tuple[str | None, bool]:
    """The variable with the largest total index, and whether it is resolved: its confidence
    interval lies above the runner-up's (else the sample is too small to tell them apart)."""
    if not result:
        return None, False
    ranked = sorted(result, key=lambda v: result[v]["ST"], reverse=True)
    first, second = result[ranked[0]], result[ranked[1]]
    resolved = first["ST"] - first["ST_conf"] > second["ST"] + second["ST_conf"]
    return ranked[0], bool(resolved)


def bar_chart(results: dict, counts: dict, path: Path, n: int, placement: str) -> None:
    """Per material (rows): S1 and ST with their confidence for feasibility and finish time."""
    mats = list(results)
    fig, axes = plt.subplots(
        len(mats), 2, figsize=(11, 1.9 * len(mats) + 1.0), squeeze=False, sharex=True
    )
    xs = np.arange(len(VARIABLES))
    w = 0.38
    for r, m in enumerate(mats):
        for c, (out, label) in enumerate((("feasible", "feasibility"), ("t_finish_s", "finish time"))):
            ax = axes[r][c]
            res = results[m][out]
            ax.set_ylim(0, YMAX)
            ax.grid(axis="y", color="0.9")
            ax.set_axisbelow(True)
            ax.set_title(f"{m}: {label}", fontsize=10, loc="left")
            if c == 0:
                ax.set_ylabel("Sobol index", fontsize=9)
            if res is None:
                ax.text(0.5, 0.5, f"no indices ({no_indices(out, counts[m])})", ha="center",
                        va="center", transform=ax.transAxes, color="0.4")
                continue
            s1 = [max(res[v]["S1"], 0.0) for v in VARIABLES]
            st = [res[v]["ST"] for v in VARIABLES]
            ax.bar(xs - w / 2, s1, w, yerr=[res[v]["S1_conf"] for v in VARIABLES],
                   color="#1f77b4", label="first order S1", capsize=2)
            ax.bar(xs + w / 2, st, w, yerr=[res[v]["ST_conf"] for v in VARIABLES],
                   color="#ff7f0e", label="total ST", capsize=2)
    for ax in axes[-1]:
        ax.set_xticks(xs, [v.removesuffix("_m").removesuffix("_pa") for v in VARIABLES],
                      rotation=25, ha="right")
    axes[0][1].legend(loc="upper right", fontsize=8)
    fig.suptitle(
        f"Sobol indices over the Table 2 box (Saltelli, N = {n}, piston {placement}; "
        f"error bars: 95 % confidence, cut at {YMAX})", fontsize=11)
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    fig.savefig(path, dpi=110)
    plt.close(fig)


# The bar charts' y range: indices lie in [0, 1] in theory; estimates and their intervals
# can pass 1 and are cut there.
YMAX = 1.25


def clean(obj):
    """JSON without NaN: non-finite numbers become null."""
    if isinstance(obj, dict):
        return {k: clean(v) for k, v in obj.items()}
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--samples", type=int, default=1024,
                    help="Saltelli base samples N (a power of two); rows = N x 8 (default 1024)")
    ap.add_argument("--materials", nargs="+", default=MATERIALS, choices=MATERIALS,
                    metavar="MATERIAL", help="materials to analyse (default: all seven)")
    ap.add_argument("--placement", default="behind", choices=["behind", "underneath"],
                    help="piston placement (default: behind)")
    ap.add_argument("--out", type=Path, default=Path("out/sensitivity"),
                    help="output directory (default: out/sensitivity)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the sample and the bootstrap")
    ap.add_argument("--model", default=None,
                    help="model TOML file (docs/model.md): its bounds set the box (default: Table 2)")
    args = ap.parse_args(argv)
    n = args.samples
    if n < 2 or n & (n - 1):
        ap.error(f"--samples {n} must be a power of two of at least 2 (Sobol balance)")
    materials = [m for m in MATERIALS if m in args.materials]
    args.out.mkdir(parents=True, exist_ok=True)

    t0 = time.perf_counter()
    prob = problem(args.model)
    x = saltelli(prob, n, args.seed)
    t1 = time.perf_counter()
    data = evaluate(x, materials, args.placement, args.model)
    t2 = time.perf_counter()
    results = {m: analyse(prob, data[m], args.seed) for m in materials}
    t3 = time.perf_counter()

    (args.out / "sensitivity.json").write_text(json.dumps(clean(results), indent=1) + "\n")
    counts = {m: int(np.sum(data[m]["feasible"])) for m in materials}
    bar_chart(results, counts, args.out / "sensitivity.png", n, args.placement)
    top = {}
    for m in materials:
        top[m] = {"feasible_designs": int(np.sum(data[m]["feasible"]))}
        for out in ("feasible", "t_finish_s"):
            var, resolved = top_variable(results[m][out])
            top[m][out] = var
            top[m][out + "_resolved"] = resolved
    t4 = time.perf_counter()
    run = {
        "samples": n,
        "rows": int(len(x)),
        "materials": materials,
        "placement": args.placement,
        "seed": args.seed,
        "t_finish_s_of_non_finishers": "the slowest finish time of the material in the sample",
        "seconds": {"sample": t1 - t0, "trainsweep": t2 - t1, "indices": t3 - t2,
                    "total": t4 - t0},
        "top_total_index": top,
    }
    (args.out / "run.json").write_text(json.dumps(run, indent=1) + "\n")

    print(f"{len(x)} designs x {len(materials)} materials, piston {args.placement}: "
          f"{t4 - t0:.1f} s (trainsweep {t2 - t1:.1f} s, indices {t3 - t2:.1f} s)")
    print(f"{'material':<18}{'feasible':>9}  {'largest ST, feasibility':<44}"
          f"{'largest ST, finish time':<30}")
    for m in materials:
        def name(out):
            v = top[m][out]
            if v is None:
                return f"- ({no_indices(out, top[m]['feasible_designs'])})"
            r = results[m][out][v]
            flag = "" if top[m][out + "_resolved"] else ", unresolved"
            return f"{v} ({r['ST']:.2f} +- {r['ST_conf']:.2f}{flag})"
        print(f"{m:<18}{top[m]['feasible_designs']:>9}  {name('feasible'):<44}"
              f"{name('t_finish_s'):<30}")
    print(f"wrote {args.out / 'sensitivity.json'}, {args.out / 'sensitivity.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
