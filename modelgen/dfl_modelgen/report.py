"""report.json: readable derivations, laws, residuals and the errata table."""

from __future__ import annotations

import math
import random
from typing import Any

import casadi as ca

from . import (
    algebra,
    components,
    controls,
    laws,
    lq,
    models,
    network,
    seedcheck,
    studycase,
    synthesis,
    twoaxis_check,
)
from .printer import latex, latex_name, text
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
    sec: dict[str, Any] = {
        "id": m.kind,
        "title": title,
        "intro": intro,
        "equations": [eq(e.label, e.name, e.lhs, e.lhs_text, e.rhs, e.note) for e in m.eqs],
    }
    if models.check_air_gap_power(m):
        # P_e = V_d I_d + V_q I_q + r_a (I_d^2 + I_q^2), exactly (models.check_air_gap_power)
        sec["checks"] = {"air_gap_power_symbolic": True}
    return sec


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
    # against the printed (4.7) pair term E'_qj Y'_ij cos(delta_ij) (lossless, e_d = 0)
    id0 = ca.substitute(ca.substitute(i_d, e_d, SX(0)), g, SX(0))
    lit47 = e_q * b * ca.cos(dij)
    opposite = algebra.is_zero(id0 + lit47)
    same = algebra.is_zero(id0 - lit47)
    id_sign = "the consistent I_d: " + (
        "the opposite sign to the printed (4.7) pair term (symbolic, G = 0, e_d = 0; "
        "erratum 2), hence no (4.7) label"
        if opposite
        else "the printed (4.7) pair term"
        if same
        else "differs from the printed (4.7) pair term"
    )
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
            eq(
                "" if not same else "4.7",
                "i_d",
                "I_{d,ij}",
                "i_d_ij",
                i_d,
                "pair contribution; " + id_sign,
            ),
            eq("4.8", "i_q", "I_{q,ij}", "i_q_ij", i_q, "pair contribution"),
            eq("", "j_d", "j_{d,ij}", "j_d_ij", pr.j[0], "time derivative (absolute angles)"),
            eq("", "j_q", "j_{q,ij}", "j_q_ij", pr.j[1], "time derivative (absolute angles)"),
            eq("", "e_re", "E_{re,j}", "e_re_j", ph.e[0], "network-frame source, phasor form"),
            eq("", "e_im", "E_{im,j}", "e_im_j", ph.e[1], "network-frame source, phasor form"),
            eq("", "i_d_frame", "I_{d,i}", "i_d_i", ph.i[0], "machine frame of I_i; " + id_sign),
            eq("4.8", "i_q_frame", "I_{q,i}", "i_q_i", ph.i[1], "machine frame of I_i"),
        ],
        "checks": {
            "reorder_max_abs_diff": mx,
            "reduces_for_e_d_zero": red,
            "phasor_max_abs_diff": ph_mx,
        },
    }


def names(e: SX) -> dict[str, SX]:
    """The free symbols of ``e`` by name (symbols are matched by identity in CasADi)."""
    return {v.name(): v for v in ca.symvar(e)}


def yes_no(b: bool) -> str:
    return "yes" if b else "no"


def seed_note(row: dict[str, Any]) -> str:
    """How the printed equation compares with this derived form (from the seed check)."""
    lab = row["equation"]
    return (
        f"printed ({lab}) as printed: {yes_no(row['agree'])}; under the consistent reading: "
        f"{row['consistent']['text']}"
    )


def own_input_loop(law: laws.Law, s: Any) -> tuple[SX, bool]:
    """d E_f(law) / d E_f of the machine itself through the measured j_d, j_q
    (``dI/dt`` contains the own ``dE'_q/dt = (E_f - E_q)/T'_do`` via G_ii, B_ii), and
    whether this local chain-rule form equals the derivative on the n-machine system."""
    loc = law.loc
    jd = ca.substitute(ca.jacobian(s.ddt(s.i_d[0]), s.e_f[0]), s.t_do[0], loc.t_do_prime)
    jq = ca.substitute(ca.jacobian(s.ddt(s.i_q[0]), s.e_f[0]), s.t_do[0], loc.t_do_prime)
    prod = ca.jacobian(law.e_f, loc.j_d) * jd + ca.jacobian(law.e_f, loc.j_q) * jq
    full = ca.jacobian(laws.to_system(law, law.e_f, s, 0), s.e_f[0])
    same = algebra.is_zero(laws.to_system(law, prod, s, 0) - full)
    return pretty(law, algebra.normal(prod), law.name == "proposed"), same


