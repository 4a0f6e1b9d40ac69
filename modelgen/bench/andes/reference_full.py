"""ANDES reference data for the full IEEE 14-bus and Kundur two-area systems.

    python reference_full.py [CASES_DIR] [--out DIR] [--system NAME ...] [--only NAME ...]
                             [--no-timing]

Reads, from ``CASES_DIR`` (default: the repository's ``runtime/cases``),
``reference/ieee14.raw`` + ``reference/ieee14.dyr`` (GENROU, ESST3A/EXST1, TGOV1/IEEEG1,
IEEEST/ST2CUT) and ``kundur/kundur.raw`` + ``kundur/kundur_full.dyr`` (GENROU, EXDC2,
TGOV1), and computes with ANDES 2.0.0 (the pinned environment of ``requirements.txt``):

1. the load flow of each system;
2. the time-domain scenarios of ``SCENARIOS`` (10 s, three-phase fault at t = 1 s with
   ANDES' default fault impedance, cleared at 1.1 s, with or without a line opening),
   each at the system's reference step (written) and at 4 x that (``STEPS_S``; IEEE 14's
   steps divided by ``FINE_FACTOR`` from the fault to 0.2 s after its clearing), with the
   largest difference between the two per quantity; after every switching event the
   algebraic variables (and the states with a zero time constant) are re-solved with the
   other states held (``resolve_dae``); the same run with ANDES' stock event handling and
   with x_f / 10 are reported;
3. ANDES' eigenvalue analysis (EIG) at the load-flow point: all eigenvalues, and the
   electromechanical modes (0.1-2.5 Hz, rotor states dominant) with their participation
   factors;
4. the model data ANDES used after its conversions and corrections, its initial values
   and limiter flags at t = 0, and every warning ANDES logged;
5. the wall time of ``TDS.run()`` for the first IEEE 14 scenario at the check step (median
   of three processes ``reference_full.py --time-case``) and of those whole processes.

``--variants`` runs the IEEE 14 variants (``VARIANT_SYSTEMS``, modified copies of its DYR
file) instead, into ``runtime/cases/reference/andes/variants``; ``--update --system S``
replaces only the entries of systems S in the committed reference.

Writes into ``--out`` (default ``runtime/cases/reference/andes/full``), only after every
check has passed; otherwise exits 1 naming the failed check and writes nothing. A partial
run (``--system``, ``--only``, ``--no-timing``) needs ``--out``, so that the committed
reference is never replaced by a partial one. Everything but the timing is deterministic.

The generated ANDES code goes to ``.pycode/`` beside this script; no log file is written.
"""

from __future__ import annotations

import os

# One BLAS thread: the eigen-decomposition is then bit-reproducible, and the machine is
# shared. Must be set before numpy is imported (by ``reference`` below).
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"
# As in reference.py: any matplotlib cache stays inside this folder.
os.environ.setdefault(
    "MPLCONFIGDIR", str(os.path.join(os.path.dirname(__file__), ".pycode", "mpl"))
)

import argparse  # noqa: E402
import json  # noqa: E402
import logging  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from dataclasses import dataclass, field  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import andes  # noqa: E402
import numpy as np  # noqa: E402
import psutil  # noqa: E402
import reference as ref  # noqa: E402
import scipy  # noqa: E402
import scipy.sparse as sps  # noqa: E402
import scipy.sparse.linalg as spla  # noqa: E402
import yaml  # noqa: E402
from reference import CheckFailed, check, write_csv  # noqa: E402

REPO = HERE.parents[2]
DEFAULT_CASES = REPO / "runtime" / "cases"
DEFAULT_OUT = REPO / "runtime" / "cases" / "reference" / "andes" / "full"
# --variants: the IEEE 14 system with one option the stock DYR does not use (below).
VARIANTS_OUT = REPO / "runtime" / "cases" / "reference" / "andes" / "variants"
PYCODE = HERE / ".pycode"

# --------------------------------------------------------------------------------------
# Settings of the committed reference
# --------------------------------------------------------------------------------------

# Per system: (reference step, written to the CSV files; check step, 4 x that, the same
# scenario again for the step agreement). Kundur's exciters (EXDC2) run into their
# regulator limits during the fault; ANDES switches a limiter at step points, which makes
# the error first order in h there, hence the smaller step.
STEPS_S = {"ieee14": (1.25e-3, 5e-3), "kundur": (2.5e-4, 1e-3)}
# Per system: both steps are divided by this factor from the fault to FINE_AFTER_CLEAR_S
# after the clearing. IEEE 14's EXST1 (machine 2) swings its field voltage to about 28 p.u.
# in the fault, switching its limits at step points; at the system's steps its E_fd
# differs by 0.06 p.u. between the two, at 1/32 of them by 6e-5 (the manifest's
# step_agreement_max_abs_diff). Kundur's EXDC2 regulators hit their limits in the fault
# too: at its steps alone its two runs differed by 6.5e-3 p.u. in E_fd at t = 1.1 s.
FINE_FACTOR = {"ieee14": 32, "kundur": 8}
# The variants of IEEE 14 (--variants) run at its steps.
for _v in (
    "ieee14_esst4b",
    "ieee14_st2cut_vc",
    "ieee14_ieeest_freq",
    "ieee14_ieeest_dvdt",
    "ieee14_st2cut_freq_dvdt",
):
    STEPS_S[_v] = STEPS_S["ieee14"]
    FINE_FACTOR[_v] = FINE_FACTOR["ieee14"]
T_END_S = 10.0
# The finer step's window runs from the fault to this long after the clearing (a multiple
# of every system's reference and check step).
FINE_AFTER_CLEAR_S = 0.2
OUTPUT_STEP_S = 0.01
NEWTON_TOL = ref.NEWTON_TOL  # 1e-10, largest Newton increment per step
PFLOW_TOL = ref.PFLOW_TOL  # 1e-12
REINIT_TOL = ref.REINIT_TOL  # 1e-12, max |g| after a post-event network solution
# The fault impedance is ANDES' Fault default (rf, xf; recorded from the loaded system);
# the informative sensitivity run divides xf by this factor.
X_F_SENSITIVITY_FACTOR = 10.0
EM_BAND_HZ = (0.1, 2.5)  # electromechanical modes
PF_LIST_MIN = 0.05  # participation factors listed by name for each mode
# An oscillatory mode in EM_BAND_HZ is electromechanical when the rotor states (GENROU
# delta, omega) hold at least this share of its (per-mode normalized) participation.
ROTOR_PARTICIPATION_MIN = 0.5
TIMING_RUNS = 3
# Extra output rows: the check step's points within this many check steps of each event.
EVENT_NEIGHBOURHOOD_STEPS = 4

# Checks (fail the run when violated).
# Sanity limits of |h - 4h| over the output times and the machines. The absolute angle
# is not checked: it integrates the common (centre-of-inertia) frequency, whose small
# step differences add up over the run; its difference is reported all the same.
STEP_LIMIT = {
    "delta_coi": 0.1,  # deg
    "omega": 1e-4,  # p.u.
    "efd": 0.2,  # p.u. (EXST1 of machine 2 reaches about 28 p.u. in the fault)
    "pm": 5e-3,  # p.u. (system base)
    "vt": 5e-3,  # p.u.
}
MAX_SEPARATION_DEG = 120.0

SYSTEMS = {
    "ieee14": ("reference/ieee14.raw", "reference/ieee14.dyr"),
    "kundur": ("kundur/kundur.raw", "kundur/kundur_full.dyr"),
}
# Modified copies of ieee14.dyr (runtime/cases/README.md says what each changes), one option
# each that the stock files do not use; made with --variants into VARIANTS_OUT.
VARIANT_SYSTEMS = {
    # machine 6's ESST3A replaced by an ESST4B with KIR = 0 and KIM = 0 (proportional PIs)
    "ieee14_esst4b": ("ieee14/ieee14.raw", "ieee14/ieee14_esst4b.dyr"),
    # machine 2's ST2CUT with VCU = 0.05, VCL = -0.1 (ANDES: relative to the rest voltage)
    "ieee14_st2cut_vc": ("ieee14/ieee14.raw", "ieee14/ieee14_st2cut_vc.dyr"),
    # machine 3's IEEEST with ICS = 2 (bus frequency deviation, ANDES' BusFreq), KS = 20
    "ieee14_ieeest_freq": ("ieee14/ieee14.raw", "ieee14/ieee14_ieeest_freq.dyr"),
    # machine 3's IEEEST with ICS = 6 (dV/dt of the bus voltage, ANDES' Derivative)
    "ieee14_ieeest_dvdt": ("ieee14/ieee14.raw", "ieee14/ieee14_ieeest_dvdt.dyr"),
    # machine 2's ST2CUT with ICS1 = 2 (bus frequency deviation) and ICS2 = 6 (dV/dt of
    # the bus voltage), K2 = 3e-4, T2 = 1
    "ieee14_st2cut_freq_dvdt": ("ieee14/ieee14.raw", "ieee14/ieee14_st2cut_freq_dvdt.dyr"),
}
# Systems whose CSV files also carry the stabilizer output of each machine (the "vs"
# quantity below).
STABILIZER_OUTPUT_SYSTEMS = (
    "ieee14_ieeest_freq",
    "ieee14_ieeest_dvdt",
    "ieee14_st2cut_freq_dvdt",
)
MAIN_SYSTEMS = tuple(SYSTEMS)
SYSTEMS.update(VARIANT_SYSTEMS)

# (name, unit, description) of the per-machine columns, in CSV order.
QUANTITIES = (
    (
        "delta",
        "deg",
        "rotor angle as ANDES integrates it (GENROU.delta), in the frame rotating at the "
        "nominal frequency whose zero is that of the load-flow bus angles (the slack bus "
        "angle of the RAW file); not wrapped",
    ),
    (
        "delta_coi",
        "deg",
        "rotor angle minus the centre-of-inertia angle sum_i M_i delta_i / sum_i M_i, "
        "M_i = 2 H_i MBASE_i / base_mva (ANDES GENROU.M, system base)",
    ),
    ("omega", "pu", "rotor speed, 1.0 = frequency_hz (ANDES GENROU.omega)"),
    (
        "efd",
        "pu",
        "field voltage E_fd = ANDES GENROU.vf = the exciter output, in the machine's "
        "per unit on the air-gap-line (X_ad I_fd) base: E_fd = 1 gives 1 p.u. open-circuit "
        "terminal voltage on the air-gap line; independent of the MVA base",
    ),
    (
        "pm",
        "pu",
        "mechanical torque P_m = ANDES GENROU.tm (the governor output), per unit on the "
        "SYSTEM base (base_mva), not the machine base: the governors' power parameters are "
        "converted by ANDES (model data); ANDES' swing equation is M d omega/dt = tm - te "
        "- D (omega - 1), so tm is a torque; at t = 0 it equals the air-gap power",
    ),
    ("vt", "pu", "terminal (generator bus) voltage magnitude"),
    (
        "vs",
        "pu",
        "stabilizer output v_s into the exciter (ANDES IEEEST/ST2CUT.vsout; 0 for a machine "
        "without a stabilizer); only in the CSV files of the systems of "
        "STABILIZER_OUTPUT_SYSTEMS (reference_full.py)",
    ),
)


