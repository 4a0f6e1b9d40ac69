"""The multimachine closed loop built symbolically from modelgen's declarations, and
linearized with CasADi: an independent check of the runtime's hand-assembled plant
(``runtime/src/plant.rs``) and its linearization (``dfl eig``).

``dfl eig ... --export-loop FILE.json`` writes everything the closed loop at one
equilibrium depends on (``runtime/src/eig/export.rs``: the stage's reduced network,
the machine data, the controller parameters, the laws' angle reference, the
equilibrium unknowns with their names) and what ``dfl eig`` found there (every
eigenvalue). From that data alone :func:`build` assembles the DAE ``M y' = F(y)`` from

- the machine models of :mod:`models` (their ``dx``, outputs ``y`` and network source
  ``source``; parameters taken from the machine data by name),
- the network pair currents of :func:`network.pair` summed over the reduced network's
  nodes (the machines, then the infinite bus),
- the laws of :mod:`laws` (existing, alternative, proposed) and :mod:`synthesis`
  (exact): their ``field_voltage`` kernels ``E_f = num / den``, with the inner
  reference's offset ``y_offset`` added to ``num`` and the guarded ``1 / den``,

with the unknowns the runtime solves for: the machine states, each law's ``E_f`` (its
implicit equation: the law reads the current rates), the current rates ``j = dI/dt`` as
unknowns whose equations are the total time derivative of the network currents along
the dynamics (CasADi's ``jacobian`` of the currents times the state derivatives and the
rate of the algebraic source), and the algebraic network source of a model whose
source is an output (the two-axis ``psi = E'_d + (x'_q - x'_d) I_q``). The laws
measure angles and speeds from the centre of inertia (``Delta delta_i = (delta_i -
delta_COI) - (delta_0,i - delta_0,COI)``, ``Delta omega_i = omega_i - omega_COI``) or in
the network frame, as the export says (docs/case.md, "Angle reference of the laws").

:func:`linearize` checks that the exported point is an equilibrium of this DAE, takes
``dF/dy`` by CasADi's automatic differentiation there, eliminates the algebraic
unknowns (the Schur complement ``A = F_x - F_z G_z^{-1} G_x`` of the differential rows
``F`` and the algebraic rows ``G``) and returns the eigenvalues (numpy). Nothing of the runtime's Jacobian, nor the
generated Rust, enters.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from . import laws, models, network, synthesis
from .ir import Kernel
from .symbols import SX

# The runtime's model names (``dfl --plant``) and modelgen's declarations.
MODELS: dict[str, Callable[[], models.Machine]] = {
    "classical": models.classical,
    "one-axis": models.flux_decay,
    "two-axis": models.two_axis,
    "genrou": models.genrou,
    "gensal": models.gensal,
}

# The model each synthesized (exact) law is derived from, by runtime model name.
EXACT_KIND = {
    "one-axis": "flux_decay",
    "two-axis": "two_axis",
    "genrou": "genrou",
    "gensal": "gensal",
}


# Eigenvalues within this fraction of the spectral radius of 0 are the common rotation
# (as the runtime's ``eig::ZERO_EIGENVALUE``).
ZERO_EIGENVALUE = 1e-6


class ClosedLoopError(ValueError):
    """The export cannot be rebuilt (an unknown the declarations do not produce, a
    point that is not an equilibrium, ...)."""


@dataclass
class ClosedLoop:
    """The symbolic DAE ``M y' = F(y)`` of an export: ``y`` the unknowns (in the export's
    order, names ``names``), the first ``n_diff`` differential."""

    data: dict[str, Any]
    y: SX
    f: SX
    names: list[str]
    n_diff: int
    y0: np.ndarray


@dataclass
class Linearization:
    residual: float  # largest |F(y0)|
    a: np.ndarray  # state matrix after eliminating the algebraic unknowns
    eigenvalues: np.ndarray


def load(path: str | Path) -> dict[str, Any]:
    with open(path) as fh:
        data: dict[str, Any] = json.load(fh)
    if data.get("format") != "dfl closed loop" or data.get("version") != 1:
        raise ClosedLoopError(f"{path}: not a closed-loop export (format/version)")
    return data


def _law_kernel(law: str, model: str) -> Kernel:
    """The ``field_voltage`` kernel (inputs ``x``, ``meas``, ``k``, ``p``; output
    ``[num, den]``) of ``law`` on runtime model ``model``, from the declarations."""
    if law == "exact":
        kind = EXACT_KIND.get(model)
        if kind is None:
            raise ClosedLoopError(f"no exact law is synthesized for model {model}")
        syn = next(s for s in synthesis.cached() if s.kind == kind)
        group = synthesis.law_group(syn)
    else:
        seed = {lw.name: lw for lw in laws.cached()[0]}
        if law not in seed:
            raise ClosedLoopError(f"unknown law {law}")
        group = laws.law_kernel(seed[law])
    return next(k for k in group.kernels if k.name == "field_voltage")


def _guarded_inverse(den: SX, eps: float) -> SX:
    """The runtime's guarded ``1 / den`` (``I_Q_GUARD``): exact outside ``|den| < eps``,
    the odd cubic ``den (2 - den^2/eps^2) / eps^2`` inside."""
    e2 = eps * eps
    return ca.if_else(ca.fabs(den) >= eps, 1 / den, den * (2 - den * den / e2) / e2)


def _value(data: dict[str, Any], name: str) -> float:
    v = data.get(name)
    return math.nan if v is None else float(v)


def build(data: dict[str, Any]) -> ClosedLoop:
    """The closed-loop DAE of an export (see the module documentation)."""
    names: list[str] = list(data["unknowns"]["names"])
    n_diff = int(data["unknowns"]["n_diff"])
    y0 = np.array(data["unknowns"]["y"], dtype=float)
    if len(y0) != len(names):
        raise ClosedLoopError("unknowns: y and names differ in length")
    index = {nm: k for k, nm in enumerate(names)}
    if len(index) != len(names):
        raise ClosedLoopError("unknowns: names repeat")
    y = SX.sym("y", len(names))
    rows: dict[int, SX] = {}

    def unknown(name: str) -> SX:
        if name not in index:
            raise ClosedLoopError(f"unknowns: the declarations need {name}, not exported")
        return y[index[name]]

    def row(name: str, expr: SX) -> None:
        k = index.get(name)
        if k is None:
            raise ClosedLoopError(f"unknowns: the declarations need {name}, not exported")
        if k in rows:
            raise ClosedLoopError(f"unknown {name}: two equations")
        rows[k] = expr

    law = data["law"]
    machines = data["machines"]
    n = len(machines)
    g = np.array(data["network"]["g"], dtype=float)
    b = np.array(data["network"]["b"], dtype=float)
    if g.shape != (n + 1, n + 1) or b.shape != (n + 1, n + 1):
        raise ClosedLoopError(f"network: g and b must be {n + 1}x{n + 1}")
    v_inf, a_inf = (float(v) for v in data["network"]["infinite_bus"])
    guard = float(data["i_q_guard"])

    decl = [MODELS[m["model"]]() for m in machines]
    sfx = [f"_{i + 1}" for i in range(n)]
    # Per machine: states, parameters, network source (algebraic unknown for an output).
    xs: list[SX] = []
    ps: list[ca.DM] = []
    srcs: list[list[SX]] = []
    for i, (m, md) in enumerate(zip(decl, machines, strict=True)):
        xs.append(ca.vertcat(*[unknown(s + sfx[i]) for s in m.x.names]))
        ps.append(ca.DM([_value(md["data"], p) for p in m.p.names]))
        src = []
        for c, slot in enumerate(m.source):
            if slot == "0":
                src.append(SX(0))
                continue
            kind, what = slot.split(".", 1)
            if kind == "x":
                src.append(xs[i][m.x.names.index(what)])
            elif kind == "p":
                src.append(SX(_value(md["data"], what)))
            elif kind == "s":  # an output affine in the states alone
                if ca.depends_on(m.ex(what), m.net.sx):
                    raise ClosedLoopError(f"{m.kind}: source {slot} reads the currents")
                f_out = ca.Function("s", [m.x.sx, m.p.sx], [m.ex(what)])
                src.append(f_out(xs[i], ps[i]))
            elif kind == "y":  # an output of states and currents: the psi unknown
                src.append(unknown("psi" + sfx[i]))
            else:
                raise ClosedLoopError(f"{m.kind}: source slot {c} {slot!r}")
        srcs.append(src)
    deltas = [xs[i][decl[i].x.names.index("delta")] for i in range(n)]
    omegas = [xs[i][decl[i].x.names.index("omega_dev")] for i in range(n)]

    # Network currents: pair contributions of every node j to machine i.
    pr = network.pair()
    pair = ca.Function("pair", [pr.src.sx, pr.angle.sx, pr.y.sx], [ca.vertcat(*pr.i)])
    nodes = [(ca.vertcat(*srcs[j]), deltas[j]) for j in range(n)]
    nodes.append((ca.vertcat(SX(v_inf), SX(0)), SX(a_inf)))
    cur: list[SX] = []
    for i in range(n):
        acc = SX.zeros(2)
        for j, (sj, dj) in enumerate(nodes):
            if g[i, j] == 0.0 and b[i, j] == 0.0:
                continue
            acc += pair(sj, ca.vertcat(deltas[i], dj), ca.DM([g[i, j], b[i, j]]))
        cur.append(acc)

    # Field voltages: the law's unknown, or the fixed value without a law.
    has_law = law != "none"
    e_f = [
        unknown("e_f" + sfx[i]) if has_law else SX(machines[i]["controller"]["e_f_fixed"])
        for i in range(n)
    ]
    dx: list[SX] = []
    outs: list[SX] = []
    for i, m in enumerate(decl):
        u = [m.u.sx] if m.u is not None else []
        f_rhs = ca.Function("rhs", [m.x.sx, *u, m.net.sx, m.p.sx], [ca.vertcat(*m.dx)])
        f_out = ca.Function("out", [m.x.sx, m.net.sx, m.p.sx], [ca.vertcat(*m.y)])
        ue = [e_f[i]] if m.u is not None else []
        dx.append(f_rhs(xs[i], *ue, cur[i], ps[i]))
        outs.append(f_out(xs[i], cur[i], ps[i]))
        for c, s in enumerate(m.x.names):
            row(s + sfx[i], dx[i][c])

    # Law kernels (per model) and whether the law reads the current rates.
    kernels: dict[str, Kernel] = {}
    measures_rates = False
    if has_law:
        for md in machines:
            if md["model"] not in kernels:
                kernels[md["model"]] = _law_kernel(law, md["model"])
        for kern in kernels.values():
            meas = next(v for v in kern.inputs if v.name == "meas")
            e = kern.outputs[0].expr
            measures_rates |= any(
                ca.depends_on(e, meas[r]) for r in ("j_d", "j_q") if r in meas.names
            )

    # Algebraic sources and the current rates j = dI/dt along the dynamics.
    # psi_out[i]: the source output, and its partial derivatives in the states and the
    # currents (for its rate along the dynamics).
    psi_out: dict[int, tuple[SX, SX, SX]] = {}
    for i, m in enumerate(decl):
        for slot in m.source:
            if slot.startswith("y."):
                out = m.ex(slot[2:])
                f_src = ca.Function(
                    "src",
                    [m.x.sx, m.net.sx, m.p.sx],
                    [out, ca.jacobian(out, m.x.sx), ca.jacobian(out, m.net.sx)],
                )
                got = f_src(xs[i], cur[i], ps[i])
                psi_out[i] = (got[0], got[1], got[2])
                row("psi" + sfx[i], unknown("psi" + sfx[i]) - psi_out[i][0])
    # Without a law that reads them the rates are not computed (the kernel's j inputs
    # do not enter its value).
    rates: list[SX] = [SX.zeros(2) for _ in range(n)]
    if measures_rates:
        rates = []
        implicit = bool(psi_out)
        j_unk = (
            [ca.vertcat(unknown("j_d" + sfx[i]), unknown("j_q" + sfx[i])) for i in range(n)]
            if implicit
            else []
        )
        # d/dt of each unknown the currents read: a state's derivative, or psi's
        # (its output's total derivative, with the currents' rates j).
        ydot = SX.zeros(len(names))
        for i, m in enumerate(decl):
            for c, s in enumerate(m.x.names):
                ydot[index[s + sfx[i]]] = dx[i][c]
        for i, (_, d_x, d_net) in psi_out.items():
            ydot[index["psi" + sfx[i]]] = ca.mtimes(d_x, dx[i]) + ca.mtimes(d_net, j_unk[i])
        for i in range(n):
            jac = ca.jacobian(cur[i], y)
            rate = ca.mtimes(jac, ydot)
            if implicit:
                row("j_d" + sfx[i], j_unk[i][0] - rate[0])
                row("j_q" + sfx[i], j_unk[i][1] - rate[1])
                rates.append(j_unk[i])
            else:
                rates.append(rate)
    cur_dep = ca.vertcat(*cur)
    for k, nm in enumerate(names):
        if nm.startswith(("e_f_", "j_d_", "j_q_")) and ca.depends_on(cur_dep, y[k]):
            raise ClosedLoopError(f"the network currents read {nm}")

    # The laws' frame: centre of inertia or network.
    ref = data["law_reference"]
    if ref["frame"] == "coi":
        w = [float(v) for v in ref["weights"]]
        d0 = [float(md["controller"]["delta_0"]) for md in machines]
        frame_d = sum((w[i] * (deltas[i] - d0[i]) for i in range(n)), SX(0))
        frame_o = sum((w[i] * omegas[i] for i in range(n)), SX(0))
    elif ref["frame"] == "network":
        frame_d, frame_o = SX(0), SX(0)
    else:
        raise ClosedLoopError(f"law_reference: frame {ref['frame']!r}")

    if has_law:
        for i, (m, md) in enumerate(zip(decl, machines, strict=True)):
            ctl = md["controller"]
            name = "e_f" + sfx[i]
            if not ctl["law"]:
                row(name, e_f[i] - float(ctl["e_f_fixed"]))
                continue
            mode = md["limiter"]
            if mode == "max":
                row(name, e_f[i] - float(ctl["e_f_max"]))
                continue
            if mode == "min":
                row(name, e_f[i] - float(ctl["e_f_min"]))
                continue
            kern = kernels[md["model"]]
            args = []
            for vec in kern.inputs:
                vals: list[SX] = []
                for comp in vec.names:
                    if vec.name == "x":
                        sv = xs[i][m.x.names.index(comp)]
                        if comp == "delta":
                            sv = sv - frame_d
                        elif comp == "omega_dev":
                            sv = sv - frame_o
                        vals.append(sv)
                    elif vec.name == "meas":
                        if comp in ("i_d", "i_q"):
                            vals.append(cur[i][("i_d", "i_q").index(comp)])
                        elif comp in ("j_d", "j_q"):
                            vals.append(rates[i][("j_d", "j_q").index(comp)])
                        else:
                            vals.append(outs[i][m.y_names.index(comp)])
                    elif vec.name == "k":
                        gains = dict(zip(("k_delta", "k_omega", "k_p"), ctl["k"], strict=True))
                        gains["delta_0"] = ctl["delta_0"]
                        vals.append(SX(float(gains[comp])))
                    elif vec.name == "p":
                        vals.append(SX(_value(md["data"], comp)))
                    else:
                        raise ClosedLoopError(f"law {law}: input {vec.name}")
                args.append(ca.vertcat(*vals))
            f_law = ca.Function("law", [v.sx for v in kern.inputs], [kern.outputs[0].expr])
            nd = f_law(*args)
            u_law = (nd[0] + float(ctl["y_offset"])) * _guarded_inverse(nd[1], guard)
            row(name, e_f[i] - u_law)

    missing = [names[k] for k in range(len(names)) if k not in rows]
    if missing:
        raise ClosedLoopError(f"unknowns without an equation: {', '.join(missing)}")
    f = ca.vertcat(*[rows[k] for k in range(len(names))])
    return ClosedLoop(data, y, f, names, n_diff, y0)


def linearize(cl: ClosedLoop, residual_tol: float = 1e-9) -> Linearization:
    """``dF/dy`` at the export's point by AD, the algebraic unknowns eliminated, the
    eigenvalues; fails when the point is not an equilibrium (largest ``|F|`` above
    ``residual_tol``)."""
    fun = ca.Function("F", [cl.y], [cl.f, ca.jacobian(cl.f, cl.y)])
    fv, jv = fun(cl.y0)
    fv = np.array(fv.full()).ravel()
    jac = np.array(jv.full())
    res = float(np.max(np.abs(fv))) if fv.size else 0.0
    if not res <= residual_tol:
        k = int(np.argmax(np.abs(fv)))
        raise ClosedLoopError(
            f"the exported point is not an equilibrium: |F| = {res:.3e} in the equation of {cl.names[k]}"
        )
    nd = cl.n_diff
    fx, fz = jac[:nd, :nd], jac[:nd, nd:]
    gx, gz = jac[nd:, :nd], jac[nd:, nd:]
    a = fx - fz @ np.linalg.solve(gz, gx) if gz.size else fx
    return Linearization(res, a, np.linalg.eigvals(a))


def exported_eigenvalues(data: dict[str, Any]) -> np.ndarray:
    return np.array([complex(e["re"], e["im"]) for e in data["eigenvalues"]])


def largest_mismatch(ours: np.ndarray, theirs: np.ndarray, zero: float | None = None) -> float:
    """The two spectra paired one to one (each eigenvalue to one of the other set, the
    sum of the distances smallest), the largest distance of a pair relative to the
    larger spectral radius (at least 1); infinite for sets of different size. With
    ``zero``, pairs whose exported eigenvalue is within ``zero`` times the radius of 0
    (the common rotation without an infinite bus, a double zero eigenvalue that either
    eigensolver finds only to about the square root of the machine precision) are left
    out."""
    from scipy.optimize import linear_sum_assignment  # type: ignore[import-untyped]

    if len(ours) != len(theirs):
        return math.inf
    if len(ours) == 0:
        return 0.0
    radius = max(float(np.max(np.abs(ours))), float(np.max(np.abs(theirs))), 1.0)
    d = np.abs(ours[:, None] - theirs[None, :])
    r, c = linear_sum_assignment(d)
    dist = d[r, c]
    if zero is not None:
        dist = dist[np.abs(theirs[c]) > zero * radius]
    return float(dist.max(initial=0.0)) / radius


def main(argv: list[str] | None = None) -> int:
    """``python -m dfl_modelgen.closed_loop FILE.json...``: per export, the residual at
    its point, the agreement of the symbolic spectrum with dfl's and the rightmost
    eigenvalue other than the common rotation."""
    import sys

    paths = sys.argv[1:] if argv is None else argv
    if not paths:
        print("usage: python -m dfl_modelgen.closed_loop FILE.json...", file=sys.stderr)
        return 2
    for p in paths:
        data = load(p)
        lin = linearize(build(data))
        ev = exported_eigenvalues(data)
        radius = float(np.max(np.abs(ev))) if ev.size else 0.0
        nonzero = [e for e in lin.eigenvalues if abs(e) > ZERO_EIGENVALUE * max(radius, 1.0)]
        right = max(nonzero, key=lambda e: (e.real, e.imag)) if nonzero else complex("nan")
        print(
            f"{Path(p).name}: law {data['law']}, {data['plant']} plant, {len(ev)} states; "
            f"|F(y)| = {lin.residual:.1e}; eigenvalues against dfl eig's, relative to the "
            f"spectral radius {radius:.4f}: all {largest_mismatch(lin.eigenvalues, ev):.1e}, "
            f"without the common rotation "
            f"{largest_mismatch(lin.eigenvalues, ev, ZERO_EIGENVALUE):.1e}; rightmost "
            f"{right.real:+.4f}{right.imag:+.4f}i"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
