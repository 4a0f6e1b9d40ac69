"""The study's case data (``runtime/cases/study.toml``, the simulator's embedded default)
for the reports: a Newton-Raphson load flow of the operating points and the numeric
analysis of the seed's LQ gain table on the generated compensated model (A, B).

Only what the reports need: lossless or lossy series branches (``x_pu``, optional
``r_pu``, ``circuits``), PV terminal buses with ``P_m``, ``|V_t|``, the infinite bus as
slack. Anything else in a branch is an error naming the file and field.
"""

from __future__ import annotations

import cmath
import math
import tomllib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np
import scipy.linalg  # type: ignore[import-untyped]
import scipy.optimize  # type: ignore[import-untyped]

CASE_PATH = Path(__file__).resolve().parents[2] / "runtime" / "cases" / "study.toml"
BRANCH_FIELDS = {"name", "from", "to", "x_pu", "r_pu", "circuits"}


class CaseError(ValueError):
    pass


@dataclass
class Machine:
    name: str
    bus: str
    x_d: float
    x_d_prime: float
    t_do: float
    h: float
    d: float
    gains: tuple[float, float, float]


@dataclass
class Case:
    path: Path
    omega_0: float
    buses: list[str]
    slack: str
    v_slack: complex
    branches: list[tuple[str, str, complex]]  # from, to, series admittance (all circuits)
    machines: list[Machine]
    ops: dict[str, dict[str, tuple[float, float]]]  # op -> machine -> (P_m, V_t)


def _get(tbl: dict[str, Any], key: str, where: str, path: Path) -> Any:
    if key not in tbl:
        raise CaseError(f"{path.name}: {where}.{key} missing")
    return tbl[key]


def load(path: Path = CASE_PATH) -> Case:
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise CaseError(f"{path}: {exc}") from exc
    if doc.get("loads"):
        raise CaseError(
            f"{path.name}: loads: not supported by the report's load flow (series r/x "
            "branches only)"
        )
    buses = [str(_get(b, "name", f"buses[{k}]", path)) for k, b in enumerate(doc["buses"])]
    inf = _get(doc, "infinite_bus", "", path)
    v_inf = float(_get(inf, "v_pu", "infinite_bus", path)) * cmath.exp(
        1j * math.radians(float(inf.get("angle_deg", 0.0)))
    )
    branches = []
    for kind in ("transformers", "lines"):
        for k, br in enumerate(doc.get(kind, [])):
            where = f"{kind}[{k}]"
            extra = set(br) - BRANCH_FIELDS
            if extra:
                raise CaseError(
                    f"{path.name}: {where}.{sorted(extra)[0]}: not supported by the report's "
                    "load flow (series r/x branches only)"
                )
            z = complex(float(br.get("r_pu", 0.0)), float(_get(br, "x_pu", where, path)))
            n = int(br.get("circuits", 1))
            if z == 0 or n < 1:
                raise CaseError(f"{path.name}: {where}: x_pu = {z.imag}, circuits = {n}")
            branches.append((str(br["from"]), str(br["to"]), n / z))
    machines = []
    ctl = {str(c["machine"]): c for c in doc["controller"]["machines"]}
    for k, m in enumerate(doc["machines"]):
        where = f"machines[{k}]"
        name = str(_get(m, "name", where, path))
        g = _get(ctl.get(name, {}), "gains", f"controller.machines[{name}]", path)
        machines.append(
            Machine(
                name,
                str(m["bus"]),
                float(_get(m, "x_d_pu", where, path)),
                float(_get(m, "x_d_prime_pu", where, path)),
                float(_get(m, "t_do_prime_s", where, path)),
                float(_get(m, "h_s", where, path)),
                float(_get(m, "d_pu", where, path)),
                (float(g["k_delta"]), float(g["k_omega"]), float(g["k_p"])),
            )
        )
    ops = {
        str(op["name"]): {
            str(x["machine"]): (float(x["p_m_pu"]), float(x["v_t_pu"])) for x in op["machines"]
        }
        for op in doc["operating_points"]
    }
    return Case(
        path,
        float(doc["omega_0_rad_s"]),
        buses,
        str(inf["bus"]),
        v_inf,
        branches,
        machines,
        ops,
    )


