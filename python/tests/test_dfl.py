"""The Python package against the `dfl` command line: the same numbers to the last bit
(the same CSV text), errors that name the field, and runs that release the GIL.

The `dfl` binary is taken from $DFL_BIN, else built with cargo in the repository
(`target/debug/dfl`)."""

from __future__ import annotations

import csv
import re
import json
import os
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import dfl
from cases import heavy_case_toml

REPO = Path(__file__).resolve().parents[2]
# A short horizon keeps the debug-built CLI quick; the fault sequence is the study's.
T_END = 2.0


@pytest.fixture(scope="session")
def dfl_bin() -> str:
    env = os.environ.get("DFL_BIN")
    if env:
        return env
    subprocess.run(["cargo", "build", "--quiet", "-p", "dfl-runtime", "--bin", "dfl"], cwd=REPO, check=True)
    return str(REPO / "target" / "debug" / "dfl")


def cli(dfl_bin: str, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([dfl_bin, *args], cwd=REPO, capture_output=True, text=True)


def cli_json(dfl_bin: str, *args: str) -> dict:
    p = cli(dfl_bin, *args, "--json")
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout)


@pytest.fixture(scope="session")
def case() -> dfl.Case:
    return dfl.Case.default()


def test_case_accessors_and_toml_round_trip(case: dfl.Case) -> None:
    assert case.operating_points == ["I", "II"]
    assert case.machines == ["G1", "G2"]
    again = dfl.Case.from_toml(case.to_toml())
    assert again.to_toml() == case.to_toml()
    loaded = dfl.Case.load(REPO / "runtime" / "cases" / "study.toml")
    assert loaded.machines == case.machines


def test_simulate_equals_cli_csv_and_json(case: dfl.Case, dfl_bin: str, tmp_path: Path) -> None:
    out = tmp_path / "traj.csv"
    args = ["simulate", "--op", "II", "--lambda", "0.005", "--t1", "0.64", "--law", "proposed", "--tend", str(T_END)]
    summary = cli_json(dfl_bin, *args, "--out", str(out))
    r = case.simulate(op="II", lam=0.005, t1=0.64, law="proposed", t_end=T_END)
    text = out.read_text()
    assert r.csv_text() == text
    assert r.summary == summary
    assert r.summary["machines"] == case.machines
    assert r.summary["field_drive"] == ["law proposed"] * len(case.machines)
    # The frame holds the same numbers: every float parses back to the same bits.
    lines = text.splitlines()
    ref = np.array([[float(x) for x in line.split(",")] for line in lines[1:]])
    assert list(r.frame.columns) == lines[0].split(",")[1:]
    assert r.frame.index.name == "t"
    np.testing.assert_array_equal(r.frame.index.to_numpy(), ref[:, 0])
    np.testing.assert_array_equal(r.frame.to_numpy(), ref[:, 1:])


def test_simulate_options_reach_the_run(case: dfl.Case, dfl_bin: str, tmp_path: Path) -> None:
    # Sequence I, two-axis plant, own output step and tolerances.
    out = tmp_path / "traj.csv"
    args = ["simulate", "--op", "I", "--lambda", "0.3", "--t1", "0.3", "--t2", "0.5", "--plant", "two-axis",
            "--law", "alternative", "--tend", "1.5", "--out-step", "0.05", "--rtol", "1e-5", "--atol", "1e-6"]
    summary = cli_json(dfl_bin, *args, "--out", str(out))
    r = case.simulate(op="I", lam=0.3, t1=0.3, t2=0.5, plant="two-axis", law="alternative", t_end=1.5,
                      out_step=0.05, rtol=1e-5, atol=1e-6)
    assert r.csv_text() == out.read_text()
    assert r.summary == summary


