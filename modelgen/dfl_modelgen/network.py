"""Reduced network between internal nodes: pair currents and their time derivatives.

The pair contribution is derived from complex arithmetic (docs/physics.md):
network-frame source ``E_j = (e_q,j - j e_d,j) e^{j delta_j}`` (from
``X_d + j X_q = j X e^{-j delta}``), current ``I_i = sum_j Y_ij E_j`` with
``Y_ij = G_ij + j B_ij``, machine frame ``I_d + j I_q = j I_i e^{-j delta_i}``.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass

import casadi as ca

from .symbols import SX, Vec

Cx = tuple[SX, SX]


def cmul(a: Cx, b: Cx) -> Cx:
    return (a[0] * b[0] - a[1] * b[1], a[0] * b[1] + a[1] * b[0])


def cexp_j(theta: SX) -> Cx:
    return (ca.cos(theta), ca.sin(theta))


def cexp_mj(theta: SX) -> Cx:
    """e^{-j theta}."""
    return (ca.cos(theta), -ca.sin(theta))


J: Cx = (SX(0), SX(1))


def pair_current_literal(e_q: SX, e_d: SX, delta_i: SX, delta_j: SX, g: SX, b: SX) -> tuple[SX, SX]:
    """(I_d, I_q) contribution of source j to machine i, step by step as in the notes."""
    src = cmul((e_q, -e_d), cexp_j(delta_j))  # network frame E_j
    cur = cmul((g, b), src)  # Y_ij E_j
    mach = cmul(J, cmul(cur, cexp_j(-delta_i)))  # j I e^{-j delta_i}
    return mach[0], mach[1]


def pair_current_expr(e_q: SX, e_d: SX, delta_i: SX, delta_j: SX, g: SX, b: SX) -> tuple[SX, SX]:
    """Same product, reordered (complex multiplication commutes) so that only
    ``e^{-j delta_ij}`` appears: ``I_d + j I_q = j Y_ij (e_q - j e_d) e^{-j delta_ij}``.
    Equality with :func:`pair_current_literal` is checked in the report and tests."""
    mach = cmul(cmul(J, (g, b)), cmul((e_q, -e_d), cexp_mj(delta_i - delta_j)))
    return ca.simplify(mach[0]), ca.simplify(mach[1])


def pair_current_trig_expr(e_q: SX, e_d: SX, s: SX, c: SX, g: SX, b: SX) -> tuple[SX, SX]:
    """:func:`pair_current_expr` with ``sin(delta_ij), cos(delta_ij)`` as inputs, so a
    caller computes them once per pair for the value, the rate and their derivatives."""
    mach = cmul(cmul(J, (g, b)), cmul((e_q, -e_d), (c, -s)))
    return ca.simplify(mach[0]), ca.simplify(mach[1])


@dataclass
class PairTrig:
    src: Vec
    trig: Vec
    y: Vec
    src_rate: Vec
    angle_rate: Vec
    i: list[SX]
    j: list[SX]


def pair_trig() -> PairTrig:
    """The pair kernels in terms of ``trig = [sin delta_ij, cos delta_ij]``; the angle
    derivative is ``d/d delta_i = c d/ds - s d/dc = -d/d delta_j``."""
    src = Vec.of(
        "src", "Source EMF of node j behind x'_d, in its own d-q frame.", ["e_q_j", "e_d_j"]
    )
    trig = Vec.of(
        "trig",
        "sin and cos of delta_ij = delta_i - delta_j.",
        ["sin_delta_ij", "cos_delta_ij"],
    )
    y = Vec.of("y", "Reduced admittance Y_ij = G_ij + j B_ij.", ["g_ij", "b_ij"])
    src_rate = Vec.of("src_rate", "Time derivatives of the source EMF.", ["e_q_dot_j", "e_d_dot_j"])
    angle_rate = Vec.of(
        "angle_rate", "Angle rates = speed deviations (rad/s).", ["omega_dev_i", "omega_dev_j"]
    )
    s, c = trig["sin_delta_ij"], trig["cos_delta_ij"]
    i_d, i_q = pair_current_trig_expr(src["e_q_j"], src["e_d_j"], s, c, y["g_ij"], y["b_ij"])
    i = ca.vertcat(i_d, i_q)
    d_i_d_delta_ij = ca.jacobian(i, s) * c - ca.jacobian(i, c) * s
    jv = ca.mtimes(ca.jacobian(i, src.sx), src_rate.sx) + d_i_d_delta_ij * (
        angle_rate["omega_dev_i"] - angle_rate["omega_dev_j"]
    )
    return PairTrig(src, trig, y, src_rate, angle_rate, [i_d, i_q], [jv[0], jv[1]])


@dataclass
class Phasor:
    src: Vec
    trig_j: Vec
    e: list[SX]
    i_net: Vec
    trig_i: Vec
    i: list[SX]


def phasor() -> Phasor:
    """The pair product split at the network frame, for callers that sum over sources
    with a matrix-vector product: ``E_j = (e_q,j - j e_d,j) e^{j delta_j}`` per source,
    ``I_i = sum_j Y_ij E_j`` (linear algebra, the caller's), and the machine frame
    ``I_d + j I_q = j I_i e^{-j delta_i}`` per machine (the steps of
    :func:`pair_current_literal`; their composition equals the pair kernels, checked in
    the tests)."""
    src = Vec.of(
        "src", "Source EMF of node j behind x'_d, in its own d-q frame.", ["e_q_j", "e_d_j"]
    )
    trig_j = Vec.of(
        "trig_j", "sin and cos of the node's angle delta_j.", ["sin_delta_j", "cos_delta_j"]
    )
    e = cmul((src["e_q_j"], -src["e_d_j"]), (trig_j["cos_delta_j"], trig_j["sin_delta_j"]))
    i_net = Vec.of(
        "i_net",
        "Network-frame current I_i = sum_j Y_ij E_j injected by the sources into node i.",
        ["i_re", "i_im"],
    )
    trig_i = Vec.of(
        "trig_i", "sin and cos of machine i's angle delta_i.", ["sin_delta_i", "cos_delta_i"]
    )
    mach = cmul(
        J,
        cmul((i_net["i_re"], i_net["i_im"]), (trig_i["cos_delta_i"], -trig_i["sin_delta_i"])),
    )
    return Phasor(
        src,
        trig_j,
        [ca.simplify(e[0]), ca.simplify(e[1])],
        i_net,
        trig_i,
        [ca.simplify(mach[0]), ca.simplify(mach[1])],
    )


@dataclass
class Pair:
    src: Vec
    angle: Vec
    y: Vec
    src_rate: Vec
    angle_rate: Vec
    i: list[SX]
    j: list[SX]


def pair() -> Pair:
    src = Vec.of(
        "src", "Source EMF of node j behind x'_d, in its own d-q frame.", ["e_q_j", "e_d_j"]
    )
    angle = Vec.of(
        "angle", "Rotor (q-axis) angles of machine i and node j.", ["delta_i", "delta_j"]
    )
    y = Vec.of("y", "Reduced admittance Y_ij = G_ij + j B_ij.", ["g_ij", "b_ij"])
    src_rate = Vec.of("src_rate", "Time derivatives of the source EMF.", ["e_q_dot_j", "e_d_dot_j"])
    angle_rate = Vec.of(
        "angle_rate", "Angle rates = speed deviations (rad/s).", ["omega_dev_i", "omega_dev_j"]
    )
    i_d, i_q = pair_current_expr(
        src["e_q_j"], src["e_d_j"], angle["delta_i"], angle["delta_j"], y["g_ij"], y["b_ij"]
    )
    i = ca.vertcat(i_d, i_q)
    # time derivative along the dynamics (chain rule)
    jv = ca.mtimes(ca.jacobian(i, src.sx), src_rate.sx) + ca.mtimes(
        ca.jacobian(i, angle.sx), angle_rate.sx
    )
    return Pair(src, angle, y, src_rate, angle_rate, [i_d, i_q], [jv[0], jv[1]])


def phasor_pair_max_diff(points: int, seed: int, node: int = 0, nodes: int = 4) -> float:
    """Largest difference between ``machine_frame(sum_j Y_ij source_phasor(j), delta_i)``
    and ``sum_j pair_currents(j, i)`` for node ``node`` of ``nodes`` (its own diagonal
    term included), at ``points`` random sources, angles and admittances."""
    pr, ph = pair(), phasor()
    fpair = ca.Function("fp", [pr.src.sx, pr.angle.sx, pr.y.sx], [ca.vertcat(*pr.i)])
    fsrc = ca.Function("fs", [ph.src.sx, ph.trig_j.sx], [ca.vertcat(*ph.e)])
    fframe = ca.Function("ff", [ph.i_net.sx, ph.trig_i.sx], [ca.vertcat(*ph.i)])
    rng = random.Random(seed)
    mx = 0.0
    i = node
    for _ in range(points):
        srcs = [[rng.uniform(0.6, 1.4), rng.uniform(-0.5, 0.5)] for _ in range(nodes)]
        angs = [rng.uniform(-math.pi, math.pi) for _ in range(nodes)]
        ys = [[rng.uniform(-0.5, 0.5), rng.uniform(-5, 5)] for _ in range(nodes)]
        want = [0.0, 0.0]
        acc = [0.0, 0.0]
        for j in range(nodes):
            c = fpair(srcs[j], [angs[i], angs[j]], ys[j])
            want = [want[0] + float(c[0]), want[1] + float(c[1])]
            e = fsrc(srcs[j], [math.sin(angs[j]), math.cos(angs[j])])
            g, b = ys[j]
            acc[0] += g * float(e[0]) - b * float(e[1])
            acc[1] += g * float(e[1]) + b * float(e[0])
        got = fframe(acc, [math.sin(angs[i]), math.cos(angs[i])])
        mx = max(mx, abs(float(got[0]) - want[0]), abs(float(got[1]) - want[1]))
    return mx