@dataclass
class OpPoint:
    """One-axis steady state of a machine at an operating point (consistent convention)."""

    machine: str
    p_m: float
    v_t: float
    delta_deg: float
    e_q_prime: float
    i_d: float
    i_q: float
    p_e: float
    e_f: float


def load_flow(case: Case, op: str) -> list[OpPoint]:
    """Newton-Raphson (CasADi rootfinder) with PV terminal buses and the infinite-bus slack."""
    nb = len(case.buses)
    idx = {b: k for k, b in enumerate(case.buses)}
    y = np.zeros((nb, nb), dtype=complex)
    for a, b, ys in case.branches:
        i, j = idx[a], idx[b]
        y[i, i] += ys
        y[j, j] += ys
        y[i, j] -= ys
        y[j, i] -= ys
    spec = case.ops[op]
    pv = {idx[m.bus]: spec[m.name] for m in case.machines}
    sl = idx[case.slack]
    pq = [k for k in range(nb) if k != sl and k not in pv]
    th_idx = [k for k in range(nb) if k != sl]
    u = ca.SX.sym("u", len(th_idx) + len(pq))
    th: list[Any] = [ca.SX(0)] * nb
    vm: list[Any] = [ca.SX(0)] * nb
    th[sl], vm[sl] = cmath.phase(case.v_slack), abs(case.v_slack)
    for n, k in enumerate(th_idx):
        th[k] = u[n]
    for k, (_p, v) in pv.items():
        vm[k] = v
    for n, k in enumerate(pq):
        vm[k] = u[len(th_idx) + n]

    def pq_inj(i: int) -> tuple[Any, Any]:
        p, q = ca.SX(0), ca.SX(0)
        for k in range(nb):
            g, b = y[i, k].real, y[i, k].imag
            if g == 0 and b == 0:
                continue
            t = th[i] - th[k]
            p += vm[i] * vm[k] * (g * ca.cos(t) + b * ca.sin(t))
            q += vm[i] * vm[k] * (g * ca.sin(t) - b * ca.cos(t))
        return p, q

    eqs = ca.vertcat(*[pq_inj(k)[0] - pv[k][0] for k in th_idx if k in pv])
    eqs = ca.vertcat(eqs, *[pq_inj(k)[0] for k in pq], *[pq_inj(k)[1] for k in pq])
    solver = ca.rootfinder("lf", "newton", ca.Function("r", [u], [eqs]), {"abstol": 1e-13})
    u0 = [0.3] * len(th_idx) + [1.0] * len(pq)
    sol = np.array(solver(ca.DM(u0)).full()).ravel()
    if not np.all(np.isfinite(sol)):
        raise ArithmeticError(f"load flow of op {op}: no solution")
    fv = ca.Function("v", [u], [ca.vertcat(*[vm[k] for k in range(nb)])])
    ft = ca.Function("t", [u], [ca.vertcat(*[th[k] for k in range(nb)])])
    fr = ca.Function("r", [u], [eqs])
    if float(ca.mmax(ca.fabs(fr(sol)))) > 1e-10:
        raise ArithmeticError(f"load flow of op {op}: did not converge")
    vb = np.array(fv(sol).full()).ravel() * np.exp(1j * np.array(ft(sol).full()).ravel())
    s_inj = vb * np.conj(y @ vb)
    out = []
    for m in case.machines:
        k = idx[m.bus]
        cur = complex(np.conj(s_inj[k] / vb[k]))
        e = complex(vb[k]) + 1j * m.x_d_prime * cur
        delta = cmath.phase(e)
        dq = 1j * cur * cmath.exp(-1j * delta)  # I_d + j I_q
        i_d, i_q = float(dq.real), float(dq.imag)
        e_qp = abs(e)
        out.append(
            OpPoint(
                m.name,
                spec[m.name][0],
                spec[m.name][1],
                math.degrees(delta),
                e_qp,
                i_d,
                i_q,
                e_qp * i_q,
                e_qp + (m.x_d - m.x_d_prime) * i_d,
            )
        )
    return out


# ---------------------------------------------------------------------------------------
# The gain table on the compensated model (A, B)


def ab(a_fn: Callable[..., Any], case: Case, m: Machine) -> tuple[np.ndarray, np.ndarray]:
    """Numeric (A, B) of the generated compensated model: ``a_fn(omega_0, h, d, T'_do)``."""
    a, b = a_fn(case.omega_0, m.h, m.d, m.t_do)
    return np.array(a.full()), np.array(b.full())


