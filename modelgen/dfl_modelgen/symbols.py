"""Named CasADi symbols and named vectors (ANDES-style: a vector symbol with components)."""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

SX = ca.SX


def sym(name: str) -> SX:
    """A scalar SX symbol; ``name`` is also its printed identity (see printer.py)."""
    return SX.sym(name)


@dataclass(frozen=True)
class Vec:
    """A named column vector of named scalar symbols (one IR input port)."""

    name: str
    doc: str
    components: tuple[tuple[str, SX], ...]

    @staticmethod
    def of(name: str, doc: str, names: list[str], suffix: str = "") -> Vec:
        """Fresh symbols; symbol name = component name + ``suffix``."""
        return Vec(name, doc, tuple((n, sym(n + suffix)) for n in names))

    @staticmethod
    def wrap(name: str, doc: str, comps: list[tuple[str, SX]]) -> Vec:
        return Vec(name, doc, tuple(comps))

    @property
    def names(self) -> list[str]:
        return [n for n, _ in self.components]

    @property
    def sx(self) -> SX:
        return ca.vertcat(*[s for _, s in self.components])

    def __getitem__(self, key: str) -> SX:
        for n, s in self.components:
            if n == key:
                return s
        raise KeyError(f"vector {self.name!r} has no component {key!r}")

    def __len__(self) -> int:
        return len(self.components)
