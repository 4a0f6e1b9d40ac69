"""DFL law derivations (existing (4.14)/(4.15), alternative (4.17)/(4.18), proposed 4.3).

For each law the pipeline
1. writes the controlled output ``y`` in local quantities and differentiates it along
   the machine equations, with a *local rate rule* for the currents (what the law may
   use: the own-frame rotation for the existing law, the measured ``j_d, j_q`` for the
   alternative and proposed laws);
2. solves the affine relation ``dy/dt = -(y - P_m)/T'_do + v_f/T'_do`` for ``E_f``;
3. checks the law on the symbolic n-machine system (n = 3 plus an infinite bus, symbolic
   G and B): the closed-loop output dynamics and the terms left uncancelled, exactly
   (normal form, :mod:`algebra`) and at random points.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass, field
from typing import Any

import casadi as ca

from . import algebra, nmachine
from .catalogue_types import Group
from .ir import Kernel, OutPort, jacobian_kernel
from .symbols import SX, Vec, sym

N_POINTS = 1000


@dataclass
class Local:
    x: Vec
    meas: Vec
    k: Vec
    p: Vec
    e_f: SX
    v: SX

    def __getattr__(self, name: str) -> SX:
        for vec in (self.x, self.meas, self.k, self.p):
            for n, s in vec.components:
                if n == name:
                    return s
        raise AttributeError(name)


def local() -> Local:
    return Local(
        Vec.of("x", "Local machine state.", ["delta", "omega_dev", "e_q_prime"]),
        Vec.of(
            "meas",
            "Local measurements: currents, their time derivatives, P_e, Q_e.",
            ["i_d", "i_q", "j_d", "j_q", "p_e", "q_e"],
        ),
        Vec.of(
            "k",
            "Outer LQ loop v = -K [delta - delta_0, omega_dev, p_e - p_m].",
            ["k_delta", "k_omega", "k_p", "delta_0"],
        ),
        Vec.of("p", "Machine parameters.", ["t_do_prime", "x_d", "x_d_prime", "k_e", "p_m"]),
        sym("e_f"),
        sym("v_f"),
    )


@dataclass
class Law:
    name: str
    title: str
    labels: list[str]
    output_name: str
    y: SX  # output in local quantities
    rate_rule: str
    y_dot_local: SX  # along the local rate rule, with e_f
    e_f: SX  # E_f(v_f, local)
    num: SX
    den: SX
    v_map: SX  # v_f(E_f, local): the inverse map ((4.14), (4.17), v_hat)
    loc: Local
    checks: dict[str, Any] = field(default_factory=dict)
    residual: SX | None = None  # in n-machine symbols (machine 1), e_q_prime_dot_j symbols
    residual_note: str = ""
    extra: list[dict[str, Any]] = field(default_factory=list)


def _y_dot(loc: Local, y: SX, di_d: SX, di_q: SX) -> SX:
    """dy/dt for y(E'_q, I_d, I_q) with dE'_q/dt from (4.3)-(4.4)."""
    e_q = loc.e_q_prime + (loc.x_d - loc.x_d_prime) * loc.i_d
    de = (loc.e_f - e_q) / loc.t_do_prime
    grad = ca.jacobian(y, ca.vertcat(loc.e_q_prime, loc.i_d, loc.i_q))
    return ca.mtimes(grad, ca.vertcat(de, di_d, di_q))


def derive(name: str, loc: Local) -> Law:
    e_q = loc.e_q_prime + (loc.x_d - loc.x_d_prime) * loc.i_d
    if name == "existing":
        y = loc.e_q_prime * loc.i_q
        # own-frame rotation only: dI_q/dt ~ (dI_q/dtheta_i) omega_i = -I_d omega_i,
        # dI_d/dt ~ I_q omega_i (established on the network in check_rotation), and
        # I_d = Q_e / E'_q
        di_d = loc.i_q * loc.omega_dev
        di_q = -(loc.q_e / loc.e_q_prime) * loc.omega_dev
        title, labels, rule = (
            "Existing decentralized law [45]",
            ["4.13", "4.14", "4.15"],
            "own-frame rotation: dI_q/dt = -(Q_e/E'_q) omega_dev (remote terms dropped)",
        )
    elif name == "alternative":
        y = loc.e_q_prime * loc.i_q
        di_d, di_q = loc.j_d, loc.j_q
        title, labels, rule = (
            "Alternative law (measured dI_q/dt)",
            ["4.16", "4.17", "4.18"],
            "measured: dI_q/dt = j_q",
        )
    elif name == "proposed":
        y = e_q * loc.i_q
        di_d, di_q = loc.j_d, loc.j_q
        title, labels, rule = (
            "Proposed law of section 4.3 (output E_q I_q)",
            ["prop"],
            "measured: dI_d/dt = j_d, dI_q/dt = j_q",
        )
    else:
        raise ValueError(name)
    yd = _y_dot(loc, y, di_d, di_q)
    a, b = algebra.coefficient(yd, loc.e_f)
    # the input gain must be I_q / T'_do (den = I_q): check exactly
    if not algebra.is_zero(a * loc.t_do_prime - loc.i_q):
        raise ArithmeticError(f"law {name}: dy/dt gain in E_f is not I_q/T'_do")
    target = (loc.v - (y - loc.p_m)) / loc.t_do_prime
    num = algebra.normal((target - b) * loc.t_do_prime)
    den = loc.i_q
    e_f = num / den
    a_v, b_v = algebra.coefficient(num, loc.v)
    if not algebra.is_zero(a_v - 1):
        raise ArithmeticError(f"law {name}: num is not v_f + ...")
    v_map = algebra.normal(loc.e_f * den - b_v)
    # exactness along the local rule
    closed = algebra.normal(ca.substitute(yd, loc.e_f, e_f) - target)
    if not algebra.is_zero(closed):
        raise ArithmeticError(f"law {name}: local closed loop is not linear")
    return Law(
        name,
        title,
        labels,
        "p_e" if name != "proposed" else "e_q_i_q",
        y,
        rule,
        yd,
        e_f,
        num,
        den,
        v_map,
        loc,
    )


def law_kernel(law: Law) -> Group:
    loc = law.loc
    v = (
        -loc.k_delta * (loc.delta - loc.delta_0)
        - loc.k_omega * loc.omega_dev
        - loc.k_p * (loc.p_e - loc.p_m)
    )
    num = ca.substitute(law.num, loc.v, v)
    base = Kernel(
        "field_voltage",
        f"{law.title}: unlimited field voltage E_f = k_e u_f = num/den (den = I_q), "
        "outer loop v = -k_delta (delta - delta_0) - k_omega omega_dev - k_p (p_e - p_m) "
        "with the measured electrical power p_e.",
        [lab for lab in law.labels if lab != "prop"],
        [loc.x, loc.meas, loc.k, loc.p],
        [OutPort("e_f", "Field voltage as [num, den].", ca.vertcat(num, law.den), ["num", "den"])],
    )
    rates = [loc.meas["j_d"], loc.meas["j_q"]]
    e_f = ca.vertcat(num, law.den)
    descriptor = {
        "trait": "control_law",
        "type_name": law.name.capitalize(),
        "measures_rates": any(bool(ca.depends_on(e_f, r)) for r in rates),
    }
    return Group(
        f"law_{law.name}",
        law.title + ". Rate rule: " + law.rate_rule + ".",
        [base, jacobian_kernel(base, "e_f", ["x", "meas"])],
        descriptor,
    )


# ----------------------------------------------------------------------------------
# checks on the n-machine system


def check_rotation(s: nmachine.NSystem) -> dict[str, Any]:
    """dI_q,i/dtheta_i = -I_d,i and dI_d,i/dtheta_i = I_q,i (own-frame rotation)."""
    ok = True
    for i in range(s.n):
        dq = s.sub_theta(ca.jacobian(s.i_q_theta[i], s.theta[i]))
        dd = s.sub_theta(ca.jacobian(s.i_d_theta[i], s.theta[i]))
        ok = ok and algebra.is_zero(dq + s.i_d[i]) and algebra.is_zero(dd - s.i_q[i])
    if not ok:
        raise ArithmeticError("own-frame rotation identity fails")
    return {"rotation": ok, "symbolic": True}


def _subs_local(law: Law, s: nmachine.NSystem, i: int, j_d: SX, j_q: SX) -> dict[str, SX]:
    p_e = s.e_q_prime[i] * s.i_q[i]
    q_e = s.e_q_prime[i] * s.i_d[i]
    return {
        "delta": s.delta[i],
        "omega_dev": s.omega[i],
        "e_q_prime": s.e_q_prime[i],
        "i_d": s.i_d[i],
        "i_q": s.i_q[i],
        "j_d": j_d,
        "j_q": j_q,
        "p_e": p_e,
        "q_e": q_e,
        "t_do_prime": s.t_do[i],
        "x_d": s.x_d[i],
        "x_d_prime": s.x_d_prime[i],
        "p_m": s.p_m[i],
        "e_f": s.e_f[i],
    }


def to_system(law: Law, expr: SX, s: nmachine.NSystem, i: int) -> SX:
    j_d = s.ddt(s.i_d[i])
    j_q = s.ddt(s.i_q[i])
    m = _subs_local(law, s, i, j_d, j_q)
    loc = law.loc
    names = [n for n in m if n not in ("e_f",)]
    src = [getattr(loc, n) for n in names] + [loc.e_f]
    dst = [m[n] for n in names] + [m["e_f"]]
    return ca.substitute(expr, ca.vertcat(*src), ca.vertcat(*dst))


def check_law_nmachine(law: Law, s: nmachine.NSystem) -> None:
    """Closed loop of ``law`` on the n-machine one-axis plant: for any field voltages
    E_f of all machines, with v_i = v_map(E_f,i, measurements) (the law is a bijection
    E_f <-> v_f), dy_i/dt + (y_i - P_m,i)/T'_i - v_i/T'_i must equal the residual."""
    out: dict[str, Any] = {}
    res_all = []
    for i in range(s.n):
        y = to_system(law, law.y, s, i)
        v = to_system(law, law.v_map, s, i)
        res = s.ddt(y) + (y - s.p_m[i]) / s.t_do[i] - v / s.t_do[i]
        res_all.append(res)
    if law.name == "alternative":
        exact = all(algebra.is_zero(r) for r in res_all)
        out["closed_loop_exact_symbolic"] = exact
        law.residual = SX(0)
        law.residual_note = "none: all interconnection terms are cancelled through j_q"
        if not exact:
            raise ArithmeticError("alternative law does not cancel everything")
    elif law.name == "existing":
        claimed = []
        for i in range(s.n):
            # remote-slot terms: dI_q,i/dE'_qj * dE'_qj/dt + dI_q,i/ddelta_j * omega_j,
            # the machine's own delta_i only through the node-j slot (theta_i held)
            iq = s.i_q_theta[i]
            r = SX(0)
            for j in range(s.n):
                r = r + ca.jacobian(iq, s.e_q_prime[j]) * s.e_q_prime_dot[j]
                r = r + ca.jacobian(iq, s.delta[j]) * s.omega[j]
            claimed.append(algebra.normal(s.sub_theta(s.e_q_prime[i] * r)))
        sub_src = ca.vertcat(*s.e_q_prime_dot)
        sub_dst = ca.vertcat(*[s.f[3 * j + 2] for j in range(s.n)])
        exact = all(
            algebra.is_zero(res_all[i] - ca.substitute(claimed[i], sub_src, sub_dst))
            for i in range(s.n)
        )
        out["closed_loop_residual_symbolic"] = exact
        if not exact:
            raise ArithmeticError("existing law residual does not match")
        law.residual = claimed[0]
        law.residual_note = (
            "E'_qi times the remote-slot part of dI_q,i/dt: remote dE'_qj/dt and "
            "omega_dev,j terms over all nodes, including the self terms G_ii E'_qi dE'_qi/dt "
            "and -B_ii E'_qi^2 omega_dev,i (node-j slot of the self pair)"
        )
    else:  # proposed on the one-axis plant: E_q I_q is exact, P_e leaves r
        exact = all(algebra.is_zero(r) for r in res_all)
        out["closed_loop_exact_symbolic"] = exact
        if not exact:
            raise ArithmeticError("proposed law does not linearize E_q I_q on the one-axis plant")
    # numeric confirmation at random points
    f = ca.Function("res", [s.x, ca.vertcat(*s.e_f), s.params()], [ca.vertcat(*res_all)])
    fm = f.map(N_POINTS)
    rng = random.Random(4242 + len(law.name))
    xs, us, ps = _points(s, rng)
    val = fm(xs, us, ps).full()
    if law.name == "existing" and law.residual is not None:
        claim = ca.vertcat(
            *[
                ca.substitute(
                    c,
                    ca.vertcat(*s.e_q_prime_dot),
                    ca.vertcat(*[s.f[3 * j + 2] for j in range(s.n)]),
                )
                for c in [law.residual]
            ]
        )
        fc = ca.Function("c", [s.x, ca.vertcat(*s.e_f), s.params()], [claim]).map(N_POINTS)
        val = val[0:1, :] - fc(xs, us, ps).full()
    out["points"] = N_POINTS
    out["max_abs_diff"] = float(abs(val).max())
    if not out["max_abs_diff"] < 1e-9:
        raise ArithmeticError(f"law {law.name}: numeric closed-loop check fails")
    law.checks["n_machine_one_axis"] = out


def _points(s: nmachine.NSystem, rng: random.Random) -> tuple[ca.DM, ca.DM, ca.DM]:
    xs, us, ps = [], [], []
    for _ in range(N_POINTS):
        x = []
        for _i in range(s.n):
            x += [rng.uniform(-math.pi, math.pi), rng.uniform(-5, 5), rng.uniform(0.6, 1.4)]
        u = [rng.uniform(0.5, 4.0) for _ in range(s.n)]
        p = [rng.uniform(2 * math.pi * 50, 2 * math.pi * 60), rng.uniform(0.9, 1.1)]
        for _i in range(s.n):
            p += [
                rng.uniform(3, 9),
                rng.uniform(1, 2.5),
                rng.uniform(0.15, 0.4),
                rng.uniform(2, 8),
                rng.uniform(0, 5),
                rng.uniform(0, 1.5),
            ]
        p += [rng.uniform(-0.5, 0.5) for _ in range(s.n * (s.n + 1))]
        p += [rng.uniform(-5, 5) for _ in range(s.n * (s.n + 1))]
        xs.append(x)
        us.append(u)
        ps.append(p)
    return ca.DM(xs).T, ca.DM(us).T, ca.DM(ps).T


def all_laws() -> tuple[list[Law], nmachine.NSystem]:
    s = nmachine.build(3)
    check_rotation(s)
    laws = []
    for name in ("existing", "alternative", "proposed"):
        law = derive(name, local())
        check_law_nmachine(law, s)
        laws.append(law)
    return laws, s


_CACHE: dict[str, Any] = {}


def cached() -> tuple[list[Law], nmachine.NSystem]:
    if "laws" not in _CACHE:
        _CACHE["laws"] = all_laws()
    return _CACHE["laws"]  # type: ignore[no-any-return]


def groups() -> list[Group]:
    laws, _ = cached()
    return [law_kernel(law) for law in laws]
