"""Cases the tests build (from the default case's TOML)."""

from __future__ import annotations

import dfl


def heavy_case_toml() -> str:
    """The default case plus an operating point `heavy` that asks G1 for more power than
    the network can carry: its load flow has no solution, so every scenario at it fails."""
    text = dfl.Case.default().to_toml()
    heavy = (
        '[[operating_points]]\nname = "heavy"\ndescription = "no load-flow solution"\n\n'
        '[[operating_points.machines]]\nmachine = "G1"\np_m_pu = 6.0\nv_t_pu = 1.0\n\n'
        '[[operating_points.machines]]\nmachine = "G2"\np_m_pu = 0.4\nv_t_pu = 0.95\n\n'
    )
    i = text.index("[controller]")
    return text[:i] + heavy + text[i:]
