"""Seed check: every printed equation (4.2)-(4.18) and the proposed law, typed in the
seed's own form, against the derived one, under several readings of the symbols.

Readings (how the printed symbols are mapped onto the consistent plant):
* ``literal``: I_d as printed in (4.7) (= -I_d of the consistent convention),
  omega absolute (omega_0 + omega_dev), lossless network Y'_ij = B_ij;
* ``I_d (4.7), deviation speeds``; ``consistent I_d, absolute speeds``;
* ``consistent``: I_d of the physics notes, omega = omega_dev.
The plant is always the consistent one (with G = 0 to match the lossless Y').
Numbers: >= 1000 random points on the symbolic 3-machine + infinite-bus system,
machine 1; points with |I_q,1| < 0.2 are skipped for laws that divide by I_q.
"""

from __future__ import annotations

import math
import random
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import casadi as ca

from . import laws, printer
from .nmachine import NSystem
from .symbols import SX, sym

READINGS: list[tuple[str, int, bool]] = [
    ("literal", -1, True),
    ("I_d of (4.7), deviation speeds", -1, False),
    ("consistent I_d, absolute speeds", 1, True),
    ("consistent", 1, False),
]
N_POINTS = 1000
TOL = 1e-9


@dataclass
class NS:
    """Printed symbols under one reading (scalar SX in n-machine terms, machine 1)."""

    i_d: SX
    i_q: SX
    j_d: SX
    j_q: SX
    p_e: SX
    q_e: SX
    e_q: SX
    w: SX  # omega_1 under the reading
    wj: list[SX]  # omega_j for all nodes (inf bus: omega_0 or 0)
    eqp: list[SX]  # E'_qj for all nodes
    eqp_dot: list[SX]
    dl: list[SX]  # delta_1 - delta_j
    y: list[SX]  # Y'_1j
    e_f: SX  # = k_e u_f
    v: SX
    t: SX
    xdd: SX  # x_d - x'_d
    p_m: SX
    h: SX
    d: SX
    omega_0: SX
    omega_dev: SX


@dataclass
class Row:
    label: str
    erratum: int | None
    printed_latex: str
    printed: Callable[[NS], SX]
    derived_latex: str
    derived: Callable[[NS], SX]
    note: str
    divides: bool = False


def _ns(s: NSystem, sign: int, absolute: bool, k_e: SX, u_f: SX, v: SX) -> NS:
    n = s.n
    nodes = list(range(n + 1))
    eqp = [s.node_src(j)[0] for j in nodes]
    dj = [s.node_src(j)[1] for j in nodes]
    y = [s.b[0][j] for j in nodes]
    dl = [s.delta[0] - dj[j] for j in nodes]
    dl[0] = SX(0)
    id_47 = sum((eqp[j] * y[j] * ca.cos(dl[j]) for j in nodes), SX(0))
    i_q = sum((eqp[j] * y[j] * ca.sin(dl[j]) for j in nodes), SX(0))
    p_e = sum((eqp[0] * eqp[j] * y[j] * ca.sin(dl[j]) for j in nodes), SX(0))
    q_e = -sum((eqp[0] * eqp[j] * y[j] * ca.cos(dl[j]) for j in nodes), SX(0))
    i_d = id_47 if sign < 0 else s.i_d[0]
    xdd = s.x_d[0] - s.x_d_prime[0]
    wdev = [s.omega[j] for j in range(n)] + [SX(0)]
    wj = [s.omega_0 + w for w in wdev] if absolute else wdev
    eqp_dot = [s.f[3 * j + 2] for j in range(n)] + [SX(0)]
    return NS(
        i_d,
        i_q,
        s.ddt(i_d),
        s.ddt(i_q),
        p_e,
        q_e,
        eqp[0] + xdd * i_d,
        wj[0],
        wj,
        eqp,
        eqp_dot,
        dl,
        y,
        k_e * u_f,
        v,
        s.t_do[0],
        xdd,
        s.p_m[0],
        s.h[0],
        s.d[0],
        s.omega_0,
        s.omega[0],
    )


