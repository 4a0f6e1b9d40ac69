"""Control components (exciters, governors, stabilizers) declared once, ANDES style.

A component is a small DAE attached to one machine. It reads *signals* of that machine
(terminal voltage, speed, powers, field current, ...; the vocabulary is :data:`SIGNALS`,
all on the machine's own MVA base as PSS/E defines its records), holds *states*
``x`` and *algebraic variables* ``z``, and drives one output of the machine (the field
voltage ``E_fd``, the mechanical power ``P_m``) or of another component (the stabilizer
signal ``v_s``). Its equations are written once here, against named symbols; the
generated kernels and descriptor carry them to the runtime, which lays them out in the
plant's DAE.

Equations:

- a state ``x_i`` obeys ``T_i dx_i/dt = f_i(x, z, s, p)``, with ``T_i`` an expression of
  the parameters (ANDES's ``t_const``). Where ``T_i`` evaluates to zero for a machine's
  data the runtime makes ``x_i`` algebraic, ``0 = f_i``: a lag with a zero time constant is
  a gain, as PSS/E reads such data;
- an algebraic variable ``z_j`` obeys ``0 = g_j(x, z, s, p)``.

Limits are events of the runtime's exact switching machinery (no smoothing, no clipping
inside a step). Each :class:`Limiter` names the variable it acts on and its kind:

- ``clip`` (windup limit, an algebraic output ``z = clamp(u, lo, hi)``): the declared
  residual is ``u - z``; on a limit the runtime uses ``bound - z``. Events ``u - hi``,
  ``u - lo``.
- ``anti_windup`` (non-windup limit on a state, ``lo <= x <= hi``): on a limit the state
  is held (``dx/dt = 0``); it is released when ``f`` points back inside. Events: free,
  ``x - hi`` and ``x - lo``; on a limit, ``f``.
- ``rate`` (a rate limit on a state, ``rlo <= dx/dt <= rhi``): ``dx/dt = clamp(f/T, rlo,
  rhi)``. Events ``f/T - rhi``, ``f/T - rlo``. A state may carry both a ``rate`` and an
  ``anti_windup`` limit (ANDES's ``AntiWindupRate``): the rate clamp applies first, then
  the position hold tests the clamped rate.
- ``anti_windup_moving`` (a non-windup limit whose bounds move with the signals, e.g.
  ``V_RMIN V_T <= V_R <= V_RMAX V_T``, ANDES's ``LagAntiWindup`` with ``VarService``
  bounds): it acts on an algebraic output ``z`` that follows a *held* state ``x`` while
  free (``0 = x - z``; the state's own equation reads ``z``). The output goes onto a
  bound when ``x`` is beyond it and ``f`` points outward (ANDES's test: a bound that
  falls faster than a just-released output leaves the output free above it); there
  ``z = bound`` and ``x`` is held; it is released when the state's ``f`` (read at ``z =
  bound``) points back inside, and at the release the runtime sets ``x = z``, so the
  output follows the moving bound exactly while limited and is continuous at the
  release. Events: free, ``min(x - hi, f)`` and ``max(x - lo, f)``; on a limit, ``f``. A
  held state with a zero time constant is algebraic; on a limit its row is ``x =
  bound`` as well.
- ``cutoff`` (an algebraic output switched off while a monitored quantity ``u`` is
  outside ``lo < u < hi``, ANDES's ``Limiter`` flag ``zi`` multiplying the output): inside,
  the declared residual holds; outside (``u >= hi`` or ``u <= lo``) the runtime uses
  ``-z`` (the variable is zero). Events ``u - hi``, ``u - lo``. A stabilizer's output
  cutoff by terminal voltage (PSS/E's VCU, VCL) is one.

A state whose equation vanishes identically at rest (an integrator with a zero gain, a
rest value held constant through the run) declares a *rest equation* that fixes it there
in place of ``f`` (``Component.diff(..., rest=...)``, ``Component.rest_constant``); the
rest solve uses it, the run uses ``f`` (kernel ``rest_equations``).

Initialization: the component rests with its output at the value its machine needs at
the load-flow point (``out0``: the exciter's ``E_fd``, the governor's ``P_m``; a
stabilizer rests at zero with no setpoint). Each variable has an initial guess (an
expression of the signals at rest, the parameters, ``out0`` and variables declared
before it, resolved by substitution); the runtime refines the guess by a Newton solve of
``f = 0``, ``g = 0`` and ``output = out0`` in the states, the algebraic variables and the
setpoint (``v_ref``, ``p_ref``: a signal held constant through the run), and says which
limit parameter makes the rest point impossible when a limited quantity sits outside its
limits at rest.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import casadi as ca

from .catalogue_types import Group
from .ir import Kernel, OutPort
from .symbols import SX, Vec, sym

# Signals a component can read, by name (the runtime provides each from its machine and
# the network). Powers and currents are on the machine's MVA base, voltages and E_fd in
# per unit of the machine's voltage base, speeds in per unit of synchronous speed.
SIGNALS: dict[str, str] = {
    "v_t": "Terminal voltage magnitude (p.u.).",
    "v_d": "Terminal voltage, machine d axis (p.u.).",
    "v_q": "Terminal voltage, machine q axis (p.u.).",
    "i_d": "Terminal current out of the machine, d axis (p.u., machine base).",
    "i_q": "Terminal current out of the machine, q axis (p.u., machine base).",
    "p_e": "Electrical (air-gap) power (p.u., machine base).",
    "q_e": "Reactive power at the terminal (p.u., machine base).",
    "p_m": "Mechanical power input (p.u., machine base).",
    "omega_dev_pu": "Speed deviation (omega - omega_0) / omega_0 (p.u.).",
    "theta_t": "Terminal voltage angle (rad; network frame, the load-flow bus angle at rest).",
    "xad_ifd": "Field current in PSS/E's base, X_ad I_fd (p.u.; equals E_fd at rest).",
    "e_fd": "Field voltage applied to the machine (p.u.).",
    "v_s": "Stabilizer output into the exciter's summing point (p.u.).",
    "v_ref": "Voltage reference (setpoint, solved at initialization).",
    "p_ref": "Power (load) reference (setpoint, solved at initialization).",
    "u": "Input of a block test fixture (the groups named block_*, never a machine's).",
}

# What a component's output drives, by role.
OUTPUTS: dict[str, str] = {"exciter": "e_fd", "governor": "p_m", "stabilizer": "v_s"}
# The setpoint a role solves for at initialization (a stabilizer has none).
SETPOINTS: dict[str, str | None] = {"exciter": "v_ref", "governor": "p_ref", "stabilizer": None}

# Parameter checks. ``one_of``: the value must be one of ``Param.allowed`` (a mode switch
# such as a stabilizer's input code; ``Param.reason`` says why the other values are
# refused). The descriptor carries ``allowed`` and ``reason`` only for ``one_of``, so the
# JSON of the other checks is unchanged.
# remote_bus: a bus number the model reads and does not use (it takes the machine's own
# signals); the import warns about a record that names another bus.
Check = Literal["positive", "nonneg", "any", "nonzero", "one_of", "remote_bus"]
LimitKind = Literal["clip", "anti_windup", "anti_windup_moving", "rate", "cutoff"]


@dataclass
class Param:
    name: str
    doc: str
    # 1-based position among the record's numeric fields after the model name (PSS/E
    # DYR layout: bus, 'MODEL', id, then these); None: not in the record.
    dyr: int | None
    check: Check
    sx: SX
    unit: str = ""
    default: float | None = None
    # check "one_of" only: the allowed values and why the others are refused.
    allowed: tuple[float, ...] = ()
    reason: str = ""


@dataclass
class Var:
    name: str
    doc: str
    kind: Literal["x", "z"]
    sx: SX
    eq: SX | None = None  # f (state) or g (algebraic)
    t_const: SX | None = None  # states only
    init: SX | None = None
    label: str = ""
    # States only: the equation that fixes the state at rest in place of ``eq`` (a state
    # whose ``eq`` vanishes identically at rest, e.g. an integrator with a zero gain or a
    # rest value kept constant through the run); used by the rest solve only.
    rest: SX | None = None


@dataclass
class Limiter:
    name: str
    kind: LimitKind
    var: str
    lo: SX
    hi: SX
    # clip: the unlimited value; rate: f / T (the unlimited rate); cutoff: the monitored
    # quantity; anti_windup: unused (the runtime reads the state and f).
    u: SX
    lo_doc: str
    hi_doc: str
    # anti_windup_moving only: the state held while the output sits on a limit.
    held: str = ""


@dataclass
class Component:
    """A component under construction; blocks (:mod:`blocks`) add to it."""

    kind: str  # group name, e.g. "ieeet1"
    role: Literal["exciter", "governor", "stabilizer"]
    records: list[str]  # PSS/E record names this declaration implements
    doc: str
    params: list[Param] = field(default_factory=list)
    vars: list[Var] = field(default_factory=list)
    signals: dict[str, SX] = field(default_factory=dict)
    limiters: list[Limiter] = field(default_factory=list)
    output: str = ""
    out0: SX = field(default_factory=lambda: sym("out0"))
    # Initial guess of the setpoint (an expression of the signals at rest, the
    # parameters, out0 and the variables).
    setpoint_init: SX | None = None
    notes: list[str] = field(default_factory=list)

    # -- declarations -------------------------------------------------------------
    def param(
        self,
        name: str,
        doc: str,
        dyr: int | None,
        check: Check = "any",
        unit: str = "",
        default: float | None = None,
        allowed: tuple[float, ...] = (),
        reason: str = "",
    ) -> SX:
        if any(p.name == name for p in self.params):
            raise ValueError(f"{self.kind}: parameter {name} declared twice")
        if (check == "one_of") != bool(allowed):
            raise ValueError(f"{self.kind}: {name}: allowed values go with check one_of")
        if check == "one_of" and not reason:
            raise ValueError(f"{self.kind}: {name}: say why the other values are refused")
        s = sym(name)
        self.params.append(
            Param(name, doc, dyr, check, s, unit, default, tuple(float(a) for a in allowed), reason)
        )
        return s

    def signal(self, name: str) -> SX:
        if name not in SIGNALS:
            raise ValueError(f"{self.kind}: unknown signal {name!r}")
        if name not in self.signals:
            self.signals[name] = sym(name)
        return self.signals[name]

    def setpoint(self) -> SX:
        sp = SETPOINTS[self.role]
        if sp is None:
            raise ValueError(f"{self.kind}: a {self.role} has no setpoint")
        return self.signal(sp)

    def state(self, name: str, doc: str) -> SX:
        return self._var(name, doc, "x")

    def alg(self, name: str, doc: str) -> SX:
        return self._var(name, doc, "z")

    def _var(self, name: str, doc: str, kind: Literal["x", "z"]) -> SX:
        if any(v.name == name for v in self.vars):
            raise ValueError(f"{self.kind}: variable {name} declared twice")
        s = sym(name)
        self.vars.append(Var(name, doc, kind, s))
        return s

    def var(self, name: str) -> Var:
        for v in self.vars:
            if v.name == name:
                return v
        raise KeyError(f"{self.kind}: no variable {name}")

    def var_of(self, s: SX) -> Var:
        for v in self.vars:
            if ca.is_equal(v.sx, s):
                return v
        raise KeyError(f"{self.kind}: {s} is not a variable")

    def diff(
        self,
        x: SX,
        f: SX,
        t_const: SX | float,
        init: SX | float | None,
        label: str = "",
        rest: SX | float | None = None,
    ) -> None:
        """``t_const dx/dt = f``; ``rest``: the equation ``0 = rest`` that fixes ``x`` at
        rest in place of ``0 = f`` (the rest solve's row of ``x``; the run uses ``f``)."""
        v = self.var_of(x)
        if v.kind != "x" or v.eq is not None:
            raise ValueError(f"{self.kind}: {v.name} is not an undefined state")
        v.eq, v.t_const, v.label = SX(f), SX(t_const), label
        v.init = None if init is None else SX(init)
        v.rest = None if rest is None else SX(rest)

    def rest_constant(self, name: str, u: SX, doc: str, label: str = "") -> SX:
        """A constant equal to ``u`` at rest: the state ``name`` with ``dx/dt = 0`` through
        the run and the rest equation ``0 = u - x`` (e.g. the rest terminal voltage
        ``v_t0``)."""
        x = self.state(name, doc)
        self.diff(x, SX(0), 1.0, u, label, rest=u - x)
        return x

    def algeq(self, z: SX, g: SX, init: SX | float | None, label: str = "") -> None:
        """``0 = g``."""
        v = self.var_of(z)
        if v.kind != "z" or v.eq is not None:
            raise ValueError(f"{self.kind}: {v.name} is not an undefined algebraic variable")
        v.eq, v.label = SX(g), label
        v.init = None if init is None else SX(init)

    def limit(
        self,
        name: str,
        kind: LimitKind,
        var: SX,
        lo: SX | float,
        hi: SX | float,
        u: SX | float = 0.0,
        lo_doc: str = "",
        hi_doc: str = "",
        held: SX | None = None,
    ) -> None:
        v = self.var_of(var)
        if kind in ("clip", "cutoff", "anti_windup_moving") and v.kind != "z":
            raise ValueError(f"{self.kind}: a {kind} limit acts on an algebraic variable")
        if kind in ("anti_windup", "rate") and v.kind != "x":
            raise ValueError(f"{self.kind}: a {kind} limit acts on a state")
        held_name = ""
        if kind == "anti_windup_moving":
            if held is None or self.var_of(held).kind != "x":
                raise ValueError(f"{self.kind}: a {kind} limit needs the state it holds")
            held_name = self.var_of(held).name
            u = held
        self.limiters.append(
            Limiter(
                name,
                kind,
                v.name,
                SX(lo),
                SX(hi),
                SX(u),
                lo_doc or str(lo),
                hi_doc or str(hi),
                held_name,
            )
        )

    def set_output(self, var: SX) -> None:
        self.output = self.var_of(var).name

    # -- views -------------------------------------------------------------------
    @property
    def states(self) -> list[Var]:
        return [v for v in self.vars if v.kind == "x"]

    @property
    def algebraics(self) -> list[Var]:
        return [v for v in self.vars if v.kind == "z"]

    def signal_names(self) -> list[str]:
        """Signals in the vocabulary's order (the order of the kernels' ``s`` input)."""
        return [n for n in SIGNALS if n in self.signals]

    def vec_x(self) -> Vec:
        return Vec.wrap("x", "Component states.", [(v.name, v.sx) for v in self.states])

    def vec_z(self) -> Vec:
        return Vec.wrap(
            "z", "Component algebraic variables.", [(v.name, v.sx) for v in self.algebraics]
        )

    def vec_s(self) -> Vec:
        return Vec.wrap(
            "s",
            "Signals read from the machine (machine base).",
            [(n, self.signals[n]) for n in self.signal_names()],
        )

    def vec_p(self) -> Vec:
        return Vec.wrap("p", "Component parameters.", [(p.name, p.sx) for p in self.params])

    def finish(self) -> Component:
        """Check the declaration is complete; returns self."""
        for v in self.vars:
            if v.eq is None:
                raise ValueError(f"{self.kind}: variable {v.name} has no equation")
        if not self.output:
            raise ValueError(f"{self.kind}: no output")
        if not self.states:
            raise ValueError(f"{self.kind}: a component needs at least one state")
        own = ca.vertcat(*[v.sx for v in self.vars], *self.signals.values())
        known = ca.vertcat(own, *[p.sx for p in self.params])
        for v in self.vars:
            for what, e in (
                ("equation", v.eq),
                ("time constant", v.t_const),
                ("rest equation", v.rest),
            ):
                if e is None:
                    continue
                free = ca.symvar(e)
                for s in free:
                    if not ca.depends_on(known, s):
                        raise ValueError(f"{self.kind}: {what} of {v.name} uses unknown {s}")
            if v.t_const is not None and ca.depends_on(v.t_const, own):
                raise ValueError(f"{self.kind}: time constant of {v.name} is not a parameter")
        dyr = [p.dyr for p in self.params if p.dyr is not None]
        if len(set(dyr)) != len(dyr):
            raise ValueError(f"{self.kind}: two parameters at one DYR position")
        for lim in self.limiters:
            if lim.kind == "anti_windup" and (
                ca.depends_on(lim.lo, own) or ca.depends_on(lim.hi, own)
            ):
                raise ValueError(f"{self.kind}: anti-windup limit {lim.name} needs constant bounds")
        return self

    def init_values(self) -> list[SX]:
        """Each variable's initial guess in terms of signals, parameters and ``out0``
        (guesses referring to other variables resolved by substitution; a variable
        without a guess starts at 0, the output at ``out0``)."""
        syms = [v.sx for v in self.vars]
        guesses = []
        for v in self.vars:
            if v.init is not None:
                guesses.append(v.init)
            elif v.name == self.output:
                guesses.append(self.out0)
            else:
                guesses.append(SX(0))
        allv = ca.vertcat(*syms)
        vals = ca.vertcat(*guesses)
        for _ in range(len(syms) + 1):
            if not ca.depends_on(vals, allv):
                break
            vals = ca.substitute(vals, allv, vals)
        else:
            raise ValueError(f"{self.kind}: initial guesses refer to each other in a cycle")
        return [vals[i] for i in range(len(syms))]


# -- the kernel group of a component (docs/ir.md, "Components") -------------------

# Sampling ranges of the check vectors: one range for every component quantity unless a
# declaration overrides it (positive, away from the singular points of the saturation
# functions and divisions the models use).
DEFAULT_RANGE = (0.5, 1.5)


def _ranges(c: Component, extra: dict[str, tuple[float, float]]) -> dict[str, tuple[float, float]]:
    r: dict[str, tuple[float, float]] = {}
    for n in [p.name for p in c.params] + [v.name for v in c.vars] + list(c.signals):
        r[n] = DEFAULT_RANGE
    r["out0"] = DEFAULT_RANGE
    r.update(extra)
    return r


def group(c: Component, ranges: dict[str, tuple[float, float]] | None = None) -> Group:
    """Kernels ``equations`` (+ Jacobian), ``time_constants``, ``limits`` (+ Jacobian),
    ``init_guess`` and the ``component`` descriptor."""
    c.finish()
    rg = _ranges(c, ranges or {})
    x, z, s, p = c.vec_x(), c.vec_z(), c.vec_s(), c.vec_p()
    ins = [x] + ([z] if c.algebraics else []) + ([s] if c.signals else []) + [p]
    eq_labels = sorted({v.label for v in c.vars if v.label})
    f = [_defined(v.eq) for v in c.states]
    g = [_defined(v.eq) for v in c.algebraics]
    outs = [
        OutPort("f", "State equations: T dx/dt = f.", ca.vertcat(*f), [v.name for v in c.states])
    ]
    if c.algebraics:
        outs.append(
            OutPort(
                "g", "Algebraic residuals: 0 = g.", ca.vertcat(*g), [v.name for v in c.algebraics]
            )
        )
    eqs = Kernel(
        "equations", f"{c.kind}: state equations and algebraic residuals.", eq_labels, ins, outs
    )
    eqs.ranges = rg
    wrt = ["x"] + (["z"] if c.algebraics else []) + (["s"] if c.signals else [])
    kernels = [eqs, _jacobian(eqs, [o.name for o in outs], wrt)]
    if any(v.rest is not None for v in c.states):
        f0 = [_defined(v.eq if v.rest is None else v.rest) for v in c.states]
        rest = Kernel(
            "rest_equations",
            f"{c.kind}: the state rows of the rest solve (a state's rest equation where it "
            "declares one, else its f).",
            eq_labels,
            ins,
            [
                OutPort(
                    "f0",
                    "Rest rows of the states: 0 = f0.",
                    ca.vertcat(*f0),
                    [v.name for v in c.states],
                )
            ],
        )
        rest.ranges = rg
        kernels += [rest, _jacobian(rest, ["f0"], wrt)]
    tc = Kernel(
        "time_constants",
        f"{c.kind}: the time constant T of each state (0: the state is algebraic).",
        [],
        [p],
        [
            OutPort(
                "t",
                "Time constants.",
                ca.vertcat(*[_defined(v.t_const) for v in c.states]),
                [v.name for v in c.states],
            )
        ],
    )
    tc.ranges = rg
    kernels.append(tc)
    if c.limiters:
        us = []
        for lim in c.limiters:
            if lim.kind == "anti_windup":
                us.append(c.var(lim.var).sx)
            else:
                us.append(lim.u)
        names = [lim.name for lim in c.limiters]
        lk = Kernel(
            "limits",
            f"{c.kind}: per limit, the limited quantity u (clip: the unlimited value; rate: "
            "the unlimited rate f/T; cutoff: the monitored quantity; anti-windup: the state) "
            "and its bounds.",
            [],
            ins,
            [
                OutPort("u", "Limited quantities.", ca.vertcat(*us), names),
                OutPort("lo", "Lower bounds.", ca.vertcat(*[lim.lo for lim in c.limiters]), names),
                OutPort("hi", "Upper bounds.", ca.vertcat(*[lim.hi for lim in c.limiters]), names),
            ],
        )
        lk.ranges = rg
        kernels.append(lk)
        lj = _jacobian(lk, ["u", "lo", "hi"], wrt)
        lj.ranges = rg
        kernels.append(lj)
    guess = c.init_values()
    guess_names = [v.name for v in c.vars]
    order = {v.name: i for i, v in enumerate(c.vars)}
    guess = [guess[order[v.name]] for v in c.states + c.algebraics]
    guess_names = [v.name for v in c.states + c.algebraics]
    sp = SETPOINTS[c.role]
    if sp is not None and sp in c.signals:
        for n, e in zip(guess_names, guess, strict=True):
            if ca.depends_on(e, c.signals[sp]):
                raise ValueError(f"{c.kind}: the initial guess of {n} uses the setpoint {sp}")
    if sp is not None:
        spg = SX(0) if c.setpoint_init is None else c.setpoint_init
        allv = ca.vertcat(*[v.sx for v in c.vars])
        vals = ca.vertcat(*c.init_values())
        guess.append(ca.substitute(spg, allv, vals))
        guess_names.append(sp)
    out0 = Vec.wrap(
        "out0", "The output's value at rest (E_fd, P_m; 0 for a stabilizer).", [("out0", c.out0)]
    )
    ig = Kernel(
        "init_guess",
        f"{c.kind}: initial guess of every variable (states then algebraic variables) from "
        "the signals at rest, the parameters and the output's value at rest; the runtime "
        "refines it by Newton.",
        [],
        [s, p, out0],
        [OutPort("v0", "Initial guess.", ca.vertcat(*guess), guess_names)],
    )
    ig.ranges = rg
    kernels.append(ig)
    out_var = c.var(c.output)
    descriptor = {
        "trait": "component",
        "type_name": "".join(w.capitalize() for w in c.kind.split("_")),
        "role": c.role,
        "records": c.records,
        "output": f"{out_var.kind}.{out_var.name}",
        "setpoint": SETPOINTS[c.role],
        "params": [_param_descriptor(pp) for pp in c.params],
        "limiters": [
            {
                "name": lim.name,
                "kind": lim.kind,
                "var": lim.var,
                "lo": lim.lo_doc,
                "hi": lim.hi_doc,
                **({"held": lim.held} if lim.held else {}),
            }
            for lim in c.limiters
        ],
        "notes": c.notes,
    }
    return Group(c.kind, c.doc, kernels, descriptor)


def _param_descriptor(pp: Param) -> dict[str, object]:
    d: dict[str, object] = {
        "name": pp.name,
        "doc": pp.doc,
        "dyr": pp.dyr,
        "check": pp.check,
        "unit": pp.unit,
        "default": pp.default,
    }
    if pp.check == "one_of":
        d["allowed"] = list(pp.allowed)
        d["reason"] = pp.reason
    return d


def _defined(e: SX | None) -> SX:
    if e is None:
        raise ValueError("undefined equation (Component.finish checks this first)")
    return e


def _jacobian(base: Kernel, ofs: list[str], wrt: list[str]) -> Kernel:
    """``<base>_jacobian``: ``d_<of>_d_<w>`` for each output in ``ofs`` and input in
    ``wrt`` (CasADi ``jacobian``)."""
    ports = []
    for of in ofs:
        out = next(o for o in base.outputs if o.name == of)
        for w in wrt:
            v = next(i for i in base.inputs if i.name == w)
            ports.append(
                OutPort(
                    f"d_{of}_d_{w}",
                    f"Jacobian of `{of}` with respect to `{w}`.",
                    ca.jacobian(out.expr, v.sx),
                    None,
                    (of, w),
                )
            )
    return Kernel(
        base.name + "_jacobian",
        f"Jacobians of `{base.name}` (CasADi `jacobian`).",
        base.equations,
        base.inputs,
        ports,
        base.name,
        base.ranges,
    )