@dataclass(frozen=True)
class Scenario:
    name: str
    system: str
    fault_bus: int
    t_fault: float
    t_clear: float
    open_branch: tuple[int, int, str] | None  # (FROM, TO, CKT) as in the RAW branch data
    description: str
    t_end: float = T_END_S
    # The finer step's window ends this long after the clearing (fine_window).
    fine_after_clear: float = FINE_AFTER_CLEAR_S


SCENARIOS = (
    Scenario(
        name="kundur_bus7_cleared",
        system="kundur",
        fault_bus=7,
        t_fault=1.0,
        t_clear=1.1,
        open_branch=None,
        description="three-phase fault at load bus 7, cleared after 100 ms, no branch opened",
    ),
    Scenario(
        name="kundur_bus7_open_7-8#1",
        system="kundur",
        fault_bus=7,
        t_fault=1.0,
        t_clear=1.1,
        open_branch=(7, 8, "1"),
        description="three-phase fault at load bus 7, cleared after 100 ms by opening "
        "circuit 1 of the tie line 7-8 (three circuits)",
    ),
    Scenario(
        name="ieee14_bus4_cleared",
        system="ieee14",
        fault_bus=4,
        t_fault=1.0,
        t_clear=1.1,
        open_branch=None,
        description="three-phase fault at load bus 4, cleared after 100 ms, no branch opened",
    ),
    Scenario(
        name="ieee14_bus4_open_2-4",
        system="ieee14",
        fault_bus=4,
        t_fault=1.0,
        t_clear=1.1,
        open_branch=(2, 4, "1"),
        description="three-phase fault at load bus 4, cleared after 100 ms by opening line 2-4",
    ),
)
TIMED_SCENARIO = "ieee14_bus4_cleared"
VARIANT_SCENARIOS = (
    Scenario(
        name="ieee14_esst4b_bus4_cleared",
        system="ieee14_esst4b",
        fault_bus=4,
        t_fault=1.0,
        t_clear=1.1,
        open_branch=None,
        description="as ieee14_bus4_cleared, machine 6 with an ESST4B (KIR = 0, KIM = 0)",
    ),
    Scenario(
        name="ieee14_st2cut_vc_bus4_cleared",
        system="ieee14_st2cut_vc",
        fault_bus=4,
        t_fault=1.0,
        t_clear=1.1,
        open_branch=None,
        description="as ieee14_bus4_cleared, machine 2's ST2CUT with VCU = 0.05, VCL = -0.1",
        # The cutoff above v_t0 + VCU releases at about 1.81 s, where E_fd's rate jumps;
        # ANDES switches it at a step point, an error of up to a step times that jump.
        fine_after_clear=1.0,
    ),
    Scenario(
        name="ieee14_ieeest_freq_bus4_cleared",
        system="ieee14_ieeest_freq",
        fault_bus=4,
        t_fault=1.0,
        t_clear=1.1,
        open_branch=None,
        description="as ieee14_bus4_cleared, machine 3's IEEEST with ICS = 2 (bus frequency "
        "deviation) and KS = 20",
    ),
    Scenario(
        name="ieee14_ieeest_dvdt_bus4_cleared",
        system="ieee14_ieeest_dvdt",
        fault_bus=4,
        t_fault=1.0,
        t_clear=1.1,
        open_branch=None,
        description="as ieee14_bus4_cleared, machine 3's IEEEST with ICS = 6 (dV/dt of the "
        "bus voltage)",
    ),
    Scenario(
        name="ieee14_st2cut_freq_dvdt_bus4_cleared",
        system="ieee14_st2cut_freq_dvdt",
        fault_bus=4,
        t_fault=1.0,
        t_clear=1.1,
        open_branch=None,
        description="as ieee14_bus4_cleared, machine 2's ST2CUT with ICS1 = 2 (bus frequency "
        "deviation) and ICS2 = 6 (dV/dt of the bus voltage), K2 = 3e-4, T2 = 1",
    ),
)


# --------------------------------------------------------------------------------------
# ANDES' log: warnings are collected (and recorded), nothing is printed or written.
# --------------------------------------------------------------------------------------


class _Collector(logging.Handler):
    def __init__(self) -> None:
        super().__init__(level=logging.WARNING)
        self.records: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.records.append(f"{record.levelname}: {record.getMessage()}")


COLLECTOR = _Collector()


def take_warnings() -> list[str]:
    out = list(dict.fromkeys(COLLECTOR.records))  # unique, in order
    COLLECTOR.records.clear()
    return out


# --------------------------------------------------------------------------------------
# RAW data the ANDES system is checked against (generator order, ZSORCE, Q limits,
# branch circuits).
# --------------------------------------------------------------------------------------


@dataclass
class RawGen:
    bus: int
    gid: str
    qt: float
    qb: float
    mbase: float
    zr: float
    zx: float


@dataclass
class RawFull:
    base_mva: float
    frequency_hz: float
    bus_v: dict[int, float]
    bus_angle_deg: dict[int, float]
    generators: list[RawGen] = field(default_factory=list)
    branches: list[tuple[int, int, str, float, float]] = field(default_factory=list)


def read_raw_full(path: Path) -> RawFull:
    base = ref.read_raw(path)
    raw = RawFull(base.base_mva, base.frequency_hz, base.bus_v, base.bus_angle_deg)
    lines = path.read_text().splitlines()
    section = "bus"
    for n, line in enumerate(lines[3:], start=4):
        s = line.strip()
        if s.startswith("0 /") or s == "0":
            low = line.lower()
            section = (
                "gen"
                if "begin generator" in low
                else "branch"
                if "begin branch" in low
                else "other"
            )
            continue
        if s == "Q":
            break
        if section not in ("gen", "branch"):
            continue
        f = ref._fields(line)
        try:
            if section == "gen":
                raw.generators.append(
                    RawGen(
                        bus=int(f[0]),
                        gid=f[1].strip(),
                        qt=float(f[4]),
                        qb=float(f[5]),
                        mbase=float(f[8]),
                        zr=float(f[9]),
                        zx=float(f[10]),
                    )
                )
            else:
                raw.branches.append((int(f[0]), int(f[1]), f[2].strip(), float(f[3]), float(f[4])))
        except (IndexError, ValueError) as e:
            raise CheckFailed(f"{path}:{n}: cannot read {section} record: {e}") from e
    check(
        [(g.bus, g.gid) for g in raw.generators] == base.generators,
        f"{path}: generator records read twice differently",
    )
    return raw


# --------------------------------------------------------------------------------------
# ANDES set-up
# --------------------------------------------------------------------------------------


def load_system(
    cases: Path, system: str, sc: Scenario | None = None, x_f_factor: float = 1.0
) -> tuple[Any, str | None]:
    raw_name, dyr_name = SYSTEMS[system]
    ss = andes.load(
        str(cases / raw_name),
        addfile=str(cases / dyr_name),
        default_config=True,
        no_output=True,
        pycode_path=str(PYCODE),
        setup=False,
    )
    check(ss is not None, f"ANDES could not read {raw_name} + {dyr_name}")
    n_file_toggles = ss.Toggle.n
    opened = None
    if sc is not None:
        fault = {"bus": sc.fault_bus, "tf": sc.t_fault, "tc": sc.t_clear}
        if x_f_factor != 1.0:
            fault["xf"] = float(ss.Fault.xf.default) / x_f_factor
        ss.add("Fault", fault)  # otherwise rf, xf: ANDES' defaults
        if sc.open_branch is not None:
            opened = line_idx(ss, cases / raw_name, sc.open_branch)
            ss.add("Toggle", {"model": "Line", "dev": opened, "t": sc.t_clear})
    ss.setup()
    # The DYR files end with Toggle records (a line-trip example): disabled here, the
    # scenarios define their own events.
    for i in range(n_file_toggles):
        ss.Toggle.u.v[i] = 0.0
    return ss, opened


def fault_impedance(ss: Any) -> tuple[float, float]:
    """(r_f, x_f) of the scenario's Fault, system p.u."""
    check(ss.Fault.n == 1, f"{ss.Fault.n} Fault devices")
    return float(ss.Fault.rf.v[0]), float(ss.Fault.xf.v[0])


def line_idx(ss: Any, raw_path: Path, branch: tuple[int, int, str]) -> str:
    """ANDES names the RAW branch records Line_1, Line_2, ... in file order (transformers
    follow); it keeps no circuit id. The k-th branch record is the k-th Line, checked by
    its buses, r and x."""
    raw = read_raw_full(raw_path)
    a, b, ckt = branch
    hits = [k for k, (f, t, c, _, _) in enumerate(raw.branches) if (f, t, c) == (a, b, ckt)]
    check(len(hits) == 1, f"branch {a}-{b} circuit {ckt}: {len(hits)} RAW records")
    k = hits[0]
    _, _, _, r, x = raw.branches[k]
    line = ss.Line
    check(
        int(line.bus1.v[k]) == a
        and int(line.bus2.v[k]) == b
        and math.isclose(float(line.r.v[k]), r, rel_tol=1e-12)
        and math.isclose(float(line.x.v[k]), x, rel_tol=1e-12),
        f"ANDES Line {line.idx.v[k]} is not RAW branch {a}-{b} circuit {ckt}",
    )
    return str(line.idx.v[k])


def configure(ss: Any, step: float, t_end: float) -> None:
    class _End:  # reference.configure reads t_end from its scenario
        pass

    end = _End()
    end.t_end = t_end
    ref.configure(ss, end, step)


def machine_order(ss: Any, raw: RawFull) -> list[int]:
    """Positions in ANDES' GENROU arrays of the RAW generators, in RAW order."""
    buses = [int(b) for b in ss.GENROU.bus.v]
    check(len(set(buses)) == len(buses), "two GENROU at one bus")
    order = []
    for g in raw.generators:
        check(g.bus in buses, f"no GENROU for the generator at bus {g.bus}")
        order.append(buses.index(g.bus))
    check(len(order) == ss.GENROU.n, "GENROU records without a RAW generator")
    return order


# --------------------------------------------------------------------------------------
# Time-domain runs
# --------------------------------------------------------------------------------------