def _law_sys(law: laws.Law, expr: SX, s: NSystem, v: SX) -> SX:
    e = laws.to_system(law, expr, s, 0)
    return ca.substitute(e, law.loc.v, v)


def rows(lw: dict[str, laws.Law], s: NSystem, v: SX) -> list[Row]:
    ex, al, pr = lw["existing"], lw["alternative"], lw["proposed"]
    lat = printer.latex

    def true_pe_dot(ns: NS) -> SX:
        return s.ddt(s.e_q_prime[0] * s.i_q[0])

    def v414(ns: NS) -> SX:
        return ns.e_f * ns.i_q + ns.xdd * ns.i_d * ns.i_q - ns.t * ns.q_e * ns.w - ns.p_m

    def v417(ns: NS) -> SX:
        return ns.e_f * ns.i_q - ns.xdd * ns.i_d * ns.i_q + ns.t * ns.eqp[0] * ns.j_q - ns.p_m

    def vhat(ns: NS) -> SX:
        return ns.e_f * ns.i_q + ns.t * (ns.e_q * ns.j_q + ns.xdd * ns.j_d * ns.i_q) - ns.p_m

    nodes = range(s.n + 1)
    rws = [
        Row(
            "4.2",
            1,
            r"\dot\omega_i = -\frac{D_i}{2H_i}\omega_i + \frac{\omega_o}{2H_i}[P_{m_i} - P_{e_i}]",
            lambda ns: -ns.d / (2 * ns.h) * ns.w + ns.omega_0 / (2 * ns.h) * (ns.p_m - ns.p_e),
            r"\Delta\dot\omega = -\frac{D}{2H}\Delta\omega + \frac{\omega_0}{2H}(P_m - P_e)",
            lambda ns: s.f[1],
            "Damping must act on the speed deviation.",
        ),
        Row(
            "4.4",
            2,
            r"E_{q_i} = E'_{q_i} + (x_{d_i} - x'_{d_i}) I_{d_i}",
            lambda ns: ns.e_q,
            "E_q = E'_q + (x_d - x'_d) I_d  (I_d of the physics notes)",
            lambda ns: s.e_q_prime[0] + (s.x_d[0] - s.x_d_prime[0]) * s.i_d[0],
            "E_q, the EMF behind x_d (= E_f in steady state), needs the consistent I_d.",
        ),
        Row(
            "4.5",
            None,
            r"P_{e_i} = \sum_j E'_{q_i}E'_{q_j}Y'_{ij}\sin\delta_{ij}",
            lambda ns: ns.p_e,
            "P_e = E'_q I_q",
            lambda ns: s.e_q_prime[0] * s.i_q[0],
            "Y'_ij read as B_ij (lossless).",
        ),
        Row(
            "4.6",
            None,
            r"Q_{e_i} = -\sum_j E'_{q_i}E'_{q_j}Y'_{ij}\cos\delta_{ij}",
            lambda ns: ns.q_e,
            "Q_e = E'_q I_d",
            lambda ns: s.e_q_prime[0] * s.i_d[0],
            "",
        ),
        Row(
            "4.7",
            2,
            r"I_{d_i} = \sum_j E'_{q_j}Y'_{ij}\cos\delta_{ij} = -\frac{Q_{e_i}}{E'_{q_i}}",
            lambda ns: sum((ns.eqp[j] * ns.y[j] * ca.cos(ns.dl[j]) for j in nodes), SX(0)),
            r"I_d = \sum_j E'_{qj}(G_{ij}\sin\delta_{ij} - B_{ij}\cos\delta_{ij}) = Q_e/E'_q",
            lambda ns: s.i_d[0],
            "Printed I_d is minus the consistent one.",
        ),
        Row(
            "4.8",
            None,
            r"I_{q_i} = \sum_j E'_{q_j}Y'_{ij}\sin\delta_{ij} = P_{e_i}/E'_{q_i}",
            lambda ns: ns.i_q,
            r"I_q = \sum_j E'_{qj}(G_{ij}\cos\delta_{ij} + B_{ij}\sin\delta_{ij})",
            lambda ns: s.i_q[0],
            "",
        ),
        Row(
            "4.11",
            None,
            r"\Delta\dot\delta_i = \Delta\omega_i",
            lambda ns: ns.omega_dev,
            r"\dot\delta = \Delta\omega",
            lambda ns: s.f[0],
            "",
        ),
        Row(
            "4.12",
            1,
            r"\Delta\dot\omega_i = -\frac{D_i}{2H_i}\omega_i - \frac{\omega_o}{2H_i}\Delta P_{e_i}",
            lambda ns: -ns.d / (2 * ns.h) * ns.w - ns.omega_0 / (2 * ns.h) * (ns.p_e - ns.p_m),
            r"\Delta\dot\omega = -\frac{D}{2H}\Delta\omega - \frac{\omega_0}{2H}\Delta P_e",
            lambda ns: s.f[1],
            "",
        ),
        Row(
            "4.13",
            3,
            r"\Delta\dot P_{ei} = -\frac{\Delta P_{ei}}{T'_{do_i}} + \frac{v_{fi}}{T'_{do_i}}"
            r" + \sum_j E'_{qi}\dot E'_{qj}Y'_{ij}\sin\delta_{ij}"
            r" - E'_{qi}\sum_j E'_{qj}Y'_{ij}\cos\delta_{ij}\,\omega_j,"
            r"\quad v_{fi}\text{ from (4.14)}",
            lambda ns: -(ns.p_e - ns.p_m) / ns.t
            + v414(ns) / ns.t
            + sum((ns.eqp[0] * ns.eqp_dot[j] * ns.y[j] * ca.sin(ns.dl[j]) for j in nodes), SX(0))
            - ns.eqp[0]
            * sum((ns.eqp[j] * ns.y[j] * ca.cos(ns.dl[j]) * ns.wj[j] for j in nodes), SX(0)),
            r"\Delta\dot P_e = -\frac{\Delta P_e}{T'_{do}} + \frac{v_f}{T'_{do}} + R_i,\quad R_1 = "
            + lat(ex.residual if ex.residual is not None else SX(0)),
            true_pe_dot,
            "Checked as an identity in u_f (v_f from (4.14) under the same reading).",
        ),
        Row(
            "4.13r",
            3,
            r"\sum_j E'_{qi}\dot E'_{qj}Y'_{ij}\sin\delta_{ij}"
            r" - E'_{qi}\sum_j E'_{qj}Y'_{ij}\cos\delta_{ij}\,\omega_j",
            lambda ns: sum(
                (ns.eqp[0] * ns.eqp_dot[j] * ns.y[j] * ca.sin(ns.dl[j]) for j in nodes), SX(0)
            )
            - ns.eqp[0]
            * sum((ns.eqp[j] * ns.y[j] * ca.cos(ns.dl[j]) * ns.wj[j] for j in nodes), SX(0)),
            "R_1 = " + lat(ex.residual if ex.residual is not None else SX(0)),
            lambda ns: ca.substitute(
                ex.residual if ex.residual is not None else SX(0),
                ca.vertcat(*s.e_q_prime_dot),
                ca.vertcat(*[s.f[3 * j + 2] for j in range(s.n)]),
            ),
            "The interconnection terms alone: with absolute speeds they contain omega_0 Q_e.",
        ),
        Row(
            "4.14",
            2,
            r"v_{fi} = k_{ei}u_{fi}I_{qi} + (x_{di}-x'_{di})I_{di}I_{qi} - T'_{do_i}Q_{ei}\omega_i"
            r" - P_{mi}",
            v414,
            "v_f = " + lat(ex.v_map),
            lambda ns: _law_sys(ex, ex.v_map, s, v),
            "",
        ),
        Row(
            "4.15",
            2,
            r"u_{fi} = \frac{1}{k_{ei}I_{qi}}[v_{fi} - (x_{di}-x'_{di})I_{di}I_{qi}"
            r" + T'_{do_i}Q_{ei}\omega_i + P_{mi}]",
            lambda ns: (ns.v - ns.xdd * ns.i_d * ns.i_q + ns.t * ns.q_e * ns.w + ns.p_m) / ns.i_q,
            "E_f = k_e u_f = " + lat(ex.e_f),
            lambda ns: _law_sys(ex, ex.e_f, s, v),
            "Compared as E_f = k_e u_f.",
            True,
        ),
        Row(
            "4.16",
            4,
            r"\Delta\dot P_{e_i} = \frac{1}{T'_{do_i}}\Delta P_{e_i} + \frac{1}{T'_{do_i}}v_{f_i},"
            r"\quad v_{fi}\text{ from (4.17)}",
            lambda ns: (ns.p_e - ns.p_m) / ns.t + v417(ns) / ns.t,
            r"\Delta\dot P_e = -\frac{1}{T'_{do}}\Delta P_e + \frac{1}{T'_{do}} v_f",
            true_pe_dot,
            "Identity in u_f with v_f from (4.17).",
        ),
        Row(
            "4.17",
            2,
            r"v_{f_i} = k_{e_i}u_{f_i}I_{q_i} - (x_{d_i}-x'_{d_i})I_{d_i}I_{q_i}"
            r" + T'_{do_i}E'_{q_i}j_{q_i} - P_{m_i}",
            v417,
            "v_f = " + lat(al.v_map),
            lambda ns: _law_sys(al, al.v_map, s, v),
            "",
        ),
        Row(
            "4.18",
            2,
            r"u_{f_i} = \frac{1}{k_{e_i}I_{q_i}}[v_{f_i} + (x_{d_i}-x'_{d_i})I_{d_i}I_{q_i}"
            r" - T'_{do_i}E'_{q_i}j_{q_i} + P_{m_i}]",
            lambda ns: (ns.v + ns.xdd * ns.i_d * ns.i_q - ns.t * s.e_q_prime[0] * ns.j_q + ns.p_m)
            / ns.i_q,
            "E_f = " + lat(al.e_f),
            lambda ns: _law_sys(al, al.e_f, s, v),
            "",
            True,
        ),
        Row(
            "prop_u",
            5,
            r"u_{f_i} = \frac{1}{k_{e_i}I_{q_i}}[\hat v_{f_i} - T'_{do_i}\{E_{q_i}j_{q_i}"
            r" + (x_{d_i}-x'_{d_i})j_{d_i}I_{q_i}\} + P_{m_i}]",
            lambda ns: (ns.v - ns.t * (ns.e_q * ns.j_q + ns.xdd * ns.j_d * ns.i_q) + ns.p_m)
            / ns.i_q,
            "E_f = " + lat(pr.e_f),
            lambda ns: _law_sys(pr, pr.e_f, s, v),
            "Derived by exact linearization of y = E_q I_q.",
            True,
        ),
        Row(
            "prop_v",
            5,
            r"\hat v_{f_i} = k_{e_i}u_{f_i}I_{q_i} + T'_{do_i}[E_{q_i}j_{q_i}"
            r" + (x_{d_i}-x'_{d_i})j_{d_i}I_{q_i}] - P_{m_i}",
            vhat,
            r"\hat v_f = " + lat(pr.v_map),
            lambda ns: _law_sys(pr, pr.v_map, s, v),
            "",
        ),
        Row(
            "prop_pe",
            5,
            r"\Delta\dot P_{e_i} = -\frac{1}{T'_{do_i}}\Delta P_{e_i}"
            r" + \frac{1}{T'_{do_i}}\hat v_{f_i}\ \text{(claimed decoupled model)}",
            lambda ns: -(ns.p_e - ns.p_m) / ns.t + vhat(ns) / ns.t,
            r"\Delta\dot P_e = -\frac{\Delta P_e}{T'_{do}} + \frac{\hat v_f}{T'_{do}} + \dot r"
            r" + \frac{r}{T'_{do}},\ r = P_e - E_q I_q",
            true_pe_dot,
            "One-axis plant: the P_e loop is not exactly linear (r != 0).",
        ),
        Row(
            "prop_eqiq",
            5,
            r"\frac{d}{dt}(E_{q_i}I_{q_i}) = -\frac{E_{q_i}I_{q_i} - P_{m_i}}{T'_{do_i}}"
            r" + \frac{\hat v_{f_i}}{T'_{do_i}}",
            lambda ns: -(ns.e_q * ns.i_q - ns.p_m) / ns.t + vhat(ns) / ns.t,
            r"\frac{d}{dt}(E_q I_q)\ \text{along the one-axis plant}",
            lambda ns: s.ddt((s.e_q_prime[0] + (s.x_d[0] - s.x_d_prime[0]) * s.i_d[0]) * s.i_q[0]),
            "One-axis plant: the output E_q I_q is exactly linearized.",
        ),
    ]
    return rws


