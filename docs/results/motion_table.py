"""Fill the README's motion benchmark table (between ``<!-- motion:begin -->`` and
``<!-- motion:end -->``) from docs/results/bench-motion.txt (benchmarks/motion.py output),
with each of the issue's aims checked against the figures."""
from __future__ import annotations

import argparse
import re
from pathlib import Path

from calibration.atomic import atomic_write
from calibration.errors import InputError

ROOT = Path(__file__).resolve().parents[2]
BEGIN, END = "<!-- motion:begin -->", "<!-- motion:end -->"
CONTENDERS = (("SQP", ""), ("RRTConnect+simplify", "ompl_rrtc_"), ("BIT*", "ompl_bitstar_"))
COLUMNS = ("success", "median_s", "p95_s", "path_len", "jerk", "duration_s", "clearance_min")
MEDIAN_AIM_S = {"handover": 0.6, "twopicks": 0.6}  # the 14-DoF families; 0.3 s for one arm


def parse(text: str, path: Path) -> tuple[str, dict[str, dict[str, float]]]:
    """The header line and, per family, the key=value figures of its summary line."""
    header, rows = "", {}
    for i, line in enumerate(text.splitlines(), 1):
        if line.startswith("#"):
            header = line.lstrip("# ")
            continue
        m = re.fullmatch(r"motion\[(\w+)\]: (.*)", line.strip())
        if not m:
            raise InputError(f"not a motion summary line: {line[:60]!r}", path=str(path), line=i)
        rows[m.group(1)] = {k: float(v) for k, v in (kv.split("=") for kv in m.group(2).split())}
    return header, rows


def aims(family: str, r: dict[str, float]) -> str:
    """The issue's aims for one family, each with its figure and met or missed."""
    def check(ok: bool, text: str) -> str:
        return f"{text} ({'met' if ok else 'missed'})"
    shorter = 1 - r["path_len"] / r["ompl_rrtc_path_len"]
    aim_s = MEDIAN_AIM_S.get(family, 0.3)
    return f"{family}: " + "; ".join((
        check(r["success"] >= 0.98, f"success {r['success']:.2f} >= 0.98"),
        check(r["median_s"] <= aim_s, f"median {r['median_s']:.2f} s <= {aim_s} s"),
        check(shorter >= 0.10, f"path {100 * shorter:.0f}% shorter than RRTConnect, aim >= 10%"),
        check(r["jerk"] < r["ompl_rrtc_jerk"], f"jerk {r['jerk']:.0f} vs RRTConnect {r['ompl_rrtc_jerk']:.0f}")))


def table(header: str, rows: dict[str, dict[str, float]]) -> str:
    out = [f"Produced by `docs/results/motion_table.py` from `docs/results/bench-motion.txt` ({header}).", "",
           "| family | n | planner | " + " | ".join(COLUMNS) + " |", "|" + "---|" * (len(COLUMNS) + 3)]
    for family, r in rows.items():
        for name, pre in CONTENDERS:
            out.append(f"| {family} | {r['n']:.0f} | {name} | " + " | ".join(f"{r[pre + c]:g}" for c in COLUMNS) + " |")
    out += ["", "Aims (issue 14):", ""] + [f"- {aims(f, r)}" for f, r in rows.items()]
    return "\n".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bench", type=Path, default=ROOT / "docs/results/bench-motion.txt", help="benchmark output")
    ap.add_argument("--readme", type=Path, default=ROOT / "README.md", help="README to fill")
    args = ap.parse_args(argv)
    header, rows = parse(args.bench.read_text(), args.bench)
    readme = args.readme.read_text()
    if BEGIN not in readme or END not in readme:
        raise InputError(f"no {BEGIN} ... {END} markers", path=str(args.readme))
    head, rest = readme.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    with atomic_write(args.readme) as f:
        f.write(f"{head}{BEGIN}\n{table(header, rows)}\n{END}{tail}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