def law_verdict(law: laws.Law, ta: dict[str, Any] | None, r1: SX | None) -> str:
    """The law's verdict, from its closed-loop checks."""
    chk = law.checks["n_machine_one_axis"]
    num = f"{chk['points']} points, max abs diff {chk['max_abs_diff']:.3g}"
    if law.name == "existing":
        res = law.residual if law.residual is not None else SX(0)
        if algebra.is_zero(res):
            return f"Exact on the one-axis plant: the residual R vanishes ({num})."
        remote = [
            n
            for n in ("e_q_prime_dot_2", "e_q_prime_dot_3", "omega_dev_2", "omega_dev_3")
            if n in names(res)
        ]
        own = [n for n in ("g_1_1", "b_1_1") if n in names(res)]
        return (
            "Not exact: the closed loop leaves R_1 != 0 (symbolic; closed loop = printed form "
            f"+ R_1: {yes_no(bool(chk.get('closed_loop_residual_symbolic')))}, {num}); R_1 "
            f"contains the remote {', '.join(remote)} and the self terms {', '.join(own)}."
        )
    exact = bool(chk.get("closed_loop_exact_symbolic"))
    if law.name == "alternative":
        return (
            f"{'Exact' if exact else 'Not exact'} on the one-axis plant: closed loop "
            f"linear and decoupled {yes_no(exact)} (symbolic normal form; {num})."
        )
    assert ta is not None and r1 is not None
    return (
        f"Output E_q I_q: exact on the one-axis plant {yes_no(exact)} (symbolic; {num}), on "
        f"the two-axis plant {yes_no(bool(ta['exact']))} ({ta['points']} points, max abs diff "
        f"{ta['e_q_i_q_max_abs_diff']:.3g}). Output P_e: the loop feeds back the measured "
        f"P_e, which differs from E_q I_q by r = {text(r1)} on the one-axis plant "
        f"(identically zero: {yes_no(algebra.is_zero(r1))})."
    )


