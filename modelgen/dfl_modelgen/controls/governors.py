"""Turbine-governor models (output: the mechanical power P_m, machine base)."""

from __future__ import annotations

from .. import blocks
from ..components import Component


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
    return c


def declarations() -> list[tuple[Component, dict[str, tuple[float, float]]]]:
    return [
        (
            tgov1(),
            {
                "v_min": (-0.5, 0.0),
                "v_max": (1.0, 2.0),
                "d_t": (0.0, 0.5),
                "omega_dev_pu": (-0.02, 0.02),
            },
        ),
    ]
