"""DC exciters and SEXS: rest-point initialization (the initial guess, refined by Newton,
solves f = 0, g = 0, E_fd = E_fd0 in the states, algebraic variables and v_ref), limits at
rest, zero time constants, and the generation path."""

from __future__ import annotations

import math
import random
from collections.abc import Callable

import casadi as ca
import pytest

from dfl_modelgen import blocks, controls, ir
from dfl_modelgen.components import SETPOINTS, Component, group
from dfl_modelgen.controls import exciters_dc

# Kundur's EXDC2 record (after `bus 'EXDC2' id`).
KUNDUR_EXDC2 = "0.02 20.0 0.02 1.0 1.0 5.2 -4.16 1.0 0.83 0.0754 1.246 0.0 0.0 0.0 1.0 1.0"
# Typical records (PSS/E manual example data), with saturation active above A ~ 2.4.
IEEET1_REC = "0.0 400.0 0.04 7.3 -7.3 1.0 0.8 0.03 1.0 0.0 2.8 0.04 3.73 0.33"
ESDC1A_REC = "0.0 400.0 0.02 1.0 1.0 9.0 -5.43 1.0 0.8 0.03 1.0 0.0 2.8 0.04 3.73 0.33"
SEXS_REC = "0.1 10.0 200.0 0.05 -5.0 5.0"


def record(c: Component, rec: str) -> dict[str, float]:
    """Parameter values from a DYR record's numbers by the declared positions."""
    vals = [float(v) for v in rec.split()]
    assert len(vals) == max(p.dyr or 0 for p in c.params)
    out = {}
    for p in c.params:
        assert p.dyr is not None
        out[p.name] = vals[p.dyr - 1]
    return out


def quad_sat(e1: float, se1: float, e2: float, se2: float, e: float) -> float:
    """ANDES's ExcQuadSat, S_E(E) E, written out independently."""
    if se2 == 0:
        e2, se2 = e2 + 2, se2 + 2
    a = math.sqrt(se1 * e1 / (se2 * e2))
    big_a = e2 - (e1 - e2) / (a - 1)
    big_b = se2 * e2 * (a - 1) ** 2 / (e1 - e2) ** 2 if a != 0 else 0.0
    return big_b * (e - big_a) ** 2 if e > big_a else 0.0


def andes_vref(c: Component, p: dict[str, float], v_t: float, e0: float) -> float:
    """ANDES's closed-form V_ref at rest."""
    if c.kind == "sexs":
        return v_t + e0 / p["k"]
    vx = quad_sat(p["e_1"], p["s_e1"], p["e_2"], p["s_e2"], e0)
    return v_t + (p["k_e"] * e0 + vx) / p["k_a"]


def rest_point(
    c: Component, p: dict[str, float], v_t: float, e0: float
) -> tuple[list[float], list[float], float, Callable[[list[float]], list[float]]]:
    """Newton on f = 0, g = 0, output = out0 from the generated initial guess. Returns
    the guess, the solution, the final residual norm and the residual function."""
    g = group(c, {})
    sig = {"v_t": v_t, "v_s": 0.0, "xad_ifd": e0, "omega_dev_pu": 0.0}
    sp = SETPOINTS[c.role]
    assert sp is not None
    s_names = c.signal_names()
    # the guess must not read the setpoint (unknown until the solve)
    ig = next(k for k in g.kernels if k.name == "init_guess")
    assert not ca.depends_on(ig.outputs[0].expr, c.signals[sp])
    ig_fn = ir.build_function(ig)
    s_val = [math.nan if n == sp else sig[n] for n in s_names]
    p_val = [p[q.name] for q in c.params]
    guess = [float(v) for v in ig_fn(s_val, p_val, [e0]).full().ravel()]
    assert all(math.isfinite(v) for v in guess)

    xs = [v.sx for v in c.states + c.algebraics] + [c.signals[sp]]
    unknown = ca.vertcat(*xs)
    out = c.var(c.output).sx
    res = ca.vertcat(*[v.eq for v in c.states + c.algebraics], out - e0)
    known = [c.signals[n] for n in s_names if n != sp] + [q.sx for q in c.params]
    known_v = [sig[n] for n in s_names if n != sp] + p_val
    res = ca.substitute(res, ca.vertcat(*known), ca.DM(known_v))
    fr = ca.Function("r", [unknown], [res, ca.jacobian(res, unknown)])
    v = ca.DM(guess)
    for _ in range(30):
        r, j = fr(v)
        if float(ca.norm_inf(r)) < 1e-13:
            break
        v = v - ca.solve(j, r)
    r, _ = fr(v)
    sol = [float(x) for x in v.full().ravel()]

    def resid(u: list[float]) -> list[float]:
        return [float(x) for x in fr(ca.DM(u))[0].full().ravel()]

    return guess, sol, float(ca.norm_inf(r)), resid


