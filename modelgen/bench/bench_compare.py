"""Solve the problem exported by ``dfl bench --export-problem F`` with CasADi's SUNDIALS
integrators (CVODES, IDAS) and with scipy's ``solve_ivp``, time them, and compare the
rotor angles with dfl's trajectory.

    python bench/bench_compare.py F.json [--repeat N] [--scipy-repeat M] [--no-scipy]
        [--sweep G1.json G2.json ...]

Run from ``modelgen/`` (or with ``modelgen`` on ``PYTHONPATH``) with the pinned venv;
``cargo xtask bench-compare`` does all of it. Prints one JSON object on stdout.

``--sweep``: a work-precision sweep. Each ``G`` is the same problem exported by ``dfl bench``
at other tolerances (``--rtol``/``--atol``); CVODES and IDAS are run on each with its
tolerances (scipy only on ``F``), and the sweep goes to the key ``sweep`` of the output, one
entry per ``G`` in the given order. Every error, of every tolerance and method, is taken
against one tight reference, ``F``'s (dfl at rtol 1e-10, atol 1e-12): dfl writes that
trajectory into each file it exports (a few ms per ``dfl bench`` run), the script reads it
once from ``F`` and reports how far each ``G``'s copy is from it (``reference_diff_deg``,
0 for the same binary). ``G`` may be ``F`` itself: its CasADi results are then reused.

The ODE is the one modelgen builds: per machine the flux-decay model
``dfl_modelgen.models.flux_decay`` (states ``[delta, omega_dev, e_q_prime]``, constant
``E_f``), its network currents from ``dfl_modelgen.network.pair_current_expr`` summed
over the machines and the infinite bus. Each CasADi integrator runs in two formulations,
the reduced ``G``, ``B`` of a stage as the integrator's parameters or folded into the
right-hand side as constants (one integrator per stage), and the faster one is reported
(``formulation``; the other's median beside it): the peer at its best. The integration
restarts at every stage start from the state at the end of the previous stage, on dfl's
output grid, with dfl's ``rtol``/``atol``.

Timing: one CasADi integrator per stage is created once (creation time reported apart,
``setup_us``) and then called ``repeat`` times; a simulation is the sequence of stage
calls, Python call overhead included. scipy's right-hand side is numpy code, its
Jacobian a CasADi function of the same expression (``jac``) or finite differences.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from dfl_modelgen.models import flux_decay  # noqa: E402
from dfl_modelgen.network import pair_current_expr  # noqa: E402

PARAM_NAMES = ["omega_0", "h", "d", "t_do_prime", "x_d", "x_d_prime", "p_m", "r_a"]


class Problem:
    def __init__(self, d: dict[str, Any]):
        self.d = d
        self.machines = d["machines"]
        self.n = len(self.machines)
        self.nx = 3 * self.n
        self.v_inf = float(d["infinite_bus"]["v"])
        self.a_inf = float(d["infinite_bus"]["angle"])
        self.theta_inf = float(d["theta_inf"])
        self.x0 = np.array(d["x0"], dtype=float)
        self.t_end = float(d["t_end"])
        self.rtol = float(d["rtol"])
        self.atol = float(d["atol"])
        self.times = np.array(d["times"], dtype=float)
        self.stages = []
        starts = [float(s["t_start"]) for s in d["stages"]]
        for k, s in enumerate(d["stages"]):
            t0 = starts[k]
            t1 = min(starts[k + 1] if k + 1 < len(starts) else self.t_end, self.t_end)
            eps = 1e-12 * max(1.0, abs(t1))
            pts = [t for t in self.times if t0 + eps < t <= t1 + eps]
            grid = list(pts)
            if not grid or abs(grid[-1] - t1) > eps:
                grid.append(t1)  # stage end, for the restart (not an output point)
            self.stages.append(
                {
                    "t0": t0,
                    "t1": t1,
                    "out": len(pts),
                    "grid": grid,
                    "g": np.array(s["g"], dtype=float),
                    "b": np.array(s["b"], dtype=float),
                }
            )
        self.dfl = np.array(d["dfl"]["delta_deg"], dtype=float)
        self.ref = np.array(d["reference"]["delta_deg"], dtype=float)

    def param(self, st: dict[str, Any]) -> np.ndarray:
        # column-major vec(G), vec(B), as ca.vec of an (n+1)x(n+1) SX
        return np.concatenate([st["g"].flatten(order="F"), st["b"].flatten(order="F")])

    def angles_deg(self, xs: list[np.ndarray]) -> np.ndarray:
        """Rows of angles (deg, relative to the infinite bus) from states on the output grid."""
        a = np.array([x[0::3] for x in xs])
        return np.degrees(a - self.theta_inf)


def build_ode(pb: Problem) -> tuple[ca.SX, ca.SX, ca.SX]:
    """(x, p, rhs): the modelgen flux-decay machines coupled through the reduced network."""
    n = pb.n
    x = ca.SX.sym("x", pb.nx)
    g = ca.SX.sym("G", n + 1, n + 1)
    b = ca.SX.sym("B", n + 1, n + 1)
    p = ca.vertcat(ca.vec(g), ca.vec(b))
    delta = [x[3 * i] for i in range(n)] + [ca.SX(pb.a_inf)]
    e_q = [x[3 * i + 2] for i in range(n)] + [ca.SX(pb.v_inf)]
    rhs = []
    for i, md in enumerate(pb.machines):
        i_d = ca.SX(0)
        i_q = ca.SX(0)
        for j in range(n + 1):
            cd, cq = pair_current_expr(e_q[j], ca.SX(0), delta[i], delta[j], g[i, j], b[i, j])
            i_d += cd
            i_q += cq
        m = flux_decay(f"_{i + 1}")
        dx = ca.vertcat(*m.dx)
        pv = ca.DM([float(md[k]) for k in PARAM_NAMES])
        (dx,) = ca.substitute(
            [dx],
            [m.x.sx, m.u.sx, m.net.sx, m.p.sx],
            [x[3 * i : 3 * i + 3], ca.SX(float(md["e_f"])), ca.vertcat(i_d, i_q), ca.SX(pv)],
        )
        rhs.append(dx)
    return x, p, ca.vertcat(*rhs)


def summarize(times_us: list[float]) -> dict[str, float]:
    return {
        "median_us": statistics.median(times_us),
        "min_us": min(times_us),
        "max_us": max(times_us),
    }


def max_abs_diff(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b))) if a.shape == b.shape else float("inf")


def diffs(pb: Problem, ang: np.ndarray) -> dict[str, float]:
    if ang.shape != pb.dfl.shape:
        return {"max_diff_deg": float("inf"), "max_err_ref_deg": float("inf")}
    return {
        "max_diff_deg": float(np.max(np.abs(ang - pb.dfl))),
        "max_err_ref_deg": float(np.max(np.abs(ang - pb.ref))),
    }


def run_casadi(pb: Problem, x: ca.SX, p: ca.SX, rhs: ca.SX, plugin: str, repeat: int) -> dict:
    """``plugin`` in both formulations, the faster reported (``formulation``, and the
    other's median in ``other_formulation_median_us``): the peer at its best."""
    runs = [run_casadi_form(pb, x, p, rhs, plugin, repeat, folded) for folded in (False, True)]
    best, other = sorted(runs, key=lambda r: r["median_us"])
    best["other_formulation_median_us"] = other["median_us"]
    return best


def run_casadi_form(
    pb: Problem, x: ca.SX, p: ca.SX, rhs: ca.SX, plugin: str, repeat: int, folded: bool
) -> dict:
    """One formulation: the stage's reduced ``G``, ``B`` as the integrator's parameters
    (``parameters``), or substituted into the right-hand side as constants, one
    integrator per stage without parameters (``folded``: CasADi drops the zero and unit
    entries' operations)."""
    opts: dict[str, Any] = {
        "abstol": pb.atol,
        "reltol": pb.rtol,
        "max_num_steps": 100000,
        "record_time": True,
    }
    t = time.perf_counter()
    if folded:
        daes = [{"x": x, "ode": ca.substitute(rhs, p, ca.DM(pb.param(st)))} for st in pb.stages]
    else:
        daes = [{"x": x, "p": p, "ode": rhs} for _ in pb.stages]
    fs = [
        ca.integrator(f"F{k}", plugin, dae, st["t0"], st["grid"], opts)
        for k, (dae, st) in enumerate(zip(daes, pb.stages, strict=True))
    ]
    setup_us = (time.perf_counter() - t) * 1e6
    ps = [None if folded else ca.DM(pb.param(st)) for st in pb.stages]

    def simulate() -> tuple[list[np.ndarray], dict[str, float]]:
        xk = ca.DM(pb.x0)
        out = [pb.x0.copy()]
        st_sum = {"steps": 0.0, "rhs_evals": 0.0, "internal_us": 0.0}
        for f, pk, st in zip(fs, ps, pb.stages, strict=True):
            xf = (f(x0=xk) if pk is None else f(x0=xk, p=pk))["xf"]
            xk = xf[:, -1]
            a = np.array(xf)
            out.extend(a[:, c] for c in range(st["out"]))
            s = f.stats()
            st_sum["steps"] += s.get("nsteps", 0)
            st_sum["rhs_evals"] += s.get("nfevals", 0)
            st_sum["internal_us"] += s.get("t_wall_total", float("nan")) * 1e6
        return out, st_sum

    xs, stats = simulate()  # warm-up
    tt = []
    internal = []
    for _ in range(repeat):
        t = time.perf_counter()
        xs, stats = simulate()
        tt.append((time.perf_counter() - t) * 1e6)
        internal.append(stats["internal_us"])
    r: dict[str, Any] = {
        "method": f"casadi {plugin}",
        "formulation": "folded" if folded else "parameters",
        "repeat": repeat,
        "setup_us": setup_us,
        "steps": int(stats["steps"]),
        "rhs_evals": int(stats["rhs_evals"]),
        # CasADi's own wall time of the integrator calls (record_time: t_wall_total),
        # i.e. without the Python call and conversion overhead
        "internal_median_us": statistics.median(internal),
    }
    r.update(summarize(tt))
    r.update(diffs(pb, pb.angles_deg(xs)))
    return r


def numpy_rhs(pb: Problem):
    n = pb.n
    om = np.array([m["omega_0"] for m in pb.machines], dtype=float)
    h = np.array([m["h"] for m in pb.machines], dtype=float)
    dmp = np.array([m["d"] for m in pb.machines], dtype=float)
    tdo = np.array([m["t_do_prime"] for m in pb.machines], dtype=float)
    xd = np.array([m["x_d"] for m in pb.machines], dtype=float)
    xdp = np.array([m["x_d_prime"] for m in pb.machines], dtype=float)
    pm = np.array([m["p_m"] for m in pb.machines], dtype=float)
    ef = np.array([m["e_f"] for m in pb.machines], dtype=float)

    def f(_t: float, y: np.ndarray, g: np.ndarray, b: np.ndarray) -> np.ndarray:
        d = np.append(y[0::3], pb.a_inf)
        e = np.append(y[2::3], pb.v_inf)
        dij = d[:n, None] - d[None, :]
        c, s = np.cos(dij), np.sin(dij)
        iq = (e[None, :] * (g * c + b * s)).sum(axis=1)
        id_ = (e[None, :] * (g * s - b * c)).sum(axis=1)
        eqp = y[2::3]
        out = np.empty_like(y)
        out[0::3] = y[1::3]
        out[1::3] = -dmp / (2 * h) * y[1::3] + om / (2 * h) * (pm - eqp * iq)
        out[2::3] = (ef - (eqp + (xd - xdp) * id_)) / tdo
        return out

    return f


def run_scipy(
    pb: Problem, x: ca.SX, p: ca.SX, rhs: ca.SX, method: str, jac: bool, repeat: int
) -> dict:
    from scipy.integrate import solve_ivp

    f = numpy_rhs(pb)
    # the numpy rhs must be the CasADi one
    fc = ca.Function("f", [x, p], [rhs])
    st0 = pb.stages[1]
    chk = np.max(
        np.abs(
            np.array(fc(pb.x0 * 1.01, pb.param(st0))).ravel()
            - f(0.0, pb.x0 * 1.01, st0["g"][: pb.n], st0["b"][: pb.n])
        )
    )
    assert chk < 1e-12, f"numpy rhs differs from the CasADi rhs by {chk}"
    jf = ca.Function("j", [x, p], [ca.jacobian(rhs, x)])
    stage_args = []
    for st in pb.stages:
        pk = pb.param(st)
        gk, bk = st["g"][: pb.n], st["b"][: pb.n]
        jk = (lambda _t, y, *_args, pk=pk: np.array(jf(y, pk))) if jac else None
        stage_args.append((gk, bk, jk))

    def simulate() -> tuple[list[np.ndarray], int]:
        y = pb.x0.copy()
        out = [y.copy()]
        nfev = 0
        for st, (gk, bk, jk) in zip(pb.stages, stage_args, strict=True):
            kw: dict[str, Any] = {}
            if jk is not None:
                kw["jac"] = jk
            sol = solve_ivp(
                f,
                (st["t0"], st["t1"]),
                y,
                method=method,
                t_eval=st["grid"],
                args=(gk, bk),
                rtol=pb.rtol,
                atol=pb.atol,
                **kw,
            )
            if not sol.success:
                raise RuntimeError(f"solve_ivp {method}: {sol.message}")
            y = sol.y[:, -1].copy()
            out.extend(sol.y[:, c] for c in range(st["out"]))
            nfev += int(sol.nfev)
        return out, nfev

    xs, nfev = simulate()
    tt = []
    for _ in range(repeat):
        t = time.perf_counter()
        xs, nfev = simulate()
        tt.append((time.perf_counter() - t) * 1e6)
    name = f"scipy {method}" + (" (CasADi jac)" if jac else " (FD jac)")
    r = {"method": name, "repeat": repeat, "setup_us": 0.0, "rhs_evals": nfev}
    r.update(summarize(tt))
    r.update(diffs(pb, pb.angles_deg(xs)))
    return r


# What must agree between the problem of the main run and a sweep problem (everything but
# the tolerances and dfl's answer), so that one ODE and one reference serve both.
SAME_PROBLEM_KEYS = ["machines", "infinite_bus", "theta_inf", "x0", "t_end", "stages", "times"]


def dfl_summary(pb: Problem, ref: np.ndarray) -> dict[str, Any]:
    """dfl's timing from the exported file and its error against ``ref``."""
    dfl = pb.d["dfl"]
    return {
        "median_us": dfl["median_us"],
        "min_us": dfl["min_us"],
        "repeat": dfl["repeat"],
        "steps": dfl["steps"],
        "rhs_evals": dfl.get("rhs_evals"),
        "max_err_ref_deg": max_abs_diff(pb.dfl, ref),
    }


def sweep_point(
    path: Path,
    main_path: Path,
    main: Problem,
    main_results: list[dict[str, Any]],
    ode: tuple[ca.SX, ca.SX, ca.SX],
    repeat: int,
) -> dict[str, Any]:
    """One tolerance of the work-precision sweep: dfl (from the file) and CVODES, IDAS."""
    same = path.resolve() == main_path.resolve()
    pb = main if same else Problem(json.loads(path.read_text()))
    r: dict[str, Any] = {
        "rtol": pb.rtol,
        "atol": pb.atol,
        "main_run": same,
        "results": [],
        "errors": [],
    }
    differs = [k for k in SAME_PROBLEM_KEYS if pb.d[k] != main.d[k]]
    if differs:
        r["errors"].append(f"{path.name}: not the problem of the main run ({', '.join(differs)})")
        return r
    ref_diff = max_abs_diff(pb.ref, main.ref)
    r["reference_diff_deg"] = ref_diff if np.isfinite(ref_diff) else None
    pb.ref = main.ref  # one reference for every tolerance
    r["dfl"] = dfl_summary(pb, main.ref)
    if same:
        r["results"] = [x for x in main_results if x["method"].startswith("casadi ")]
        return r
    x, p, rhs = ode
    for plugin in ["cvodes", "idas"]:
        try:
            r["results"].append(run_casadi(pb, x, p, rhs, plugin, repeat))
        except Exception as e:  # report, keep going
            r["errors"].append(f"casadi {plugin} at rtol {pb.rtol:g}: {e}")
    return r


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("problem", type=Path)
    ap.add_argument("--repeat", type=int, default=200, help="CasADi repetitions")
    ap.add_argument("--scipy-repeat", type=int, default=10, help="scipy repetitions")
    ap.add_argument("--no-scipy", action="store_true")
    ap.add_argument(
        "--sweep",
        type=Path,
        nargs="+",
        metavar="G",
        help="the problem at other tolerances (work-precision sweep, CVODES and IDAS)",
    )
    a = ap.parse_args()
    pb = Problem(json.loads(a.problem.read_text()))
    x, p, rhs = build_ode(pb)
    results = []
    errors = []
    for plugin in ["cvodes", "idas"]:
        try:
            results.append(run_casadi(pb, x, p, rhs, plugin, a.repeat))
        except Exception as e:  # report, keep going
            errors.append(f"casadi {plugin}: {e}")
    scipy_version = None
    if not a.no_scipy:
        try:
            import scipy

            scipy_version = scipy.__version__
        except ImportError:
            errors.append("scipy not installed: scipy rows skipped")
        if scipy_version is not None:
            for method in ["LSODA", "BDF", "Radau"]:
                try:
                    results.append(run_scipy(pb, x, p, rhs, method, True, a.scipy_repeat))
                except Exception as e:
                    errors.append(f"scipy {method}: {e}")
    dfl = pb.d["dfl"]
    out: dict[str, Any] = {
        "dfl": {
            "median_us": dfl["median_us"],
            "min_us": dfl["min_us"],
            "repeat": dfl["repeat"],
            "steps": dfl["steps"],
            "max_err_ref_deg": float(np.max(np.abs(pb.dfl - pb.ref))),
        },
        "results": results,
        "errors": errors,
        "versions": {
            "python": platform.python_version(),
            "casadi": ca.__version__,
            "numpy": np.__version__,
            "scipy": scipy_version,
        },
        "rtol": pb.rtol,
        "atol": pb.atol,
        "output_points": int(len(pb.times)),
    }
    if a.sweep:
        out["sweep"] = [
            sweep_point(g, a.problem, pb, results, (x, p, rhs), a.repeat) for g in a.sweep
        ]
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
