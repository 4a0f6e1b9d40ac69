"""PSS/E DYR records of ANDES 2.0's full IEEE 39-bus system.

    python ieee39_full_dyr.py [--out FILE]

ANDES 2.0.0 distributes the New England system with its dynamic data as a spreadsheet,
``andes/cases/ieee39/ieee39_full.xlsx`` (the pinned environment of ``requirements.txt``
installs it). Its network and machines are the repository's
``runtime/cases/ieee39/ieee39_gencls.raw`` and ``ieee39_genrou.dyr``; this script writes
those GENROU records (copied line by line) followed by the spreadsheet's controls as
PSS/E records, one per machine:

- ``IEEEX1`` (sheet IEEEX1): ``TR KA TA TB TC VRMAX VRMIN KE TE KF TF1 SWITCH E1 SE(E1)
  E2 SE(E2)``, ``SWITCH = 0``;
- ``TGOV1`` (sheet TGOV1N): ``R T1 VMAX VMIN T2 T3 Dt``. ANDES's TGOV1N adds the
  reference after the droop gain instead of before it; with a constant reference solved
  at rest the two are the same equations;
- ``IEEEST`` (sheet IEEEST): ``ICS IB A1..A6 T1..T6 KS LSMAX LSMIN VCU VCL``, ``ICS`` the
  sheet's MODE, ``IB = 0`` (its ``busr`` is empty: the machine's own bus).

The sheets BusFreq (bus frequency measurements, read by no device of this file: every
IEEEST has MODE 3, electrical power), ACEc (an area control error monitor without a
controller) and Toggler (disabled, ``u = 0``) have no record. Every device is in
service (``u = 1``), which the script checks. Default ``--out``:
``runtime/cases/ieee39/ieee39_full.dyr``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import andes  # type: ignore[import-untyped]
import openpyxl  # type: ignore[import-untyped]

ROOT = Path(__file__).resolve().parents[3]
CASE_DIR = ROOT / "runtime" / "cases" / "ieee39"


def sheet(wb: openpyxl.Workbook, name: str) -> list[dict[str, object]]:
    """The rows of sheet ``name`` as dicts by column name."""
    rows = list(wb[name].iter_rows(values_only=True))
    head = [str(h) for h in rows[0]]
    return [dict(zip(head, r, strict=False)) for r in rows[1:] if any(v is not None for v in r)]


def num(v: object) -> str:
    """A value as the record writes it (repr of the float: exact, shortest)."""
    if v is None:
        raise ValueError("a parameter is empty")
    x = float(v)  # type: ignore[arg-type]
    return repr(int(x)) if x.is_integer() else repr(x)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=CASE_DIR / "ieee39_full.dyr")
    a = ap.parse_args()
    xlsx = Path(andes.get_case("ieee39/ieee39_full.xlsx"))
    wb = openpyxl.load_workbook(xlsx, read_only=True, data_only=True)
    genrou = {r["idx"]: r for r in sheet(wb, "GENROU")}
    exciters = {r["idx"]: r for r in sheet(wb, "IEEEX1")}
    for name, rows in [
        ("GENROU", genrou.values()),
        ("IEEEX1", exciters.values()),
        ("TGOV1N", sheet(wb, "TGOV1N")),
        ("IEEEST", sheet(wb, "IEEEST")),
    ]:
        off = [r["idx"] for r in rows if r["u"] != 1]
        if off:
            print(f"{name}: out of service {off}: not handled", file=sys.stderr)
            return 1
    lines = (CASE_DIR / "ieee39_genrou.dyr").read_text().splitlines()
    # The GENROU records' buses, in the file's order, must be the spreadsheet's.
    dyr_buses = [int(ln.split()[0]) for ln in lines if "'GENROU'" in ln]
    if sorted(dyr_buses) != sorted(int(g["bus"]) for g in genrou.values()):  # type: ignore[call-overload]
        print("ieee39_genrou.dyr's GENROU buses differ from the spreadsheet's", file=sys.stderr)
        return 1

    def bus_of(syn: object) -> int:
        return int(genrou[syn]["bus"])  # type: ignore[call-overload]

    out = list(lines)
    for e in exciters.values():
        vals = [e[k] for k in ("TR", "KA", "TA", "TB", "TC", "VRMAX", "VRMIN", "KE", "TE")]
        vals += [e["KF1"], e["TF1"], 0, e["E1"], e["SE1"], e["E2"], e["SE2"]]
        out.append(f"{bus_of(e['syn'])} 'IEEEX1' 1 " + " ".join(num(v) for v in vals) + " /")
    for g in sheet(wb, "TGOV1N"):
        vals = [g[k] for k in ("R", "T1", "VMAX", "VMIN", "T2", "T3", "Dt")]
        out.append(f"{bus_of(g['syn'])} 'TGOV1' 1 " + " ".join(num(v) for v in vals) + " /")
    for s in sheet(wb, "IEEEST"):
        if s["busr"] is not None:
            print(f"IEEEST {s['idx']}: remote bus {s['busr']}: not handled", file=sys.stderr)
            return 1
        syn = exciters[s["avr"]]["syn"]
        vals: list[object] = [s["MODE"], 0]
        vals += [s[f"A{k}"] for k in range(1, 7)] + [s[f"T{k}"] for k in range(1, 7)]
        vals += [s[k] for k in ("KS", "LSMAX", "LSMIN", "VCU", "VCL")]
        out.append(f"{bus_of(syn)} 'IEEEST' 1 " + " ".join(num(v) for v in vals) + " /")
    a.out.write_text("\n".join(out) + "\n")
    print(f"wrote {a.out} ({len(out)} records)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
