"""Feedback-linearizing field-voltage laws synthesized from a machine model (``--law exact``).

For any machine model with the field voltage ``E_f`` as input and its electrical power
``P_e`` (the model's ``p_e`` output) as output, with the machine's d-q currents ``I_d``,
``I_q`` and their rates ``j_d``, ``j_q`` measured at its terminals:

1. the Lie derivatives along the model: ``dP_e/dt = L_f P_e + L_g P_e E_f`` with
   ``L_f P_e = dP_e/dx f(x, 0, I) + dP_e/dI j`` and ``L_g P_e = dP_e/dx df/dE_f``
   (CasADi ``jacobian``); the relative degree is 1 when ``L_g P_e`` is not identically
   zero (checked symbolically and at sample points);
2. the law that makes the closed loop the seed's linear one,
   ``T'_do dP_e/dt = -(P_e - P_m) + v`` with the outer loop
   ``v = -k_delta (delta - delta_0) - k_omega omega_dev - k_p (P_e - P_m)``:
   ``E_f = ((v - (P_e - P_m)) / T'_do - L_f P_e) / L_g P_e``, written ``num / den`` with
   ``den = T'_do L_g P_e``; the law's domain is ``den != 0`` (the run-time guard);
3. the zero dynamics: the states besides ``delta``, ``omega_dev`` and ``e_q_prime`` (the
   state ``E_f`` drives, through which the law sets ``P_e``) are left uncancelled; their
   linearization with ``P_e`` held by the law and the currents held is
   ``A_z = df_z/dz - df_z/dE'_q (dP_e/dz) / (dP_e/dE'_q)``.

The synthesized law is proved on the seed's own laws before it is trusted on the new
models (:func:`verdicts`): on the one-axis model it equals the alternative law (4.18)
(measured rates) and, under the existing law's own-frame rate rule, the existing law
(4.15); on the two-axis model it equals the proposed law plus the term that law leaves
uncancelled, ``-(r + T'_do dr/dt) / I_q`` with ``r = P_e - E_q I_q``.
"""

from __future__ import annotations

import random
from dataclasses import dataclass
from typing import Any

import casadi as ca

from . import algebra, laws, models
from .catalogue_types import Group
from .ir import Kernel, OutPort, jacobian_kernel, sample
from .symbols import SX, Vec, sym

# The machine models a law is synthesized for: (model constructor, group suffix).
MODELS = [
    (models.flux_decay, "flux_decay"),
    (models.two_axis, "two_axis"),
    (models.genrou, "genrou"),
    (models.gensal, "gensal"),
]

# States a law's design chain (delta, omega, P_e) takes: the rest are zero dynamics.
CHAIN = ("delta", "omega_dev", "e_q_prime")

N_POINTS = 200


@dataclass
class Synthesized:
    kind: str
    model: models.Machine
    meas: Vec
    k: Vec
    y: SX  # P_e in the states and measured currents
    l_f: SX  # L_f P_e (drift, measured current rates)
    l_g: SX  # L_g P_e
    num: SX
    den: SX
    zero_states: list[str]
    a_z: SX  # zero-dynamics linearization (states, currents held)


def _meas(m: models.Machine) -> tuple[Vec, dict[str, SX]]:
    """The law's measurements: the model's own current symbols, their rates, P_e."""
    comps = [
        ("i_d", m.net["i_d"]),
        ("i_q", m.net["i_q"]),
        ("j_d", sym("j_d")),
        ("j_q", sym("j_q")),
        ("p_e", sym("p_e")),
    ]
    v = Vec.wrap("meas", "Local measurements: currents, their time derivatives, P_e.", comps)
    return v, dict(comps)


