"""Reference trajectories from ANDES for the peer-validation tests of the classical cases.

    python reference.py [CASES_DIR] [--out DIR] [--step H] [--only NAME ...]

Reads ``wscc9/wscc9_gencls.raw/.dyr`` and ``ieee39/ieee39_gencls.raw/.dyr`` from ``CASES_DIR``
(default: the repository's ``runtime/cases``, the shipped copies), solves
the load flow, and simulates the scenarios of ``SCENARIOS`` with ANDES' implicit trapezoidal
method at a fixed step, all machines classical (``GENCLS``), loads converted to constant
impedance at the solved voltage. After every switching event (fault on, fault off, branch
opened) the network is re-solved with the states held (see ``resolve_network``) before the
next step, which removes ANDES' stock post-event error.

Every run is repeated at half the step; the largest difference is the reference's own error
bound, recorded in the manifest and checked against ``SELF_CONSISTENCY_LIMIT_DEG``.

Writes (only after every check passed) into ``--out`` (default
``runtime/cases/reference/andes`` in the repository):

- ``<scenario>.csv``: t, rotor angles relative to the centre of inertia and to machine 1
  (deg), speeds (p.u.), on the output grid;
- ``<system>_loadflow_buses.csv``, ``<system>_loadflow_generators.csv``;
- ``manifest.json``: everything needed to replay the scenarios, and the checks' numbers.

The generated ANDES code goes to ``.pycode/`` beside this script (not to ``~/.andes``); no
log file is written. Nothing else is created.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import platform
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[2]
DEFAULT_CASES = REPO / "runtime" / "cases"
DEFAULT_OUT = REPO / "runtime" / "cases" / "reference" / "andes"
PYCODE = HERE / ".pycode"

# matplotlib is imported by ANDES' plot module only on demand; keep any cache it might
# write inside this folder all the same.
os.environ.setdefault("MPLCONFIGDIR", str(HERE / ".pycode" / "mpl"))

import andes  # noqa: E402
import numpy as np  # noqa: E402
import scipy  # noqa: E402
import scipy.sparse as sps  # noqa: E402
import scipy.sparse.linalg as spla  # noqa: E402

# Integration settings of the committed reference.
# Fixed step per system: WSCC 9's lightest machine (H = 3.01 s) swings fastest and needs the
# smaller step to keep h vs h/2 well inside SELF_CONSISTENCY_LIMIT_DEG (at 1 ms its worst
# scenario differed by 5.4e-3 deg).
STEP_S = {"wscc9": 5e-4, "ieee39": 1e-3}
OUTPUT_STEP_S = 0.01
NEWTON_TOL = 1e-10  # ANDES' TDS tolerance: largest Newton increment (x and y), per step
PFLOW_TOL = 1e-12
REINIT_TOL = 1e-12  # largest algebraic residual after the post-event network solution
SELF_CONSISTENCY_LIMIT_DEG = 0.005  # a tenth of the 0.05 deg the Rust test will allow
BOLTED_X_F = 1e-7  # ANDES cannot take a zero fault impedance; see the sensitivity check

# A bolted fault's sensitivity check: the same run with x_f ten times smaller must move the
# angles by less than this (so the Rust side may replay it as r_f = x_f = 0).
BOLTED_SENSITIVITY_LIMIT_DEG = 0.005


@dataclass(frozen=True)
class Scenario:
    name: str
    system: str  # folder in the cases directory (SYSTEMS gives the file stem)
    fault_bus: int
    t_fault: float
    t_clear: float
    r_f: float
    x_f: float
    bolted: bool
    open_branches: tuple[str, ...]  # "FROM-TO" as written in the RAW file (circuit "1")
    t_end: float
    description: str


SYSTEMS = {
    "wscc9": "wscc9_gencls",
    "ieee39": "ieee39_gencls",
}

SCENARIOS = (
    Scenario(
        name="wscc9_bus9_zf_open_9-6",
        system="wscc9",
        fault_bus=9,
        t_fault=1.0,
        t_clear=1.15,
        r_f=0.01,
        x_f=0.05,
        bolted=False,
        open_branches=("9-6",),
        t_end=6.0,
        description="three-phase fault through 0.01 + j0.05 p.u. at bus 9, cleared after 150 ms "
        "by opening line 9-6",
    ),
    Scenario(
        name="wscc9_bus7_open_7-5",
        system="wscc9",
        fault_bus=7,
        t_fault=1.0,
        t_clear=1.083,
        r_f=0.0,
        x_f=BOLTED_X_F,
        bolted=True,
        open_branches=("7-5",),
        t_end=6.0,
        description="bolted three-phase fault at bus 7, cleared after 83 ms by opening line 7-5",
    ),
    Scenario(
        name="wscc9_bus5_cleared",
        system="wscc9",
        fault_bus=5,
        t_fault=1.0,
        t_clear=1.1,
        r_f=0.0,
        x_f=BOLTED_X_F,
        bolted=True,
        open_branches=(),
        t_end=6.0,
        description="bolted three-phase fault at bus 5, cleared after 100 ms, no branch opened",
    ),
    Scenario(
        name="ieee39_bus16_open_16-17",
        system="ieee39",
        fault_bus=16,
        t_fault=1.0,
        t_clear=1.1,
        r_f=0.0,
        x_f=BOLTED_X_F,
        bolted=True,
        open_branches=("16-17",),
        t_end=6.0,
        description="bolted three-phase fault at bus 16, cleared after 100 ms by opening line 16-17",
    ),
    Scenario(
        name="ieee39_bus4_zf_cleared",
        system="ieee39",
        fault_bus=4,
        t_fault=1.0,
        t_clear=1.12,
        r_f=0.0,
        x_f=0.02,
        bolted=False,
        open_branches=(),
        t_end=6.0,
        description="three-phase fault through j0.02 p.u. at bus 4, cleared after 120 ms, "
        "no branch opened",
    ),
    Scenario(
        name="ieee39_bus21_open_21-22",
        system="ieee39",
        fault_bus=21,
        t_fault=1.0,
        t_clear=1.08,
        r_f=0.0,
        x_f=BOLTED_X_F,
        bolted=True,
        open_branches=("21-22",),
        t_end=6.0,
        description="bolted three-phase fault at bus 21, cleared after 80 ms by opening line 21-22",
    ),
)


class CheckFailed(RuntimeError):
    pass


def check(ok: bool, what: str) -> None:
    if not ok:
        raise CheckFailed(what)


# --------------------------------------------------------------------------------------
# Minimal RAW reading: the generator order, branch circuits and the file's own solution.
# --------------------------------------------------------------------------------------


@dataclass
class RawData:
    base_mva: float
    frequency_hz: float
    bus_v: dict[int, float] = field(default_factory=dict)
    bus_angle_deg: dict[int, float] = field(default_factory=dict)
    generators: list[tuple[int, str]] = field(default_factory=list)  # (bus, id) in file order
    branches: list[tuple[int, int, str]] = field(default_factory=list)  # (from, to, ckt)


def _fields(line: str) -> list[str]:
    body = line.split("/", 1)[0] if not line.lstrip().startswith("'") else line
    row = next(csv.reader([body], quotechar="'", skipinitialspace=True))
    return [f.strip() for f in row]


def read_raw(path: Path) -> RawData:
    lines = path.read_text().splitlines()
    head = _fields(lines[0])
    raw = RawData(base_mva=float(head[1]), frequency_hz=float(head[5]))
    section = "bus"
    i = 3
    while i < len(lines):
        line = lines[i]
        if line.strip().startswith("0 /") or line.strip() == "0":
            low = line.lower()
            section = (
                "load"
                if "begin load" in low
                else "shunt"
                if "begin fixed shunt" in low
                else "gen"
                if "begin generator" in low
                else "branch"
                if "begin branch" in low
                else "xfmr"
                if "begin transformer" in low
                else "other"
            )
            i += 1
            continue
        if line.strip() == "Q":
            break
        f = _fields(line)
        try:
            if section == "bus":
                bus = int(f[0])
                raw.bus_v[bus] = float(f[7])
                raw.bus_angle_deg[bus] = float(f[8])
            elif section == "gen":
                raw.generators.append((int(f[0]), f[1].strip()))
            elif section == "branch":
                raw.branches.append((int(f[0]), int(f[1]), f[2].strip()))
            elif section == "xfmr":
                if int(f[2]) != 0:
                    raise CheckFailed(f"{path}:{i + 1}: three-winding transformer not handled")
                raw.branches.append((int(f[0]), int(f[1]), f[3].strip()))
                i += 3  # the record's three further lines
        except (IndexError, ValueError) as e:
            raise CheckFailed(f"{path}:{i + 1}: cannot read {section} record: {e}") from e
        i += 1
    return raw


# --------------------------------------------------------------------------------------
# ANDES set-up and the post-event network solution.
# --------------------------------------------------------------------------------------


def load_system(cases: Path, stem: str, scenario: Scenario | None) -> Any:
    ss = andes.load(
        str(cases / f"{stem}.raw"),
        addfile=str(cases / f"{stem}.dyr"),
        default_config=True,
        no_output=True,
        pycode_path=str(PYCODE),
        setup=False,
    )
    check(ss is not None, f"ANDES could not read {cases / stem}.raw/.dyr")
    if scenario is not None:
        ss.add(
            "Fault",
            {
                "bus": scenario.fault_bus,
                "tf": scenario.t_fault,
                "tc": scenario.t_clear,
                "rf": scenario.r_f,
                "xf": scenario.x_f,
            },
        )
        for name in scenario.open_branches:
            ss.add("Toggle", {"model": "Line", "dev": line_idx(ss, name), "t": scenario.t_clear})
    ss.setup()
    return ss


def line_idx(ss: Any, name: str) -> str:
    a, b = (int(x) for x in name.split("-"))
    hits = [
        idx
        for idx, b1, b2 in zip(ss.Line.idx.v, ss.Line.bus1.v, ss.Line.bus2.v, strict=True)
        if {int(b1), int(b2)} == {a, b}
    ]
    check(len(hits) == 1, f"branch {name}: {len(hits)} ANDES lines between buses {a} and {b}")
    return str(hits[0])


def configure(ss: Any, scenario: Scenario, step: float) -> None:
    ss.PQ.config.p2p = 0.0
    ss.PQ.config.p2i = 0.0
    ss.PQ.config.p2z = 1.0
    ss.PQ.config.q2q = 0.0
    ss.PQ.config.q2i = 0.0
    ss.PQ.config.q2z = 1.0
    ss.PFlow.config.tol = PFLOW_TOL
    tds = ss.TDS.config
    tds.method = "trapezoid"
    tds.tstep = step
    tds.fixt = 1
    tds.shrinkt = 0  # a Newton failure stops the run instead of shrinking the step
    tds.tol = NEWTON_TOL
    tds.max_iter = 30
    tds.honest = 1  # fresh Jacobian every iteration
    tds.criteria = 0  # no early stop on angle separation
    tds.no_tqdm = 1
    tds.tf = scenario.t_end
    ss.TDS.set_method("trapezoid")


def resolve_network(ss: Any) -> tuple[int, float]:
    """Solve the algebraic equations g(x, y) = 0 for y with the states x held, by Newton's
    method on g_y, and refresh f (the trapezoid's f0 for the next step) at the solution.
    Returns (iterations, final max |g|)."""
    dae = ss.dae
    tds = ss.TDS
    models = ss.exist.pflow_tds
    tds.fg_update(models=models)
    g_max = float(np.max(np.abs(dae.g)))
    iterations = 0
    while g_max > REINIT_TOL:
        check(iterations < 50, f"network re-solution at t={dae.t}: |g| = {g_max:.3e}")
        ss.j_update(models=models, info="network re-solution after an event")
        gy = dae.gy
        jac = sps.csc_matrix(
            (
                np.asarray(gy.V).ravel(),
                (np.asarray(gy.I).ravel(), np.asarray(gy.J).ravel()),
            ),
            shape=gy.size,
        )
        dae.y -= spla.spsolve(jac, np.asarray(dae.g).ravel())
        ss.vars_to_models()
        tds.fg_update(models=models)
        g_max = float(np.max(np.abs(dae.g)))
        iterations += 1
    return iterations, g_max


@dataclass
class Run:
    t: np.ndarray  # output grid
    delta_rad: np.ndarray  # (grid, machines), RAW generator order
    omega_pu: np.ndarray
    steps_min: float
    steps_max: float
    n_steps: int
    reinit: list[dict[str, float]]
    wall_s: float
    max_newton_iterations: int


def simulate(
    cases: Path, scenario: Scenario, step: float, order: list[int], reinit: bool = True, x_f=None
) -> Run:
    if x_f is not None:
        scenario = Scenario(**{**scenario.__dict__, "x_f": x_f})
    ss = load_system(cases, SYSTEMS[scenario.system], scenario)
    configure(ss, scenario, step)
    check(ss.PFlow.run(), f"{scenario.name}: load flow did not converge")
    # ANDES forces step boundaries at every event time t and at t -/+ 1e-4 s; with
    # t -/+ h instead the steps stay on the k * h grid (and so on the output grid).
    stock_store_switch_times = ss.store_switch_times

    def store_switch_times(models: Any, eps: float = step) -> Any:
        return stock_store_switch_times(models, eps=step)

    ss.store_switch_times = store_switch_times

    # Fixed step: ANDES' default controller shrinks h after a step that took more than six
    # Newton iterations; here every step is h (clipped only to land on event times).
    def fixed_calc_h(tds: Any) -> None:
        if tds.converged:
            tds.deltat = step
        else:
            tds.deltat = 0
            tds.busted = True
            tds.err_msg = f"Newton did not converge at t={tds.system.dae.t} with h={step}"

    stock_set_method = ss.TDS.set_method

    def set_method(name: str = "trapezoid") -> None:  # TDS.init() makes a new method object
        stock_set_method(name)
        ss.TDS.method.calc_h = fixed_calc_h

    ss.TDS.set_method = set_method
    newton_iterations: list[int] = []
    stock_itm_step = ss.TDS.itm_step

    def itm_step() -> bool:
        ok = bool(stock_itm_step())
        newton_iterations.append(int(ss.TDS.niter))
        return ok

    ss.TDS.itm_step = itm_step
    events: list[dict[str, float]] = []
    if reinit:
        stock_do_switch = ss.TDS.do_switch

        def do_switch() -> bool:
            switched = bool(stock_do_switch())
            if switched:
                iterations, g_max = resolve_network(ss)
                events.append({"t": float(ss.dae.t), "iterations": iterations, "g_max": g_max})
            return switched

        ss.TDS.do_switch = do_switch
    t0 = time.perf_counter()
    ok = ss.TDS.run()
    wall = time.perf_counter() - t0
    check(bool(ok), f"{scenario.name} (h={step}): ANDES TDS failed: {ss.TDS.err_msg}")
    check(
        abs(float(ss.dae.t) - scenario.t_end) < 1e-9,
        f"{scenario.name}: stopped at t={ss.dae.t}, not {scenario.t_end}",
    )
    if reinit:
        switch_times = sorted({scenario.t_fault, scenario.t_clear})
        check(
            all(any(abs(e["t"] - t) < 1e-12 for e in events) for t in switch_times),
            f"{scenario.name}: network re-solved at {[e['t'] for e in events]}, "
            f"expected {switch_times}",
        )
    ts_t = np.asarray(ss.dae.ts.t)
    ts_x = np.asarray(ss.dae.ts.x)
    gen_bus = [int(b) for b in ss.GENCLS.bus.v]
    cols = [gen_bus.index(b) for b in order]  # RAW order -> ANDES GENCLS order
    d_addr = np.asarray(ss.GENCLS.delta.a)[cols]
    w_addr = np.asarray(ss.GENCLS.omega.a)[cols]
    steps = np.diff(ts_t)
    regular = steps[steps > 1e-9]
    check(
        float(regular.max()) < step * (1 + 1e-9),
        f"{scenario.name}: a step of {regular.max()} s is longer than h = {step} s",
    )
    grid = np.round(np.arange(0.0, scenario.t_end + OUTPUT_STEP_S / 2, OUTPUT_STEP_S), 10)
    nearest = np.abs(ts_t[np.searchsorted(ts_t, grid - 1e-9).clip(0, len(ts_t) - 1)] - grid)
    check(
        float(nearest.max()) < 1e-9,
        f"{scenario.name}: output grid not on the steps (off by {nearest.max():.3e} s at "
        f"t={grid[int(nearest.argmax())]})",
    )
    delta = np.column_stack([np.interp(grid, ts_t, ts_x[:, a]) for a in d_addr])
    omega = np.column_stack([np.interp(grid, ts_t, ts_x[:, a]) for a in w_addr])
    return Run(
        t=grid,
        delta_rad=delta,
        omega_pu=omega,
        steps_min=float(regular.min()),
        steps_max=float(regular.max()),
        n_steps=int(len(steps)),
        reinit=events,
        wall_s=wall,
        max_newton_iterations=max(newton_iterations),
    )


def relative_angles(delta_rad: np.ndarray, m_sys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    coi = delta_rad @ m_sys / m_sys.sum()
    to_coi = np.degrees(delta_rad - coi[:, None])
    to_first = np.degrees(delta_rad - delta_rad[:, :1])
    return to_coi, to_first


def max_angle_diff(a: Run, b: Run, m_sys: np.ndarray) -> dict[str, float]:
    ca, fa = relative_angles(a.delta_rad, m_sys)
    cb, fb = relative_angles(b.delta_rad, m_sys)
    return {
        "coi_deg": float(np.abs(ca - cb).max()),
        "machine1_deg": float(np.abs(fa - fb).max()),
        "omega_pu": float(np.abs(a.omega_pu - b.omega_pu).max()),
    }


# --------------------------------------------------------------------------------------
# Load flow
# --------------------------------------------------------------------------------------


def load_flow(cases: Path, system: str, raw: RawData) -> tuple[dict[str, Any], Any]:
    stem = SYSTEMS[system]
    ss = load_system(cases, stem, None)
    ss.PFlow.config.tol = PFLOW_TOL
    converged = bool(ss.PFlow.run())
    check(converged, f"{system}: load flow did not converge")
    mismatch = float(abs(ss.PFlow.mis[-1]))
    check(mismatch < 1e-10, f"{system}: load-flow mismatch {mismatch:.3e}")
    bus = [int(b) for b in ss.Bus.idx.v]
    v = np.asarray(ss.Bus.v.v, dtype=float)
    ang = np.degrees(np.asarray(ss.Bus.a.v, dtype=float))
    dv = max(abs(v[k] - raw.bus_v[b]) for k, b in enumerate(bus))
    da = max(abs(ang[k] - raw.bus_angle_deg[b]) for k, b in enumerate(bus))
    # The RAW's stored solution is the starting point above (so one iteration); a flat
    # start must reach the same solution.
    flat = load_system(cases, stem, None)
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
        for b, p, q in zip(model.bus.v, model.p.v, model.q.v, strict=True):
            gens[int(b)] = (float(p), float(q))
    check(
        sorted(gens) == sorted(b for b, _ in raw.generators),
        f"{system}: ANDES generators {sorted(gens)} differ from the RAW's",
    )
    result = {
        "buses": [
            {"bus": b, "v_pu": float(v[k]), "angle_deg": float(ang[k])} for k, b in enumerate(bus)
        ],
        "generators": [
            {"machine": k + 1, "bus": b, "id": gid, "p_pu": gens[b][0], "q_pu": gens[b][1]}
            for k, (b, gid) in enumerate(raw.generators)
        ],
        "iterations": int(ss.PFlow.niter),
        "final_mismatch_pu": mismatch,
        "max_abs_diff_to_raw_solution": {"v_pu": float(dv), "angle_deg": float(da)},
        "flat_start": {
            "iterations": int(flat.PFlow.niter),
            "max_abs_diff": {"v_pu": flat_dv, "angle_deg": flat_da},
        },
    }
    return result, ss


def machines_table(ss: Any, raw: RawData) -> tuple[list[dict[str, Any]], np.ndarray]:
    g = ss.GENCLS
    by_bus = {int(b): k for k, b in enumerate(g.bus.v)}
    rows = []
    m_sys = []
    for n, (bus, gid) in enumerate(raw.generators):
        check(bus in by_bus, f"no GENCLS for generator {bus} '{gid}'")
        k = by_bus[bus]
        sn = float(g.Sn.v[k])
        m = float(g.M.v[k])  # ANDES: 2H converted to the system base (M * Sn / Sb)
        rows.append(
            {
                "machine": n + 1,
                "bus": bus,
                "id": gid,
                "mbase_mva": sn,
                "h_s_machine_base": float(g.M.vin[k]) / 2.0,
                "m_s_system_base": m,
                "d_system_base": float(g.D.v[k]),
                "ra_pu_system_base": float(g.ra.v[k]),
                "xd_prime_pu_system_base": float(g.xd1.v[k]),
            }
        )
        check(
            math.isclose(m, float(g.M.vin[k]) * sn / raw.base_mva, rel_tol=1e-12),
            f"machine {bus}: ANDES M {m} is not 2H*Sn/Sb",
        )
        m_sys.append(m)
    return rows, np.asarray(m_sys)


# --------------------------------------------------------------------------------------
# Output
# --------------------------------------------------------------------------------------


def fmt(x: float) -> str:
    return format(float(x), ".12g")


def write_csv(path: Path, header: list[str], rows: list[list[Any]]) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    with tmp.open("w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(header)
        w.writerows(rows)
    tmp.replace(path)


def trajectory_rows(run: Run, m_sys: np.ndarray) -> tuple[list[str], list[list[str]]]:
    to_coi, to_first = relative_angles(run.delta_rad, m_sys)
    n = run.delta_rad.shape[1]
    header = (
        ["t"]
        + [f"delta_coi_{k + 1}_deg" for k in range(n)]
        + [f"delta_rel1_{k + 1}_deg" for k in range(n)]
        + [f"omega_{k + 1}_pu" for k in range(n)]
    )
    rows = []
    for i, t in enumerate(run.t):
        rows.append(
            [format(float(t), ".10g")]
            + [fmt(x) for x in to_coi[i]]
            + [fmt(x) for x in to_first[i]]
            + [fmt(x) for x in run.omega_pu[i]]
        )
    return header, rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("cases", nargs="?", type=Path, default=DEFAULT_CASES)
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT)
    ap.add_argument(
        "--step", type=float, default=None, help=f"fixed step for every system (default {STEP_S})"
    )
    ap.add_argument("--only", nargs="*", default=None, help="scenario names (default: all)")
    args = ap.parse_args()
    cases: Path = args.cases.resolve()
    out: Path = args.out.resolve()
    andes.config_logger(stream_level=40, file=False, log_path=str(HERE))

    scenarios = [s for s in SCENARIOS if args.only is None or s.name in args.only]
    if args.only:
        unknown = set(args.only) - {s.name for s in scenarios}
        check(not unknown, f"unknown scenario(s): {sorted(unknown)}")

    systems_out: dict[str, Any] = {}
    tables: dict[str, Any] = {}
    for system, stem in SYSTEMS.items():
        raw = read_raw(cases / system / f"{stem}.raw")
        lf, ss = load_flow(cases / system, system, raw)
        machines, m_sys = machines_table(ss, raw)
        tables[system] = (raw, lf, machines, m_sys)
        branches = {}
        for a, b, ckt in raw.branches:
            branches.setdefault(f"{a}-{b}", []).append(ckt)
        systems_out[system] = {
            "raw": f"{stem}.raw",
            "dyr": f"{stem}.dyr",
            "base_mva": raw.base_mva,
            "frequency_hz": raw.frequency_hz,
            "machines": machines,
            "loadflow": {
                "buses_csv": f"{system}_loadflow_buses.csv",
                "generators_csv": f"{system}_loadflow_generators.csv",
                "iterations": lf["iterations"],
                "final_mismatch_pu": lf["final_mismatch_pu"],
                "tolerance_pu": PFLOW_TOL,
                "max_abs_diff_to_raw_solution": lf["max_abs_diff_to_raw_solution"],
                "flat_start": lf["flat_start"],
            },
        }
        tables[system] = (raw, lf, machines, m_sys, branches)
        print(
            f"{system}: load flow converged in {lf['iterations']} iterations, "
            f"mismatch {lf['final_mismatch_pu']:.2e} p.u.; vs the RAW's stored solution: "
            f"|dV| {lf['max_abs_diff_to_raw_solution']['v_pu']:.2e} p.u., "
            f"|dangle| {lf['max_abs_diff_to_raw_solution']['angle_deg']:.2e} deg; "
            f"flat start: {lf['flat_start']['iterations']} iterations, same solution to "
            f"{lf['flat_start']['max_abs_diff']['v_pu']:.1e} p.u., "
            f"{lf['flat_start']['max_abs_diff']['angle_deg']:.1e} deg"
        )

    scenario_out = []
    trajectories = {}
    for sc in scenarios:
        raw, lf, machines, m_sys, branches = tables[sc.system]
        order = [b for b, _ in raw.generators]
        step = args.step if args.step is not None else STEP_S[sc.system]
        opened = []
        for name in sc.open_branches:
            ckts = branches.get(name)
            check(ckts is not None, f"{sc.name}: branch {name} is not FROM-TO in the RAW")
            check(len(ckts) == 1, f"{sc.name}: branch {name} has circuits {ckts}")
            a, b = name.split("-")
            opened.append({"name": name, "from": int(a), "to": int(b), "ckt": ckts[0]})
        run = simulate(cases / sc.system, sc, step, order)
        half = simulate(cases / sc.system, sc, step / 2, order)
        self_diff = max_angle_diff(run, half, m_sys)
        stock = simulate(cases / sc.system, sc, step, order, reinit=False)
        stock_diff = max_angle_diff(run, stock, m_sys)
        check(
            self_diff["coi_deg"] < SELF_CONSISTENCY_LIMIT_DEG
            and self_diff["machine1_deg"] < SELF_CONSISTENCY_LIMIT_DEG,
            f"{sc.name}: h vs h/2 differ by {self_diff} deg",
        )
        entry: dict[str, Any] = {
            "name": sc.name,
            "system": sc.system,
            "description": sc.description,
            "csv": f"{sc.name}.csv",
            "fault_bus": sc.fault_bus,
            "r_f_pu": sc.r_f,
            "x_f_pu": sc.x_f,
            "bolted": sc.bolted,
            "t_fault_s": sc.t_fault,
            "t_clear_s": sc.t_clear,
            "open_branches": opened,
            "t_end_s": sc.t_end,
            "step_s": step,
            "self_consistency_step_s": step / 2,
            "n_steps": run.n_steps,
            "step_min_s": run.steps_min,
            "step_max_s": run.steps_max,
            "max_newton_iterations_per_step": run.max_newton_iterations,
            "network_resolved_at": run.reinit,
            "self_consistency_h_vs_half_h": self_diff,
            "without_network_resolution_minus_reference": stock_diff,
            "wall_s_informative": {
                "h": run.wall_s,
                "half_h": half.wall_s,
                "without_resolution_h": stock.wall_s,
            },
        }
        to_coi, to_first = relative_angles(run.delta_rad, m_sys)
        entry["max_abs_delta_coi_deg"] = float(np.abs(to_coi).max())
        entry["max_separation_deg"] = float((to_coi.max(axis=1) - to_coi.min(axis=1)).max())
        check(
            entry["max_separation_deg"] < 180.0,
            f"{sc.name}: unstable (separation {entry['max_separation_deg']:.0f} deg); "
            "a reference needs a stable case",
        )
        line = (
            f"{sc.name}: h={step:g} s, {run.n_steps} steps ({run.wall_s:.1f} s); "
            f"h vs h/2: {self_diff['coi_deg']:.2e} deg (COI), "
            f"{self_diff['machine1_deg']:.2e} deg (machine 1), {self_diff['omega_pu']:.2e} p.u.; "
            f"without the post-event network solution: {stock_diff['coi_deg']:.2e} deg (COI); "
            f"max separation {entry['max_separation_deg']:.2f} deg"
        )
        if sc.bolted:
            tenth = simulate(cases / sc.system, sc, step, order, x_f=sc.x_f / 10)
            sens = max_angle_diff(run, tenth, m_sys)
            check(
                sens["coi_deg"] < BOLTED_SENSITIVITY_LIMIT_DEG
                and sens["machine1_deg"] < BOLTED_SENSITIVITY_LIMIT_DEG,
                f"{sc.name}: x_f = {sc.x_f} vs {sc.x_f / 10} differ by {sens} deg",
            )
            entry["bolted_sensitivity_x_f_over_10"] = sens
            line += f"; x_f/10: {sens['coi_deg']:.2e} deg"
        print(line, flush=True)
        scenario_out.append(entry)
        trajectories[sc.name] = (run, m_sys)

    manifest = {
        "generator": "modelgen/bench/andes/reference.py",
        "andes_version": andes.__version__,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "integrator": {
            "method": "ANDES TDS, implicit trapezoidal rule (config.method = 'trapezoid')",
            "step_s": "per scenario (scenarios[].step_s); every step is step_s except those "
            "clipped to land on an event time",
            "fixed_step": True,
            "newton_tolerance": NEWTON_TOL,
            "newton": "honest (Jacobian refreshed every iteration), at most 30 iterations, "
            "no step shrinking (a failure stops the run)",
            "self_consistency": "every scenario repeated at step_s / 2; the largest "
            "difference over the grid is scenarios[].self_consistency_h_vs_half_h",
            "self_consistency_limit_deg": SELF_CONSISTENCY_LIMIT_DEG,
            "network_resolution_after_events": (
                "after every switching event (fault applied, fault cleared with its branch "
                "openings) the algebraic equations are solved by Newton's method with the "
                f"states held, to max |g| <= {REINIT_TOL:g}, and f is re-evaluated there, "
                "before the next step; ANDES' Fault first restores the pre-fault algebraic "
                "values at clearing (its default), which only serves as the starting guess"
            ),
        },
        "output": {
            "grid_step_s": OUTPUT_STEP_S,
            "grid": "t = k * grid_step_s from 0 to t_end_s inclusive; every grid point is an "
            "integration step point (to 1e-9 s)",
            "columns": "t, delta_coi_1_deg..delta_coi_N_deg, delta_rel1_1_deg..delta_rel1_N_deg, "
            "omega_1_pu..omega_N_pu; machine k is the k-th generator record of the RAW file "
            "(systems.*.machines)",
            "delta_coi_k_deg": "rotor angle of machine k minus the centre-of-inertia angle "
            "sum_i M_i delta_i / sum_i M_i, with M_i = 2 H_i * MBASE_i / base_mva "
            "(system base), in degrees",
            "delta_rel1_k_deg": "rotor angle of machine k minus that of machine 1, in degrees",
            "omega_k_pu": "rotor speed in p.u. of the nominal (1.0 = frequency_hz)",
            "events_at_grid_points": "states are continuous, so a value at an event time "
            "is that of either side",
        },
        "model": {
            "machines": "GENCLS (classical): E' = V + I (ra + j x'_d) behind the terminal, "
            "constant |E'|; d delta/dt = 2 pi f (omega - 1); "
            "M d omega/dt = tm - te - D (omega - 1) with te = Re(E' conj(I)) "
            "(air-gap power, includes ra I^2) and tm = te at t = 0",
            "machine_data": "H and D from the DYR (machine base MBASE of the RAW generator), "
            "ra and x'_d from the RAW generator's ZSORCE (machine base); ANDES converts "
            "all to the system base (values in systems.*.machines)",
            "loads": "PQ loads of the load flow converted at t = 0 to constant impedance at "
            "the solved voltage: G = P / V0^2, B = -Q / V0^2 (ANDES PQ config p2z = q2z = 1, "
            "p2p = p2i = q2q = q2i = 0)",
            "fault": "three-phase shunt admittance 1 / (r_f + j x_f) (system p.u.) at the "
            "fault bus from t_fault_s to t_clear_s; a bolted fault is x_f = "
            f"{BOLTED_X_F:g}, r_f = 0 (ANDES needs a non-zero impedance); "
            "bolted_sensitivity_x_f_over_10 shows it is bolted to well within tolerance",
            "branch_opening": "open_branches are switched out at t_clear_s, together with "
            "the fault's removal (ANDES Toggle on the Line)",
            "line_charging": "ANDES' pi model (models/line/line.py): shunt b/2 + b1 at BOTH "
            "ends (the from-end's b1, g1 also at the to end; b1 = g1 = b2 = g2 = 0 in these "
            "files), series admittance 1 / ((r + 1e-8) + j (x + 1e-8)), off-nominal tap on "
            "the from (bus1) side: from-end self term / tap^2, mutual terms / tap",
            "load_flow": "Newton-Raphson; PV generator reactive limits not enforced; "
            "the slack keeps the angle given in the RAW file",
        },
        "systems": systems_out,
        "scenarios": scenario_out,
    }

    out.mkdir(parents=True, exist_ok=True)
    for system, (_raw, lf, _m, _ms, _br) in tables.items():
        write_csv(
            out / f"{system}_loadflow_buses.csv",
            ["bus", "v_pu", "angle_deg"],
            [[b["bus"], fmt(b["v_pu"]), fmt(b["angle_deg"])] for b in lf["buses"]],
        )
        write_csv(
            out / f"{system}_loadflow_generators.csv",
            ["machine", "bus", "id", "p_pu", "q_pu"],
            [
                [g["machine"], g["bus"], g["id"], fmt(g["p_pu"]), fmt(g["q_pu"])]
                for g in lf["generators"]
            ],
        )
    for name, (run, m_sys) in trajectories.items():
        header, rows = trajectory_rows(run, m_sys)
        write_csv(out / f"{name}.csv", header, rows)
    tmp = out / "manifest.json.tmp"
    tmp.write_text(json.dumps(manifest, indent=2) + "\n")
    tmp.replace(out / "manifest.json")
    print(f"wrote {len(trajectories)} scenarios to {out}")
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except CheckFailed as e:
        print(f"reference.py: check failed: {e}", file=sys.stderr)
        sys.exit(1)
