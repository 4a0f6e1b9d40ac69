"""Sweeps that scale out on Dask distributed.

:func:`sweep` splits a scenario grid into chunks of ``chunk_size`` rows and runs each chunk
as one Dask task on a worker; the task rebuilds the case from its TOML text and runs the
chunk with :meth:`dfl.Case.sweep` (multi-threaded in Rust on the worker). The results come
back as one DataFrame in grid order, equal to a local ``case.sweep(grid)``.

The same code runs on one machine (``distributed.LocalCluster``) and on a real cluster: a
``dask_jobqueue.SLURMCluster`` (or PBS, SGE, ...) or a ``dask_kubernetes`` cluster, whose
``Client`` is passed as ``client``. Every worker needs the ``dfl`` package installed.

A task whose worker dies is run again elsewhere by the scheduler (up to the scheduler's
``distributed.scheduler.allowed-failures``); a task that raises is retried ``retries``
times. A scenario that fails (no load-flow solution, a failed simulation) does not fail
its chunk: it comes back as a row whose ``error`` column holds the message and whose
``stable`` and ``max_separation_deg`` are missing (see :meth:`dfl.Case.sweep`).

>>> from distributed import Client, LocalCluster
>>> import dfl, dfl.distributed
>>> with LocalCluster(n_workers=2, threads_per_worker=1) as cluster, Client(cluster) as client:
...     frame = dfl.distributed.sweep(client, dfl.Case.default(),
...                                   {"op": ["II"], "law": ["none", "proposed"],
...                                    "lam": [0.1, 0.5], "t1": [0.3, 0.6]}, chunk_size=2)
"""

from __future__ import annotations

import functools
import os
import re
from typing import Any, Mapping, Optional, Sequence, Union, overload

import pandas as pd

from . import Case, InputError, _grid_frame

__all__ = ["sweep"]

_GRID_ROW = re.compile(r"^grid row (\d+)")

Grid = Union[pd.DataFrame, Mapping[str, Sequence[Any]]]


@functools.lru_cache(maxsize=4)
def _case_from_toml(text: str) -> Case:
    # A worker runs many chunks of the same case: parse and validate its text once.
    return Case.from_toml(text)


def _chunk_file(directory: str, index: int) -> str:
    # Zero-padded: the files' name order is the chunks' grid order.
    return os.path.join(directory, f"part-{index:06d}.parquet")


def _run_chunk(
    case_toml: str,
    first_row: int,
    columns: dict[str, list[Any]],
    threads: Optional[int],
    options: dict[str, Any],
    parquet_file: Optional[str],
    parquet_schema: Any = None,
) -> Union[pd.DataFrame, int]:
    """One Dask task: the chunk's scenarios (plain column lists) on the case given as TOML.

    Returns the chunk's result frame or, with ``parquet_file``, writes it there (pyarrow,
    written to a temporary name and renamed, so a retried task never leaves half a file)
    and returns its row count."""
    case = _case_from_toml(case_toml)
    try:
        result = case.sweep(pd.DataFrame(columns), threads=threads, **options)
    except InputError as e:
        # "grid row K" of the chunk is row first_row + K of the grid.
        msg = _GRID_ROW.sub(lambda m: f"grid row {first_row + int(m.group(1))}", str(e), count=1)
        raise InputError(msg) from None
    if parquet_file is None:
        return result
    import pyarrow as pa
    import pyarrow.parquet as pq

    tmp = f"{parquet_file}.tmp-{os.getpid()}"
    # One schema for every chunk (a chunk whose `error` or `plant` cells are all None
    # would otherwise get a column of type null).
    pq.write_table(pa.Table.from_pandas(result, schema=parquet_schema, preserve_index=False), tmp)
    os.replace(tmp, parquet_file)
    return len(result)


@overload
def sweep(
    client: Any,
    case: Case,
    grid: Grid,
    chunk_size: int = ...,
    threads: Optional[int] = ...,
    to_parquet: None = ...,
    retries: int = ...,
    **options: Any,
) -> pd.DataFrame: ...


@overload
def sweep(
    client: Any,
    case: Case,
    grid: Grid,
    chunk_size: int = ...,
    threads: Optional[int] = ...,
    *,
    to_parquet: Union[str, "os.PathLike[str]"],
    retries: int = ...,
    **options: Any,
) -> str: ...


