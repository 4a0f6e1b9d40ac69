"""Power system stabilizers (output: the stabilizing signal v_s into the exciter; no
setpoint; at rest the output is zero wherever the washout is a washout)."""

from __future__ import annotations

import casadi as ca

from .. import blocks
from ..components import Component
from ..symbols import SX

# Input codes (PSS/E ICS) the project can feed: every one, in IEEEST's input and in both of
# ST2CUT's.
MODES = (0, 1, 2, 3, 4, 5, 6)
MODES_REASON = (
    "allowed input codes: 0 (no input, as ANDES), 1 (speed deviation), 2 (bus frequency "
    "deviation), 3 (electrical power), 4 (mechanical power change, ANDES's accelerating "
    "power), 5 (terminal voltage), 6 (dV/dt of the terminal voltage)"
)
MODE_NOTES = [
    "Input codes (ANDES): 1 speed deviation omega - 1; 3 electrical power p_e (machine base; "
    "ANDES te/SnSb); 4 ANDES's 'accelerating power' tm - tm0, the change of mechanical power "
    "(not PSS/E's p_m - p_e), read here as p_m on the machine base: the constant p_m0 is "
    "removed by the washout (exact while the washout is one) and, unlike ANDES, whose tm - "
    "tm0 is on the system base, the signal is on the machine base; 5 terminal voltage; 0 no "
    "input (ANDES).",
    "The remote bus IB is read and not modelled: every signal is the machine's own (ANDES "
    "reads a remote bus's voltage for code 5 and for the voltage cutoff when IB != 0); the "
    "import warns about a record whose IB names another bus (check remote_bus).",
    "Zero time constants as ANDES: a lead-lag with a zero lag time constant is the gain 1 "
    "(zero_out), a second-order block with a zero s^2 denominator coefficient is bypassed; "
    "a washout with a zero numerator time constant becomes the lag 1/(1 + s T) (ANDES "
    "WashoutOrLag; PSS/E, as OpenIPSL reads it, gives the gain 0), so the output no longer "
    "rests at zero (the exciter's v_ref absorbs it).",
]


def filter_notes(model: str, first_filter: str) -> list[str]:
    """Notes on the filters of codes 2 and 6 of stabilizer ``model`` (see
    :func:`_freq_dvdt_filters`), whose first block after a code 6 input is
    ``first_filter``."""
    return [
        "Code 2, bus frequency deviation, as ANDES's BusFreq device on the machine's bus "
        f"(ANDES adds one per {model}): the terminal bus angle theta_t "
        "through the lag 1/(1 + s T_f) (state bf_l) and the washout s K/(1 + s T_w) with K "
        "= 1/(2 pi f_n) (state bf_w), output (bf_l - bf_w)/(2 pi f_n T_w) = ANDES's f - 1; "
        "T_f = 0.02 s, T_w = 0.1 s, f_n = 60 Hz are ANDES's BusFreq defaults (not in the "
        "DYR record). ANDES filters theta - theta_0 and rests both states at 0; here the "
        "states filter theta_t itself and rest at theta_t: the same dynamics and output "
        "(the washout removes the constant theta_0), without a constant state. theta_t is "
        "the machine's terminal voltage angle in the network frame, delta + atan2(-v_d, "
        "v_q), equal to the load-flow bus angle at rest and unwrapped with delta.",
        "Code 6, dV/dt of the terminal voltage: ANDES's Derivative block is the backward "
        "difference (V_now - V_prev)/h over its last step; here the derivative through the "
        "washout s/(1 + s T_d), T_d = 0.1 ms (parameter t_d, not in the DYR record; state "
        "dv_x): (V_t - dv_x)/T_d, the derivative of V_t filtered at 1/T_d = 10^4 rad/s, "
        "which both approach as ANDES's step and T_d shrink. Where V_t jumps (a network "
        "switching) its derivative holds the impulse dV delta(t): the washout passes it "
        "whole (area dV, width T_d); ANDES's backward difference passes the fraction "
        "h_after/(2 h_before) of it under its trapezoidal rule (the validation's ANDES "
        f"runs apply the whole impulse to {model}'s {first_filter} at each event: "
        "modelgen/bench/andes/reference_full.py, resolve_with_impulses).",
        f"The filter states of codes 2 and 6 are in every {model}: their inputs are theta_t "
        "and V_t where an input code is 2 or 6 and 0 otherwise (the states then stay at 0); "
        "the output of the other codes is computed by the same expressions as without "
        "them, but the states count in the integrator's error norm and in dfl eig "
        f"(eigenvalues -1/T_f, -1/T_w, -1/T_d per {model}).",
    ]


