"""Shared catalogue types."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from .ir import Kernel


@dataclass
class Group:
    name: str
    doc: str
    kernels: list[Kernel]
    # What xtask emits a trait impl from (docs/ir.md, "descriptor"); None: kernels only.
    descriptor: dict[str, Any] | None = None
