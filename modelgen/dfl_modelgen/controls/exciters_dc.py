"""DC-type exciters (IEEET1, EXDC2, ESDC1A) and the simplified exciter SEXS (output: the
field voltage E_fd, machine base).

IEEET1, EXDC2 and ESDC1A share one block diagram, the IEEE DC1 rotating exciter:

    V_R:  T_A dV_R/dt = K_A u_R - V_R,   V_RMIN <= V_R <= V_RMAX (non-windup),
    E:    T_E dE/dt   = V_R - (K_E E + S_E(E) E),
    u_R = LL(V_ref - V_c + V_s - V_F) (LL: lead-lag (1 + s T_C)/(1 + s T_B), or none),
    V_F = s K_F / (1 + s T_F) E (rate feedback),

with the quadratic two-point saturation S_E(E) E = B (E - A)^2 (E > A) of ANDES's
``ExcQuadSat``. The records differ in their DYR layout and in details ANDES 2.0 gives
them (the sensed voltage V_c, a speed multiplier on the output, the V_RMAX = 0
convention): :func:`_dc1` writes the equations once, each record is its own component.

Not declared: IEEEX1 and ESDC2A. ANDES implements them as EXDC2 and ESDC1A with the
regulator's non-windup limits scaled by the terminal voltage (``V_RMAX V_T``,
``V_RMIN V_T``); a non-windup limit with variable bounds is not a limit kind of
:mod:`~dfl_modelgen.components` (ANDES holds the state on the moving bound, ``x = hi(v_t)``,
instead of holding it constant), so they wait for the framework.
"""

from __future__ import annotations

import casadi as ca

from .. import blocks
from ..components import Check, Component
from ..symbols import SX

# The DC exciters' parameters: name -> (what, check, unit ("s" or "" for per unit), note).
_DC_PARAMS: dict[str, tuple[str, Check, str, str]] = {
    "t_r": ("Voltage transducer time constant", "nonneg", "s", "0: no lag"),
    "k_a": ("Voltage regulator gain", "positive", "", ""),
    "t_a": ("Voltage regulator time constant", "nonneg", "s", "0: a gain"),
    "t_b": ("Regulator lead-lag denominator (lag) time constant", "nonneg", "s", "0: no lead-lag"),
    "t_c": ("Regulator lead-lag numerator (lead) time constant", "nonneg", "s", ""),
    "v_rmax": ("Regulator output upper limit", "any", "", ""),
    "v_rmin": ("Regulator output lower limit", "any", "", ""),
    "k_e": ("Exciter field proportional constant", "any", "", ""),
    "t_e": ("Exciter field time constant", "positive", "s", ""),
    "k_f": ("Rate feedback gain", "any", "", ""),
    "t_f": ("Rate feedback time constant", "positive", "s", ""),
    "switch": ("Switch", "any", "", "not used by PSS/E nor ANDES"),
    "e_1": ("Exciter voltage of the first saturation point", "nonneg", "", ""),
    "s_e1": ("Saturation factor at E1", "nonneg", "", ""),
    "e_2": ("Exciter voltage of the second saturation point", "nonneg", "", ""),
    "s_e2": ("Saturation factor at E2", "nonneg", "", "0: no saturation"),
}

# DYR layouts after ``bus 'MODEL' id``: (parameter, PSS/E name), in record order.
IEEET1_LAYOUT = [
    ("t_r", "TR"),
    ("k_a", "KA"),
    ("t_a", "TA"),
    ("v_rmax", "VRMAX"),
    ("v_rmin", "VRMIN"),
    ("k_e", "KE"),
    ("t_e", "TE"),
    ("k_f", "KF"),
    ("t_f", "TF"),
    ("switch", "SWITCH"),
    ("e_1", "E1"),
    ("s_e1", "SE(E1)"),
    ("e_2", "E2"),
    ("s_e2", "SE(E2)"),
]
EXDC2_LAYOUT = [
    ("t_r", "TR"),
    ("k_a", "KA"),
    ("t_a", "TA"),
    ("t_b", "TB"),
    ("t_c", "TC"),
    ("v_rmax", "VRMAX"),
    ("v_rmin", "VRMIN"),
    ("k_e", "KE"),
    ("t_e", "TE"),
    ("k_f", "KF"),
    ("t_f", "TF1"),
    ("switch", "SWITCH"),
    ("e_1", "E1"),
    ("s_e1", "SE(E1)"),
    ("e_2", "E2"),
    ("s_e2", "SE(E2)"),
]
ESDC1A_LAYOUT = EXDC2_LAYOUT


