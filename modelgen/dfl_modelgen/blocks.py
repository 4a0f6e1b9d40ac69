"""Control blocks, the building blocks of exciters, governors and stabilizers.

Each block adds its variables, equations, limits and initial guesses to a
:class:`~dfl_modelgen.components.Component` and returns its output (a symbol or an
expression). Names are the block's name plus a suffix where a block has more than one
variable. Transfer functions are written in the "multiply by T" form of ANDES, so that a
zero time constant in a machine's data makes the state algebraic instead of dividing by
zero (see :mod:`components`).

Closed forms (the runtime's block tests check each against them):

- ``lag``: ``K / (1 + s T)``: step ``K (1 - e^{-t/T})``, ramp ``K (t - T (1 - e^{-t/T}))``;
- ``lead_lag``: ``K (1 + s T1) / (1 + s T2)``: step ``K (1 + (T1/T2 - 1) e^{-t/T2})``;
- ``washout``: ``K s T / (1 + s T)`` (PSS/E's form): step ``K e^{-t/T}``;
- ``rate_feedback``: ``s K / (1 + s T)`` (the rate feedback of DC and AC exciters, ANDES's
  ``Washout``): step ``(K/T) e^{-t/T}``, ramp ``K (1 - e^{-t/T})``;
- ``integrator``: ``K / (s T)``: step ``K t / T``;
- ``pi``: ``K_p + K_i / s``: step ``K_p + K_i t``;
- ``pi_track_anti_windup``: ``K_p + K_i / s`` with a windup limit on its output and
  tracking feedback into its integrator (closed form in its docstring); with ``K_i = 0``
  the proportional ``K_p`` plus the constant its rest equation sets;
- ``hv_gate`` / ``lv_gate``: ``max(u1, u2)`` / ``min(u1, u2)``;
- ``rectifier_fex``: the rectifier regulation function ``F_EX(I_N)`` of IEEE 421.5 / PSS/E
  (its docstring);
- ``lag_2nd_order``: ``K / (1 + s T1 + s^2 T2)``: with distinct poles ``p1, p2`` (roots
  of ``T2 s^2 + T1 s + 1``) step ``K (1 + (p2 e^{p1 t} - p1 e^{p2 t}) / (p1 - p2))``;
  with ``T2 = 0`` the first-order lag of ``T1``;
- ``lead_lag_2nd_order``: ``(1 + s T3 + s^2 T4) / (1 + s T1 + s^2 T2)``: step
  ``1 + ((1 + T3 p1 + T4 p1^2) e^{p1 t} / p1 - (1 + T3 p2 + T4 p2^2) e^{p2 t} / p2)
  / (T2 (p1 - p2))`` (distinct poles as above); with ``T2 = 0`` the gain 1;
- ``washout_or_lag``: ``s K / (1 + s T)`` (ANDES's form; ``K`` a time constant) where
  ``K > 0``, else the lag ``1 / (1 + s T)``: step ``(K / T) e^{-t/T}``, else
  ``1 - e^{-t/T}``;
- the limited variants reach a limit at the instant the unlimited response crosses it
  and (non-windup) leave it the instant the input turns back.
"""

from __future__ import annotations

import casadi as ca

from .components import Component
from .symbols import SX


def gain(u: SX, k: SX | float) -> SX:
    """``K u`` (no variable)."""
    return k * u


def lag(
    c: Component,
    name: str,
    u: SX,
    k: SX | float,
    t: SX | float,
    doc: str = "",
    label: str = "",
) -> SX:
    """First-order lag ``K / (1 + s T)``: state ``name``, ``T dy/dt = K u - y``."""
    y = c.state(name, doc or f"Output of the lag {name}.")
    c.diff(y, k * u - y, t, k * u, label)
    return y


