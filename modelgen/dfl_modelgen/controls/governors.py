"""Turbine-governor models (output: the mechanical power P_m, machine base)."""

from __future__ import annotations

import casadi as ca

from .. import blocks
from ..components import Component
from ..symbols import SX


def tgov1() -> Component:
    """PSS/E TGOV1, steam turbine-governor: droop 1/R on the speed error, a valve lag
    1/(1 + s T1) with non-windup limits VMIN <= P_v <= VMAX, the reheater lead-lag
    (1 + s T2)/(1 + s T3) and turbine damping D_t on the speed deviation. DYR record:
    R T1 VMAX VMIN T2 T3 Dt."""
    c = Component(
        "tgov1",
        "governor",
        ["TGOV1"],
        "TGOV1 steam turbine-governor (PSS/E): droop, valve lag with non-windup limits, "
        "reheat lead-lag, turbine damping.",
    )
    r = c.param("r", "Droop R (p.u. speed / p.u. power, machine base).", 1, "positive")
    t1 = c.param("t_1", "Valve time constant T1 (s).", 2, "nonneg", "s")
    v_max = c.param("v_max", "Valve upper limit VMAX (p.u., machine base).", 3)
    v_min = c.param("v_min", "Valve lower limit VMIN (p.u., machine base).", 4)
    t2 = c.param("t_2", "Reheat lead time constant T2 (s).", 5, "nonneg", "s")
    t3 = c.param("t_3", "Reheat lag time constant T3 (s).", 6, "nonneg", "s")
    d_t = c.param("d_t", "Turbine damping D_t (p.u. power / p.u. speed).", 7)
    w = c.signal("omega_dev_pu")
    p_ref = c.setpoint()
    p_d = blocks.define(c, "p_d", (p_ref - w) / r, "Valve demand (P_ref - Δω) / R.")
    p_v = blocks.lag_anti_windup(
        c, "p_v", p_d, 1.0, t1, v_min, v_max, "Valve position.", lo_doc="v_min", hi_doc="v_max"
    )
    ll = blocks.lead_lag(c, "p_t", p_v, t2, t3, doc="Reheat lead-lag state.")
    p_m = blocks.define(c, "p_mech", ll - d_t * w, "Mechanical power P_m = LL - D_t Δω.")
    c.set_output(p_m)
    # P_ref R = P_m at rest (no speed deviation): the guess is exact.
    c.var("p_d").init = c.out0
    c.setpoint_init = c.out0 * r
    c.notes += [
        "As ANDES 2.0.0 (TGOV1Model): P_ref enters before the droop, P_d = (P_ref - Δω)/R; "
        "T1 = 0 makes the valve a gain; T3 = 0 makes the reheat lead-lag the gain 1 (zero_out).",
    ]
    return c