def synthesize(kind: str, m: models.Machine) -> Synthesized:
    assert m.u is not None, f"{kind}: no field input"
    e_f = m.u["e_f"]
    meas, ms = _meas(m)
    k = Vec.of(
        "k",
        "Outer LQ loop v = -K [delta - delta_0, omega_dev, p_e - p_m].",
        ["k_delta", "k_omega", "k_p", "delta_0"],
    )
    x, dx = m.x.sx, ca.vertcat(*m.dx)
    y = m.ex("p_e")
    j = ca.vertcat(ms["j_d"], ms["j_q"])
    y_dot = ca.mtimes(ca.jacobian(y, x), dx) + ca.mtimes(ca.jacobian(y, m.net.sx), j)
    l_g = ca.jacobian(y_dot, e_f)
    if ca.depends_on(l_g, e_f):
        raise ArithmeticError(f"{kind}: dP_e/dt is not affine in E_f")
    if algebra.is_zero(l_g):
        raise ArithmeticError(f"{kind}: E_f does not reach dP_e/dt (relative degree > 1)")
    l_f = ca.substitute(y_dot, e_f, SX(0))
    p = m.p
    v = (
        -k["k_delta"] * (m.x["delta"] - k["delta_0"])
        - k["k_omega"] * m.x["omega_dev"]
        - k["k_p"] * (ms["p_e"] - p["p_m"])
    )
    t_do = p["t_do_prime"]
    # E_f = ((v - (y - P_m)) / T'_do - L_f) / L_g = num / den, den = T'_do L_g.
    num = v - (y - p["p_m"]) - t_do * l_f
    den = algebra.normal(t_do * l_g)
    zero = [n for n in m.x.names if n not in CHAIN]
    eq = m.x["e_q_prime"]
    if zero:
        z = ca.vertcat(*[m.x[n] for n in zero])
        f_z = ca.vertcat(*[m.dx[m.x.names.index(n)] for n in zero])
        dpe_dz = ca.jacobian(y, z)
        dpe_deq = ca.jacobian(y, eq)
        a_z = ca.jacobian(f_z, z) - ca.mtimes(ca.jacobian(f_z, eq), dpe_dz) / dpe_deq
    else:
        a_z = SX(0, 0)
    return Synthesized(kind, m, meas, k, y, l_f, l_g, num, den, zero, a_z)


def law_group(s: Synthesized) -> Group:
    m = s.model
    base = Kernel(
        "field_voltage",
        f"Law synthesized from the {s.kind} model: E_f = num/den with "
        "den = T'_do L_g P_e, making T'_do dP_e/dt = -(P_e - P_m) + v exactly along the "
        "model with measured current rates; outer loop v = -k_delta (delta - delta_0) - "
        "k_omega omega_dev - k_p (p_e - p_m) with the measured electrical power p_e.",
        [],
        [m.x, s.meas, s.k, m.p],
        [OutPort("e_f", "Field voltage as [num, den].", ca.vertcat(s.num, s.den), ["num", "den"])],
        ranges=m.ranges,
    )
    ks = [base, jacobian_kernel(base, "e_f", ["x", "meas"])]
    if s.zero_states:
        ks.append(
            Kernel(
                "zero_dynamics",
                "Linearization of the states the law leaves uncancelled "
                f"({', '.join(s.zero_states)}), with P_e held by the law and the currents "
                "held: A_z = df_z/dz - df_z/dE'_q (dP_e/dz) / (dP_e/dE'_q), column-major.",
                [],
                [m.x, m.net, m.p],
                [OutPort("a_z", "Zero-dynamics matrix.", ca.reshape(s.a_z, -1, 1), None)],
                ranges=m.ranges,
            )
        )
    type_name = "Exact" + "".join(w.capitalize() for w in s.kind.split("_"))
    descriptor = {
        "trait": "control_law",
        "type_name": type_name,
        "measures_rates": True,
    }
    return Group(
        f"law_exact_{s.kind}",
        f"Feedback-linearizing law synthesized from the {s.kind} model (--law exact). "
        "Rate rule: measured: dI_d/dt = j_d, dI_q/dt = j_q.",
        ks,
        descriptor,
    )


_CACHE: dict[str, Any] = {}


def cached() -> list[Synthesized]:
    if "all" not in _CACHE:
        _CACHE["all"] = [synthesize(kind, ctor()) for ctor, kind in MODELS]
    return _CACHE["all"]  # type: ignore[no-any-return]


def groups() -> list[Group]:
    return [law_group(s) for s in cached()]


# ----------------------------------------------------------------------------------
# verdicts: the synthesis on the seed's own laws