def lag_anti_windup(
    c: Component,
    name: str,
    u: SX,
    k: SX | float,
    t: SX | float,
    lo: SX | float,
    hi: SX | float,
    doc: str = "",
    label: str = "",
    lo_doc: str = "",
    hi_doc: str = "",
) -> SX:
    """Lag with a non-windup limit on its state: ``lo <= y <= hi``."""
    y = lag(c, name, u, k, t, doc, label)
    c.limit(name + "_lim", "anti_windup", y, lo, hi, lo_doc=lo_doc, hi_doc=hi_doc)
    return y


def lag_anti_windup_moving(
    c: Component,
    name: str,
    u: SX,
    k: SX | float,
    t: SX | float,
    lo: SX,
    hi: SX,
    doc: str = "",
    label: str = "",
    lo_doc: str = "",
    hi_doc: str = "",
) -> SX:
    """Lag ``K / (1 + s T)`` with a non-windup limit whose bounds move with the signals:
    output ``name`` (algebraic), held state ``name + "_x"`` with ``T dx/dt = K u - y``
    (the output in the feedback, so the release test reads the bound), ``0 = x - y``
    while free (see :data:`~dfl_modelgen.components.LimitKind` ``anti_windup_moving``)."""
    x = c.state(name + "_x", f"State of the lag {name} (held while {name} is limited).")
    y = c.alg(name, doc or f"Output of the lag {name}.")
    c.diff(x, k * u - y, t, k * u, label)
    c.algeq(y, x - y, x)
    c.limit(
        name + "_lim",
        "anti_windup_moving",
        y,
        lo,
        hi,
        lo_doc=lo_doc,
        hi_doc=hi_doc,
        held=x,
    )
    return y


def integrator(
    c: Component,
    name: str,
    u: SX,
    k: SX | float,
    init: SX | float | None = None,
    doc: str = "",
    label: str = "",
    t: SX | float = 1.0,
) -> SX:
    """Integrator ``K / (s T)``: ``T dy/dt = K u`` (``T`` = 1 by default; a zero ``T`` in
    the data makes ``y`` algebraic, ``0 = K u``)."""
    y = c.state(name, doc or f"Output of the integrator {name}.")
    c.diff(y, k * u, t, init, label)
    return y


def integrator_anti_windup(
    c: Component,
    name: str,
    u: SX,
    k: SX | float,
    lo: SX | float,
    hi: SX | float,
    init: SX | float | None = None,
    doc: str = "",
    label: str = "",
    lo_doc: str = "",
    hi_doc: str = "",
    t: SX | float = 1.0,
) -> SX:
    """Integrator ``K / (s T)`` with a non-windup limit on its state."""
    y = integrator(c, name, u, k, init, doc, label, t)
    c.limit(name + "_lim", "anti_windup", y, lo, hi, lo_doc=lo_doc, hi_doc=hi_doc)
    return y


def washout(
    c: Component,
    name: str,
    u: SX,
    k: SX | float,
    t: SX | float,
    doc: str = "",
    label: str = "",
) -> SX:
    """Washout ``K s T / (1 + s T)``: state ``name`` (the lag of the input,
    ``T dx/dt = u - x``), output ``K (u - x)`` (``T`` must be positive)."""
    x = c.state(name, doc or f"Lagged input of the washout {name}.")
    c.diff(x, u - x, t, u, label)
    return k * (u - x)


def rate_feedback(
    c: Component,
    name: str,
    u: SX,
    k: SX | float,
    t: SX | float,
    doc: str = "",
    label: str = "",
) -> SX:
    """Rate feedback ``s K / (1 + s T)`` (the stabilizing feedback ``s K_F / (1 + s T_F)``
    of the exciters; ANDES's ``Washout``): state ``name`` (``T dx/dt = u - x``, at rest
    ``x = u``), output ``(K / T) (u - x)``, zero at rest. ``T`` must be positive.

    Closed forms: step ``(K/T) e^{-t/T}``; ramp of slope 1 ``K (1 - e^{-t/T})``."""
    return washout(c, name, u, k / t, t, doc or f"Lagged input of the rate feedback {name}.", label)