def resolve_dae(ss: Any) -> tuple[int, float]:
    """Consistent post-event values: solve the algebraic equations g = 0 together with the
    equations f_z = 0 of the states with a zero time constant (Tf = 0, algebraic in
    effect) for y and those states, the other states held, by Newton's method; then f is
    evaluated there (the trapezoid's f0 of the next step). Returns (iterations, final
    max of |g| and |f_z|).

    The zero-time-constant states matter: ANDES integrates them with the trapezoid's
    0 = f + f0, so a step that starts from f0 != 0 (a post-event f evaluated with those
    states held) makes them alternate, f = -f0, f0, ... for the rest of the run; the
    stock pre-event f0 is 0 for them.

    A zero-time-constant state whose own equation does not contain it (ANDES' second-order
    filter with both time constants zero, e.g. IEEEST's F1 with A1 = A2 = 0: 0 = u - y with
    y a state) is a constraint on another state: that state (the only one with a
    time constant in the equation, or of those the one of the same block) is solved for
    instead, i.e. the filter's output follows its input across the event, as the
    pass-through it is."""
    dae = ss.dae
    tds = ss.TDS
    models = ss.exist.pflow_tds
    z, unknown = zero_tc_unknowns(ss)
    n, m = dae.n, dae.m

    def residual() -> np.ndarray:
        return np.concatenate([np.asarray(dae.f).ravel()[z], np.asarray(dae.g).ravel()])

    def sp(mat: Any, shape: tuple[int, int]) -> Any:
        return sps.csc_matrix(
            (
                np.asarray(mat.V).ravel(),
                (np.asarray(mat.I).ravel().astype(int), np.asarray(mat.J).ravel().astype(int)),
            ),
            shape=shape,
        )

    tds.fg_update(models=models)
    r = residual()
    r_max = float(np.max(np.abs(r)))
    iterations = 0
    while r_max > REINIT_TOL:
        check(iterations < 50, f"post-event re-solution at t={dae.t}: residual {r_max:.3e}")
        ss.j_update(models=models, info="post-event re-solution")
        fx, fy = sp(dae.fx, (n, n)), sp(dae.fy, (n, m))
        gx, gy = sp(dae.gx, (m, n)), sp(dae.gy, (m, m))
        jac = sps.bmat([[fx[z][:, unknown], fy[z]], [gx[:, unknown], gy]], format="csc")
        inc = spla.spsolve(jac, r)
        check(bool(np.isfinite(inc).all()), f"post-event re-solution at t={dae.t}: singular")
        dae.x[unknown] -= inc[: len(z)]
        dae.y -= inc[len(z) :]
        ss.vars_to_models()
        tds.fg_update(models=models)
        r = residual()
        r_max = float(np.max(np.abs(r)))
        iterations += 1
    return iterations, r_max


def _block_of(x_name: str) -> tuple[str, str]:
    """(block, device) of an ANDES state name "<block>_<var> <Model> <device>"."""
    var, _, device = x_name.partition(" ")
    return var.rsplit("_", 1)[0], device


def zero_tc_unknowns(ss: Any) -> tuple[np.ndarray, np.ndarray]:
    """The zero-time-constant states (equations) and the states solved for with them in
    the post-event re-solution (see resolve_dae)."""
    dae = ss.dae
    tf = np.asarray(dae.Tf)
    z = np.flatnonzero(tf == 0.0)
    ss.j_update(models=ss.exist.pflow_tds, info="zero-time-constant structure")
    fx = sps.csc_matrix(
        (
            np.asarray(dae.fx.V).ravel(),
            (np.asarray(dae.fx.I).ravel().astype(int), np.asarray(dae.fx.J).ravel().astype(int)),
        ),
        shape=(dae.n, dae.n),
    ).tocsr()
    unknown = []
    for i in z:
        row = fx.getrow(i).toarray().ravel()
        if row[i] != 0.0:
            unknown.append(i)
            continue
        cand = [j for j in np.flatnonzero(row) if tf[j] != 0.0 and j not in unknown]
        if len(cand) > 1:
            # A bypassed block after a filter (IEEEST's F2 with A3..A6 = 0 reads F1_y, a
            # state once F1 filters): its own state is the one to solve for.
            block = _block_of(str(dae.x_name[i]))
            cand = [j for j in cand if _block_of(str(dae.x_name[j])) == block]
        check(
            len(cand) == 1,
            f"zero-time-constant state {dae.x_name[i]} without itself in its equation: "
            f"candidates {[dae.x_name[j] for j in cand]}",
        )
        unknown.append(cand[0])
    return z, np.asarray(unknown, dtype=int)


@dataclass
class Run:
    t: np.ndarray
    q: dict[str, np.ndarray]  # quantity -> (output times, machines), RAW order; angles rad
    n_steps: int
    max_newton_iterations: int
    events: list[dict[str, Any]]
    init_s: float
    wall_s: float
    warnings: list[str]
    fault_rx: tuple[float, float]
    zero_tc_states: list[str]
    zero_tc_f_max_after_events: float


def output_times(sc: Scenario) -> np.ndarray:
    """The uniform grid plus the check step's points next to each event."""
    grid = np.arange(0.0, sc.t_end + OUTPUT_STEP_S / 2, OUTPUT_STEP_S)
    extra = [
        te + k * STEPS_S[sc.system][1]
        for te in (sc.t_fault, sc.t_clear)
        for k in range(-EVENT_NEIGHBOURHOOD_STEPS, EVENT_NEIGHBOURHOOD_STEPS + 1)
    ]
    return np.unique(np.round(np.concatenate([grid, extra]), 10))


def fine_window(sc: Scenario) -> tuple[float, float]:
    """The window of the finer step: from the fault to ``sc.fine_after_clear`` after the
    clearing."""
    return sc.t_fault, sc.t_clear + sc.fine_after_clear


def step_at(t: float, step: float, fine: int, window: tuple[float, float]) -> float:
    """The step that starts at ``t``: ``step / fine`` inside ``window``, else ``step``."""
    lo, hi = window
    return step / fine if lo - 1e-9 <= t < hi - 1e-9 else step


def simulate(
    cases: Path,
    sc: Scenario,
    step: float,
    raw: RawFull,
    reinit: bool = True,
    x_f_factor: float = 1.0,
    fine: int = 1,
) -> Run:
    """``fine`` > 1: the step is ``step / fine`` within :func:`fine_window` (the window's
    ends are multiples of ``step``), so that every step ends on the grid of its size."""
    window = fine_window(sc)
    ss, _ = load_system(cases, sc.system, sc, x_f_factor=x_f_factor)
    configure(ss, step, sc.t_end)
    check(bool(ss.PFlow.run()), f"{sc.name}: load flow did not converge")
    order = machine_order(ss, raw)
    g = ss.GENROU
    fault_rx = fault_impedance(ss)

    # Step boundaries at each event time t and t -/+ h (ANDES: t -/+ 1e-4 s), so that the
    # steps stay on the k * h grid.
    stock_store = ss.store_switch_times

    def store_switch_times(models: Any, eps: float = step) -> Any:
        return stock_store(models, eps=step)

    ss.store_switch_times = store_switch_times

    def fixed_calc_h(tds: Any) -> None:
        if tds.converged:
            # The step ends on the grid of its own size (k * h), so that rounding in the
            # accumulated time does not carry over a change of step size.
            t_now = float(tds.system.dae.t)
            h = step_at(t_now, step, fine, window)
            tds.deltat = (math.floor(t_now / h + 0.5) + 1) * h - t_now
        else:
            tds.deltat = 0
            tds.busted = True
            tds.err_msg = f"Newton did not converge at t={tds.system.dae.t} with h={step}"

    stock_set_method = ss.TDS.set_method

    def set_method(name: str = "trapezoid") -> None:
        stock_set_method(name)
        ss.TDS.method.calc_h = fixed_calc_h

    ss.TDS.set_method = set_method

    # ANDES clips a step that would pass the next switch time or the end time; as t
    # accumulates rounding error, a step can also end a few ulps short of it, leaving a
    # step of ~1e-12 s after. Such a step ends on that time instead (at most 1e-9 s longer
    # than h).
    stock_calc_h = ss.TDS.calc_h

    def calc_h(resume: bool = False) -> float:
        stock_calc_h(resume=resume)
        tds = ss.TDS
        targets = [float(tds.config.tf)]  # the end time likewise
        if tds._switch_idx < ss.n_switches:
            targets.append(float(ss.switch_times[tds._switch_idx]))
        for t_s in targets:
            if 0.0 < t_s - (float(ss.dae.t) + tds.h) < 1e-9:
                tds.h = t_s - float(ss.dae.t)
                break
        return tds.h

    ss.TDS.calc_h = calc_h

    newton: list[int] = []
    chatter: list[float] = []
    stock_itm_step = ss.TDS.itm_step

    def itm_step() -> bool:
        ok = bool(stock_itm_step())
        newton.append(int(ss.TDS.niter))
        if ss.TDS.chatter and not chatter:
            chatter.append(float(ss.dae.t))
        return ok

    ss.TDS.itm_step = itm_step

    event_times = sorted({sc.t_fault, sc.t_clear})
    events: list[dict[str, Any]] = []
    stock_do_switch = ss.TDS.do_switch
    zero_f_after: list[float] = []

    def post_event_values() -> dict[str, Any]:
        y = ss.dae.y
        return {
            "efd_pu": [float(y[g.vf.a[i]]) for i in order],
            "pm_pu": [float(y[g.tm.a[i]]) for i in order],
            "vt_pu": [float(y[g.v.a[i]]) for i in order],
            "fault_bus_v_pu": float(y[ss.Bus.v.a[ss.Bus.idx2uid(sc.fault_bus)]]),
        }

    def do_switch() -> bool:
        switched = bool(stock_do_switch())
        t_now = float(ss.dae.t)
        if switched and any(abs(t_now - te) < 1e-12 for te in event_times):
            entry: dict[str, Any] = {"t": t_now}
            if reinit:
                iterations, r_max = resolve_with_impulses(ss)
                entry.update({"iterations": iterations, "residual_max": r_max})
                entry.update(post_event_values())
            events.append(entry)
        return switched

    ss.TDS.do_switch = do_switch

    # Watch the zero-time-constant states' f after the events (should stay ~0).
    zmask = None
    stock_store_ts = ss.dae.store

    def store() -> None:
        stock_store_ts()
        if zmask is not None and len(zmask) and float(ss.dae.t) > sc.t_fault:
            zero_f_after.append(float(np.max(np.abs(np.asarray(ss.dae.f)[zmask]))))

    ss.dae.store = store

    t0 = time.perf_counter()
    ss.TDS.init()
    init_s = time.perf_counter() - t0
    check(bool(ss.TDS.initialized), f"{sc.name}: TDS initialization failed")
    # TDS.run() after TDS.init() resumes at t = h (ANDES' run() solves t = 0 itself only
    # when it initializes); the initial point is stored here instead.
    ss.dae.store()
    zmask = np.flatnonzero(np.asarray(ss.dae.Tf) == 0.0)
    zero_names = [str(ss.dae.x_name[i]) for i in zmask]
    t0 = time.perf_counter()
    ok = ss.TDS.run()
    wall = time.perf_counter() - t0
    label = (
        f"{sc.name} (h={step:g}{f'/{fine}' if fine > 1 else ''}{'' if reinit else ', stock events'}"
        + (f", x_f/{x_f_factor:g})" if x_f_factor != 1.0 else ")")
    )
    check(bool(ok), f"{label}: ANDES TDS failed: {ss.TDS.err_msg}")
    check(
        not chatter,
        f"{label}: ANDES detected chattering at t={chatter} (step accepted without convergence)",
    )
    check(abs(float(ss.dae.t) - sc.t_end) < 1e-9, f"{label}: stopped at t={ss.dae.t}")
    check(
        [e["t"] for e in events] == event_times,
        f"{label}: events handled at {[e['t'] for e in events]}, expected {event_times}",
    )
    if sc.open_branch is not None:
        check_connected(ss, label)
    ts_t = np.asarray(ss.dae.ts.t)
    ts_x = np.asarray(ss.dae.ts.x)
    ts_y = np.asarray(ss.dae.ts.y)
    steps = np.diff(ts_t)
    want = np.asarray([step_at(float(t), step, fine, window) for t in ts_t[:-1]])
    check(
        float(np.abs(steps - want).max()) < 1e-9,
        f"{label}: steps between {steps.min()} and {steps.max()} s, not h = {step} s"
        + (f" (h / {fine} from {window[0]:g} s to {window[1]:g} s)" if fine > 1 else ""),
    )
    grid = output_times(sc)
    pos = np.searchsorted(ts_t, grid - 1e-9).clip(0, len(ts_t) - 1)
    off = np.abs(ts_t[pos] - grid)
    check(
        float(off.max()) < 1e-9,
        f"{label}: output time {grid[int(off.argmax())]} not a step point "
        f"({off.max():.2e} s off; steps near it: "
        f"{ts_t[max(pos[int(off.argmax())] - 2, 0) : pos[int(off.argmax())] + 2]})",
    )

    def cols(arr: np.ndarray, addr: Any) -> np.ndarray:
        a = np.asarray(addr)[order]
        return arr[pos][:, a]

    q = {
        "delta": cols(ts_x, g.delta.a),
        "omega": cols(ts_x, g.omega.a),
        "efd": cols(ts_y, g.vf.a),
        "pm": cols(ts_y, g.tm.a),
        "vt": cols(ts_y, g.v.a),
    }
    if sc.system in STABILIZER_OUTPUT_SYSTEMS:
        q["vs"] = stabilizer_outputs(ss, order, ts_y[pos])
    return Run(
        t=grid,
        q=q,
        n_steps=int(len(steps)),
        max_newton_iterations=max(newton),
        events=events,
        init_s=init_s,
        wall_s=wall,
        warnings=take_warnings(),
        fault_rx=fault_rx,
        zero_tc_states=zero_names,
        zero_tc_f_max_after_events=max(zero_f_after) if zero_f_after else 0.0,
    )