def test_loadflow_equals_cli(case: dfl.Case, dfl_bin: str) -> None:
    ref = cli_json(dfl_bin, "loadflow", "--op", "II")
    lf = case.loadflow("II")
    assert set(lf) == set(ref)
    for k, v in ref.items():
        if isinstance(v, list) and v and isinstance(v[0], dict):
            assert lf[k] == v  # buses: [{name, v_pu, angle_deg}]
        elif k == "machines":
            assert lf[k] == v == case.machines
        elif isinstance(v, list):
            want = np.array([np.nan if x is None else x for x in v], dtype=float)
            np.testing.assert_array_equal(lf[k], want)
            assert isinstance(lf[k], np.ndarray)
        else:
            assert lf[k] == v


def test_import_file_equals_cli(dfl_bin: str) -> None:
    # The full IEEE 14 (GENROU, exciters, governors, a stabilizer) imported from Python
    # is the case `dfl case import` writes, and its warnings are the CLI's, as warnings.
    raw = REPO / "runtime" / "cases" / "ieee14" / "ieee14.raw"
    dyr = REPO / "runtime" / "cases" / "ieee14" / "ieee14.dyr"
    p = cli(dfl_bin, "case", "import", str(raw), "--dyr", str(dyr), "--no-q-limits")
    assert p.returncode == 0, p.stderr
    with pytest.warns(dfl.CaseImportWarning) as record:
        case = dfl.Case.import_file(raw, dyr=dyr, no_q_limits=True)
    cli_warnings = [ln.removeprefix("warning: ") for ln in p.stderr.splitlines() if ln.startswith("warning: ")]
    assert cli_warnings, "the IEEE 14 files import with warnings (the ones the CLI prints)"
    assert [str(w.message) for w in record] == cli_warnings
    assert dfl.Case.from_toml(p.stdout).to_toml() == case.to_toml()
    assert len(case.machines) == 5
    # A network without dynamic data: a load-flow case, each machine named in a warning.
    with pytest.warns(dfl.CaseImportWarning) as record:
        lf_only = dfl.Case.import_file(raw)
    assert sum("load-flow only" in str(w.message) for w in record) == len(lf_only.machines) == 5
    lf = lf_only.loadflow("base")
    assert lf["network_only"] is True and lf["machines"] == lf_only.machines
    ref = cli_json(dfl_bin, "loadflow", "--case", str(raw))
    assert set(lf) == set(ref) and lf["buses"] == ref["buses"] and lf["bus"] == ref["bus"]
    for k in ("p_e", "q_e", "v_t"):
        np.testing.assert_array_equal(lf[k], np.array(ref[k]))
    assert len(lf["buses"]) == 14 and lf["mismatch"] < 1e-8


def test_import_file_bad_input(tmp_path: Path) -> None:
    raw = REPO / "runtime" / "cases" / "ieee14" / "ieee14.raw"
    with pytest.raises(dfl.InputError, match=r"frequency 0 Hz"):
        dfl.Case.import_file(raw, frequency=0.0)
    with pytest.raises(dfl.InputError, match=r"model = \"three-axis\""):
        dfl.Case.import_file(raw, model="three-axis")
    with pytest.raises(dfl.InputError, match=r"default_dynamics = \"gencls\""):
        dfl.Case.import_file(raw, default_dynamics="gencls")
    missing = tmp_path / "nothing.raw"
    with pytest.raises(dfl.InputError, match=re.escape(str(missing))):
        dfl.Case.import_file(missing)
    bad = tmp_path / "bad.m"
    bad.write_text("function mpc = bad\nmpc.version = '2';\nmpc.baseMVA = abc;\n")
    with pytest.raises(dfl.InputError, match=r"bad\.m:3"):
        dfl.Case.import_file(bad)