def lead_lag(
    c: Component,
    name: str,
    u: SX,
    t1: SX | float,
    t2: SX | float,
    k: SX | float = 1.0,
    doc: str = "",
    label: str = "",
) -> SX:
    """Lead-lag ``K (1 + s T1) / (1 + s T2)``: state ``name`` (``T2 dx/dt = u - x``)
    and algebraic output ``name_y`` with ``T2 y = K T1 (u - x) + K T2 x``. With
    ``T2 = 0`` in the data the block is the gain ``K`` (PSS/E reads a lead-lag with zero
    time constants as bypassed): the output equation becomes ``y = K u``."""
    t1, t2 = SX(t1), SX(t2)
    x = c.state(name, doc or f"State of the lead-lag {name}.")
    y = c.alg(name + "_y", f"Output of the lead-lag {name}.")
    c.diff(x, u - x, t2, u, label)
    bypass = t2 <= 0
    g = ca.if_else(bypass, k * u - y, k * t1 * (u - x) + k * t2 * x - t2 * y, True)
    c.algeq(y, g, k * u, label)
    return y


def clip(
    c: Component,
    name: str,
    u: SX,
    lo: SX | float,
    hi: SX | float,
    doc: str = "",
    label: str = "",
    lo_doc: str = "",
    hi_doc: str = "",
) -> SX:
    """Windup (hard) limit: algebraic ``name = clamp(u, lo, hi)``."""
    z = c.alg(name, doc or f"Limited value {name}.")
    c.algeq(z, u - z, u, label)
    c.limit(name + "_lim", "clip", z, lo, hi, u, lo_doc, hi_doc)
    return z


def pi_controller(
    c: Component,
    name: str,
    u: SX,
    kp: SX | float,
    ki: SX | float,
    init: SX | float | None = None,
    doc: str = "",
    label: str = "",
) -> SX:
    """PI ``K_p + K_i / s``: integrator state ``name``, output ``K_p u + x``."""
    x = integrator(c, name, u, ki, init, doc, label)
    return kp * u + x


def rate_limit(
    c: Component,
    x: SX,
    rlo: SX | float,
    rhi: SX | float,
    lo_doc: str = "",
    hi_doc: str = "",
) -> None:
    """Limit the rate of state ``x``: ``rlo <= dx/dt <= rhi`` (its time constant must be
    positive)."""
    v = c.var_of(x)
    if v.eq is None or v.t_const is None:
        raise ValueError(f"{c.kind}: rate limit on {v.name} before its equation")
    c.limit(v.name + "_rate", "rate", x, rlo, rhi, v.eq / v.t_const, lo_doc, hi_doc)


def define(c: Component, name: str, expr: SX, doc: str, label: str = "") -> SX:
    """An algebraic variable equal to ``expr`` (to name an intermediate signal that
    several blocks read or a limit acts on)."""
    z = c.alg(name, doc)
    c.algeq(z, expr - z, expr, label)
    return z


# -- exciter saturation ------------------------------------------------------------------