def ieeeg1() -> Component:
    """PSS/E IEEEG1, IEEE type 1 steam turbine-governor (ANDES ``IEEEG1``): the speed
    deviation through the lead-lag K (1 + s T2)/(1 + s T1), the valve speed (P_0 + LL -
    P_v)/T3 clipped to UC..UO, the valve position integrator with non-windup limits
    PMIN..PMAX, four turbine stages 1/(1 + s T4..T7) and the high-pressure shaft power
    K1 x4 + K3 x5 + K5 x6 + K7 x7 (fractions normalized by their sum). DYR record: JBUS M
    K T1 T2 T3 UO UC PMAX PMIN T4 K1 K2 T5 K3 K4 T6 K5 K6 T7 K7 K8."""
    c = Component(
        "ieeeg1",
        "governor",
        ["IEEEG1"],
        "IEEEG1 IEEE type 1 steam turbine-governor (PSS/E, as ANDES): lead-lag on the speed "
        "deviation, rate- and position-limited valve, four turbine stages, high-pressure "
        "shaft power.",
    )
    c.param(
        "jbus",
        "JBUS, bus of the second (low-pressure) machine of a cross-compound unit; 0: none.",
        1,
        "one_of",
        allowed=(0,),
        reason="the low-pressure output drives a second machine (ANDES's syn2), which the "
        "project's one-machine governor connection cannot carry",
    )
    c.param("m", "M, machine id of the second machine (read, unused: JBUS must be 0).", 2)
    k = c.param("k", "Gain K = 1/R (p.u. power / p.u. speed, machine base).", 3)
    t1 = c.param("t_1", "Lead-lag lag time constant T1 (s).", 4, "nonneg", "s")
    t2 = c.param("t_2", "Lead-lag lead time constant T2 (s).", 5, "nonneg", "s")
    t3 = c.param("t_3", "Valve servo time constant T3 (s).", 6, "positive", "s")
    u_o = c.param("u_o", "Maximum valve opening rate UO (p.u./s, machine base).", 7)
    u_c = c.param("u_c", "Maximum valve closing rate UC (p.u./s, machine base; < 0).", 8)
    p_max = c.param("p_max", "Maximum valve position PMAX (p.u., machine base).", 9)
    p_min = c.param("p_min", "Minimum valve position PMIN (p.u., machine base).", 10)
    ts = []
    ks = []
    pos = 11
    for i in range(4):
        ts.append(
            c.param(
                f"t_{i + 4}",
                f"Turbine stage {i + 1} time constant T{i + 4} (s): "
                + ["steam bowl (inlet piping)", "reheater", "crossover", "second reheater"][i]
                + ".",
                pos,
                "nonneg",
                "s",
            )
        )
        for high in (True, False):
            j = 2 * i + (1 if high else 2)
            ks.append(
                c.param(
                    f"k_{j}",
                    f"Fraction K{j} of the {'high' if high else 'low'}-pressure shaft power "
                    f"after stage {i + 1} (p.u.).",
                    pos + (1 if high else 2),
                    "nonneg",
                )
            )
        pos += 3
    w = c.signal("omega_dev_pu")
    p_0 = c.setpoint()
    k_sum = ks[0] + ks[1] + ks[2] + ks[3] + ks[4] + ks[5] + ks[6] + ks[7]
    k_hp = [ks[0] / k_sum, ks[2] / k_sum, ks[4] / k_sum, ks[6] / k_sum]
    ll = blocks.lead_lag(c, "ll", -w, t2, t1, k, doc="Speed-deviation lead-lag state.")
    p_v = c.state("p_v", "Valve position (valve position integrator).")
    v_s = blocks.define(c, "v_s", (ll + p_0 - p_v) / t3, "Valve speed (P_0 + LL - P_v) / T3.")
    v_sl = blocks.clip(
        c, "v_sl", v_s, u_c, u_o, "Valve speed after the rate limits.", lo_doc="u_c", hi_doc="u_o"
    )
    c.diff(p_v, v_sl, 1.0, c.out0)
    c.limit("p_v_lim", "anti_windup", p_v, p_min, p_max, lo_doc="p_min", hi_doc="p_max")
    stage = p_v
    xs = []
    for i in range(4):
        stage = blocks.lag(c, f"x_{i + 4}", stage, 1.0, ts[i], f"Output of turbine stage {i + 1}.")
        xs.append(stage)
    p_hp = blocks.define(
        c,
        "p_hp",
        k_hp[0] * xs[0] + k_hp[1] * xs[1] + k_hp[2] * xs[2] + k_hp[3] * xs[3],
        "High-pressure shaft power (normalized K1 x4 + K3 x5 + K5 x6 + K7 x7): P_m.",
    )
    c.set_output(p_hp)
    # At rest every stage carries P_0 and P_m = P_0 (K1 + K3 + K5 + K7) / sum(K).
    hp = ks[0] + ks[2] + ks[4] + ks[6]
    p_0_guess = ca.if_else(hp > 0, c.out0 * k_sum / hp, c.out0, True)
    c.var("p_v").init = p_0_guess
    c.var("v_s").init = SX(0.0)  # not in terms of p_ref, unknown when guessing
    c.setpoint_init = p_0_guess
    c.notes += [
        "As ANDES: the speed input is the underspeed omega_ref - omega; the reference P_0 is "
        "the setpoint p_ref (ANDES: the constant tm0; IEEEG1 there supports no reference "
        "change).",
        "K1..K8 are normalized by their sum (ANDES); their sum must not vanish.",
        "One machine: P_m is the high-pressure power K1 x4 + K3 x5 + K5 x6 + K7 x7, as ANDES "
        "connects syn; the low-pressure power (K2, K4, K6, K8), ANDES's syn2, is dropped and a "
        "record with JBUS != 0 is refused. Where the low-pressure fractions are not zero, "
        "p_ref is solved so that P_m = P_m0 (ANDES requires K1 + K3 + K5 + K7 = sum(K) for one "
        "machine and fails its initialization check otherwise).",
        "The valve rate limits UC/UO are a windup clip on the valve speed (ANDES HardLimiter), "
        "the position limits PMIN/PMAX non-windup on the integrator (ANDES "
        "IntegratorAntiWindup).",
        "Zero time constants: T1 = 0 makes the lead-lag the gain K (ANDES zero_out); T4..T7 = 0 "
        "make their stages gains. T3 divides and must be positive.",
    ]
    return c


