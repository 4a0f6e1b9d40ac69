"""Governors (TGOV1, IEEEG1, GAST, HYGOV) and stabilizers (IEEEST, ST2CUT): each rests
at the load-flow point of its machine (initial guess + Newton on f = 0, g = 0 and, for a
governor, P_m = P_m0 in the states, algebraic variables and p_ref) with every limit inside
its bounds; zero time constants still initialize; the new blocks have their transfer
functions; the kernels lower to the IR."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from dfl_modelgen import blocks, controls, ir
from dfl_modelgen.components import SETPOINTS, Component, group
from dfl_modelgen.controls import exciters_st, governors, stabilizers

# IEEE 14's records (the fields after bus 'MODEL' id).
IEEE14 = {
    "ieeeg1": "0 0 20.0 0.1 0.0 0.2 1.0 -1.0 0.95 0.0 0.1 0.0 0.0 0.0 0.0 0.0 0.0 0.3 0.0 8.72 0.7 0.0",
    "ieeest": "3 0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.75 1.0 4.2 -2.0 0.1 -0.1 0.0 0.0",
    "st2cut_1": "1 0 0 0 0.0 0.0 0.0 0.0 30.0 30.0 0.23 0.025 0.23 0.025 0.0 0.0 0.06 -0.06 0.0 0.0",
    "st2cut_2": "1 0 0 0 10.0 0.0 0.0 0.0 3.0 3.0 0.15 0.05 0.15 0.05 0.15 0.05 0.05 -0.05 0.0 0.0",
    "tgov1": "0.05 0.05 1.05 0.3 1.0 2.1 0.0",
}
# Typical data (PSS/E manual examples).
TYPICAL = {
    # R T1 T2 T3 AT KT VMAX VMIN DTURB
    "gast": "0.05 0.4 0.1 3.0 1.0 2.0 1.0 -0.05 0.0",
    # R r Tr Tf Tg VELM GMAX GMIN TW At DTURB qNL
    "hygov": "0.04 0.3 5.0 0.05 0.5 0.2 1.0 0.0 1.0 1.2 0.5 0.08",
}
P_M0 = 0.4
THETA_0 = -0.2
REST = {"omega_dev_pu": 0.0, "p_e": P_M0, "p_m": P_M0, "v_t": 1.02, "theta_t": THETA_0}

BUILDERS = {
    "tgov1": governors.tgov1,
    "ieeeg1": governors.ieeeg1,
    "gast": governors.gast,
    "hygov": governors.hygov,
    "ieeest": stabilizers.ieeest,
    "st2cut": stabilizers.st2cut,
}


def record(c: Component, fields: str) -> dict[str, float]:
    vals = [float(v) for v in fields.split()]
    by_pos = {p.dyr: p for p in c.params if p.dyr is not None}
    assert len(vals) == max(by_pos), f"{c.kind}: record length"
    out = {}
    for p in c.params:
        v = vals[p.dyr - 1] if p.dyr is not None else p.default
        assert v is not None, p.name
        out[p.name] = v
    return out


def check_params(c: Component, p: dict[str, float]) -> None:
    for q in c.params:
        v = p[q.name]
        ok = {
            "any": True,
            "positive": v > 0,
            "nonneg": v >= 0,
            "nonzero": v != 0,
            "one_of": v in q.allowed,
            "remote_bus": v >= 0 and v == int(v),
        }[q.check]
        assert ok, f"{c.kind}: {q.name} = {v} fails {q.check}"


def rest(c: Component, p: dict[str, float], out0: float | None = None) -> dict[str, float]:
    """Initial guess + Newton; returns every variable (and the setpoint) at rest."""
    c.finish()
    sp = SETPOINTS[c.role]
    if out0 is None:
        out0 = P_M0 if sp is not None else 0.0
    vs = c.states + c.algebraics
    unknowns = [v.sx for v in vs] + ([c.signals[sp]] if sp else [])
    names = [v.name for v in vs] + ([sp] if sp else [])
    res = [v.eq for v in c.states] + [v.eq for v in c.algebraics]
    if sp:
        res.append(c.var(c.output).sx - c.out0)
    fixed_syms = [q.sx for q in c.params] + [c.out0]
    fixed_vals = [p[q.name] for q in c.params] + [out0]
    for n, s in c.signals.items():
        if n != sp:
            fixed_syms.append(s)
            fixed_vals.append(REST[n])
    w = ca.vertcat(*unknowns)
    r = ca.vertcat(*res)
    fr = ca.Function("r", [w, ca.vertcat(*fixed_syms)], [r, ca.jacobian(r, w)])
    # the initial guess (as the init_guess kernel computes it)
    guess = c.init_values()
    if sp:
        allv = ca.vertcat(*[v.sx for v in c.vars])
        spg = ca.SX(0) if c.setpoint_init is None else c.setpoint_init
        guess.append(ca.substitute(spg, allv, ca.vertcat(*c.init_values())))
    order = {v.name: i for i, v in enumerate(c.vars)}
    g_exprs = [guess[order[v.name]] for v in vs] + (guess[-1:] if sp else [])
    fg = ca.Function("g", [ca.vertcat(*fixed_syms)], [ca.vertcat(*g_exprs)])
    fv = ca.DM(fixed_vals)
    x = np.array(fg(fv)).ravel()
    assert np.all(np.isfinite(x)), f"{c.kind}: initial guess {dict(zip(names, x, strict=True))}"
    for _ in range(30):
        rv, jv = fr(x, fv)
        rv = np.array(rv).ravel()
        if np.max(np.abs(rv)) < 1e-12:
            break
        x = x - np.linalg.solve(np.array(jv), rv)
    rv = np.array(fr(x, fv)[0]).ravel()
    assert np.max(np.abs(rv)) < 1e-12, f"{c.kind}: Newton residual {rv}"
    sol = dict(zip(names, x.tolist(), strict=True))
    # every limit inside its bounds
    env = ca.vertcat(*unknowns, *fixed_syms)
    envv = ca.DM(list(x) + fixed_vals)
    for lim in c.limiters:
        u = c.var(lim.var).sx if lim.kind == "anti_windup" else lim.u
        fu = ca.Function("l", [env], [u, lim.lo, lim.hi])
        uv, lo, hi = (float(a) for a in fu(envv))
        assert lo < uv < hi, f"{c.kind}: limit {lim.name}: {uv} not in ({lo}, {hi})"
    return sol


def output(c: Component, sol: dict[str, float]) -> float:
    return sol[c.output]


@pytest.mark.parametrize(
    "kind, fields",
    [
        ("tgov1", IEEE14["tgov1"]),
        ("ieeeg1", IEEE14["ieeeg1"]),
        ("gast", TYPICAL["gast"]),
        ("hygov", TYPICAL["hygov"]),
        ("ieeest", IEEE14["ieeest"]),
        ("st2cut", IEEE14["st2cut_1"]),
        ("st2cut", IEEE14["st2cut_2"]),
    ],
)
def test_rest(kind: str, fields: str) -> None:
    c = BUILDERS[kind]()
    p = record(c, fields)
    check_params(c, p)
    sol = rest(c, p)
    if c.role == "governor":
        assert abs(output(c, sol) - P_M0) < 1e-12
    else:
        assert abs(output(c, sol)) < 1e-12


def _zero_time_constants(c: Component, p: dict[str, float], keep: tuple[str, ...] = ()) -> None:
    for q in c.params:
        if q.unit == "s" and q.check == "nonneg" and q.name not in keep:
            p[q.name] = 0.0


@pytest.mark.parametrize(
    "kind, fields, keep",
    [
        ("tgov1", IEEE14["tgov1"], ()),
        ("ieeeg1", IEEE14["ieeeg1"], ()),
        ("gast", TYPICAL["gast"], ()),
        ("hygov", TYPICAL["hygov"], ()),
        # the washouts' numerator time constants stay (zero: a lag, below)
        ("ieeest", IEEE14["ieeest"], ("t_5",)),
        ("st2cut", IEEE14["st2cut_2"], ("t_3",)),
    ],
)
def test_zero_time_constants_initialize(kind: str, fields: str, keep: tuple[str, ...]) -> None:
    c = BUILDERS[kind]()
    p = record(c, fields)
    _zero_time_constants(c, p, keep)
    sol = rest(c, p)
    assert abs(output(c, sol) - (P_M0 if c.role == "governor" else 0.0)) < 1e-12


def test_ieeest_every_filter_active_and_every_mode() -> None:
    c = stabilizers.ieeest()
    p = record(c, IEEE14["ieeest"])
    p.update({f"a_{i}": 0.1 * i for i in range(1, 7)})
    p.update({"t_1": 0.2, "t_2": 0.05, "t_3": 0.3, "vcu": 1.1, "vcl": 0.8})
    for mode, sig in [(0, 0.0), (1, 0.0), (2, 0.0), (3, P_M0), (4, P_M0), (5, 1.02), (6, 0.0)]:
        p["ics"] = float(mode)
        sol = rest(c, p)
        assert abs(sol["sig"] - sig) < 1e-12
        assert abs(sol["f2_y"] - sig) < 1e-12
        assert abs(output(c, sol)) < 1e-12
        # The filters of codes 2 and 6 rest at their input, which is zero for other codes.
        assert sol["bf_l"] == sol["bf_w"] == (THETA_0 if mode == 2 else 0.0)
        assert sol["dv_x"] == (1.02 if mode == 6 else 0.0)


def _ieeest_sig(mode: float) -> tuple[ca.Function, Component]:
    """IEEEST's input signal (the ``sig`` equation solved) with the IEEE 14 record's
    parameters and ICS = ``mode``, as a function of the filter states ``bf_l``, ``bf_w``,
    ``dv_x`` and the signals ``theta_t``, ``v_t`` (the other signals at REST)."""
    c = stabilizers.ieeest()
    p = record(c, IEEE14["ieeest"])
    p["ics"] = mode
    sig_eq = c.var("sig").eq
    assert sig_eq is not None
    expr = sig_eq + c.var("sig").sx  # 0 = expr - sig
    others = [n for n in c.signal_names() if n not in ("theta_t", "v_t")]
    fixed = [q.sx for q in c.params] + [c.signals[n] for n in others]
    vals = [p[q.name] for q in c.params] + [REST[n] for n in others]
    expr = ca.substitute(expr, ca.vertcat(*fixed), ca.DM(vals))
    ins = [c.var(n).sx for n in ("bf_l", "bf_w", "dv_x")]
    ins += [c.signals[n] for n in ("theta_t", "v_t")]
    return ca.Function("sig", ins, [expr]), c


def test_ieeest_code_2_is_andes_busfreq() -> None:
    """ANDES BusFreq: f - 1 = (L_y - WO_x) / (2 pi fn Tw) with T_f dL_y/dt = theta - L_y and
    T_w dWO_x/dt = L_y - WO_x; here on the filter states, the defaults Tf 0.02 s, Tw 0.1 s,
    fn 60 Hz."""
    f, c = _ieeest_sig(2.0)
    assert {q.name: q.default for q in c.params if q.name in ("t_f", "t_w", "f_n")} == {
        "t_f": 0.02,
        "t_w": 0.1,
        "f_n": 60.0,
    }
    l_y, wo_x = 0.31, 0.27
    got = float(f(l_y, wo_x, 0.0, 0.35, 1.0))
    assert abs(got - (l_y - wo_x) / (2 * np.pi * 60.0 * 0.1)) < 1e-15
    # The states' equations: the lag of theta_t, the washout's lag of the lag's output.
    for name, u, t in (("bf_l", c.signals["theta_t"], 0.02), ("bf_w", c.var("bf_l").sx, 0.1)):
        v = c.var(name)
        p = record(c, IEEE14["ieeest"])
        p["ics"] = 2.0
        fixed = ca.vertcat(*[q.sx for q in c.params])
        vals = ca.DM([p[q.name] for q in c.params])
        eq = ca.substitute(v.eq - (u - v.sx), fixed, vals)
        assert ca.is_equal(ca.simplify(eq), ca.SX(0)), name
        assert float(ca.substitute(v.t_const, fixed, vals)) == t


def test_ieeest_code_6_is_a_washout_derivative() -> None:
    f, c = _ieeest_sig(6.0)
    t_d = next(q.default for q in c.params if q.name == "t_d")
    assert t_d == 1e-4
    assert abs(float(f(0.0, 0.0, 1.01, 0.0, 1.02)) - (1.02 - 1.01) / t_d) < 1e-12
    # Other codes ignore both filters.
    for mode in (0.0, 1.0, 3.0, 4.0, 5.0):
        g, _ = _ieeest_sig(mode)
        base = float(g(0.0, 0.0, 0.0, 0.0, 1.02))
        assert float(g(0.3, 0.1, 0.9, 0.5, 1.02)) == base


def test_washout_zero_numerator_is_a_lag() -> None:
    c = stabilizers.ieeest()
    p = record(c, IEEE14["ieeest"])
    p.update({"t_5": 0.0, "ics": 5.0, "k_s": 0.05})
    sol = rest(c, p)
    assert abs(output(c, sol) - 0.05 * 1.02) < 1e-12
    c = stabilizers.st2cut()
    p = record(c, IEEE14["st2cut_2"])
    p.update({"t_3": 0.0, "ics_1": 5.0, "k_1": 0.04})
    sol = rest(c, p)
    assert abs(output(c, sol) - 0.04 * 1.02) < 1e-12


def test_ieeeg1_low_pressure_fractions_scale_the_reference() -> None:
    c = governors.ieeeg1()
    p = record(c, IEEE14["ieeeg1"])
    p.update({"t_5": 7.0, "t_6": 0.5, "k_1": 0.2, "k_2": 0.1, "k_3": 0.3, "k_4": 0.2})
    sol = rest(c, p)
    hp = (0.2 + 0.3 + 0.3 + 0.7) / (0.2 + 0.1 + 0.3 + 0.2 + 0.3 + 0.7)
    assert abs(sol["p_ref"] - P_M0 / hp) < 1e-12


def test_hygov_rest_values() -> None:
    c = governors.hygov()
    p = record(c, TYPICAL["hygov"])
    sol = rest(c, p)
    q0 = P_M0 / p["a_t"] + p["q_nl"]
    for n in ("q", "g", "c_g", "x_i"):
        assert abs(sol[n] - q0) < 1e-12
    assert abs(sol["h"] - 1.0) < 1e-12
    assert abs(sol["p_ref"] - p["r"] * q0) < 1e-12


def test_checks_refuse_unsupported_modes() -> None:
    for c, names in [
        (stabilizers.ieeest(), ["ics"]),
        (stabilizers.st2cut(), ["ics_1", "ics_2"]),
        (governors.ieeeg1(), ["jbus"]),
    ]:
        for n in names:
            q = next(q for q in c.params if q.name == n)
            assert q.check == "one_of" and q.reason
    q = next(q for q in stabilizers.ieeest().params if q.name == "ics")
    assert q.allowed == (0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0)
    for n in ("ics_1", "ics_2"):
        q = next(q for q in stabilizers.st2cut().params if q.name == n)
        assert q.allowed == (0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0)
        assert "2 (bus frequency deviation)" in q.reason and "6 (dV/dt" in q.reason


@pytest.mark.parametrize(
    "ics_1, ics_2", [(2.0, 6.0), (6.0, 2.0), (2.0, 2.0), (6.0, 6.0), (1.0, 0.0), (2.0, 5.0)]
)
def test_st2cut_inputs_share_one_bus_frequency_filter_and_one_dvdt_washout(
    ics_1: float, ics_2: float
) -> None:
    """ST2CUT has IEEEST's filters of codes 2 and 6 once: each input of code 2 reads the
    one BusFreq output (bf_l - bf_w)/(2 pi f_n T_w), each of code 6 the one washout
    (V_t - dv_x)/T_d; the filters take theta_t and V_t where either input uses them, rest
    there, and their parameters are IEEEST's."""
    c = stabilizers.st2cut()
    assert [n for n in ("bf_l", "bf_w", "dv_x") if c.var(n).kind == "x"] == ["bf_l", "bf_w", "dv_x"]
    ie = {
        q.name: q.default
        for q in stabilizers.ieeest().params
        if q.name in ("t_f", "t_w", "f_n", "t_d")
    }
    assert {q.name: q.default for q in c.params if q.name in ie} == ie
    p = record(c, IEEE14["st2cut_2"])
    p.update({"ics_1": ics_1, "ics_2": ics_2, "k_2": 0.5, "t_2": 0.2})
    sol = rest(c, p)
    codes = (ics_1, ics_2)
    assert sol["bf_l"] == sol["bf_w"] == (THETA_0 if 2.0 in codes else 0.0)
    assert sol["dv_x"] == (1.02 if 6.0 in codes else 0.0)
    assert abs(output(c, sol)) < 1e-12
    # Away from rest: the input signals as functions of the filter states and signals.
    fixed = [q.sx for q in c.params] + [
        c.signals[n] for n in c.signal_names() if n not in ("theta_t", "v_t")
    ]
    vals = [p[q.name] for q in c.params] + [
        REST[n] for n in c.signal_names() if n not in ("theta_t", "v_t")
    ]
    ins = [c.var(n).sx for n in ("bf_l", "bf_w", "dv_x")] + [c.signals["theta_t"], c.signals["v_t"]]
    x = (0.31, 0.27, 1.01, 0.35, 1.02)
    f_dev = (0.31 - 0.27) / (2 * np.pi * 60.0 * 0.1)
    dv_dt = (1.02 - 1.01) / 1e-4
    for name, code in (("sig_1", ics_1), ("sig_2", ics_2)):
        v = c.var(name)
        assert v.eq is not None
        expr = ca.substitute(v.eq + v.sx, ca.vertcat(*fixed), ca.DM(vals))
        got = float(ca.Function("s", ins, [expr])(*x))
        want = {2.0: f_dev, 6.0: dv_dt, 1.0: 0.0, 0.0: 0.0, 5.0: 1.02}[code]
        assert abs(got - want) < 1e-9 * max(1.0, abs(want)), (name, code, got, want)
    # The filters' inputs: theta_t and V_t where an input uses them, 0 otherwise.
    for name, sig, code in (("bf_l", "theta_t", 2.0), ("dv_x", "v_t", 6.0)):
        v = c.var(name)
        assert v.eq is not None
        expr = ca.substitute(v.eq + v.sx, ca.vertcat(*fixed), ca.DM(vals))
        got = float(ca.Function("u", ins, [expr])(*x))
        assert got == (x[3] if sig == "theta_t" else x[4]) * (code in codes) + 0.0, name


