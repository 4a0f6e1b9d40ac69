"""report.json: readable derivations, laws, residuals and the errata table."""

from __future__ import annotations

import math
import random
from typing import Any

import casadi as ca

from . import algebra, laws, lq, models, network, seedcheck, twoaxis_check
from .printer import latex, text
from .symbols import SX, sym

X_DD = sym("x_dd")
E_Q = sym("e_q")


def pretty(law: laws.Law, e: SX, use_e_q: bool = False) -> SX:
    """Readable form: (x_d - x'_d) as one factor, E_q where it shortens, T'_do collected."""
    loc = law.loc
    e = ca.substitute(e, loc.x_d, X_DD + loc.x_d_prime)
    if use_e_q:
        e = ca.substitute(e, loc.e_q_prime, E_Q - X_DD * loc.i_d)
    e = algebra.normal(e)
    return algebra.collect(e, loc.t_do_prime)


def eq(label: str, name: str, lhs: str, lhs_text: str, rhs: SX, note: str = "") -> dict[str, Any]:
    return {
        "label": label,
        "name": name,
        "latex": f"{lhs} = {latex(rhs)}",
        "text": f"{lhs_text} = {text(rhs)}",
        "note": note,
    }


def eq_raw(label: str, name: str, ltx: str, txt: str, note: str = "") -> dict[str, Any]:
    return {"label": label, "name": name, "latex": ltx, "text": txt, "note": note}


def model_section(m: models.Machine, title: str, intro: str) -> dict[str, Any]:
    return {
        "id": m.kind,
        "title": title,
        "intro": intro,
        "equations": [eq(e.label, e.name, e.lhs, e.lhs_text, e.rhs, e.note) for e in m.eqs],
    }


