"""dfl: transient-stability simulation of DFL excitation control, from Python.

The runs are the Rust library's (the same code the ``dfl`` command line calls); this
module shapes their results as numpy arrays and pandas DataFrames. Every run releases
the GIL. Bad input raises :class:`InputError` (a :class:`ValueError`) whose message
names the argument and value; a failed computation raises :class:`NumericalError`.

>>> import dfl
>>> case = dfl.Case.default()
>>> run = case.simulate(op="II", lam=0.005, t1=0.64, law="proposed")
>>> run.summary["stable"]
True
"""

from __future__ import annotations

import functools
import itertools
import os
import json
import warnings
from typing import Any, Mapping, Optional, Sequence, Union

import numpy as np
import pandas as pd

from . import _native
from ._native import InputError, NumericalError

__all__ = ["Case", "SimulationResult", "InputError", "NumericalError", "CaseImportWarning"]


class CaseImportWarning(UserWarning):
    """What an import had to say about the files: a skipped record, a simplification,
    a machine without dynamic data (``file:line: message``, as ``dfl case import`` prints)."""

_GRID_REQUIRED = ("op", "law", "t1")
_GRID_OPTIONAL = ("lam", "t2", "plant", "fault_bus", "open")


class SimulationResult:
    """One simulation: ``frame`` (the trajectory, ``t`` as index) and ``summary``."""

    def __init__(self, run: Any) -> None:
        self._run = run
        self.library_seconds: float = run.library_seconds
        """Wall-clock seconds the Rust library spent on the run (the rest of the call's time
        is the Python binding's overhead)."""

    @functools.cached_property
    def summary(self) -> dict[str, Any]:
        """The ``dfl simulate --json`` fields (``stable``, ``max_separation_deg``, ...)."""
        return self._run.summary_dict()

    @functools.cached_property
    def frame(self) -> pd.DataFrame:
        """The ``dfl simulate --out`` table: the CSV's columns, ``t`` as index (built on first
        access: a study that reads only ``summary`` does not pay for the DataFrame)."""
        run = self._run
        header = list(run.header)
        values = np.frombuffer(run.rows_bytes(), dtype="<f8").reshape(run.n_rows, len(header))
        return pd.DataFrame(values[:, 1:], columns=header[1:], index=pd.Index(values[:, 0], name=header[0]))

    def csv_text(self) -> str:
        """The trajectory as the ``dfl simulate --out`` CSV text (byte-identical)."""
        return self._run.csv_text()

    def __repr__(self) -> str:
        s = self.summary
        return f"SimulationResult(stable={s['stable']}, max_separation_deg={s['max_separation_deg']:.3f}, rows={len(self.frame)})"


def _grid_frame(grid: Union[pd.DataFrame, Mapping[str, Sequence[Any]]]) -> pd.DataFrame:
    if isinstance(grid, pd.DataFrame):
        frame = grid.reset_index(drop=True)
    elif isinstance(grid, Mapping):
        keys = list(grid.keys())
        for k in keys:
            if isinstance(grid[k], (str, bytes)) or not hasattr(grid[k], "__iter__"):
                raise InputError(f"grid[{k!r}]: expected a list of values, got {grid[k]!r}")
        rows = list(itertools.product(*(list(grid[k]) for k in keys)))
        frame = pd.DataFrame(rows, columns=keys)
    else:
        raise InputError(f"grid: expected a DataFrame or a dict of lists, got {type(grid).__name__}")
    missing = [c for c in _GRID_REQUIRED if c not in frame.columns]
    if "lam" not in frame.columns and "fault_bus" not in frame.columns:
        missing.append("lam (or fault_bus)")
    if missing:
        raise InputError(
            f"grid: missing column(s) {', '.join(missing)} (needs op, law, t1 and lam or fault_bus; optional t2, plant, open)"
        )
    unknown = [c for c in frame.columns if c not in _GRID_REQUIRED + _GRID_OPTIONAL]
    if unknown:
        raise InputError(
            f"grid: unknown column(s) {', '.join(map(str, unknown))} (known: op, law, lam, t1, t2, plant, fault_bus, open)"
        )
    return frame


def _missing(v: Any) -> bool:
    """An empty grid cell: None or NaN."""
    return v is None or (isinstance(v, float) and np.isnan(v))


def _open(row: int, v: Any) -> Optional[list[str]]:
    """A grid's ``open`` cell: branch names as a list, or one comma-separated string."""
    if _missing(v):
        return None
    if isinstance(v, str):
        return [b.strip() for b in v.split(",") if b.strip()]
    if hasattr(v, "__iter__"):
        return [str(b) for b in v]
    raise InputError(f"grid row {row}: open {v!r}: expected branch names (a list, or 'A-B,C-D')")