def quad_saturation_coeffs(
    e_1: SX | float, s_e1: SX | float, e_2: SX | float, s_e2: SX | float
) -> tuple[SX, SX]:
    """Coefficients ``(A, B)`` of the quadratic exciter saturation through the two points
    ``S_E(E_1) = S_E1``, ``S_E(E_2) = S_E2`` (ANDES's ``ExcQuadSat``, including its data
    correction). The saturation term is ``V_X = S_E(E) E = B (E - A)^2`` for ``E > A``,
    else 0 (:func:`quad_saturation`); through the two points

        ``a = sqrt(S_E1 E_1 / (S_E2 E_2))``, ``A = E_2 - (E_1 - E_2) / (a - 1)``,
        ``B = S_E2 E_2 (a - 1)^2 / (E_1 - E_2)^2``

    (so ``(E_1 - A) / (E_2 - A) = a``). Data correction as ANDES: when ``S_E2 = 0``,
    ``E_2`` and ``S_E2`` are each raised by 2 (so ``S_E1 = S_E2 = 0`` gives ``A = E_1``,
    ``B = 0``: no saturation); ``B = 0`` when ``a = 0`` (``S_E1 E_1 = 0``). The data must
    keep ``S_E1 E_1 / (S_E2 E_2) >= 0``, ``a != 1`` and ``E_1 != E_2`` (the usual
    ``0 <= S_E1 < S_E2``, ``0 < E_1 < E_2`` does)."""
    e_1, s_e1, e_2, s_e2 = SX(e_1), SX(s_e1), SX(e_2), SX(s_e2)
    unset = s_e2 == 0
    e2c = ca.if_else(unset, e_2 + 2, e_2)
    se2c = ca.if_else(unset, s_e2 + 2, s_e2)
    a = ca.if_else(se2c != 0, ca.sqrt(s_e1 * e_1 / (se2c * e2c)), 0)
    big_a = e2c - (e_1 - e2c) / (a - 1)
    big_b = ca.if_else(a != 0, se2c * e2c * (a - 1) ** 2 / (e_1 - e2c) ** 2, 0)
    return big_a, big_b


def quad_saturation(e: SX, a: SX, b: SX) -> SX:
    """Quadratic exciter saturation term ``V_X = S_E(E) E = B (E - A)^2`` for ``E > A``,
    else 0 (coefficients from :func:`quad_saturation_coeffs`). Continuous with its first
    derivative at ``E = A`` (the switch needs no event)."""
    return ca.if_else(e > a, b * (e - a) ** 2, 0)


def pi_track_anti_windup(
    c: Component,
    name: str,
    u: SX,
    kp: SX | float,
    ki: SX | float,
    ks: SX | float,
    lo: SX | float,
    hi: SX | float,
    init: SX | float | None = None,
    doc: str = "",
    label: str = "",
    lo_doc: str = "",
    hi_doc: str = "",
) -> SX:
    """PI ``K_p + K_i / s`` whose output is clipped, ``y = clamp(K_p u + x, lo, hi)``,
    with tracking anti-windup (ANDES ``PITrackAW``): integrator state ``name``,
    ``dx/dt = K_i (u - K_s (K_p u + x - y))``, output the algebraic ``name_y``.

    Closed form: inside the limits ``y = K_p u + K_i ∫u`` (a PI). On the upper limit,
    for a constant input ``u``, ``x`` relaxes with time constant ``1 / (K_i K_s)`` to
    ``hi - K_p u + u / K_s``: the unlimited sum stays ``u / K_s`` beyond the limit (the
    wind-up is bounded), and ``y`` leaves the limit as soon as that sum comes back inside.
    With ``K_i = 0`` the block is the proportional ``y = clamp(K_p u + x, lo, hi)`` with a
    constant ``x`` (``dx/dt = 0``), whose rest value the rest equation ``0 = u - K_s (K_p u
    + x - y)`` sets (ANDES's closed form: the input is zero at rest, ``x`` the output
    there). The rest row is that equation whatever ``K_i``: for ``K_i != 0`` it is the
    state's own equation divided by ``K_i`` (the same rest point; Newton's iterates are
    invariant to the scaling of a row).
    """
    x = c.state(name, doc or f"Integrator state of the PI {name}.")
    ys = kp * u + x
    y = clip(
        c, name + "_y", ys, lo, hi, f"Output of the PI {name} (limited).", label, lo_doc, hi_doc
    )
    track = u - ks * (ys - y)
    c.diff(x, ki * track, 1.0, init, label, rest=track)
    return y