def law_section(
    law: laws.Law,
    seed: dict[str, dict[str, Any]],
    s: Any,
    ta: dict[str, Any] | None,
    r1: SX | None,
    extra: dict[str, Any] | None = None,
) -> dict[str, Any]:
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
            "the law in local quantities, consistent convention"
            + ("; " + seed_note(seed[law.labels[-1]]) if law.name != "proposed" else ""),
        ),
        eq(
            law.labels[1] if law.name != "proposed" else "prop",
            "v_f",
            "v_{f}",
            v_txt,
            vmap,
            "the new input defined by the law"
            + ("; " + seed_note(seed[law.labels[1]]) if law.name != "proposed" else ""),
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
    if law.name != "existing":
        loop, same = own_input_loop(law, s)
        if not same:
            raise ArithmeticError(f"law {law.name}: own-input chain rule does not match")
        eqs.append(
            eq(
                "",
                "own_input",
                r"\frac{\partial E_{f}}{\partial E_{f,\mathrm{own}}}",
                "d e_f / d e_f_own",
                loop,
                "realizability: the machine's own E_f enters the measured current rates "
                "(dI_d,i/dt contains -B_ii dE'_qi/dt, dI_q,i/dt contains G_ii dE'_qi/dt, "
                "dE'_qi/dt = (E_f,i - E_q,i)/T'_do,i), so the law is implicit in its own "
                "input (equal to the derivative on the 3-machine system, symbolic: yes)"
                + (
                    "; nonzero on a lossy network only (G_ii)"
                    if "b_1_1" not in names(loop)
                    else "; nonzero even on a lossless network (B_ii)"
                )
                + ". 'Practically realizable using local measurements' holds only with this "
                "loop solved (the simulator solves it in the implicit step).",
            )
        )
    verdict = law_verdict(law, ta, r1)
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


def op_points(case: studycase.Case) -> dict[str, list[studycase.OpPoint]]:
    return {op: studycase.load_flow(case, op) for op in case.ops}


def proposed_extra(
    law: laws.Law, ops: dict[str, list[studycase.OpPoint]], case_name: str
) -> tuple[dict[str, Any], dict[str, Any], SX]:
    loc = law.loc
    e_q = loc.e_q_prime + (loc.x_d - loc.x_d_prime) * loc.i_d
    r1_raw = algebra.normal(loc.e_q_prime * loc.i_q - e_q * loc.i_q)
    r1 = pretty(law, r1_raw)
    ta = twoaxis_check.check(law)
    r2 = ta["r"]
    # two-axis: steady state E'_d = (x_q - x'_q) I_q; round rotor x'_q = x_q = x_d
    tw = models.two_axis()
    nm = names(r2)
    e_dp, x_q, x_qp = nm["e_d_prime"], sym("x_q"), nm["x_q_prime"]
    r2_ss = algebra.normal(ca.substitute(r2, e_dp, (x_q - x_qp) * loc.i_q))
    r2_rr = algebra.normal(ca.substitute(r2, ca.vertcat(x_qp, x_q), ca.vertcat(loc.x_d, loc.x_d)))
    rr_is_ed_id = algebra.is_zero(r2_rr - e_dp * loc.i_d)
    ed_rhs = tw.dx[tw.x.names.index("e_d_prime")]
    ed_rr = ca.substitute(ed_rhs, tw.p["x_q"], tw.p["x_q_prime"])
    ed_decays = algebra.is_zero(ed_rr + tw.x["e_d_prime"] / tw.p["t_qo_prime"])
    ss_zero_iff = algebra.is_zero(r2_ss - (x_q - loc.x_d) * loc.i_d * loc.i_q)
    if not (rr_is_ed_id and ed_decays and ss_zero_iff):
        raise ArithmeticError("two-axis residual statements do not hold symbolically")
    # r at the study's operating points (one-axis steady state from the load flow)
    fr = ca.Function("r", [loc.e_q_prime, loc.i_d, loc.i_q, loc.x_d, loc.x_d_prime], [r1_raw])
    xd = {m.name: (m.x_d, m.x_d_prime) for m in studycase.load().machines}
    at_ops = []
    for op, pts in ops.items():
        for pt in pts:
            r = float(fr(pt.e_q_prime, pt.i_d, pt.i_q, *xd[pt.machine]))
            at_ops.append(
                {
                    "op": op,
                    "machine": pt.machine,
                    "r_one_axis_pu": r,
                    "p_e_pu": pt.p_e,
                    "e_q_i_q_pu": pt.e_f * pt.i_q,
                    "i_d_pu": pt.i_d,
                    "i_q_pu": pt.i_q,
                }
            )
    ops_txt = "; ".join(
        f"op {x['op']} {x['machine']}: r = {x['r_one_axis_pu']:.4f} p.u. "
        f"(P_e = {x['p_e_pu']:.4f}, E_q I_q = {x['e_q_i_q_pu']:.4f})"
        for x in at_ops
    )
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
                "one-axis plant; at the study's pre-fault operating points (Newton-Raphson "
                f"load flow of {case_name}, E_q = E_f): {ops_txt}",
            ),
            eq(
                "prop",
                "r_two_axis",
                "r = P_{e} - E_{q} I_{q}",
                "r = p_e - e_q*i_q",
                r2,
                "two-axis plant",
            ),
            eq(
                "prop",
                "r_two_axis_steady",
                r"r\big|_{E'_{d} = (x_{q} - x'_{q}) I_{q}}",
                "r_steady",
                r2_ss,
                "two-axis steady state: zero iff x_q = x_d (symbolic), so zero at every "
                "equilibrium with x_q = x_d (the default two-axis assumption of docs/physics.md)",
            ),
            eq(
                "prop",
                "r_two_axis_round_rotor",
                r"r\big|_{x'_{q} = x_{q} = x_{d}}",
                "r_round_rotor",
                r2_rr,
                "with x'_q = x_q = x_d (symbolic): r = E'_d I_d and T'_qo dE'_d/dt = -E'_d, so "
                "with E'_d(0) = 0, E'_d stays 0 and r vanishes identically along every "
                "trajectory (the P_e loop is then exactly linear)",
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
            "two_axis_plant": {
                k: v for k, v in ta.items() if k not in ("r", "p_e_residual_max_abs")
            },
            "r_at_operating_points": at_ops,
        },
    }
    return extra, {**ta, "r_at_ops": at_ops, "round_rotor_identically_zero": True}, r1_raw


def lq_analysis(case: studycase.Case) -> list[dict[str, Any]]:
    c = lq.compensated()
    f = ca.Function("ab", [c.p.sx], [c.a, c.b])
    # A's first column is zero (so the CARE fixes |k_delta| = sqrt(Q11/R))
    if not algebra.is_zero(c.a[:, 0]):
        raise ArithmeticError("compensated model: A's first column is not zero")

    def a_fn(*p: float) -> Any:
        return f(ca.vertcat(*p))

    return studycase.gain_table(a_fn, case)


def _ev(evs: list[list[float]]) -> str:
    return ", ".join(f"{re:.4f}{im:+.4f}i" for re, im in evs)


