"""Static (ST-type) exciters: EXST1, ESST1A, ESST3A, ESST4B (output: the field voltage
E_fd, machine base; setpoint: v_ref).

Block diagrams, parameter names and DYR layouts as PSS/E defines them; equations as
ANDES 2.0 implements them (``andes/models/exciter/{exst1,esst1a,esst3a,esst4b}.py``),
which the project validates against. Where ANDES departs from the PSS/E diagram the
declaration follows ANDES and says so in its ``notes``.

Shared pieces:

- the stabilizer signal ``v_s`` enters at the voltage error ``v_i`` (ANDES's stabilizers
  add their output to the exciter's ``vi`` equation);
- the rectifier: source voltage ``V_E = |K_P e^{j theta_P} V_t + j (K_I + K_P e^{j theta_P}
  X_L) I_t|`` from the machine-frame components (``v_d + j v_q``, ``i_d + j i_q``: a
  rotation of the network phasors, so the modulus is frame-free), loading ``I_N = K_C
  X_ad I_fd / V_E`` and ``V_B = V_E F_EX(I_N)`` (:func:`~dfl_modelgen.blocks.rectifier_fex`);
- a limit that ANDES declares one-sided (``no_lower``) gets the lower bound
  ``-NO_LIMIT``, ANDES's own placeholder value (-9999).
"""

from __future__ import annotations

import math

import casadi as ca

from .. import blocks
from ..components import Component
from ..symbols import SX

# ANDES's placeholder for a missing bound (``dummify(-9999)``, ``ulim``/``llim``).
NO_LIMIT = 9999.0
# ANDES's constant stand-ins for the UEL / OEL inputs of ESST1A (``UEL0``, ``OEL0``): no
# under/over-excitation limiter model is attached.
UEL_ABSENT = -999.0
OEL_ABSENT = 999.0


def _source_voltage(c: Component, k_p: SX, k_i: SX, x_l: SX, theta_p: SX) -> SX:
    """``V_E = |K_PC (v_d + j v_q) + j (K_I + K_PC X_L)(i_d + j i_q)|``, ``K_PC = K_P
    e^{j theta_P}`` (theta_P in degrees), as an algebraic variable ``v_e``."""
    v_d, v_q = c.signal("v_d"), c.signal("v_q")
    i_d, i_q = c.signal("i_d"), c.signal("i_q")
    th = theta_p * (math.pi / 180.0)
    cs, sn = ca.cos(th), ca.sin(th)
    # K_PC V_t
    a_re = k_p * (cs * v_d - sn * v_q)
    a_im = k_p * (sn * v_d + cs * v_q)
    # j (K_I + K_PC X_L) = -b_im + j b_re with b = K_I + K_PC X_L
    b_re = k_i + k_p * x_l * cs
    b_im = k_p * x_l * sn
    # (-b_im + j b_re)(i_d + j i_q)
    d_re = -b_im * i_d - b_re * i_q
    d_im = -b_im * i_q + b_re * i_d
    return blocks.define(
        c,
        "v_e",
        ca.sqrt((a_re + d_re) ** 2 + (a_im + d_im) ** 2),
        "Rectifier source voltage V_E = |K_P e^{j theta_P} V_t + j (K_I + K_P e^{j theta_P} X_L) I_t|.",
    )


def _rectifier(c: Component, v_e: SX, k_c: SX, v_bmax: SX) -> SX:
    """``I_N = K_C X_ad I_fd / V_E`` and ``V_B = min(V_E F_EX(I_N), V_BMAX)`` (a windup
    limit, ANDES ``GainLimiter`` with no lower limit)."""
    ifd = c.signal("xad_ifd")
    i_n = blocks.define(c, "i_n", k_c * ifd / v_e, "Rectifier loading I_N = K_C X_ad I_fd / V_E.")
    return blocks.clip(
        c,
        "v_b",
        v_e * blocks.rectifier_fex(i_n),
        -NO_LIMIT,
        v_bmax,
        "Available rectifier voltage V_B = V_E F_EX(I_N), limited to V_BMAX.",
        lo_doc="none (-9999)",
        hi_doc="v_bmax",
    )