def network_section() -> dict[str, Any]:
    e_q, e_d, dij, dj = sym("e_q_j"), sym("e_d_j"), sym("delta_ij"), sym("delta_j")
    g, b = sym("g_ij"), sym("b_ij")
    i_d, i_q = network.pair_current_expr(e_q, e_d, dij, SX(0), g, b)
    i_d, i_q = algebra.normal(i_d), algebra.normal(i_q)
    # checks: reordered product == literal product; e_d = 0 reduces to the notes' formulas
    di = sym("delta_i")
    lit = network.pair_current_literal(e_q, e_d, di, dj, g, b)
    cmp_ = network.pair_current_expr(e_q, e_d, di, dj, g, b)
    f = ca.Function(
        "c", [ca.vertcat(e_q, e_d, di, dj, g, b)], [ca.vertcat(lit[0] - cmp_[0], lit[1] - cmp_[1])]
    )
    rng = random.Random(99)
    mx = 0.0
    for _ in range(1000):
        pt = [
            rng.uniform(0.6, 1.4),
            rng.uniform(-0.5, 0.5),
            rng.uniform(-math.pi, math.pi),
            rng.uniform(-math.pi, math.pi),
            rng.uniform(-0.5, 0.5),
            rng.uniform(-5, 5),
        ]
        mx = max(mx, float(ca.mmax(ca.fabs(f(pt)))))
    notes_q = e_q * (g * ca.cos(dij) + b * ca.sin(dij))
    notes_d = e_q * (g * ca.sin(dij) - b * ca.cos(dij))
    red = algebra.is_zero(ca.substitute(i_q, e_d, SX(0)) - notes_q) and algebra.is_zero(
        ca.substitute(i_d, e_d, SX(0)) - notes_d
    )
    if not (red and mx < 1e-12):
        raise ArithmeticError("network pair current checks fail")
    pr = network.pair()
    ph = network.phasor()
    ph_mx = network.phasor_pair_max_diff(points=200, seed=5)
    if not ph_mx < 1e-12:
        raise ArithmeticError("network phasor kernels do not sum to the pair currents")
    return {
        "id": "network",
        "title": "Reduced network: pair currents",
        "intro": (
            "Source of node j in the network frame E_j = (e_qj - j e_dj) e^{j delta_j}, "
            "current I_i = sum_j Y_ij E_j, machine frame I_d + j I_q = j I_i e^{-j delta_i}. "
            "The product is reordered so only delta_ij = delta_i - delta_j appears "
            f"(checked against the literal product at 1000 points, max abs diff {mx:.3g}). "
            "For e_d = 0 it reduces exactly (normal form) to the notes' I_q = E'_q (G cos + B sin), "
            "I_d = E'_q (G sin - B cos). Rates: chain rule along the dynamics, "
            "d delta_ij/dt = omega_dev_i - omega_dev_j. Own-frame rotation (derived on the "
            "3-machine system): dI_q,i/d theta_i = -I_d,i, dI_d,i/d theta_i = I_q,i. "
            "Phasor form (for sums over all sources by a matrix-vector product): the source "
            "phasor e_j and the machine-frame rotation of I_i, whose composition with "
            f"I_i = sum_j Y_ij e_j equals the pair sum (4 nodes, 200 points, max abs diff "
            f"{ph_mx:.3g})."
        ),
        "equations": [
            eq("4.7", "i_d", "I_{d,ij}", "i_d_ij", i_d, "pair contribution"),
            eq("4.8", "i_q", "I_{q,ij}", "i_q_ij", i_q, "pair contribution"),
            eq("", "j_d", "j_{d,ij}", "j_d_ij", pr.j[0], "time derivative (absolute angles)"),
            eq("", "j_q", "j_{q,ij}", "j_q_ij", pr.j[1], "time derivative (absolute angles)"),
            eq("4.7", "e_re", "E_{re,j}", "e_re_j", ph.e[0], "network-frame source, phasor form"),
            eq("4.8", "e_im", "E_{im,j}", "e_im_j", ph.e[1], "network-frame source, phasor form"),
            eq("4.7", "i_d_frame", "I_{d,i}", "i_d_i", ph.i[0], "machine frame of I_i"),
            eq("4.8", "i_q_frame", "I_{q,i}", "i_q_i", ph.i[1], "machine frame of I_i"),
        ],
        "checks": {
            "reorder_max_abs_diff": mx,
            "reduces_for_e_d_zero": red,
            "phasor_max_abs_diff": ph_mx,
        },
    }


def law_section(law: laws.Law, extra: dict[str, Any] | None = None) -> dict[str, Any]:
    loc = law.loc
    use_e_q = law.name == "proposed"
    num = pretty(law, law.num, use_e_q)
    vmap = pretty(law, law.v_map, use_e_q)
    y_lat = "P_{e}" if law.name != "proposed" else r"E_{q} I_{q}"
    y_txt = "p_e" if law.name != "proposed" else "e_q*i_q"
    v_txt = "v_f"
    eqs = [
        eq(
            law.labels[-1] if law.name != "proposed" else "prop",
            "e_f",
            r"E_{f} = k_{e} u_{f}",
            "e_f",
            num / loc.i_q,
            "the law in local quantities",
        ),
        eq(
            law.labels[1] if law.name != "proposed" else "prop",
            "v_f",
            "v_{f}",
            v_txt,
            vmap,
            "the new input defined by the law",
        ),
        eq_raw(
            law.labels[0] if law.name != "proposed" else "prop",
            "closed_loop",
            rf"\frac{{d}}{{dt}}\Delta\left({y_lat}\right) = -\frac{{1}}{{T'_{{do}}}}\Delta\left({y_lat}\right)"
            r" + \frac{1}{T'_{do}} v_{f}" + (" + R" if law.name == "existing" else ""),
            f"d/dt (({y_txt}) - p_m) = -(({y_txt}) - p_m)/t_do_prime + v_f/t_do_prime"
            + (" + R" if law.name == "existing" else ""),
            "closed-loop output dynamics on the n-machine one-axis plant",
        ),
    ]
    if law.residual is not None and law.name == "existing":
        syms = [sym(f"e_q_prime_dot_{j + 1}") for j in range(3)]
        syms += [sym(f"omega_dev_{j + 1}") for j in range(3)]
        r = algebra.collect_many(law.residual, syms, sym("e_q_prime_1"))
        eqs.append(eq("4.13", "residual", "R_{1}", "r_1", r, law.residual_note))
    verdict = {
        "existing": "Not exact: the remote dE'_qj/dt and omega_dev,j terms (and the self "
        "terms G_ii, B_ii) remain as interconnections.",
        "alternative": "Exact on the one-axis plant: closed loop linear and decoupled "
        "(symbolic normal form and 1000 points).",
        "proposed": "Exact for the output E_q I_q on both plants; the outer loop feeds back "
        "the measured P_e, which differs from E_q I_q by r.",
    }[law.name]
    sec: dict[str, Any] = {
        "id": f"law_{law.name}",
        "title": law.title,
        "intro": f"Output y = {text(law.y)}; rate rule: {law.rate_rule}. {verdict}",
        "equations": eqs,
        "checks": law.checks,
        "verdict": verdict,
    }
    if extra is not None:
        sec["equations"] += extra["equations"]
        sec["checks"] = {**sec["checks"], **extra["checks"]}
    return sec