def _freq_dvdt_filters(c: Component, modes: list[SX]) -> dict[int, SX]:
    """The signals of input codes 2 (bus frequency deviation, ANDES BusFreq) and 6 (dV/dt
    of the terminal voltage) of a stabilizer whose inputs have the codes ``modes``: one
    bus frequency filter and one dV/dt washout, shared by the inputs (all read the
    machine's own bus), with their parameters t_f, t_w, f_n, t_d (not in the DYR
    record)."""
    t_f = c.param(
        "t_f",
        "Code 2: bus frequency filter time constant T_f (s; not in the record, ANDES BusFreq "
        "Tf).",
        None,
        "nonneg",
        "s",
        default=0.02,
    )
    t_w = c.param(
        "t_w",
        "Code 2: bus frequency washout time constant T_w (s; not in the record, ANDES "
        "BusFreq Tw).",
        None,
        "positive",
        "s",
        default=0.1,
    )
    f_n = c.param(
        "f_n",
        "Code 2: nominal frequency f_n of the bus frequency (Hz; not in the record, ANDES "
        "BusFreq fn).",
        None,
        "positive",
        "Hz",
        default=60.0,
    )
    t_d = c.param(
        "t_d",
        "Code 6: time constant T_d of the derivative washout s/(1 + s T_d) (s; not in the "
        "record).",
        None,
        "positive",
        "s",
        default=1e-4,
    )
    v_t = c.signal("v_t")
    theta_t = c.signal("theta_t")

    def where_used(k: int, u: SX) -> SX:
        """``u`` where an input has code ``k``, else 0."""
        out = SX(0)
        for m in reversed(modes):
            out = ca.if_else(_is(m, k), u, out, True)
        return out

    # Code 2 (ANDES BusFreq): lag of the bus angle, then a washout with gain 1/(2 pi f_n).
    bf_u = where_used(2, theta_t)
    bf_l = blocks.lag(c, "bf_l", bf_u, 1.0, t_f, "Code 2: lagged terminal bus angle (rad).")
    f_dev = blocks.rate_feedback(
        c,
        "bf_w",
        bf_l,
        1.0 / (2.0 * ca.pi * f_n),
        t_w,
        "Code 2: lagged input of the bus frequency washout (rad).",
    )
    # Code 6: dV_t/dt through the washout s/(1 + s T_d).
    dv_u = where_used(6, v_t)
    dv_dt = blocks.rate_feedback(
        c, "dv_x", dv_u, 1.0, t_d, "Code 6: lagged terminal voltage of the dV/dt washout."
    )
    return {2: f_dev, 6: dv_dt}


def _input(c: Component, mode: SX, extra: dict[int, SX] | None = None) -> SX:
    """The signal of input code ``mode`` (0: none; ``extra``: signals of further codes).
    Codes are compared within 0.5 so that the kernels' random check vectors exercise every
    branch."""
    sigs = {
        1: c.signal("omega_dev_pu"),
        3: c.signal("p_e"),
        4: c.signal("p_m"),
        5: c.signal("v_t"),
        **(extra or {}),
    }
    out = SX(0)
    for k in sorted(sigs):
        out = out + ca.if_else(_is(mode, k), sigs[k], 0.0, True)
    return out


def _is(mode: SX, k: int) -> SX:
    """Whether input code ``mode`` is ``k`` (within 0.5)."""
    return ca.fabs(mode - k) < 0.5


