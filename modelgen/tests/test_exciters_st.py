"""Static exciters (EXST1, ESST1A, ESST3A, ESST4B): rest-point initialization on a GENROU
machine's load-flow point, zero time constants, the rectifier pieces and the IR."""

from __future__ import annotations

import cmath
import math

import casadi as ca
import pytest

from dfl_modelgen import blocks, controls, ir
from dfl_modelgen.components import Component, group
from dfl_modelgen.controls import exciters_st

# DYR records (numeric fields after the ID). ESST3A and EXST1: IEEE 14 (ANDES's
# ieee14.dyr); ESST1A and ESST4B: typical data (IEEE 421.5 / OpenIPSL sample values).
RECORDS: dict[str, list[float]] = {
    "esst3a": [0.02, 0.2, -0.2, 8.0, 1.0, 5.0, 20.0, 0.0, 99.0, -99.0, 1.0, 3.67, 0.435, 5.48]
    + [0.01, 0.0098, 3.86, 3.33, 0.4, 99.0, 0.0],
    "exst1": [0.02, 99.0, -99.0, 0.0, 0.02, 50.0, 0.02, 9999.0, -9999.0, 0.0, 0.01, 1.0],
    # UEL VOS TR VIMAX VIMIN TC TB TC1 TB1 KA TA VAMAX VAMIN VRMAX VRMIN KC KF TF KLR ILR
    "esst1a": [1, 1, 0.02, 0.2, -0.2, 2.5, 13.25, 0.0, 0.0, 210.0, 0.04, 9.0, -5.43]
    + [6.43, -6.0, 0.038, 0.03, 1.0, 4.54, 4.4],
    # TR KPR KIR VRMAX VRMIN TA KPM KIM VMMAX VMMIN KG KP KI VBMAX KC XL THETAP
    "esst4b": [0.3, 2.97, 2.97, 1.0, -0.87, 0.01, 1.0, 0.2, 1.0, -0.87, 0.1, 6.73, 0.1, 8.41]
    + [0.1, 0.02, 5.0],
}

# (P, Q, V_t, x_d, x_q): GENROU rest points with X_ad I_fd between 1.5 and 2.5. IEEE 14's
# GENROU (x_d 1.8, x_q 1.75) gives 1.39 at P 0.4, Q 0.1, hence the larger Q (or x_d).
POINTS = [(0.4, 0.3, 1.02, 1.8, 1.75), (0.8, 0.3, 1.02, 1.8, 1.75), (0.4, 0.1, 1.02, 2.2, 2.1)]

# Parameters set to zero in the zero-time-constant case (where the model has them).
ZERO_T = ("t_r", "t_b", "t_c", "t_b1", "t_c1", "t_a", "t_m")


def components() -> dict[str, Component]:
    return {c.kind: c for c, _ in exciters_st.declarations()}


def genrou_rest(p: float, q: float, v: float, x_d: float, x_q: float) -> dict[str, float]:
    """Unsaturated GENROU at rest (r_a = 0): delta on E_Q = V + j x_q I, machine frame
    X_d + j X_q = j X e^{-j delta} (models.py), X_ad I_fd = E_q = v_q + x_d i_d."""
    vt = complex(v, 0.0)
    it = (complex(p, q) / vt).conjugate()
    delta = cmath.phase(vt + 1j * x_q * it)
    rot = 1j * cmath.exp(-1j * delta)
    vdq, idq = vt * rot, it * rot
    e_fd = vdq.imag + x_d * idq.real
    assert abs(vdq.real - x_q * idq.imag) < 1e-12  # d axis at rest
    assert abs(vdq.real * idq.real + vdq.imag * idq.imag - p) < 1e-12
    assert abs(vdq.imag * idq.real - vdq.real * idq.imag - q) < 1e-12
    return {
        "v_t": abs(vt),
        "v_d": vdq.real,
        "v_q": vdq.imag,
        "i_d": idq.real,
        "i_q": idq.imag,
        "xad_ifd": e_fd,
        "v_s": 0.0,
        "v_re": vt.real,
        "v_im": vt.imag,
        "i_re": it.real,
        "i_im": it.imag,
    }


def param_values(c: Component, record: list[float], **override: float) -> dict[str, float]:
    vals = {}
    for p in c.params:
        if p.dyr is not None:
            vals[p.name] = float(record[p.dyr - 1])
        else:
            assert p.default is not None, p.name
            vals[p.name] = p.default
    for k, v in override.items():
        if k in vals:
            vals[k] = v
    return vals