def proposed_extra(law: laws.Law) -> tuple[dict[str, Any], dict[str, Any]]:
    loc = law.loc
    e_q = loc.e_q_prime + (loc.x_d - loc.x_d_prime) * loc.i_d
    r1 = pretty(law, algebra.normal(loc.e_q_prime * loc.i_q - e_q * loc.i_q))
    ta = twoaxis_check.check(law)
    r2 = ta["r"]
    resid = (
        r"\Delta\dot P_{e} = -\frac{1}{T'_{do}}\Delta P_{e} + \frac{1}{T'_{do}}\hat v_{f}"
        r" + \dot r + \frac{r}{T'_{do}}"
    )
    extra = {
        "equations": [
            eq(
                "prop",
                "r_one_axis",
                "r = P_{e} - E_{q} I_{q}",
                "r = p_e - e_q*i_q",
                r1,
                "one-axis plant",
            ),
            eq(
                "prop",
                "r_two_axis",
                "r = P_{e} - E_{q} I_{q}",
                "r = p_e - e_q*i_q",
                r2,
                "two-axis plant; zero in steady state iff x_q = x_d (E'_d = (x_q - x'_q) I_q)",
            ),
            eq_raw(
                "prop",
                "p_e_loop",
                resid,
                "d/dt (p_e - p_m) = -(p_e - p_m)/t_do_prime + v_f/t_do_prime + r_dot + r/t_do_prime",
                "with v = -K [d_delta, d_omega, p_e - p_m] the P_e loop sees this residual",
            ),
        ],
        "checks": {
            "two_axis_plant": {k: v for k, v in ta.items() if k != "r"},
        },
    }
    return extra, ta


def lq_section() -> dict[str, Any]:
    c = lq.compensated()
    names = [
        ("4.11", r"\Delta\dot\delta", "d_delta_dot"),
        ("4.12", r"\Delta\dot\omega", "d_omega_dot"),
        ("4.16", r"\Delta\dot P_{e}", "d_p_e_dot"),
    ]

    def mat(m: SX) -> str:
        rows = [" & ".join(latex(m[i, j]) for j in range(m.size2())) for i in range(m.size1())]
        return r"\begin{pmatrix}" + r" \\ ".join(rows) + r"\end{pmatrix}"

    def mat_t(m: SX) -> str:
        return (
            "["
            + "; ".join(
                ", ".join(text(m[i, j]) for j in range(m.size2())) for i in range(m.size1())
            )
            + "]"
        )

    a = ca.simplify(c.a)
    b = ca.simplify(c.b)
    eqs = [eq(lab, nm, lhs, nm, e) for (lab, lhs, nm), e in zip(names, c.dz, strict=True)]
    eqs += [
        eq_raw("", "a", "A = " + mat(a), "A = " + mat_t(a)),
        eq_raw("", "b", "B = " + mat(b), "B = " + mat_t(b)),
    ]
    return {
        "id": "lq",
        "title": "Linear DFL-compensated model",
        "intro": "States [delta - delta_0, omega_dev, p_e - p_m], input v_f; (4.16) with the "
        "derived sign (erratum 4). A, B from CasADi jacobian.",
        "equations": eqs,
    }