def ieeest() -> Component:
    """PSS/E IEEEST (ANDES ``IEEEST``): input signal of code ICS, the filters
    1/(1 + A1 s + A2 s^2) and (1 + A5 s + A6 s^2)/(1 + A3 s + A4 s^2), lead-lags (1 + s
    T1)/(1 + s T2) and (1 + s T3)/(1 + s T4), gain KS, washout T5 s/(1 + s T6), output
    limits LSMIN..LSMAX (windup) and the output cutoff VCL < V_t < VCU (zero: no cutoff).
    DYR record: ICS IB A1 A2 A3 A4 A5 A6 T1 T2 T3 T4 T5 T6 KS LSMAX LSMIN VCU VCL."""
    c = Component(
        "ieeest",
        "stabilizer",
        ["IEEEST"],
        "IEEEST stabilizer (PSS/E, as ANDES): selectable input, second-order filters, two "
        "lead-lags, gain, washout, output limits, output cutoff by terminal voltage.",
    )
    mode = c.param(
        "ics",
        "Input signal code ICS (1 speed, 2 bus frequency, 3 electrical power, 4 mechanical "
        "power change, 5 terminal voltage, 6 dV/dt of the terminal voltage; 0 none).",
        1,
        "one_of",
        allowed=MODES,
        reason=MODES_REASON,
    )
    c.param(
        "ib",
        "Remote bus IB for the input signal (read, not modelled: see the notes).",
        2,
        "remote_bus",
    )
    a = [
        c.param(
            f"a_{i}",
            f"Filter coefficient A{i} (s{'^2' if i % 2 == 0 else ''}): "
            + ("denominator" if i <= 4 else "numerator")
            + f" of {'1/(1 + A1 s + A2 s^2)' if i <= 2 else '(1 + A5 s + A6 s^2)/(1 + A3 s + A4 s^2)'}.",
            2 + i,
            "nonneg",
            "s^2" if i % 2 == 0 else "s",
        )
        for i in range(1, 7)
    ]
    t = [
        c.param(
            f"t_{i}",
            [
                "Lead-lag 1 lead time constant T1 (s).",
                "Lead-lag 1 lag time constant T2 (s).",
                "Lead-lag 2 lead time constant T3 (s).",
                "Lead-lag 2 lag time constant T4 (s).",
                "Washout numerator time constant T5 (s; 0: the washout is the lag 1/(1 + s T6)).",
                "Washout time constant T6 (s).",
            ][i - 1],
            8 + i,
            "positive" if i == 6 else "nonneg",
            "s",
        )
        for i in range(1, 7)
    ]
    k_s = c.param("k_s", "Stabilizer gain KS (p.u.).", 15)
    ls_max = c.param("ls_max", "Maximum stabilizer output LSMAX (p.u.).", 16)
    ls_min = c.param("ls_min", "Minimum stabilizer output LSMIN (p.u.).", 17)
    vcu = c.param("vcu", "Output cutoff above this terminal voltage VCU (p.u.; 0: none).", 18)
    vcl = c.param("vcl", "Output cutoff below this terminal voltage VCL (p.u.; 0: none).", 19)
    v_t = c.signal("v_t")
    codes_2_6 = _freq_dvdt_filters(c, [mode])
    sig = blocks.define(c, "sig", _input(c, mode, codes_2_6), "Input signal of code ICS.")
    f1 = blocks.lag_2nd_order(c, "f1", sig, 1.0, a[0], a[1], "Output of the filter A1, A2.")
    f2 = blocks.lead_lag_2nd_order(c, "f2", f1, a[2], a[3], a[4], a[5])
    ll1 = blocks.lead_lag(c, "ll1", f2, t[0], t[1], doc="State of lead-lag 1.")
    ll2 = blocks.lead_lag(c, "ll2", ll1, t[2], t[3], doc="State of lead-lag 2.")
    wo = blocks.washout_or_lag(c, "wo", k_s * ll2, t[4], t[5], "Lagged input of the washout.")
    v_ss = blocks.clip(
        c,
        "v_ss",
        wo,
        ls_min,
        ls_max,
        "Limited stabilizer signal.",
        lo_doc="ls_min",
        hi_doc="ls_max",
    )
    hi = ca.if_else(vcu == 0, 999.0, vcu, True)
    lo = ca.if_else(vcl == 0, -999.0, vcl, True)
    out = blocks.cutoff(
        c,
        "v_s_out",
        v_ss,
        v_t,
        lo,
        hi,
        "Stabilizer output v_s (zero outside VCL < V_t < VCU).",
        lo_doc="vcl (0: -999)",
        hi_doc="vcu (0: 999)",
    )
    c.set_output(out)
    c.notes += (
        MODE_NOTES
        + filter_notes("IEEEST", "first filter F1")
        + [
            "The washout is ANDES's T5 s/(1 + s T6) after the gain KS; T6 must be positive.",
            "As ANDES: A4 = 0 bypasses the second filter whatever A3, A5, A6 (PSS/E, as OpenIPSL "
            "reads it, keeps (1 + A5 s + A6 s^2)/(1 + A3 s)); A2 = 0 makes the first filter the "
            "lag 1/(1 + A1 s), A1 = A2 = 0 the gain 1.",
            "Output cutoff as ANDES: v_s = 0 where V_t >= VCU or V_t <= VCL (absolute voltages; a "
            "zero VCU or VCL is replaced by +999 or -999). PSS/E ignores a VCU or VCL that is not "
            "positive; ANDES replaces only exact zeros.",
        ]
    )
    return c


