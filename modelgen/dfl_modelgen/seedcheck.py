"""Seed check: every printed equation (4.2)-(4.18) and the proposed law, typed in the
seed's own form, against the derived one, under several readings of the symbols.

Readings (how the printed symbols are mapped onto the consistent plant):
* ``literal``: I_d as printed in (4.7) (= -I_d of the consistent convention),
  omega absolute (omega_0 + omega_dev), lossless network Y'_ij = B_ij;
* ``I_d (4.7), deviation speeds``; ``consistent I_d, absolute speeds``;
* ``consistent``: I_d of docs/physics.md, omega = omega_dev.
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

# Corrections a reading may apply to the printed symbols (or, for ``fix``, to the printed
# form itself): I_d with the consistent sign (erratum 2), omega as the deviation
# (erratum 1 or 3, per row), the row's own slip corrected (per row).
CORR_I_D, CORR_SPEED, CORR_FIX = "i_d", "speed", "fix"
CORRECTIONS = (CORR_I_D, CORR_SPEED, CORR_FIX)
CORRECTION_TEXT = {
    CORR_I_D: "I_d with the consistent sign",
    CORR_SPEED: "omega read as the deviation",
    CORR_FIX: "printed slip corrected",
}


def reading_name(corr: frozenset[str]) -> str:
    if not corr:
        return "literal"
    if {CORR_I_D, CORR_SPEED} <= corr:
        parts = ["consistent"]
    else:
        parts = [CORRECTION_TEXT[c] for c in (CORR_I_D, CORR_SPEED) if c in corr]
    if CORR_FIX in corr:
        parts.append(CORRECTION_TEXT[CORR_FIX])
    return ", ".join(parts)


def readings_of(row: Row) -> list[frozenset[str]]:
    """Every reading of a row, fewest corrections first (ties in CORRECTIONS order)."""
    avail = [CORR_I_D, CORR_SPEED] + ([CORR_FIX] if row.fixed is not None else [])
    out = []
    for mask in range(1 << len(avail)):
        out.append(frozenset(c for k, c in enumerate(avail) if mask >> k & 1))
    return sorted(out, key=lambda c: (len(c), [CORRECTIONS.index(x) for x in sorted(c)]))


def errata_of(row: Row, corr: frozenset[str]) -> list[int]:
    """The errata a set of corrections stands for, in this row."""
    out = []
    if CORR_I_D in corr:
        out.append(2)
    if CORR_SPEED in corr and row.speed_erratum is not None:
        out.append(row.speed_erratum)
    if CORR_FIX in corr and row.fix_erratum is not None:
        out.append(row.fix_erratum)
    return sorted(out)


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
    """One printed equation against the derived one.

    ``erratum``: the suspected erratum located *in* this equation (None: the equation is
    correct as printed once the symbols are read right). ``speed_erratum``: which
    erratum the reading "omega is the deviation" corrects here (1 for the damping
    term, 3 for the DFL terms). ``fixed``: the printed form with its own slip corrected
    (``fix_erratum``). ``expect_printed`` / ``expect_fix``: what the reproduction states
    (the verdicts are computed; a test fails where they contradict these).
    """

    label: str
    erratum: int | None
    printed_latex: str
    printed: Callable[[NS], SX]
    derived_latex: str
    derived: Callable[[NS], SX]
    note: str
    divides: bool = False
    speed_erratum: int | None = None
    fixed: Callable[[NS], SX] | None = None
    fix_erratum: int | None = None
    fix_text: str = ""
    expect_printed: bool = False
    expect_fix: frozenset[str] | None = frozenset()
    kind: str = "printed"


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
            speed_erratum=1,
            expect_fix=frozenset({CORR_SPEED}),
        ),
        Row(
            "4.4",
            None,
            r"E_{q_i} = E'_{q_i} + (x_{d_i} - x'_{d_i}) I_{d_i}",
            lambda ns: ns.e_q,
            "E_q = E'_q + (x_d - x'_d) I_d  (I_d of docs/physics.md)",
            lambda ns: s.e_q_prime[0] + (s.x_d[0] - s.x_d_prime[0]) * s.i_d[0],
            "The physical definition (E_q, the EMF behind x_d, = E_f in steady state): "
            "not an erratum; it fails only with the printed (4.7) sign of I_d.",
            expect_fix=frozenset({CORR_I_D}),
        ),
        Row(
            "4.5",
            None,
            r"P_{e_i} = \sum_j E'_{q_i}E'_{q_j}Y'_{ij}\sin\delta_{ij}",
            lambda ns: ns.p_e,
            "P_e = E'_q I_q",
            lambda ns: s.e_q_prime[0] * s.i_q[0],
            "Y'_ij read as B_ij (lossless).",
            expect_printed=True,
        ),
        Row(
            "4.6",
            None,
            r"Q_{e_i} = -\sum_j E'_{q_i}E'_{q_j}Y'_{ij}\cos\delta_{ij}",
            lambda ns: ns.q_e,
            "Q_e = E'_q I_d",
            lambda ns: s.e_q_prime[0] * s.i_d[0],
            "",
            expect_printed=True,
        ),
        Row(
            "4.7",
            2,
            r"I_{d_i} = \sum_j E'_{q_j}Y'_{ij}\cos\delta_{ij} = -\frac{Q_{e_i}}{E'_{q_i}}",
            lambda ns: sum((ns.eqp[j] * ns.y[j] * ca.cos(ns.dl[j]) for j in nodes), SX(0)),
            r"I_d = \sum_j E'_{qj}(G_{ij}\sin\delta_{ij} - B_{ij}\cos\delta_{ij}) = Q_e/E'_q",
            lambda ns: s.i_d[0],
            "The printed sum is compared with the consistent I_d and with its negative.",
            expect_fix=None,
        ),
        Row(
            "4.8",
            None,
            r"I_{q_i} = \sum_j E'_{q_j}Y'_{ij}\sin\delta_{ij} = P_{e_i}/E'_{q_i}",
            lambda ns: ns.i_q,
            r"I_q = \sum_j E'_{qj}(G_{ij}\cos\delta_{ij} + B_{ij}\sin\delta_{ij})",
            lambda ns: s.i_q[0],
            "",
            expect_printed=True,
        ),
        Row(
            "4.11",
            None,
            r"\Delta\dot\delta_i = \Delta\omega_i",
            lambda ns: ns.omega_dev,
            r"\dot\delta = \Delta\omega",
            lambda ns: s.f[0],
            "",
            expect_printed=True,
        ),
        Row(
            "4.12",
            1,
            r"\Delta\dot\omega_i = -\frac{D_i}{2H_i}\omega_i - \frac{\omega_o}{2H_i}\Delta P_{e_i}",
            lambda ns: -ns.d / (2 * ns.h) * ns.w - ns.omega_0 / (2 * ns.h) * (ns.p_e - ns.p_m),
            r"\Delta\dot\omega = -\frac{D}{2H}\Delta\omega - \frac{\omega_0}{2H}\Delta P_e",
            lambda ns: s.f[1],
            "",
            speed_erratum=1,
            expect_fix=frozenset({CORR_SPEED}),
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
            speed_erratum=3,
            expect_printed=True,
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
            speed_erratum=3,
            expect_fix=frozenset({CORR_SPEED}),
        ),
        Row(
            "4.14",
            3,
            r"v_{fi} = k_{ei}u_{fi}I_{qi} + (x_{di}-x'_{di})I_{di}I_{qi} - T'_{do_i}Q_{ei}\omega_i"
            r" - P_{mi}",
            v414,
            "v_f = " + lat(ex.v_map),
            lambda ns: _law_sys(ex, ex.v_map, s, v),
            "Uses the I_d of the printed (4.7).",
            speed_erratum=3,
            expect_fix=frozenset({CORR_SPEED}),
        ),
        Row(
            "4.15",
            3,
            r"u_{fi} = \frac{1}{k_{ei}I_{qi}}[v_{fi} - (x_{di}-x'_{di})I_{di}I_{qi}"
            r" + T'_{do_i}Q_{ei}\omega_i + P_{mi}]",
            lambda ns: (ns.v - ns.xdd * ns.i_d * ns.i_q + ns.t * ns.q_e * ns.w + ns.p_m) / ns.i_q,
            "E_f = k_e u_f = " + lat(ex.e_f),
            lambda ns: _law_sys(ex, ex.e_f, s, v),
            "Compared as E_f = k_e u_f; uses the I_d of the printed (4.7).",
            True,
            speed_erratum=3,
            expect_fix=frozenset({CORR_SPEED}),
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
            fixed=lambda ns: -(ns.p_e - ns.p_m) / ns.t + v417(ns) / ns.t,
            fix_erratum=4,
            fix_text="sign of the Delta P_e/T'_do term",
            expect_fix=frozenset({CORR_I_D, CORR_FIX}),
        ),
        Row(
            "before 4.16",
            6,
            r"\dot P_{e_i} = \frac{1}{T'_{do_i}}k_{e_i}u_{f_i}I_{q_i} - \frac{1}{T'_{do_i}}P_{e_i}"
            r" - \frac{1}{T'_{do_i}}[(x_{d_i}-x'_{d_i})I_{d_i}I_{q_i} + E'_{q_i}j_{q_i}]",
            lambda ns: ns.e_f * ns.i_q / ns.t
            - ns.p_e / ns.t
            - (ns.xdd * ns.i_d * ns.i_q + ns.eqp[0] * ns.j_q) / ns.t,
            r"\dot P_e = \frac{d}{dt}(E'_q I_q)",
            true_pe_dot,
            "The line just before (4.16); the bracket belongs around (x_d - x'_d) I_d I_q only.",
            fixed=lambda ns: ns.e_f * ns.i_q / ns.t
            - ns.p_e / ns.t
            - ns.xdd * ns.i_d * ns.i_q / ns.t
            + ns.eqp[0] * ns.j_q,
            fix_erratum=6,
            fix_text="-(1/T'_do)(x_d - x'_d) I_d I_q + E'_q j_q",
            expect_fix=frozenset({CORR_I_D, CORR_FIX}),
        ),
        Row(
            "4.17",
            None,
            r"v_{f_i} = k_{e_i}u_{f_i}I_{q_i} - (x_{d_i}-x'_{d_i})I_{d_i}I_{q_i}"
            r" + T'_{do_i}E'_{q_i}j_{q_i} - P_{m_i}",
            v417,
            "v_f = " + lat(al.v_map),
            lambda ns: _law_sys(al, al.v_map, s, v),
            "",
            expect_fix=frozenset({CORR_I_D}),
        ),
        Row(
            "4.18",
            None,
            r"u_{f_i} = \frac{1}{k_{e_i}I_{q_i}}[v_{f_i} + (x_{d_i}-x'_{d_i})I_{d_i}I_{q_i}"
            r" - T'_{do_i}E'_{q_i}j_{q_i} + P_{m_i}]",
            lambda ns: (ns.v + ns.xdd * ns.i_d * ns.i_q - ns.t * s.e_q_prime[0] * ns.j_q + ns.p_m)
            / ns.i_q,
            "E_f = " + lat(al.e_f),
            lambda ns: _law_sys(al, al.e_f, s, v),
            "",
            True,
            expect_fix=frozenset({CORR_I_D}),
        ),
        Row(
            "prop_u",
            None,
            r"u_{f_i} = \frac{1}{k_{e_i}I_{q_i}}[\hat v_{f_i} - T'_{do_i}\{E_{q_i}j_{q_i}"
            r" + (x_{d_i}-x'_{d_i})j_{d_i}I_{q_i}\} + P_{m_i}]",
            lambda ns: (ns.v - ns.t * (ns.e_q * ns.j_q + ns.xdd * ns.j_d * ns.i_q) + ns.p_m)
            / ns.i_q,
            "E_f = " + lat(pr.e_f),
            lambda ns: _law_sys(pr, pr.e_f, s, v),
            "Derived by exact linearization of y = E_q I_q.",
            True,
            expect_fix=frozenset({CORR_I_D}),
        ),
        Row(
            "prop_v",
            None,
            r"\hat v_{f_i} = k_{e_i}u_{f_i}I_{q_i} + T'_{do_i}[E_{q_i}j_{q_i}"
            r" + (x_{d_i}-x'_{d_i})j_{d_i}I_{q_i}] - P_{m_i}",
            vhat,
            r"\hat v_f = " + lat(pr.v_map),
            lambda ns: _law_sys(pr, pr.v_map, s, v),
            "",
            expect_fix=frozenset({CORR_I_D}),
        ),
        Row(
            "prop_pe",
            5,
            r"\Delta\dot P_{e_i} = -\frac{1}{T'_{do_i}}\Delta P_{e_i}"
            r" + \frac{1}{T'_{do_i}}\hat v_{f_i}\ \text{(implied by the LQ state }\Delta P_{e_i}\text{)}",
            lambda ns: -(ns.p_e - ns.p_m) / ns.t + vhat(ns) / ns.t,
            r"\Delta\dot P_e = -\frac{\Delta P_e}{T'_{do}} + \frac{\hat v_f}{T'_{do}} + \dot r"
            r" + \frac{r}{T'_{do}},\ r = P_e - E_q I_q",
            true_pe_dot,
            "One-axis plant. The seed never prints this model; its LQ state Delta P_e and "
            "the claim of a decoupled linear model imply it.",
            expect_fix=None,
            kind="implied",
        ),
        Row(
            "prop_eqiq",
            5,
            r"\frac{d}{dt}(E_{q_i}I_{q_i}) = -\frac{E_{q_i}I_{q_i} - P_{m_i}}{T'_{do_i}}"
            r" + \frac{\hat v_{f_i}}{T'_{do_i}}",
            lambda ns: -(ns.e_q * ns.i_q - ns.p_m) / ns.t + vhat(ns) / ns.t,
            r"\frac{d}{dt}(E_q I_q)\ \text{along the one-axis plant}",
            lambda ns: s.ddt((s.e_q_prime[0] + (s.x_d[0] - s.x_d_prime[0]) * s.i_d[0]) * s.i_q[0]),
            "One-axis plant: the output the law does linearize (not printed in the seed).",
            expect_fix=frozenset({CORR_I_D}),
            kind="derived",
        ),
    ]
    return rws


class Sampler:
    """Evaluates printed - derived of a row at the sample points under one reading."""

    def __init__(self, lw: dict[str, laws.Law], s: NSystem) -> None:
        self.s = s
        self.k_e, self.u_f, self.v = sym("k_e_1"), sym("u_f_1"), sym("v_f_1")
        g0 = {sym_: SX(0) for row in s.g for sym_ in row}
        self.gs = ca.vertcat(*g0.keys())
        self.extra = ca.vertcat(self.k_e, self.u_f, self.v)
        rng = random.Random(20240)
        self.pts = laws._points(s, rng)
        ex_cols = ca.DM(
            [[rng.uniform(0.5, 2.0), 0.0, rng.uniform(-3, 3)] for _ in range(N_POINTS)]
        ).T
        # u_f consistent with the sampled E_f,1 (the plant's E_f,1 = k_e u_f)
        ex_cols[1, :] = self.pts[1][0, :] / ex_cols[0, :]
        self.ex_cols = ex_cols
        iq_fn = ca.Function("iq", [s.x, ca.vertcat(*s.e_f), s.params()], [s.i_q[0]])
        self.iq = iq_fn.map(N_POINTS)(*self.pts).full().ravel()

    def values(self, e: SX) -> list[float]:
        s = self.s
        e = ca.substitute(e, s.e_f[0], self.k_e * self.u_f)
        e = ca.substitute(e, self.gs, ca.DM.zeros(self.gs.numel()))
        fn = ca.Function("d", [s.x, ca.vertcat(*s.e_f), s.params(), self.extra], [e])
        return [float(x) for x in fn.map(N_POINTS)(*self.pts, self.ex_cols).full().ravel()]

    def compare(self, row: Row, corr: frozenset[str], negate: bool = False) -> dict[str, Any]:
        """max |printed -(+) derived| over the points, relative to the derived scale."""
        ns = _ns(self.s, 1 if CORR_I_D in corr else -1, CORR_SPEED not in corr, *self._kuv())
        pf = row.fixed if CORR_FIX in corr and row.fixed is not None else row.printed
        pe, de = pf(ns), row.derived(ns)
        val = self.values(pe + de if negate else pe - de)
        sv = self.values(de)
        mask = [abs(q) >= 0.2 for q in self.iq] if row.divides else [True] * N_POINTS
        vals = [abs(x) for x, m in zip(val, mask, strict=True) if m]
        if not all(math.isfinite(x) for x in vals):
            raise ArithmeticError(f"seed check {row.label}: non-finite values")
        mx = max(vals)
        scale = max([1.0] + [abs(x) for x, m in zip(sv, mask, strict=True) if m])
        return {
            "convention": reading_name(corr),
            "corrections": sorted(corr, key=CORRECTIONS.index),
            "agree": bool(mx < TOL * scale),
            "points": len(vals),
            "max_abs_diff": float(mx),
        }

    def _kuv(self) -> tuple[SX, SX, SX]:
        return self.k_e, self.u_f, self.v


def evaluate(row: Row, sm: Sampler) -> dict[str, Any]:
    """Every reading of one row, and the verdicts computed from them."""
    readings = [sm.compare(row, corr) for corr in readings_of(row)]
    lit = readings[0]
    first = next((r for r in readings if r["agree"]), None)
    fix = None if first is None else frozenset(first["corrections"])
    errata = [] if fix is None else errata_of(row, fix)
    out: dict[str, Any] = {
        "equation": row.label,
        "kind": row.kind,
        "printed": row.printed_latex,
        "derived": row.derived_latex,
        "agree": lit["agree"],
        "points": lit["points"],
        "max_abs_diff": lit["max_abs_diff"],
        "consistent": {
            "agree": first is not None,
            "corrections": [] if fix is None else sorted(fix, key=CORRECTIONS.index),
            "errata": errata,
            "reading": "none" if first is None else first["convention"],
            "points": None if first is None else first["points"],
            "max_abs_diff": None if first is None else first["max_abs_diff"],
            "text": consistent_text(row, first, readings),
        },
        "note": row.note,
        "erratum": row.erratum,
        "expected": {
            "agree": row.expect_printed,
            "corrections": None
            if row.expect_fix is None
            else sorted(row.expect_fix, key=CORRECTIONS.index),
        },
        "readings": readings,
    }
    if row.label == "4.7":
        out["negated"] = sm.compare(row, frozenset(), negate=True)
    out["matches_expectation"] = bool(lit["agree"] == row.expect_printed and fix == row.expect_fix)
    return out


def consistent_text(row: Row, first: dict[str, Any] | None, readings: list[dict[str, Any]]) -> str:
    """The consistent-reading cell: which errata make the difference, and which printed
    conventions the agreement relies on (those whose correction would break it)."""
    if first is None:
        return "no, under every reading"
    corr = frozenset(first["corrections"])
    if not corr:
        return "yes (as printed)"
    parts = []
    for c in sorted(corr, key=CORRECTIONS.index):
        if c == CORR_I_D:
            parts.append("erratum 2 ((4.7)'s I_d sign read consistently)")
        elif c == CORR_SPEED:
            parts.append(f"erratum {row.speed_erratum} (omega read as the deviation)")
        else:
            parts.append(f"erratum {row.fix_erratum} ({row.fix_text})")
    by = {frozenset(r["corrections"]): r["agree"] for r in readings}
    kept = []
    if CORR_I_D not in corr and not by.get(corr | {CORR_I_D}, True):
        kept.append("it needs I_d as printed in (4.7)")
    if CORR_SPEED not in corr and not by.get(corr | {CORR_SPEED}, True):
        kept.append("it needs absolute speeds")
    tail = f"; {', '.join(kept)}" if kept else ""
    return "yes with " + " and ".join(parts) + tail


def run(
    lw: dict[str, laws.Law],
    s: NSystem,
    rws: list[Row] | None = None,
    sm: Sampler | None = None,
) -> list[dict[str, Any]]:
    """The check of every row (``rws``: rows built with ``sm.v``, default :func:`rows`)."""
    sm = sm if sm is not None else Sampler(lw, s)
    return [evaluate(row, sm) for row in (rws if rws is not None else rows(lw, s, sm.v))]