# Digits kept of the numbers that come out of LAPACK (eigenvalues, the CARE, the
# return-difference minimum): their last bits depend on the BLAS kernels the CPU selects,
# and the report must be the same on every machine (`cargo xtask gen --check`). Eleven
# significant digits (of the largest entry of a vector) sit far above the differences seen
# between machines (1e-14) and below the tolerances of the checks that read them (1e-9).
SIGNIFICANT = 11
# The frequency of the return-difference minimum sits in a flat valley (the bounded search
# stops at xatol 1e-10 on a function flat to second order): seven digits.
SIGNIFICANT_FREQ = 7


def rounded(x: float, scale: float, digits: int = SIGNIFICANT) -> float:
    """`x` rounded to `digits` significant digits of `scale` (`|x| <= scale`), so a
    component that is zero up to rounding (an imaginary part of a real eigenvalue) is 0."""
    if scale == 0.0 or not math.isfinite(scale):
        return float(x)
    q = 10.0 ** (math.floor(math.log10(abs(scale))) - digits + 1)
    return float(round(x / q) * q) + 0.0


def rounded_vec(xs: Any) -> list[float]:
    scale = max(abs(float(x)) for x in xs)
    return [float(f"{rounded(float(x), scale):.{SIGNIFICANT + 2}g}") for x in xs]


def return_difference_min(
    a: np.ndarray, b: np.ndarray, k: np.ndarray, w_lo: float = 1e-3, w_hi: float = 1e3
) -> tuple[float, float]:
    """``min over w of |1 + K (jwI - A)^-1 B|`` and its frequency (rad/s): a log grid of
    4001 points, refined by bounded scalar minimization between the grid neighbours."""
    n = a.shape[0]

    def mag(w: float) -> float:
        x = np.linalg.solve(1j * w * np.eye(n) - a, b[:, 0])
        return float(abs(1.0 + k @ x))

    grid = np.logspace(math.log10(w_lo), math.log10(w_hi), 4001)
    vals = [mag(w) for w in grid]
    i = int(np.argmin(vals))
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)]
    r = scipy.optimize.minimize_scalar(
        mag, bounds=(lo, hi), method="bounded", options={"xatol": 1e-10}
    )
    w = float(r.x) if r.fun <= vals[i] else float(grid[i])
    w = float(f"{w:.{SIGNIFICANT_FREQ}g}")
    return float(f"{mag(w):.{SIGNIFICANT}g}"), w


def eig(a: np.ndarray) -> list[list[float]]:
    ev = sorted(np.linalg.eigvals(a), key=lambda c: (round(c.real, 8), round(c.imag, 8)))
    return [rounded_vec([c.real, c.imag]) for c in ev]


def lq(a: np.ndarray, b: np.ndarray, q: list[float], r: float) -> np.ndarray:
    p = scipy.linalg.solve_continuous_are(a, b, np.diag(q), np.array([[r]]))
    return np.asarray((b.T @ p / r)[0])


def gain_table(a_fn: Callable[..., Any], case: Case) -> list[dict[str, Any]]:
    """Per machine: the table's implied Q11/R = k_delta^2, its return-difference minimum,
    the closed-loop eigenvalues with omega in rad/s and in p.u. (gain on omega/omega_0),
    and the LQ gains of Q = diag(500, 10, 1), R = 1."""
    rows = []
    for m in case.machines:
        a, b = ab(a_fn, case, m)
        k = np.array(m.gains)
        rd, w = return_difference_min(a, b, k)
        k_pu = np.array([k[0], k[1] / case.omega_0, k[2]])
        kq = lq(a, b, [500.0, 10.0, 1.0], 1.0)
        rows.append(
            {
                "machine": m.name,
                "k": [float(x) for x in k],
                "implied_q11_over_r": float(k[0] ** 2),
                "return_difference_min": rd,
                "return_difference_freq_rad_s": w,
                "eigenvalues_omega_rad_s": eig(a - b @ k[None, :]),
                "eigenvalues_omega_pu": eig(a - b @ k_pu[None, :]),
                "lq_q_500_10_1_r_1": {
                    "k": rounded_vec(kq),
                    "eigenvalues": eig(a - b @ kq[None, :]),
                    "return_difference_min": return_difference_min(a, b, kq)[0],
                },
            }
        )
    return rows
