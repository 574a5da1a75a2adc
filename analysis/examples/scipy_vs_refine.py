"""scipy.optimize on the engine, next to trainsweep's own optimiser.

    .venv/bin/python analysis/examples/scipy_vs_refine.py                 # copper, piston behind
    .venv/bin/python analysis/examples/scipy_vs_refine.py --material pvc --placement underneath

The objective is built on `trainsweep.evaluate`: scipy's `differential_evolution` hands a
whole population to it at once (`vectorized=True`), so every generation is one call of the
batch kernel. A design that breaks a rule pays a penalty: each negative margin, in units of
a typical scale (1 cm, 1 N), costs PENALTY_S seconds, and a train that does not reach the
line counts as NO_FINISH_S. Then `trainsweep.sweep` and `trainsweep.refine` find the same
group's optimum their way (a Latin hypercube, then Nelder-Mead on the active constraints).
Both optima are re-evaluated and printed in one table. Expect differential evolution to end
a few hundredths of a second slower: the optimum sits on several constraints and bounds at
once (wheel slip, track end, four box faces for copper), which a penalised objective only
approaches, while refine solves for them.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy.optimize import differential_evolution

import trainsweep

# The model's box (Table 2), in DESIGN_COLUMNS order, from the engine itself.
BOUNDS = [tuple(trainsweep.params()["bounds"][c]) for c in trainsweep.DESIGN_COLUMNS]
# The margins and the size of one unit of violation of each.
SCALES = {
    "margin_height_m": 0.01,
    "margin_width_m": 0.01,
    "margin_length_m": 0.01,
    "margin_gear_m": 0.01,
    "margin_wheel_slip_n": 1.0,
    "margin_finish_m": 0.01,
    "margin_track_end_m": 0.01,
}
PENALTY_S = 1.0
NO_FINISH_S = 20.0


def objective(material: str, placement: str):
    """f(X) for a (6, S) array of S designs: finish time in s plus the penalty."""

    def f(x: np.ndarray) -> np.ndarray:
        x = np.atleast_2d(x.T).T  # one design (6,) or a population (6, S)
        f.designs += x.shape[1]
        designs = dict(zip(trainsweep.DESIGN_COLUMNS, x))
        t = trainsweep.evaluate(designs, material=material, placement=placement, threads=1)
        finish = t.column("t_finish_s").to_numpy()
        cost = np.where(np.isnan(finish), NO_FINISH_S, finish)
        for column, scale in SCALES.items():
            cost += PENALTY_S * np.maximum(0.0, -t.column(column).to_numpy() / scale)
        return cost

    f.designs = 0
    return f


def scipy_optimum(material: str, placement: str, seed: int, maxiter: int):
    f = objective(material, placement)
    start = time.perf_counter()
    r = differential_evolution(
        f, BOUNDS, vectorized=True, updating="deferred", seed=seed, maxiter=maxiter,
        popsize=20, tol=1e-10, polish=False,
    )
    return dict(zip(trainsweep.DESIGN_COLUMNS, r.x)), f.designs, time.perf_counter() - start


def refine_optimum(material: str, placement: str, out: str, samples: int, seed: int):
    start = time.perf_counter()
    spec = {"name": "example", "sampler": "lhs", "samples": samples, "seed": seed,
            "materials": [material], "placements": [placement]}
    trainsweep.sweep(spec, out=out, resume=True)  # a second run reuses the dataset
    (record,) = trainsweep.refine(out, top=10)
    design = {c: record[c] for c in trainsweep.DESIGN_COLUMNS}
    return design, samples + record["kernel_evals"], time.perf_counter() - start


def table(rows: list[tuple[str, dict, int, float]], material: str, placement: str) -> str:
    """Each optimum re-evaluated: its finish time, feasibility and design, in one table."""
    head = ["method", "t_finish_s", "feasible", "evaluations", "seconds",
            *(c.removesuffix("_m").removesuffix("_pa") for c in trainsweep.DESIGN_COLUMNS)]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for name, design, evals, secs in rows:
        e = trainsweep.evaluate({k: [v] for k, v in design.items()},
                                material=material, placement=placement).to_pylist()[0]
        t = "-" if e["t_finish_s"] is None else f"{e['t_finish_s']:.6f}"
        cells = [name, t, str(e["feasible"]), f"{evals:,}", f"{secs:.2f}",
                 *(f"{design[c]:.6g}" for c in trainsweep.DESIGN_COLUMNS)]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--material", default="copper", choices=trainsweep.MATERIALS)
    ap.add_argument("--placement", default="behind", choices=trainsweep.PLACEMENTS)
    ap.add_argument("--maxiter", type=int, default=300, help="differential evolution generations")
    ap.add_argument("--samples", type=int, default=20_000, help="the sweep's LHS samples")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", default="out/example-scipy", help="the sweep's dataset directory")
    args = ap.parse_args(argv)
    de = scipy_optimum(args.material, args.placement, args.seed, args.maxiter)
    ts = refine_optimum(args.material, args.placement, args.out, args.samples, args.seed)
    rows = [("scipy differential_evolution", *de), ("trainsweep sweep + refine", *ts)]
    print(f"{args.material}, piston {args.placement}:\n")
    print(table(rows, args.material, args.placement))
    return {"scipy": de[0], "refine": ts[0]}


if __name__ == "__main__":
    main()
