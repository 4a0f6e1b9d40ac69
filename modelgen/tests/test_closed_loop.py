"""The closed loop rebuilt symbolically from the declarations (dfl_modelgen.closed_loop)
against ``dfl eig``'s hand-assembled linearization, on IEEE 39 (GENROU data as two-axis
machines, reference LQ weights, pre-fault equilibrium, centre-of-inertia reference).

The fixtures are ``dfl eig --case runtime/cases/ieee39/ieee39_genrou.toml --controller
runtime/cases/ieee39/lq_reference.toml --stage pre --law L --export-loop F``;
``runtime/tests/closed_loop_export.rs`` checks they are still what ``dfl eig`` computes.
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest

from dfl_modelgen import closed_loop as cl

FIXTURES = Path(__file__).parent / "fixtures" / "closed_loop"
LAWS = ["existing", "alternative", "proposed", "exact"]

# Every eigenvalue paired one to one with dfl's: the largest distance relative to the
# spectral radius. The common rotation is a double zero eigenvalue (a Jordan block) that
# either eigensolver finds only to about sqrt(eps) times the radius (about 1e-8 here);
# every other eigenvalue agrees to rounding (about 1e-14).
TOL_ALL = 1e-6
TOL_NONZERO = 1e-10
ZERO = cl.ZERO_EIGENVALUE


def _fixture(law: str) -> dict:
    return cl.load(FIXTURES / f"ieee39_two_axis_{law}.json")


@pytest.mark.parametrize("law", LAWS)
def test_symbolic_closed_loop_has_dfls_spectrum(law: str) -> None:
    data = _fixture(law)
    assert data["law"] == law and data["plant"] == "two-axis" and data["stage"] == "pre"
    lin = cl.linearize(cl.build(data))
    assert lin.residual < 1e-9  # the exported point is an equilibrium of this DAE
    ev = cl.exported_eigenvalues(data)
    assert len(lin.eigenvalues) == len(ev) == 40
    assert cl.largest_mismatch(lin.eigenvalues, ev) < TOL_ALL
    assert cl.largest_mismatch(lin.eigenvalues, ev, ZERO) < TOL_NONZERO
    # Exactly the common rotation is zero: two eigenvalues.
    radius = float(np.max(np.abs(ev)))
    assert int(np.sum(np.abs(lin.eigenvalues) <= ZERO * radius)) == 2


def test_the_verdicts_of_docs_laws_follow_from_the_declarations() -> None:
    # docs/laws.md, "The IEEE 39 question": the alternative and proposed laws are
    # unstable on the two-axis machines, the existing and exact laws stable.
    right = {}
    for law in LAWS:
        ev = cl.linearize(cl.build(_fixture(law))).eigenvalues
        radius = float(np.max(np.abs(ev)))
        right[law] = max(e.real for e in ev if abs(e) > ZERO * radius)
    assert right["alternative"] == pytest.approx(1.0023, abs=1e-4)
    assert right["proposed"] == pytest.approx(1.7740, abs=1e-4)
    assert right["existing"] == pytest.approx(-0.2162, abs=1e-4)
    assert right["exact"] == pytest.approx(-0.8857, abs=1e-4)


def test_a_changed_gain_changes_the_spectrum() -> None:
    # The comparison can fail: one machine's speed gain 1 % off keeps the equilibrium
    # (its speed deviation is zero there) and moves the spectrum far beyond the tolerance.
    data = copy.deepcopy(_fixture("alternative"))
    data["machines"][3]["controller"]["k"][1] *= 1.01
    lin = cl.linearize(cl.build(data))
    assert cl.largest_mismatch(lin.eigenvalues, cl.exported_eigenvalues(data)) > 1e-4


def test_a_point_that_is_not_an_equilibrium_is_refused() -> None:
    # Without the anchoring offset of one machine's law the exported point is not an
    # equilibrium of the closed loop: its E_f equation says so.
    data = copy.deepcopy(_fixture("proposed"))
    data["machines"][5]["controller"]["y_offset"] = 0.0
    with pytest.raises(cl.ClosedLoopError, match="e_f_6"):
        cl.linearize(cl.build(data))


def test_an_unknown_the_declarations_need_must_be_exported() -> None:
    data = copy.deepcopy(_fixture("exact"))
    names = data["unknowns"]["names"]
    k = names.index("psi_4")
    names[k] = "psi_x"
    with pytest.raises(cl.ClosedLoopError, match="psi_4"):
        cl.build(data)