def _declare(
    c: Component, layout: list[tuple[str, str]], extra: dict[str, str] | None = None
) -> dict[str, SX]:
    """The record's parameters at their DYR positions (``extra``: more doc per name)."""
    p: dict[str, SX] = {}
    for pos, (name, psse) in enumerate(layout, start=1):
        what, check, unit, note = _DC_PARAMS[name]
        notes = "; ".join(n for n in (note, (extra or {}).get(name, "")) if n)
        doc = f"{what} {psse} ({unit or 'p.u.'}{'; ' + notes if notes else ''})."
        p[name] = c.param(name, doc, pos, check, unit)
    return p


def _dc1(
    c: Component,
    p: dict[str, SX],
    *,
    sensed_lag: bool,
    lead_lag: bool,
    speed_multiplier: bool,
    vrmax_zero_unlimited: bool,
    limits_times_v_t: bool = False,
) -> None:
    """The DC1 exciter's equations (see the module doc).

    ``sensed_lag``: the regulator compares V_ref with the lagged terminal voltage
    1/(1 + s T_R) V_T (else with V_T itself); ``lead_lag``: the lead-lag
    (1 + s T_C)/(1 + s T_B) before the regulator; ``speed_multiplier``: E_fd = (1 + Δω) E
    (else E_fd = E); ``vrmax_zero_unlimited``: V_RMAX = 0 in the data reads as 999;
    ``limits_times_v_t``: the regulator's limits are V_RMIN V_T <= V_R <= V_RMAX V_T
    (moving with the terminal voltage), else V_RMIN <= V_R <= V_RMAX."""
    v_t = c.signal("v_t")
    v_s = c.signal("v_s")
    v_ref = c.setpoint()
    sat_a, sat_b = blocks.quad_saturation_coeffs(p["e_1"], p["s_e1"], p["e_2"], p["s_e2"])
    e_name = "v_p" if speed_multiplier else "e_fd"
    e_doc = "Exciter output voltage V_P (before the speed multiplier)."
    e = c.state(e_name, e_doc if speed_multiplier else "Exciter output, the field voltage E_fd.")
    # At rest: E = E_fd0 (Δω = 0), V_R = K_E E + S_E(E) E, u_R = V_R / K_A.
    e0 = c.out0
    v_r0 = p["k_e"] * e0 + blocks.quad_saturation(e0, sat_a, sat_b)
    if sensed_lag:
        v_c = blocks.lag(c, "v_m", v_t, 1.0, p["t_r"], "Sensed terminal voltage V_C.")
    else:
        v_c = v_t
    v_f = blocks.rate_feedback(c, "x_f", e, p["k_f"], p["t_f"], "Rate feedback state.")
    v_err = v_ref - v_c + v_s - v_f
    if lead_lag:
        u_r = blocks.lead_lag(c, "v_ll", v_err, p["t_c"], p["t_b"], doc="Lead-lag state.")
        c.var("v_ll").init = v_r0 / p["k_a"]
        c.var("v_ll_y").init = v_r0 / p["k_a"]
    else:
        u_r = v_err
    if vrmax_zero_unlimited:
        v_rmax = ca.if_else(p["v_rmax"] == 0, 999.0, p["v_rmax"])
        hi_doc = "v_rmax (999 when v_rmax = 0)"
    else:
        v_rmax, hi_doc = p["v_rmax"], "v_rmax"
    if limits_times_v_t:
        blocks.lag_anti_windup_moving(
            c,
            "v_r",
            u_r,
            p["k_a"],
            p["t_a"],
            p["v_rmin"] * v_t,
            v_rmax * v_t,
            "Regulator output V_R.",
            lo_doc="v_rmin * v_t",
            hi_doc=hi_doc + " * v_t",
        )
    else:
        blocks.lag_anti_windup(
            c,
            "v_r",
            u_r,
            p["k_a"],
            p["t_a"],
            p["v_rmin"],
            v_rmax,
            "Regulator output V_R.",
            lo_doc="v_rmin",
            hi_doc=hi_doc,
        )
    v_r = c.var("v_r")
    v_r.init = v_r0
    v_fe = p["k_e"] * e + blocks.quad_saturation(e, sat_a, sat_b)
    c.diff(e, v_r.sx - v_fe, p["t_e"], e0)
    if speed_multiplier:
        w = c.signal("omega_dev_pu")
        out = blocks.define(c, "e_fd", (1 + w) * e, "Field voltage E_fd = (1 + Δω) V_P.")
    else:
        out = e
    c.set_output(out)
    c.setpoint_init = v_t + v_r0 / p["k_a"]


