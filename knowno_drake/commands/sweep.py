"""``knowno sweep``: every method over a grid of epsilons on a calibration/test split."""
from __future__ import annotations

import csv
import io

from calibration.atomic import atomic_write, check_output
from calibration.errors import located
from calibration.methods import check_fields
from calibration.records import load_records
from calibration.registry import METHODS
from calibration.sweep import GRID_MAX_POINTS, split, sweep
from knowno_drake.commands import args as argtypes
from knowno_drake.progress import progress_bar

PLOTS = ("success_vs_set_size.png", "success_vs_help.png")
COLUMNS = ["method", "epsilon", "task_success", "plan_success", "set_size", "help_rate",
           "help_rate_trial", "coverage", "qhat", "act_threshold", "n_test"]


def register(sub) -> None:
    p = sub.add_parser(
        "sweep", help="compare methods over a grid of epsilons (CSV + plots)",
        description="Split the records (seeded) into calibration and test, evaluate each method at "
        "each epsilon on the test part, and write DIR/sweep.csv plus the paper's figure-3 plots: "
        "DIR/success_vs_set_size.png and DIR/success_vs_help.png.")
    p.add_argument("records", help="calibration records (JSONL) with true labels")
    p.add_argument("--epsilons", type=argtypes.epsilon_grid, default="0.01:0.3:0.01",
                   help="epsilon grid: start:stop:step (stop included) or a comma list; at most "
                   f"{GRID_MAX_POINTS} points")
    p.add_argument("--methods", type=argtypes.methods, default="knowno,simple,ensemble,nohelp",
                   help=argtypes.METHODS_HELP)
    p.add_argument("--calibrate-on", type=argtypes.record_count, default=None,
                   help="records used for calibration (default: half of them)")
    p.add_argument("--delta", type=argtypes.level, default=None,
                   help="dataset-conditional level for the conformal methods (default: marginal)")
    p.add_argument("--seed", type=argtypes.seed, default=0, help="seed of the calibration/test shuffle")
    p.add_argument("--out", required=True, help="output directory")
    p.set_defaults(run=run)


def run(args) -> int:
    epsilons, methods = args.epsilons, args.methods
    out = check_output(args.out, inputs={"records": args.records}, directory=True,
                       writes=("sweep.csv", *PLOTS))
    records = load_records(args.records)
    calibrate_on = len(records) // 2 if args.calibrate_on is None else args.calibrate_on
    with located(args.records):
        check_fields(records, methods)
        cal, test = split(records, calibrate_on=calibrate_on, seed=args.seed)
    total = sum(len(epsilons) if METHODS[m].uses_epsilon else 1 for m in methods)
    with progress_bar("sweep", total) as advance:
        rows = sweep(cal, test, methods, epsilons, delta=args.delta, progress=advance)
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=COLUMNS)
    writer.writeheader()
    writer.writerows(rows)
    with atomic_write(out / "sweep.csv") as f:
        f.write(buf.getvalue())
    from knowno_drake.plots import plot_success_curves  # matplotlib only when plotting

    plots = plot_success_curves(rows, out)
    skipped = total - len(rows)
    print(f"{len(rows)} rows ({len(cal)} calibration / {len(test)} test records) -> {out / 'sweep.csv'}")
    if skipped:
        print(f"{skipped} conformal rows skipped: epsilon too small for {len(cal)} calibration records")
    print("plots: " + ", ".join(str(p) for p in plots))
    return 0
