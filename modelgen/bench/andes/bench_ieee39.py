"""ANDES' side of ``cargo xtask bench-compare --peer andes`` (``--system ieee39``).

    python bench_ieee39.py REFERENCE_CSV [--scenario NAME] [--repeat N] [--steps H1,H2,...]

Runs one scenario of ``reference.py`` (default ``ieee39_bus4_zf_cleared``: IEEE 39, all
machines classical, a fault through j0.02 p.u. at bus 4 from 1.0 s, cleared at 1.12 s with
no branch opened, to 6.0 s, i.e. 5 s after the fault; a bolted fault's x_f = 1e-7 makes
ANDES' stock settings fail) with ANDES in two set-ups, each timed over
``--repeat`` runs (median of ``TDS.run()`` alone: case loading, set-up and the load flow are
outside the timing):

- ``stock``: ANDES' default TDS settings (its default step, step control and event
  handling), only the load model (constant impedance, as every run here) and the end time
  set; what a user gets from ``andes run --routine tds``.
- ``fixed h``: the committed reference's settings (``reference.simulate``: implicit
  trapezoid at the fixed step h, Newton tolerance 1e-10, the network re-solved after every
  event) at each step of ``--steps``.

Each run's accuracy is its largest deviation, over the 0.01 s grid and the machines, of the
rotor angle to the centre of inertia from ``REFERENCE_CSV``: dfl's trajectory of the same
scenario at a tight tolerance (columns ``t, delta_1_deg, ...``, machines in RAW order,
angles relative to the centre of inertia). Prints one JSON object.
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

import reference as r  # noqa: E402  (this folder; imports andes)

CASES = r.REPO / "runtime" / "cases"


def read_reference(path: Path, n: int) -> dict[int, list[float]]:
    with path.open() as f:
        rows = list(csv.DictReader(f))
    return {
        round(float(row["t"]) * 1e6): [float(row[f"delta_{k + 1}_deg"]) for k in range(n)]
        for row in rows
    }


def deviation(t: Any, delta_rad: Any, m_sys: Any, ref: dict[int, list[float]]) -> float:
    to_coi, _ = r.relative_angles(delta_rad, m_sys)
    worst, matched = 0.0, 0
    for k, tk in enumerate(t):
        row = ref.get(round(float(tk) * 1e6))
        if row is None:
            continue
        matched += 1
        worst = max(worst, max(abs(a - b) for a, b in zip(to_coi[k], row, strict=True)))
    r.check(matched == len(t), f"reference grid: {matched} of {len(t)} points matched")
    return worst


def stock_run(sc: r.Scenario, order: list[int]) -> tuple[float, Any, Any, int, dict[str, Any]]:
    """ANDES with its default TDS configuration; returns (TDS.run wall s, grid, delta on the
    grid (rad, RAW order), steps, the TDS settings used)."""
    import numpy as np

    ss = r.load_system(CASES / sc.system, r.SYSTEMS[sc.system], sc)
    for k in ("p2p", "p2i", "q2q", "q2i"):
        setattr(ss.PQ.config, k, 0.0)
    ss.PQ.config.p2z = 1.0
    ss.PQ.config.q2z = 1.0
    ss.TDS.config.tf = sc.t_end
    ss.TDS.config.criteria = 0
    ss.TDS.config.no_tqdm = 1
    r.check(ss.PFlow.run(), f"{sc.name}: load flow did not converge")
    t0 = time.perf_counter()
    ok = ss.TDS.run()
    wall = time.perf_counter() - t0
    r.check(bool(ok), f"{sc.name} (stock): ANDES TDS failed: {ss.TDS.err_msg}")
    ts_t = np.asarray(ss.dae.ts.t)
    ts_x = np.asarray(ss.dae.ts.x)
    gen_bus = [int(b) for b in ss.GENCLS.bus.v]
    cols = [gen_bus.index(b) for b in order]
    d_addr = np.asarray(ss.GENCLS.delta.a)[cols]
    grid = np.round(np.arange(0.0, sc.t_end + r.OUTPUT_STEP_S / 2, r.OUTPUT_STEP_S), 10)
    # Linear interpolation between ANDES' own step points (its steps are not on the grid).
    delta = np.column_stack([np.interp(grid, ts_t, ts_x[:, a]) for a in d_addr])
    cfg = ss.TDS.config
    settings = {
        k: getattr(cfg, k) for k in ("method", "tstep", "fixt", "shrinkt", "tol", "max_iter")
    }
    return wall, grid, delta, len(ts_t) - 1, settings


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("reference_csv", type=Path)
    ap.add_argument("--scenario", default="ieee39_bus4_zf_cleared")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--steps", default="0.01,0.001")
    a = ap.parse_args()
    by_name = {s.name: s for s in r.SCENARIOS}
    if a.scenario not in by_name:
        print(f"unknown scenario {a.scenario!r}; one of {sorted(by_name)}", file=sys.stderr)
        return 2
    sc = by_name[a.scenario]
    stem = r.SYSTEMS[sc.system]
    raw = r.read_raw(CASES / sc.system / f"{stem}.raw")
    _, ss = r.load_flow(CASES / sc.system, sc.system, raw)
    _, m_sys = r.machines_table(ss, raw)
    order = [b for b, _ in raw.generators]
    ref = read_reference(a.reference_csv, len(order))
    results = []
    walls, last = [], None
    for _ in range(a.repeat):
        last = stock_run(sc, order)
        walls.append(last[0])
    assert last is not None
    _, grid, delta, steps, settings = last
    results.append(
        {
            "setup": "stock",
            "settings": settings,
            "median_s": statistics.median(walls),
            "walls_s": walls,
            "steps": steps,
            "max_err_deg": deviation(grid, delta, m_sys, ref),
        }
    )
    for h in [float(x) for x in a.steps.split(",") if x]:
        walls, run = [], None
        for _ in range(a.repeat):
            run = r.simulate(CASES / sc.system, sc, h, order)
            walls.append(run.wall_s)
        assert run is not None
        results.append(
            {
                "setup": "fixed",
                "step_s": h,
                "settings": {"method": "trapezoid", "tstep": h, "fixt": 1, "tol": r.NEWTON_TOL},
                "median_s": statistics.median(walls),
                "walls_s": walls,
                "steps": run.n_steps,
                "max_err_deg": deviation(run.t, run.delta_rad, m_sys, ref),
            }
        )
    import andes
    import numpy

    out = {
        "scenario": sc.name,
        "description": sc.description,
        "versions": {
            "andes": andes.__version__,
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
    except r.CheckFailed as e:
        print(f"check failed: {e}", file=sys.stderr)
        sys.exit(1)
