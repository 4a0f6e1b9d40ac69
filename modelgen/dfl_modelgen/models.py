"""Per-machine symbolic models: classical, one-axis flux decay (4.1)-(4.4), two-axis.

Equations are written once, against named symbols; parameters live in their own
vector ``p`` (ANDES style), apart from the equations.  The machine sees the network
only through its own d-q currents ``net = [i_d, i_q]`` (convention of docs/physics.md:
``I_q = sum_j E'_qj (G cos d_ij + B sin d_ij)``, ``I_d = sum_j E'_qj (G sin d_ij - B cos d_ij)``).

Stator (armature) resistance ``r_a``.  Every model's source sits behind the impedance
``r_a + j x'_d`` (the network reduction's internal admittance is ``1/(r_a + j x'_d)``):
``V_t = E - (r_a + j x'_d) I_t`` in the network frame.  Mapped to the machine frame with
``X_d + j X_q = j X e^{-j delta}`` (docs/physics.md) this is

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
from .symbols import SX, Vec, sym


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
    # Network source [e_q, e_d] behind r_a + j x (x: the MachineData field named by
    # ``source_reactance``): "x.<state>", "p.<param>", "y.<output>" (affine in the states
    # and currents), "s.<output>" (affine in the states alone, no currents) or "0".
    source: tuple[str, str] = ("0", "0")
    init: Steady | None = None
    source_reactance: str = "x_d_prime"
    # The steady state refined by Newton's method in (states, e_f) (GENROU, GENSAL).
    newton: SteadyNewton | None = None
    # Sampling ranges of the IR check points for names whose default range does not fit.
    ranges: dict[str, tuple[float, float]] = field(default_factory=dict)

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


@dataclass
class SteadyNewton:
    """The steady state as the root of ``r(z) = 0`` in the unknowns ``z`` = (states, e_f)
    at the terminal voltage ``v_t`` and current ``i_t``: every state derivative but the
    speed's (``P_m`` is set to ``P_e`` afterwards) and the two stator equations, with the
    network currents ``net`` = the machine-frame ``i_t`` at ``delta``; ``aux`` the
    steady-state quantities as functions of ``z``."""

    z: Vec
    v_t: Vec
    i_t: Vec
    p: Vec
    r: list[SX]
    r_names: list[str]
    aux: dict[str, SX]


# Added under the square root of |V_t|^2: far below the rounding of any working voltage
# (|V_t| is unchanged to the last bit above 1e-4 p.u.), it keeps d|V_t|/dV finite at a
# bolted fault on the machine's terminals, where |V_t| = 0 and the plain derivative is
# 0/0 (an exciter's voltage transducer reads |V_t|).
V_T_FLOOR_SQ = 1e-24


def terminal_angle(delta: SX, v_d: SX, v_q: SX) -> SX:
    """Angle of the terminal voltage in the network frame (the frame of the load-flow bus
    angles): ``V = (v_d + j v_q) e^{j (delta - pi/2)}`` (:func:`_to_dq`), so ``arg V =
    delta + atan2(v_q, v_d) - pi/2``, written ``delta + atan2(-v_d, v_q)`` (the same modulo
    2 pi): the branch cut lies where the voltage opposes the q axis, far from any
    operating point, and the angle follows the unwrapped rotor angle ``delta``. At zero
    terminal voltage (``V_d^2 + V_q^2 <= V_T_FLOOR_SQ``: a bolted fault on the machine's
    own bus) the angle is undefined; there it is ``delta``, the q axis's direction, with
    zero derivatives in ``v_d``, ``v_q`` (a bus-frequency filter reading it sees the step,
    as ANDES's BusFreq sees a faulted bus's angle jump)."""
    return delta + ca.if_else(v_d * v_d + v_q * v_q > V_T_FLOOR_SQ, ca.atan2(-v_d, v_q), 0.0, True)


def terminal_angle_eq(delta: SX) -> Eq:
    """The derived equation of the output ``theta_t`` (:func:`terminal_angle` of the
    outputs ``v_d``, ``v_q``), the same in every machine model that has them."""
    return Eq(
        "",
        "theta_t",
        r"\theta_{t}",
        "theta_t",
        terminal_angle(delta, sym("v_d"), sym("v_q")),
        "Terminal voltage angle (network frame; the load-flow bus angle at rest).",
    )


def terminal_magnitude(v_d: SX, v_q: SX) -> SX:
    """|V_t| = sqrt(V_d^2 + V_q^2 + V_T_FLOOR_SQ): exact to rounding, differentiable at 0."""
    return ca.sqrt(v_d**2 + v_q**2 + V_T_FLOOR_SQ)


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
        "e_q_source": e_q_prime,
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
    v_t = terminal_magnitude(v_d, v_q)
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
        terminal_angle_eq(x["delta"]),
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
        [p_e, q_e, e_q, v_t, terminal_angle(x["delta"], v_d, v_q)],
        ["p_e", "q_e", "e_q", "v_t", "theta_t"],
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
    v_t = terminal_magnitude(v_d, v_q)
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
        terminal_angle_eq(x["delta"]),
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
        [p_e, q_e, e_q, v_t, e_d_source, terminal_angle(x["delta"], v_d, v_q)],
        ["p_e", "q_e", "e_q", "v_t", "e_d_source", "theta_t"],
        eqs,
        ("x.e_q_prime", "y.e_d_source"),
        Steady(vt, it, pi, x0, aux),
    )


# ---------------------------------------------------------------------------------------
# Subtransient models (PSS/E GENROU, GENSAL), in ANDES 2.0's and OpenIPSL's equations.
#
# Both take X''_q = X''_d (as PSS/E does), so the network sees the subtransient flux
# (psi''_d, psi''_q) behind the one impedance r_a + j X''_d:
#     V_d = psi''_q + X''_d I_q - r_a I_d,    V_q = psi''_d - X''_d I_d - r_a I_q,
# i.e. the source [E_q, E_d] = [psi''_d, psi''_q] of the module docstring (the d-axis
# flux psi''_d drives the q-axis voltage).  The stator has no speed-voltage terms (ANDES
# ``Flux0``), and the air-gap power is P_e = psi''_d I_q + psi''_q I_d (ANDES ``te``).
# Saturation is PSS/E's quadratic one, S(1.0) and S(1.2) given (ANDES ``ExcQuadSat``).

SUBTRANSIENT_RANGES: dict[str, tuple[float, float]] = {
    # x_l < X''_d < X'_d < X'_q < X_q, X_d (sampled so that every ordering holds).
    "x_l": (0.05, 0.12),
    "x_d_dprime": (0.15, 0.25),
    "x_d_prime": (0.28, 0.4),
    "x_q_prime": (0.45, 0.7),
    "x_d": (1.0, 2.2),
    "x_q": (0.9, 2.0),
    "t_do_dprime": (0.02, 0.08),
    "t_qo_dprime": (0.02, 0.1),
    "s_1_0": (0.02, 0.15),
    "s_1_2": (0.2, 0.6),
    "e_q_prime": (0.8, 1.3),
    "e_d_prime": (-0.5, 0.5),
    "psi_kd": (0.7, 1.2),
    "psi_kq": (-0.6, 0.6),
    "psi_q_dprime": (-0.6, 0.6),
}


def quadratic_saturation(s_1_0: SX, s_1_2: SX) -> tuple[SX, SX]:
    """PSS/E's quadratic saturation S(E) = B (E - A)^2 / E through (1.0, S(1.0)) and
    (1.2, S(1.2)) (ANDES ``ExcQuadSat``): a = sqrt(S(1.0) / (1.2 S(1.2))),
    A = 1.2 - (1.0 - 1.2) / (a - 1), B = 1.2 S(1.2) (a - 1)^2 / (1.0 - 1.2)^2.
    S(1.0) = 0 gives B = 0 (no saturation, as ANDES and PSS/E); S(1.2) = 0 (then also
    S(1.0) = 0, case validation) is kept finite by ANDES's correction of the zero."""
    den = 1.2 * s_1_2 + (1 - ca.sign(s_1_2))
    a = ca.sqrt(s_1_0 / den)
    sat_a = 1.2 - (1.0 - 1.2) / (a - 1)
    sat_b = ca.sign(s_1_0) * 1.2 * s_1_2 * (a - 1) ** 2 / (1.0 - 1.2) ** 2
    return sat_a, sat_b


