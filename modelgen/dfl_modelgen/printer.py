"""A small CasADi-SX printer: LaTeX and one-line text, with operator precedence.

Symbols print by name; LaTeX names come from :data:`LATEX` (a trailing machine index
``_1`` or node pair ``_1_2`` becomes a subscript).  Shared subexpressions are printed
in full (the tree, not the DAG), so callers print compact, named forms.
"""

from __future__ import annotations

import re

import casadi as ca

from .symbols import SX

# base name -> (LaTeX without index, LaTeX with index %s)
LATEX: dict[str, tuple[str, str]] = {
    "delta": (r"\delta", r"\delta_{%s}"),
    "delta_0": (r"\delta_{0}", r"\delta_{0%s}"),
    "delta_i": (r"\delta_{i}", r"\delta_{i}"),
    "delta_j": (r"\delta_{j}", r"\delta_{j}"),
    "delta_ij": (r"\delta_{ij}", r"\delta_{ij}"),
    "omega": (r"\omega", r"\omega_{%s}"),
    "omega_dev": (r"\Delta\omega", r"\Delta\omega_{%s}"),
    "omega_dev_i": (r"\Delta\omega_{i}", r"\Delta\omega_{i}"),
    "omega_dev_j": (r"\Delta\omega_{j}", r"\Delta\omega_{j}"),
    "omega_0": (r"\omega_{0}", r"\omega_{0}"),
    "e_q_prime": ("E'_{q}", "E'_{q%s}"),
    "e_d_prime": ("E'_{d}", "E'_{d%s}"),
    "e_q_prime_dot": (r"\dot E'_{q}", r"\dot E'_{q%s}"),
    "e_d_prime_dot": (r"\dot E'_{d}", r"\dot E'_{d%s}"),
    "e_q_j": ("e_{qj}", "e_{qj}"),
    "e_d_j": ("e_{dj}", "e_{dj}"),
    "e_q_dot_j": (r"\dot e_{qj}", r"\dot e_{qj}"),
    "e_d_dot_j": (r"\dot e_{dj}", r"\dot e_{dj}"),
    "e_f": ("E_{f}", "E_{f%s}"),
    "e_q": ("E_{q}", "E_{q%s}"),
    "e_d_source": ("E^{s}_{d}", "E^{s}_{d%s}"),
    "i_d": ("I_{d}", "I_{d%s}"),
    "i_q": ("I_{q}", "I_{q%s}"),
    "j_d": ("j_{d}", "j_{d%s}"),
    "j_q": ("j_{q}", "j_{q%s}"),
    "p_e": ("P_{e}", "P_{e%s}"),
    "q_e": ("Q_{e}", "Q_{e%s}"),
    "p_m": ("P_{m}", "P_{m%s}"),
    "h": ("H", "H_{%s}"),
    "d": ("D", "D_{%s}"),
    "t_do_prime": ("T'_{do}", "T'_{do%s}"),
    "t_qo_prime": ("T'_{qo}", "T'_{qo%s}"),
    "x_d": ("x_{d}", "x_{d%s}"),
    "x_d_prime": ("x'_{d}", "x'_{d%s}"),
    "x_q": ("x_{q}", "x_{q%s}"),
    "x_q_prime": ("x'_{q}", "x'_{q%s}"),
    "r_a": ("r_{a}", "r_{a%s}"),
    "x_d_dprime": ("x''_{d}", "x''_{d%s}"),
    "x_l": ("x_{l}", "x_{l%s}"),
    "t_do_dprime": ("T''_{do}", "T''_{do%s}"),
    "t_qo_dprime": ("T''_{qo}", "T''_{qo%s}"),
    "s_1_0": ("S_{1.0}", "S_{1.0%s}"),
    "s_1_2": ("S_{1.2}", "S_{1.2%s}"),
    "psi_kd": (r"\psi_{kd}", r"\psi_{kd%s}"),
    "psi_kq": (r"\psi_{kq}", r"\psi_{kq%s}"),
    "psi_d_dprime": (r"\psi''_{d}", r"\psi''_{d%s}"),
    "psi_q_dprime": (r"\psi''_{q}", r"\psi''_{q%s}"),
    "psi_dprime": (r"|\psi''|", r"|\psi''_{%s}|"),
    "s_e": ("S_{e}", "S_{e%s}"),
    "sat_a": ("A_{s}", "A_{s%s}"),
    "sat_b": ("B_{s}", "B_{s%s}"),
    "xad_ifd": ("X_{ad} I_{fd}", "X_{ad} I_{fd%s}"),
    "xaq_i1q": ("X_{aq} I_{1q}", "X_{aq} I_{1q%s}"),
    "psi_kd_dot": (r"\dot\psi_{kd}", r"\dot\psi_{kd%s}"),
    "psi_kq_dot": (r"\dot\psi_{kq}", r"\dot\psi_{kq%s}"),
    "psi_q_dprime_dot": (r"\dot\psi''_{q}", r"\dot\psi''_{q%s}"),
    "e_q_source": ("E^{s}_{q}", "E^{s}_{q%s}"),
    "k_e": ("k_{e}", "k_{e%s}"),
    "u_f": ("u_{f}", "u_{f%s}"),
    "v_f": ("v_{f}", "v_{f%s}"),
    "v_hat": (r"\hat v_{f}", r"\hat v_{f%s}"),
    "k_delta": (r"K_{\delta}", r"K_{\delta%s}"),
    "k_omega": (r"K_{\omega}", r"K_{\omega%s}"),
    "k_p": ("K_{P}", "K_{P%s}"),
    "g": ("G", "G_{%s}"),
    "b": ("B", "B_{%s}"),
    "y": ("Y'", "Y'_{%s}"),
    "g_ij": ("G_{ij}", "G_{ij}"),
    "b_ij": ("B_{ij}", "B_{ij}"),
    "v_inf": (r"V_{\infty}", r"V_{\infty}"),
    "r": ("r", "r_{%s}"),
    "r_dot": (r"\dot r", r"\dot r_{%s}"),
    "x_dd": (r"\left(x_{d} - x'_{d}\right)", r"\left(x_{d%s} - x'_{d%s}\right)"),
    "d_delta": (r"\Delta\delta", r"\Delta\delta_{%s}"),
    "d_omega": (r"\Delta\omega", r"\Delta\omega_{%s}"),
    "d_p_e": (r"\Delta P_{e}", r"\Delta P_{e%s}"),
}