def stabilizer_outputs(ss: Any, order: list[int], y: np.ndarray) -> np.ndarray:
    """Each machine's stabilizer output vsout (IEEEST or ST2CUT) at the rows of ``y``
    (ANDES' algebraic values at the output times), machines in RAW order; 0 without one."""
    out = np.zeros((y.shape[0], len(order)))
    for k, j in enumerate(order):
        syn = str(ss.GENROU.idx.v[j])
        for name in ("IEEEST", "ST2CUT"):
            model = getattr(ss, name, None)
            if model is None:
                continue
            for i in range(model.n):
                if str(model.syn.v[i]) == syn:
                    out[:, k] = y[:, model.vsout.a[i]]
    return out


# The stabilizers' dV/dt inputs (ICS = 6): (model, its mode parameter, its ANDES
# Derivative, the first filter of that input). IEEEST has one input; ST2CUT two, each with
# its own Derivative of the same bus voltage (no remote bus here) and transducer lag.
DERIVATIVE_INPUTS = (
    ("IEEEST", "MODE", "dv", "F1"),
    ("ST2CUT", "MODE", "dv", "L1"),
    ("ST2CUT", "MODE2", "dv2", "L2"),
)


def derivative_inputs(ss: Any) -> list[tuple[Any, str, str, int, float]]:
    """Each stabilizer input with ICS = 6: (model, its Derivative's name, its first filter's
    name, device position, the Derivative's last input, i.e. the bus voltage at the end of
    the last step), for :func:`resolve_with_impulses`."""
    out = []
    for name, mode, dv, first in DERIVATIVE_INPUTS:
        m = getattr(ss, name, None)
        if m is None or m.n == 0:
            continue
        for i in range(m.n):
            if float(getattr(m, mode).v[i]) == 6.0:
                out.append((m, dv, first, i, float(getattr(m, dv)._v_mem[i, -1])))
    return out


def apply_impulse(ss: Any, m: Any, first: str, i: int, du: float) -> None:
    """The impulse du delta(t) into the first filter of a dV/dt input: IEEEST's F1 (ANDES
    Lag2ndOrd, T2 x' = u - y - T1 x, y' = x; T1 = A1, T2 = A2) jumps by du / A2 in its x
    (A2 > 0) or by du / A1 in its output y (A2 = 0); ST2CUT's transducer L1 or L2 (ANDES
    Lag, T y' = K u - y) by K du / T in its output y (T > 0)."""
    if first == "F1":
        a1, a2 = float(m.A1.v[i]), float(m.A2.v[i])
        check(a1 > 0 or a2 > 0, "IEEEST ICS = 6 with A1 = A2 = 0: F1 must filter")
        if a2 > 0:
            ss.dae.x[m.F1_x.a[i]] += du / a2
        else:
            ss.dae.x[m.F1_y.a[i]] += du / a1
        return
    n = first[1]
    k, t = float(getattr(m, f"K{n}").v[i]), float(getattr(m, f"T{n}").v[i])
    check(t > 0, f"ST2CUT ICS = 6 with a zero transducer time constant ({first})")
    ss.dae.x[getattr(m, f"{first}_y").a[i]] += k * du / t


def resolve_with_impulses(ss: Any) -> tuple[int, float]:
    """resolve_dae after an event, with a stabilizer's dV/dt (ICS = 6) across the event as
    its continuous-time derivative: the jump du of the bus voltage is the impulse du
    delta(t), which the input's first filter turns into a jump (:func:`apply_impulse`:
    IEEEST's F1, ST2CUT's transducer lag); then the Derivative restarts from the
    post-event voltage (memory = the value, output 0, as ANDES starts it at t = 0), and the
    run goes on with ANDES's backward difference. ANDES itself would take the difference
    across the jump at the re-solved post-event point, du / h_before, which its
    trapezoidal rule weighs by h_after / 2: the fraction h_after / (2 h_before) of the
    impulse (1/64 at the fault here, where the step becomes 32 times finer, 1/2 at the
    clearing); a difference over the post-event step instead is a spike of du / h that
    the re-solution cannot bring below REINIT_TOL at the finer step (3.6e-12 at the
    fault). The jump is applied until the voltage no longer moves (it does not reach the
    voltage algebraically here: one round). Without a stabilizer input of ICS = 6 this is
    resolve_dae."""
    devices = derivative_inputs(ss)
    if not devices:
        return resolve_dae(ss)
    derivs = {(id(m), dv): getattr(m, dv) for m, dv, _, _, _ in devices}
    stock = {key: d.check_var for key, d in derivs.items()}

    def restarter(d: Any) -> Any:
        def restarted(dae_t: float, *args: Any, **kwargs: Any) -> None:
            d.t[:] = dae_t
            d._v_mem[:] = d.u.v[:, None]
            d.v[:] = 0.0

        return restarted

    for d in derivs.values():
        d.check_var = restarter(d)
    try:
        applied = {(id(m), dv, i): u for m, dv, _, i, u in devices}
        iterations, r_max = 0, 0.0
        for _ in range(10):
            it, r_max = resolve_dae(ss)
            iterations += it
            moved = False
            for m, dv, first, i, _ in devices:
                key = (id(m), dv, i)
                du = float(getattr(m, dv).u.v[i]) - applied[key]
                if du == 0.0:
                    continue
                moved = True
                applied[key] += du
                apply_impulse(ss, m, first, i, du)
            if not moved:
                break
            ss.vars_to_models()
        else:
            check(False, f"dV/dt impulse at t={ss.dae.t}: the voltage keeps moving")
    finally:
        for key, d in derivs.items():
            d.check_var = stock[key]
    return iterations, r_max


def check_connected(ss: Any, label: str) -> None:
    """Every bus reachable from the first over the in-service lines (at t_end)."""
    buses = [int(b) for b in ss.Bus.idx.v]
    adj: dict[int, set[int]] = {b: set() for b in buses}
    for b1, b2, u in zip(ss.Line.bus1.v, ss.Line.bus2.v, ss.Line.u.v, strict=True):
        if float(u) == 1.0:
            adj[int(b1)].add(int(b2))
            adj[int(b2)].add(int(b1))
    seen, todo = {buses[0]}, [buses[0]]
    while todo:
        for nb in adj[todo.pop()] - seen:
            seen.add(nb)
            todo.append(nb)
    check(len(seen) == len(buses), f"{label}: network split after the branch opening")


def derived(run: Run, m_sys: np.ndarray) -> dict[str, np.ndarray]:
    delta = run.q["delta"]
    coi = delta @ m_sys / m_sys.sum()
    return {
        "delta": np.degrees(delta),
        "delta_coi": np.degrees(delta - coi[:, None]),
        "omega": run.q["omega"],
        "efd": run.q["efd"],
        "pm": run.q["pm"],
        "vt": run.q["vt"],
        **({"vs": run.q["vs"]} if "vs" in run.q else {}),
    }


def max_diff(a: Run, b: Run, m_sys: np.ndarray, buses: list[int]) -> dict[str, Any]:
    da, db = derived(a, m_sys), derived(b, m_sys)
    out = {}
    for name, _, _ in QUANTITIES:
        if name not in da:
            continue
        d = np.abs(da[name] - db[name])
        per_machine = d.max(axis=0)
        k = int(per_machine.argmax())
        out[name] = {
            "max": float(per_machine.max()),
            "machine_bus": buses[k],
            "t_s": float(a.t[int(d[:, k].argmax())]),
            "per_machine": {str(b): float(x) for b, x in zip(buses, per_machine, strict=True)},
        }
    return out


def stability(run: Run, m_sys: np.ndarray, sc: Scenario) -> dict[str, Any]:
    d = derived(run, m_sys)
    coi = d["delta_coi"]
    sep = coi.max(axis=1) - coi.min(axis=1)
    early = (run.t >= sc.t_fault) & (run.t <= sc.t_fault + 2.0)
    late = run.t >= sc.t_end - 2.0
    pp_early = coi[early].max(axis=0) - coi[early].min(axis=0)
    pp_late = coi[late].max(axis=0) - coi[late].min(axis=0)
    return {
        "max_separation_deg": float(sep.max()),
        "separation_at_t0_deg": float(sep[0]),
        "peak_to_peak_delta_coi_deg_first_2_s_from_fault": [float(x) for x in pp_early],
        "peak_to_peak_delta_coi_deg_last_2_s": [float(x) for x in pp_late],
        "decay_ratio_late_over_early": float((pp_late / pp_early).max()),
        "omega_at_t_end_pu": [float(x) for x in run.q["omega"][-1]],
    }


def trajectory_rows(
    run: Run, m_sys: np.ndarray, buses: list[int]
) -> tuple[list[str], list[list[str]]]:
    d = derived(run, m_sys)
    names = [name for name, _, _ in QUANTITIES if name in d]
    header = ["t"] + [f"{name}_{b}" for name in names for b in buses]
    rows = []
    for i, t in enumerate(run.t):
        row = [format(float(t), ".10g")]
        for name in names:
            row += [fmt(x) for x in d[name][i]]
        rows.append(row)
    return header, rows