def gast() -> Component:
    """PSS/E GAST, gas turbine-governor (ANDES ``GAST``): the valve demand (P_ref -
    Δω)/R through a low-value gate with the exhaust-temperature limit AT + KT (AT - x3),
    the fuel valve lag 1/(1 + s T1) with non-windup limits VMIN..VMAX, the turbine lag
    1/(1 + s T2) (the power) and the exhaust-temperature lag 1/(1 + s T3) feeding back to
    the gate; turbine damping D_t on the speed deviation. DYR record: R T1 T2 T3 AT KT
    VMAX VMIN DTURB."""
    c = Component(
        "gast",
        "governor",
        ["GAST"],
        "GAST gas turbine-governor (PSS/E, as ANDES): droop, low-value gate with the "
        "exhaust-temperature load limit, non-windup fuel valve lag, turbine lag, damping.",
    )
    r = c.param("r", "Droop R (p.u. speed / p.u. power, machine base).", 1, "positive")
    t1 = c.param("t_1", "Fuel valve time constant T1 (s).", 2, "nonneg", "s")
    t2 = c.param("t_2", "Fuel system (turbine) time constant T2 (s).", 3, "nonneg", "s")
    t3 = c.param("t_3", "Load-limit (exhaust temperature) time constant T3 (s).", 4, "nonneg", "s")
    a_t = c.param("a_t", "Ambient temperature load limit AT (p.u., machine base).", 5)
    k_t = c.param("k_t", "Temperature limiter gain KT (p.u.).", 6)
    v_max = c.param("v_max", "Maximum fuel valve position VMAX (p.u., machine base).", 7)
    v_min = c.param("v_min", "Minimum fuel valve position VMIN (p.u., machine base).", 8)
    d_t = c.param("d_t", "Turbine damping DTURB (p.u. power / p.u. speed).", 9)
    w = c.signal("omega_dev_pu")
    p_ref = c.setpoint()
    p_d = blocks.define(c, "p_d", (p_ref - w) / r, "Valve demand (P_ref - Δω) / R.")
    x3 = c.state("x_3", "Exhaust temperature (load-limit lag output).")
    v_9 = blocks.define(c, "v_9", a_t + k_t * (a_t - x3), "Load limit AT + KT (AT - x3).")
    lvg = blocks.lv_gate(c, "lvg", p_d, v_9, "Low-value gate min(P_d, load limit).")
    p_v = blocks.lag_anti_windup(
        c, "p_v", lvg, 1.0, t1, v_min, v_max, "Fuel valve position.", lo_doc="v_min", hi_doc="v_max"
    )
    x2 = blocks.lag(c, "x_2", p_v, 1.0, t2, "Turbine power (fuel system lag).")
    c.diff(x3, x2 - x3, t3, x2)
    p_m = blocks.define(c, "p_mech", x2 - d_t * w, "Mechanical power P_m = x2 - D_t Δω.")
    c.set_output(p_m)
    # At rest (Δω = 0) the valve, both lags and the demand carry P_m0 (the gate passes
    # the demand while P_m0 < AT).
    for n in ("p_d", "lvg", "p_v", "x_2", "x_3"):
        c.var(n).init = c.out0
    c.setpoint_init = c.out0 * r
    c.notes += [
        "The low-value gate is fmin(P_d, AT + KT (AT - x3)): continuous with a kink and no "
        "event where the two cross (ANDES LVGate switches a flag there).",
        "As ANDES: the power is the turbine lag x2 (not the valve), the temperature lag x3 "
        "follows x2, and P_ref enters before the droop (P_d = (P_ref - Δω)/R).",
    ]
    return c


