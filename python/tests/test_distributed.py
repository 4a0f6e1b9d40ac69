"""dfl.distributed.sweep on a real Dask LocalCluster of two worker processes: the gathered
frame equals a local ``case.sweep`` (pandas.testing.assert_frame_equal), partitioned Parquet
reads back equal, and a worker killed with SIGKILL mid-sweep costs nothing but a retry."""

from __future__ import annotations

import os
import signal
import threading
import time
from pathlib import Path
from typing import Any, Iterator

import distributed
import numpy as np
import pandas as pd
import pytest
from pandas.testing import assert_frame_equal

import dfl
import dfl.distributed
from cases import heavy_case_toml

# A short horizon keeps the runs quick; the fault sequence is the study's.
T_END = 2.0
GRID = {"op": ["I", "II"], "law": ["none", "proposed"], "lam": [0.005, 0.3, 0.6], "t1": [0.2, 0.45, 0.7]}


@pytest.fixture(scope="module")
def client() -> Iterator[Any]:
    with distributed.LocalCluster(
        n_workers=2, processes=True, threads_per_worker=1, dashboard_address=None, silence_logs=50
    ) as cluster, distributed.Client(cluster) as c:
        yield c


@pytest.fixture(scope="module")
def case() -> dfl.Case:
    return dfl.Case.default()


def assert_read_back_equal(back: pd.DataFrame, want: pd.DataFrame) -> None:
    """A sweep read back from Parquet equals the sweep, but for the dtype of `error`:
    object with None in memory, pandas 3's string dtype with NaN read back."""
    assert_frame_equal(back.drop(columns="error"), want.drop(columns="error"))
    assert list(back["error"].isna()) == list(want["error"].isna())
    ran = want["error"].isna()
    assert list(back.loc[~ran, "error"]) == list(want.loc[~ran, "error"])


def test_sweep_on_the_cluster_equals_the_local_sweep(client: Any, case: dfl.Case) -> None:
    want = case.sweep(GRID, threads=2, t_end=T_END)
    # 36 scenarios in chunks of 5: seven full chunks and a short last one.
    got = dfl.distributed.sweep(client, case, GRID, chunk_size=5, threads=1, t_end=T_END)
    assert_frame_equal(got, want)
    assert want["stable"].any() and not want["stable"].all()  # the grid spans the boundary


def test_sweep_of_rows_keeps_their_order_dtypes_and_optional_columns(client: Any, case: dfl.Case) -> None:
    rows = case.sweep(GRID, threads=2, t_end=T_END)[["op", "law", "lam", "t1"]].iloc[::-1]
    rows = rows.set_axis(range(100, 100 + len(rows)))  # not a RangeIndex from 0: dropped, as locally
    rows["plant"] = ["two-axis" if i % 3 == 0 else None for i in range(len(rows))]
    rows["t2"] = [0.9 if i % 4 == 0 else np.nan for i in range(len(rows))]
    rows["op"] = rows["op"].astype("category")
    want = case.sweep(rows, threads=2, t_end=T_END)
    got = dfl.distributed.sweep(client, case, rows, chunk_size=7, threads=1, t_end=T_END)
    assert_frame_equal(got, want)
    assert isinstance(got["op"].dtype, pd.CategoricalDtype)


def test_sweep_to_parquet_writes_one_file_per_chunk_that_read_back_equal(
    client: Any, case: dfl.Case, tmp_path: Path
) -> None:
    want = case.sweep(GRID, threads=2, t_end=T_END)
    out = tmp_path / "sweep.parquet"
    path = dfl.distributed.sweep(client, case, GRID, chunk_size=10, threads=1, to_parquet=out, t_end=T_END)
    assert path == str(out)
    assert sorted(p.name for p in out.iterdir()) == [f"part-{k:06d}.parquet" for k in range(4)]
    assert_read_back_equal(pd.read_parquet(out), want)
    import dask
    import dask.dataframe as dd

    # Lazily, one partition per chunk (dask turns text columns into pyarrow strings unless
    # told not to).
    with dask.config.set({"dataframe.convert-string": False}):
        lazy = dd.read_parquet(str(out))
        assert lazy.npartitions == 4
        assert_read_back_equal(lazy.compute().reset_index(drop=True), want)
    # A second sweep into the same directory would mix two sweeps' parts: refused.
    with pytest.raises(dfl.InputError, match=r"already holds part files"):
        dfl.distributed.sweep(client, case, GRID, chunk_size=10, to_parquet=out, t_end=T_END)