_SAT_NOTE = (
    "Saturation: ANDES's quadratic ExcQuadSat, S_E(E) E = B (E - A)^2 for E > A, through "
    "(E1, SE(E1)), (E2, SE(E2)); SE(E2) = 0 reads as no saturation (ANDES's data "
    "correction): PSS/E's scaled quadratic through the same two points."
)
_KE_NOTE = (
    "K_E = 0 is used as given (ANDES); PSS/E computes K_E at initialization when it is "
    "entered as 0 (and V_RMAX, V_RMIN when V_RMAX = 0)."
)


def ieeet1() -> Component:
    """PSS/E IEEET1, IEEE Type 1 (DC1) exciter: transducer lag, regulator lag with
    non-windup limits, exciter integrator with saturation, rate feedback from E_fd. DYR
    record: TR KA TA VRMAX VRMIN KE TE KF TF SWITCH E1 SE(E1) E2 SE(E2)."""
    c = Component(
        "ieeet1",
        "exciter",
        ["IEEET1"],
        "IEEET1 IEEE Type 1 DC exciter (PSS/E): transducer lag, regulator with non-windup "
        "limits, exciter with quadratic saturation, rate feedback.",
    )
    p = _declare(c, IEEET1_LAYOUT, {"v_rmax": "0: 999, as ANDES"})
    _dc1(c, p, sensed_lag=True, lead_lag=False, speed_multiplier=False, vrmax_zero_unlimited=True)
    c.notes += [
        _SAT_NOTE,
        "VRMAX = 0 reads as VRMAX = 999 (ANDES).",
        _KE_NOTE,
    ]
    return c


def exdc2() -> Component:
    """PSS/E EXDC2, IEEE Type 2 DC exciter as ANDES implements it: transducer lag,
    lead-lag, regulator lag with non-windup limits, exciter with saturation, rate feedback
    from the exciter voltage, speed multiplier on E_fd. DYR record: TR KA TA TB TC VRMAX
    VRMIN KE TE KF TF1 SWITCH E1 SE(E1) E2 SE(E2)."""
    c = Component(
        "exdc2",
        "exciter",
        ["EXDC2"],
        "EXDC2 DC exciter (PSS/E, as ANDES): transducer lag, lead-lag, regulator with "
        "non-windup limits, exciter with quadratic saturation, rate feedback, speed "
        "multiplier.",
    )
    p = _declare(c, EXDC2_LAYOUT)
    _dc1(c, p, sensed_lag=True, lead_lag=True, speed_multiplier=True, vrmax_zero_unlimited=False)
    c.notes += [
        _SAT_NOTE,
        "ANDES: E_fd = (1 + Δω) V_P (a speed multiplier the PSS/E diagram does not have); "
        "the rate feedback and the saturation read V_P.",
        "ANDES: the regulator limits are VRMIN <= V_R <= VRMAX (constant); the PSS/E "
        "EXDC2 diagram scales them by V_T (ANDES does that in IEEEX1 instead).",
        "ANDES switches its saturation on when (1 + Δω) V_P > A while evaluating it at "
        "V_P; here the switch is V_P > A, which keeps the term continuous (the two differ "
        "by at most B (A Δω)^2, inside |V_P - A| < A |Δω|).",
        "T_B = 0 bypasses the lead-lag (gain 1), as ANDES's zero_out.",
        _KE_NOTE,
    ]
    return c


