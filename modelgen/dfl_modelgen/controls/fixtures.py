"""Block test fixtures: one block per component (groups ``block_*``), driven by the test
input ``u``. The runtime's block tests simulate each through the exact switching
machinery and compare it with the block's closed form (:mod:`dfl_modelgen.blocks`).
They are generated like every component but are not in the library (the runtime's
component registry leaves out ``block_*``)."""

from __future__ import annotations

from .. import blocks
from ..components import Component
from ..symbols import SX


def _fixture(kind: str, doc: str) -> tuple[Component, SX]:
    c = Component("block_" + kind, "stabilizer", [], doc)
    return c, c.signal("u")


def lag() -> Component:
    c, u = _fixture("lag", "Test fixture: lag K / (1 + s T).")
    k = c.param("k", "Gain K.", None)
    t = c.param("t", "Time constant T (s).", None, "nonneg", "s")
    c.set_output(blocks.lag(c, "y", u, k, t))
    return c


def lead_lag() -> Component:
    c, u = _fixture("lead_lag", "Test fixture: lead-lag K (1 + s T1) / (1 + s T2).")
    k = c.param("k", "Gain K.", None)
    t1 = c.param("t_1", "Lead time constant T1 (s).", None, "nonneg", "s")
    t2 = c.param("t_2", "Lag time constant T2 (s).", None, "nonneg", "s")
    c.set_output(blocks.lead_lag(c, "x", u, t1, t2, k))
    return c


def washout() -> Component:
    c, u = _fixture("washout", "Test fixture: washout K s T / (1 + s T).")
    k = c.param("k", "Gain K.", None)
    t = c.param("t", "Time constant T (s).", None, "positive", "s")
    c.set_output(blocks.define(c, "y", blocks.washout(c, "x", u, k, t), "Washout output."))
    return c


def integrator() -> Component:
    c, u = _fixture("integrator", "Test fixture: integrator K / s with non-windup limits.")
    k = c.param("k", "Gain K.", None)
    lo = c.param("lo", "Lower limit.", None)
    hi = c.param("hi", "Upper limit.", None)
    c.set_output(blocks.integrator_anti_windup(c, "y", u, k, lo, hi, lo_doc="lo", hi_doc="hi"))
    return c


def pi() -> Component:
    c, u = _fixture("pi", "Test fixture: PI K_p + K_i / s.")
    kp = c.param("k_p", "Proportional gain.", None)
    ki = c.param("k_i", "Integral gain.", None)
    y = blocks.define(c, "y", blocks.pi_controller(c, "x", u, kp, ki), "PI output.")
    c.set_output(y)
    return c


def lag_non_windup() -> Component:
    c, u = _fixture("lag_non_windup", "Test fixture: lag with non-windup limits.")
    k = c.param("k", "Gain K.", None)
    t = c.param("t", "Time constant T (s).", None, "nonneg", "s")
    lo = c.param("lo", "Lower limit.", None)
    hi = c.param("hi", "Upper limit.", None)
    c.set_output(blocks.lag_anti_windup(c, "y", u, k, t, lo, hi, lo_doc="lo", hi_doc="hi"))
    return c


def lag_non_windup_moving() -> Component:
    c, u = _fixture(
        "lag_non_windup_moving",
        "Test fixture: lag with non-windup limits lo <= y <= h_0 + h_1 u (moving with the input).",
    )
    k = c.param("k", "Gain K.", None)
    t = c.param("t", "Time constant T (s).", None, "nonneg", "s")
    lo = c.param("lo", "Lower limit.", None)
    h0 = c.param("h_0", "Upper limit at u = 0.", None)
    h1 = c.param("h_1", "Slope of the upper limit in u.", None)
    y = blocks.lag_anti_windup_moving(
        c, "y", u, k, t, lo, h0 + h1 * u, lo_doc="lo", hi_doc="h_0 + h_1 u"
    )
    c.set_output(y)
    return c


def lag_windup() -> Component:
    c, u = _fixture("lag_windup", "Test fixture: lag followed by a windup (hard) limit.")
    k = c.param("k", "Gain K.", None)
    t = c.param("t", "Time constant T (s).", None, "nonneg", "s")
    lo = c.param("lo", "Lower limit.", None)
    hi = c.param("hi", "Upper limit.", None)
    y = blocks.lag(c, "y", u, k, t)
    c.set_output(blocks.clip(c, "z", y, lo, hi, lo_doc="lo", hi_doc="hi"))
    return c


def lag_rate() -> Component:
    c, u = _fixture("lag_rate", "Test fixture: lag with a rate limit.")
    k = c.param("k", "Gain K.", None)
    t = c.param("t", "Time constant T (s).", None, "positive", "s")
    r_lo = c.param("r_lo", "Lower rate limit (1/s).", None)
    r_hi = c.param("r_hi", "Upper rate limit (1/s).", None)
    y = blocks.lag(c, "y", u, k, t)
    blocks.rate_limit(c, y, r_lo, r_hi, "r_lo", "r_hi")
    c.set_output(y)
    return c


def declarations() -> list[tuple[Component, dict[str, tuple[float, float]]]]:
    return [
        (f(), {"u": (-1.0, 1.0)})
        for f in (
            lag,
            lead_lag,
            washout,
            integrator,
            pi,
            lag_non_windup,
            lag_non_windup_moving,
            lag_windup,
            lag_rate,
        )
    ]
