"""Normal form of SX expressions as Laurent polynomials over "atoms".

Atoms are symbols and non-polynomial nodes (sin, cos, sqrt, division by a sum, ...)
whose arguments are normalised recursively.  ``normal(x)`` returns an SX with like terms
collected (so ``E'_q I_q - E'_q I_q`` cancels and ``(a/T) T`` is ``a``), in a deterministic
order; ``is_zero(x)`` is an exact symbolic zero test for rational identities in the atoms.
"""

from __future__ import annotations

import casadi as ca

from . import printer
from .symbols import SX

Mono = tuple[tuple[str, int], ...]  # sorted (atom key, exponent)
Poly = dict[Mono, float]

_FUN = {
    ca.OP_SIN: ca.sin,
    ca.OP_COS: ca.cos,
    ca.OP_TAN: ca.tan,
    ca.OP_SQRT: ca.sqrt,
    ca.OP_EXP: ca.exp,
    ca.OP_LOG: ca.log,
    ca.OP_FABS: ca.fabs,
}


class _Norm:
    def __init__(self) -> None:
        self.atoms: dict[str, SX] = {}

    def atom(self, x: SX) -> Poly:
        key = printer.text(x)
        self.atoms.setdefault(key, x)
        return {((key, 1),): 1.0}

    @staticmethod
    def mono_mul(a: Mono, b: Mono) -> Mono:
        d: dict[str, int] = dict(a)
        for k, e in b:
            d[k] = d.get(k, 0) + e
        return tuple(sorted((k, e) for k, e in d.items() if e != 0))

    def mul(self, p: Poly, q: Poly) -> Poly:
        r: Poly = {}
        for ma, ca_ in p.items():
            for mb, cb in q.items():
                m = self.mono_mul(ma, mb)
                r[m] = r.get(m, 0.0) + ca_ * cb
        return {m: c for m, c in r.items() if c != 0.0}

    @staticmethod
    def add(p: Poly, q: Poly, s: float = 1.0) -> Poly:
        r = dict(p)
        for m, c in q.items():
            r[m] = r.get(m, 0.0) + s * c
        return {m: c for m, c in r.items() if c != 0.0}

    def poly(self, x: SX) -> Poly:
        if x.is_constant():
            v = float(ca.evalf(x))
            return {} if v == 0.0 else {(): v}
        if x.is_symbolic():
            return self.atom(x)
        op = x.op()
        if op == ca.OP_ADD:
            return self.add(self.poly(x.dep(0)), self.poly(x.dep(1)))
        if op == ca.OP_SUB:
            return self.add(self.poly(x.dep(0)), self.poly(x.dep(1)), -1.0)
        if op == ca.OP_NEG:
            return {m: -c for m, c in self.poly(x.dep(0)).items()}
        if op == ca.OP_TWICE:
            return {m: 2 * c for m, c in self.poly(x.dep(0)).items()}
        if op == ca.OP_MUL:
            return self.mul(self.poly(x.dep(0)), self.poly(x.dep(1)))
        if op == ca.OP_SQ:
            p = self.poly(x.dep(0))
            return self.mul(p, p)
        if op in (ca.OP_DIV, ca.OP_INV):
            num = self.poly(x.dep(0)) if op == ca.OP_DIV else {(): 1.0}
            den = self.poly(x.dep(1) if op == ca.OP_DIV else x.dep(0))
            if len(den) == 1:
                ((m, c),) = den.items()
                inv = {tuple((k, -e) for k, e in m): 1.0 / c}
                return self.mul(num, inv)
            return self.mul(num, self.atom(1 / self.build(den)))
        if op in (ca.OP_POW, ca.OP_CONSTPOW) and x.dep(1).is_constant():
            e = float(ca.evalf(x.dep(1)))
            if e == int(e) and 0 <= e <= 8:
                r: Poly = {(): 1.0}
                base = self.poly(x.dep(0))
                for _ in range(int(e)):
                    r = self.mul(r, base)
                return r
        if op in _FUN:
            return self.atom(_FUN[op](self.build(self.poly(x.dep(0)))))
        if op in (ca.OP_POW, ca.OP_CONSTPOW):
            return self.atom(self.build(self.poly(x.dep(0))) ** self.build(self.poly(x.dep(1))))
        raise ValueError(f"algebra: unsupported op {op}")

    def build(self, p: Poly) -> SX:
        if not p:
            return SX(0)
        order = sorted(p, key=lambda m: (-sum(abs(e) for _, e in m if e > 0), m))
        out: SX | None = None
        for m in order:
            c = p[m]
            num: SX = SX(1)
            den: SX = SX(1)
            first_n = first_d = True
            for k, e in m:
                f = self.atoms[k] if e == 1 or e == -1 else self.atoms[k] ** abs(e)
                if e > 0:
                    num = f if first_n else num * f
                    first_n = False
                else:
                    den = f if first_d else den * f
                    first_d = False
            mag = abs(c)
            inv = 1.0 / mag
            if mag != 1.0 and inv == int(inv) and inv < 1e6:
                # 0.5 x -> x / 2
                den = SX(inv) if first_d else SX(inv) * den
                first_d = False
                mag = 1.0
            term = num if mag == 1.0 else (SX(mag) if first_n else SX(mag) * num)
            if not first_d:
                term = term / den
            if out is None:
                out = -term if c < 0 else term
            else:
                out = out - term if c < 0 else out + term
        assert out is not None
        return out