def test_cct_and_lq_equal_cli(case: dfl.Case, dfl_bin: str) -> None:
    ref = cli_json(dfl_bin, "cct", "--op", "II", "--lambda", "0.5", "--tol", "0.02", "--max", "1", "--tend", str(T_END))
    assert case.cct(op="II", lam=0.5, tol=0.02, max=1.0, t_end=T_END) == ref
    assert ref["scan"] == 8
    ref0 = cli_json(dfl_bin, "cct", "--op", "II", "--lambda", "0.5", "--tol", "0.02", "--max", "1", "--tend", str(T_END),
                    "--scan", "0")
    assert case.cct(op="II", lam=0.5, tol=0.02, max=1.0, t_end=T_END, scan=0) == ref0
    with pytest.raises(ValueError, match="scan = -1"):
        case.cct(op="II", lam=0.5, scan=-1)
    ref = cli_json(dfl_bin, "lq", "--machine", "2", "--q", "500,10,1", "--r", "2")
    lq = case.lq(2, q=[500, 10, 1], r=2.0)
    assert lq["source"] == ref["source"] == "lq"
    np.testing.assert_array_equal(lq["k"], np.array(ref["k"]))
    np.testing.assert_array_equal(lq["eigenvalues"], np.array([complex(a, b) for a, b in ref["eigenvalues"]]))


def test_bus_fault_equals_cli(dfl_bin: str, tmp_path: Path) -> None:
    # WSCC 9 (slack machine, no infinite bus): a fault through j0.01 at bus 7 cleared by
    # opening 7-5, as `dfl simulate --fault-bus 7 --x-f 0.01 --open 7-5`.
    path = REPO / "runtime" / "cases" / "wscc9" / "wscc9.toml"
    w = dfl.Case.load(path)
    (op,) = w.operating_points
    out = tmp_path / "bus.csv"
    args = ["simulate", "--case", str(path), "--fault-bus", "7", "--x-f", "0.01", "--t0", "0.1", "--t1", "0.2",
            "--open", "7-5", "--tend", "1.5"]
    summary = cli_json(dfl_bin, *args, "--out", str(out))
    r = w.simulate(op=op, lam=None, t1=0.2, t0=0.1, fault_bus="7", x_f=0.01, open=["7-5"], t_end=1.5)
    assert r.csv_text() == out.read_text()
    assert r.summary == summary
    ref = cli_json(dfl_bin, "cct", "--case", str(path), "--fault-bus", "7", "--open", "7-5", "--tol", "0.01",
                   "--max", "0.5", "--tend", "1.5")
    assert w.cct(op=op, lam=None, fault_bus="7", open=["7-5"], tol=0.01, max=0.5, t_end=1.5) == ref
    with pytest.raises(dfl.InputError, match="fault_bus 99: no such bus"):
        w.simulate(op=op, lam=None, t1=0.2, fault_bus="99")
    with pytest.raises(dfl.InputError, match="open: branches are opened with a bus fault"):
        w.simulate(op=op, lam=0.5, t1=0.2, line="7-5", open=["7-5"])
    with pytest.raises(dfl.InputError, match="lam is required for a line fault"):
        w.simulate(op=op, lam=None, t1=0.2, line="7-5")


SWEEP = {"op": ["II"], "law": ["none", "proposed"], "lam": [0.005, 0.5], "t1": [0.2, 0.45, 0.7]}


def test_sweep_equals_cli_csv(case: dfl.Case, dfl_bin: str, tmp_path: Path) -> None:
    out = tmp_path / "sweep.csv"
    p = cli(dfl_bin, "sweep", "--op", "II", "--laws", "none,proposed", "--lambda", "0.005,0.5", "--t1", "0.2,0.45,0.7",
            "--tend", str(T_END), "--quiet", "--out", str(out))
    assert p.returncode == 0, p.stderr
    with open(out, newline="") as f:
        rows = list(csv.DictReader(f))
    ref = {k: [row[k] for row in rows] for k in rows[0]}
    assert ref.pop("error") == [""] * len(rows)
    ref = {k: v if k in ("op", "law") else np.array([float(x) for x in v]) for k, v in ref.items()}
    got = case.sweep(SWEEP, threads=2, t_end=T_END)
    assert list(got.columns) == ["op", "law", "lam", "t1", "stable", "max_separation_deg", "error"]
    assert got["stable"].dtype == "boolean"
    assert got["error"].dtype == object
    assert all(e is None for e in got["error"])
    assert list(got["op"]) == list(ref["op"]) and list(got["law"]) == list(ref["law"])
    np.testing.assert_array_equal(got["lam"].to_numpy(), ref["lambda"])
    np.testing.assert_array_equal(got["t1"].to_numpy(), ref["t1"])
    np.testing.assert_array_equal(got["stable"].to_numpy(), ref["stable"].astype(bool))
    np.testing.assert_array_equal(got["max_separation_deg"].to_numpy(), ref["max_separation_deg"])
    assert got["stable"].any() and not got["stable"].all()  # the grid spans the boundary