def sweep(
    client: Any,
    case: Case,
    grid: Grid,
    chunk_size: int = 64,
    threads: Optional[int] = None,
    to_parquet: Optional[Union[str, "os.PathLike[str]"]] = None,
    retries: int = 2,
    **options: Any,
) -> Union[pd.DataFrame, str]:
    """Run ``grid`` on the Dask cluster behind ``client``, ``chunk_size`` scenarios a task.

    ``grid``: as for :meth:`dfl.Case.sweep` (a DataFrame with one row per scenario, or a
    dict of lists whose Cartesian product is taken, last key fastest). ``threads``: Rust
    threads per chunk on the worker (None: all of the worker machine's cores; set it to the
    worker's ``threads_per_worker`` share to avoid oversubscribing). ``retries``: how many
    times a task that raises is run again. ``options``: ``t_end``, ``rtol``, ``atol``, ``t0``,
    ``line``, ``circuit``, ``method``, ``network``, passed to every chunk's :meth:`dfl.Case.sweep`.

    Returns the DataFrame a local ``case.sweep(grid, **options)`` returns (the grid's
    columns and dtypes, then the result columns, in grid order, with a fresh RangeIndex).

    ``to_parquet=DIR``: for grids too large to gather, each worker writes its chunk's
    result frame with pyarrow to ``DIR/part-NNNNNN.parquet`` (one file per chunk, numbered in
    grid order; DIR must be reachable by every worker, e.g. a shared file system) and nothing
    but row counts travel back; returns DIR as a string. ``pandas.read_parquet(DIR)`` or
    ``dask.dataframe.read_parquet(DIR)`` reads it (the chunks in file-name order, which is
    grid order). Every file has one Arrow schema: the grid's columns as pyarrow infers them
    from the grid, ``stable`` bool, ``max_separation_deg`` double, ``error`` string (all
    nullable); pandas 3 reads ``error`` back as its string dtype (NaN where None). If the
    sweep raises (bad input), the parts it wrote are removed."""
    if isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size < 1:
        raise InputError(f"chunk_size {chunk_size!r}: expected a positive integer")
    if isinstance(retries, bool) or not isinstance(retries, int) or retries < 0:
        raise InputError(f"retries {retries!r}: expected a non-negative integer")
    if threads is not None and (isinstance(threads, bool) or not isinstance(threads, int) or threads < 1):
        raise InputError(f"threads {threads!r}: expected a positive integer or None")
    known = {"t_end", "rtol", "atol", "t0", "line", "circuit", "method", "network"}
    unknown = sorted(set(options) - known)
    if unknown:
        raise InputError(f"unknown option(s) {', '.join(unknown)} (known: {', '.join(sorted(known))})")
    frame = _grid_frame(grid)
    text = case.to_toml()
    directory: Optional[str] = None
    schema = None
    if to_parquet is not None:
        schema = _result_schema(frame)
        directory = os.fspath(to_parquet)
        os.makedirs(directory, exist_ok=True)
        stale = [f for f in os.listdir(directory) if f.startswith("part-") and f.endswith(".parquet")]
        if stale:
            raise InputError(f"to_parquet {directory!r}: already holds part files ({stale[0]}, ...); give an empty directory")

    starts = list(range(0, len(frame), chunk_size))
    futures = []
    for k, start in enumerate(starts):
        chunk = frame.iloc[start : start + chunk_size]
        columns = {str(c): chunk[c].tolist() for c in chunk.columns}
        target = None if directory is None else _chunk_file(directory, k)
        futures.append(
            client.submit(
                _run_chunk, text, start, columns, threads, dict(options), target, schema,
                key=f"dfl-sweep-chunk-{k}-{_token(text, start, columns, threads, options, target)}",
                retries=retries,
            )
        )
    try:
        results = client.gather(futures)
    except BaseException:
        if directory is not None:
            # Nothing half-written: the parts of a failed sweep are removed. A task already
            # running on a worker cannot be stopped (cancelling only drops its result, the
            # thread goes on and may still write its part), so wait until every task has
            # ended, then remove the parts and any temporary file of an interrupted write.
            from distributed import wait

            # (The directory held no part file when the sweep began: every one is ours.)
            wait(futures)
            for name in os.listdir(directory):
                if name.startswith("part-") and (name.endswith(".parquet") or ".parquet.tmp-" in name):
                    try:
                        os.remove(os.path.join(directory, name))
                    except FileNotFoundError:
                        pass
        raise
    if directory is not None:
        rows = sum(results)
        if rows != len(frame):
            raise RuntimeError(f"to_parquet {directory!r}: the chunks wrote {rows} rows, the grid has {len(frame)}")
        return directory
    if not results:
        return case.sweep(frame, **options)
    gathered = pd.concat(results, ignore_index=True)
    # The grid's own columns (and dtypes) from the caller's frame; the result columns from
    # the workers.
    out = frame.copy()
    for c in gathered.columns[len(frame.columns) :]:
        out[c] = gathered[c]  # both frames have the RangeIndex 0..n
    return out


def _result_schema(frame: pd.DataFrame) -> Any:
    """The Arrow schema of a sweep's result: the grid's columns as pyarrow infers them
    from the whole grid, then ``stable`` (bool), ``max_separation_deg`` (double) and
    ``error`` (string), each nullable."""
    import pyarrow as pa

    grid = pa.Schema.from_pandas(frame, preserve_index=False).remove_metadata()
    return pa.schema(
        list(grid)
        + [pa.field("stable", pa.bool_()), pa.field("max_separation_deg", pa.float64()), pa.field("error", pa.string())]
    )


def _token(*parts: Any) -> str:
    """A deterministic key for a chunk's task: equal inputs share a key (Dask's ``pure``)."""
    from dask.base import tokenize

    return tokenize(*parts)