def esdc1a() -> Component:
    """PSS/E ESDC1A, IEEE 421.5 DC1A exciter as ANDES implements it: lead-lag, regulator
    lag with non-windup limits, exciter with saturation, rate feedback from E_fd. DYR
    record: TR KA TA TB TC VRMAX VRMIN KE TE KF TF1 SWITCH E1 SE(E1) E2 SE(E2)."""
    c = Component(
        "esdc1a",
        "exciter",
        ["ESDC1A"],
        "ESDC1A IEEE DC1A exciter (PSS/E, as ANDES): lead-lag, regulator with non-windup "
        "limits, exciter with quadratic saturation, rate feedback.",
    )
    p = _declare(
        c,
        ESDC1A_LAYOUT,
        {"v_rmax": "0: 999, as ANDES", "t_r": "not used, as in ANDES"},
    )
    _dc1(c, p, sensed_lag=False, lead_lag=True, speed_multiplier=False, vrmax_zero_unlimited=True)
    c.notes += [
        _SAT_NOTE,
        "ANDES: the regulator compares V_ref with the terminal voltage V_T itself; its "
        "transducer lag 1/(1 + s T_R) is computed but not connected, so T_R has no effect "
        "(PSS/E lags V_T by T_R).",
        "ANDES: the under-excitation HV gate is omitted (no UEL input).",
        "VRMAX = 0 reads as VRMAX = 999 (ANDES).",
        "T_B = 0 bypasses the lead-lag (gain 1), as ANDES's zero_out.",
        _KE_NOTE,
    ]
    return c


def ieeex1() -> Component:
    """PSS/E IEEEX1, IEEE Type 1 (1979) DC exciter as ANDES implements it: EXDC2's
    diagram without the speed multiplier, the regulator's non-windup limits scaled by the
    terminal voltage. DYR record: TR KA TA TB TC VRMAX VRMIN KE TE KF TF1 SWITCH E1 SE(E1)
    E2 SE(E2)."""
    c = Component(
        "ieeex1",
        "exciter",
        ["IEEEX1"],
        "IEEEX1 IEEE Type 1 DC exciter (PSS/E, as ANDES): transducer lag, lead-lag, "
        "regulator with non-windup limits V_RMIN V_T <= V_R <= V_RMAX V_T, exciter with "
        "quadratic saturation, rate feedback.",
    )
    p = _declare(c, EXDC2_LAYOUT)
    _dc1(
        c,
        p,
        sensed_lag=True,
        lead_lag=True,
        speed_multiplier=False,
        vrmax_zero_unlimited=False,
        limits_times_v_t=True,
    )
    c.notes += [
        _SAT_NOTE,
        "The regulator limits move with the terminal voltage V_T (ANDES's VRMAX * v): a "
        "non-windup limit with moving bounds, exact at events (the held regulator state "
        "restarts from the bound it leaves).",
        "T_B = 0 bypasses the lead-lag (gain 1), as ANDES's zero_out.",
        _KE_NOTE,
    ]
    return c


def esdc2a() -> Component:
    """PSS/E ESDC2A, IEEE 421.5 DC2A exciter as ANDES implements it: ESDC1A's diagram
    with the regulator's non-windup limits scaled by the terminal voltage. DYR record:
    TR KA TA TB TC VRMAX VRMIN KE TE KF TF1 SWITCH E1 SE(E1) E2 SE(E2)."""
    c = Component(
        "esdc2a",
        "exciter",
        ["ESDC2A"],
        "ESDC2A IEEE DC2A exciter (PSS/E, as ANDES): lead-lag, regulator with non-windup "
        "limits V_RMIN V_T <= V_R <= V_RMAX V_T, exciter with quadratic saturation, rate "
        "feedback.",
    )
    p = _declare(
        c,
        ESDC1A_LAYOUT,
        {"v_rmax": "0: 999, as ANDES", "t_r": "not used, as in ANDES"},
    )
    _dc1(
        c,
        p,
        sensed_lag=False,
        lead_lag=True,
        speed_multiplier=False,
        vrmax_zero_unlimited=True,
        limits_times_v_t=True,
    )
    c.notes += [
        _SAT_NOTE,
        "ANDES: the regulator compares V_ref with the terminal voltage V_T itself (T_R "
        "has no effect), as in ESDC1A.",
        "The regulator limits move with the terminal voltage V_T (ANDES's VRMAX * v), "
        "exact at events as in IEEEX1.",
        "ANDES: the under-excitation HV gate is omitted (no UEL input).",
        "VRMAX = 0 reads as VRMAX = 999 (ANDES).",
        "T_B = 0 bypasses the lead-lag (gain 1), as ANDES's zero_out.",
        _KE_NOTE,
    ]
    return c