def _by_name(law: laws.Law, s: Synthesized) -> tuple[list[SX], list[SX]]:
    """Substitution of the seed law's local symbols by the synthesized law's (by name)."""
    loc = law.loc
    src: list[SX] = []
    dst: list[SX] = []
    for vec in (loc.x, loc.meas, loc.k, loc.p):
        for n, sy in vec.components:
            for other in (s.model.x, s.meas, s.k, s.model.p):
                if n in other.names:
                    src.append(sy)
                    dst.append(other[n])
                    break
    return src, dst


def _seed_e_f(law: laws.Law, s: Synthesized, extra: dict[str, SX] | None = None) -> SX:
    """The seed law's E_f (outer loop substituted) in the synthesized law's symbols;
    ``extra`` names the seed law's remaining symbols (``q_e``, ``k_e``) by expression."""
    loc = law.loc
    v = (
        -loc.k_delta * (loc.delta - loc.delta_0)
        - loc.k_omega * loc.omega_dev
        - loc.k_p * (loc.p_e - loc.p_m)
    )
    e = ca.substitute(law.num, loc.v, v) / law.den
    src, dst = _by_name(law, s)
    for n, val in (extra or {}).items():
        src.append(getattr(loc, n))
        dst.append(val)
    return ca.substitute([e], src, dst)[0]


def _points_max(expr: SX, s: Synthesized, seed: int) -> float:
    """Largest |expr| over sample points of the synthesized law's inputs."""
    ins = [s.model.x, s.meas, s.k, s.model.p]
    f = ca.Function("d", [v.sx for v in ins], [expr])
    rng = random.Random(seed)
    worst = 0.0
    for _ in range(N_POINTS):
        args = [[sample(rng, n, s.model.ranges) for n in v.names] for v in ins]
        worst = max(worst, abs(float(f(*args))))
    return worst


def verdicts() -> dict[str, dict[str, Any]]:
    """The synthesized laws against the seed's laws: symbolic and at sample points."""
    seed_laws = {law.name: law for law in laws.cached()[0]}
    syn = {s.kind: s for s in cached()}
    out: dict[str, dict[str, Any]] = {}
    one = syn["flux_decay"]
    e_exact = one.num / one.den
    # (4.18): measured rates, y = E'_q I_q = P_e on the one-axis model.
    d_alt = e_exact - _seed_e_f(seed_laws["alternative"], one)
    sym_alt = algebra.is_zero(d_alt)
    # (4.15): the existing law's own-frame rate rule, j_d = I_q omega_dev,
    # j_q = -(Q_e / E'_q) omega_dev, with Q_e = E'_q I_d.
    eqp, i_q = one.model.x["e_q_prime"], one.meas["i_q"]
    w = one.model.x["omega_dev"]
    q_e = one.model.ex("q_e")
    rule = ca.substitute(
        [e_exact], [one.meas["j_d"], one.meas["j_q"]], [i_q * w, -(q_e / eqp) * w]
    )[0]
    d_ex = rule - _seed_e_f(seed_laws["existing"], one, {"q_e": q_e})
    sym_ex = algebra.is_zero(d_ex)
    out["flux_decay"] = {
        "equals_alternative_4_18": {
            "symbolic": sym_alt,
            "points": N_POINTS,
            "max_abs_diff": _points_max(d_alt, one, 1),
        },
        "equals_existing_4_15_under_its_rate_rule": {
            "symbolic": sym_ex,
            "points": N_POINTS,
            "max_abs_diff": _points_max(d_ex, one, 2),
        },
    }
    two = syn["two_axis"]
    m2 = two.model
    e_q = m2.x["e_q_prime"] + (m2.p["x_d"] - m2.p["x_d_prime"]) * two.meas["i_d"]
    r = two.y - e_q * two.meas["i_q"]
    x2, dx2 = m2.x.sx, ca.vertcat(*m2.dx)
    j2 = ca.vertcat(two.meas["j_d"], two.meas["j_q"])
    r_dot = ca.mtimes(ca.jacobian(r, x2), dx2) + ca.mtimes(ca.jacobian(r, m2.net.sx), j2)
    if ca.depends_on(r_dot, m2.u["e_f"]):  # type: ignore[index]
        raise ArithmeticError("two_axis: the proposed law's left-over r depends on E_f")
    term = -(r + m2.p["t_do_prime"] * r_dot) / two.meas["i_q"]
    d_prop = two.num / two.den - (_seed_e_f(seed_laws["proposed"], two) + term)
    out["two_axis"] = {
        "equals_proposed_plus_uncancelled": {
            "symbolic": algebra.is_zero(d_prop),
            "points": N_POINTS,
            "max_abs_diff": _points_max(d_prop, two, 3),
            "r": algebra.normal(r),
        },
    }
    return out