def exst1() -> Component:
    """PSS/E EXST1 (IEEE ST1, 1981), potential-source controlled-rectifier exciter:
    transducer 1/(1 + s TR), voltage error limited to [VIMIN, VIMAX], lead-lag
    (1 + s TC)/(1 + s TB), regulator KA/(1 + s TA), E_fd limited to [VRMIN - KC I_fd,
    VRMAX - KC I_fd], rate feedback s KF/(1 + s TF) from the regulator output. DYR
    record: TR VIMAX VIMIN TC TB KA TA VRMAX VRMIN KC KF TF."""
    c = Component(
        "exst1",
        "exciter",
        ["EXST1"],
        "EXST1 static exciter (PSS/E): input limit, lead-lag, regulator lag, field-current "
        "dependent E_fd limits, rate feedback.",
    )
    t_r = c.param("t_r", "Voltage transducer time constant TR (s).", 1, "nonneg", "s")
    v_imax = c.param("v_imax", "Voltage error upper limit VIMAX (p.u.).", 2, unit="p.u.")
    v_imin = c.param("v_imin", "Voltage error lower limit VIMIN (p.u.).", 3, unit="p.u.")
    t_c = c.param("t_c", "Lead time constant TC (s).", 4, "nonneg", "s")
    t_b = c.param("t_b", "Lag time constant TB (s; 0: the lead-lag is bypassed).", 5, "nonneg", "s")
    k_a = c.param("k_a", "Voltage regulator gain KA (p.u.).", 6, "positive", "p.u.")
    t_a = c.param("t_a", "Voltage regulator time constant TA (s).", 7, "nonneg", "s")
    v_rmax = c.param("v_rmax", "Regulator output upper limit VRMAX (p.u.).", 8, unit="p.u.")
    v_rmin = c.param("v_rmin", "Regulator output lower limit VRMIN (p.u.).", 9, unit="p.u.")
    k_c = c.param("k_c", "Rectifier loading factor KC (p.u.).", 10, "nonneg", "p.u.")
    k_f = c.param("k_f", "Rate feedback gain KF (p.u.).", 11, unit="p.u.")
    t_f = c.param("t_f", "Rate feedback time constant TF (s).", 12, "positive", "s")
    v_t = c.signal("v_t")
    ifd = c.signal("xad_ifd")
    v_s = c.signal("v_s")
    v_ref = c.setpoint()
    v_c = blocks.lag(c, "v_c", v_t, 1.0, t_r, "Sensed terminal voltage V_C.")
    v_i = c.alg("v_i", "Voltage error V_ref - V_C - V_F + V_S.")
    v_il = blocks.clip(
        c, "v_il", v_i, v_imin, v_imax, "Limited voltage error.", lo_doc="v_imin", hi_doc="v_imax"
    )
    v_ll = blocks.lead_lag(c, "v_ll", v_il, t_c, t_b, doc="State of the lead-lag (TC, TB).")
    v_r = blocks.lag(c, "v_r", v_ll, k_a, t_a, "Voltage regulator output V_R.")
    v_f = blocks.washout(
        c, "x_f", v_r, k_f / t_f, t_f, "Rate feedback state (lagged V_R); V_F = KF/TF (V_R - x_f)."
    )
    c.algeq(v_i, v_ref - v_c - v_f + v_s - v_i, c.out0 / k_a)
    e_fd = blocks.clip(
        c,
        "e_fd",
        v_r,
        v_rmin - k_c * ifd,
        v_rmax - k_c * ifd,
        "Field voltage E_fd.",
        lo_doc="v_rmin - k_c xad_ifd",
        hi_doc="v_rmax - k_c xad_ifd",
    )
    c.set_output(e_fd)
    # ANDES: v_ref = V_t + E_fd0 / KA (the guesses are the closed-form rest point).
    c.setpoint_init = v_t + v_i
    c.notes += [
        "E_fd limits VRMIN - KC I_fd and VRMAX - KC I_fd as ANDES writes them; PSS/E "
        "(OpenIPSL) multiplies VRMAX and VRMIN by the terminal voltage: "
        "[V_T VRMIN - KC I_fd, V_T VRMAX - KC I_fd].",
        "ANDES's E_fd hard limiter tests the rate-feedback output WF_y against the limits "
        "while it switches E_fd between V_R and a limit (exst1.py, HLR); that cannot be "
        "written as one clip and is not what either diagram means: here the limiter "
        "acts on V_R, E_fd = clamp(V_R, lo, hi). With ANDES's data (VRMAX/VRMIN = "
        "+/-9999, KC = 0, e.g. IEEE 14) neither limiter ever acts and the two agree.",
        "The rate feedback is taken from V_R, before the E_fd limiter (ANDES, and "
        "OpenIPSL's PSS/E model).",
        "A zero TB bypasses the lead-lag (y = u), as ANDES's LeadLag zero_out; TR = 0 or "
        "TA = 0 makes the lag a gain.",
    ]
    return c