def sexs() -> Component:
    """PSS/E SEXS, simplified excitation system: lead-lag (1 + s T_A)/(1 + s T_B) with
    T_A = (TA/TB) T_B, then K/(1 + s T_E) with non-windup limits EMIN <= E_fd <= EMAX.
    DYR record: TA/TB TB K TE EMIN EMAX."""
    c = Component(
        "sexs",
        "exciter",
        ["SEXS"],
        "SEXS simplified excitation system (PSS/E): lead-lag, exciter lag with non-windup "
        "limits.",
    )
    t_ab = c.param("t_a_t_b", "Lead-lag time constant ratio TA/TB (p.u.).", 1, "nonneg")
    t_b = c.param("t_b", "Lead-lag lag time constant TB (s; 0: no lead-lag).", 2, "nonneg", "s")
    k = c.param("k", "Gain K (p.u.).", 3, "positive")
    t_e = c.param("t_e", "Exciter time constant TE (s; 0: a gain).", 4, "nonneg", "s")
    e_min = c.param("e_min", "Field voltage lower limit EMIN (p.u.).", 5)
    e_max = c.param("e_max", "Field voltage upper limit EMAX (p.u.).", 6)
    v_t = c.signal("v_t")
    v_s = c.signal("v_s")
    v_ref = c.setpoint()
    ll = blocks.lead_lag(c, "v_ll", v_ref - v_t + v_s, t_ab * t_b, t_b, doc="Lead-lag state.")
    e_fd = blocks.lag_anti_windup(
        c, "e_fd", ll, k, t_e, e_min, e_max, "Field voltage E_fd.", lo_doc="e_min", hi_doc="e_max"
    )
    c.set_output(e_fd)
    # At rest: the lead-lag passes V_ref - V_T = E_fd0 / K.
    c.var("v_ll").init = c.out0 / k
    c.var("v_ll_y").init = c.out0 / k
    c.setpoint_init = v_t + c.out0 / k
    c.notes += [
        "The stabilizer signal V_S adds to V_ref - V_T (ANDES adds the PSS output to the "
        "exciter's input voltage).",
        "T_B = 0 bypasses the lead-lag (gain 1), as ANDES's zero_out.",
    ]
    return c


_DC_RANGES: dict[str, tuple[float, float]] = {
    "k_a": (10.0, 200.0),
    "v_rmax": (4.0, 8.0),
    "v_rmin": (-8.0, -4.0),
    "k_e": (-0.1, 1.0),
    "k_f": (0.0, 0.1),
    "e_1": (2.5, 3.0),
    "s_e1": (0.05, 0.1),
    "e_2": (3.5, 4.5),
    "s_e2": (0.2, 0.4),
    "e_fd": (1.0, 4.5),
    "v_p": (1.0, 4.5),
    "out0": (1.0, 3.0),
    "v_s": (-0.1, 0.1),
    "omega_dev_pu": (-0.02, 0.02),
    "switch": (0.0, 0.0),
}


def declarations() -> list[tuple[Component, dict[str, tuple[float, float]]]]:
    return [
        (ieeet1(), _DC_RANGES),
        (exdc2(), _DC_RANGES),
        (esdc1a(), _DC_RANGES),
        (ieeex1(), _DC_RANGES),
        (esdc2a(), _DC_RANGES),
        (
            sexs(),
            {
                "t_a_t_b": (0.05, 1.0),
                "k": (20.0, 100.0),
                "e_min": (-5.0, -3.0),
                "e_max": (3.0, 6.0),
                "e_fd": (1.0, 3.0),
                "out0": (1.0, 3.0),
                "v_s": (-0.1, 0.1),
            },
        ),
    ]
