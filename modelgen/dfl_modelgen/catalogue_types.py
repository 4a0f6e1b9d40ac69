"""Shared catalogue types."""

from __future__ import annotations

from dataclasses import dataclass

from .ir import Kernel


@dataclass
class Group:
    name: str
    doc: str
    kernels: list[Kernel]