def test_sweep_of_rows_keeps_grid_order_and_thread_count_does_not_matter(case: dfl.Case) -> None:
    full = case.sweep(SWEEP, threads=2, t_end=T_END)
    rows = full[["op", "law", "lam", "t1"]].iloc[::-1].copy()
    # The default case's machines are one-axis: the override and an empty cell (None, the
    # case's models) give the same runs.
    rows["plant"] = ["one-axis" if i % 2 else None for i in range(len(rows))]
    rows["t2"] = np.nan
    back = case.sweep(rows, threads=1, t_end=T_END)
    assert list(back.columns) == ["op", "law", "lam", "t1", "plant", "t2", "stable", "max_separation_deg", "error"]
    np.testing.assert_array_equal(back["max_separation_deg"].to_numpy(), full["max_separation_deg"].to_numpy()[::-1])
    np.testing.assert_array_equal(back["stable"].to_numpy(), full["stable"].to_numpy()[::-1])


def test_failed_scenarios_are_error_rows_as_in_the_cli(dfl_bin: str, tmp_path: Path) -> None:
    case_file = tmp_path / "heavy.toml"
    case_file.write_text(heavy_case_toml())
    out = tmp_path / "sweep.csv"
    p = cli(dfl_bin, "sweep", "--case", str(case_file), "--op", "II,heavy", "--laws", "none", "--lambda", "0.005,0.5",
            "--t1", "0.3,0.7", "--tend", str(T_END), "--quiet", "--out", str(out))
    assert p.returncode == 0, p.stderr
    with open(out, newline="") as f:
        rows = list(csv.DictReader(f))
    got = dfl.Case.load(case_file).sweep(
        {"op": ["II", "heavy"], "law": ["none"], "lam": [0.005, 0.5], "t1": [0.3, 0.7]}, threads=2, t_end=T_END
    )
    assert len(got) == len(rows) == 8
    failed = got["op"] == "heavy"
    # The failed rows: no verdict, the CLI's message; the others ran and have no error.
    assert got.loc[failed, "stable"].isna().all() and got.loc[failed, "max_separation_deg"].isna().all()
    assert list(got.loc[failed, "error"]) == [r["error"] for r in rows if r["op"] == "heavy"]
    assert all("operating point heavy: load flow did not converge" in e for e in got.loc[failed, "error"])
    assert all(e is None for e in got.loc[~failed, "error"])
    assert got.loc[~failed, "stable"].notna().all()
    assert list(got.loc[~failed, "stable"]) == [r["stable"] == "1" for r in rows if r["op"] == "II"]
    np.testing.assert_array_equal(got.loc[~failed, "max_separation_deg"].to_numpy(),
                                  [float(r["max_separation_deg"]) for r in rows if r["op"] == "II"])