def normal(x: SX) -> SX:
    """Collected normal form of a scalar expression (vectors elementwise)."""
    if x.numel() != 1:
        return ca.vertcat(*[normal(x[i]) for i in range(x.numel())])
    n = _Norm()
    return n.build(n.poly(x))


def is_zero(x: SX) -> bool:
    if x.numel() != 1:
        return all(is_zero(x[i]) for i in range(x.numel()))
    return not _Norm().poly(x)


def coefficient(x: SX, s: SX) -> tuple[SX, SX]:
    """``x = a s + b`` for ``x`` affine in the symbol ``s``: returns (a, b); raises otherwise."""
    a = ca.jacobian(x, s)
    if ca.depends_on(a, s):
        raise ValueError(f"expression is not affine in {s.name()}")
    b = ca.substitute(x, s, SX(0))
    return normal(a), normal(b)


def collect(x: SX, s: SX) -> SX:
    """``rest + s * (...)``: factor the symbol ``s`` out of the terms linear in it."""
    n = _Norm()
    p = n.poly(x)
    key = printer.text(s)
    n.atoms.setdefault(key, s)
    inner: Poly = {}
    rest: Poly = {}
    for m, c in p.items():
        d = dict(m)
        if d.get(key, 0) == 1:
            d.pop(key)
            inner[tuple(sorted(d.items()))] = c
        else:
            rest[m] = c
    if not inner:
        return n.build(p)
    if all(c < 0 for c in inner.values()):
        neg = {m: -c for m, c in inner.items()}
        return n.build(rest) - s * n.build(neg) if rest else -(s * n.build(neg))
    return n.build(rest) + s * n.build(inner) if rest else s * n.build(inner)


def collect_many(x: SX, syms: list[SX], common: SX | None = None) -> SX:
    """``common * (rest + sum_k s_k (...))``: group terms by the first of ``syms`` they
    contain linearly; ``common`` (a symbol present in every term) is factored out."""
    n = _Norm()
    p = n.poly(x)
    if common is not None:
        ck = printer.text(common)
        n.atoms.setdefault(ck, common)
        if not all(dict(m).get(ck, 0) >= 1 for m in p):
            common = None
        else:
            p = {
                tuple(sorted((k, e - (k == ck)) for k, e in m if not (k == ck and e == 1))): c
                for m, c in p.items()
            }
    keys = [printer.text(s) for s in syms]
    for s, k in zip(syms, keys, strict=True):
        n.atoms.setdefault(k, s)
    groups: list[Poly] = [{} for _ in syms]
    rest: Poly = {}
    for m, c in p.items():
        d = dict(m)
        for gi, k in enumerate(keys):
            if d.get(k, 0) == 1:
                d.pop(k)
                groups[gi][tuple(sorted(d.items()))] = c
                break
        else:
            rest[m] = c
    out = n.build(rest) if rest else None
    for s, gp in zip(syms, groups, strict=True):
        if not gp:
            continue
        term = s * n.build(gp)
        out = term if out is None else out + term
    res = out if out is not None else SX(0)
    return common * res if common is not None else res
