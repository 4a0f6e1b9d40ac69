"""CasADi SX Function -> IR (docs/ir.md): ports, instruction list, check vectors."""

from __future__ import annotations

import math
import random
import zlib
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import casadi as ca

from .symbols import SX, Vec

OP_NAMES: dict[int, str] = {
    int(getattr(ca, k)): k[3:].lower() for k in sorted(dir(ca)) if k.startswith("OP_")
}

# Ops whose IR record carries "args"; arity is what CasADi reports.
KNOWN_OPS = {
    "add",
    "sub",
    "mul",
    "div",
    "neg",
    "sin",
    "cos",
    "tan",
    "sq",
    "sqrt",
    "pow",
    "constpow",
    "twice",
    "inv",
    "exp",
    "log",
    "fabs",
    "fmin",
    "fmax",
    "atan2",
    "asin",
    "acos",
    "atan",
    "sinh",
    "cosh",
    "tanh",
    "assign",
    "sign",
    "hypot",
    "lt",
    "le",
    "eq",
    "ne",
    "not",
    "if_else_zero",
}

N_CHECKS = 8


class IRError(RuntimeError):
    pass


@dataclass
class OutPort:
    name: str
    doc: str
    expr: SX
    components: list[str] | None = None
    jacobian: tuple[str, str] | None = None  # (of, wrt)


@dataclass
class Kernel:
    name: str
    doc: str
    equations: list[str]
    inputs: list[Vec]
    outputs: list[OutPort]
    jacobian_of: str | None = None
    ranges: dict[str, tuple[float, float]] = field(default_factory=dict)


def jacobian_kernel(base: Kernel, of: str, wrt: list[str], doc: str = "") -> Kernel:
    """``<base>_jacobian``: ``d_<of>_d_<wrt>`` for each ``wrt`` via ``ca.jacobian``."""
    out = next(o for o in base.outputs if o.name == of)
    ports = []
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
        doc or f"Jacobians of `{base.name}` (CasADi `jacobian`).",
        base.equations,
        base.inputs,
        ports,
        base.name,
        base.ranges,
    )


def default_range(name: str) -> tuple[float, float]:
    """Physically sensible sampling ranges by component name."""
    table: list[tuple[str, tuple[float, float]]] = [
        ("delta_0", (-1.5, 1.5)),
        ("delta", (-math.pi, math.pi)),
        ("omega_dev", (-5.0, 5.0)),
        ("omega_0", (2 * math.pi * 50, 2 * math.pi * 60)),
        ("e_q_prime", (0.6, 1.4)),
        ("e_d_prime", (-0.5, 0.5)),
        ("e_q_dot", (-1.0, 1.0)),
        ("e_d_dot", (-1.0, 1.0)),
        ("e_q_j", (0.6, 1.4)),
        ("e_d_j", (-0.5, 0.5)),
        ("e_f", (0.5, 4.0)),
        ("i_d", (-1.5, 1.5)),
        ("j_d", (-3.0, 3.0)),
        ("j_q", (-3.0, 3.0)),
        ("p_e", (0.0, 1.5)),
        ("q_e", (-1.0, 1.0)),
        ("h", (2.0, 8.0)),
        ("d", (0.0, 5.0)),
        ("t_do_prime", (3.0, 9.0)),
        ("t_qo_prime", (0.3, 1.5)),
        ("x_d_prime", (0.15, 0.4)),
        ("x_q_prime", (0.2, 0.6)),
        ("x_d", (1.0, 2.5)),
        ("x_q", (0.8, 2.4)),
        ("r_a", (0.001, 0.08)),
        ("p_m", (0.0, 1.5)),
        ("k_e", (0.5, 2.0)),
        ("k_delta", (-30.0, 30.0)),
        ("k_omega", (-10.0, 10.0)),
        ("k_p", (0.0, 80.0)),
        ("g_ij", (-0.5, 0.5)),
        ("b_ij", (-5.0, 5.0)),
        ("sin_delta_ij", (-1.0, 1.0)),
        ("cos_delta_ij", (-1.0, 1.0)),
        ("sin_delta", (-1.0, 1.0)),
        ("cos_delta", (-1.0, 1.0)),
        ("i_re", (-3.0, 3.0)),
        ("v_re", (0.8, 1.2)),
        ("v_im", (-0.6, 0.6)),
        ("i_im", (-3.0, 3.0)),
    ]
    for prefix, r in table:
        if name == prefix or name.startswith(prefix + "_") or name.startswith(prefix):
            return r
    raise IRError(f"no sampling range for component {name!r}")


def sample(rng: random.Random, name: str, ranges: dict[str, tuple[float, float]]) -> float:
    if name == "i_q" or name.startswith("i_q_"):
        # away from the singularity I_q = 0 of the laws
        mag = rng.uniform(0.3, 1.5)
        return mag if rng.random() < 0.5 else -mag
    lo, hi = ranges.get(name) or default_range(name)
    return rng.uniform(lo, hi)


def _check_finite(v: float, what: str) -> float:
    if not math.isfinite(v):
        raise IRError(f"non-finite value in {what}")
    return float(v)


def build_function(k: Kernel) -> ca.Function:
    exprs = [o.expr for o in k.outputs]
    exprs = ca.cse(exprs)
    exprs = [ca.densify(e) for e in exprs]
    return ca.Function(
        k.name,
        [v.sx for v in k.inputs],
        exprs,
        [v.name for v in k.inputs],
        [o.name for o in k.outputs],
    )