def test_input_errors_name_the_field(case: dfl.Case, dfl_bin: str) -> None:
    assert issubclass(dfl.InputError, ValueError)
    with pytest.raises(dfl.InputError, match=r"^lam 2: "):
        case.simulate(op="II", lam=2.0, t1=0.64)
    # The same message as the CLI's, with the Python argument's name for the flag's.
    p = cli(dfl_bin, "simulate", "--op", "II", "--lambda", "2", "--t1", "0.64")
    assert p.returncode == 2
    with pytest.raises(dfl.InputError) as e:
        case.simulate(op="II", lam=2.0, t1=0.64)
    assert p.stderr.strip() == "error: " + str(e.value).replace("lam 2", "--lambda 2", 1)
    with pytest.raises(dfl.InputError, match=r"^op X: no such operating point \(the case has: I, II\)"):
        case.simulate(op="X", lam=0.5, t1=0.64)
    with pytest.raises(dfl.InputError, match=r"^t1 0.05: .*t0 = 0.1"):
        case.simulate(op="II", lam=0.5, t1=0.05)
    with pytest.raises(dfl.InputError, match=r'^law "fast": expected one of none, existing, alternative, proposed'):
        case.simulate(op="II", lam=0.5, t1=0.64, law="fast")
    with pytest.raises(dfl.InputError, match=r"^rtol 2: must be in \(0, 1\)"):
        case.simulate(op="II", lam=0.5, t1=0.64, rtol=2.0)
    with pytest.raises(dfl.InputError, match=r"^out_step -1: must be positive"):
        case.simulate(op="II", lam=0.5, t1=0.64, out_step=-1.0)
    with pytest.raises(dfl.InputError, match=r"^machine 7: the case has machines 1..=2"):
        case.lq(7)
    with pytest.raises(dfl.InputError, match=r"^tol 0: must be positive"):
        case.cct(op="II", lam=0.5, tol=0.0)
    with pytest.raises(dfl.InputError, match=r"^grid row 3: lam 1.5: "):
        case.sweep({"op": ["II"], "law": ["none"], "lam": [0.1, 0.2, 0.3, 1.5], "t1": [0.3]})
    with pytest.raises(dfl.InputError, match=r"^grid: missing column\(s\) t1"):
        case.sweep({"op": ["II"], "law": ["none"], "lam": [0.1]})
    with pytest.raises(dfl.InputError, match=r"^threads 0"):
        case.sweep(SWEEP, threads=0)


def test_case_errors_name_file_line_and_field(tmp_path: Path) -> None:
    text = dfl.Case.default().to_toml().replace("h_s = ", "h_s = -", 1)
    assert "h_s = -" in text
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    with pytest.raises(dfl.InputError) as e:
        dfl.Case.load(bad)
    msg = str(e.value)
    # FILE:LINE: machines[k].h_s = -...: the file, the line and the field.
    assert re.search(re.escape(str(bad)) + r":\d+: machines\[\d\]\.h_s = -", msg), msg
    with pytest.raises(dfl.InputError, match="line 1"):
        dfl.Case.from_toml("name = [")
    with pytest.raises(dfl.InputError, match="missing.toml"):
        dfl.Case.load(tmp_path / "missing.toml")


def test_runs_release_the_gil(case: dfl.Case) -> None:
    # A sweep runs in a second thread; this thread keeps executing Python meanwhile.
    # If the call held the GIL, no tick of this thread could fall in its middle half.
    # 1000 scenarios: about 0.5 s on an idle core of the CI machine (200 were under 0.1 s).
    grid = {"op": ["II"], "law": ["none", "proposed"], "lam": list(np.linspace(0.005, 0.99, 20)),
            "t1": list(np.linspace(0.2, 0.9, 25))}
    span: dict[str, float] = {}

    def work() -> None:
        span["start"] = time.perf_counter()
        case.sweep(grid, threads=1)
        span["end"] = time.perf_counter()

    ticks = []
    t = threading.Thread(target=work)
    t.start()
    while t.is_alive():
        ticks.append(time.perf_counter())
        time.sleep(0.001)
    t.join()
    start, end = span["start"], span["end"]
    q = (end - start) / 4
    inside = [x for x in ticks if start + q < x < end - q]
    assert end - start > 0.1, "the sweep is too short to tell"
    assert len(inside) >= 5, (end - start, len(inside))