# ----------------------------------------------------------------------------------
# what each law reads, and whether it is measurable at the machine's terminals

_MEASURED = {
    "i_d": "terminal current (d axis)",
    "i_q": "terminal current (q axis)",
    "j_d": "rate of the terminal current (d axis)",
    "j_q": "rate of the terminal current (q axis)",
    "p_e": "terminal active power",
    "q_e": "terminal reactive power",
    "delta": "rotor angle (shaft position)",
    "omega_dev": "rotor speed deviation (speed sensor)",
}


def reads(inputs: list[Vec], expr: SX) -> list[str]:
    """The names of ``inputs``' components ``expr`` depends on (states and measurements;
    parameters and gains left out)."""
    return [n for v in inputs for n, s in v.components if ca.depends_on(expr, s)]


def measurability(model: models.Machine, name: str) -> str:
    """How quantity ``name`` of a law on ``model`` is obtained at the machine."""
    if name in _MEASURED:
        return "measured: " + _MEASURED[name]
    if name in model.x.names and _from_source(model, name):
        return (
            "from terminal quantities: the source behind "
            f"{model.source_reactance}, V + (r_a + j {model.source_reactance}) I, fixes it"
        )
    return "not measurable at the terminals: an internal flux (an observer is needed)"


def _from_source(model: models.Machine, name: str) -> bool:
    """Whether state ``name`` is fixed by the network source ``[e_q, e_d]`` (affine in
    the states; what the terminal voltage and current give): its unit row lies in the
    span of the source's state gradients (rank test at a sample point)."""
    import numpy as np

    def expr(src: str) -> SX:
        if src == "0":
            return SX(0)
        kind, n = src.split(".", 1)
        return model.x[n] if kind == "x" else model.ex(n)

    e = ca.vertcat(*[expr(s) for s in model.source])
    jac = ca.jacobian(e, model.x.sx)
    ins = [model.x, model.net, model.p]
    f = ca.Function("j", [v.sx for v in ins], [jac])
    rng = random.Random(7)
    args = [[sample(rng, n, model.ranges) for n in v.names] for v in ins]
    a = np.array(f(*args))
    unit = np.zeros((1, a.shape[1]))
    unit[0, model.x.names.index(name)] = 1.0
    rank = np.linalg.matrix_rank
    return bool(rank(np.vstack([a, unit]), tol=1e-9) == rank(a, tol=1e-9))


def measurement_rows() -> list[dict[str, Any]]:
    """Per law and model, each quantity the law reads and how it is obtained."""
    syn = cached()
    model_of = {s.kind: s.model for s in syn}
    rows: list[dict[str, Any]] = []
    # The seed's laws are written in local quantities, the same on both of their models.
    seed_reads = []
    for law in laws.cached()[0]:
        loc = law.loc
        e = ca.substitute(law.num, loc.v, sym("v_outer"))
        names = reads([loc.x, loc.meas], ca.vertcat(e, law.den))
        # The outer loop reads delta, omega_dev, p_e.
        seed_reads.append(
            (law.name, sorted(set(names) | {"delta", "omega_dev", "p_e"}, key=_order))
        )
    for _, kind in MODELS[:2]:
        rows += [{"law": name, "model": kind, "reads": names} for name, names in seed_reads]
    for sy in syn:
        names = reads([sy.model.x, sy.meas], ca.vertcat(sy.num, sy.den))
        rows.append({"law": "exact", "model": sy.kind, "reads": sorted(names, key=_order)})
    for r in rows:
        m = model_of[r["model"]]
        r["how"] = {n: measurability(m, n) for n in r["reads"]}
        r["needs_observer"] = [n for n in r["reads"] if r["how"][n].startswith("not")]
    return rows


_ORDER = ["delta", "omega_dev", "e_q_prime", "e_d_prime", "psi_kd", "psi_kq", "psi_q_dprime"]


def _order(n: str) -> tuple[int, str]:
    return (_ORDER.index(n) if n in _ORDER else len(_ORDER), n)