# plain-text overrides for helper symbols
TEXT = {"x_dd": "(x_d - x_d_prime)"}

_IDX = re.compile(r"^(.*?)_(\d+(?:_\d+)?)$")

P_SUM, P_PROD, P_NEG, P_POW, P_ATOM = 1, 2, 2, 4, 5


def latex_name(name: str) -> str:
    if name in LATEX:
        return LATEX[name][0]
    m = _IDX.match(name)
    if m and m.group(1) in LATEX:
        return LATEX[m.group(1)][1] % m.group(2).replace("_", "")
    return r"\mathrm{" + name.replace("_", r"\_") + "}"


def _num(v: float) -> str:
    if v == 0.5:
        return "0.5"
    if v == int(v) and abs(v) < 1e15:
        return str(int(v))
    return repr(v)


class _P:
    def __init__(self, latex: bool) -> None:
        self.latex = latex

    def go(self, x: SX) -> tuple[str, int]:
        if x.is_symbolic():
            n = x.name()
            return (latex_name(n) if self.latex else TEXT.get(n, n)), P_ATOM
        if x.is_constant():
            v = float(ca.evalf(x))
            s = _num(abs(v))
            return ("-" + s, P_NEG) if v < 0 else (s, P_ATOM)
        op = x.op()
        a = x.dep(0)
        if op == ca.OP_ADD:
            return self.add(a, x.dep(1), False)
        if op == ca.OP_SUB:
            return self.add(a, x.dep(1), True)
        if op == ca.OP_MUL:
            return self.mul(a, x.dep(1))
        if op == ca.OP_DIV:
            return self.div(a, x.dep(1))
        if op == ca.OP_NEG:
            return "-" + self.wrap(a, P_PROD), P_NEG
        if op == ca.OP_TWICE:
            return self.mul(SX(2), a)
        if op == ca.OP_INV:
            return self.div(SX(1), a)
        if op == ca.OP_SQ:
            return self.pow(a, "2")
        if op in (ca.OP_POW, ca.OP_CONSTPOW):
            return self.pow(a, self.go(x.dep(1))[0])
        if op == ca.OP_SQRT:
            inner = self.go(a)[0]
            return (r"\sqrt{" + inner + "}" if self.latex else "sqrt(" + inner + ")"), P_ATOM
        fn = {
            ca.OP_SIN: "sin",
            ca.OP_COS: "cos",
            ca.OP_TAN: "tan",
            ca.OP_EXP: "exp",
            ca.OP_LOG: "log",
            ca.OP_FABS: "abs",
            ca.OP_SIGN: "sgn",
        }.get(op)
        if fn is not None:
            inner = self.go(a)[0]
            if self.latex and fn == "sgn":
                return r"\operatorname{sgn}\left(" + inner + r"\right)", P_ATOM
            if self.latex:
                return "\\" + fn + r"\left(" + inner + r"\right)", P_ATOM
            return fn + "(" + inner + ")", P_ATOM
        two = {ca.OP_FMIN: "min", ca.OP_FMAX: "max", ca.OP_ATAN2: "atan2"}.get(op)
        if two is not None:
            lhs, rhs = self.go(a)[0], self.go(x.dep(1))[0]
            if self.latex and two == "atan2":
                return rf"\operatorname{{atan2}}\left({lhs}, {rhs}\right)", P_ATOM
            if self.latex:
                return rf"\{two}\left({lhs}, {rhs}\right)", P_ATOM
            return f"{two}({lhs}, {rhs})", P_ATOM
        rel = {
            ca.OP_LT: ("<", "<"),
            ca.OP_LE: ("<=", r"\le"),
            ca.OP_EQ: ("==", "="),
            ca.OP_NE: ("!=", r"\ne"),
        }.get(op)
        if rel is not None:
            lhs, rhs = self.go(a)[0], self.go(x.dep(1))[0]
            return f"[{lhs} {rel[1] if self.latex else rel[0]} {rhs}]", P_ATOM
        if op == ca.OP_NOT:
            inner = self.go(a)[0]
            return (r"\lnot " if self.latex else "not ") + inner, P_ATOM
        if op == ca.OP_IF_ELSE_ZERO:
            cond, val = self.go(a)[0], self.go(x.dep(1))[0]
            if self.latex:
                return rf"\left({val}\ \text{{if}}\ {cond}\ \text{{else}}\ 0\right)", P_ATOM
            return f"({val} if {cond} else 0)", P_ATOM
        raise ValueError(f"printer: unsupported op {op}")

    def wrap(self, x: SX, min_prec: int) -> str:
        s, p = self.go(x)
        if p < min_prec:
            return (r"\left(" + s + r"\right)") if self.latex else "(" + s + ")"
        return s

    def add(self, a: SX, b: SX, minus: bool) -> tuple[str, int]:
        left = self.wrap(a, P_SUM)
        if not b.is_symbolic() and not b.is_constant() and b.op() == ca.OP_NEG:
            b, minus = b.dep(0), not minus
        elif b.is_constant() and float(ca.evalf(b)) < 0:
            b, minus = SX(-float(ca.evalf(b))), not minus
        if minus:
            right = self.wrap(b, P_SUM + 1)
            return f"{left} - {right}", P_SUM
        return f"{left} + {self.wrap(b, P_SUM)}", P_SUM

    def mul(self, a: SX, b: SX) -> tuple[str, int]:
        left = self.wrap(a, P_NEG)
        sb, pb = self.go(b)
        if pb <= P_NEG and (pb < P_PROD or sb.startswith("-")):
            sb = (r"\left(" + sb + r"\right)") if self.latex else "(" + sb + ")"
        elif pb < P_PROD:
            sb = (r"\left(" + sb + r"\right)") if self.latex else "(" + sb + ")"
        if self.latex:
            sep = (
                r" \cdot " if sb[:1].isdigit() or left[-1:].isdigit() and sb[:1].isdigit() else " "
            )
            return left + sep + sb, P_PROD
        return left + "*" + sb, P_PROD

    def div(self, a: SX, b: SX) -> tuple[str, int]:
        if self.latex:
            return r"\frac{" + self.go(a)[0] + "}{" + self.go(b)[0] + "}", P_PROD
        return self.wrap(a, P_PROD) + "/" + self.wrap(b, P_POW), P_PROD

    def pow(self, a: SX, e: str) -> tuple[str, int]:
        base = self.wrap(a, P_ATOM)
        if self.latex:
            return base + "^{" + e + "}", P_POW
        return base + "^" + (e if e.isdigit() else "(" + e + ")"), P_POW


def latex(x: SX) -> str:
    return _P(True).go(x)[0]


def text(x: SX) -> str:
    return _P(False).go(x)[0]