def test_method_and_network_equal_cli(dfl_bin: str, tmp_path: Path) -> None:
    # The integrator (`--method`) and the network form (`--network`) reach the run: the same
    # CSV text as the CLI, for a simulation, a CCT and a sweep.
    path = REPO / "runtime" / "cases" / "wscc9" / "wscc9.toml"
    w = dfl.Case.load(path)
    (op,) = w.operating_points
    out = tmp_path / "m.csv"
    args = ["simulate", "--case", str(path), "--fault-bus", "7", "--x-f", "0.01", "--t1", "0.2", "--open", "7-5",
            "--tend", "1.0", "--method", "rodas5p", "--network", "unreduced"]
    summary = cli_json(dfl_bin, *args, "--out", str(out))
    r = w.simulate(op=op, lam=None, t1=0.2, fault_bus="7", x_f=0.01, open=["7-5"], t_end=1.0,
                   method="rodas5p", network="unreduced")
    assert r.csv_text() == out.read_text()
    assert r.summary == summary
    # A different method is a different run (not the default silently).
    d = w.simulate(op=op, lam=None, t1=0.2, fault_bus="7", x_f=0.01, open=["7-5"], t_end=1.0)
    assert d.csv_text() != r.csv_text()
    ref = cli_json(dfl_bin, "cct", "--case", str(path), "--fault-bus", "7", "--open", "7-5", "--tol", "0.01",
                   "--max", "0.5", "--tend", "1.0", "--method", "rodas5p")
    assert w.cct(op=op, lam=None, fault_bus="7", open=["7-5"], tol=0.01, max=0.5, t_end=1.0, method="rodas5p") == ref


def test_sweep_method_equals_cli(case: dfl.Case, dfl_bin: str, tmp_path: Path) -> None:
    out = tmp_path / "sweep.csv"
    p = cli(dfl_bin, "sweep", "--op", "II", "--laws", "none,proposed", "--lambda", "0.5", "--t1", "0.2,0.7",
            "--tend", str(T_END), "--method", "rodas5p", "--quiet", "--out", str(out))
    assert p.returncode == 0, p.stderr
    got = case.sweep({"op": ["II"], "law": ["none", "proposed"], "lam": [0.5], "t1": [0.2, 0.7]}, t_end=T_END,
                     method="rodas5p")
    with out.open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(got) == 4
    for row, (_, g) in zip(rows, got.iterrows()):
        assert row["law"] == g["law"]
        assert (row["stable"] == "1") == bool(g["stable"])
        assert float(row["max_separation_deg"]) == g["max_separation_deg"]


def test_method_and_network_errors_name_the_argument(case: dfl.Case) -> None:
    with pytest.raises(dfl.InputError, match=r'^method "euler": expected one of auto, radau5, rodas5p'):
        case.simulate(op="II", lam=0.5, t1=0.64, method="euler")
    with pytest.raises(dfl.InputError, match=r'^network "sparse": expected one of reduced, unreduced, auto'):
        case.simulate(op="II", lam=0.5, t1=0.64, network="sparse")
    with pytest.raises(dfl.InputError, match=r'^grid row 0: method "euler"'):
        case.sweep({"op": ["II"], "law": ["none"], "lam": [0.5], "t1": [0.3]}, method="euler")


WSCC9 = REPO / "runtime" / "cases" / "wscc9" / "wscc9.toml"
IEEE14 = REPO / "runtime" / "cases" / "ieee14" / "ieee14.toml"


def test_eig_equals_cli(dfl_bin: str) -> None:
    # IEEE 14 with its exciters, governors and stabilizer: the pre-fault modes.
    w = dfl.Case.load(IEEE14)
    ref = cli_json(dfl_bin, "eig", "--case", str(IEEE14), "--stage", "pre")
    modes = w.eig(stage="pre")
    assert list(modes.columns) == ["re", "im", "freq_hz", "damping_ratio", "dominant"]
    assert len(modes) == len(ref["eigenvalues"])
    assert np.array_equal(modes["re"].to_numpy(), np.array([m["re"] for m in ref["eigenvalues"]]))
    assert np.array_equal(modes["im"].to_numpy(), np.array([m["im"] for m in ref["eigenvalues"]]))
    assert modes["dominant"].iloc[0] == ref["eigenvalues"][0]["dominant"]
    assert modes.attrs["machines"] == ref["machines"]
    with pytest.raises(dfl.InputError, match='stage "mid"'):
        w.eig(stage="mid")