def limits_inside(c: Component, p: dict[str, float], v_t: float, sol: list[float]) -> None:
    g = group(c, {})
    lk = next(k for k in g.kernels if k.name == "limits")
    f = ir.build_function(lk)
    nx, nz = len(c.states), len(c.algebraics)
    sp = SETPOINTS[c.role]
    sig = {"v_t": v_t, "v_s": 0.0, "xad_ifd": sol[0], "omega_dev_pu": 0.0, sp: sol[-1]}
    args = [sol[:nx]] + ([sol[nx : nx + nz]] if nz else [])
    args += [[sig[n] for n in c.signal_names()], [p[q.name] for q in c.params]]
    u, lo, hi = (r.full().ravel() for r in f(*args))
    for name, uu, ll, hh in zip([lim.name for lim in c.limiters], u, lo, hi, strict=True):
        assert ll < uu < hh, (c.kind, name, ll, uu, hh)


CASES = [
    (exciters_dc.exdc2, KUNDUR_EXDC2, 1.0, 1.9),
    (exciters_dc.ieeet1, IEEET1_REC, 1.0, 2.45),
    (exciters_dc.esdc1a, ESDC1A_REC, 1.0, 2.45),
    (exciters_dc.sexs, SEXS_REC, 1.0, 2.0),
    (exciters_dc.ieeex1, KUNDUR_EXDC2, 1.0, 1.9),
    (exciters_dc.esdc2a, ESDC1A_REC, 0.97, 2.45),
]


@pytest.mark.parametrize(
    ("make", "rec"), [(exciters_dc.ieeex1, KUNDUR_EXDC2), (exciters_dc.esdc2a, ESDC1A_REC)]
)
def test_regulator_limits_move_with_the_terminal_voltage(
    make: Callable[[], Component], rec: str
) -> None:
    """IEEEX1 and ESDC2A: V_RMIN V_T <= V_R <= V_RMAX V_T on the regulator's output (a
    moving non-windup limit holding the regulator's lag state), the same diagram as
    EXDC2 / ESDC1A otherwise."""
    c = make()
    p = record(c, rec)
    lim = next(lim for lim in c.limiters if lim.var == "v_r")
    assert lim.kind == "anti_windup_moving" and lim.held == "v_r_x"
    f = ca.Function("b", [c.signals["v_t"], c.vec_p().sx], [lim.lo, lim.hi])
    for v_t in (0.5, 1.0, 1.07):
        lo, hi = (float(x) for x in f(v_t, [p[q.name] for q in c.params]))
        assert lo == pytest.approx(p["v_rmin"] * v_t, abs=1e-15)
        assert hi == pytest.approx(p["v_rmax"] * v_t, abs=1e-15)
    # The regulator lag reads its limited output (the release test at the bound).
    x = c.var("v_r_x")
    assert x.eq is not None and ca.depends_on(x.eq, c.var("v_r").sx)
    assert not ca.depends_on(x.eq, x.sx)


@pytest.mark.parametrize(("make", "rec", "v_t", "e0"), CASES)
def test_rest_point(make: Callable[[], Component], rec: str, v_t: float, e0: float) -> None:
    c = make()
    p = record(c, rec)
    guess, sol, err, resid = rest_point(c, p, v_t, e0)
    assert err < 1e-12, (c.kind, err)
    # the guess is the closed-form rest point: it already solves the equations
    assert max(abs(r) for r in resid(guess)) < 1e-12, c.kind
    assert max(abs(a - b) for a, b in zip(guess, sol, strict=True)) < 1e-10
    assert abs(sol[-1] - andes_vref(c, p, v_t, e0)) < 1e-12
    limits_inside(c, p, v_t, sol)


def test_saturation_is_exercised() -> None:
    """The IEEET1/ESDC1A test records rest on the saturated part of the curve."""
    p = record(exciters_dc.ieeet1(), IEEET1_REC)
    assert quad_sat(p["e_1"], p["s_e1"], p["e_2"], p["s_e2"], 2.45) > 0
    a, b = blocks.quad_saturation_coeffs(p["e_1"], p["s_e1"], p["e_2"], p["s_e2"])
    # the curve passes through both points: S_E(E_i) E_i
    for e, se in ((p["e_1"], p["s_e1"]), (p["e_2"], p["s_e2"])):
        vx = float(ca.evalf(blocks.quad_saturation(ca.SX(e), a, b)))
        assert abs(vx - se * e) < 1e-12
    # SE(E2) = 0: no saturation
    a0, b0 = blocks.quad_saturation_coeffs(0.0, 0.0, 0.0, 0.0)
    assert float(ca.evalf(b0)) == 0.0 and math.isfinite(float(ca.evalf(a0)))