def rest_system(
    c: Component, pv: dict[str, float], rest: dict[str, float]
) -> tuple[ca.Function, list[float], list[str]]:
    """The rest-point residual f, g, output - E_fd0 as a function of w = (states,
    algebraics, v_ref), with its Jacobian; the initial guess (the ``init_guess``
    kernel) and the names of w."""
    e_fd0 = rest["xad_ifd"]
    grp = group(c)
    guess_k = next(k for k in grp.kernels if k.name == "init_guess")
    sig_names = c.signal_names()
    s_vals = [0.0 if n == "v_ref" else rest[n] for n in sig_names]
    p_vals = [pv[p.name] for p in c.params]
    w0 = ir.build_function(guess_k)(s_vals, p_vals, [e_fd0]).full().ravel()
    vars_ = c.states + c.algebraics
    v_ref = c.signals["v_ref"]
    w = ca.vertcat(*[v.sx for v in vars_], v_ref)
    out = c.var(c.output).sx
    res = ca.vertcat(*[v.eq for v in c.states], *[v.eq for v in c.algebraics], out - e_fd0)
    fixed = [(c.signals[n], rest[n]) for n in sig_names if n != "v_ref"]
    fixed += [(p.sx, pv[p.name]) for p in c.params]
    res = ca.substitute(res, ca.vertcat(*[a for a, _ in fixed]), ca.DM([b for _, b in fixed]))
    fun = ca.Function("r", [w], [res, ca.jacobian(res, w)])
    return fun, list(w0), [v.name for v in vars_] + ["v_ref"]


def solve_rest(
    c: Component, pv: dict[str, float], rest: dict[str, float], perturb: float = 0.0
) -> tuple[dict[str, float], float, int]:
    """Initial guess refined by Newton on f = 0, g = 0, output - E_fd0 = 0 in (states,
    algebraics, v_ref); ``perturb`` moves the guess first (relative, alternating signs),
    so that a singular Jacobian cannot hide behind an exact guess. Returns the
    solution, the distance of the (unperturbed) guess from it and the iterations."""
    fun, w0, names = rest_system(c, pv, rest)
    start = [v + perturb * (1.0 + abs(v)) * (-1) ** i for i, v in enumerate(w0)]
    x = ca.DM(start)
    it = 0
    for it in range(1, 30):  # noqa: B007
        r, jac = fun(x)
        if float(ca.norm_inf(r)) < 1e-14:
            break
        x = x - ca.solve(jac, r)
    r, _ = fun(x)
    assert float(ca.norm_inf(r)) < 1e-12, (c.kind, float(ca.norm_inf(r)))
    sol = dict(zip(names, x.full().ravel(), strict=True))
    return sol, float(ca.norm_inf(x - ca.DM(w0))), it


def limits_at(c: Component, pv: dict[str, float], rest: dict[str, float], sol: dict[str, float]):
    subs = [(v.sx, sol[v.name]) for v in c.vars] + [(p.sx, pv[p.name]) for p in c.params]
    subs += [(c.signals[n], sol["v_ref"] if n == "v_ref" else rest[n]) for n in c.signal_names()]
    a = ca.vertcat(*[s for s, _ in subs])
    b = ca.DM([v for _, v in subs])
    out = []
    for lim in c.limiters:
        u = c.var(lim.var).sx if lim.kind == "anti_windup" else lim.u
        vals = [float(ca.evalf(ca.substitute(e, a, b))) for e in (u, lim.lo, lim.hi)]
        out.append((lim.name, *vals))
    return out


CASES = [(k, pt) for k in RECORDS for pt in POINTS]


@pytest.mark.parametrize(("kind", "point"), CASES)
def test_rest_point_initializes(kind: str, point: tuple[float, ...]) -> None:
    c = components()[kind]
    rest = genrou_rest(*point)
    assert 1.5 <= rest["xad_ifd"] <= 2.5
    pv = param_values(c, RECORDS[kind])
    sol, dist, iters = solve_rest(c, pv, rest)
    # The guesses are ANDES's closed-form rest point: exact up to rounding.
    assert dist < 1e-9, (kind, dist)
    assert iters <= 3
    assert abs(sol[c.output] - rest["xad_ifd"]) < 1e-12
    for name, u, lo, hi in limits_at(c, pv, rest, sol):
        assert lo < u < hi, (kind, name, lo, u, hi)
    # The Newton is well posed: from a guess 1e-3 off it converges to the same point.
    sol2, _, iters2 = solve_rest(c, pv, rest, perturb=1e-3)
    assert iters2 <= 8
    assert max(abs(sol2[n] - sol[n]) for n in sol) < 1e-12


@pytest.mark.parametrize(("kind", "point"), CASES)
def test_zero_time_constants_initialize(kind: str, point: tuple[float, ...]) -> None:
    c = components()[kind]
    rest = genrou_rest(*point)
    pv = param_values(c, RECORDS[kind], **dict.fromkeys(ZERO_T, 0.0))
    zeroed = [n for n in ZERO_T if n in pv]
    assert "t_r" in zeroed
    sol, dist, _ = solve_rest(c, pv, rest)
    assert dist < 1e-9, (kind, dist)
    solve_rest(c, pv, rest, perturb=1e-3)
    for name, u, lo, hi in limits_at(c, pv, rest, sol):
        assert lo < u < hi, (kind, name, lo, u, hi)