def lq_section(case: studycase.Case) -> dict[str, Any]:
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
    rows = lq_analysis(case)
    lines = []
    for r in rows:
        lq_ = r["lq_q_500_10_1_r_1"]
        rd, w = r["return_difference_min"], r["return_difference_freq_rad_s"]
        at_edge = w >= 999.0
        kalman = rd >= 1.0 - 1e-6
        unstable_pu = any(re > 0 for re, _ in r["eigenvalues_omega_pu"])
        stable_rad = all(re < 0 for re, _ in r["eigenvalues_omega_rad_s"])
        rd_txt = (
            f"min over 1e-3..1e3 rad/s of |1 + K(jwI - A)^-1 B| = {rd:.4f} at the upper end "
            "(|1 + L| -> 1 from above as w -> infinity)"
            if at_edge
            else f"min over w of |1 + K(jwI - A)^-1 B| = {rd:.4f} at w = {w:.3f} rad/s"
        )
        lines.append(
            f"{r['machine']}: table K = [{', '.join(f'{x:.4f}' for x in r['k'])}]; implied "
            f"Q11/R = k_delta^2 = {r['implied_q11_over_r']:.2f}; {rd_txt}, so the Kalman "
            f"return-difference test {'holds' if kalman else 'fails: not LQ-optimal for any Q >= 0, R > 0'}; "
            f"closed-loop eigenvalues with omega in rad/s: {_ev(r['eigenvalues_omega_rad_s'])} "
            f"({'stable' if stable_rad else 'unstable'}); with omega in p.u. (the gain on "
            f"omega/omega_0): {_ev(r['eigenvalues_omega_pu'])} "
            f"({'unstable' if unstable_pu else 'stable'}). Q = diag(500, 10, 1), R = 1 gives "
            f"K = [{', '.join(f'{x:.4f}' for x in lq_['k'])}], eigenvalues {_ev(lq_['eigenvalues'])}, "
            f"return-difference minimum {lq_['return_difference_min']:.4f}."
        )
    q11 = [r["implied_q11_over_r"] for r in rows]
    same = max(q11) - min(q11) < 1e-6 * max(q11)
    intro = (
        "States x = [Delta delta (rad), Delta omega = omega_dev (rad/s), Delta P_e = P_e - P_m "
        "(p.u.)], input v_f (p.u.); v_f = -K x with k_delta in p.u./rad, k_omega in "
        "p.u./(rad/s), k_p dimensionless. (4.16) with the derived sign (erratum 4). A, B from "
        "CasADi jacobian.\n\nThe gain table of section 4.4 on this (A, B), computed from the "
        f"case data of {case.path.name} (also `dfl lq --machine N --check-table`). A's first "
        "column is zero (symbolic), so the CARE forces |k_delta| = sqrt(Q11/R) whatever the "
        "rest of the model (checked on the Q = diag(500, 10, 1) design: |k_delta| = "
        f"{abs(rows[0]['lq_q_500_10_1_r_1']['k'][0]):.6f}, sqrt(500) = {500**0.5:.6f}); "
        "-22.3607 = -sqrt(500) says nothing else about the design. The two generators' "
        f"k_delta imply {'one' if same else 'different'} Q11/R "
        f"({', '.join(f'{x:.2f}' for x in q11)}): "
        f"{'one (Q, R) could have designed both' if same else 'they were not designed with one (Q, R)'}."
        "\n\n" + "\n\n".join(f"- {x}" for x in lines)
    )
    return {
        "id": "lq",
        "title": "Linear DFL-compensated model",
        "intro": intro,
        "equations": eqs,
        "checks": {"gain_table": rows},
    }


