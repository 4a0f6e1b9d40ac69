"""ANDES' side of ``cargo xtask bench-compare --peer andes --system ieee14-full``.

    python bench_ieee14_full.py DFL_REFERENCE_CSV [--repeat N] [--steps H1,H2,...] [--no-stock]

Runs the scenario ``ieee14_bus4_cleared`` of ``reference_full.py`` (the full IEEE 14:
GENROU machines with the DYR's exciters, governors and stabilizers, constant-impedance
loads; a three-phase fault at bus 4 from 1.0 s with ANDES' default fault impedance,
cleared at 1.1 s with no branch opened, to 10 s) on the shipped
``runtime/cases/reference/ieee14.raw`` + ``ieee14.dyr`` (the bytes of
``runtime/cases/ieee14/``), each set-up timed over ``--repeat`` runs (median of
``TDS.run()`` alone: loading the case, set-up, the load flow and ``TDS.init()`` are outside
the timing):

- ``fixed h``: the committed reference's settings (``reference_full.simulate``: implicit
  trapezoid at the fixed step h, Newton tolerance 1e-10 with the Jacobian refreshed every
  iteration, the network re-solved after each event) at each step of ``--steps``;
- ``stock`` (unless ``--no-stock``): ANDES' default TDS settings (its default step, step
  control and event handling), only the load model, the end time and the disabled DYR
  toggles set as above; what a user gets from ``andes run --routine tds``.

Each run's accuracy is its largest deviation, over the 0.01 s grid and the five machines,
of the rotor angle to the centre of inertia (deg) from two tight references:

- ``max_err_deg``: ANDES' finest step, the committed 1.25 ms reference trajectory
  ``runtime/cases/reference/andes/full/ieee14_bus4_cleared.csv`` (same settings);
- ``max_err_vs_dfl_deg``: ``DFL_REFERENCE_CSV``, dfl's trajectory of the same scenario at
  a tight tolerance (columns ``t, delta_1_deg, ...``, machines in RAW order), taken to the
  centre of inertia with ANDES' inertias ``GENROU.M``.

Prints one JSON object.
"""

from __future__ import annotations

import argparse
import csv
import json
import platform
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import reference_full as rf  # noqa: E402  (this folder; sets the BLAS threads, imports andes)

CASES = rf.DEFAULT_CASES
SCENARIO = rf.TIMED_SCENARIO  # ieee14_bus4_cleared
ANDES_REFERENCE = rf.DEFAULT_OUT / f"{SCENARIO}.csv"
ANDES_REFERENCE_STEP_S = rf.STEPS_S["ieee14"][0]


def grid_key(t: float) -> int:
    return round(t * 1e6)


def on_grid(t: float) -> bool:
    """A point of the 0.01 s output grid (the reference CSVs also hold event neighbours)."""
    k = t / rf.OUTPUT_STEP_S
    return abs(k - round(k)) < 1e-6


def read_andes_reference(path: Path, buses: list[int]) -> dict[int, list[float]]:
    with path.open() as f:
        rows = list(csv.DictReader(f))
    return {
        grid_key(float(row["t"])): [float(row[f"delta_coi_{b}"]) for b in buses]
        for row in rows
        if on_grid(float(row["t"]))
    }


def read_dfl_reference(path: Path, m: list[float]) -> dict[int, list[float]]:
    """dfl's angles (deg), taken to the centre of inertia with the weights m."""
    with path.open() as f:
        rows = list(csv.DictReader(f))
    out = {}
    for row in rows:
        d = [float(row[f"delta_{k + 1}_deg"]) for k in range(len(m))]
        coi = sum(a * w for a, w in zip(d, m, strict=True)) / sum(m)
        out[grid_key(float(row["t"]))] = [a - coi for a in d]
    return out


def deviation(t: Any, delta_coi_deg: Any, ref: dict[int, list[float]]) -> float:
    """Largest |delta_coi - reference| over the reference's grid (every point matched)."""
    worst, matched = 0.0, 0
    for k, tk in enumerate(t):
        row = ref.get(grid_key(float(tk)))
        if row is None:
            continue
        matched += 1
        worst = max(
            worst, max(abs(float(a) - b) for a, b in zip(delta_coi_deg[k], row, strict=True))
        )
    rf.check(matched == len(ref), f"reference grid: {matched} of {len(ref)} points matched")
    return worst


def to_coi_deg(delta_rad: Any, m: Any) -> Any:
    import numpy as np

    d = np.degrees(np.asarray(delta_rad))
    return d - (d @ np.asarray(m) / float(np.sum(m)))[:, None]