def hygov() -> Component:
    """PSS/E HYGOV, hydro turbine-governor (ANDES ``HYGOV``): the speed error P_ref - Δω
    - R c through the filter 1/(1 + s Tf), the gate servo (c = x_i + e/r, x_i an
    integrator of the filtered error with non-windup position limits GMIN..GMAX and rate
    limits ±VELM - e/r), the gate lag 1/(1 + s Tg), the water column Tw dq/dt = 1 - h
    with the head h = (q/g)^2 and the power At h (q - qNL) - D_t Δω g. DYR record: R r Tr
    Tf Tg VELM GMAX GMIN TW At DTURB qNL."""
    c = Component(
        "hygov",
        "governor",
        ["HYGOV"],
        "HYGOV hydro turbine-governor (PSS/E, as ANDES): filtered speed error, gate servo with "
        "position and velocity limits, gate lag, nonlinear water column and turbine.",
    )
    r_perm = c.param("r", "Permanent droop R (p.u. speed / p.u. power).", 1, "nonneg")
    r_temp = c.param("r_t", "Temporary droop r (p.u.).", 2, "positive")
    c.param("t_r", "Governor time constant Tr (s; read, unused as in ANDES).", 3, "nonneg", "s")
    t_f = c.param("t_f", "Filter time constant Tf (s).", 4, "nonneg", "s")
    t_g = c.param("t_g", "Gate servo time constant Tg (s).", 5, "nonneg", "s")
    velm = c.param("velm", "Gate velocity limit VELM (p.u./s).", 6, "positive")
    g_max = c.param("g_max", "Maximum gate opening GMAX (p.u.).", 7)
    g_min = c.param("g_min", "Minimum gate opening GMIN (p.u.).", 8)
    t_w = c.param("t_w", "Water time constant TW (s).", 9, "nonneg", "s")
    a_t = c.param("a_t", "Turbine gain At (p.u.).", 10, "positive")
    d_t = c.param("d_t", "Turbine damping DTURB (p.u. power / p.u. speed).", 11)
    q_nl = c.param("q_nl", "No-load flow at nominal head qNL (p.u.).", 12)
    w = c.signal("omega_dev_pu")
    p_ref = c.setpoint()
    e = c.alg("e", "Speed error P_ref - Δω - R c.")
    e_f = blocks.lag(c, "e_f", e, 1.0, t_f, "Filtered speed error.")
    x_i = c.state("x_i", "Gate servo integrator (ANDES gtpos).")
    c.diff(x_i, e_f, 1.0, None)
    c.limit("x_i_lim", "anti_windup", x_i, g_min, g_max, lo_doc="g_min", hi_doc="g_max")
    blocks.rate_limit(
        c, x_i, -velm - e_f / r_temp, velm - e_f / r_temp, "-velm - e_f/r", "velm - e_f/r"
    )
    d_g = blocks.define(c, "c_g", x_i + e_f / r_temp, "Desired gate c = x_i + e_f / r.")
    c.algeq(e, p_ref - w - r_perm * d_g - e, 0.0)
    g = blocks.lag(c, "g", d_g, 1.0, t_g, "Gate opening.")
    q = c.state("q", "Turbine flow.")
    h = blocks.define(c, "h", q * q / (g * g), "Turbine head (q/g)^2.")
    c.diff(q, 1.0 - h, t_w, None)
    p_m = blocks.define(
        c,
        "p_mech",
        a_t * h * (q - q_nl) - d_t * w * g,
        "Mechanical power At h (q - qNL) - D_t Δω g.",
    )
    c.set_output(p_m)
    # At rest h = 1, q = g = c = x_i = P_m0 / At + qNL, e = e_f = 0, P_ref = R q_0.
    q_0 = c.out0 / a_t + q_nl
    for n in ("x_i", "c_g", "g", "q"):
        c.var(n).init = q_0
    c.var("h").init = SX(1.0)
    c.setpoint_init = r_perm * q_0
    c.notes += [
        "As ANDES: the gate servo integrator x_i integrates the filtered error with gain 1 "
        "(PSS/E: 1/(r Tr)); Tr is read but unused.",
        "As ANDES: the rate limits act on dx_i/dt, -VELM - e_f/r <= dx_i/dt <= VELM - e_f/r "
        "(AntiWindupRate), and the position limits GMIN/GMAX on x_i (non-windup), not on c "
        "(PSS/E, as OpenIPSL: |dc/dt| <= VELM and GMIN <= c <= GMAX on the integrator of "
        "c = (1 + s Tr)/(r Tr s) e_f).",
        "As ANDES: the input lead-lag of some HYGOV variants is absent; P_ref is the setpoint "
        "(ANDES: the constant R q_0).",
        "Tw = 0 makes the flow algebraic, q = g (the positive root of 1 = (q/g)^2).",
    ]
    return c


def declarations() -> list[tuple[Component, dict[str, tuple[float, float]]]]:
    w = {"omega_dev_pu": (-0.02, 0.02)}
    return [
        (
            tgov1(),
            {"v_min": (-0.5, 0.0), "v_max": (1.0, 2.0), "d_t": (0.0, 0.5), **w},
        ),
        (
            ieeeg1(),
            {
                "jbus": (0.0, 0.0),
                "k": (5.0, 30.0),
                "u_o": (0.05, 0.3),
                "u_c": (-0.3, -0.05),
                "p_min": (0.0, 0.3),
                "p_max": (1.0, 1.5),
                **{f"k_{j}": (0.0, 0.5) for j in range(1, 9)},
                **w,
            },
        ),
        (
            gast(),
            {"v_min": (-0.1, 0.0), "v_max": (1.0, 1.5), "d_t": (0.0, 0.5), **w},
        ),
        (
            hygov(),
            {"g_min": (0.0, 0.1), "g_max": (1.0, 1.2), "q_nl": (0.0, 0.1), "d_t": (0.0, 0.5), **w},
        ),
    ]