def test_failed_scenarios_come_back_as_error_rows_not_lost_chunks(client: Any, tmp_path: Path) -> None:
    case = dfl.Case.from_toml(heavy_case_toml())
    # Every scenario at op `heavy` fails (no load-flow solution); chunks of 5 mix failed
    # and good rows, and some chunks fail entirely.
    grid = {"op": ["II", "heavy", "I"], "law": ["none", "proposed"], "lam": [0.005, 0.5], "t1": [0.3, 0.5, 0.7]}
    want = case.sweep(grid, threads=2, t_end=T_END)
    failed = want["op"] == "heavy"
    assert failed.sum() == 12 and want.loc[failed, "error"].notna().all() and want.loc[failed, "stable"].isna().all()
    assert want.loc[~failed, "error"].isna().all() and want.loc[~failed, "stable"].notna().all()
    got = dfl.distributed.sweep(client, case, grid, chunk_size=5, threads=1, t_end=T_END)
    assert_frame_equal(got, want)
    # The same rows through Parquet: one schema for every part (a part with no failed row
    # has an all-None `error`); pandas 3 reads `error` back as its string dtype.
    out = tmp_path / "parts"
    dfl.distributed.sweep(client, case, grid, chunk_size=5, threads=1, to_parquet=out, t_end=T_END)
    assert_read_back_equal(pd.read_parquet(out), want)


def test_bad_input_is_an_input_error_naming_the_grid_row(client: Any, case: dfl.Case, tmp_path: Path) -> None:
    grid = {"op": ["II"], "law": ["none"], "lam": [0.1, 0.2, 0.3, 0.4, 0.5, 1.5], "t1": [0.3]}
    with pytest.raises(dfl.InputError, match=r"^grid row 5: lam 1.5: ") as local:
        case.sweep(grid)
    # Row 5 is row 1 of the third chunk: the message names the grid's row, as locally.
    with pytest.raises(dfl.InputError, match=r"^grid row 5: lam 1.5: ") as remote:
        dfl.distributed.sweep(client, case, grid, chunk_size=2, retries=0)
    assert str(remote.value) == str(local.value)
    # Into Parquet: the chunks before the bad one had written their parts; none is left.
    out = tmp_path / "parts"
    with pytest.raises(dfl.InputError, match=r"^grid row 5: lam 1.5: "):
        dfl.distributed.sweep(client, case, grid, chunk_size=2, retries=0, to_parquet=out)
    assert list(out.iterdir()) == []
    with pytest.raises(dfl.InputError, match=r"^chunk_size 0: "):
        dfl.distributed.sweep(client, case, grid, chunk_size=0)
    with pytest.raises(dfl.InputError, match=r"^unknown option\(s\) tend "):
        dfl.distributed.sweep(client, case, grid, tend=1.0)
    with pytest.raises(dfl.InputError, match=r"^grid: missing column\(s\) t1"):
        dfl.distributed.sweep(client, case, {"op": ["II"], "law": ["none"], "lam": [0.1]})


def test_a_worker_killed_mid_sweep_costs_a_retry_not_a_result(client: Any, case: dfl.Case) -> None:
    # About 2400 scenarios in 60 chunks: a few seconds on two workers.
    grid = {"op": ["II"], "law": ["none", "proposed"], "lam": list(np.linspace(0.005, 0.99, 30)),
            "t1": list(np.linspace(0.15, 0.9, 40))}
    want = case.sweep(grid, threads=2, t_end=T_END)
    pids = client.run(os.getpid)
    assert len(pids) == 2
    got: dict[str, Any] = {}

    def run() -> None:
        try:
            got["frame"] = dfl.distributed.sweep(client, case, grid, chunk_size=40, threads=1, t_end=T_END)
        except BaseException as e:  # reported by the assertion below
            got["error"] = e

    thread = threading.Thread(target=run)
    thread.start()
    # Wait until both workers are busy with chunks, then kill one in the middle of its work.
    victim = None
    deadline = time.monotonic() + 60
    while victim is None and time.monotonic() < deadline:
        busy = [w for w, keys in client.processing().items()
                if any(str(k).startswith("dfl-sweep-chunk-") for k in keys)]
        if len(busy) == 2:
            victim = busy[0]
        else:
            time.sleep(0.01)
    assert victim is not None, "the workers never got a chunk"
    time.sleep(0.2)
    os.kill(pids[victim], signal.SIGKILL)
    killed_mid_sweep = thread.is_alive()
    thread.join(timeout=120)
    assert not thread.is_alive(), "the sweep did not finish after the kill"
    assert "error" not in got, got.get("error")
    assert killed_mid_sweep, "the sweep had finished before the kill: make the grid bigger"
    assert_frame_equal(got["frame"], want)
    # The nanny restarted the killed worker: two workers again, one of them a new process.
    client.wait_for_workers(2, timeout=60)
    now = client.run(os.getpid)
    assert pids[victim] not in now.values()