ERRATA_VERDICTS = {
    1: "Confirmed: (4.2), (4.12) agree only with the damping on the speed deviation.",
    2: "Confirmed: (4.7) has the opposite I_d sign; (4.14)/(4.15) agree only with the "
    "(4.7) sign, (4.4), (4.17), (4.18) and the proposed law only with the consistent one: the "
    "seed mixes the two conventions.",
    3: "Confirmed as a reading: with absolute speeds (4.13)+(4.14) still hold as an identity "
    "(the two omega_0 Q_e parts cancel), but the split puts omega_0 Q_e into both the law and "
    "the residual; with deviations the residual vanishes at synchronous speed.",
    4: "Confirmed: the derived sign is -Delta P_e/T'_do (the line before (4.16) has it right).",
    5: "The proposed law linearizes E_q I_q exactly on both the one-axis and the two-axis "
    "plant; P_e - E_q I_q is left over.",
}


def build(groups: list[Any]) -> dict[str, Any]:
    lws, s = laws.cached()
    lw = {law.name: law for law in lws}
    sections = [
        {
            "id": "conventions",
            "title": "Conventions",
            "intro": (
                "I_q = sum_j E'_qj (G_ij cos d_ij + B_ij sin d_ij), "
                "I_d = sum_j E'_qj (G_ij sin d_ij - B_ij cos d_ij), P_e = E'_q I_q, "
                "Q_e = E'_q I_d, E_q = E'_q + (x_d - x'_d) I_d; speed state omega_dev = "
                "omega - omega_0 (rad/s); j_d, j_q = dI_d/dt, dI_q/dt. Derivations use a "
                "symbolic 3-machine + infinite-bus system with symbolic G, B."
            ),
            "equations": [],
        },
        model_section(models.classical(), "Classical model", "Constant E'_q behind x'_d."),
        model_section(
            models.flux_decay(),
            "One-axis flux-decay model (4.1)-(4.4)",
            "Damping on the speed deviation (erratum 1); V_d = x'_d I_q, " "V_q = E'_q - x'_d I_d.",
        ),
        model_section(
            models.two_axis(),
            "Two-axis model",
            "Physics-notes form; x_q, x'_q, T'_qo are assumptions (not seed data).",
        ),
        network_section(),
    ]
    extra, ta = proposed_extra(lw["proposed"])
    for law in lws:
        sections.append(law_section(law, extra if law.name == "proposed" else None))
    sections.append(lq_section())
    errata = seedcheck.run(lw, s)
    errata += [
        {
            "equation": "prop_two_axis",
            "printed": r"\text{proposed law: linear model decoupled from remote machines}",
            "derived": r"\frac{d}{dt}(E_q I_q) = -\frac{E_q I_q - P_m}{T'_{do}} + \frac{\hat v_f}{T'_{do}}",
            "agree": bool(ta["exact"]),
            "convention": "consistent, two-axis plant (implicit currents, x'_q != x'_d)",
            "points": ta["points"],
            "max_abs_diff": ta["e_q_i_q_max_abs_diff"],
            "note": "Output E_q I_q exact; P_e loop leaves r = "
            + text(ta["r"])
            + f" (max |residual| at the sample points {ta['p_e_residual_max_abs']:.3g}).",
            "erratum": 5,
            "readings": [],
        }
    ]
    return {
        "sections": sections,
        "errata": errata,
        "errata_verdicts": [
            {"erratum": k, "verdict": v} for k, v in sorted(ERRATA_VERDICTS.items())
        ],
    }