def test_rest_equations_fix_states_their_equations_leave_free() -> None:
    """ESST4B's PI integrators with K_I = 0 and ST2CUT's v_t0: the state's equation is
    zero at rest whatever the state, its rest equation fixes it (and only those states
    declare one); the group has the rest_equations kernel and its Jacobian."""
    c = exciters_st.esst4b()
    for name, ki in (("pi_r", "k_ir"), ("pi_m", "k_im")):
        v = c.var(name)
        assert v.eq is not None and v.rest is not None
        k = next(p.sx for p in c.params if p.name == ki)
        assert ca.is_equal(ca.simplify(ca.substitute(v.eq, k, 0)), ca.SX(0))
        assert ca.depends_on(v.rest, v.sx)
    assert [v.name for v in c.states if v.rest is not None] == ["pi_r", "pi_m"]
    s = stabilizers.st2cut()
    v = s.var("v_t0")
    assert v.eq is not None and v.rest is not None
    assert ca.is_equal(v.eq, ca.SX(0))
    assert ca.is_equal(ca.simplify(v.rest - (s.signals["v_t"] - v.sx)), ca.SX(0))
    names = [k.name for k in group(stabilizers.st2cut()).kernels]
    assert "rest_equations" in names and "rest_equations_jacobian" in names
    names = [k.name for k in group(stabilizers.ieeest()).kernels]
    assert "rest_equations" not in names