def to_ir(group: str, k: Kernel) -> dict[str, Any]:
    f = build_function(k)
    for o, e in zip(k.outputs, [f.sparsity_out(i) for i in range(f.n_out())], strict=True):
        if not e.is_dense():
            raise IRError(f"{group}::{k.name}: output {o.name} is not dense")
    algo: list[dict[str, Any]] = []
    for i in range(f.n_instructions()):
        op = OP_NAMES.get(int(f.instruction_id(i)))
        if op is None:
            raise IRError(f"{group}::{k.name}: unknown CasADi opcode {f.instruction_id(i)}")
        ins = [int(a) for a in f.instruction_input(i)]
        outs = [int(a) for a in f.instruction_output(i)]
        if op == "input":
            algo.append({"op": "input", "out": outs[0], "input": ins[0], "nz": ins[1]})
        elif op == "output":
            algo.append({"op": "output", "arg": ins[0], "output": outs[0], "nz": outs[1]})
        elif op == "const":
            val = _check_finite(float(f.instruction_constant(i)), f"{k.name} constant")
            algo.append({"op": "const", "out": outs[0], "value": val})
        elif op in KNOWN_OPS:
            algo.append({"op": op, "out": outs[0], "args": ins})
        else:
            raise IRError(f"{group}::{k.name}: op {op!r} is not supported by the IR")
    # make sure every output entry is written
    written = {(a["output"], a["nz"]) for a in algo if a["op"] == "output"}
    for oi in range(f.n_out()):
        for nz in range(f.nnz_out(oi)):
            if (oi, nz) not in written:
                raise IRError(f"{group}::{k.name}: output {oi} entry {nz} never written")
    seed = zlib.crc32(f"{group}/{k.name}".encode())
    rng = random.Random(seed)
    checks = []
    for _ in range(N_CHECKS):
        ins_v = [[sample(rng, n, k.ranges) for n in v.names] for v in k.inputs]
        res = f.call([ca.DM(x) for x in ins_v])
        outs_v = [
            [_check_finite(float(z), f"{k.name} check") for z in r.full().ravel(order="F")]
            for r in res
        ]
        checks.append({"inputs": ins_v, "outputs": outs_v})
    inputs = [
        {
            "name": v.name,
            "rows": len(v),
            "cols": 1,
            "doc": v.doc,
            "components": v.names,
        }
        for v in k.inputs
    ]
    outputs = []
    for i, o in enumerate(k.outputs):
        sp = f.sparsity_out(i)
        d: dict[str, Any] = {"name": o.name, "rows": sp.size1(), "cols": sp.size2(), "doc": o.doc}
        if o.components is not None:
            if sp.size2() != 1 or len(o.components) != sp.size1():
                raise IRError(f"{group}::{k.name}: components of {o.name} do not match shape")
            d["components"] = o.components
        d["jacobian"] = None if o.jacobian is None else {"of": o.jacobian[0], "wrt": o.jacobian[1]}
        outputs.append(d)
    return {
        "name": k.name,
        "doc": k.doc,
        "equations": k.equations,
        "jacobian_of": k.jacobian_of,
        "inputs": inputs,
        "outputs": outputs,
        "n_work": int(f.sz_w()),
        "algorithm": algo,
        "checks": checks,
    }


def interpret(fn: dict[str, Any], inputs: list[list[float]]) -> list[list[float]]:
    """Reference interpreter of one IR function (used by the tests)."""
    w = [0.0] * fn["n_work"]
    outs = [[0.0] * (o["rows"] * o["cols"]) for o in fn["outputs"]]
    un: dict[str, Callable[[float], float]] = {
        "neg": lambda a: -a,
        "sin": math.sin,
        "cos": math.cos,
        "tan": math.tan,
        "sq": lambda a: a * a,
        "sqrt": math.sqrt,
        "twice": lambda a: a + a,
        "inv": lambda a: 1.0 / a,
        "exp": math.exp,
        "log": math.log,
        "fabs": abs,
        "assign": lambda a: a,
        "not": lambda a: float(not a),
        "sign": lambda a: -1.0 if a < 0 else (1.0 if a > 0 else a),
    }
    bi: dict[str, Callable[[float, float], float]] = {
        "add": lambda a, b: a + b,
        "sub": lambda a, b: a - b,
        "mul": lambda a, b: a * b,
        "div": lambda a, b: a / b,
        "pow": lambda a, b: a**b,
        "constpow": lambda a, b: a**b,
        "fmin": min,
        "fmax": max,
        "atan2": math.atan2,
        "lt": lambda a, b: float(a < b),
        "le": lambda a, b: float(a <= b),
        "eq": lambda a, b: float(a == b),
        "ne": lambda a, b: float(a != b),
        "if_else_zero": lambda a, b: b if a != 0 else 0.0,
    }
    for ins in fn["algorithm"]:
        op = ins["op"]
        if op == "input":
            w[ins["out"]] = inputs[ins["input"]][ins["nz"]]
        elif op == "output":
            outs[ins["output"]][ins["nz"]] = w[ins["arg"]]
        elif op == "const":
            w[ins["out"]] = ins["value"]
        elif op in un:
            w[ins["out"]] = un[op](w[ins["args"][0]])
        elif op in bi:
            w[ins["out"]] = bi[op](w[ins["args"][0]], w[ins["args"][1]])
        else:
            raise IRError(f"interpreter: op {op}")
    return outs