def errata_verdicts(
    rows: dict[str, dict[str, Any]],
    brake: dict[str, Any],
    ta: dict[str, Any],
    r1: SX,
    case: studycase.Case,
    loops: dict[str, SX] | None = None,
) -> dict[int, str]:
    """Every verdict from the comparisons it summarises (``loops``: each measured-rate
    law's d E_f / d E_f,own, see :func:`own_input_loop`)."""

    def via(e: SX) -> str:
        nm = names(e)
        if "b_1_1" in nm:
            return "through B_ii, so even on a lossless network"
        if "g_1_1" in nm:
            lossless = all(y.real == 0 for _a, _b, y in case.branches)
            return "through G_ii only, so on a lossy network only" + (
                f" (not on the lossless {case.path.name} network)" if lossless else ""
            )
        return "not at all"

    loop_txt = "; ".join(
        f"{'(4.18)' if k == 'alternative' else 'the proposed law'}: {via(e)}"
        for k, e in (loops or {}).items()
    )

    def ok(lab: str) -> bool:
        return bool(rows[lab]["agree"])

    def cons(lab: str) -> dict[str, Any]:
        return dict(rows[lab]["consistent"])

    def by_erratum(k: int) -> list[str]:
        return [lab for lab, r in rows.items() if k in r["consistent"].get("errata", [])]

    def labs(ls: list[str]) -> str:
        return ", ".join(f"({x})" if x[0].isdigit() else x for x in ls) or "none"

    out: dict[int, str] = {}
    # 1: damping on the speed deviation; the physical argument, from the case data
    e1 = by_erratum(1)
    conf1 = brake["constant"] and set(e1) >= {"4.2", "4.12"}
    per = "; ".join(
        f"{m.name}: D = {m.d:g} p.u., "
        + ", ".join(f"op {op} P_m = {v[m.name][0]:g}" for op, v in case.ops.items())
        + ", so at omega = omega_0 the printed (4.2) balances only at P_e = P_m - D = "
        + ", ".join(f"{v[m.name][0] - m.d:g}" for v in case.ops.values())
        + " p.u."
        for m in case.machines
    )
    motoring = all(v[m.name][0] - m.d < 0 for m in case.machines for v in case.ops.values())
    out[1] = (
        f"{'Confirmed' if conf1 else 'Not confirmed'}. With absolute omega, printed (4.2) "
        f"minus the deviation form is {brake['text']} (symbolic; equal to -(omega_0/2H) D, "
        f"independent of the speed: {yes_no(brake['constant'])}): a constant braking power "
        f"of D p.u. ({per}). "
        + (
            "Every generator would have to motor at synchronous speed: the printed model has "
            "no generating equilibrium at omega_0. "
            if motoring
            else ""
        )
        + f"Equations whose agreement needs omega read as the deviation here: {labs(e1)}."
    )
    # 2: the sign of I_d in (4.7)
    neg = rows["4.7"].get("negated", {})
    need_c = by_erratum(2)
    need_p = [
        lab
        for lab, r in rows.items()
        if r["consistent"].get("agree")
        and "needs I_d as printed" in str(r["consistent"].get("text", ""))
    ]
    conf2 = bool(neg.get("agree")) and not ok("4.7")
    out[2] = (
        f"{'Confirmed' if conf2 else 'Not confirmed'}: the printed (4.7) sum equals minus the "
        f"consistent I_d ({neg.get('points')} points, max |printed + derived| "
        f"{neg.get('max_abs_diff', float('nan')):.3g}; max |printed - derived| "
        f"{rows['4.7']['max_abs_diff']:.3g}). Agree only with the consistent sign: "
        f"{labs(need_c)}; only with the printed (4.7) sign: {labs(need_p)}. The seed mixes "
        "the two conventions; (4.4) itself is the correct physical definition, not an erratum."
    )
    # 3: deviation speeds in (4.13), (4.14)
    e3 = by_erratum(3)
    out[3] = (
        f"{'Confirmed' if '4.13r' in e3 else 'Not confirmed'} as a reading: (4.13) with v_f "
        f"from (4.14) holds as printed with absolute speeds: {yes_no(ok('4.13'))} (the two "
        "omega_0 Q_e parts cancel), but its interconnection terms alone (4.13r) agree as "
        f"printed: {yes_no(ok('4.13r'))} (max abs diff {rows['4.13r']['max_abs_diff']:.3g}, "
        f"the size of omega_0 Q_e terms). Agree only with omega read as the deviation: {labs(e3)}."
    )
    # 4: the sign in (4.16)
    c16 = cons("4.16")
    out[4] = (
        f"{'Confirmed' if 4 in c16['errata'] else 'Not confirmed'}: (4.16) as printed "
        f"{yes_no(ok('4.16'))}; {c16['text']} (max abs diff {c16['max_abs_diff']:.3g}). "
        "The derived sign is -Delta P_e/T'_do."
    )
    # 5: the proposed law's output
    c_eq = cons("prop_eqiq")
    pe_any = cons("prop_pe")["agree"]
    ops_txt = ", ".join(
        f"op {x['op']} {x['machine']} {x['r_one_axis_pu']:.3f}" for x in ta["r_at_ops"]
    )
    out[5] = (
        f"The proposed law linearizes E_q I_q exactly: one-axis plant {yes_no(c_eq['agree'])} "
        f"({c_eq['text']}), two-axis plant {yes_no(bool(ta['exact']))} (this yes is for E_q "
        "I_q, not for the seed's claim about P_e). The implied decoupled P_e model holds "
        f"under some reading: {yes_no(pe_any)}. Left over: r = P_e - E_q I_q = {text(r1)} on "
        f"the one-axis plant, at the study's operating points (p.u.): {ops_txt}; on the "
        "two-axis plant r vanishes identically when x'_q = x_q = x_d and E'_d(0) = 0 "
        "(symbolic: r = E'_d I_d, dE'_d/dt = -E'_d/T'_qo). Realizability: the machine's own "
        "E_f enters its measured j_d (via B_ii) and j_q (via G_ii), so a law using them is "
        f"implicit in its own input ({loop_txt}; the laws' own_input equations), and in "
        "the other machines' inputs through their dE'_qj/dt."
    )
    # 6: the bracket before (4.16)
    cb = cons("before 4.16")
    out[6] = (
        f"{'Confirmed' if 6 in cb['errata'] else 'Not confirmed'}: the line before (4.16), "
        f"-(1/T'_do)[(x_d - x'_d) I_d I_q + E'_q j_q], as printed {yes_no(ok('before 4.16'))}; "
        f"{cb['text']}."
    )
    return out