def test_descriptor_backwards_compatible() -> None:
    for g in controls.groups():
        assert g.descriptor is not None
        for d in g.descriptor["params"]:
            base = {"name", "doc", "dyr", "check", "unit", "default"}
            if d["check"] == "one_of":
                assert set(d) == base | {"allowed", "reason"}
            else:
                assert set(d) == base
        for lim in g.descriptor["limiters"]:
            kinds = ("clip", "anti_windup", "anti_windup_moving", "rate", "cutoff")
            assert lim["kind"] in kinds
            # Only a moving non-windup limit names the state it holds.
            assert ("held" in lim) == (lim["kind"] == "anti_windup_moving")


def test_dyr_positions_cover_the_records() -> None:
    lengths = {"tgov1": 7, "ieeeg1": 22, "gast": 9, "hygov": 12, "ieeest": 19, "st2cut": 20}
    for kind, n in lengths.items():
        c = BUILDERS[kind]()
        assert sorted(p.dyr for p in c.params if p.dyr is not None) == list(range(1, n + 1))


def test_ieeest_cutoff_bounds() -> None:
    c = stabilizers.ieeest()
    lim = next(lim for lim in c.limiters if lim.kind == "cutoff")
    vcu = next(q.sx for q in c.params if q.name == "vcu")
    vcl = next(q.sx for q in c.params if q.name == "vcl")
    f = ca.Function("b", [vcu, vcl], [lim.lo, lim.hi])
    assert [float(a) for a in f(0.0, 0.0)] == [-999.0, 999.0]
    assert [float(a) for a in f(1.1, 0.8)] == [0.8, 1.1]
    assert ca.is_equal(lim.u, c.signals["v_t"])