def saturation(e: SX, sat_a: SX, sat_b: SX) -> SX:
    """S_e(e) = B (e - A)^2 / e above A, 0 below: ``max(e - A, 0)^2`` keeps it C1 at A
    (no event).  Written ``((t + |t|) / 2)^2`` with t = e - A, which is max(t, 0)^2
    exactly, so that its derivative ``(t + |t|)/2 (1 + sign t)`` stays in the IR's ops
    (CasADi differentiates ``fmax`` into a comparison)."""
    t = e - sat_a
    return sat_b * ((t + ca.fabs(t)) / 2) ** 2 / e


def _subtransient_params(extra: list[str]) -> list[str]:
    return ["omega_0", "h", "d", "p_m", "r_a", "x_d", "x_q", "x_d_prime"] + extra


def _newton(m: Machine, suffix: str, v_d_name: str = "v_d", v_q_name: str = "v_q") -> SteadyNewton:
    """The steady-state residual of model ``m`` in z = (states, e_f) at (v_t, i_t): every
    state derivative except the speed's, and V_d, V_q of the stator equals the load
    flow's; the model's own expressions with net = the machine-frame i_t at delta."""
    assert m.u is not None
    vt, it, _ = _terminal(suffix, [])
    z = Vec.wrap(
        "z",
        "Steady-state unknowns: the states, then the field voltage e_f.",
        list(m.x.components) + [("e_f", m.u["e_f"])],
    )
    delta = m.x["delta"]
    i_d, i_q = _to_dq(it["i_re"], it["i_im"], delta)
    v_d, v_q = _to_dq(vt["v_re"], vt["v_im"], delta)
    sub_from = ca.vertcat(m.net["i_d"], m.net["i_q"])
    sub_to = ca.vertcat(i_d, i_q)

    def at(e: SX) -> SX:
        return ca.substitute(e, sub_from, sub_to)

    rows, names = [], []
    for e, n in zip(m.dx, m.dx_names, strict=True):
        if n == "omega_dev_dot":
            continue
        rows.append(at(e))
        names.append(n)
    rows += [at(m.ex(v_d_name)) - v_d, at(m.ex(v_q_name)) - v_q]
    names += ["v_d", "v_q"]
    swing_only = {"omega_0", "h", "d", "p_m"}
    p = Vec.wrap(
        "p",
        "Machine parameters.",
        [(n, m.p[n]) for n in m.p.names if n not in swing_only],
    )
    src = [m.ex(s[2:]) if s[:2] in ("y.", "s.") else m.x[s[2:]] for s in m.source]
    aux = {
        "e_q_prime": m.x["e_q_prime"],
        "e_d_prime": m.x["e_d_prime"] if "e_d_prime" in m.x.names else SX(0),
        "e_q_source": at(src[0]),
        "e_d_source": at(src[1]),
        "e_q": at(m.ex("e_q")),
        "e_f": m.u["e_f"],
        "i_d": i_d,
        "i_q": i_q,
        "v_d": v_d,
        "v_q": v_q,
        "p_e": at(m.ex("p_e")),
        "q_e": at(m.ex("q_e")),
    }
    return SteadyNewton(z, vt, it, p, rows, names, aux)