def st2cut() -> Component:
    """PSS/E ST2CUT (ANDES ``ST2CUT``): two inputs of codes ICS1, ICS2 through the
    transducers K1/(1 + s T1), K2/(1 + s T2), summed, the washout T3 s/(1 + s T4), three
    lead-lags (1 + s T5)/(1 + s T6), (1 + s T7)/(1 + s T8), (1 + s T9)/(1 + s T10),
    output limits LSMIN..LSMAX (windup), the output cutoff v_t0 + VCL < V_t < v_t0 + VCU
    relative to the rest terminal voltage v_t0 (ANDES; zero: no cutoff). DYR
    record: ICS1 IB1 ICS2 IB2 K1 K2 T1 T2 T3 T4 T5 T6 T7 T8 T9 T10 LSMAX LSMIN VCU VCL."""
    c = Component(
        "st2cut",
        "stabilizer",
        ["ST2CUT"],
        "ST2CUT stabilizer (PSS/E, as ANDES): two selectable inputs with transducers, "
        "washout, three lead-lags, output limits, output cutoff relative to the rest "
        "terminal voltage.",
    )
    mode1 = c.param(
        "ics_1",
        "Input 1 signal code ICS1 (1 speed, 2 bus frequency, 3 electrical power, 4 mechanical "
        "power change, 5 terminal voltage, 6 dV/dt of the terminal voltage; 0 none).",
        1,
        "one_of",
        allowed=MODES,
        reason=MODES_REASON,
    )
    c.param(
        "ib_1", "Remote bus IB1 for input 1 (read, not modelled: see the notes).", 2, "remote_bus"
    )
    mode2 = c.param(
        "ics_2",
        "Input 2 signal code ICS2 (as ICS1; 0 none).",
        3,
        "one_of",
        allowed=MODES,
        reason=MODES_REASON,
    )
    c.param(
        "ib_2", "Remote bus IB2 for input 2 (read, not modelled: see the notes).", 4, "remote_bus"
    )
    k1 = c.param("k_1", "Input 1 transducer gain K1 (p.u.).", 5)
    k2 = c.param("k_2", "Input 2 transducer gain K2 (p.u.).", 6)
    docs = [
        "Input 1 transducer time constant T1 (s).",
        "Input 2 transducer time constant T2 (s).",
        "Washout numerator time constant T3 (s; 0: the washout is the lag 1/(1 + s T4)).",
        "Washout time constant T4 (s).",
        "Lead-lag 1 lead time constant T5 (s).",
        "Lead-lag 1 lag time constant T6 (s).",
        "Lead-lag 2 lead time constant T7 (s).",
        "Lead-lag 2 lag time constant T8 (s).",
        "Lead-lag 3 lead time constant T9 (s).",
        "Lead-lag 3 lag time constant T10 (s).",
    ]
    t = [
        c.param(f"t_{i}", docs[i - 1], 6 + i, "positive" if i == 4 else "nonneg", "s")
        for i in range(1, 11)
    ]
    ls_max = c.param("ls_max", "Maximum stabilizer output LSMAX (p.u.).", 17)
    ls_min = c.param("ls_min", "Minimum stabilizer output LSMIN (p.u.).", 18)
    vcu = c.param(
        "vcu",
        "Output cutoff VCU (p.u., as ANDES: above the rest terminal voltage v_t0 + VCU; 0: "
        "none).",
        19,
    )
    vcl = c.param(
        "vcl",
        "Output cutoff VCL (p.u., as ANDES: below the rest terminal voltage v_t0 + VCL; 0: "
        "none).",
        20,
    )
    v_t = c.signal("v_t")
    v_t0 = c.rest_constant("v_t0", v_t, "Terminal voltage at rest v_t0 (constant through the run).")
    codes_2_6 = _freq_dvdt_filters(c, [mode1, mode2])
    sig1 = blocks.define(c, "sig_1", _input(c, mode1, codes_2_6), "Input 1 signal of code ICS1.")
    sig2 = blocks.define(c, "sig_2", _input(c, mode2, codes_2_6), "Input 2 signal of code ICS2.")
    l1 = blocks.lag(c, "l_1", sig1, k1, t[0], "Input 1 transducer output.")
    l2 = blocks.lag(c, "l_2", sig2, k2, t[1], "Input 2 transducer output.")
    wo = blocks.washout_or_lag(c, "wo", l1 + l2, t[2], t[3], "Lagged input of the washout.")
    ll1 = blocks.lead_lag(c, "ll1", wo, t[4], t[5], doc="State of lead-lag 1.")
    ll2 = blocks.lead_lag(c, "ll2", ll1, t[6], t[7], doc="State of lead-lag 2.")
    ll3 = blocks.lead_lag(c, "ll3", ll2, t[8], t[9], doc="State of lead-lag 3.")
    v_ss = blocks.clip(
        c,
        "v_ss",
        ll3,
        ls_min,
        ls_max,
        "Limited stabilizer signal.",
        lo_doc="ls_min",
        hi_doc="ls_max",
    )
    hi = v_t0 + ca.if_else(vcu == 0, 999.0, vcu, True)
    lo = v_t0 + ca.if_else(vcl == 0, -999.0, vcl, True)
    out = blocks.cutoff(
        c,
        "v_s_out",
        v_ss,
        v_t,
        lo,
        hi,
        "Stabilizer output v_s (zero outside v_t0 + VCL < V_t < v_t0 + VCU).",
        lo_doc="v_t0 + vcl (0: -999)",
        hi_doc="v_t0 + vcu (0: 999)",
    )
    c.set_output(out)
    c.notes += (
        MODE_NOTES
        + filter_notes("ST2CUT", "transducer lag K1/(1 + s T1) or K2/(1 + s T2)")
        + [
            "Inputs of codes 2 and 6 share the one bus frequency filter and the one dV/dt "
            "washout (ANDES: one BusFreq per ST2CUT, which both inputs read, and a Derivative per input of the same bus "
            "voltage where no remote bus is given); a code 6 input through a transducer with "
            "a zero time constant passes the washout's narrow pulse of a voltage jump on to "
            "the washout T3 s/(1 + s T4).",
        ]
        + [
            "The washout is ANDES's T3 s/(1 + s T4) on the sum of the transducer outputs; T4 must "
            "be positive.",
            "Output cutoff as ANDES: v_s = 0 where V_t >= v_t0 + VCU or V_t <= v_t0 + VCL, "
            "relative to the rest terminal voltage v_t0 (ANDES's VOU = VCU + v0, VOL = VCL + v0; "
            "a zero VCU or VCL is replaced by +999 or -999 first). PSS/E's VCU, VCL are absolute "
            "voltages. v_t0 is a state held constant (dv_t0/dt = 0) that the rest solve sets to "
            "V_t (its rest equation 0 = V_t - v_t0).",
        ]
    )
    return c