def esst1a() -> Component:
    """PSS/E ESST1A (IEEE ST1A, 2005): transducer, voltage error limited to [VIMIN,
    VIMAX], HV gate with UEL, two lead-lags, regulator KA/(1 + s TA) with non-windup
    limits [VAMIN, VAMAX], field current limiter KLR (I_fd - ILR) >= 0 subtracted, HV gate
    with UEL, LV gate with OEL, E_fd limited to [V_T VRMIN, V_T VRMAX - KC I_fd], rate
    feedback s KF/(1 + s TF). DYR record: UEL VOS TR VIMAX VIMIN TC TB TC1 TB1 KA TA VAMAX
    VAMIN VRMAX VRMIN KC KF TF KLR ILR."""
    c = Component(
        "esst1a",
        "exciter",
        ["ESST1A"],
        "ESST1A static exciter (PSS/E): input limit, HV/LV gates, two lead-lags, regulator "
        "with non-windup limits, field current limiter, terminal-voltage dependent E_fd "
        "limits, rate feedback.",
    )
    uel_code = c.param(
        "uel_code", "UEL input code UEL (1: voltage error, 2: HV gate 1, 3: HV gate 2).", 1
    )
    c.param("vos_code", "Stabilizer input code VOS (1: voltage error, 2: regulator output).", 2)
    t_r = c.param("t_r", "Voltage transducer time constant TR (s).", 3, "nonneg", "s")
    v_imax = c.param("v_imax", "Voltage error upper limit VIMAX (p.u.).", 4, unit="p.u.")
    v_imin = c.param("v_imin", "Voltage error lower limit VIMIN (p.u.).", 5, unit="p.u.")
    t_c = c.param("t_c", "First lead-lag lead time constant TC (s).", 6, "nonneg", "s")
    t_b = c.param("t_b", "First lead-lag lag time constant TB (s; 0: bypassed).", 7, "nonneg", "s")
    t_c1 = c.param("t_c1", "Second lead-lag lead time constant TC1 (s).", 8, "nonneg", "s")
    t_b1 = c.param(
        "t_b1", "Second lead-lag lag time constant TB1 (s; 0: bypassed).", 9, "nonneg", "s"
    )
    k_a = c.param("k_a", "Voltage regulator gain KA (p.u.).", 10, "positive", "p.u.")
    t_a = c.param("t_a", "Voltage regulator time constant TA (s).", 11, "nonneg", "s")
    v_amax = c.param("v_amax", "Regulator output upper limit VAMAX (p.u.).", 12, unit="p.u.")
    v_amin = c.param("v_amin", "Regulator output lower limit VAMIN (p.u.).", 13, unit="p.u.")
    v_rmax = c.param("v_rmax", "E_fd upper limit factor VRMAX (p.u.).", 14, unit="p.u.")
    v_rmin = c.param("v_rmin", "E_fd lower limit factor VRMIN (p.u.).", 15, unit="p.u.")
    k_c = c.param("k_c", "Rectifier loading factor KC (p.u.).", 16, "nonneg", "p.u.")
    k_f = c.param("k_f", "Rate feedback gain KF (p.u.).", 17, unit="p.u.")
    t_f = c.param("t_f", "Rate feedback time constant TF (s).", 18, "positive", "s")
    k_lr = c.param("k_lr", "Field current limiter gain KLR (p.u.).", 19, "nonneg", "p.u.")
    i_lr = c.param("i_lr", "Field current limiter reference ILR (p.u.).", 20, unit="p.u.")
    v_t = c.signal("v_t")
    ifd = c.signal("xad_ifd")
    v_s = c.signal("v_s")
    v_ref = c.setpoint()
    v_c = blocks.lag(c, "v_c", v_t, 1.0, t_r, "Sensed terminal voltage V_C.")
    v_lr = blocks.define(
        c,
        "v_lr",
        ca.fmax(k_lr * (ifd - i_lr), 0.0),
        "Field current limiter output max(KLR (I_fd - ILR), 0).",
    )
    v_i = c.alg("v_i", "Voltage error V_ref - V_C - V_F + V_S.")
    v_il = blocks.clip(
        c, "v_il", v_i, v_imin, v_imax, "Limited voltage error.", lo_doc="v_imin", hi_doc="v_imax"
    )
    uel_2 = ca.if_else(uel_code == 2, UEL_ABSENT, -NO_LIMIT)
    v_hg1 = blocks.hv_gate(c, "v_hg1", uel_2, v_il, "HV gate after the voltage error (UEL code 2).")
    v_ll = blocks.lead_lag(c, "v_ll", v_hg1, t_c, t_b, doc="State of the first lead-lag.")
    v_ll1 = blocks.lead_lag(c, "v_ll1", v_ll, t_c1, t_b1, doc="State of the second lead-lag.")
    v_a = blocks.lag_anti_windup(
        c,
        "v_a",
        v_ll1,
        k_a,
        t_a,
        v_amin,
        v_amax,
        "Voltage regulator output V_A.",
        lo_doc="v_amin",
        hi_doc="v_amax",
    )
    uel_3 = ca.if_else(uel_code == 3, UEL_ABSENT, -NO_LIMIT)
    v_hg = blocks.hv_gate(c, "v_hg", uel_3, v_a - v_lr, "HV gate after V_A - V_LR (UEL code 3).")
    v_lvg = blocks.lv_gate(c, "v_lvg", v_hg, OEL_ABSENT, "LV gate with the OEL input.")
    e_fd = blocks.clip(
        c,
        "e_fd",
        v_lvg,
        v_t * v_rmin,
        v_t * v_rmax - k_c * ifd,
        "Field voltage E_fd.",
        lo_doc="v_t v_rmin",
        hi_doc="v_t v_rmax - k_c xad_ifd",
    )
    v_f = blocks.washout(
        c,
        "x_f",
        v_lvg,
        k_f / t_f,
        t_f,
        "Rate feedback state (lagged LV gate output); V_F = KF/TF (u - x_f).",
    )
    # ANDES: V_A0 = E_fd0 + V_LR, v_ref = V_t + V_A0 / KA.
    c.algeq(v_i, v_ref - v_c - v_f + v_s - v_i, (c.out0 + v_lr) / k_a)
    c.set_output(e_fd)
    c.setpoint_init = v_t + v_i
    c.notes += [
        "No UEL or OEL model is attached: the gates see ANDES's constants (UEL -999 at the "
        "gate its UEL code selects, -9999 at the other, OEL 999), so they pass the "
        "regulator signal through for any realistic data. With UEL code 1 ANDES adds its "
        "constant UEL (-999) to the voltage error and v_ref absorbs it: here it is left "
        "out, so v_ref is ANDES's minus 999 and the dynamics are the same.",
        "The stabilizer enters at the voltage error whatever VOS says (ANDES's stabilizers "
        "add their output to vi; its VOS = 2 input SG is the constant 0). vos_code is "
        "read and not used.",
        "The field current limiter's zero floor (ANDES GainLimiter, lower 0, no upper) "
        "is written as a gate, max(KLR (I_fd - ILR), 0): it sits on the floor at rest in "
        "normal operation, C0, no event.",
        "Gates and the field current limiter floor are fmax/fmin (C0, no event).",
        "The rate feedback is taken from the LV gate output (ANDES); OpenIPSL's PSS/E "
        "model takes it from V_A - V_LR before the HV gate: the same unless a gate "
        "selects UEL/OEL.",
        "DYR layout is PSS/E's (UEL VOS TR VIMAX VIMIN TC TB TC1 TB1 KA TA VAMAX VAMIN "
        "VRMAX VRMIN KC KF TF KLR ILR; GridPACK and PowerSystems.jl agree). ANDES's "
        "psse-dyr.yaml reads ESST1A as UEL VOS TR VIMAX VIMIN TB TC TB1 TC1 VAMAX VAMIN KA "
        "TA ILR KLR VRMAX VRMIN KF TF KC: the same file gives ANDES other values.",
        "Zero TB / TB1 bypass their lead-lags (ANDES zero_out); TR = 0 or TA = 0 makes the "
        "lag a gain (with TA = 0 the VA limits clamp it).",
    ]
    return c