def stock_run(sc: rf.Scenario, order: list[int]) -> tuple[float, Any, Any, int, dict[str, Any]]:
    """ANDES with its default TDS configuration; returns (TDS.run wall s, grid, delta on the
    grid (rad, RAW order), steps, the TDS settings used)."""
    import numpy as np

    ss, _ = rf.load_system(CASES, sc.system, sc)
    for k in ("p2p", "p2i", "q2q", "q2i"):
        setattr(ss.PQ.config, k, 0.0)
    ss.PQ.config.p2z = 1.0
    ss.PQ.config.q2z = 1.0
    ss.TDS.config.tf = sc.t_end
    ss.TDS.config.criteria = 0
    ss.TDS.config.no_tqdm = 1
    rf.check(bool(ss.PFlow.run()), f"{sc.name}: load flow did not converge")
    ss.TDS.init()
    rf.check(bool(ss.TDS.initialized), f"{sc.name} (stock): TDS initialization failed")
    t0 = time.perf_counter()
    ok = ss.TDS.run()
    wall = time.perf_counter() - t0
    rf.check(bool(ok), f"{sc.name} (stock): ANDES TDS failed: {ss.TDS.err_msg}")
    rf.check(abs(float(ss.dae.t) - sc.t_end) < 1e-9, f"{sc.name} (stock): stopped at {ss.dae.t}")
    ts_t = np.asarray(ss.dae.ts.t)
    ts_x = np.asarray(ss.dae.ts.x)
    d_addr = np.asarray(ss.GENROU.delta.a)[order]
    grid = np.round(np.arange(0.0, sc.t_end + rf.OUTPUT_STEP_S / 2, rf.OUTPUT_STEP_S), 10)
    # Linear interpolation between ANDES' own step points (its steps are not on the grid).
    delta = np.column_stack([np.interp(grid, ts_t, ts_x[:, a]) for a in d_addr])
    cfg = ss.TDS.config
    settings = {
        k: getattr(cfg, k)
        for k in ("method", "tstep", "fixt", "shrinkt", "tol", "max_iter", "honest")
    }
    return wall, grid, delta, len(ts_t) - 1, settings


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dfl_reference_csv", type=Path)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--steps", default="0.005")
    ap.add_argument("--no-stock", action="store_true")
    a = ap.parse_args()
    rf.andes.config_logger(stream_level=50, file=False, log_path=str(rf.HERE))
    sc = next(s for s in rf.SCENARIOS if s.name == SCENARIO)
    raw = rf.read_raw_full(CASES / rf.SYSTEMS[sc.system][0])
    ss, _ = rf.load_system(CASES, sc.system)
    order = rf.machine_order(ss, raw)
    m = [float(ss.GENROU.M.v[j]) for j in order]
    buses = [g.bus for g in raw.generators]
    ref_andes = read_andes_reference(ANDES_REFERENCE, buses)
    ref_dfl = read_dfl_reference(a.dfl_reference_csv, m)
    # dfl's tight run against ANDES' finest step: how far the two models agree.
    common = sorted(set(ref_andes) & set(ref_dfl))
    rf.check(len(common) == len(ref_andes), "dfl reference: not on the 0.01 s grid to 10 s")
    model_diff = max(
        abs(x - y) for k in common for x, y in zip(ref_dfl[k], ref_andes[k], strict=True)
    )
    results = []
    for h in [float(x) for x in a.steps.split(",") if x]:
        walls, inits, run = [], [], None
        for _ in range(a.repeat):
            run = rf.simulate(CASES, sc, h, raw)
            walls.append(run.wall_s)
            inits.append(run.init_s)
        assert run is not None
        coi = to_coi_deg(run.q["delta"], m)
        results.append(
            {
                "setup": "fixed",
                "step_s": h,
                "settings": {
                    "method": "trapezoid",
                    "tstep": h,
                    "fixt": 1,
                    "tol": rf.NEWTON_TOL,
                    "honest": 1,
                },
                "median_s": statistics.median(walls),
                "walls_s": walls,
                "tds_init_median_s": statistics.median(inits),
                "steps": run.n_steps,
                "max_err_deg": deviation(run.t, coi, ref_andes),
                "max_err_vs_dfl_deg": deviation(run.t, coi, ref_dfl),
            }
        )
    if not a.no_stock:
        walls, last = [], None
        for _ in range(a.repeat):
            last = stock_run(sc, order)
            walls.append(last[0])
        assert last is not None
        _, grid, delta, steps, settings = last
        coi = to_coi_deg(delta, m)
        results.append(
            {
                "setup": "stock",
                "settings": settings,
                "median_s": statistics.median(walls),
                "walls_s": walls,
                "steps": steps,
                "max_err_deg": deviation(grid, coi, ref_andes),
                "max_err_vs_dfl_deg": deviation(grid, coi, ref_dfl),
            }
        )
    import numpy

    out = {
        "scenario": sc.name,
        "description": sc.description,
        "andes_reference": {
            "csv": str(ANDES_REFERENCE.relative_to(rf.REPO)),
            "step_s": ANDES_REFERENCE_STEP_S,
        },
        "dfl_reference_vs_andes_reference_deg": model_diff,
        "versions": {
            "andes": rf.andes.__version__,
            "python": platform.python_version(),
            "numpy": numpy.__version__,
        },
        "results": results,
    }
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except rf.CheckFailed as e:
        print(f"check failed: {e}", file=sys.stderr)
        sys.exit(1)