def _float(row: int, name: str, v: Any) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        raise InputError(f"grid row {row}: {name} {v!r}: expected a number") from None


def _plant(v: Any) -> Optional[str]:
    """A grid's plant cell: None or NaN (an empty cell) keeps the case's models."""
    if v is None or (isinstance(v, float) and np.isnan(v)):
        return None
    return str(v)


class Case:
    """A case: network, machines, operating points, controller data and faults."""

    def __init__(self, native: Any) -> None:
        self._native = native

    @staticmethod
    def default() -> "Case":
        """The seed's study system (what ``dfl`` uses without ``--case``)."""
        return Case(_native.Case.default())

    @staticmethod
    def load(path: Union[str, "os.PathLike[str]"]) -> "Case":
        """Read, parse and validate a case file (TOML); errors name the file, line and field."""
        return Case(_native.Case.load(path))

    @staticmethod
    def import_file(
        path: Union[str, "os.PathLike[str]"],
        dyr: Optional[Union[str, "os.PathLike[str]"]] = None,
        model: Optional[str] = None,
        frequency: Optional[float] = None,
        controller: Optional[Union[str, "os.PathLike[str]"]] = None,
        no_components: bool = False,
        no_q_limits: bool = False,
        default_dynamics: Optional[str] = None,
    ) -> "Case":
        """Import a MATPOWER (``.m``) or PSS/E RAW (``.raw``, revision 32 or 33) file, with
        the machine models, exciters, governors and stabilizers of ``dyr``, as ``dfl case
        import`` does (its options under these names: ``model`` ``"two-axis"`` or
        ``"one-axis"`` reduces GENROU and GENSAL; ``default_dynamics`` ``"classical"`` or
        ``"one-axis"`` gives machines without data stated typical data). Each warning of
        the import (a skipped record, a simplification, a machine without dynamic data)
        is issued as a :class:`CaseImportWarning`; bad input raises :class:`InputError`
        naming the file, line and field."""
        native, warns, missing = _native.Case.import_file(
            path, dyr=dyr, model=model, frequency=None if frequency is None else float(frequency),
            controller=controller, no_components=no_components, no_q_limits=no_q_limits,
            default_dynamics=default_dynamics,
        )
        for w in warns:
            warnings.warn(w, CaseImportWarning, stacklevel=2)
        for m in missing:
            warnings.warn(f"load-flow only: {m}", CaseImportWarning, stacklevel=2)
        return Case(native)

    @staticmethod
    def from_toml(text: str) -> "Case":
        """Parse and validate a case from TOML text."""
        return Case(_native.Case.from_toml(text))

    def to_toml(self) -> str:
        """The case as TOML text (``Case.from_toml(case.to_toml())`` is the same case)."""
        return self._native.to_toml()

    @property
    def operating_points(self) -> list[str]:
        """Names of the operating points."""
        return list(self._native.operating_points)

    @property
    def machines(self) -> list[str]:
        """Names of the machines, in case order."""
        return list(self._native.machines)

    def loadflow(self, op: str, plant: Optional[str] = None) -> dict[str, Any]:
        """Load flow and machine state of operating point ``op`` (``plant``: a model for
        every machine; None: the case's per-machine models): the ``dfl loadflow --json``
        fields; number lists as numpy arrays (``seed_delta_deg`` with NaN where the case has none),
        ``buses`` as a list of ``{name, v_pu, angle_deg}`` dicts, ``machines`` the machine
        names in the order of the arrays. A case with machines without dynamic data (an
        import without a DYR) gets the network's load flow, ``network_only`` True: per
        machine ``bus``, ``p_e``, ``q_e``, ``p_mw``, ``q_mvar``, ``v_t``, ``v_angle_deg``."""
        v = json.loads(self._native.loadflow_json(op, plant))
        out: dict[str, Any] = {}
        for k, x in v.items():
            if isinstance(x, list) and all(e is None or isinstance(e, (int, float)) for e in x):
                out[k] = np.array([np.nan if e is None else e for e in x], dtype=float)
            else:
                out[k] = x
        return out

    def simulate(
        self,
        op: str,
        lam: Optional[float],
        t1: float,
        t2: Optional[float] = None,
        law: str = "none",
        plant: Optional[str] = None,
        t_end: Optional[float] = None,
        out_step: Optional[float] = None,
        rtol: float = 1e-6,
        atol: float = 1e-7,
        t0: float = 0.1,
        line: Optional[str] = None,
        circuit: int = 1,
        fault_bus: Optional[str] = None,
        r_f: float = 0.0,
        x_f: float = 0.0,
        open: Optional[Sequence[str]] = None,
        disturbance: Optional[str] = None,
        angle_ref: Optional[str] = None,
        method: str = "auto",
        network: str = "auto",
    ) -> SimulationResult:
        """Simulate one fault: at ``t0`` on ``line`` (default: the case's first fault's)
        at ``lam`` from its from-bus, cleared at ``t1``, reclosed at ``t2`` (sequence I)
        or not (``None``: sequence II). ``plant`` sets every machine's model (None: the
        case's per-machine models). As ``dfl simulate``.

        Instead of a line fault: ``fault_bus`` (``lam=None``), a three-phase fault at that
        bus through ``r_f + j x_f`` from ``t0``, removed at ``t1`` with the branches
        ``open`` opened (reclosed at ``t2``), as ``--fault-bus B --r-f R --x-f X --open
        A-B,...``; or ``disturbance``, a case ``[[disturbances]]`` entry by name (its timed
        events; ``lam`` and ``t1`` unused). ``angle_ref`` names the machine the reported
        angles are relative to (default: the infinite bus, or the centre of inertia).

        ``method``: the integrator, as ``--method`` (``auto``, the default: ``bdf`` in the
        unreduced network form when nothing switches, no law and no limited control
        component, ``radau5`` otherwise; ``radau5``, the reference; ``rodas5p``; ``bdf``);
        ``network``: the network form, as ``--network`` (``reduced``, the
        Kron-reduced dense form; ``unreduced``, bus voltages as unknowns with a sparse LU;
        ``auto``, by size)."""
        run = self._native.simulate(
            op, lam, t1, t2=t2, law=law, plant=plant, t0=t0, line=line, circuit=circuit,
            t_end=t_end, out_step=out_step, rtol=rtol, atol=atol, fault_bus=fault_bus,
            r_f=r_f, x_f=x_f, open=None if open is None else [str(b) for b in open],
            disturbance=disturbance, angle_ref=angle_ref, method=method, network=network,
        )
        return SimulationResult(run)

    def cct(
        self,
        op: str,
        lam: Optional[float],
        law: str = "none",
        plant: Optional[str] = None,
        t2: Optional[float] = None,
        tol: float = 1e-4,
        max: float = 3.0,
        t_end: Optional[float] = None,
        rtol: float = 1e-6,
        atol: float = 1e-7,
        t0: float = 0.1,
        line: Optional[str] = None,
        circuit: int = 1,
        fault_bus: Optional[str] = None,
        r_f: float = 0.0,
        x_f: float = 0.0,
        open: Optional[Sequence[str]] = None,
        method: str = "auto",
        network: str = "auto",
        scan: int = 8,
    ) -> dict[str, Any]:
        """Critical clearing time bracket by bisection on t1 (``dfl cct --json`` fields:
        ``lower_s``, ``upper_s``, ``simulations``, ``scan``, ``non_monotone``), of a line
        fault at ``lam`` or of a bus fault (``fault_bus``, ``r_f``, ``x_f``, ``open``,
        ``method``, ``network`` as in :meth:`simulate`). ``scan`` clearing times below the
        bracket are checked as ``dfl cct --scan`` does: ``non_monotone`` is None or
        ``{unstable_s, stable_s}``, an unstable clearing time found below a stable one (the
        bracket is then the earliest boundary's)."""
        if scan < 0:
            raise ValueError(f"scan = {scan}: must be 0 or more")
        return json.loads(
            self._native.cct_json(
                op, lam, tol=tol, max=max, scan=scan, t2=t2, law=law, plant=plant, t0=t0, line=line,
                circuit=circuit, t_end=t_end, rtol=rtol, atol=atol, fault_bus=fault_bus,
                r_f=r_f, x_f=x_f, open=None if open is None else [str(b) for b in open],
                method=method, network=network,
            )
        )

    def lq(self, machine: int, q: Optional[Sequence[float]] = None, r: float = 1.0) -> dict[str, Any]:
        """Gains of ``machine`` (1-based) and the closed-loop eigenvalues (``dfl lq --json``):
        an LQ design with Q = diag(q), R = r, or the case's gains when ``q`` is None.
        ``k`` as a numpy array, ``eigenvalues`` as a complex numpy array."""
        v = json.loads(self._native.lq_json(machine, None if q is None else [float(x) for x in q], r))
        v["k"] = np.array(v["k"], dtype=float)
        v["eigenvalues"] = np.array([complex(re, im) for re, im in v["eigenvalues"]])
        return v

    def eig(
        self,
        op: Optional[str] = None,
        law: str = "none",
        plant: Optional[str] = None,
        stage: str = "post",
        line: Optional[str] = None,
        circuit: int = 1,
        reclosed: bool = False,
    ) -> pd.DataFrame:
        """Small-signal analysis at the ``stage`` equilibrium (``"pre"``: the intact network;
        ``"post"``: ``line`` circuit ``circuit`` open, or reclosed), as ``dfl eig --json``: one
        row per mode with ``re``, ``im`` (1/s, rad/s), ``freq_hz``, ``damping_ratio`` (NaN for a
        zero eigenvalue) and ``dominant`` (the dominant states). ``attrs`` carries
        ``on_limit``, ``machines`` and ``law_loop_factors``. ``op``: None for a case's only
        operating point."""
        op = self._only_op(op)
        v = json.loads(self._native.eig_json(op, law=law, plant=plant, stage=stage, line=line, circuit=circuit, reclosed=reclosed))
        modes = v["eigenvalues"]
        frame = pd.DataFrame(
            {
                "re": np.array([m["re"] for m in modes], dtype=float),
                "im": np.array([m["im"] for m in modes], dtype=float),
                "freq_hz": np.array([m["freq_hz"] for m in modes], dtype=float),
                "damping_ratio": np.array([np.nan if m["damping_ratio"] is None else m["damping_ratio"] for m in modes], dtype=float),
                "dominant": pd.Series([list(m["dominant"]) for m in modes], dtype=object),
            }
        )
        frame.attrs["on_limit"] = v["on_limit"]
        frame.attrs["machines"] = v["machines"]
        frame.attrs["law_loop_factors"] = np.array(v["law_loop_factors"], dtype=float)
        return frame

    def screen(
        self,
        op: Optional[str] = None,
        laws: Sequence[str] = ("none",),
        faults: str = "line-ends",
        branches: Optional[Sequence[str]] = None,
        plant: Optional[str] = None,
        t0: float = 0.1,
        tol: float = 1e-3,
        max: float = 1.0,
        t_end: Optional[float] = None,
        r_f: float = 0.0,
        x_f: float = 0.0,
        rtol: float = 1e-6,
        atol: float = 1e-7,
        method: str = "auto",
        threads: Optional[int] = None,
        top: Optional[int] = None,
        rank_t1: Optional[float] = None,
        scan: int = 0,
    ) -> pd.DataFrame:
        """Contingency screening, as ``dfl screen --json``: the CCT of a fault at each end of
        every branch (``faults="line-ends"``, or only ``branches``) cleared by opening it, or
        at every bus (``"bus"``), per law of ``laws`` (``none`` always), through ``r_f + j x_f``,
        in parallel on ``threads`` Rust threads (None: all cores). One row per contingency and
        law, ranked by the uncontrolled CCT: ``branch``, ``end_bus``, ``law``, ``lower_s``,
        ``upper_s`` (the last stable and first unstable clearing time t1; ``upper_s`` NaN when
        stable to ``t0 + max``), ``islands``, ``failure`` (``islanded``, ``no solution``,
        ``diverged`` or None) and ``error``. A contingency without a CCT is its row; bad input
        raises :class:`InputError`.

        ``top=K`` screens as ``dfl screen --top K``: every contingency is run once without
        control, cleared at ``rank_t1`` (default ``t0 + 0.1``), ranked (unstable first, then
        by the largest separation), and CCTs are searched for the worst K only; the frame
        then also has ``rank``, ``stable_at_rank_t1``, ``max_separation_at_rank_deg`` and
        ``cct_searched``, with one law-none row per contingency not searched.

        ``scan=N`` checks N clearing times below each CCT bracket as ``dfl screen --scan N``
        (stability not monotone in t1); the frame then also has ``non_monotone_unstable_s``
        and ``non_monotone_stable_s`` (NaN where the scan found nothing)."""
        if scan < 0:
            raise ValueError(f"scan = {scan}: must be 0 or more")
        op = self._only_op(op)
        rows = json.loads(
            self._native.screen_json(
                op, [str(x) for x in laws], faults=faults,
                branches=None if branches is None else [str(b) for b in branches], plant=plant,
                t0=t0, tol=tol, max=max, t_end=t_end, r_f=r_f, x_f=x_f, rtol=rtol, atol=atol,
                method=method, threads=threads, top=top, rank_t1=rank_t1, scan=scan,
            )
        )
        for r in rows:
            nm = r.pop("non_monotone", None)
            if scan > 0:
                r["non_monotone_unstable_s"] = None if nm is None else nm["unstable_s"]
                r["non_monotone_stable_s"] = None if nm is None else nm["stable_s"]
        columns = ["branch", "end_bus", "law", "lower_s", "upper_s", "islands", "failure", "error"]
        if top is not None:
            columns += ["rank", "stable_at_rank_t1", "max_separation_at_rank_deg", "cct_searched"]
        if scan > 0:
            columns += ["non_monotone_unstable_s", "non_monotone_stable_s"]
        frame = pd.DataFrame(rows, columns=columns)
        numeric = ("lower_s", "upper_s") + (("max_separation_at_rank_deg",) if top is not None else ())
        if scan > 0:
            numeric += ("non_monotone_unstable_s", "non_monotone_stable_s")
        for c in numeric:
            frame[c] = pd.to_numeric(frame[c], errors="coerce").astype(float)
        frame["islands"] = frame["islands"].astype(bool)
        if top is not None:
            frame["rank"] = frame["rank"].astype(int)
            frame["stable_at_rank_t1"] = frame["stable_at_rank_t1"].astype("boolean")
            frame["cct_searched"] = frame["cct_searched"].astype(bool)
        return frame

    def _only_op(self, op: Optional[str]) -> str:
        if op is not None:
            return op
        ops = self.operating_points
        if len(ops) != 1:
            raise InputError(f"op: the case has several operating points ({', '.join(ops)}): name one")
        return ops[0]

    def sweep(
        self,
        grid: Union[pd.DataFrame, Mapping[str, Sequence[Any]]],
        threads: Optional[int] = None,
        t_end: Optional[float] = None,
        rtol: float = 1e-6,
        atol: float = 1e-7,
        t0: float = 0.1,
        line: Optional[str] = None,
        circuit: int = 1,
        method: str = "auto",
        network: str = "auto",
    ) -> pd.DataFrame:
        """Run a grid of scenarios in parallel on ``threads`` Rust threads (None: all cores).

        ``grid``: a DataFrame with one row per scenario and columns ``op``, ``law``,
        ``lam``, ``t1`` (optional ``t2``, ``plant``; ``fault_bus`` for a bolted bus fault
        instead of a line fault, ``lam`` then empty, with ``open`` the branches it opens at
        ``t1``, a list or ``"A-B,C-D"``), or a dict of lists whose Cartesian
        product is taken (in the dict's key order, last key fastest). Returns the grid's
        columns plus ``stable`` (pandas' nullable ``boolean``), ``max_separation_deg``
        (float) and ``error`` (object), in grid order; each run stops once unstable, as in
        ``dfl sweep``. A scenario that fails (no load-flow solution for its operating point,
        a failed fault preparation or simulation) does not fail the sweep: its row has
        ``stable`` <NA>, ``max_separation_deg`` NaN and the message in ``error``, which is
        None for every scenario that ran. Bad input (a bad grid value) raises
        :class:`InputError` naming the row before anything runs. ``method`` and ``network``
        as in :meth:`simulate`, for every scenario."""
        frame = _grid_frame(grid)
        scenarios = []
        for k, row in enumerate(frame.itertuples(index=False)):
            r = row._asdict()
            t2 = r.get("t2")
            t2 = None if _missing(t2) else _float(k, "t2", t2)
            bus = r.get("fault_bus")
            bus = None if _missing(bus) else str(bus)
            lam = r.get("lam")
            lam = None if _missing(lam) else _float(k, "lam", lam)
            if lam is None and bus is None:
                raise InputError(f"grid row {k}: lam is required for a line fault (or give fault_bus)")
            scenarios.append((
                str(r["op"]), str(r["law"]), lam, _float(k, "t1", r["t1"]),
                t2, _plant(r.get("plant")), bus, _open(k, r.get("open")),
            ))
        stable, sep, error = self._native.sweep(
            scenarios, threads=threads, t0=t0, line=line, circuit=circuit, t_end=t_end, rtol=rtol, atol=atol,
            method=method, network=network,
        )
        out = frame.copy()
        out["stable"] = pd.array(stable, dtype="boolean")
        out["max_separation_deg"] = np.array([np.nan if x is None else x for x in sep], dtype=float)
        out["error"] = pd.Series(error, index=out.index, dtype=object)
        return out

    def __repr__(self) -> str:
        return f"Case(machines={self.machines}, operating_points={self.operating_points})"
