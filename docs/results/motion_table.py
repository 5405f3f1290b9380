"""Fill the README's motion benchmark tables: between ``<!-- motion:begin -->`` and
``<!-- motion:end -->`` from docs/results/bench-motion.txt (benchmarks/motion.py output),
with each of the issue's aims checked against the figures, and between
``<!-- two-arms:begin -->`` and ``<!-- two-arms:end -->`` from
docs/results/bench-two-arms.txt (benchmarks/two_arms.py output)."""
from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

from calibration.atomic import atomic_write, read_text
from calibration.errors import InputError

ROOT = Path(__file__).resolve().parents[2]
CONTENDERS = (("SQP", ""), ("RRTConnect+simplify", "ompl_rrtc_"), ("BIT*", "ompl_bitstar_"))
COLUMNS = ("success", "median_s", "p95_s", "median_cpu_s", "p95_cpu_s", "path_len", "jerk", "duration_s",
           "clearance_min")
MEDIAN_AIM_S = {"handover": 0.4, "twopicks": 0.4}  # the 14-DoF families; 0.15 s for one arm
P95_AIM_S = 1.0
CLEARANCE_AIM = 0.005  # m


def parse(text: str, path: Path, name: str = "motion") -> tuple[str, dict[str, dict[str, float]]]:
    """The header line and, per family, the key=value figures of its ``name[family]:`` line."""
    header, rows = "", {}
    for i, line in enumerate(text.splitlines(), 1):
        if line.startswith("#"):
            header = line.lstrip("# ")
            continue
        m = re.fullmatch(name + r"\[(\w+)\]: (.*)", line.strip())
        if not m:
            raise InputError(f"not a {name} summary line: {line[:60]!r}", path=str(path), line=i)
        rows[m.group(1)] = {k: float(v) for k, v in (kv.split("=") for kv in m.group(2).split())}
    return header, rows


def aims(family: str, r: dict[str, float]) -> str:
    """The issue's aims for one family, each with its figure and met or missed."""
    def check(ok: bool, text: str) -> str:
        return f"{text} ({'met' if ok else 'missed'})"
    shorter = 1 - r["path_len"] / r["ompl_rrtc_path_len"]
    aim_s = MEDIAN_AIM_S.get(family, 0.15)
    return f"{family}: " + "; ".join((
        check(r["success"] >= 0.98, f"success {r['success']:.2f} >= 0.98"),
        check(r["median_s"] <= aim_s, f"median {r['median_s']:.2f} s (CPU {r['median_cpu_s']:.2f} s) <= {aim_s} s"),
        check(r["p95_s"] <= P95_AIM_S, f"p95 {r['p95_s']:.2f} s (CPU {r['p95_cpu_s']:.2f} s) <= {P95_AIM_S} s"),
        check(r["clearance_min"] >= CLEARANCE_AIM,
              f"clearance_min {1000 * r['clearance_min']:.1f} mm >= {1000 * CLEARANCE_AIM:.0f} mm"),
        check(shorter >= 0.10, f"path {100 * shorter:.0f}% shorter than RRTConnect, aim >= 10%"),
        check(r["jerk"] <= r["ompl_rrtc_jerk"], f"jerk {r['jerk']:.0f} vs RRTConnect {r['ompl_rrtc_jerk']:.0f}")))


def table(header: str, rows: dict[str, dict[str, float]]) -> str:
    out = [f"Produced by `docs/results/motion_table.py` from `docs/results/bench-motion.txt` ({header}).", "",
           "| family | n | planner | " + " | ".join(COLUMNS) + " |", "|" + "---|" * (len(COLUMNS) + 3)]
    for family, r in rows.items():
        for name, pre in CONTENDERS:
            out.append(f"| {family} | {r['n']:.0f} | {name} | " + " | ".join(f"{r[pre + c]:g}" for c in COLUMNS) + " |")
    out += ["", "Aims (issue 25; wall-clock medians, CPU beside them):", ""] + [f"- {aims(f, r)}" for f, r in rows.items()]
    return "\n".join(out)


def two_arms_table(header: str, rows: dict[str, dict[str, float]]) -> str:
    out = [f"Produced by `docs/results/motion_table.py` from `docs/results/bench-two-arms.txt` ({header}).", "",
           "| family | n | plan | success | plan_s | duration_s | sim_s |", "|---|---|---|---|---|---|---|"]
    for family, r in rows.items():
        for name in ("together", "one_by_one", ""):
            pre = f"{name}_" if name else ""
            if pre + "success" in r:
                label = {"together": "both arms at once", "one_by_one": "one arm after the other",
                         "": f"arm to arm (handed over in {r.get('handed_over', 0):.0%})"}[name]
                out.append(f"| {family} | {r['n']:.0f} | {label} | " +
                           " | ".join(f"{r[pre + c]:g}" for c in ("success", "plan_s", "duration_s", "sim_s")) + " |")
    if "duration_ratio" in rows.get("bins", {}):
        out += ["", f"Both arms at once take {rows['bins']['duration_ratio']:g} of the motion time of one arm "
                    "after the other (median over the scenes both solved)."]
    return "\n".join(out)


def fill(readme: str, marker: str, body: str, path: Path) -> str:
    """``readme`` with ``body`` between ``<!-- marker:begin -->`` and ``<!-- marker:end -->``."""
    begin, end = f"<!-- {marker}:begin -->", f"<!-- {marker}:end -->"
    if begin not in readme or end not in readme:
        raise InputError(f"no {begin} ... {end} markers", path=str(path))
    head, rest = readme.split(begin, 1)
    _, tail = rest.split(end, 1)
    return f"{head}{begin}\n{body}\n{end}{tail}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bench", type=Path, default=ROOT / "docs/results/bench-motion.txt", help="benchmark output")
    ap.add_argument("--two-arms", type=Path, default=ROOT / "docs/results/bench-two-arms.txt",
                    help="benchmarks/two_arms.py output")
    ap.add_argument("--readme", type=Path, default=ROOT / "README.md", help="README to fill")
    args = ap.parse_args(argv)
    try:
        readme = fill(read_text(args.readme, "README"), "motion",
                      table(*parse(read_text(args.bench, "benchmark output"), args.bench)), args.readme)
        readme = fill(readme, "two-arms", two_arms_table(*parse(read_text(args.two_arms, "benchmark output"),
                                                                args.two_arms, "two_arms")), args.readme)
    except InputError as e:
        print(f"motion_table: {e}", file=sys.stderr)
        return 2
    with atomic_write(args.readme) as f:
        f.write(readme)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
