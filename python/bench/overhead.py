"""The Python binding's overhead per simulation, and the distributed sweep's throughput.

    python python/bench/overhead.py [--repeat 200] [--scenarios 4000] [--chunk-size 100]

1. The study simulation (op II, lambda 0.005, t1 0.64 s, the case's 5 s horizon) per law,
   ``--repeat`` times after a warm-up: the library's own time (``run.library_seconds``,
   timed in Rust around preparing and simulating, without the GIL), the native call
   (``dfl._native.Case.simulate``: argument conversion, GIL release, the result object) and
   ``case.simulate`` (the result object), and ``case.simulate`` with the first access to
   ``.summary`` (the JSON fields as a dict) or to ``.frame`` (the trajectory as a DataFrame);
   both are built on demand. The overhead is each
   call's time minus its library time (median over the calls), also as a share of the
   library time; the target is <= 5 %.
2. A sweep (op II, laws none and proposed, a lambda x t1 grid of ``--scenarios``): the
   Python layer of ``case.sweep`` (grid frame, scenario tuples, result columns: the call's
   time minus that of the native sweep inside it) against the native sweep, one Rust
   thread.
3. The same grid on a ``distributed.LocalCluster(n_workers=2, processes=True,
   threads_per_worker=1)`` with ``dfl.distributed.sweep`` (one Rust thread per chunk)
   against the local ``case.sweep(grid, threads=2)``: scenarios/s of each (median of three
   alternating runs after one warm-up run of each, the cluster's start-up not counted),
   the results checked equal.

Prints Markdown tables (docs/python.md quotes them). Machine-dependent: on a shared 2-core
machine the numbers move with the other load.
"""

from __future__ import annotations

import argparse
import functools
import os
import platform
import statistics
import time
from typing import Any, Callable

import numpy as np
from pandas.testing import assert_frame_equal

import dfl
import dfl.distributed

STUDY: dict[str, Any] = {"op": "II", "lam": 0.005, "t1": 0.64}


def median_us(xs: list[float]) -> float:
    return statistics.median(xs) * 1e6


def time_calls(call: Callable[[], Any], library: Callable[[Any], float], repeat: int) -> tuple[list[float], list[float]]:
    """Each call's wall time and its library time."""
    call()  # warm-up
    walls, libs = [], []
    for _ in range(repeat):
        t = time.perf_counter()
        r = call()
        walls.append(time.perf_counter() - t)
        libs.append(library(r))
    return walls, libs