def fmt(x: float) -> str:
    s = format(float(x), ".10g")
    return "0" if s == "-0" else s


# --------------------------------------------------------------------------------------
# Load flow
# --------------------------------------------------------------------------------------


def load_flow(cases: Path, system: str, raw: RawFull) -> tuple[dict[str, Any], Any]:
    ss, _ = load_system(cases, system)
    ss.PFlow.config.tol = PFLOW_TOL
    check(bool(ss.PFlow.run()), f"{system}: load flow did not converge")
    mismatch = float(abs(ss.PFlow.mis[-1]))
    check(mismatch < 1e-10, f"{system}: load-flow mismatch {mismatch:.3e}")
    warnings = take_warnings()
    bus = [int(b) for b in ss.Bus.idx.v]
    v = np.asarray(ss.Bus.v.v, dtype=float)
    ang = np.degrees(np.asarray(ss.Bus.a.v, dtype=float))
    flat, _ = load_system(cases, system)
    flat.PFlow.config.tol = PFLOW_TOL
    flat.Bus.config.flat_start = 1
    check(bool(flat.PFlow.run()), f"{system}: flat-start load flow did not converge")
    flat_dv = float(np.abs(np.asarray(flat.Bus.v.v, dtype=float) - v).max())
    flat_da = float(np.abs(np.degrees(np.asarray(flat.Bus.a.v, dtype=float)) - ang).max())
    check(
        flat_dv < 1e-9 and flat_da < 1e-7,
        f"{system}: flat start differs by {flat_dv:.2e} p.u., {flat_da:.2e} deg",
    )
    gens: dict[int, tuple[float, float]] = {}
    for model in (ss.PV, ss.Slack):
        for b, p, qv in zip(model.bus.v, model.p.v, model.q.v, strict=True):
            gens[int(b)] = (float(p), float(qv))
    check(
        sorted(gens) == sorted(g.bus for g in raw.generators),
        f"{system}: ANDES generators {sorted(gens)} differ from the RAW's",
    )
    q_outside = []
    for k, g in enumerate(raw.generators):
        q_mvar = gens[g.bus][1] * raw.base_mva
        if q_mvar > g.qt + 1e-9 or q_mvar < g.qb - 1e-9:
            q_outside.append(
                {
                    "machine": k + 1,
                    "bus": g.bus,
                    "q_mvar": q_mvar,
                    "qmin_mvar": g.qb,
                    "qmax_mvar": g.qt,
                }
            )
    result = {
        "buses": [
            {"bus": b, "v_pu": float(v[k]), "angle_deg": float(ang[k])} for k, b in enumerate(bus)
        ],
        "generators": [
            {
                "machine": k + 1,
                "bus": g.bus,
                "id": g.gid,
                "p_pu": gens[g.bus][0],
                "q_pu": gens[g.bus][1],
            }
            for k, g in enumerate(raw.generators)
        ],
        "iterations": int(ss.PFlow.niter),
        "final_mismatch_pu": mismatch,
        "tolerance_pu": PFLOW_TOL,
        "max_abs_diff_to_raw_solution": {
            "v_pu": float(max(abs(v[k] - raw.bus_v[b]) for k, b in enumerate(bus))),
            "angle_deg": float(max(abs(ang[k] - raw.bus_angle_deg[b]) for k, b in enumerate(bus))),
        },
        "flat_start": {
            "iterations": int(flat.PFlow.niter),
            "max_abs_diff": {"v_pu": flat_dv, "angle_deg": flat_da},
        },
        "pv_reactive_limits_not_enforced_q_outside": q_outside,
    }
    take_warnings()  # the flat-start system's: the same file, read again
    return result, ss, warnings


# --------------------------------------------------------------------------------------
# The model data ANDES used
# --------------------------------------------------------------------------------------

CONTROL_MODELS = (
    "ESST3A",
    "ESST4B",
    "EXST1",
    "EXDC2",
    "TGOV1",
    "IEEEG1",
    "IEEEST",
    "ST2CUT",
)
DYR_MAP = yaml.safe_load((Path(andes.__file__).parent / "io" / "psse-dyr.yaml").read_text())


def _f(x: Any) -> Any:
    """A float for JSON; a non-finite value as its name (JSON has no NaN / Infinity)."""
    x = float(x)
    return x if math.isfinite(x) else str(x)


def _num(x: Any) -> Any:
    if isinstance(x, np.floating | float):
        return _f(x)
    if isinstance(x, np.integer | int):
        return int(x)
    if x is None:
        return None
    return str(x)


def device_dump(model: Any, i: int, ss: Any) -> dict[str, Any]:
    """Everything ANDES holds for device i of a model, after set-up and initialization."""
    from andes.core.param import NumParam

    params_input, params_used, other = {}, {}, {}
    for name, p in model.params.items():
        if name in ("idx", "name"):
            continue
        if isinstance(p, NumParam):
            vin = p.vin if getattr(p, "vin", None) is not None else p.v
            params_input[name] = _num(vin[i])
            params_used[name] = _num(p.v[i])
        else:
            other[name] = _num(p.v[i])
    services = {}
    for name, s in model.services.items():
        try:
            val = s.v[i] if np.ndim(s.v) else s.v
        except (TypeError, IndexError):
            continue
        if isinstance(val, complex | np.complexfloating):
            services[name] = [_f(np.real(val)), _f(np.imag(val))]
        elif isinstance(val, float | int | np.floating | np.integer):
            services[name] = _f(val)
    init = {}
    for name, var in list(model.states.items()) + list(model.algebs.items()):
        init[name] = _f(var.v[i])
    flags = {}
    for dname, d in model.discrete.items():
        for flag in d.export_flags:
            arr = getattr(d, flag)
            if np.ndim(arr) and len(arr) > i:
                flags[f"{dname}_{flag}"] = float(arr[i])
    zero_tc = []
    for name, var in model.states.items():
        tc = None if var.t_const is None else np.asarray(var.t_const.v)
        if tc is not None and float(tc[i] if tc.ndim else tc) == 0.0:
            zero_tc.append(name)
    return {
        "idx": _num(model.idx.v[i]),
        "input": params_input,
        "andes": params_used,
        "links": other,
        "services": services,
        "initial_values": init,
        "discrete_flags_t0": flags,
        "states_with_zero_time_constant": zero_tc,
    }


def from_dyr_fields(model_name: str) -> dict[str, str]:
    """ANDES parameter <- DYR field, as ANDES' PSS/E DYR map assigns them."""
    entry = DYR_MAP.get(model_name, {})
    return {k: str(v) for k, v in entry.get("outputs", {}).items()}


def unused_dyr_fields(model_name: str) -> list[str]:
    """DYR fields of the record that ANDES' PSS/E map neither assigns nor uses to find a
    device."""
    entry = DYR_MAP.get(model_name, {})
    used = " ".join(str(v) for v in entry.get("outputs", {}).values())
    used += " " + json.dumps(entry.get("find", {}))
    words = set(used.replace(";", " ").replace(".", " ").replace('"', " ").split())
    return [f for f in entry.get("inputs", []) if f not in ("BUS", "ID") and f not in words]


def outside_documented_range(model: Any, i: int) -> list[dict[str, Any]]:
    from andes.core.param import NumParam

    out = []
    for name, p in model.params.items():
        if not isinstance(p, NumParam) or not getattr(p, "vrange", None):
            continue
        vin = p.vin if getattr(p, "vin", None) is not None else p.v
        x = float(vin[i])
        lo = p.vrange[0]
        hi = p.vrange[1] if len(p.vrange) > 1 else None
        if x < lo or (hi is not None and x > hi):
            out.append({"param": name, "value": x, "range": list(p.vrange)})
    return out


def model_data(ss: Any, raw: RawFull, order: list[int]) -> tuple[dict[str, Any], list[str]]:
    """Per generator (RAW order) the GENROU record and its controllers, with notes on each
    conversion or correction ANDES made. Returns (data, notes)."""
    notes: list[str] = []
    g = ss.GENROU
    syn_to_machine = {str(g.idx.v[j]): k + 1 for k, j in enumerate(order)}
    machines = []
    for k, j in enumerate(order):
        rg = raw.generators[k]
        d = device_dump(g, j, ss)
        d["machine"] = k + 1
        d["bus"] = rg.bus
        d["id"] = rg.gid
        d["raw_zsorce"] = {"r_pu_machine_base": rg.zr, "x_pu_machine_base": rg.zx}
        machines.append(d)
        m = f"machine {k + 1} (bus {rg.bus})"
        if float(g.xq2.vin[j]) == float(g.xd2.vin[j]):
            notes.append(
                f"{m} GENROU: x''_q set to the DYR's X''_d = {float(g.xd2.vin[j]):g} "
                "(PSS/E GENROU has one subtransient reactance)"
            )
        notes.append(
            f"{m} GENROU: r_a = {float(g.ra.vin[j]):g} from the RAW generator's "
            f"ZSORCE R; the ZSORCE X = {rg.zx:g} is not used (the DYR's X''_d = "
            f"{float(g.xd2.vin[j]):g} is)"
        )
        s12 = float(g.S12.vin[j])
        sat_b = float(g.SAT_B.v[j])
        if s12 == 0.0:
            notes.append(
                f"{m} GENROU: S(1.2) = 0: ANDES' quadratic-saturation fit replaces "
                "E2 = 1.2, S(1.2) = 0 by E2 = 3.2, S(1.2) = 2, which with "
                f"S(1.0) = {float(g.S10.vin[j]):g} gives SAT_A = "
                f"{float(g.SAT_A.v[j]):.12g}, SAT_B = {sat_b:.12g}"
                + (" (no saturation)" if sat_b == 0.0 else "")
            )
        else:
            notes.append(
                f"{m} GENROU: quadratic saturation S(psi'') psi'' = SAT_B (psi'' - "
                f"SAT_A)^2 with SAT_A = {float(g.SAT_A.v[j]):.12g}, SAT_B = "
                f"{sat_b:.12g} from S(1.0) = {float(g.S10.vin[j]):g}, S(1.2) = {s12:g}"
            )
        if float(g.Sn.v[j]) != raw.base_mva:
            notes.append(
                f"{m} GENROU: M, D converted to the system base (x {float(g.Sn.v[j]) / raw.base_mva:g}), "
                f"reactances and r_a (x {raw.base_mva / float(g.Sn.v[j]):g})"
            )
    controllers: dict[str, list[dict[str, Any]]] = {}
    for name in CONTROL_MODELS:
        model = getattr(ss, name, None)
        if model is None or model.n == 0:
            continue
        rows = []
        for i in range(model.n):
            d = device_dump(model, i, ss)
            syn = d["links"].get("syn")
            if syn is None:  # stabilizers: through the exciter
                syn = str(model.syn.v[i])
            d["machine"] = syn_to_machine[str(syn)]
            d["outside_andes_documented_range"] = outside_documented_range(model, i)
            rows.append(d)
            m = f"machine {d['machine']} {name}"
            for key, flag_val in d["discrete_flags_t0"].items():
                if not (key.endswith("_LT_z1") and flag_val == 1.0):
                    continue
                blk = model.blocks.get(key[:-6])
                kind = type(blk).__name__ if blk is not None else "?"
                if kind in ("LeadLag", "LeadLag2ndOrd"):
                    notes.append(
                        f"{m}: {kind} {key[:-6]} has a zero denominator time "
                        "constant (T2 <= 0) and is bypassed: y = K u"
                    )
                elif kind == "WashoutOrLag":
                    notes.append(f"{m}: WashoutOrLag {key[:-6]} has a zero gain and acts as a lag")
                else:
                    notes.append(f"{m}: {kind} {key[:-6]}: LT_z1 = 1")
            for st in d["states_with_zero_time_constant"]:
                notes.append(
                    f"{m}: state {st} has a zero time constant: its equation 0 = f is algebraic"
                )
            for dname, dobj in model.discrete.items():
                for flag in ("zl", "zu"):
                    arr = getattr(dobj, flag, None)
                    if arr is not None and np.ndim(arr) and len(arr) > i and arr[i] == 1.0:
                        lim = getattr(dobj, "lower" if flag == "zl" else "upper")
                        notes.append(
                            f"{m}: limiter {dname} is at its "
                            f"{'lower' if flag == 'zl' else 'upper'} limit at t = 0 "
                            f"({dobj.u.name} = {float(dobj.u.v[i]):.12g}, limit "
                            f"{lim.name} = {float(np.asarray(lim.v)[i] if np.ndim(lim.v) else lim.v):.12g})"
                        )
            if name in ("IEEEST", "ST2CUT"):
                for p, rep, val in (("VCU", "VCUr", 999.0), ("VCL", "VCLr", -999.0)):
                    if float(getattr(model, p).v[i]) == 0.0:
                        notes.append(
                            f"{m}: {p} = 0 replaced by {val:g} ({rep}): the output "
                            "cut-off by voltage is inactive"
                        )
            if name == "IEEEG1":
                s = float(model.sumK18.v[i])
                if s != 1.0:
                    notes.append(f"{m}: K1..K8 sum to {s:g}; ANDES normalizes them by it")
            if name in ("TGOV1", "IEEEG1") and float(model.Sn.v[i]) != raw.base_mva:
                notes.append(f"{m}: power parameters converted to the system base (see 'andes')")
        controllers[name] = rows
    for name in ("GENROU",) + tuple(controllers):
        for f in unused_dyr_fields(name):
            notes.append(f"{name}: the DYR field {f} is read but not used by ANDES")
    return {"GENROU": machines, **controllers}, notes