def esst3a() -> Component:
    """PSS/E ESST3A (IEEE ST3A), potential/compound-source controlled-rectifier exciter
    with an inner field-voltage loop: transducer, voltage error limited to [VIMIN,
    VIMAX], lead-lag (1 + s TC)/(1 + s TB), regulator KA/(1 + s TA) with non-windup limits
    [VRMIN, VRMAX], inner loop KM/(1 + s TM) on V_R - KG E_fd with non-windup limits
    [VMMIN, VMMAX], E_fd = V_B V_M with V_B = min(V_E F_EX(I_N), VBMAX), feedback
    V_G = min(KG E_fd, VGMAX). DYR record: TR VIMAX VIMIN KM TC TB KA TA VRMAX VRMIN KG KP
    KI VBMAX KC XL VGMAX THETAP TM VMMAX VMMIN."""
    c = Component(
        "esst3a",
        "exciter",
        ["ESST3A"],
        "ESST3A static exciter (PSS/E): lead-lag regulator, inner field-voltage loop, "
        "compound source V_E and rectifier regulation F_EX.",
    )
    t_r = c.param("t_r", "Voltage transducer time constant TR (s).", 1, "nonneg", "s")
    v_imax = c.param("v_imax", "Voltage error upper limit VIMAX (p.u.).", 2, unit="p.u.")
    v_imin = c.param("v_imin", "Voltage error lower limit VIMIN (p.u.).", 3, unit="p.u.")
    k_m = c.param("k_m", "Inner loop forward gain KM (p.u.).", 4, "positive", "p.u.")
    t_c = c.param("t_c", "Lead time constant TC (s).", 5, "nonneg", "s")
    t_b = c.param("t_b", "Lag time constant TB (s; 0: the lead-lag is bypassed).", 6, "nonneg", "s")
    k_a = c.param("k_a", "Voltage regulator gain KA (p.u.).", 7, "positive", "p.u.")
    t_a = c.param("t_a", "Voltage regulator time constant TA (s).", 8, "nonneg", "s")
    v_rmax = c.param("v_rmax", "Regulator output upper limit VRMAX (p.u.).", 9, unit="p.u.")
    v_rmin = c.param("v_rmin", "Regulator output lower limit VRMIN (p.u.).", 10, unit="p.u.")
    k_g = c.param("k_g", "Inner loop feedback gain KG (p.u.).", 11, unit="p.u.")
    k_p = c.param("k_p", "Potential circuit gain KP (p.u.).", 12, "positive", "p.u.")
    k_i = c.param("k_i", "Compound circuit (current) gain KI (p.u.).", 13, "nonneg", "p.u.")
    v_bmax = c.param("v_bmax", "Rectifier voltage upper limit VBMAX (p.u.).", 14, unit="p.u.")
    k_c = c.param("k_c", "Rectifier loading factor KC (p.u.).", 15, "nonneg", "p.u.")
    x_l = c.param("x_l", "Potential source reactance XL (p.u.).", 16, "nonneg", "p.u.")
    v_gmax = c.param("v_gmax", "Inner loop feedback upper limit VGMAX (p.u.).", 17, unit="p.u.")
    theta_p = c.param("theta_p", "Potential circuit phase angle THETAP (degrees).", 18, unit="deg")
    t_m = c.param("t_m", "Inner loop time constant TM (s).", 19, "nonneg", "s")
    v_mmax = c.param("v_mmax", "Inner loop output upper limit VMMAX (p.u.).", 20, unit="p.u.")
    v_mmin = c.param("v_mmin", "Inner loop output lower limit VMMIN (p.u.).", 21, unit="p.u.")
    v_t = c.signal("v_t")
    v_s = c.signal("v_s")
    v_ref = c.setpoint()
    v_c = blocks.lag(c, "v_c", v_t, 1.0, t_r, "Sensed terminal voltage V_C.")
    v_e = _source_voltage(c, k_p, k_i, x_l, theta_p)
    v_b = _rectifier(c, v_e, k_c, v_bmax)
    e_fd = c.alg("e_fd", "Field voltage E_fd = V_B V_M.")
    v_g = blocks.clip(
        c,
        "v_g",
        k_g * e_fd,
        -NO_LIMIT,
        v_gmax,
        "Inner loop feedback V_G = KG E_fd, limited to VGMAX.",
        lo_doc="none (-9999)",
        hi_doc="v_gmax",
    )
    v_i = blocks.define(c, "v_i", v_ref - v_c + v_s, "Voltage error V_ref - V_C + V_S.")
    v_il = blocks.clip(
        c, "v_il", v_i, v_imin, v_imax, "Limited voltage error.", lo_doc="v_imin", hi_doc="v_imax"
    )
    v_hg = blocks.hv_gate(c, "v_hg", -NO_LIMIT, v_il, "HV gate with the UEL input.")
    v_ll = blocks.lead_lag(c, "v_ll", v_hg, t_c, t_b, doc="State of the lead-lag (TC, TB).")
    v_r = blocks.lag_anti_windup(
        c,
        "v_r",
        v_ll,
        k_a,
        t_a,
        v_rmin,
        v_rmax,
        "Voltage regulator output V_R.",
        lo_doc="v_rmin",
        hi_doc="v_rmax",
    )
    v_rs = blocks.define(c, "v_rs", v_r - v_g, "Inner loop error V_R - V_G.")
    v_m = blocks.lag_anti_windup(
        c,
        "v_m",
        v_rs,
        k_m,
        t_m,
        v_mmin,
        v_mmax,
        "Inner loop output V_M.",
        lo_doc="v_mmin",
        hi_doc="v_mmax",
    )
    c.algeq(e_fd, v_b * v_m - e_fd, c.out0)
    c.set_output(e_fd)
    # ANDES's closed form: V_M0 = E_fd0 / V_B, V_RS0 = V_M0 / KM, V_R0 = V_RS0 + V_G0,
    # v_ref = V_t + V_R0 / KA.
    c.var("v_rs").init = c.out0 / (v_b * k_m)
    c.var("v_i").init = (v_rs + v_g) / k_a
    c.setpoint_init = v_t + v_i
    c.notes += [
        "V_E from the machine-frame v_d, v_q, i_d, i_q with the complex K_P e^{j THETAP} "
        "(THETAP in degrees), as ANDES.",
        "F_EX is C0 (up to PSS/E's rounded constants) with kinks at I_N = 0, 0.433, 0.75, "
        "1: no event. One-sided limits (VBMAX, VGMAX: ANDES no_lower) are clips with "
        "ANDES's placeholder lower bound -9999.",
        "No UEL model: the HV gate sees ANDES's constant UEL (-9999), the identity for "
        "VIMIN > -9999.",
        "TA = 0 (IEEE 14 data) makes V_R algebraic, its non-windup limits then clamp it; "
        "TM = 0 likewise for V_M; TB = 0 bypasses the lead-lag (ANDES zero_out).",
    ]
    return c