def simulation_overhead(case: dfl.Case, repeat: int) -> None:
    print("**Python call overhead per simulation (study simulation: op II, λ = 0.005, t1 = 0.64 s, 5 s)**")
    print()
    print("| law | call | calls | library µs | call µs | overhead µs | overhead / library | target ≤ 5 % |")
    print("|---|---|---:|---:|---:|---:|---:|---|")
    native = case._native
    calls: list[tuple[str, Callable[[str], Any]]] = [
        ("`_native.Case.simulate`", lambda law: native.simulate(law=law, **STUDY)),
        ("`case.simulate`", lambda law: case.simulate(law=law, **STUDY)),
        ("`case.simulate(...).summary`", lambda law: _with(case.simulate(law=law, **STUDY), "summary")),
        ("`case.simulate(...).frame`", lambda law: _with(case.simulate(law=law, **STUDY), "frame")),
    ]
    for law, n in (("none", repeat), ("proposed", max(repeat // 4, 10))):
        for name, call in calls:
            walls, libs = time_calls(functools.partial(call, law), lambda r: r.library_seconds, n)
            lib = median_us(libs)
            over = median_us([w - x for w, x in zip(walls, libs)])
            share = 100 * over / lib
            verdict = "met" if share <= 5 else "missed"
            print(f"| {law} | {name} | {n} | {lib:.1f} | {median_us(walls):.1f} | {over:.1f} | {share:.1f} % | {verdict} |")
    print()
    print("(overhead: the median over the calls of the call's time minus its library time)")
    print()


def _with(r: dfl.SimulationResult, attribute: str) -> dfl.SimulationResult:
    getattr(r, attribute)  # builds the dict or the DataFrame (on first access)
    return r


def grid(scenarios: int) -> dict[str, list[Any]]:
    side = max(int(np.sqrt(scenarios / 2)), 1)
    return {"op": ["II"], "law": ["none", "proposed"], "lam": list(np.linspace(0.005, 0.99, side)),
            "t1": list(np.linspace(0.15, 1.0, max(scenarios // (2 * side), 1)))}


class _TimedNative:
    """The native case, timing each ``sweep`` call (the rest of ``case.sweep`` is Python)."""

    def __init__(self, native: Any) -> None:
        self._native = native
        self.seconds = 0.0

    def sweep(self, *args: Any, **kwargs: Any) -> Any:
        t = time.perf_counter()
        r = self._native.sweep(*args, **kwargs)
        self.seconds = time.perf_counter() - t
        return r


def sweep_overhead(case: dfl.Case, g: dict[str, list[Any]], n: int) -> None:
    timed = _TimedNative(case._native)
    proxy = dfl.Case(timed)
    proxy.sweep(g, threads=1)  # warm-up
    rows = []
    for _ in range(3):
        t = time.perf_counter()
        proxy.sweep(g, threads=1)
        total = time.perf_counter() - t
        rows.append((total - timed.seconds, timed.seconds))
    python_s = statistics.median(r[0] for r in rows)
    native_s = statistics.median(r[1] for r in rows)
    print(f"**Python layer of case.sweep ({n} scenarios, 1 Rust thread, median of 3)**")
    print()
    print("| native sweep s | Python layer s (grid frame, scenario tuples, result columns) | µs/scenario | share | target ≤ 5 % |")
    print("|---:|---:|---:|---:|---|")
    share = 100 * python_s / native_s
    print(f"| {native_s:.3f} | {python_s:.4f} | {1e6 * python_s / n:.2f} | {share:.1f} % | {'met' if share <= 5 else 'missed'} |")
    print()


def distributed_throughput(case: dfl.Case, g: dict[str, list[Any]], n: int, chunk_size: int) -> None:
    from distributed import Client, LocalCluster

    local_s, remote_s = [], []
    with LocalCluster(n_workers=2, processes=True, threads_per_worker=1, dashboard_address=None,
                      silence_logs=50) as cluster, Client(cluster) as client:
        local = case.sweep(g, threads=2)  # warm-up
        dfl.distributed.sweep(client, case, g, chunk_size=chunk_size, threads=1)  # warm-up: workers import dfl
        for _ in range(3):  # alternating, so a change of the machine's load hits both
            t = time.perf_counter()
            local = case.sweep(g, threads=2)
            local_s.append(time.perf_counter() - t)
            t = time.perf_counter()
            remote = dfl.distributed.sweep(client, case, g, chunk_size=chunk_size, threads=1)
            remote_s.append(time.perf_counter() - t)
            assert_frame_equal(remote, local)
    t_local, t_remote = statistics.median(local_s), statistics.median(remote_s)
    chunks = -(-n // chunk_size)
    print(f"**Distributed sweep ({n} scenarios: op II, laws none and proposed, λ × t1; median of 3 alternating runs; results equal)**")
    print()
    print("| run | s | scenarios/s |")
    print("|---|---:|---:|")
    print(f"| local `case.sweep(grid, threads=2)` | {t_local:.3f} | {n / t_local:.0f} |")
    print(f"| `dfl.distributed.sweep`, LocalCluster 2 worker processes × 1 thread, {chunks} chunks of {chunk_size} "
          f"| {t_remote:.3f} | {n / t_remote:.0f} ({100 * t_local / t_remote:.0f} % of local) |")
    print()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=200, help="simulations per law (proposed: a quarter)")
    ap.add_argument("--scenarios", type=int, default=2000, help="sweep grid size (about)")
    ap.add_argument("--chunk-size", type=int, default=100, help="scenarios per Dask task")
    args = ap.parse_args()
    case = dfl.Case.default()
    load = " ".join(f"{x:.2f}" for x in os.getloadavg())
    print(f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, Python {platform.python_version()}, "
          f"load average {load} at the start")
    print()
    simulation_overhead(case, args.repeat)
    g = grid(args.scenarios)
    n = int(np.prod([len(v) for v in g.values()]))
    sweep_overhead(case, g, n)
    distributed_throughput(case, g, n, args.chunk_size)


if __name__ == "__main__":
    main()