def added_devices(ss: Any) -> list[str]:
    out = []
    bf = getattr(ss, "BusFreq", None)
    if bf is not None and bf.n:
        for name in ("IEEEST", "ST2CUT"):
            model = getattr(ss, name, None)
            if model is None or model.n == 0:
                continue
            for i in range(model.n):
                links = [str(model.busfreq.v[i])]
                if hasattr(model, "busfreq2") and str(model.busfreq2.v[i]) not in links:
                    links.append(str(model.busfreq2.v[i]))
                out.append(
                    f"{name} {model.idx.v[i]}: BusFreq {', '.join(links)} added by "
                    "ANDES (bus frequency measurement, states L_y, WO_x), also when the "
                    "input mode does not use it"
                )
    return out


# --------------------------------------------------------------------------------------
# Small-signal analysis
# --------------------------------------------------------------------------------------


def eigen(ss: Any, raw: RawFull, order: list[int]) -> dict[str, Any]:
    """ANDES' EIG at the load-flow point: TDS initialized (loads constant impedance, as in
    the time-domain runs) and EIG.run() there."""
    configure(ss, OUTPUT_STEP_S, T_END_S)  # the step does not enter EIG
    ss.TDS.init()
    check(bool(ss.TDS.initialized), "TDS initialization failed")
    ss.TDS.fg_update(models=ss.exist.pflow_tds)
    init_f = float(np.max(np.abs(ss.dae.f))) if ss.dae.n else 0.0
    init_g = float(np.max(np.abs(ss.dae.g)))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check(bool(ss.EIG.run()), "EIG failed")
    py_warnings = list(dict.fromkeys(f"{w.category.__name__}: {w.message}" for w in caught))
    mu = np.asarray(ss.EIG.mu)
    pf = np.asarray(ss.EIG.pfactors)  # ANDES: rows modes, columns states
    names = [str(x) for x in ss.EIG.x_name]
    check(pf.shape == (len(mu), len(names)), f"participation factors of shape {pf.shape}")
    # ANDES' normalization divides column j (a state) by mode j's sum; the per-mode
    # normalized factors from its eigenvectors are given beside them.
    p_raw = (np.abs(np.asarray(ss.EIG.W)) * np.abs(np.asarray(ss.EIG.N))).T
    p_norm = p_raw / p_raw.sum(axis=1, keepdims=True)
    # Condition number of each eigenvalue, ||w_k|| ||v_k|| / |w_k^T v_k| (= ||w_k|| ||v_k||
    # with ANDES' W = inv(N)^T): large for (nearly) repeated poles, whose participation
    # factors are then not meaningful.
    n_mat, w_mat = np.asarray(ss.EIG.N), np.asarray(ss.EIG.W)
    cond = np.linalg.norm(n_mat, axis=0) * np.linalg.norm(w_mat, axis=0)
    freq = np.abs(mu.imag) / (2 * np.pi)
    zeta = np.where(np.abs(mu) > 0, -mu.real / np.maximum(np.abs(mu), 1e-300), 0.0)
    # ANDES names a state "<var> <Model> <device name>".
    gidx = {str(ss.GENROU.name.v[j]): k + 1 for k, j in enumerate(order)}

    def label(state: str) -> str:
        parts = state.split(" ")
        if len(parts) >= 3 and parts[1] == "GENROU" and parts[2] in gidx:
            return f"{state} (machine {gidx[parts[2]]})"
        return state

    rotor = np.array([n.split(" ")[0] in ("delta", "omega") and " GENROU " in n for n in names])
    modes = []
    for k in range(len(mu)):
        if mu[k].imag > 0 and EM_BAND_HZ[0] <= freq[k] <= EM_BAND_HZ[1]:
            row = pf[k]
            top = np.argsort(-p_norm[k], kind="stable")
            listed = [
                {
                    "state": label(names[s]),
                    "andes_pfactor": float(row[s]),
                    "normalized_pfactor": float(round(p_norm[k][s], 5)),
                }
                for s in top
                if p_norm[k][s] >= PF_LIST_MIN
            ]
            modes.append(
                {
                    "mode": k + 1,
                    "real": float(mu[k].real),
                    "imag": float(mu[k].imag),
                    "frequency_hz": float(freq[k]),
                    "damping_ratio": float(zeta[k]),
                    "rotor_participation": float(round(p_norm[k][rotor].sum(), 5)),
                    "eigenvalue_condition": float(cond[k]),
                    "andes_most_associated": label(names[int(np.argmax(row))]),
                    "dominant_states": listed,
                }
            )
    modes.sort(key=lambda m: m["frequency_hz"])
    em = [m for m in modes if m["rotor_participation"] >= ROTOR_PARTICIPATION_MIN]
    other = [m for m in modes if m["rotor_participation"] < ROTOR_PARTICIPATION_MIN]
    modes = em + other
    table = [
        [
            k + 1,
            fmt(mu[k].real),
            fmt(mu[k].imag),
            fmt(freq[k]),
            fmt(zeta[k]),
            format(float(cond[k]), ".3g"),
            label(names[int(np.argmax(pf[k]))]),
        ]
        for k in range(len(mu))
    ]
    em_cols = [m["mode"] - 1 for m in modes]
    pf_table = [
        [label(names[s])]
        + [fmt(pf[c][s]) for c in em_cols]
        + [fmt(round(p_norm[c][s], 5)) for c in em_cols]
        for s in range(len(names))
    ]
    return {
        "n_states": len(names),
        "n_states_dae": int(ss.dae.n),
        "states": [label(s) for s in names],
        "zero_time_constant_states_folded": [str(ss.dae.x_name[i]) for i in ss.EIG.zstate_idx],
        "n_positive": int(ss.EIG.n_positive),
        "n_zero": int(ss.EIG.n_zeros),
        "n_negative": int(ss.EIG.n_negative),
        "initialization_residual": {"max_abs_f": init_f, "max_abs_g": init_g},
        "electromechanical_modes": em,
        "other_oscillatory_modes_in_band": other,
        "eig_python_warnings": py_warnings,
        "_table": table,
        "_pf_header": ["state"]
        + [f"andes_mode_{m['mode']}" for m in modes]
        + [f"normalized_mode_{m['mode']}" for m in modes],
        "_pf_table": pf_table,
    }


# --------------------------------------------------------------------------------------
# Main
# --------------------------------------------------------------------------------------


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def time_case(cases: Path) -> dict[str, Any]:
    """One run of the timed scenario at the check step, as a process of its own
    (``--time-case``): load, load flow, TDS.init(), TDS.run(); no output files."""
    sc = next(s for s in SCENARIOS if s.name == TIMED_SCENARIO)
    raw = read_raw_full(cases / SYSTEMS[sc.system][0])
    t0 = time.perf_counter()
    run = simulate(cases, sc, STEPS_S[sc.system][1], raw)
    total = time.perf_counter() - t0
    return {
        "tds_init_s": run.init_s,
        "tds_run_s": run.wall_s,
        "load_setup_pflow_tds_s": total,
        "n_steps": run.n_steps,
        "process_s": time.time() - psutil.Process().create_time(),
    }