def run(lw: dict[str, laws.Law], s: NSystem) -> list[dict[str, Any]]:
    k_e, u_f, v = sym("k_e_1"), sym("u_f_1"), sym("v_f_1")
    g0 = {sym_: SX(0) for row in s.g for sym_ in row}
    gs = ca.vertcat(*g0.keys())
    # plant: E_f,1 = k_e u_f
    extra = ca.vertcat(k_e, u_f, v)
    rng = random.Random(20240)
    pts = laws._points(s, rng)
    ex_cols = ca.DM([[rng.uniform(0.5, 2.0), 0.0, rng.uniform(-3, 3)] for _ in range(N_POINTS)]).T
    # u_f consistent with the sampled E_f,1
    ef1 = pts[1][0, :]
    ex_cols[1, :] = ef1 / ex_cols[0, :]
    iq_fn = ca.Function("iq", [s.x, ca.vertcat(*s.e_f), s.params()], [s.i_q[0]]).map(N_POINTS)
    iq_v = iq_fn(*pts).full().ravel()
    out = []
    for row in rows(lw, s, v):
        readings = []
        for rname, sign, absolute in READINGS:
            ns = _ns(s, sign, absolute, k_e, u_f, v)
            diff = row.printed(ns) - row.derived(ns)
            diff = ca.substitute(diff, s.e_f[0], k_e * u_f)
            diff = ca.substitute(diff, gs, ca.DM.zeros(gs.numel()))
            fn = ca.Function("d", [s.x, ca.vertcat(*s.e_f), s.params(), extra], [diff])
            val = fn.map(N_POINTS)(*pts, ex_cols).full().ravel()
            mask = [abs(q) >= 0.2 for q in iq_v] if row.divides else [True] * N_POINTS
            vals = [abs(x) for x, m in zip(val, mask, strict=True) if m]
            if not all(math.isfinite(x) for x in vals):
                raise ArithmeticError(f"seed check {row.label}: non-finite values")
            mx = max(vals)
            # scale of the derived quantity for a relative tolerance
            fs = ca.Function(
                "s",
                [s.x, ca.vertcat(*s.e_f), s.params(), extra],
                [
                    ca.substitute(
                        ca.substitute(row.derived(ns), s.e_f[0], k_e * u_f),
                        gs,
                        ca.DM.zeros(gs.numel()),
                    )
                ],
            )
            sv = fs.map(N_POINTS)(*pts, ex_cols).full().ravel()
            scale = max([1.0] + [abs(x) for x, m in zip(sv, mask, strict=True) if m])
            readings.append(
                {
                    "convention": rname,
                    "agree": bool(mx < TOL * scale),
                    "points": len(vals),
                    "max_abs_diff": float(mx),
                }
            )
        lit = readings[0]
        agree_under = [str(r["convention"]) for r in readings if r["agree"]]
        out.append(
            {
                "equation": row.label,
                "printed": row.printed_latex,
                "derived": row.derived_latex,
                "agree": lit["agree"],
                "convention": ", ".join(agree_under) if agree_under else "none",
                "points": lit["points"],
                "max_abs_diff": lit["max_abs_diff"],
                "note": row.note,
                "erratum": row.erratum,
                "readings": readings,
            }
        )
    return out