def test_screen_equals_cli(dfl_bin: str) -> None:
    w = dfl.Case.load(WSCC9)
    ref = cli_json(dfl_bin, "screen", "--case", str(WSCC9), "--branches", "7-5,8-9", "--x-f", "0.01")
    frame = w.screen(branches=["7-5", "8-9"], x_f=0.01, threads=2)
    assert list(frame.columns) == ["branch", "end_bus", "law", "lower_s", "upper_s", "islands", "failure", "error"]
    assert len(frame) == len(ref) == 4
    for (_, row), r in zip(frame.iterrows(), ref):
        assert (row["branch"], row["end_bus"], row["law"]) == (r["branch"], r["end_bus"], r["law"])
        assert row["lower_s"] == r["lower_s"]
        assert (np.isnan(row["upper_s"]) and r["upper_s"] is None) or row["upper_s"] == r["upper_s"]
        assert row["failure"] == r["failure"] and row["error"] == r["error"]
    # Ranked by the uncontrolled CCT, shortest first.
    cct = frame["lower_s"].to_numpy()
    assert np.all(np.diff(cct) >= 0)
    with pytest.raises(dfl.InputError, match="branches 9-11: no such line or transformer"):
        w.screen(branches=["9-11"])
    with pytest.raises(dfl.InputError, match='faults "all"'):
        w.screen(faults="all")
    # With a scan: the same CCTs (monotone here) and the scan's two columns, as the CLI's.
    ref = cli_json(dfl_bin, "screen", "--case", str(WSCC9), "--branches", "7-5,8-9", "--x-f", "0.01", "--scan", "4")
    scanned = w.screen(branches=["7-5", "8-9"], x_f=0.01, threads=2, scan=4)
    assert list(scanned.columns)[-2:] == ["non_monotone_unstable_s", "non_monotone_stable_s"]
    assert [r["non_monotone"] for r in ref] == [None] * 4
    assert scanned["non_monotone_unstable_s"].isna().all()
    np.testing.assert_array_equal(scanned["lower_s"].to_numpy(), frame["lower_s"].to_numpy())
    with pytest.raises(ValueError, match="scan = -1"):
        w.screen(scan=-1)


def test_ranking_screen_equals_cli(dfl_bin: str) -> None:
    w = dfl.Case.load(WSCC9)
    ref = cli_json(dfl_bin, "screen", "--case", str(WSCC9), "--top", "2", "--rank-t1", "0.3")
    frame = w.screen(top=2, rank_t1=0.3, threads=2)
    assert list(frame.columns)[-4:] == ["rank", "stable_at_rank_t1", "max_separation_at_rank_deg", "cct_searched"]
    assert len(frame) == len(ref) == 18
    for (_, row), r in zip(frame.iterrows(), ref):
        assert (row["branch"], row["end_bus"], row["rank"]) == (r["branch"], r["end_bus"], r["rank"])
        assert bool(row["cct_searched"]) == r["cct_searched"]
        if r["max_separation_at_rank_deg"] is None:
            assert np.isnan(row["max_separation_at_rank_deg"]) and r["failure"] == "islanded"
        else:
            assert row["max_separation_at_rank_deg"] == r["max_separation_at_rank_deg"]
    assert int(frame["cct_searched"].sum()) == 2
    with pytest.raises(dfl.InputError, match="top 0"):
        w.screen(top=0)
    with pytest.raises(dfl.InputError, match="rank_t1"):
        w.screen(rank_t1=0.3)


def test_sweep_of_bus_faults_equals_simulate() -> None:
    w = dfl.Case.load(WSCC9)
    (op,) = w.operating_points
    grid = {"op": [op], "law": ["none"], "fault_bus": ["7"], "open": ["7-5"], "t1": [0.2, 0.5]}
    out = w.sweep(grid, t_end=1.5)
    assert list(out["stable"]) == [True, False]
    for k, t1 in enumerate([0.2, 0.5]):
        r = w.simulate(op=op, lam=None, t1=t1, fault_bus="7", open=["7-5"], t_end=1.5)
        assert bool(out["stable"][k]) == r.summary["stable"]
    with pytest.raises(dfl.InputError, match="grid row 0: lam is required for a line fault"):
        w.sweep({"op": [op], "law": ["none"], "t1": [0.2], "fault_bus": [None]})
