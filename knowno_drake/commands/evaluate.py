"""``knowno evaluate``: calibrate on N scenarios, compare the methods on the rest."""
from __future__ import annotations

from pathlib import Path

from calibration.atomic import check_output
from calibration.errors import InputError, located
from calibration.provenance import check_same, common_provenance
from calibration.records import load_records
from calibration.registry import METHODS
from knowno_drake.collect import collect
from knowno_drake.commands import args as argtypes
from knowno_drake.commands.collect import (add_task_options, backend_arg, backend_file,
                                           baselines_arg, lazy_progress, load_tasks,
                                           sampler_seed)
from knowno_drake.evaluate import evaluate
from knowno_drake.execute import ExecutionCache
from knowno_drake.executors import make_executor

# What evaluate writes in its --out directory (records.jsonl only when it collects them).
WRITES = ("outcomes.jsonl", "summary.json", "report.md", "success_vs_set_size.png",
          "success_vs_help.png", "deviation.png", "executions.jsonl")


def register(sub) -> None:
    p = sub.add_parser(
        "evaluate", help="calibrate on N scenarios and evaluate methods on the rest",
        description="Shuffle the scenarios (seeded), calibrate the conformal methods on the first "
        "--calibrate-on of them and judge every method on the rest. Writes DIR/summary.json "
        "(keyed by method: task_success, plan_success, set_size, help_rate, help_rate_trial, "
        "deviation, with 95% Wilson intervals), DIR/report.md and the paper's plots. Scenarios "
        "without --records are first labelled with MCQA into DIR/records.jsonl. Without "
        "--no-physics, every method's executed actions run in the station (replaying the "
        "records' options and seeds, no LLM call; cached in DIR/executions.jsonl or --cache) "
        "and task success is physical. Resumable: a rerun with the same inputs continues "
        "where it stopped.")
    add_task_options(p)
    p.add_argument("--records", metavar="RECORDS.jsonl",
                   help="calibration records from 'knowno collect' (skips the LLM); with "
                   "--tasks too, the tasks are used for the physics episodes")
    p.add_argument("--test-records", metavar="RECORDS.jsonl",
                   help="test on these records (e.g. collected with another --seed, or with "
                   "more baselines' fields) instead of the rest of --records")
    p.add_argument("--calibrate-on", type=argtypes.record_count, default=None, metavar="N",
                   help="scenarios used for calibration; the rest are the test set. With "
                   "--test-records: how many of --records calibrate (default: all)")
    p.add_argument("--epsilon", type=argtypes.level, required=True,
                   help="target failure level: task success should be at least 1 - epsilon")
    p.add_argument("--delta", type=argtypes.level, default=None,
                   help="dataset-conditional level (default: the marginal guarantee)")
    p.add_argument("--methods", type=argtypes.methods, default="knowno,simple,nohelp",
                   help=argtypes.METHODS_HELP + " (default knowno,simple,nohelp)")
    p.add_argument("--no-physics", action="store_true",
                   help="judge task success from the chosen action (plan level), without "
                   "simulating; otherwise every method's chosen action (or the simulated human's "
                   "pick from its set) is carried out in the station and the final physical "
                   "state decides")
    p.add_argument("--truth", choices=("plan", "execution"), default="plan",
                   help="the true sets conformal methods calibrate on: 'plan' (acceptable "
                   "options, the paper's) or 'execution' (acceptable options that also executed "
                   "in physics: the records' 'executes' fields from 'knowno collect --update "
                   "--execute'); default plan")
    p.add_argument("--by", metavar="FIELD", default=None,
                   help="Mondrian CP: calibrate the conformal methods on each value of the "
                   "records' meta FIELD separately (as 'knowno calibrate --by')")
    p.add_argument("--cache", metavar="FILE",
                   help="the journal of simulated final states to reuse and extend "
                   "(default DIR/executions.jsonl); report.md names the code versions that "
                   "simulated them")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.set_defaults(run=run)


def _check_setting(records, setting: str) -> None:
    other = sorted({r.meta.get("setting") for r in records} - {setting, None})
    if other:
        raise InputError(f"records of setting {other[0]!r}, but --setting is {setting!r}",
                         field="setting")


