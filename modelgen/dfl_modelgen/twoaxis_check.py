"""Numeric check of the proposed law on an n-machine *two-axis* plant.

With x'_q != x'_d the network source ``e_d = E'_d + (x'_q - x'_d) I_q`` depends on the
currents, so the currents solve a linear system ``c = N(x, c)``; their time derivatives
follow from the implicit function theorem.  Everything is symbolic (CasADi ``solve``) and
evaluated at random points.
"""

from __future__ import annotations

import math
import random
from typing import Any

import casadi as ca

from . import algebra, network
from .laws import N_POINTS, Law
from .symbols import SX, sym


def check(law: Law, n: int = 3) -> dict[str, Any]:
    k = [str(i + 1) for i in range(n)]
    names = ["delta", "omega_dev", "e_q_prime", "e_d_prime"]
    xs = [[sym(f"{nm}_{i}") for nm in names] for i in k]
    pn = ["t_do_prime", "t_qo_prime", "x_d", "x_d_prime", "x_q", "x_q_prime", "h", "d", "p_m"]
    ps = [[sym(f"{nm}_{i}") for nm in pn] for i in k]
    e_f = [sym("e_f_" + i) for i in k]
    omega_0, v_inf = sym("omega_0"), sym("v_inf")
    g = [[sym(f"g_{i + 1}_{j + 1}") for j in range(n + 1)] for i in range(n)]
    b = [[sym(f"b_{i + 1}_{j + 1}") for j in range(n + 1)] for i in range(n)]
    c = SX.sym("c", 2 * n)  # [i_d_1, i_q_1, i_d_2, ...]

    def src(j: int) -> tuple[SX, SX, SX]:
        if j == n:
            return v_inf, SX(0), SX(0)
        t_do, t_qo, x_d, x_dp, x_q, x_qp, h, d, p_m = ps[j]
        return xs[j][2], xs[j][3] + (x_qp - x_dp) * c[2 * j + 1], xs[j][0]

    res = []
    for i in range(n):
        sd, sq = SX(0), SX(0)
        for j in range(n + 1):
            eq, ed, dj = src(j)
            pd, pq = network.pair_current_expr(eq, ed, xs[i][0], dj, g[i][j], b[i][j])
            sd, sq = sd + pd, sq + pq
        res += [c[2 * i] - sd, c[2 * i + 1] - sq]
    r = ca.vertcat(*res)
    jc = ca.jacobian(r, c)
    if ca.depends_on(jc, c):
        raise ArithmeticError("current equations are not linear")
    c_sol = ca.solve(jc, -ca.substitute(r, c, ca.DM.zeros(2 * n)))
    x = ca.vertcat(*[v for row in xs for v in row])
    fx = []
    outs = []
    for i in range(n):
        delta, w, eqp, edp = xs[i]
        t_do, t_qo, x_d, x_dp, x_q, x_qp, h, d, p_m = ps[i]
        i_d, i_q = c[2 * i], c[2 * i + 1]
        e_q = eqp + (x_d - x_dp) * i_d
        p_e = edp * i_d + eqp * i_q + (x_qp - x_dp) * i_d * i_q
        fx += [
            w,
            -d / (2 * h) * w + omega_0 / (2 * h) * (p_m - p_e),
            (e_f[i] - e_q) / t_do,
            (-edp + (x_q - x_qp) * i_q) / t_qo,
        ]
        outs.append((e_q * i_q, p_e, i_d, i_q, e_q))
    f = ca.vertcat(*fx)
    c_dot = -ca.solve(jc, ca.mtimes(ca.jacobian(r, x), f))
    checks = []
    loc = law.loc
    for i in range(n):
        z, p_e, i_d, i_q, e_q = outs[i]
        t_do, t_qo, x_d, x_dp, x_q, x_qp, h, d, p_m = ps[i]
        dz = ca.mtimes(ca.jacobian(z, x), f) + ca.mtimes(ca.jacobian(z, c), c_dot)
        dp = ca.mtimes(ca.jacobian(p_e, x), f) + ca.mtimes(ca.jacobian(p_e, c), c_dot)
        src_l = ca.vertcat(
            loc.e_q_prime,
            loc.i_d,
            loc.i_q,
            loc.j_d,
            loc.j_q,
            loc.t_do_prime,
            loc.x_d,
            loc.x_d_prime,
            loc.p_m,
            loc.e_f,
        )
        dst = ca.vertcat(
            xs[i][2], i_d, i_q, c_dot[2 * i], c_dot[2 * i + 1], t_do, x_d, x_dp, p_m, e_f[i]
        )
        v = ca.substitute(law.v_map, src_l, dst)
        lin_z = dz - (-(z - p_m) / t_do + v / t_do)
        rr = p_e - z
        drr = ca.mtimes(ca.jacobian(rr, x), f) + ca.mtimes(ca.jacobian(rr, c), c_dot)
        lin_p = dp - (-(p_e - p_m) / t_do + v / t_do)
        checks += [lin_z, lin_p - (drr + rr / t_do), lin_p]
    checks.append(ca.mmax(ca.fabs(c)))
    expr = ca.substitute(ca.vertcat(*checks), c, c_sol)
    pvec = ca.vertcat(
        omega_0, v_inf, *[v for row in ps for v in row], *[v for row in g + b for v in row]
    )
    npts = 2 * N_POINTS
    fn = ca.Function("two_axis_check", [x, ca.vertcat(*e_f), pvec], [expr]).map(npts)
    rng = random.Random(777)
    cols_x, cols_u, cols_p = [], [], []
    for _ in range(npts):
        xv = []
        for _i in range(n):
            xv += [
                rng.uniform(-math.pi, math.pi),
                rng.uniform(-5, 5),
                rng.uniform(0.6, 1.4),
                rng.uniform(-0.5, 0.5),
            ]
        pv = [rng.uniform(2 * math.pi * 50, 2 * math.pi * 60), rng.uniform(0.9, 1.1)]
        for _i in range(n):
            pv += [
                rng.uniform(3, 9),
                rng.uniform(0.3, 1.5),
                rng.uniform(1, 2.5),
                rng.uniform(0.15, 0.4),
                rng.uniform(0.8, 2.4),
                rng.uniform(0.2, 0.6),
                rng.uniform(2, 8),
                rng.uniform(0, 5),
                rng.uniform(0, 1.5),
            ]
        # reduced-network-like admittances: B_ii < 0, B_ij > 0, small G
        pv += [rng.uniform(-0.1, 0.3) for _ in range(n * (n + 1))]
        pv += [
            rng.uniform(-4.0, -1.5) if j == i else rng.uniform(0.2, 1.5)
            for i in range(n)
            for j in range(n + 1)
        ]
        cols_x.append(xv)
        cols_u.append([rng.uniform(0.5, 4.0) for _ in range(n)])
        cols_p.append(pv)
    val = fn(ca.DM(cols_x).T, ca.DM(cols_u).T, ca.DM(cols_p).T).full()
    # keep well-conditioned networks (currents of normal size), at least N_POINTS of them
    keep = [k for k in range(npts) if val[-1, k] < 10.0][:N_POINTS]
    if len(keep) < N_POINTS:
        raise ArithmeticError("two-axis check: too few well-conditioned sample networks")
    val = val[:-1, keep]
    lz = abs(val[0::3, :]).max()
    lp = abs(val[1::3, :]).max()
    res_mag = abs(val[2::3, :]).max()
    # the leftover r = P_e - E_q I_q on the two-axis machine, in local symbols
    e_dp, x_q, x_qp = sym("e_d_prime"), sym("x_q"), sym("x_q_prime")
    p_e_l = e_dp * loc.i_d + loc.e_q_prime * loc.i_q + (x_qp - loc.x_d_prime) * loc.i_d * loc.i_q
    e_q_l = loc.e_q_prime + (loc.x_d - loc.x_d_prime) * loc.i_d
    r_l = algebra.normal(p_e_l - e_q_l * loc.i_q)
    return {
        "points": N_POINTS,
        "e_q_i_q_max_abs_diff": float(lz),
        "p_e_residual_formula_max_abs_diff": float(lp),
        "p_e_residual_max_abs": float(res_mag),
        "r": r_l,
        "exact": bool(lz < 1e-8 and lp < 1e-8),
    }