ZERO_T = [
    (exciters_dc.ieeet1, IEEET1_REC, {"t_r": 0.0, "t_a": 0.0}),
    (exciters_dc.exdc2, KUNDUR_EXDC2, {"t_r": 0.0, "t_b": 0.0, "t_c": 0.0, "t_a": 0.0}),
    (exciters_dc.esdc1a, ESDC1A_REC, {"t_b": 0.0, "t_c": 0.0}),
    (exciters_dc.sexs, SEXS_REC, {"t_b": 0.0, "t_e": 0.0}),
]


@pytest.mark.parametrize(("make", "rec", "zero"), ZERO_T)
def test_zero_time_constants_initialize(
    make: Callable[[], Component], rec: str, zero: dict[str, float]
) -> None:
    c = make()
    p = record(c, rec) | zero
    tc = ir.build_function(next(k for k in group(c, {}).kernels if k.name == "time_constants"))
    t = tc([p[q.name] for q in c.params]).full().ravel()
    assert any(v == 0 for v in t)
    guess, sol, err, resid = rest_point(c, p, 1.02, 2.1)
    assert err < 1e-12, (c.kind, err)
    assert max(abs(r) for r in resid(guess)) < 1e-12
    limits_inside(c, p, 1.02, sol)


def test_vrmax_zero_reads_unlimited() -> None:
    c = exciters_dc.ieeet1()
    p = record(c, IEEET1_REC) | {"v_rmax": 0.0}
    lk = ir.build_function(next(k for k in group(c, {}).kernels if k.name == "limits"))
    nx = len(c.states)
    args = [[1.0] * nx, [1.0, 0.0, 1.0], [p[q.name] for q in c.params]]
    if c.algebraics:
        args.insert(1, [0.0] * len(c.algebraics))
    _, _, hi = (r.full().ravel() for r in lk(*args))
    assert list(hi) == [999.0]


def test_dyr_layouts() -> None:
    names = {
        "ieeet1": [n for n, _ in exciters_dc.IEEET1_LAYOUT],
        "exdc2": [n for n, _ in exciters_dc.EXDC2_LAYOUT],
        "esdc1a": [n for n, _ in exciters_dc.ESDC1A_LAYOUT],
        "sexs": ["t_a_t_b", "t_b", "k", "t_e", "e_min", "e_max"],
    }
    for make in (exciters_dc.ieeet1, exciters_dc.exdc2, exciters_dc.esdc1a, exciters_dc.sexs):
        c = make()
        by_pos = sorted((p.dyr or 0, p.name) for p in c.params)
        assert [n for _, n in by_pos] == names[c.kind]
        assert [pos for pos, _ in by_pos] == list(range(1, len(by_pos) + 1))
        assert c.records == [c.kind.upper()]
        assert c.output in ("e_fd",)


def test_generation_path() -> None:
    for g in controls.groups():
        for k in g.kernels:
            ir.to_ir(g.name, k)
    assert {"ieeet1", "exdc2", "esdc1a", "sexs"} <= {g.name for g in controls.groups()}


def _andes_sat(q: dict[str, float], e: float) -> float:
    return quad_sat(q["e_1"], q["s_e1"], q["e_2"], q["s_e2"], e)


def _andes_ieeet1(q: dict[str, float]) -> dict[str, float]:
    """ANDES IEEET1's e_str, transcribed (names mapped to this project's)."""
    wf_y = q["k_f"] * (q["e_fd"] - q["x_f"]) / q["t_f"]
    vi = q["v_ref"] - q["v_m"] + q["v_s"]
    return {
        "v_m": q["v_t"] - q["v_m"],
        "x_f": q["e_fd"] - q["x_f"],
        "v_r": q["k_a"] * (vi - wf_y) - q["v_r"],
        "e_fd": q["v_r"] - (q["e_fd"] * q["k_e"] + _andes_sat(q, q["e_fd"])),
    }


