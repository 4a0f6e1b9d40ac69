"""The linear DFL-compensated model (4.11), (4.12), (4.16 as derived) and its (A, B)."""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from . import algebra, laws, models
from .catalogue_types import Group
from .ir import Kernel, OutPort
from .symbols import SX, Vec, sym


@dataclass
class Compensated:
    p: Vec
    z: Vec  # [d_delta, d_omega, d_p_e]
    v: SX
    dz: list[SX]
    a: SX
    b: SX


def compensated() -> Compensated:
    m = models.flux_decay()
    p = Vec.wrap(
        "p",
        "Machine parameters.",
        [(n, m.p[n]) for n in ("omega_0", "h", "d", "t_do_prime")],
    )
    z = Vec.of("z", "Deviations.", ["d_delta", "d_omega", "d_p_e"])
    v = sym("v_f")
    # (4.11), (4.12): swing equations with P_e = P_m + dP_e (omega_dev = d_omega)
    dd = ca.substitute(m.dx[0], m.x["omega_dev"], z["d_omega"])
    dw = m.dx[1]
    p_e = m.ex("p_e")
    dw = ca.substitute(dw, ca.vertcat(m.x["omega_dev"]), ca.vertcat(z["d_omega"]))
    # express P_e through dP_e: E'_q I_q -> P_m + dP_e (I_q = (P_m + dP_e)/E'_q)
    dw = ca.substitute(dw, m.net["i_q"], (m.p["p_m"] + z["d_p_e"]) / m.x["e_q_prime"])
    del p_e
    # (4.16) as derived: closed loop of the alternative law
    alt = laws.derive("alternative", laws.local())
    loc = alt.loc
    dp = (loc.v - (alt.y - loc.p_m)) / loc.t_do_prime
    dp = ca.substitute(dp, loc.i_q, (loc.p_m + z["d_p_e"]) / loc.e_q_prime)
    dp = ca.substitute(dp, ca.vertcat(loc.t_do_prime, loc.v), ca.vertcat(m.p["t_do_prime"], v))
    dz = [algebra.normal(e) for e in (dd, dw, dp)]
    f = ca.vertcat(*dz)
    a = ca.jacobian(f, z.sx)
    b = ca.jacobian(f, v)
    if ca.depends_on(ca.vertcat(ca.vec(a), b), ca.vertcat(z.sx, v)):
        raise ArithmeticError("compensated model is not linear")
    return Compensated(p, z, v, dz, a, b)


def group() -> Group:
    c = compensated()
    k = Kernel(
        "compensated_model",
        "Linear DFL-compensated model (4.11), (4.12), (4.16) as derived "
        "(d/dt dP_e = -dP_e/T'_do + v_f/T'_do, erratum 4), states "
        "[delta - delta_0, omega_dev, p_e - p_m], input v_f; A and B from CasADi jacobian.",
        ["4.11", "4.12", "4.16"],
        [c.p],
        [
            OutPort("a", "State matrix A (3x3, column-major).", c.a),
            OutPort("b", "Input matrix B.", c.b, ["d_delta", "d_omega", "d_p_e"]),
        ],
    )
    return Group("lq", "Linear model for the outer LQ design.", [k])