def genrou(suffix: str = "") -> Machine:
    """PSS/E GENROU (round rotor, subtransient, quadratic saturation of |psi''|), the
    equations of ANDES 2.0 ``GENROU`` (``Flux0`` stator) with X''_q = X''_d.

    States: delta, omega_dev, e_q_prime (E'_q, ANDES e1q), e_d_prime (E'_d, e1d),
    psi_kd (d-axis damper flux, ANDES e2d, OpenIPSL PSIkd), psi_kq (q-axis damper flux,
    ANDES e2q, OpenIPSL PSIkq)."""
    x = Vec.of(
        "x",
        "Machine state.",
        ["delta", "omega_dev", "e_q_prime", "e_d_prime", "psi_kd", "psi_kq"],
        suffix,
    )
    u = Vec.of("u", "Field voltage E_f (PSS/E EFD).", ["e_f"], suffix)
    net = Vec.of("net", "Machine d-q currents from the network.", ["i_d", "i_q"], suffix)
    p = Vec.of(
        "p",
        "Machine parameters.",
        _subtransient_params(
            [
                "x_q_prime",
                "x_d_dprime",
                "x_l",
                "t_do_prime",
                "t_qo_prime",
                "t_do_dprime",
                "t_qo_dprime",
                "s_1_0",
                "s_1_2",
            ]
        ),
        suffix,
    )
    i_d, i_q = net["i_d"], net["i_q"]
    eqp, edp, pkd, pkq = x["e_q_prime"], x["e_d_prime"], x["psi_kd"], x["psi_kq"]
    xd, xq, xd1, xq1 = p["x_d"], p["x_q"], p["x_d_prime"], p["x_q_prime"]
    xd2, xl, r_a = p["x_d_dprime"], p["x_l"], p["r_a"]
    # ANDES's gamma_d1, gamma_q1, gamma_d2, gamma_q2, gamma_qd (X''_q = X''_d).
    gd1 = (xd2 - xl) / (xd1 - xl)
    gq1 = (xd2 - xl) / (xq1 - xl)
    gd2 = (xd1 - xd2) / (xd1 - xl) ** 2
    gq2 = (xq1 - xd2) / (xq1 - xl) ** 2
    gqd = (xq - xl) / (xd - xl)
    psi_dd = gd1 * eqp + gd2 * (xd1 - xl) * pkd
    psi_qd = gq1 * edp + (1 - gq1) * pkq
    psi = ca.sqrt(psi_dd**2 + psi_qd**2)
    sat_a, sat_b = quadratic_saturation(p["s_1_0"], p["s_1_2"])
    s_e = saturation(psi, sat_a, sat_b)
    xad_ifd = eqp + (xd - xd1) * (gd1 * i_d - gd2 * pkd + gd2 * eqp) + s_e * psi_dd
    xaq_i1q = edp + (xq - xq1) * (gq2 * edp - gq2 * pkq - gq1 * i_q) + s_e * psi_qd * gqd
    v_d = psi_qd + xd2 * i_q - r_a * i_d
    v_q = psi_dd - xd2 * i_d - r_a * i_q
    v_t = terminal_magnitude(v_d, v_q)
    p_e = psi_dd * i_q + psi_qd * i_d
    q_e = psi_dd * i_d - psi_qd * i_q
    dd, dw = _swing(x, p, p_e)
    de_q = (u["e_f"] - xad_ifd) / p["t_do_prime"]
    de_d = -xaq_i1q / p["t_qo_prime"]
    dpkd = (-pkd + eqp - (xd1 - xl) * i_d) / p["t_do_dprime"]
    dpkq = (-pkq + edp + (xq1 - xl) * i_q) / p["t_qo_dprime"]
    # Display symbols for the report.
    s_psi_dd, s_psi_qd, s_psi = sym("psi_d_dprime"), sym("psi_q_dprime"), sym("psi_dprime")
    s_se, s_a, s_b, s_xad = sym("s_e"), sym("sat_a"), sym("sat_b"), sym("xad_ifd")
    s_xaq = sym("xaq_i1q")
    g1d = sym("x_d_dprime") - sym("x_l")
    eqs = [
        Eq("4.1", "delta_dot", r"\dot\delta", "delta_dot", dd, "delta is the q-axis angle."),
        Eq("4.2", "omega_dev_dot", r"\Delta\dot\omega", "omega_dev_dot", dw, "erratum 1"),
        Eq(
            "",
            "e_q_prime_dot",
            r"\dot E'_{q}",
            "e_q_prime_dot",
            (u["e_f"] - s_xad) / p["t_do_prime"],
            "ANDES e1q.",
        ),
        Eq("", "e_d_prime_dot", r"\dot E'_{d}", "e_d_prime_dot", -s_xaq / p["t_qo_prime"]),
        Eq("", "psi_kd_dot", r"\dot\psi_{kd}", "psi_kd_dot", dpkd, "ANDES e2d."),
        Eq("", "psi_kq_dot", r"\dot\psi_{kq}", "psi_kq_dot", dpkq, "ANDES e2q."),
        Eq(
            "",
            "psi_d_dprime",
            r"\psi''_{d}",
            "psi_d_dprime",
            (g1d * eqp + (xd1 - xd2) * pkd) / (xd1 - xl),
            "q-axis source behind r_a + j x''_d.",
        ),
        Eq(
            "",
            "psi_q_dprime",
            r"\psi''_{q}",
            "psi_q_dprime",
            (g1d * edp + (xq1 - xd2) * pkq) / (xq1 - xl),
            "d-axis source behind r_a + j x''_d (x''_q = x''_d).",
        ),
        Eq("", "psi_dprime", r"|\psi''|", "psi_dprime", ca.sqrt(s_psi_dd**2 + s_psi_qd**2)),
        Eq(
            "",
            "sat_a",
            "A_{s}",
            "sat_a",
            sat_a,
            "Quadratic saturation through (1.0, S(1.0)), (1.2, S(1.2)) (ANDES ExcQuadSat).",
        ),
        Eq("", "sat_b", "B_{s}", "sat_b", sat_b),
        Eq(
            "",
            "s_e",
            "S_{e}",
            "s_e",
            saturation(s_psi, s_a, s_b),
            "B (|psi''| - A)^2 / |psi''| above A, else 0.",
        ),
        Eq(
            "",
            "xad_ifd",
            "X_{ad} I_{fd}",
            "xad_ifd",
            eqp + (xd - xd1) * (gd1 * i_d - gd2 * pkd + gd2 * eqp) + s_se * s_psi_dd,
            "Field current in PSS/E's base (ANDES XadIfd); E_f in steady state.",
        ),
        Eq(
            "",
            "xaq_i1q",
            "X_{aq} I_{1q}",
            "xaq_i1q",
            edp + (xq - xq1) * (gq2 * edp - gq2 * pkq - gq1 * i_q) + s_se * s_psi_qd * gqd,
        ),
        Eq("", "p_e", "P_{e}", "p_e", s_psi_dd * i_q + s_psi_qd * i_d, "Air-gap power (ANDES te)."),
        Eq("", "q_e", "Q_{e}", "q_e", s_psi_dd * i_d - s_psi_qd * i_q),
        Eq("", "v_d", "V_{d}", "v_d", s_psi_qd + xd2 * i_q - r_a * i_d),
        Eq("", "v_q", "V_{q}", "v_q", s_psi_dd - xd2 * i_d - r_a * i_q),
        Eq("", "v_t", "V_{t}", "v_t", ca.sqrt(sym("v_d") ** 2 + sym("v_q") ** 2)),
        terminal_angle_eq(x["delta"]),
    ]
    y_names = [
        "p_e",
        "q_e",
        "e_q",
        "v_t",
        "v_d",
        "v_q",
        "xad_ifd",
        "psi_d_dprime",
        "psi_q_dprime",
        "s_e",
        "theta_t",
    ]
    # E_q: the field equation's counterpart of E_f (T'_do dE'_q/dt = E_f - E_q), the
    # one-axis E_q; here X_ad I_fd.
    y = [p_e, q_e, xad_ifd, v_t, v_d, v_q, xad_ifd, psi_dd, psi_qd, s_e]
    y.append(terminal_angle(x["delta"], v_d, v_q))
    m = Machine(
        "genrou",
        x,
        u,
        net,
        p,
        [dd, dw, de_q, de_d, dpkd, dpkq],
        [
            "delta_dot",
            "omega_dev_dot",
            "e_q_prime_dot",
            "e_d_prime_dot",
            "psi_kd_dot",
            "psi_kq_dot",
        ],
        y,
        y_names,
        eqs,
        ("s.psi_d_dprime", "s.psi_q_dprime"),
        source_reactance="x_d_dprime",
        ranges=SUBTRANSIENT_RANGES,
    )
    # Steady state in closed form (ANDES/OpenIPSL): psi'' = V_t + (r_a + j X''_d) I_t
    # is known from the terminal condition, so S_e(|psi''|) is; then dE'_d/dt = 0 with
    # the damper fluxes at rest gives psi''_q (1 + S_e gamma_qd) = (X_q - X''_d) I_q,
    # whose root is delta = arg(k psi'' + j (X_q - X''_d) I_t), k = 1 + S_e gamma_qd.
    # This is exact (the saturation depends on |psi''| only); the generated steady
    # state still refines it by Newton's method on the residual (SteadyNewton).
    sp = ["x_d", "x_q", "x_d_prime", "x_q_prime", "x_d_dprime", "x_l", "r_a", "s_1_0", "s_1_2"]
    vt, it, pi = _terminal(suffix, sp)
    xd2s = pi["x_d_dprime"]
    psi_re = vt["v_re"] + pi["r_a"] * it["i_re"] - xd2s * it["i_im"]
    psi_im = vt["v_im"] + pi["r_a"] * it["i_im"] + xd2s * it["i_re"]
    psi_abs = ca.sqrt(psi_re**2 + psi_im**2)
    sa, sb = quadratic_saturation(pi["s_1_0"], pi["s_1_2"])
    se0 = saturation(psi_abs, sa, sb)
    k = 1 + se0 * (pi["x_q"] - pi["x_l"]) / (pi["x_d"] - pi["x_l"])
    c = pi["x_q"] - xd2s
    delta0 = ca.atan2(k * psi_im + c * it["i_re"], k * psi_re - c * it["i_im"])
    i_d0, i_q0 = _to_dq(it["i_re"], it["i_im"], delta0)
    v_d0, v_q0 = _to_dq(vt["v_re"], vt["v_im"], delta0)
    psi_qd0, psi_dd0 = _to_dq(psi_re, psi_im, delta0)
    e_q_prime0 = psi_dd0 + (pi["x_d_prime"] - xd2s) * i_d0
    e_d_prime0 = psi_qd0 - (pi["x_q_prime"] - xd2s) * i_q0
    pkd0 = e_q_prime0 - (pi["x_d_prime"] - pi["x_l"]) * i_d0
    pkq0 = e_d_prime0 + (pi["x_q_prime"] - pi["x_l"]) * i_q0
    e_f0 = e_q_prime0 + (pi["x_d"] - pi["x_d_prime"]) * i_d0 + se0 * psi_dd0
    x0 = {
        "delta": delta0,
        "omega_dev": SX(0),
        "e_q_prime": e_q_prime0,
        "e_d_prime": e_d_prime0,
        "psi_kd": pkd0,
        "psi_kq": pkq0,
    }
    aux = {
        "e_q_prime": e_q_prime0,
        "e_d_prime": e_d_prime0,
        "e_q_source": psi_dd0,
        "e_d_source": psi_qd0,
        "e_q": e_f0,
        "e_f": e_f0,
        "i_d": i_d0,
        "i_q": i_q0,
        "v_d": v_d0,
        "v_q": v_q0,
        "p_e": psi_dd0 * i_q0 + psi_qd0 * i_d0,
        "q_e": psi_dd0 * i_d0 - psi_qd0 * i_q0,
    }
    m.init = Steady(vt, it, pi, x0, aux)
    m.newton = _newton(m, suffix)
    return m


