"""``knowno predict``: prediction sets for records from a calibration artifact."""
from __future__ import annotations

import json

from calibration.atomic import atomic_write, check_output, reading
from calibration.conformal import CalibrationArtifact
from calibration.methods import ConformalRule, judge
from calibration.metrics import summarize
from calibration.provenance import check_same, common_provenance
from calibration.records import load_records


def register(sub) -> None:
    p = sub.add_parser(
        "predict", help="prediction sets and help decisions for scored records",
        description="Build each record's prediction set with a calibration artifact and write one "
        'JSONL line per record: {"id", "steps": [{"set", "help"}], "help", "covered"}. '
        "When the records carry true labels, prints coverage, set size and help rate. The "
        "records must have the provenance (model, adapter, prompts, options, code) the "
        "artifact was calibrated on.")
    p.add_argument("records", help="records to predict (JSONL; 'true' labels optional)")
    p.add_argument("--calibration", required=True, help="calibration artifact from 'knowno calibrate'")
    p.add_argument("--out", required=True, help="where to write the prediction sets (JSONL)")
    p.set_defaults(run=run)


def run(args) -> int:
    check_output(args.out, inputs={"records": args.records, "calibration": args.calibration})
    with reading(args.calibration, "calibration artifact"):
        artifact = CalibrationArtifact.load(args.calibration)
    records = load_records(args.records, labeled=False)
    check_same(artifact.provenance, common_provenance(records, args.records,
                                                      field=artifact.score_field),
               expected_from=args.calibration, got_from=args.records)
    rule = ConformalRule(artifact)
    outcomes = []
    with atomic_write(args.out) as f:
        for rec in records:
            outcome = judge(rec, rule) if rec.labeled else None
            decisions = outcome.steps if outcome else [rule.decide(step, rec) for step in rec.steps]
            covered = outcome.covered if outcome else None
            if outcome:
                outcomes.append(outcome)
            line = {"id": rec.id, "steps": [{"set": list(d.set), "help": d.help} for d in decisions],
                    "help": any(d.help for d in decisions), "covered": covered}
            f.write(json.dumps(line) + "\n")
    tau = "" if artifact.act_threshold is None else f", tau={artifact.act_threshold:.6g}"
    print(f"wrote {len(records)} prediction sets to {args.out} (qhat={artifact.qhat:.6g}{tau})")
    if outcomes:
        s = summarize(outcomes, artifact.epsilon)
        print(f"coverage={s['coverage']['value']:.3f} (target {1 - artifact.epsilon:.3f}) "
              f"set_size={s['set_size']:.3f} help_rate={s['help_rate']['value']:.3f} "
              f"help_rate_trial={s['help_rate_trial']['value']:.3f} on {len(outcomes)} labeled records")
    return 0