def test_kernels_lower_to_ir() -> None:
    for g in controls.groups():
        for k in g.kernels:
            ir.to_ir(g.name, k)


# -- transfer functions of the new blocks ----------------------------------------------


def _transfer(build, s_values: list[complex]) -> list[complex]:
    """H(s) of a block fed by signal v_t, from the linear DAE (T dx/dt = f, 0 = g)."""
    c = Component("t", "stabilizer", [], "test")
    u = c.signal("v_t")
    y = build(c, u)
    if not c.vars or not any(ca.is_equal(v.sx, y) for v in c.vars):
        y = blocks.define(c, "out", y, "out")
    c.set_output(y)
    c.finish()
    x = ca.vertcat(*[v.sx for v in c.states])
    z = ca.vertcat(*[v.sx for v in c.algebraics]) if c.algebraics else ca.SX(0, 1)
    f = ca.vertcat(*[v.eq for v in c.states])
    g = ca.vertcat(*[v.eq for v in c.algebraics]) if c.algebraics else ca.SX(0, 1)
    t = ca.vertcat(*[v.t_const for v in c.states])
    w = ca.vertcat(x, z)
    res = ca.vertcat(f, g)
    fj = ca.Function("j", [w, u], [ca.jacobian(res, w), ca.jacobian(res, u), t])
    n = x.shape[0]
    a, b, tv = (np.array(m) for m in fj(np.zeros(w.shape[0]), 0.0))
    e = np.zeros_like(a)
    e[:n, :n] = np.diag(tv.ravel())
    k = [v.name for v in c.states + c.algebraics].index(c.output)
    return [complex(np.linalg.solve(sv * e - a, b)[k, 0]) for sv in s_values]


