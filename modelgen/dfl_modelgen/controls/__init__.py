"""The library of control components: exciters, governors and stabilizers, each one
declaration built from :mod:`dfl_modelgen.blocks` (block diagrams, parameter names and
DYR record layouts as PSS/E defines them; equations as ANDES 2.0 implements them, which
the project validates against)."""

from __future__ import annotations

from ..catalogue_types import Group
from ..components import Component, group
from . import exciters_dc, exciters_st, fixtures, governors, stabilizers


def declarations() -> list[tuple[Component, dict[str, tuple[float, float]]]]:
    """Every component with its check-vector sampling ranges (overrides)."""
    return (
        governors.declarations()
        + exciters_dc.declarations()
        + exciters_st.declarations()
        + stabilizers.declarations()
        + fixtures.declarations()
    )


def groups() -> list[Group]:
    return [group(c, r) for c, r in declarations()]