def braking_term(lw: dict[str, laws.Law], s: Any) -> dict[str, Any]:
    """Printed (4.2) minus the deviation form under absolute speeds, in units of
    omega_0/(2H) (a power in p.u.)."""
    rw = {r.label: r for r in seedcheck.rows(lw, s, sym("v_f_1"))}["4.2"]
    ns = seedcheck._ns(s, -1, True, sym("k_e_1"), sym("u_f_1"), sym("v_f_1"))
    g = ca.vertcat(*[x for row in s.g for x in row])
    diff = ca.substitute(rw.printed(ns) - rw.derived(ns), g, ca.DM.zeros(g.numel()))
    diff = algebra.normal(diff * 2 * s.h[0] / s.omega_0)  # lossless, as the seed's Y'_ij
    return {
        "text": f"(omega_0/2H) ({text(diff)})",
        "constant": algebra.is_zero(diff + s.d[0]),
    }


def _abbreviate(
    exprs: list[SX], live: SX, defs: list[tuple[str, SX]], seen: dict[str, SX]
) -> list[SX]:
    """``exprs`` with every maximal non-trivial subexpression of parameters alone (not
    depending on ``live``: states, algebraics, signals) replaced by a named constant
    ``c_k``, appended to ``defs`` (the same subexpression, by its text, gets one name)."""

    def go(e: SX) -> SX:
        if e.is_symbolic() or e.is_constant():
            return e
        if not ca.depends_on(e, live):
            key = str(e)
            if key not in seen:
                name = f"c_{len(defs) + 1}"
                seen[key] = sym(name)
                defs.append((name, e))
            return seen[key]
        deps = [go(e.dep(i)) for i in range(e.n_dep())]
        if len(deps) == 1:
            return SX.unary(e.op(), deps[0])
        return SX.binary(e.op(), deps[0], deps[1])

    return [go(e) for e in exprs]


def component_section(c: components.Component) -> dict[str, Any]:
    """One control component: records, parameters (DYR positions and checks), the state
    and algebraic equations as declared (``T dx/dt = f``, ``0 = g``), the limits, the
    output and the rest point each variable starts from."""
    rows = ["| DYR | parameter | unit | check | meaning |", "|---|---|---|---|---|"]
    for pp in c.params:
        chk: str = pp.check
        if pp.check == "one_of":
            chk = "one of " + ", ".join(f"{a:g}" for a in pp.allowed)
        rows.append(
            f"| {pp.dyr if pp.dyr is not None else '-'} | `{pp.name}` | {pp.unit or '-'} "
            f"| {chk} | {pp.doc} |"
        )
    sig = ", ".join(f"`{n}`" for n in c.signals)
    intro = (
        f"{c.doc}\n\nRole: {c.role}. PSS/E records: {', '.join(c.records)}. "
        f"Signals: {sig or 'none'}. Output: `{c.output}`.\n\n" + "\n".join(rows)
    )
    if c.notes:
        intro += "\n\nNotes:\n\n" + "\n".join(f"- {n}" for n in c.notes)
    live = ca.vertcat(*[v.sx for v in c.vars], *c.signals.values(), c.out0)
    defs: list[tuple[str, SX]] = []
    seen: dict[str, SX] = {}

    def ab(e: SX) -> SX:
        return _abbreviate([e], live, defs, seen)[0]

    eqs: list[dict[str, Any]] = []
    for v in c.vars:
        init = "" if v.init is None else f"rest: {text(ab(v.init))}"
        if v.rest is not None:
            init += f"; at rest fixed by 0 = {text(ab(v.rest))} (in place of its equation)"
        assert v.eq is not None
        if v.kind == "x":
            assert v.t_const is not None
            t = text(v.t_const)
            lhs_t = f"{t} d{v.name}/dt" if t != "1" else f"d{v.name}/dt"
            vn = latex_name(v.name)
            lhs_l = rf"{latex(v.t_const)}\,\dot{{{vn}}}" if t != "1" else rf"\dot{{{vn}}}"
            eqs.append(eq(v.label, v.name, lhs_l, lhs_t, ab(v.eq), f"{v.doc} {init}".strip()))
        else:
            eqs.append(
                eq(v.label, v.name, "0", "0", ab(v.eq), f"{v.doc} ({v.name}) {init}".strip())
            )
    for lim in c.limiters:
        lo, hi, u = ab(lim.lo), ab(lim.hi), ab(lim.u)
        eqs.append(
            eq_raw(
                "",
                lim.name,
                rf"{latex(lo)} \le {latex_name(lim.var)} \le {latex(hi)}",
                f"{text(lo)} <= {lim.var} <= {text(hi)}",
                f"{lim.kind} limit on {lim.var}"
                + (
                    ""
                    if lim.kind == "anti_windup"
                    else f", holding {lim.held}"
                    if lim.held
                    else f", unlimited value {text(u)}"
                ),
            )
        )
    if defs:
        intro += "\n\nConstants of the parameters in the equations below:\n\n" + "\n".join(
            f"- `{n} = {text(e)}`" for n, e in defs
        )
    return {"id": c.kind, "title": f"{c.kind.upper()} ({c.role})", "intro": intro, "equations": eqs}