def hv_gate(
    c: Component, name: str, u1: SX | float, u2: SX | float, doc: str = "", label: str = ""
) -> SX:
    """High-value gate ``y = max(u1, u2)`` (an algebraic variable). C0 in its inputs: the
    runtime needs no event for it (the Jacobian switches where ``u1 = u2``)."""
    return define(c, name, ca.fmax(u1, u2), doc or f"High-value gate {name}.", label)


def lv_gate(
    c: Component, name: str, u1: SX | float, u2: SX | float, doc: str = "", label: str = ""
) -> SX:
    """Low-value gate ``y = min(u1, u2)`` (an algebraic variable); C0 like ``hv_gate``."""
    return define(c, name, ca.fmin(u1, u2), doc or f"Low-value gate {name}.", label)


def rectifier_fex(i_n: SX) -> SX:
    """Rectifier regulation function ``F_EX(I_N)`` of IEEE 421.5 / PSS/E (an expression, no
    variable), with ``I_N = K_C I_fd / V_E``::

        F_EX = 1                       I_N <= 0
             = 1 - 0.577 I_N           0 < I_N <= 0.433
             = sqrt(0.75 - I_N^2)      0.433 < I_N <= 0.75
             = 1.732 (1 - I_N)         0.75 < I_N <= 1
             = 0                       I_N > 1

    Continuous up to PSS/E's rounded constants (jumps of 1.5e-4 at ``I_N = 0.433`` and
    1.3e-5 at 0.75; exactly at 0 and 1), with kinks at the break points: no event (the
    runtime steps over the kinks like over a gate's). The square root's argument is
    clamped to its own branch so that the discarded branches stay finite (their
    derivatives are multiplied by zero in the Jacobian, and NaN times zero is NaN).
    """
    i_mid = ca.fmax(ca.fmin(i_n, 0.75), 0.433)
    return ca.if_else(
        i_n <= 0,
        1.0,
        ca.if_else(
            i_n <= 0.433,
            1.0 - 0.577 * i_n,
            ca.if_else(
                i_n <= 0.75,
                ca.sqrt(0.75 - i_mid**2),
                ca.if_else(i_n <= 1.0, 1.732 * (1.0 - i_n), 0.0),
            ),
        ),
    )


def lag_2nd_order(
    c: Component,
    name: str,
    u: SX,
    k: SX | float,
    t1: SX | float,
    t2: SX | float,
    doc: str = "",
    label: str = "",
) -> SX:
    """Second-order lag ``K / (1 + s T1 + s^2 T2)`` (ANDES ``Lag2ndOrd``): states
    ``name_x`` and output ``name``, ``T2 dx/dt = K u - y - T1 x``, ``dy/dt = x``; rest
    ``x = 0``, ``y = K u``. With ``T2 = 0`` (the data's zero) ``x`` is algebraic and the
    block is the first-order lag ``K / (1 + s T1)``, as in ANDES. With ``T1 = T2 = 0``
    ANDES's equations force ``y = K u`` through ``x = K du/dt`` (an index-2 system); here
    the block is the gain ``K`` with ``y`` algebraic and ``x = 0``: the same output."""
    t1, t2 = SX(t1), SX(t2)
    bypass = ca.fmax(t1, t2) <= 0
    x = c.state(name + "_x", f"Rate state of the second-order lag {name}.")
    y = c.state(name, doc or f"Output of the second-order lag {name}.")
    c.diff(x, ca.if_else(bypass, -x, k * u - y - t1 * x, True), t2, 0.0, label)
    c.diff(y, ca.if_else(bypass, k * u - y, x, True), ca.if_else(bypass, 0.0, 1.0), k * u, label)
    return y