def _inputs(args, out: Path, executor, baselines: tuple[str, ...]):
    """(records, scenarios by id or None): from --records, else collected into DIR."""
    scenarios = None
    if args.tasks or not args.records:
        scenarios = load_tasks(args)
    if args.records:
        records = load_records(args.records)
    else:
        with lazy_progress(f"collect {args.setting}", len(scenarios)) as advance:
            collect(scenarios, out / "records.jsonl", backend=args.backend, seed=args.seed,
                    sampler_seed=sampler_seed(args), executor=executor, baselines=baselines,
                    options_mode=args.options_mode, formulation=args.formulation,
                    progress=advance)
        records = load_records(out / "records.jsonl")
        wanted = {s.id for s in scenarios}
        records = [r for r in records if r.id in wanted]
    _check_setting(records, args.setting)
    if args.no_physics:
        return records, None
    if scenarios is None:
        raise InputError("physics episodes need the scenarios: add --tasks FILE (those of "
                         "the test records), or use --no-physics", field="no-physics")
    return records, {s.id: s for s in scenarios}


def run(args) -> int:
    methods = args.methods
    inputs = {"records": args.records, "test records": args.test_records,
              "tasks": args.tasks, "backend config": backend_file(args)}
    writes = WRITES + (() if args.records else ("records.jsonl",))
    cache = None  # default: DIR/executions.jsonl
    if args.cache is not None:  # the cache is read and appended to; DIR's own is not written
        check_output(args.cache, option="--cache", append=True, inputs=inputs)
        cache = ExecutionCache(args.cache)  # every line validated before any work
        writes = tuple(w for w in writes if w != "executions.jsonl")
    out = check_output(args.out, directory=True, writes=writes,
                       inputs={**inputs, "execution cache (--cache)": args.cache})
    if args.test_records and not args.records:
        raise InputError("--test-records needs --records (the calibration records)",
                         field="test-records")
    if args.calibrate_on is None and not args.test_records:
        raise InputError("say how many scenarios calibrate: --calibrate-on N", field="calibrate-on")
    baselines = baselines_arg(args)
    if not args.records:
        backend_arg(args)  # validated before any work: the LLM labels the scenarios
    executor = make_executor(args.executor or "process", args.workers, args.ray_address)
    records, scenarios = _inputs(args, out, executor, baselines)
    provenance = common_provenance(records, args.records or str(out / "records.jsonl"))
    test_records = load_records(args.test_records) if args.test_records else None
    if test_records:
        _check_setting(test_records, args.setting)
        check_same(provenance, common_provenance(test_records, args.test_records),
                   expected_from=args.records, got_from=args.test_records)
        for field in {METHODS[m].field for m in methods if METHODS[m].calibrated} - {"scores"}:
            # a baseline is calibrated and tested on fields of one provenance (meta.baselines)
            check_same(*(common_provenance([r for r in rs if r.holds(field)],
                                           path, field)
                         for rs, path in ((records, args.records),
                                          (test_records, args.test_records))),
                       expected_from=args.records, got_from=args.test_records,
                       field=f"meta.baselines.{field}")
    calibrate_on = len(records) if args.calibrate_on is None else args.calibrate_on
    n_test = len(test_records) if test_records else len(records) - calibrate_on
    with lazy_progress(f"evaluate {args.setting}", len(methods) * max(n_test, 0)) as advance, \
            lazy_progress(f"physics {args.setting}", len(methods) * max(n_test, 0)) as physics, \
            located(args.records or out / "records.jsonl"):
        summary = evaluate(records, methods, calibrate_on=calibrate_on, epsilon=args.epsilon,
                           delta=args.delta, seed=args.seed, out=out,
                           executor=make_executor("serial") if args.executor is None else executor,
                           physics_executor=executor, test_records=test_records,
                           scenarios=scenarios, cache=cache, truth=args.truth, by=args.by,
                           progress=advance, physics_progress=physics)
    for m, s in summary.items():
        size = "-" if s["set_size"] is None else f"{s['set_size']:.2f}"
        print(f"{METHODS[m].label:>16}: task success ({s['task_success_from']}) "
              f"{s['task_success']['value']:.3f}, plan success {s['plan_success']['value']:.3f}, "
              f"set size {size}, help {s['help_rate']['value']:.3f}")
    print(f"{calibrate_on} calibration / {n_test} test -> {out / 'summary.json'}, "
          f"{out / 'report.md'}")
    return 0
