"""Per-machine symbolic models: classical, one-axis flux decay (4.1)-(4.4), two-axis.

Equations are written once, against named symbols; parameters live in their own
vector ``p`` (ANDES style), apart from the equations.  The machine sees the network
only through its own d-q currents ``net = [i_d, i_q]`` (convention of the physics notes:
``I_q = sum_j E'_qj (G cos d_ij + B sin d_ij)``, ``I_d = sum_j E'_qj (G sin d_ij - B cos d_ij)``).

Stator (armature) resistance ``r_a``.  Every model's source sits behind the impedance
``r_a + j x'_d`` (the network reduction's internal admittance is ``1/(r_a + j x'_d)``):
``V_t = E - (r_a + j x'_d) I_t`` in the network frame.  Mapped to the machine frame with
``X_d + j X_q = j X e^{-j delta}`` (the physics notes) this is

    V_d = E_d + x'_d I_q - r_a I_d,    V_q = E_q - x'_d I_d - r_a I_q,

with the source ``[E_q, E_d]`` = ``[E'_q, 0]`` (classical, one-axis) or
``[E'_q, E'_d + (x'_q - x'_d) I_q]`` (two-axis, so ``V_d = E'_d + x'_q I_q - r_a I_d``).
The electrical power of the swing equation is the air-gap power at that source,
``P_e = E_d I_d + E_q I_q = P_t + r_a |I|^2`` with the terminal ``P_t = V_d I_d + V_q I_q``
(checked symbolically in :func:`check_air_gap_power`); as a function of the EMFs and
currents it does not contain ``r_a``, and neither do the field equations, so ``rhs``
and the DFL laws (written in ``E'_q``, ``I_d``, ``I_q`` and their rates) are unchanged
by it: ``r_a`` reaches the dynamics through the reduced network's ``G``, ``B``.  It
enters the terminal voltage outputs and the steady state (``E' = V_t + (r_a + j x') I_t``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca

from . import algebra
from .symbols import SX, Vec


@dataclass(frozen=True)
class Eq:
    """A labelled equation ``lhs = rhs`` for the report."""

    label: str
    name: str
    lhs: str  # LaTeX of the left-hand side
    lhs_text: str
    rhs: SX
    note: str = ""


@dataclass
class Machine:
    kind: str
    x: Vec
    u: Vec | None
    net: Vec
    p: Vec
    dx: list[SX]
    dx_names: list[str]
    y: list[SX]
    y_names: list[str]
    eqs: list[Eq] = field(default_factory=list)
    # Network source [e_q, e_d] behind x'_d: "x.<state>", "p.<param>", "y.<output>", "0".
    source: tuple[str, str] = ("0", "0")
    init: Steady | None = None

    def ex(self, name: str) -> SX:
        """An output expression by name."""
        return self.y[self.y_names.index(name)]


@dataclass
class Steady:
    """Steady state at terminal voltage ``v_t`` and current ``i_t`` (network frame):
    the initial value of each state (``x0``, beside the state's equation in the model)
    and the steady-state quantities (``aux``, by name: xtask checks them against
    model-api's ``STEADY_STATE_FIELDS``)."""

    v_t: Vec
    i_t: Vec
    p: Vec
    x0: dict[str, SX]
    aux: dict[str, SX]


def _terminal(suffix: str, p_names: list[str]) -> tuple[Vec, Vec, Vec]:
    v_t = Vec.of("v_t", "Terminal voltage, network frame.", ["v_re", "v_im"], suffix)
    i_t = Vec.of(
        "i_t", "Terminal current out of the machine, network frame.", ["i_re", "i_im"], suffix
    )
    p = Vec.of("p", "Machine parameters.", p_names, suffix)
    return v_t, i_t, p


def _q_axis_angle(v_t: Vec, i_t: Vec, x: SX, r_a: SX) -> SX:
    """Angle of V_t + (r_a + j x) I_t: the q axis of a machine whose EMF sits behind
    ``r_a + j x`` (written as the lossless form plus the r_a terms, so that r_a = 0
    evaluates exactly as before)."""
    return ca.atan2(
        v_t["v_im"] + x * i_t["i_re"] + r_a * i_t["i_im"],
        v_t["v_re"] - x * i_t["i_im"] + r_a * i_t["i_re"],
    )


def _to_dq(re: SX, im: SX, delta: SX) -> tuple[SX, SX]:
    """Machine-frame (d, q) of a network phasor: X_d + j X_q = j X e^{-j delta}."""
    c, s = ca.cos(delta), ca.sin(delta)
    return re * s - im * c, re * c + im * s


def _steady(
    v_t: Vec, i_t: Vec, p: Vec, delta: SX, x_qp: SX, two_axis: bool
) -> tuple[dict[str, SX], SX, SX]:
    """The aux quantities at q-axis angle ``delta``; also (e_q_prime, e_d_prime).
    Stator: V_d = E_d + x' I_q - r_a I_d, V_q = E_q - x'_d I_d - r_a I_q (module doc)."""
    xdp, r_a = p["x_d_prime"], p["r_a"]
    i_d, i_q = _to_dq(i_t["i_re"], i_t["i_im"], delta)
    v_d, v_q = _to_dq(v_t["v_re"], v_t["v_im"], delta)
    e_q_prime = v_q + xdp * i_d + r_a * i_q
    if two_axis:
        e_d_prime = v_d - x_qp * i_q + r_a * i_d
        e_d_source = v_d - xdp * i_q + r_a * i_d
    else:
        # On the q axis by construction (v_d - x'_d i_q = 0 up to rounding).
        e_d_prime = SX(0)
        e_d_source = SX(0)
    e_q = e_q_prime + (p["x_d"] - xdp) * i_d
    p_e = e_d_prime * i_d + e_q_prime * i_q + (x_qp - xdp) * i_d * i_q
    q_e = e_q_prime * i_d - e_d_source * i_q
    aux = {
        "e_q_prime": e_q_prime,
        "e_d_prime": e_d_prime,
        "e_d_source": e_d_source,
        "e_q": e_q,
        "e_f": e_q,  # dE'_q/dt = 0
        "i_d": i_d,
        "i_q": i_q,
        "v_d": v_d,
        "v_q": v_q,
        "p_e": p_e,
        "q_e": q_e,
    }
    return aux, e_q_prime, e_d_prime


def _swing(x: Vec, p: Vec, p_e: SX) -> tuple[SX, SX]:
    """(4.1), (4.2) with the damping on the speed deviation (erratum 1)."""
    d_delta = x["omega_dev"]
    d_omega = -p["d"] / (2 * p["h"]) * x["omega_dev"] + p["omega_0"] / (2 * p["h"]) * (
        p["p_m"] - p_e
    )
    return d_delta, d_omega


def classical(suffix: str = "") -> Machine:
    x = Vec.of("x", "Machine state.", ["delta", "omega_dev"], suffix)
    net = Vec.of("net", "Machine d-q currents from the network.", ["i_d", "i_q"], suffix)
    p = Vec.of(
        "p",
        "Parameters (constant E'_q behind x'_d).",
        ["omega_0", "h", "d", "p_m", "e_q_prime"],
        suffix,
    )
    p_e = p["e_q_prime"] * net["i_q"]
    q_e = p["e_q_prime"] * net["i_d"]
    dd, dw = _swing(x, p, p_e)
    eqs = [
        Eq("4.1", "delta_dot", r"\dot\delta", "delta_dot", dd),
        Eq("4.2", "omega_dev_dot", r"\Delta\dot\omega", "omega_dev_dot", dw, "erratum 1"),
        Eq("4.5", "p_e", "P_e", "p_e", p_e),
        Eq("4.6", "q_e", "Q_e", "q_e", q_e),
    ]
    # Steady state: the EMF behind x'_d from the terminal condition (its E'_q is the
    # constant parameter; E_f is the value a flux-decay machine would need).
    v_t, i_t, pi = _terminal(suffix, ["x_d", "x_d_prime", "r_a"])
    delta0 = _q_axis_angle(v_t, i_t, pi["x_d_prime"], pi["r_a"])
    aux, _, _ = _steady(v_t, i_t, pi, delta0, pi["x_d_prime"], False)
    init = Steady(v_t, i_t, pi, {"delta": delta0, "omega_dev": SX(0)}, aux)
    return Machine(
        "classical",
        x,
        None,
        net,
        p,
        [dd, dw],
        ["delta_dot", "omega_dev_dot"],
        [p_e, q_e],
        ["p_e", "q_e"],
        eqs,
        ("p.e_q_prime", "0"),
        init,
    )


def flux_decay(suffix: str = "") -> Machine:
    x = Vec.of("x", "Machine state.", ["delta", "omega_dev", "e_q_prime"], suffix)
    u = Vec.of("u", "Field voltage E_f = k_e u_f.", ["e_f"], suffix)
    net = Vec.of("net", "Machine d-q currents from the network.", ["i_d", "i_q"], suffix)
    p = Vec.of(
        "p",
        "Machine parameters.",
        ["omega_0", "h", "d", "t_do_prime", "x_d", "x_d_prime", "p_m", "r_a"],
        suffix,
    )
    i_d, i_q, eqp = net["i_d"], net["i_q"], x["e_q_prime"]
    e_q = eqp + (p["x_d"] - p["x_d_prime"]) * i_d
    p_e = eqp * i_q
    q_e = eqp * i_d
    v_d = p["x_d_prime"] * i_q - p["r_a"] * i_d
    v_q = eqp - p["x_d_prime"] * i_d - p["r_a"] * i_q
    v_t = ca.sqrt(v_d**2 + v_q**2)
    dd, dw = _swing(x, p, p_e)
    de = (u["e_f"] - e_q) / p["t_do_prime"]
    eqs = [
        Eq("4.1", "delta_dot", r"\dot\delta", "delta_dot", dd),
        Eq(
            "4.2",
            "omega_dev_dot",
            r"\Delta\dot\omega",
            "omega_dev_dot",
            dw,
            "Damping on the speed deviation (erratum 1).",
        ),
        Eq(
            "4.3",
            "e_q_prime_dot",
            r"\dot E'_{q}",
            "e_q_prime_dot",
            (u["e_f"] - sym_eq()) / p["t_do_prime"],
        ),
        Eq("4.4", "e_q", "E_{q}", "e_q", e_q, "EMF behind x_d; equals E_f in steady state."),
        Eq("4.5", "p_e", "P_{e}", "p_e", p_e, "(4.5) = E'_q I_q, (4.8)."),
        Eq("4.6", "q_e", "Q_{e}", "q_e", q_e, "(4.6) = E'_q I_d (consistent I_d sign, erratum 2)."),
        Eq("", "v_d", "V_{d}", "v_d", v_d),
        Eq("", "v_q", "V_{q}", "v_q", v_q),
        Eq("", "v_t", "V_{t}", "v_t", v_t, "Terminal voltage magnitude."),
    ]
    # Steady state, state by state: delta on the EMF behind x'_d, no speed deviation,
    # E'_q from the terminal condition; E_f = E_q holds dE'_q/dt = 0.
    vt, it, pi = _terminal(suffix, ["x_d", "x_d_prime", "r_a"])
    delta0 = _q_axis_angle(vt, it, pi["x_d_prime"], pi["r_a"])
    aux, e_q_prime0, _ = _steady(vt, it, pi, delta0, pi["x_d_prime"], False)
    x0 = {"delta": delta0, "omega_dev": SX(0), "e_q_prime": e_q_prime0}
    return Machine(
        "flux_decay",
        x,
        u,
        net,
        p,
        [dd, dw, de],
        ["delta_dot", "omega_dev_dot", "e_q_prime_dot"],
        [p_e, q_e, e_q, v_t],
        ["p_e", "q_e", "e_q", "v_t"],
        eqs,
        ("x.e_q_prime", "0"),
        Steady(vt, it, pi, x0, aux),
    )


def sym_eq() -> SX:
    """The symbol E_q, used for printing (4.3) in the seed's own form."""
    return SX.sym("e_q")


def two_axis(suffix: str = "") -> Machine:
    x = Vec.of("x", "Machine state.", ["delta", "omega_dev", "e_q_prime", "e_d_prime"], suffix)
    u = Vec.of("u", "Field voltage E_f = k_e u_f.", ["e_f"], suffix)
    net = Vec.of("net", "Machine d-q currents from the network.", ["i_d", "i_q"], suffix)
    p = Vec.of(
        "p",
        "Machine parameters.",
        [
            "omega_0",
            "h",
            "d",
            "t_do_prime",
            "t_qo_prime",
            "x_d",
            "x_d_prime",
            "x_q",
            "x_q_prime",
            "p_m",
            "r_a",
        ],
        suffix,
    )
    i_d, i_q = net["i_d"], net["i_q"]
    eqp, edp = x["e_q_prime"], x["e_d_prime"]
    xd, xdp, xq, xqp = p["x_d"], p["x_d_prime"], p["x_q"], p["x_q_prime"]
    e_q = eqp + (xd - xdp) * i_d
    p_e = edp * i_d + eqp * i_q + (xqp - xdp) * i_d * i_q
    e_d_source = edp + (xqp - xdp) * i_q
    q_e = eqp * i_d - e_d_source * i_q
    v_d = edp + xqp * i_q - p["r_a"] * i_d
    v_q = eqp - xdp * i_d - p["r_a"] * i_q
    v_t = ca.sqrt(v_d**2 + v_q**2)
    dd, dw = _swing(x, p, p_e)
    de_q = (u["e_f"] - e_q) / p["t_do_prime"]
    de_d = (-edp + (xq - xqp) * i_q) / p["t_qo_prime"]
    eqs = [
        Eq("4.1", "delta_dot", r"\dot\delta", "delta_dot", dd, "delta is the q-axis angle."),
        Eq("4.2", "omega_dev_dot", r"\Delta\dot\omega", "omega_dev_dot", dw, "erratum 1"),
        Eq(
            "4.3",
            "e_q_prime_dot",
            r"\dot E'_{q}",
            "e_q_prime_dot",
            (u["e_f"] - sym_eq()) / p["t_do_prime"],
        ),
        Eq(
            "",
            "e_d_prime_dot",
            r"\dot E'_{d}",
            "e_d_prime_dot",
            de_d,
            "Chapter 3 (not in the seed).",
        ),
        Eq("4.4", "e_q", "E_{q}", "e_q", e_q),
        Eq("", "p_e", "P_{e}", "p_e", p_e),
        Eq("", "q_e", "Q_{e}", "q_e", q_e, "Reactive power at the source behind x'_d."),
        Eq("", "e_d_source", r"E^{s}_{d}", "e_d_source", e_d_source, "d-axis EMF behind x'_d."),
        Eq("", "v_d", "V_{d}", "v_d", v_d),
        Eq("", "v_q", "V_{q}", "v_q", v_q),
        Eq("", "v_t", "V_{t}", "v_t", v_t),
    ]
    # Steady state, state by state: delta on the q axis (angle of V_t + j x_q I_t), no
    # speed deviation, E'_q and E'_d from the terminal condition (dE'_d/dt = 0 holds:
    # E'_d = (x_q - x'_q) I_q); E_f = E_q holds dE'_q/dt = 0.
    vt, it, pi = _terminal(suffix, ["x_d", "x_d_prime", "x_q", "x_q_prime", "r_a"])
    delta0 = _q_axis_angle(vt, it, pi["x_q"], pi["r_a"])
    aux, e_q_prime0, e_d_prime0 = _steady(vt, it, pi, delta0, pi["x_q_prime"], True)
    x0 = {"delta": delta0, "omega_dev": SX(0), "e_q_prime": e_q_prime0, "e_d_prime": e_d_prime0}
    return Machine(
        "two_axis",
        x,
        u,
        net,
        p,
        [dd, dw, de_q, de_d],
        ["delta_dot", "omega_dev_dot", "e_q_prime_dot", "e_d_prime_dot"],
        [p_e, q_e, e_q, v_t, e_d_source],
        ["p_e", "q_e", "e_q", "v_t", "e_d_source"],
        eqs,
        ("x.e_q_prime", "y.e_d_source"),
        Steady(vt, it, pi, x0, aux),
    )


def check_air_gap_power(m: Machine) -> bool:
    """P_e = P_t + r_a |I|^2 symbolically, with the terminal power P_t = V_d I_d + V_q I_q
    from the model's own stator equations (``v_d``, ``v_q`` in its equation list); raises
    if not.  Models without stator outputs (classical) have nothing to check."""
    eqs = {e.name: e.rhs for e in m.eqs}
    if "v_d" not in eqs:
        return False
    i_d, i_q = m.net["i_d"], m.net["i_q"]
    p_t = eqs["v_d"] * i_d + eqs["v_q"] * i_q
    r = m.ex("p_e") - p_t - m.p["r_a"] * (i_d**2 + i_q**2)
    if not algebra.is_zero(r):
        raise ArithmeticError(f"{m.kind}: P_e is not the air-gap power P_t + r_a |I|^2")
    return True