def build(groups: list[Any]) -> dict[str, Any]:
    lws, s = laws.cached()
    lw = {law.name: law for law in lws}
    case = studycase.load()
    ops = op_points(case)
    errata = seedcheck.run(lw, s)
    seed = {r["equation"]: r for r in errata}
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
            "Damping on the speed deviation (erratum 1); V_d = x'_d I_q, V_q = E'_q - x'_d I_d.",
        ),
        model_section(
            models.two_axis(),
            "Two-axis model",
            "Physics-notes form; x_q, x'_q, T'_qo are assumptions (not seed data).",
        ),
        model_section(
            models.genrou(),
            "GENROU (round rotor, subtransient, saturation of |psi''|)",
            "PSS/E GENROU in ANDES 2.0's equations (Flux0 stator, x''_q = x''_d): the source "
            "[psi''_d, psi''_q] sits behind r_a + j x''_d; states E'_q, E'_d and the damper "
            "fluxes psi_kd, psi_kq (ANDES e1q, e1d, e2d, e2q).",
        ),
        model_section(
            models.gensal(),
            "GENSAL (salient pole, subtransient, saturation of E'_q)",
            "PSS/E GENSAL in OpenIPSL's equations (x''_q = x''_d): the source "
            "[psi''_d, psi''_q] sits behind r_a + j x''_d; states E'_q, psi_kd, psi''_q.",
        ),
        network_section(),
    ]
    extra, ta, r1 = proposed_extra(lw["proposed"], ops, case.path.name)
    for law in lws:
        sections.append(
            law_section(law, seed, s, ta, r1, extra if law.name == "proposed" else None)
        )
    sections.append(synthesis_section())
    sections.append(lq_section(case))
    for c, _ in controls.declarations():
        if not c.kind.startswith("block_"):
            sections.append(component_section(c))
    pe_ok = bool(ta["p_e_residual_max_abs"] < 1e-8)
    errata += [
        {
            "equation": "prop_two_axis",
            "kind": "derived",
            "printed": r"\text{(not printed: the output the law linearizes)}",
            "derived": r"\frac{d}{dt}(E_q I_q) = -\frac{E_q I_q - P_m}{T'_{do}} + \frac{\hat v_f}{T'_{do}}",
            "agree": bool(ta["exact"]),
            "points": ta["points"],
            "max_abs_diff": ta["e_q_i_q_max_abs_diff"],
            "consistent": {
                "agree": bool(ta["exact"]),
                "text": "consistent reading only (two-axis plant, implicit currents, x'_q != x'_d)",
            },
            "note": "Two-axis plant. This yes is for E_q I_q, not for the seed's claim about "
            "P_e (next row).",
            "erratum": 5,
            "readings": [],
        },
        {
            "equation": "prop_two_axis_pe",
            "kind": "implied",
            "printed": r"\Delta\dot P_{e_i} = -\frac{1}{T'_{do_i}}\Delta P_{e_i}"
            r" + \frac{1}{T'_{do_i}}\hat v_{f_i}\ \text{(implied, two-axis plant)}",
            "derived": r"\Delta\dot P_e = -\frac{\Delta P_e}{T'_{do}} + \frac{\hat v_f}{T'_{do}}"
            r" + \dot r + \frac{r}{T'_{do}}",
            "agree": pe_ok,
            "points": ta["points"],
            "max_abs_diff": ta["p_e_residual_max_abs"],
            "consistent": {
                "agree": pe_ok,
                "text": ("yes" if pe_ok else "no")
                + " in general (consistent reading); r = 0 identically when x'_q = x_q = x_d "
                "and E'_d(0) = 0 (symbolic, law_proposed.md)",
            },
            "note": "Two-axis plant at random, not operating, points; r = " + text(ta["r"]) + ".",
            "erratum": 5,
            "readings": [],
        },
    ]
    verdicts = errata_verdicts(
        {r["equation"]: r for r in errata},
        braking_term(lw, s),
        ta,
        r1,
        case,
        {k: own_input_loop(lw[k], s)[0] for k in ("alternative", "proposed")},
    )
    return {
        "sections": sections,
        "errata": errata,
        "errata_verdicts": [{"erratum": k, "verdict": v} for k, v in sorted(verdicts.items())],
    }