def _andes_exdc2(q: dict[str, float]) -> dict[str, float]:
    """ANDES EXDC2's e_str, transcribed (T_B > 0; Δω = 0 so that its saturation switch
    on the output is the switch on V_P)."""
    w_y = q["k_f"] * (q["v_p"] - q["x_f"]) / q["t_f"]
    vi = q["v_ref"] - q["v_m"] - w_y + q["v_s"]
    omega = 1 + q["omega_dev_pu"]
    return {
        "v_m": q["v_t"] - q["v_m"],
        "x_f": q["v_p"] - q["x_f"],
        "v_ll": vi - q["v_ll"],
        "v_ll_y": q["t_c"] * (vi - q["v_ll"]) + q["v_ll"] * q["t_b"] - q["v_ll_y"] * q["t_b"],
        "v_r": q["k_a"] * q["v_ll_y"] - q["v_r"],
        "v_p": q["v_r"] - q["k_e"] * q["v_p"] - _andes_sat(q, q["v_p"]),
        "e_fd": omega * q["v_p"] - q["e_fd"],
    }


def _andes_esdc1a(q: dict[str, float]) -> dict[str, float]:
    """ANDES ESDC1A's e_str, transcribed (T_B > 0)."""
    wf_y = q["k_f"] * (q["e_fd"] - q["x_f"]) / q["t_f"]
    vi = q["v_ref"] - q["v_t"] - wf_y + q["v_s"]
    return {
        "x_f": q["e_fd"] - q["x_f"],
        "v_ll": vi - q["v_ll"],
        "v_ll_y": q["t_c"] * (vi - q["v_ll"]) + q["v_ll"] * q["t_b"] - q["v_ll_y"] * q["t_b"],
        "v_r": q["k_a"] * q["v_ll_y"] - q["v_r"],
        "e_fd": q["v_r"] - (q["e_fd"] * q["k_e"] + _andes_sat(q, q["e_fd"])),
    }


def _andes_sexs(q: dict[str, float]) -> dict[str, float]:
    """ANDES SEXS's e_str, transcribed (T_B > 0)."""
    vi = q["v_ref"] - q["v_t"] + q["v_s"]
    t_a = q["t_a_t_b"] * q["t_b"]
    return {
        "v_ll": vi - q["v_ll"],
        "v_ll_y": t_a * (vi - q["v_ll"]) + q["v_ll"] * q["t_b"] - q["v_ll_y"] * q["t_b"],
        "e_fd": q["k"] * q["v_ll_y"] - q["e_fd"],
    }


ANDES = [
    (exciters_dc.ieeet1, IEEET1_REC, _andes_ieeet1),
    (exciters_dc.exdc2, KUNDUR_EXDC2, _andes_exdc2),
    (
        exciters_dc.exdc2,
        "0.02 50.0 0.05 2.0 0.5 5.2 -4.16 0.8 0.83 0.0754 1.246 0.0" " 2.8 0.04 3.73 0.33",
        _andes_exdc2,
    ),
    (exciters_dc.esdc1a, ESDC1A_REC, _andes_esdc1a),
    (exciters_dc.sexs, SEXS_REC, _andes_sexs),
]


@pytest.mark.parametrize(("make", "rec", "andes"), ANDES)
def test_equations_match_andes_off_rest(
    make: Callable[[], Component], rec: str, andes: Callable[[dict[str, float]], dict[str, float]]
) -> None:
    """Away from rest (the rate feedback, the lead-lag and the saturation all active),
    f and g equal ANDES's residuals."""
    c = make()
    p = record(c, rec)
    fn = ca.Function(
        "fg",
        [c.vec_x().sx, c.vec_z().sx, c.vec_s().sx, c.vec_p().sx],
        [ca.vertcat(*[v.eq for v in c.states + c.algebraics])],
    )
    rng = random.Random(7)
    for _ in range(20):
        q = dict(p)
        for v in c.vars:
            q[v.name] = rng.uniform(1.5, 4.0)
        for n in c.signal_names():
            q[n] = {"v_t": rng.uniform(0.9, 1.1), "v_s": rng.uniform(-0.05, 0.05)}.get(
                n, rng.uniform(1.0, 1.2) if n == "v_ref" else 0.0
            )
        ours = fn(
            [q[v.name] for v in c.states],
            [q[v.name] for v in c.algebraics],
            [q[n] for n in c.signal_names()],
            [q[pp.name] for pp in c.params],
        )
        ref = andes(q)
        names = [v.name for v in c.states + c.algebraics]
        assert sorted(ref) == sorted(names)
        for i, n in enumerate(names):
            assert abs(float(ours[i]) - ref[n]) < 1e-12 * (1 + abs(ref[n])), (c.kind, n)