def esst4b() -> Component:
    """PSS/E ESST4B (IEEE ST4B), potential/compound-source controlled-rectifier exciter
    with PI regulators: transducer, outer PI KPR + KIR/s limited to [VRMIN, VRMAX], lag
    1/(1 + s TA), inner PI KPM + KIM/s on V_A - V_G limited to [VMMIN, VMMAX], E_fd = V_B
    V_M with V_B = min(V_E F_EX(I_N), VBMAX), feedback V_G = KG E_fd. DYR record: TR KPR
    KIR VRMAX VRMIN TA KPM KIM VMMAX VMMIN KG KP KI VBMAX KC XL THETAP."""
    c = Component(
        "esst4b",
        "exciter",
        ["ESST4B"],
        "ESST4B static exciter (PSS/E): outer and inner PI regulators, compound source V_E "
        "and rectifier regulation F_EX.",
    )
    t_r = c.param("t_r", "Voltage transducer time constant TR (s).", 1, "nonneg", "s")
    k_pr = c.param("k_pr", "Outer regulator proportional gain KPR (p.u.).", 2, unit="p.u.")
    k_ir = c.param("k_ir", "Outer regulator integral gain KIR (p.u./s).", 3, unit="1/s")
    v_rmax = c.param("v_rmax", "Outer regulator upper limit VRMAX (p.u.).", 4, unit="p.u.")
    v_rmin = c.param("v_rmin", "Outer regulator lower limit VRMIN (p.u.).", 5, unit="p.u.")
    t_a = c.param("t_a", "Thyristor bridge time constant TA (s).", 6, "nonneg", "s")
    k_pm = c.param("k_pm", "Inner regulator proportional gain KPM (p.u.).", 7, unit="p.u.")
    k_im = c.param("k_im", "Inner regulator integral gain KIM (p.u./s).", 8, unit="1/s")
    v_mmax = c.param("v_mmax", "Inner regulator upper limit VMMAX (p.u.).", 9, unit="p.u.")
    v_mmin = c.param("v_mmin", "Inner regulator lower limit VMMIN (p.u.).", 10, unit="p.u.")
    k_g = c.param("k_g", "Inner loop feedback gain KG (p.u.).", 11, unit="p.u.")
    k_p = c.param("k_p", "Potential circuit gain KP (p.u.).", 12, "positive", "p.u.")
    k_i = c.param("k_i", "Compound circuit (current) gain KI (p.u.).", 13, "nonneg", "p.u.")
    v_bmax = c.param("v_bmax", "Rectifier voltage upper limit VBMAX (p.u.).", 14, unit="p.u.")
    k_c = c.param("k_c", "Rectifier loading factor KC (p.u.).", 15, "nonneg", "p.u.")
    x_l = c.param("x_l", "Potential source reactance XL (p.u.).", 16, "nonneg", "p.u.")
    theta_p = c.param("theta_p", "Potential circuit phase angle THETAP (degrees).", 17, unit="deg")
    v_gmax = c.param(
        "v_gmax",
        "Inner loop feedback upper limit VGMAX (p.u.; not in the PSS/E record, ANDES "
        "default 20).",
        None,
        unit="p.u.",
        default=20.0,
    )
    k_sr = c.param(
        "k_sr",
        "Tracking gain of the outer PI's anti-windup (not in the record; ANDES config ksr).",
        None,
        "positive",
        default=2.0,
    )
    k_sm = c.param(
        "k_sm",
        "Tracking gain of the inner PI's anti-windup (not in the record; ANDES config ksm).",
        None,
        "positive",
        default=2.0,
    )
    v_t = c.signal("v_t")
    v_s = c.signal("v_s")
    v_ref = c.setpoint()
    v_c = blocks.lag(c, "v_c", v_t, 1.0, t_r, "Sensed terminal voltage V_C.")
    v_e = _source_voltage(c, k_p, k_i, x_l, theta_p)
    v_b = _rectifier(c, v_e, k_c, v_bmax)
    e_fd = c.alg("e_fd", "Field voltage E_fd = V_B V_M.")
    v_g = blocks.clip(
        c,
        "v_g",
        k_g * e_fd,
        -NO_LIMIT,
        v_gmax,
        "Inner loop feedback V_G = KG E_fd, limited to VGMAX.",
        lo_doc="none (-9999)",
        hi_doc="v_gmax",
    )
    v_i = blocks.define(c, "v_i", v_ref - v_c + v_s, "Voltage error V_ref - V_C + V_S.")
    v_r = blocks.pi_track_anti_windup(
        c,
        "pi_r",
        v_i,
        k_pr,
        k_ir,
        k_sr,
        v_rmin,
        v_rmax,
        v_g,
        "Integrator of the outer PI; its limited output pi_r_y is V_R.",
        lo_doc="v_rmin",
        hi_doc="v_rmax",
    )
    v_a = blocks.lag(c, "v_a", v_r, 1.0, t_a, "Bridge output V_A.")
    v_m = blocks.pi_track_anti_windup(
        c,
        "pi_m",
        v_a - v_g,
        k_pm,
        k_im,
        k_sm,
        v_mmin,
        v_mmax,
        c.out0 / v_b,
        "Integrator of the inner PI; its limited output pi_m_y is V_M.",
        lo_doc="v_mmin",
        hi_doc="v_mmax",
    )
    c.algeq(e_fd, v_b * v_m - e_fd, c.out0)
    c.set_output(e_fd)
    # ANDES's closed form: v_ref = V_t (zero error at rest), outer integrator V_G0,
    # inner integrator E_fd0 / V_B0.
    c.var("v_i").init = SX(0.0)
    c.setpoint_init = v_t
    c.notes += [
        "Both PI limits are ANDES's PITrackAW: a windup clip on K_P u + x with tracking "
        "feedback K_s (K_P u + x - y) into the integrator (K_s = 2, ANDES's config), "
        "where PSS/E has non-windup PI limits.",
        "No LV gate with OEL (ANDES leaves it out).",
        "ANDES's VGMAX limit on V_G = KG E_fd (default 20, not in the PSS/E record; PSS/E "
        "has no VG limit).",
        "KIR = 0 or KIM = 0 makes that PI proportional (PSS/E and ANDES accept it): its "
        "integrator state is a constant (dx/dt = 0) that the rest equation 0 = u - K_s "
        "(K_P u + x - y) sets, ANDES's closed form (the PI's input zero at rest, so v_ref = "
        "V_t with KIR = 0, and the state the PI's output at rest).",
        "F_EX and V_E as in ESST3A. One-sided limits (VBMAX, VGMAX) are clips with "
        "ANDES's placeholder lower bound -9999.",
    ]
    return c


def declarations() -> list[tuple[Component, dict[str, tuple[float, float]]]]:
    lims = {
        "v_imin": (-0.5, -0.1),
        "v_rmin": (-2.0, -0.5),
        "v_mmin": (-1.0, 0.0),
        "v_amin": (-2.0, -0.5),
        "v_rmax": (2.0, 8.0),
        "v_amax": (2.0, 8.0),
        "v_bmax": (4.0, 8.0),
        "v_gmax": (2.0, 5.0),
        "k_a": (10.0, 200.0),
        "k_c": (0.0, 0.2),
        "theta_p": (0.0, 10.0),
        "v_s": (-0.1, 0.1),
        "xad_ifd": (1.0, 3.0),
        "out0": (1.0, 3.0),
        "uel_code": (1.0, 3.0),
        "vos_code": (1.0, 2.0),
    }
    return [(exst1(), lims), (esst1a(), lims), (esst3a(), lims), (esst4b(), lims)]