def synthesis_section() -> dict[str, Any]:
    """The laws synthesized from each machine model (``--law exact``): relative degree,
    input gain, domain, zero dynamics, the verdicts on the seed's laws, and what every
    law reads and whether it is measurable at the terminals."""
    syn = synthesis.cached()
    ver = synthesis.verdicts()
    eqs: list[dict[str, Any]] = []
    checks: dict[str, Any] = {}
    for sy in syn:
        t_do = sy.model.p["t_do_prime"]
        eqs.append(
            eq(
                "",
                f"l_g_p_e_{sy.kind}",
                rf"L_g P_e\big|_{{\text{{{sy.kind}}}}}",
                f"L_g P_e ({sy.kind})",
                algebra.normal(sy.den / t_do),
                f"the law's domain: den = T'_do L_g P_e = {text(sy.den)} != 0 (the run-time "
                "guard); relative degree 1.",
            )
        )
        if sy.zero_states and sy.a_z.numel() == 1:
            eqs.append(
                eq(
                    "",
                    f"zero_dynamics_{sy.kind}",
                    rf"A_z\big|_{{\text{{{sy.kind}}}}}",
                    f"A_z ({sy.kind})",
                    algebra.normal(sy.a_z),
                    f"zero dynamics of {', '.join(sy.zero_states)} with P_e held by the law "
                    "and the currents held.",
                )
            )
        checks[sy.kind] = {
            "relative_degree": 1,
            "den": text(sy.den),
            "zero_dynamics_states": ", ".join(sy.zero_states) or "none",
            "zero_dynamics_kernel": (
                f"law_exact_{sy.kind}::zero_dynamics ({len(sy.zero_states)} x "
                f"{len(sy.zero_states)})"
                if sy.zero_states
                else "none"
            ),
        }
    one = ver["flux_decay"]
    a, e = one["equals_alternative_4_18"], one["equals_existing_4_15_under_its_rate_rule"]
    two = ver["two_axis"]["equals_proposed_plus_uncancelled"]
    checks["one_axis_equals_4_18"] = dict(a)
    checks["one_axis_equals_4_15_under_its_rate_rule"] = dict(e)
    checks["two_axis_equals_proposed_plus_uncancelled"] = {
        k: (text(v) if k == "r" else v) for k, v in two.items()
    }
    verdict = (
        "On the one-axis model the synthesized law is the alternative law (4.18): "
        f"{'yes' if a['symbolic'] else 'no'} (symbolic; {a['points']} points, max abs diff "
        f"{a['max_abs_diff']:.3g}); with the existing law's own-frame rate rule for the "
        "currents it is the existing law (4.15): "
        f"{'yes' if e['symbolic'] else 'no'} (symbolic; max abs diff {e['max_abs_diff']:.3g}). "
        "On the two-axis model it is the proposed law plus the term the proposed law leaves "
        f"uncancelled, -(r + T'_do dr/dt)/I_q with r = P_e - E_q I_q = {text(two['r'])}: "
        f"{'yes' if two['symbolic'] else 'no'} (symbolic; max abs diff "
        f"{two['max_abs_diff']:.3g})."
    )
    rows = [
        "| law | model | reads | not measurable at the terminals |",
        "|---|---|---|---|",
    ]
    notes: dict[str, str] = {}
    for r in synthesis.measurement_rows():
        rows.append(
            f"| {r['law']} | {r['model']} | {', '.join(f'`{n}`' for n in r['reads'])} "
            f"| {', '.join(f'`{n}`' for n in r['needs_observer']) or '-'} |"
        )
        for n, how in r["how"].items():
            notes.setdefault(n, how)
    how = "\n".join(f"- `{n}`: {h}" for n, h in sorted(notes.items()))
    intro = (
        "For each machine model with the field voltage E_f as input and its electrical "
        "power P_e as output (the model's `p_e` output), with the terminal currents and "
        "their rates j_d, j_q measured: dP_e/dt = L_f P_e + L_g P_e E_f along the model "
        "(CasADi jacobians of P_e and the model's right-hand side), and the law E_f = "
        "((v - (P_e - P_m))/T'_do - L_f P_e) / L_g P_e makes T'_do dP_e/dt = -(P_e - P_m) + v "
        "exactly: the seed's linear design model (4.11)-(4.13) with its outer loop v = "
        "-k_delta (delta - delta_0) - k_omega omega_dev - k_p (P_e - P_m), so the same gains "
        "apply. The states besides delta, omega_dev and e_q_prime are its zero dynamics. "
        "`--law exact` runs it on every model with a field.\n\n"
        "What each law reads (states and measurements; parameters, gains and P_m aside) "
        "and how each quantity is obtained at the machine:\n\n" + "\n".join(rows) + "\n\n" + how
    )
    return {
        "id": "law_exact",
        "title": "Laws synthesized from the machine models (--law exact)",
        "intro": intro,
        "equations": eqs,
        "checks": checks,
        "verdict": verdict,
    }
