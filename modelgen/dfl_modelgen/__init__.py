"""Symbolic model generation for the DFL excitation-control workspace (CasADi -> IR)."""

__all__ = ["__version__"]

__version__ = "0.1.0"