def gensal(suffix: str = "") -> Machine:
    """PSS/E GENSAL (salient pole: no q-axis transient circuit, quadratic saturation on
    the d axis only, of E'_q), in OpenIPSL's verified equations (ANDES 2.0 has no
    GENSAL), X''_q = X''_d.

    States: delta, omega_dev, e_q_prime (E'_q), psi_kd (d-axis damper flux),
    psi_q_dprime (the q-axis subtransient flux psi''_q, OpenIPSL PSIppq)."""
    x = Vec.of(
        "x",
        "Machine state.",
        ["delta", "omega_dev", "e_q_prime", "psi_kd", "psi_q_dprime"],
        suffix,
    )
    u = Vec.of("u", "Field voltage E_f (PSS/E EFD).", ["e_f"], suffix)
    net = Vec.of("net", "Machine d-q currents from the network.", ["i_d", "i_q"], suffix)
    p = Vec.of(
        "p",
        "Machine parameters.",
        _subtransient_params(
            ["x_d_dprime", "x_l", "t_do_prime", "t_do_dprime", "t_qo_dprime", "s_1_0", "s_1_2"]
        ),
        suffix,
    )
    i_d, i_q = net["i_d"], net["i_q"]
    eqp, pkd, pqd = x["e_q_prime"], x["psi_kd"], x["psi_q_dprime"]
    xd, xq, xd1 = p["x_d"], p["x_q"], p["x_d_prime"]
    xd2, xl, r_a = p["x_d_dprime"], p["x_l"], p["r_a"]
    k1d = (xd1 - xd2) * (xd - xd1) / (xd1 - xl) ** 2
    k3d = (xd2 - xl) / (xd1 - xl)
    k4d = (xd1 - xd2) / (xd1 - xl)
    psi_dd = k3d * eqp + k4d * pkd
    sat_a, sat_b = quadratic_saturation(p["s_1_0"], p["s_1_2"])
    s_e = saturation(eqp, sat_a, sat_b)
    xad_ifd = k1d * (eqp - pkd - (xd1 - xl) * i_d) + (xd - xd1) * i_d + (1 + s_e) * eqp
    v_d = pqd + xd2 * i_q - r_a * i_d
    v_q = psi_dd - xd2 * i_d - r_a * i_q
    v_t = terminal_magnitude(v_d, v_q)
    p_e = psi_dd * i_q + pqd * i_d
    q_e = psi_dd * i_d - pqd * i_q
    dd, dw = _swing(x, p, p_e)
    de_q = (u["e_f"] - xad_ifd) / p["t_do_prime"]
    dpkd = (eqp - pkd - (xd1 - xl) * i_d) / p["t_do_dprime"]
    dpqd = (-pqd + (xq - xd2) * i_q) / p["t_qo_dprime"]
    s_psi_dd, s_se, s_xad = sym("psi_d_dprime"), sym("s_e"), sym("xad_ifd")
    eqs = [
        Eq("4.1", "delta_dot", r"\dot\delta", "delta_dot", dd, "delta is the q-axis angle."),
        Eq("4.2", "omega_dev_dot", r"\Delta\dot\omega", "omega_dev_dot", dw, "erratum 1"),
        Eq(
            "",
            "e_q_prime_dot",
            r"\dot E'_{q}",
            "e_q_prime_dot",
            (u["e_f"] - s_xad) / p["t_do_prime"],
        ),
        Eq("", "psi_kd_dot", r"\dot\psi_{kd}", "psi_kd_dot", dpkd),
        Eq(
            "",
            "psi_q_dprime_dot",
            r"\dot\psi''_{q}",
            "psi_q_dprime_dot",
            dpqd,
            "d-axis source behind r_a + j x''_d (x''_q = x''_d).",
        ),
        Eq(
            "",
            "psi_d_dprime",
            r"\psi''_{d}",
            "psi_d_dprime",
            ((xd2 - xl) * eqp + (xd1 - xd2) * pkd) / (xd1 - xl),
            "q-axis source behind r_a + j x''_d.",
        ),
        Eq("", "sat_a", "A_{s}", "sat_a", sat_a, "ANDES ExcQuadSat, as for GENROU."),
        Eq("", "sat_b", "B_{s}", "sat_b", sat_b),
        Eq(
            "",
            "s_e",
            "S_{e}",
            "s_e",
            saturation(eqp, sym("sat_a"), sym("sat_b")),
            "Saturation of E'_q (d axis only; OpenIPSL GENSAL).",
        ),
        Eq(
            "",
            "xad_ifd",
            "X_{ad} I_{fd}",
            "xad_ifd",
            k1d * (eqp - pkd - (xd1 - xl) * i_d) + (xd - xd1) * i_d + (1 + s_se) * eqp,
            "Field current in PSS/E's base; E_f in steady state.",
        ),
        Eq("", "p_e", "P_{e}", "p_e", s_psi_dd * i_q + pqd * i_d, "Air-gap power."),
        Eq("", "q_e", "Q_{e}", "q_e", s_psi_dd * i_d - pqd * i_q),
        Eq("", "v_d", "V_{d}", "v_d", pqd + xd2 * i_q - r_a * i_d),
        Eq("", "v_q", "V_{q}", "v_q", s_psi_dd - xd2 * i_d - r_a * i_q),
        Eq("", "v_t", "V_{t}", "v_t", ca.sqrt(sym("v_d") ** 2 + sym("v_q") ** 2)),
        terminal_angle_eq(x["delta"]),
    ]
    y_names = [
        "p_e",
        "q_e",
        "e_q",
        "v_t",
        "v_d",
        "v_q",
        "xad_ifd",
        "psi_d_dprime",
        "s_e",
        "theta_t",
    ]
    y = [p_e, q_e, xad_ifd, v_t, v_d, v_q, xad_ifd, psi_dd, s_e]
    y.append(terminal_angle(x["delta"], v_d, v_q))
    m = Machine(
        "gensal",
        x,
        u,
        net,
        p,
        [dd, dw, de_q, dpkd, dpqd],
        ["delta_dot", "omega_dev_dot", "e_q_prime_dot", "psi_kd_dot", "psi_q_dprime_dot"],
        y,
        y_names,
        eqs,
        ("s.psi_d_dprime", "x.psi_q_dprime"),
        source_reactance="x_d_dprime",
        ranges=SUBTRANSIENT_RANGES,
    )
    # Steady state in closed form (OpenIPSL): psi''_q = (X_q - X''_d) I_q puts the q
    # axis on psi'' + j (X_q - X''_d) I_t, psi'' = V_t + (r_a + j X''_d) I_t (no
    # saturation on the q axis, so this is exact); E'_q = psi''_d + (X'_d - X''_d) I_d,
    # E_f = X_ad I_fd with S_e(E'_q).  Refined by Newton's method as for GENROU.
    sp = ["x_d", "x_q", "x_d_prime", "x_d_dprime", "x_l", "r_a", "s_1_0", "s_1_2"]
    vt, it, pi = _terminal(suffix, sp)
    xd2s = pi["x_d_dprime"]
    psi_re = vt["v_re"] + pi["r_a"] * it["i_re"] - xd2s * it["i_im"]
    psi_im = vt["v_im"] + pi["r_a"] * it["i_im"] + xd2s * it["i_re"]
    c = pi["x_q"] - xd2s
    delta0 = ca.atan2(psi_im + c * it["i_re"], psi_re - c * it["i_im"])
    i_d0, i_q0 = _to_dq(it["i_re"], it["i_im"], delta0)
    v_d0, v_q0 = _to_dq(vt["v_re"], vt["v_im"], delta0)
    psi_qd0, psi_dd0 = _to_dq(psi_re, psi_im, delta0)
    e_q_prime0 = psi_dd0 + (pi["x_d_prime"] - xd2s) * i_d0
    pkd0 = e_q_prime0 - (pi["x_d_prime"] - pi["x_l"]) * i_d0
    sa, sb = quadratic_saturation(pi["s_1_0"], pi["s_1_2"])
    e_f0 = (1 + saturation(e_q_prime0, sa, sb)) * e_q_prime0 + (pi["x_d"] - pi["x_d_prime"]) * i_d0
    x0 = {
        "delta": delta0,
        "omega_dev": SX(0),
        "e_q_prime": e_q_prime0,
        "psi_kd": pkd0,
        "psi_q_dprime": psi_qd0,
    }
    aux = {
        "e_q_prime": e_q_prime0,
        "e_d_prime": SX(0),
        "e_q_source": psi_dd0,
        "e_d_source": psi_qd0,
        "e_q": e_f0,
        "e_f": e_f0,
        "i_d": i_d0,
        "i_q": i_q0,
        "v_d": v_d0,
        "v_q": v_q0,
        "p_e": psi_dd0 * i_q0 + psi_qd0 * i_d0,
        "q_e": psi_dd0 * i_d0 - psi_qd0 * i_q0,
    }
    m.init = Steady(vt, it, pi, x0, aux)
    m.newton = _newton(m, suffix)
    return m


def check_air_gap_power(m: Machine) -> bool:
    """P_e = P_t + r_a |I|^2 symbolically, with the terminal power P_t = V_d I_d + V_q I_q
    from the model's own stator equations (``v_d``, ``v_q`` in its equation list); raises
    if not.  Models without stator outputs (classical) have nothing to check."""
    eqs = {e.name: e.rhs for e in m.eqs}
    if "v_d" not in eqs:
        return False
    i_d, i_q = m.net["i_d"], m.net["i_q"]
    # The stator outputs where the model has them (its equation list may print them
    # with display symbols), else the equations.
    v_d = m.ex("v_d") if "v_d" in m.y_names else eqs["v_d"]
    v_q = m.ex("v_q") if "v_q" in m.y_names else eqs["v_q"]
    p_t = v_d * i_d + v_q * i_q
    r = m.ex("p_e") - p_t - m.p["r_a"] * (i_d**2 + i_q**2)
    if not algebra.is_zero(r):
        raise ArithmeticError(f"{m.kind}: P_e is not the air-gap power P_t + r_a |I|^2")
    return True