def declarations() -> list[tuple[Component, dict[str, tuple[float, float]]]]:
    common = {
        "omega_dev_pu": (-0.02, 0.02),
        "ib": (0.0, 0.0),
        "ib_1": (0.0, 0.0),
        "ib_2": (0.0, 0.0),
        "ls_max": (0.05, 0.2),
        "ls_min": (-0.2, -0.05),
        "v_t": (0.9, 1.1),
    }
    return [
        (
            ieeest(),
            {
                **common,
                "ics": (-0.4, 6.4),
                "k_s": (-3.0, 3.0),
                "theta_t": (-1.0, 1.0),
                "t_f": (0.01, 0.05),
                "t_w": (0.05, 0.2),
                "f_n": (50.0, 60.0),
                "t_d": (1e-5, 1e-2),
                "vcu": (0.0, 1.3),
                "vcl": (0.0, 0.9),
            },
        ),
        (
            st2cut(),
            {
                **common,
                "ics_1": (-0.4, 6.4),
                "ics_2": (-0.4, 6.4),
                "theta_t": (-1.0, 1.0),
                "t_f": (0.01, 0.05),
                "t_w": (0.05, 0.2),
                "f_n": (50.0, 60.0),
                "t_d": (1e-5, 1e-2),
                "k_1": (0.0, 10.0),
                "k_2": (0.0, 10.0),
                "vcu": (0.0, 0.3),
                "vcl": (-0.3, 0.0),
                "v_t0": (0.9, 1.1),
            },
        ),
    ]