def timing_parent(cases: Path) -> dict[str, Any]:
    """TIMING_RUNS processes ``reference_full.py --time-case``, one after the other; each
    one's TDS.run() wall time and its whole-process wall time (spawn to exit)."""
    runs = []
    for _ in range(TIMING_RUNS):
        load = os.getloadavg()[0]
        t0 = time.perf_counter()
        proc = subprocess.run(
            [sys.executable, str(Path(__file__).resolve()), str(cases), "--time-case"],
            capture_output=True,
            text=True,
            check=False,
        )
        whole = time.perf_counter() - t0
        check(proc.returncode == 0, f"--time-case failed: {proc.stderr.strip()[-2000:]}")
        child = json.loads(proc.stdout.strip().splitlines()[-1])
        child["whole_process_s"] = whole
        child["load_average_1min_before"] = load
        runs.append(child)
    return {
        "scenario": TIMED_SCENARIO,
        "step_s": STEPS_S["ieee14"][1],
        "tds_run_median_s": statistics.median(r["tds_run_s"] for r in runs),
        "whole_process_s": statistics.median(r["whole_process_s"] for r in runs),
        "runs": runs,
        "what": "tds_run_s: wall time of ANDES' TDS.run() alone (after TDS.init(), which is "
        "tds_init_s; loading the case and the load flow excluded), at the check step "
        "with the reference's settings (fixed step, Newton tolerance 1e-10, Jacobian "
        "refreshed every iteration, post-event re-solution); whole_process_s: the "
        "process 'python reference_full.py --time-case' from spawn to exit (interpreter "
        "start, imports, loading the generated ANDES code, the case, the load flow, "
        "TDS.init() and TDS.run()); medians over the runs",
        "cpu_model": cpu_model(),
        "nproc": os.cpu_count(),
        "note": "the machine is shared; load_average_1min_before shows how busy it was",
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("cases", nargs="?", type=Path, default=DEFAULT_CASES)
    ap.add_argument(
        "--out",
        type=Path,
        default=None,
        help="output directory (needed with a partial selection; default: the committed reference)",
    )
    ap.add_argument(
        "--system", nargs="*", default=None, choices=sorted(SYSTEMS), help="systems (default: all)"
    )
    ap.add_argument("--only", nargs="*", default=None, help="scenario names (default: all)")
    ap.add_argument("--no-timing", action="store_true", help="skip the TDS.run() timing")
    ap.add_argument(
        "--update",
        action="store_true",
        help="with --system: rerun those systems and replace their entries (systems, "
        "scenarios, files) in the committed reference, keeping the others' and the timing",
    )
    ap.add_argument(
        "--variants",
        action="store_true",
        help="the IEEE 14 variants (VARIANT_SYSTEMS) instead, into runtime/cases/reference/"
        "andes/variants (no timing)",
    )
    ap.add_argument(
        "--time-case",
        action="store_true",
        help="only run the timed scenario "
        "once at the check step and print its timing as JSON (used by the timing)",
    )
    args = ap.parse_args()
    cases: Path = args.cases.resolve()
    andes.config_logger(stream_level=50, file=False, log_path=str(HERE))
    logging.getLogger("andes").addHandler(COLLECTOR)
    if args.time_case:
        print(json.dumps(time_case(cases)))
        return 0
    all_scenarios = VARIANT_SCENARIOS if args.variants else SCENARIOS
    all_systems = tuple(VARIANT_SYSTEMS) if args.variants else MAIN_SYSTEMS
    if args.variants:
        args.no_timing = True
    partial = args.only is not None or args.system is not None
    if not args.variants:
        partial = partial or args.no_timing
    if args.update:
        check(
            args.system is not None and args.only is None and args.out is None,
            "--update takes --system (whole systems) and writes the committed reference",
        )
        args.no_timing = True
        partial = False
    if partial:
        check(
            args.out is not None,
            "a partial run (--system, --only, --no-timing) needs --out "
            "(the committed reference is complete)",
        )
    out: Path = (args.out or (VARIANTS_OUT if args.variants else DEFAULT_OUT)).resolve()

    systems = [k for k in all_systems if args.system is None or k in args.system]
    scenarios = [
        s
        for s in all_scenarios
        if s.system in systems and (args.only is None or s.name in args.only)
    ]
    if args.only:
        unknown = set(args.only) - {s.name for s in scenarios}
        check(not unknown, f"unknown scenario(s) or not of --system: {sorted(unknown)}")
    systems = [k for k in systems if any(s.system == k for s in scenarios) or not args.only]

    systems_out: dict[str, Any] = {}
    files: dict[str, tuple[list[str], list[list[Any]]]] = {}
    json_files: dict[str, Any] = {}
    tables: dict[str, Any] = {}
    for system in systems:
        raw_name, dyr_name = SYSTEMS[system]
        raw = read_raw_full(cases / raw_name)
        lf, ss, setup_warnings = load_flow(cases, system, raw)
        order = machine_order(ss, raw)
        eig = eigen(ss, raw, order)
        eig_warnings = take_warnings()
        data, notes = model_data(ss, raw, order)
        m_sys = np.asarray([float(ss.GENROU.M.v[j]) for j in order])
        tables[system] = (raw, m_sys, order)
        machines = []
        for k, j in enumerate(order):
            syn = str(ss.GENROU.idx.v[j])
            row = {
                "machine": k + 1,
                "bus": raw.generators[k].bus,
                "id": raw.generators[k].gid,
                "mbase_mva": float(ss.GENROU.Sn.v[j]),
                "andes_genrou": syn,
                "m_s_system_base": float(m_sys[k]),
            }
            for name in CONTROL_MODELS:
                model = getattr(ss, name, None)
                if model is None or model.n == 0:
                    continue
                for i in range(model.n):
                    if str(model.syn.v[i]) == syn:
                        row.setdefault("controllers", []).append(name)
            machines.append(row)
        toggles = [
            {
                "andes_idx": str(ss.Toggle.idx.v[i]),
                "model": str(ss.Toggle.model.v[i]),
                "dev": str(ss.Toggle.dev.v[i]),
                "t_s": float(ss.Toggle.t.v[i]),
            }
            for i in range(ss.Toggle.n)
        ]
        systems_out[system] = {
            "raw": raw_name,
            "dyr": dyr_name,
            "base_mva": raw.base_mva,
            "frequency_hz": raw.frequency_hz,
            "machines": machines,
            "loadflow": {
                "buses_csv": f"{system}_loadflow_buses.csv",
                "generators_csv": f"{system}_loadflow_generators.csv",
                **{k: v for k, v in lf.items() if k not in ("buses", "generators")},
            },
            "eigenvalues": {
                "csv": f"{system}_eig.csv",
                "participation_csv": f"{system}_eig_participation.csv",
                **{k: v for k, v in eig.items() if not k.startswith("_")},
            },
            "model_data": f"{system}_model_data.json",
            "andes_warnings": {
                "load_setup_loadflow": setup_warnings,
                "tds_init_and_eig": eig_warnings,
            },
            "andes_corrections_and_conventions": notes,
            "andes_added_devices": added_devices(ss),
            "dyr_toggles_disabled": toggles,
        }
        files[f"{system}_loadflow_buses.csv"] = (
            ["bus", "v_pu", "angle_deg"],
            [[b["bus"], fmt(b["v_pu"]), fmt(b["angle_deg"])] for b in lf["buses"]],
        )
        files[f"{system}_loadflow_generators.csv"] = (
            ["machine", "bus", "id", "p_pu", "q_pu"],
            [
                [x["machine"], x["bus"], x["id"], fmt(x["p_pu"]), fmt(x["q_pu"])]
                for x in lf["generators"]
            ],
        )
        files[f"{system}_eig.csv"] = (
            [
                "mode",
                "real",
                "imag",
                "frequency_hz",
                "damping_ratio",
                "condition",
                "andes_most_associated_state",
            ],
            eig["_table"],
        )
        files[f"{system}_eig_participation.csv"] = (eig["_pf_header"], eig["_pf_table"])
        json_files[f"{system}_model_data.json"] = {
            "system": system,
            "raw": raw_name,
            "dyr": dyr_name,
            "base_mva": raw.base_mva,
            "fields": {
                "input": "parameters as ANDES read them (DYR/RAW values, machine base; "
                "ANDES defaults for parameters the DYR record does not have)",
                "andes": "the values ANDES computes with (system base where ANDES converts: "
                "GENROU M, D x Sn/Sb, reactances x Sb/Sn; TGOV1 R x Sb/Sn, VMAX, VMIN, Dt "
                "x Sn/Sb; IEEEG1 K, PMAX, PMIN x Sn/Sb)",
                "from_dyr": "ANDES parameter <- DYR field (ANDES' PSS/E map); parameters "
                "not listed are ANDES defaults or come from the RAW file",
                "services": "constants ANDES derives (saturation fits, corrected values, "
                "initialization quantities); complex ones as [re, im]",
                "initial_values": "the model's states and algebraic variables at t = 0 after "
                "ANDES' initialization (constant-impedance loads)",
                "discrete_flags_t0": "limiter / comparator flags at t = 0 (zi inside, zl at "
                "or below lower, zu at or above upper; LT_z1 = 1: block bypassed)",
                "outside_andes_documented_range": "input values outside the range ANDES "
                "documents for the parameter; ANDES neither warns nor changes them",
            },
            "from_dyr": {
                name: from_dyr_fields(name) for name in ("GENROU",) + CONTROL_MODELS if name in data
            },
            "models": data,
            "notes": notes,
        }
        print(
            f"{system}: load flow {lf['iterations']} iterations, mismatch "
            f"{lf['final_mismatch_pu']:.1e}; flat start {lf['flat_start']['iterations']} "
            f"iterations; EIG {eig['n_states']} states, {len(eig['electromechanical_modes'])} "
            f"electromechanical modes; warnings: {len(setup_warnings) + len(eig_warnings)}",
            flush=True,
        )

    scenario_out = []
    for sc in scenarios:
        print(f"{sc.name}: running", flush=True)
        raw, m_sys, _ = tables[sc.system]
        buses = [g.bus for g in raw.generators]
        REFERENCE_STEP_S, CHECK_STEP_S = STEPS_S[sc.system]  # noqa: N806
        fine = FINE_FACTOR[sc.system]
        run = simulate(cases, sc, REFERENCE_STEP_S, raw, fine=fine)
        coarse = simulate(cases, sc, CHECK_STEP_S, raw, fine=fine)
        conv = max_diff(run, coarse, m_sys, buses)
        failed = [
            f"{name} by {conv[name]['max']:.3e} (limit {limit:g}, machine at bus "
            f"{conv[name]['machine_bus']}, t = {conv[name]['t_s']:g} s)"
            for name, limit in STEP_LIMIT.items()
            if not conv[name]["max"] < limit
        ]
        check(
            not failed,
            f"{sc.name}: h = {REFERENCE_STEP_S:g} s and {CHECK_STEP_S:g} s differ: "
            + "; ".join(failed),
        )
        stock = simulate(cases, sc, CHECK_STEP_S, raw, reinit=False, fine=fine)
        stock_diff = max_diff(stock, coarse, m_sys, buses)
        sens_run = simulate(
            cases, sc, CHECK_STEP_S, raw, x_f_factor=X_F_SENSITIVITY_FACTOR, fine=fine
        )
        sens = max_diff(sens_run, coarse, m_sys, buses)
        stab = stability(run, m_sys, sc)
        check(
            stab["max_separation_deg"] < MAX_SEPARATION_DEG,
            f"{sc.name}: separation {stab['max_separation_deg']:.1f} deg",
        )
        r_f, x_f = run.fault_rx
        entry = {
            "name": sc.name,
            "system": sc.system,
            "description": sc.description,
            "csv": f"{sc.name}.csv",
            "fault_bus": sc.fault_bus,
            "r_f_pu": r_f,
            "x_f_pu": x_f,
            "fault_impedance": "ANDES Fault defaults rf, xf (system base, p.u.); the fault "
            "is the shunt admittance 1 / (r_f + j x_f)",
            "t_fault_s": sc.t_fault,
            "t_clear_s": sc.t_clear,
            "open_branches": (
                [
                    {
                        "from": sc.open_branch[0],
                        "to": sc.open_branch[1],
                        "ckt": sc.open_branch[2],
                        "andes_line": line_idx(
                            load_system(cases, sc.system)[0],
                            cases / SYSTEMS[sc.system][0],
                            sc.open_branch,
                        ),
                        "t_s": sc.t_clear,
                    }
                ]
                if sc.open_branch
                else []
            ),
            "t_end_s": sc.t_end,
            "csv_step_s": REFERENCE_STEP_S,
            "steps_s": [REFERENCE_STEP_S, CHECK_STEP_S],
            "fine_factor": fine,
            "fine_window_s": list(fine_window(sc)) if fine > 1 else None,
            "n_steps": run.n_steps,
            "max_newton_iterations_per_step": run.max_newton_iterations,
            "network_resolved_at": run.events,
            "zero_time_constant_states": run.zero_tc_states,
            "zero_time_constant_states_max_abs_f_after_fault": run.zero_tc_f_max_after_events,
            "step_agreement_max_abs_diff": conv,
            "step_agreement_limits": STEP_LIMIT,
            "stock_event_handling_minus_resolved_at_check_step": stock_diff,
            "x_f_divided_by_10_minus_default_at_check_step": sens,
            "stability": stab,
            "andes_warnings": sorted(
                set(run.warnings + coarse.warnings + stock.warnings + sens_run.warnings)
            ),
            "informative_wall_s": {
                "csv_step": run.wall_s,
                "check_step": coarse.wall_s,
                "stock_events_check_step": stock.wall_s,
                "x_f_over_10_check_step": sens_run.wall_s,
            },
        }
        take_warnings()
        scenario_out.append(entry)
        header, rows = trajectory_rows(run, m_sys, buses)
        files[f"{sc.name}.csv"] = (header, rows)
        print(
            f"{sc.name}: h={REFERENCE_STEP_S:g} s ({run.wall_s:.0f} s) vs {CHECK_STEP_S:g} s: "
            + ", ".join(f"{k} {v['max']:.2e}" for k, v in conv.items())
            + f"; stock events vs re-solved (h={CHECK_STEP_S:g} s): "
            + ", ".join(f"{k} {v['max']:.2e}" for k, v in stock_diff.items())
            + f"; x_f/10: delta_coi {sens['delta_coi']['max']:.2e} deg; max separation "
            f"{stab['max_separation_deg']:.1f} deg; zero-Tf |f| after the fault "
            f"{run.zero_tc_f_max_after_events:.1e}",
            flush=True,
        )

    timing = None
    if not args.no_timing and any(s.name == TIMED_SCENARIO for s in scenarios):
        timing = timing_parent(cases)
        print(
            f"timing: TDS.run() median {timing['tds_run_median_s']:.2f} s over "
            f"{TIMING_RUNS} runs; whole process {timing['whole_process_s']:.2f} s",
            flush=True,
        )

    tds_cfg = None
    ss_cfg, _ = load_system(cases, systems[0])
    configure(ss_cfg, STEPS_S[systems[0]][0], T_END_S)
    tds_cfg = {k: _num(v) for k, v in ss_cfg.TDS.config.as_dict().items() if k != "tstep"}
    tds_cfg["tstep"] = "steps_s"
    take_warnings()

    manifest = {
        "generator": "modelgen/bench/andes/reference_full.py",
        "andes_version": andes.__version__,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "blas_threads": 1,
        "cases_directory": "runtime/cases (files below relative to it)",
        "integrator": {
            "method": "ANDES TDS, implicit trapezoidal rule, fixed step",
            "steps_s": {
                k: {"reference": v[0], "check": v[1]} for k, v in STEPS_S.items() if k in systems
            },
            "fine_factor": {k: v for k, v in FINE_FACTOR.items() if k in systems},
            "fine_window": "both steps are divided by fine_factor[system] from t_fault_s to "
            f"{FINE_AFTER_CLEAR_S:g} s after t_clear_s unless a scenario says otherwise "
            "(scenarios[].fine_window_s); each step "
            "ends on the grid of its own size",
            "reference": "the CSV trajectories are the runs at the system's reference step; "
            "every scenario is repeated at its check step (4 x) and the largest difference "
            "per quantity over the output times is scenarios[].step_agreement_max_abs_diff "
            "(the trapezoidal rule is second order: the reference's own error is then about "
            "1/15 of it where the solution is smooth)",
            "newton_tolerance": NEWTON_TOL,
            "newton": "honest (Jacobian refreshed every iteration), at most 30 iterations, "
            "ANDES' line search on, increments below 1e-10 zeroed (reset_tiny), no step "
            "shrinking (a failure stops the run and the script); a step ANDES accepts as "
            "'chattering' fails the script",
            "step_boundaries": "forced at every event time t and at t -/+ h (ANDES' default "
            "t -/+ 1e-4 s would take the steps off the grid)",
            "network_resolution_after_events": (
                "after the fault is applied and after it is cleared (with its branch "
                "opening) the algebraic equations, together with the equations of the "
                "states with a zero time constant, are solved by Newton's method with the "
                f"other states held, to a residual <= {REINIT_TOL:g}, and f is re-evaluated "
                "there before the next step (resolve_dae); ANDES' stock event handling "
                "instead starts the first post-event step from the pre-event algebraic "
                "values (and ANDES' Fault restores the pre-fault algebraic values at the "
                "clearing, used here as the Newton start). Iterations and the post-event "
                "values of E_fd, P_m, V_t are in scenarios[].network_resolved_at; "
                "scenarios[].stock_event_handling_minus_resolved_at_check_step is the "
                "difference that the re-solution makes"
            ),
            "tds_config": tds_cfg,
        },
        "output": {
            "grid_step_s": OUTPUT_STEP_S,
            "grid": "t = k * grid_step_s from 0 to t_end_s inclusive, plus t_event + k * "
            f"check step for |k| <= {EVENT_NEIGHBOURHOOD_STEPS} around t_fault_s and "
            "t_clear_s; every output time is an integration step point of both step sizes",
            "columns": "t, then for each quantity below one column per machine, "
            "<quantity>_<bus> with the generator's bus number (one machine per bus here), "
            "machines in RAW generator order",
            "quantities": {name: f"{unit}: {desc}" for name, unit, desc in QUANTITIES},
            "events_at_grid_points": "ANDES stores a step's solution before the event at "
            "its end is applied: at t_fault_s and t_clear_s the row holds the pre-event "
            "algebraic values (E_fd, P_m, V_t may jump there; the post-event ones are in "
            "network_resolved_at); states are continuous",
            "number_format": "10 significant digits",
        },
        "model": {
            "machines": "ANDES GENROU (models/synchronous/genrou.py, README.md here): "
            "stator flux algebraic with omega = 1 in the stator equations, "
            "te = psi_d I_q - psi_q I_d, swing M d omega/dt = tm - te - D (omega - 1)",
            "controllers": "as in the DYR files, ANDES' implementations (README.md here); "
            "their data after ANDES' conversions in <system>_model_data.json",
            "loads": "PQ loads of the load flow converted at t = 0 to constant impedance "
            "at the solved voltage (ANDES PQ config p2z = q2z = 1, p2p = p2i = q2q = q2i = 0), "
            "also for the eigenvalues",
            "shunts": "IEEE 14's switched shunts (buses 9, 14) are read by ANDES as fixed "
            "shunts at BINIT",
            "fault": "ANDES Fault: three-phase shunt admittance 1 / (r_f + j x_f) (system "
            "base) at the fault bus, r_f and x_f ANDES' defaults (scenarios[].r_f_pu, "
            "x_f_pu); scenarios[].x_f_divided_by_10_minus_default_at_check_step shows the "
            "effect of x_f / 10, i.e. how far the run is from a bolted fault",
            "branch_opening": "the listed branch is switched out at t_clear_s together with "
            "the fault's removal (ANDES Toggle on the Line)",
            "dyr_toggles": "the Toggle records at the end of both DYR files are disabled "
            "(u = 0); their times stay ANDES switch times at which nothing happens "
            "(systems.*.dyr_toggles_disabled)",
            "lines": "ANDES' pi model: b/2 at both ends, series admittance "
            "1 / ((r + 1e-8) + j (x + 1e-8)), off-nominal tap on the from (bus1) side",
            "load_flow": "Newton-Raphson to 1e-12 p.u.; PV reactive limits not enforced "
            "(loadflow.pv_reactive_limits_not_enforced_q_outside lists the generators "
            "outside their RAW Q limits); slack angle as in the RAW file",
            "eigenvalues": "ANDES EIG after TDS.init() at the load-flow point: state matrix "
            "A = T^-1 (f_x - f_y g_y^-1 g_x), states with zero time constants folded into "
            "the algebraic part; participation factors as ANDES computes them "
            "(andes_pfactor; its normalization divides the column of state j by the sum "
            "of mode j) and normalized per mode from ANDES' eigenvectors "
            "(normalized_pfactor, sum over states = 1), both rounded to 5 decimals; "
            f"electromechanical modes: {EM_BAND_HZ[0]:g}-{EM_BAND_HZ[1]:g} Hz, one of each "
            f"conjugate pair, states with normalized factor >= {PF_LIST_MIN:g} listed",
        },
        "timing": timing,
        "systems": systems_out,
        "scenarios": scenario_out,
    }

    if args.update:
        # The other systems' entries as committed; their files stay as they are.
        old = json.loads((out / "manifest.json").read_text())
        for key in ("andes_version", "python", "numpy", "scipy"):
            check(old[key] == manifest[key], f"--update: committed {key} {old[key]}")
        manifest["timing"] = old["timing"]
        kept = {k: v for k, v in old["systems"].items() if k not in systems}
        manifest["systems"] = {**kept, **systems_out}
        # The committed systems in their order, then the new ones.
        order = list(old["systems"]) + [k for k in systems_out if k not in old["systems"]]
        manifest["systems"] = {k: manifest["systems"][k] for k in order}
        manifest["scenarios"] = [
            s for s in old["scenarios"] if s["system"] not in systems
        ] + scenario_out
        integ = manifest["integrator"]
        for key in ("steps_s", "fine_factor"):
            integ[key] = {
                k: integ[key].get(k, old["integrator"].get(key, {}).get(k, FINE_FACTOR.get(k)))
                for k in order
            }
        names = [sc.name for sc in all_scenarios]
        manifest["scenarios"].sort(key=lambda e: names.index(e["name"]))

    out.mkdir(parents=True, exist_ok=True)
    for name, (header, rows) in files.items():
        write_csv(out / name, header, rows)
    for name, obj in json_files.items():
        tmp = out / f"{name}.tmp"
        tmp.write_text(json.dumps(obj, indent=1) + "\n")
        tmp.replace(out / name)
    for name, obj in (("manifest.json", manifest),):
        tmp = out / f"{name}.tmp"
        tmp.write_text(json.dumps(obj, indent=2) + "\n")
        tmp.replace(out / name)
    print(f"wrote {len(files) + len(json_files) + 1} files to {out}")
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except CheckFailed as e:
        print(f"reference_full.py: check failed: {e}", file=sys.stderr)
        sys.exit(1)