def lead_lag_2nd_order(
    c: Component,
    name: str,
    u: SX,
    t1: SX | float,
    t2: SX | float,
    t3: SX | float,
    t4: SX | float,
    doc: str = "",
    label: str = "",
) -> SX:
    """Second-order lead-lag ``(1 + s T3 + s^2 T4) / (1 + s T1 + s^2 T2)`` (ANDES
    ``LeadLag2ndOrd`` with ``zero_out``): states ``name_x1`` (``T2 dx1/dt = u - x2 - T1
    x1``), ``name_x2`` (``dx2/dt = x1``) and algebraic output ``name_y`` with ``T2 y = T2
    x2 + T2 T3 x1 + T4 (u - x2 - T1 x1)``; rest ``x1 = 0``, ``x2 = y = u``. With ``T2 = 0``
    the block is bypassed, ``y = u``, whatever ``T1``, ``T3``, ``T4`` (ANDES's test of the
    denominator); ``x1`` is then algebraic and ``x2`` the lag ``1 / (1 + s T1)`` of ``u``.
    With ``T1 = T2 = 0`` (ANDES: index 2, ``x1 = du/dt``) ``x1 = 0`` and ``x2 = u`` are
    algebraic here: the output is the same."""
    t1, t2, t3, t4 = SX(t1), SX(t2), SX(t3), SX(t4)
    bypass = t2 <= 0
    both = ca.fmax(t1, t2) <= 0
    x1 = c.state(name + "_x1", f"First state of the second-order lead-lag {name}.")
    x2 = c.state(name + "_x2", doc or f"Second state of the second-order lead-lag {name}.")
    y = c.alg(name + "_y", f"Output of the second-order lead-lag {name}.")
    c.diff(x1, ca.if_else(both, -x1, u - x2 - t1 * x1, True), t2, 0.0, label)
    c.diff(x2, ca.if_else(both, u - x2, x1, True), ca.if_else(both, 0.0, 1.0), u, label)
    g = t2 * x2 + t2 * t3 * x1 + t4 * (u - x2 - t1 * x1) - t2 * y
    c.algeq(y, ca.if_else(bypass, u - y, g, True), u, label)
    return y


def washout_or_lag(
    c: Component,
    name: str,
    u: SX,
    k: SX | float,
    t: SX | float,
    doc: str = "",
    label: str = "",
) -> SX:
    """ANDES's ``WashoutOrLag``: the washout ``s K / (1 + s T)`` where ``K > 0`` (``K`` is
    a time constant, PSS/E's ``T5 s / (1 + s T6)`` of IEEEST), the lag ``1 / (1 + s T)``
    where ``K <= 0``. State ``name`` (``T dx/dt = u - x``), algebraic output ``name_y``
    with ``T y = K (u - x)`` (washout) or ``T y = T x`` (lag); rest ``x = u``, ``y = 0``
    (washout) or ``u`` (lag). ``T`` must be positive (ANDES's block is singular at
    ``T = 0``)."""
    k, t = SX(k), SX(t)
    is_lag = k <= 0
    x = c.state(name, doc or f"Lagged input of the washout {name}.")
    y = c.alg(name + "_y", f"Output of the washout {name}.")
    c.diff(x, u - x, t, u, label)
    c.algeq(
        y,
        ca.if_else(is_lag, t * x, k * (u - x), True) - t * y,
        ca.if_else(is_lag, u, 0.0, True),
        label,
    )
    return y


def cutoff(
    c: Component,
    name: str,
    y: SX,
    u: SX,
    lo: SX | float,
    hi: SX | float,
    doc: str = "",
    label: str = "",
    lo_doc: str = "",
    hi_doc: str = "",
) -> SX:
    """Output switch: algebraic ``name = y`` while ``lo < u < hi``, ``0`` outside (a
    ``cutoff`` limit, see :mod:`components`; ANDES's ``Limiter`` flag ``zi`` times
    ``y``)."""
    z = c.alg(name, doc or f"{name}: {y} while {lo} < {u} < {hi}, else 0.")
    c.algeq(z, y - z, y, label)
    c.limit(name + "_cut", "cutoff", z, lo, hi, u, lo_doc, hi_doc)
    return z
