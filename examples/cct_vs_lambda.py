"""The critical clearing time against the fault location, one curve per control law, as a PNG.

    python examples/cct_vs_lambda.py [--case CASE.toml] [--op II] [--points 25] [--out cct_vs_lambda.png]

Needs the ``dfl`` package (``pip install ./python``) and matplotlib. For each law and each
fault location ``lam`` (fraction of the faulted line from its from-bus) it runs
``case.cct`` (bisection on the clearing time ``t1``, fault sequence II: cleared, not
reclosed; fault at t0 = 0.1 s, the CCT is the clearing instant t1 as in ``dfl cct``) on a
thread pool (each search releases the GIL and runs in Rust). A point stable for every
clearing up to ``--max`` seconds after the fault is drawn as an open marker at t0 + max:
its CCT is at least that.
"""

from __future__ import annotations

import argparse
from concurrent.futures import ThreadPoolExecutor
from typing import Any, Optional

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import dfl  # noqa: E402

T0 = 0.1  # the fault's instant (case.cct's default); the CCT is the clearing instant t1
LAWS = ["none", "existing", "alternative", "proposed"]


def main(argv: Optional[list[str]] = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--case", help="case file (TOML, MATPOWER .m, PSS/E .raw); default: the seed's study system")
    ap.add_argument("--op", default="II", help="operating point (default: II)")
    ap.add_argument("--laws", default=",".join(LAWS), help="comma-separated control laws")
    ap.add_argument("--points", type=int, default=25, help="fault locations between 0.005 and 0.99")
    ap.add_argument("--tol", type=float, default=1e-3, help="CCT bracket width, s")
    ap.add_argument("--max", type=float, default=1.5, help="longest fault duration tried, s")
    ap.add_argument("--threads", type=int, default=None, help="searches run at once (default: all cores)")
    ap.add_argument("--out", default="cct_vs_lambda.png", help="output PNG")
    args = ap.parse_args(argv)

    case = dfl.Case.load(args.case) if args.case else dfl.Case.default()
    laws = [s for s in args.laws.split(",") if s]
    lams = np.linspace(0.005, 0.99, args.points)
    jobs = [(law, float(lam)) for law in laws for lam in lams]

    def search(job: tuple[str, float]) -> dict[str, Any]:
        law, lam = job
        return case.cct(op=args.op, lam=lam, law=law, tol=args.tol, max=args.max)

    with ThreadPoolExecutor(max_workers=args.threads) as pool:
        brackets = list(pool.map(search, jobs))

    fig, ax = plt.subplots(figsize=(7, 4.5), dpi=120)
    print(f"{'law':<12} {'lambda':>7} {'CCT (s)':>16}")
    for i, law in enumerate(laws):
        rows = brackets[i * len(lams) : (i + 1) * len(lams)]
        cct = np.array([np.nan if b["upper_s"] is None else 0.5 * (b["lower_s"] + b["upper_s"]) for b in rows])
        beyond = np.array([b["upper_s"] is None for b in rows])
        # Distinct line styles and open-marker sizes: laws with equal CCTs stay visible.
        (line,) = ax.plot(lams, cct, marker="o", markersize=3, label=law, linestyle=["-", "--", ":", "-."][i % 4])
        if beyond.any():
            ax.plot(lams[beyond], [b["lower_s"] for b, x in zip(rows, beyond) if x], linestyle="none", marker="o",
                    markersize=10 - 2 * (i % 4), markerfacecolor="none", color=line.get_color())
        for lam, b in zip(lams, rows):
            text = f">= {b['lower_s']:.4f}" if b["upper_s"] is None else f"[{b['lower_s']:.4f}, {b['upper_s']:.4f}]"
            print(f"{law:<12} {lam:>7.3f} {text:>16}")
    ax.set_xlabel("fault location λ (fraction of the line from its from-bus)")
    ax.set_ylabel(f"critical clearing time t1 (s; fault at t0 = {T0} s)")
    ax.set_title(f"CCT against fault location, operating point {args.op}, sequence II")
    ax.set_ylim(0, (T0 + args.max) * 1.05)
    ax.grid(True, alpha=0.3)
    ax.legend(title="law (open: stable up to max)")
    fig.tight_layout()
    fig.savefig(args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
