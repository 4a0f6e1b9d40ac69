"""Symbolic n-machine system (one-axis machines + an infinite bus), symbolic G and B.

Machine i's currents are sums of the pair contributions of :mod:`network` over all
nodes j (machines 1..n and the infinite bus n+1 at ``V_inf /_ 0``).  Each machine's own
frame angle enters through a separate symbol ``theta_i`` so that the derivative along
the own frame rotation (the "own-speed" term) can be separated from the remote-angle
terms; ``theta_i = delta_i`` afterwards.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from . import network
from .symbols import SX, sym


@dataclass
class NSystem:
    n: int
    delta: list[SX]
    omega: list[SX]
    e_q_prime: list[SX]
    e_f: list[SX]
    e_q_prime_dot: list[SX]  # symbols standing for dE'_qj/dt (for printing residuals)
    t_do: list[SX]
    x_d: list[SX]
    x_d_prime: list[SX]
    h: list[SX]
    d: list[SX]
    p_m: list[SX]
    omega_0: SX
    v_inf: SX
    g: list[list[SX]]
    b: list[list[SX]]
    theta: list[SX]
    i_d_theta: list[SX]  # currents with own-frame angle theta_i
    i_q_theta: list[SX]
    i_d: list[SX]
    i_q: list[SX]
    x: SX  # state vector
    f: SX  # state derivative with inputs e_f

    def node_src(self, j: int) -> tuple[SX, SX]:
        """(e_q, delta) of node j (0-based; j == n is the infinite bus)."""
        if j == self.n:
            return self.v_inf, SX(0)
        return self.e_q_prime[j], self.delta[j]

    def sub_theta(self, e: SX) -> SX:
        return ca.substitute(e, ca.vertcat(*self.theta), ca.vertcat(*self.delta))

    def ddt(self, e: SX) -> SX:
        """Time derivative along the dynamics (theta_i already replaced by delta_i)."""
        return ca.mtimes(ca.jacobian(e, self.x), self.f)

    def params(self) -> SX:
        flat = [self.omega_0, self.v_inf]
        for i in range(self.n):
            flat += [
                self.t_do[i],
                self.x_d[i],
                self.x_d_prime[i],
                self.h[i],
                self.d[i],
                self.p_m[i],
            ]
        for row in self.g + self.b:
            flat += row
        return ca.vertcat(*flat)


def build(n: int = 3) -> NSystem:
    if n < 3:
        raise ValueError("the derivation needs n >= 3 machines")
    idx = [str(i + 1) for i in range(n)]
    delta = [sym("delta_" + k) for k in idx]
    omega = [sym("omega_dev_" + k) for k in idx]
    eqp = [sym("e_q_prime_" + k) for k in idx]
    e_f = [sym("e_f_" + k) for k in idx]
    eqp_dot = [sym("e_q_prime_dot_" + k) for k in idx]
    t_do = [sym("t_do_prime_" + k) for k in idx]
    x_d = [sym("x_d_" + k) for k in idx]
    x_dp = [sym("x_d_prime_" + k) for k in idx]
    h = [sym("h_" + k) for k in idx]
    d = [sym("d_" + k) for k in idx]
    p_m = [sym("p_m_" + k) for k in idx]
    omega_0 = sym("omega_0")
    v_inf = sym("v_inf")
    g = [[sym(f"g_{i + 1}_{j + 1}") for j in range(n + 1)] for i in range(n)]
    b = [[sym(f"b_{i + 1}_{j + 1}") for j in range(n + 1)] for i in range(n)]
    theta = [sym("theta_" + k) for k in idx]
    sysm = NSystem(
        n,
        delta,
        omega,
        eqp,
        e_f,
        eqp_dot,
        t_do,
        x_d,
        x_dp,
        h,
        d,
        p_m,
        omega_0,
        v_inf,
        g,
        b,
        theta,
        [],
        [],
        [],
        [],
        SX(),
        SX(),
    )
    for i in range(n):
        sd, sq = SX(0), SX(0)
        for j in range(n + 1):
            e_q, dj = sysm.node_src(j)
            # the self pair uses the own-frame symbol in the machine slot only
            pd, pq = network.pair_current_expr(e_q, SX(0), theta[i], dj, g[i][j], b[i][j])
            sd, sq = sd + pd, sq + pq
        sysm.i_d_theta.append(sd)
        sysm.i_q_theta.append(sq)
    sysm.i_d = [sysm.sub_theta(e) for e in sysm.i_d_theta]
    sysm.i_q = [sysm.sub_theta(e) for e in sysm.i_q_theta]
    fs = []
    for i in range(n):
        p_e = eqp[i] * sysm.i_q[i]
        e_q = eqp[i] + (x_d[i] - x_dp[i]) * sysm.i_d[i]
        fs += [
            omega[i],
            -d[i] / (2 * h[i]) * omega[i] + omega_0 / (2 * h[i]) * (p_m[i] - p_e),
            (e_f[i] - e_q) / t_do[i],
        ]
    sysm.x = ca.vertcat(*[v for i in range(n) for v in (delta[i], omega[i], eqp[i])])
    sysm.f = ca.vertcat(*fs)
    return sysm