S = [0.3j, 1.7j, 0.5 + 2.0j]


@pytest.mark.parametrize("t1, t2", [(0.4, 0.05), (0.3, 0.0), (0.0, 0.0), (0.0, 0.2)])
def test_lag_2nd_order_transfer(t1: float, t2: float) -> None:
    h = _transfer(lambda c, u: blocks.lag_2nd_order(c, "f", u, 2.0, t1, t2), S)
    for s, hv in zip(S, h, strict=True):
        assert abs(hv - 2.0 / (1 + s * t1 + s * s * t2)) < 1e-12


@pytest.mark.parametrize(
    "t1, t2, t3, t4",
    [(0.4, 0.05, 0.2, 0.01), (0.0, 0.1, 0.3, 0.02), (0.3, 0.0, 0.2, 0.1), (0.0, 0.0, 0.5, 0.5)],
)
def test_lead_lag_2nd_order_transfer(t1: float, t2: float, t3: float, t4: float) -> None:
    h = _transfer(lambda c, u: blocks.lead_lag_2nd_order(c, "f", u, t1, t2, t3, t4), S)
    for s, hv in zip(S, h, strict=True):
        want = (1 + s * t3 + s * s * t4) / (1 + s * t1 + s * s * t2) if t2 > 0 else 1.0
        assert abs(hv - want) < 1e-12


@pytest.mark.parametrize("k", [0.0, 1.5])
def test_washout_or_lag_transfer(k: float) -> None:
    h = _transfer(lambda c, u: blocks.washout_or_lag(c, "w", u, k, 0.7), S)
    for s, hv in zip(S, h, strict=True):
        want = s * k / (1 + 0.7 * s) if k > 0 else 1 / (1 + 0.7 * s)
        assert abs(hv - want) < 1e-12


def test_groups_build() -> None:
    for c, r in controls.declarations():
        group(c, r)
