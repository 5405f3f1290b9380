"""``knowno calibrate``: fit conformal prediction on a records file, write the artifact."""
from __future__ import annotations

import argparse

from calibration.atomic import check_output
from calibration.conformal import ConformalCalibrator
from calibration.errors import located
from calibration.provenance import common_provenance, describe
from calibration.records import load_records
from calibration.registry import METHODS, calibrated_methods
from knowno_drake.commands import args as argtypes


def register(sub) -> None:
    p = sub.add_parser(
        "calibrate", help="calibrate conformal prediction on scored records",
        description="Calibrate KnowNo's conformal prediction on a JSONL file of calibration records "
        "(docs/design.md format) and write the calibration artifact (JSON): qhat, epsilon, eps_hat, N "
        "and the records' provenance (records of different provenance are refused).",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("records", help="calibration records, JSONL, one scenario per line")
    p.add_argument("--epsilon", type=argtypes.level, required=True,
                   help="target failure level: task success is 1-epsilon")
    p.add_argument("--delta", type=argtypes.level, default=None,
                   help="dataset-conditional guarantee: success >= 1-epsilon with probability "
                   "1-delta over the calibration set (omit for the marginal guarantee)")
    p.add_argument("--method", choices=sorted(calibrated_methods()), default="knowno",
                   help="; ".join(f"{m}: {METHODS[m].help}" for m in calibrated_methods()))
    p.add_argument("--by", metavar="FIELD", default=None,
                   help="Mondrian CP: calibrate each value of the records' meta FIELD (setting, "
                   "category, or any meta key observable at deployment) on its own records; a "
                   "group with too few records is an error naming it")
    p.add_argument("--out", required=True, help="where to write the artifact (JSON)")
    p.set_defaults(run=run)


def run(args) -> int:
    check_output(args.out, inputs={"records": args.records})
    calibrator = ConformalCalibrator(args.epsilon, args.delta, method=args.method, by=args.by)
    records = load_records(args.records)
    common_provenance(records, args.records)  # mixed records: an error naming the file and line
    with located(args.records):  # too few records, a missing field: in this file
        artifact = calibrator.fit(records)
    artifact.save(args.out)
    print(f"calibrated {artifact.method} on N={artifact.n} records: epsilon={artifact.epsilon:g} "
          f"eps_hat={artifact.epsilon_hat:.4g} qhat={artifact.qhat:.6g}")
    print(f"provenance: {describe(artifact.provenance)}")
    for group, fit in (artifact.groups or {}).items():
        tau = "" if fit.act_threshold is None else f" tau={fit.act_threshold:.4g}"
        print(f"  {artifact.by}={group}: N={fit.n} eps_hat={fit.epsilon_hat:.4g} qhat={fit.qhat:.6g}{tau}")
    if artifact.act_threshold is not None:
        print(f"the top option is acted on alone when it is an action scoring >= "
              f"{artifact.act_threshold:.4g} (tau); otherwise:")
    print(f"options with score >= {1 - artifact.qhat:.4g} enter the prediction set")
    print(artifact.coverage_guarantee)
    print(f"wrote {args.out}")
    return 0