def test_exst1_and_esst3a_rest_values_match_andes_closed_form() -> None:
    rest = genrou_rest(*POINTS[1])
    e_fd0 = rest["xad_ifd"]
    c = components()["exst1"]
    pv = param_values(c, RECORDS["exst1"])
    sol, _, _ = solve_rest(c, pv, rest)
    assert abs(sol["v_ref"] - (rest["v_t"] + e_fd0 / pv["k_a"])) < 1e-13
    c = components()["esst3a"]
    pv = param_values(c, RECORDS["esst3a"])
    sol, _, _ = solve_rest(c, pv, rest)
    # V_E from the network-frame phasors (ANDES's formula is written in d-q).
    kpc = pv["k_p"] * cmath.exp(1j * math.radians(pv["theta_p"]))
    vt, it = complex(rest["v_re"], rest["v_im"]), complex(rest["i_re"], rest["i_im"])
    v_e = abs(kpc * vt + 1j * (pv["k_i"] + kpc * pv["x_l"]) * it)
    assert abs(sol["v_e"] - v_e) < 1e-13
    i_n = pv["k_c"] * e_fd0 / v_e
    v_b = v_e * (1 - 0.577 * i_n)
    assert abs(sol["v_b"] - v_b) < 1e-13
    v_r = e_fd0 / v_b / pv["k_m"] + pv["k_g"] * e_fd0
    assert abs(sol["v_r"] - v_r) < 1e-12
    assert abs(sol["v_ref"] - (rest["v_t"] + v_r / pv["k_a"])) < 1e-13


def test_esst1a_current_limiter_active_at_rest() -> None:
    """ILR below the field current: V_A = E_fd0 + KLR (I_fd - ILR) (ANDES's V_A0)."""
    c = components()["esst1a"]
    rest = genrou_rest(*POINTS[1])
    pv = param_values(c, RECORDS["esst1a"], i_lr=1.5)
    sol, dist, _ = solve_rest(c, pv, rest)
    assert dist < 1e-9
    v_a0 = rest["xad_ifd"] + pv["k_lr"] * (rest["xad_ifd"] - 1.5)
    assert abs(sol["v_a"] - v_a0) < 1e-12
    assert abs(sol["v_ref"] - (rest["v_t"] + v_a0 / pv["k_a"])) < 1e-13


def test_esst4b_rest_is_zero_error() -> None:
    c = components()["esst4b"]
    rest = genrou_rest(*POINTS[0])
    pv = param_values(c, RECORDS["esst4b"])
    sol, _, _ = solve_rest(c, pv, rest)
    assert abs(sol["v_i"]) < 1e-13
    assert abs(sol["v_ref"] - rest["v_t"]) < 1e-13
    assert abs(sol["pi_r"] - pv["k_g"] * rest["xad_ifd"]) < 1e-13


@pytest.mark.parametrize("gain", ["k_ir", "k_im"])
def test_esst4b_zero_integral_gain_is_singular(gain: str) -> None:
    """Known limitation (notes): with KIR = 0 or KIM = 0 the integrator's rest value is
    free and the initialization Jacobian is singular."""
    c = components()["esst4b"]
    rest = genrou_rest(*POINTS[0])
    pv = param_values(c, RECORDS["esst4b"], **{gain: 0.0})
    fun, w0, _ = rest_system(c, pv, rest)
    _, jac = fun(ca.DM(w0))
    assert ca.sprank(ca.sparsify(jac)) < jac.size1()


def _fex_ref(i_n: float) -> float:
    if i_n <= 0:
        return 1.0
    if i_n <= 0.433:
        return 1 - 0.577 * i_n
    if i_n <= 0.75:
        return math.sqrt(0.75 - i_n**2)
    if i_n <= 1:
        return 1.732 * (1 - i_n)
    return 0.0


def test_rectifier_fex_pieces_and_finite_jacobian() -> None:
    u = ca.SX.sym("u")
    fex = blocks.rectifier_fex(u)
    f = ca.Function("f", [u], [fex, ca.jacobian(fex, u)])
    for x in (-0.5, 0.0, 0.2, 0.433, 0.5, 0.75, 0.8, 0.9, 1.0, 1.2, 2.0):
        val, der = (float(v) for v in f(x))
        assert abs(val - _fex_ref(x)) < 1e-15, x
        assert math.isfinite(der), x
    # Continuous up to PSS/E's rounded constants.
    for b in (0.0, 0.433, 0.75, 1.0):
        lo, hi = float(f(b - 1e-12)[0]), float(f(b + 1e-12)[0])
        assert abs(hi - lo) < 2e-4


def test_declarations_complete() -> None:
    for c in components().values():
        assert c.role == "exciter" and c.output == "e_fd"
        assert c.notes
        for p in c.params:
            assert p.doc and p.check in ("positive", "nonneg", "any", "nonzero")
        dyr = sorted(p.dyr for p in c.params if p.dyr is not None)
        assert dyr == list(range(1, len(dyr) + 1)), c.kind
        assert len(dyr) == len(RECORDS[c.kind])


def test_controls_ir() -> None:
    [ir.to_ir(g.name, k) for g in controls.groups() for k in g.kernels]
