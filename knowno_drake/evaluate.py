"""Evaluation sweeps: calibrate on N records, judge every method on the rest (section 4).

The work is split into :class:`JudgeTask` chunks (a fitted rule and some test records)
that any executor runs; each judged record is journalled at once (``outcomes.jsonl``),
so a rerun with the same inputs resumes. Plan success is judged from the chosen action.
With physics, every method's executed actions (what it acted on, or the simulated human's
pick from its set), replayed from the record's own options with the record's seed (no LLM
call), run in the station (knowno_drake.execute): each distinct (scenario, actions) once,
in a resumable on-disk cache, on the executor. The final physical state decides task
success (knowno_drake.judge.goal_reached); a failed plan fails the task unsimulated.
"""
from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

from calibration.atomic import atomic_write
from calibration.errors import InputError
from calibration.methods import (RecordOutcome, StepDecision, check_fields, executed_label, judge,
                                 make_rule)
from calibration.metrics import summarize, summarize_by
from calibration.records import Record, dataset_sha256
from calibration.registry import METHODS
from calibration.sweep import split, sweep
from knowno_drake.execute import ExecTask, ExecutionCache
from knowno_drake.journal import Journal
from knowno_drake.plots import plot_deviation, plot_success_curves
from knowno_drake.replay import judge_in_physics, label_action, parse_step_actions, station_seed
from knowno_drake.scenarios.base import Task

SWEEP_EPSILONS = tuple(round(0.02 * i, 2) for i in range(1, 31))  # 0.02 .. 0.60, as figure 3


@dataclass(frozen=True)
class JudgeTask:
    """Judge ``records`` with ``rule`` at plan level."""

    method: str
    rule: object
    records: tuple[Record, ...]


def judge_chunk(task: JudgeTask) -> list[dict]:
    """Outcomes of one chunk, as journal-ready dicts (top-level: picklable for executors)."""
    return [{"method": task.method, **asdict(judge(record, task.rule))} for record in task.records]


def outcome_from_dict(d: dict) -> RecordOutcome:
    steps = tuple(StepDecision(None if s["set"] is None else tuple(s["set"]), s["help"],
                               s["chosen"], s.get("why", "")) for s in d["steps"])
    return RecordOutcome(d["id"], steps, d["plan_success"], d["covered"], d["task_success"])


def executed_actions(record: Record, outcome: RecordOutcome, task: Task) -> tuple:
    """The actions a plan-successful outcome carries out, step by step: the option acted on
    or the human's pick (the human's own action for "not listed")."""
    done = ()
    for step, d in zip(record.steps, outcome.steps):
        actions = parse_step_actions(step, task)
        done = done + (label_action(step, actions, executed_label(step, d), task, done),)
    return done


def physical_outcomes(test: Sequence[Record], outcomes: dict, methods: Sequence[str],
                      scenarios: dict[str, Task], cache, executor,
                      progress: Callable[[int], None] = lambda n=1: None) -> dict:
    """``outcomes`` by (method, id) with task success from physics: each plan-successful
    outcome's actions run in the station (cached: each distinct run once)."""
    tasks = {}
    for m in methods:
        for r in test:
            o = outcomes[m, r.id]
            if o.plan_success:
                s = scenarios[r.id]
                tasks[m, r.id] = ExecTask(s, executed_actions(r, o, s), station_seed(r))
    progress(len(outcomes) - len(tasks))  # failed plans: not simulated
    reached = judge_in_physics(tasks, cache, executor, progress)
    progress(len(tasks) - len({t.key for t in tasks.values()}))  # repeats: run once
    return {(m, rid): RecordOutcome(o.id, o.steps, o.plan_success, o.covered, reached.get((m, rid), False))
            for (m, rid), o in outcomes.items()}


def _chunks(items: Sequence, size: int) -> list[tuple]:
    return [tuple(items[i:i + size]) for i in range(0, len(items), size)]


def run_key(records: Sequence[Record], **config) -> str:
    """What a resumed run must share with the journal it continues."""
    text = json.dumps({"data": dataset_sha256(records), **config}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def calibration_and_test(records: Sequence[Record], calibrate_on: int, seed: int,
                         test_records: Sequence[Record] | None = None
                         ) -> tuple[list[Record], list[Record]]:
    """The seeded split of ``records``; with ``test_records``, ``calibrate_on`` of
    ``records`` (all of them when it equals their number) and the given test set."""
    if test_records is None:
        return split(records, calibrate_on=calibrate_on, seed=seed)
    if calibrate_on == len(records):
        cal = list(records)
    else:
        cal = split(records, calibrate_on=calibrate_on, seed=seed)[0]
    shared = {r.id for r in cal} & {r.id for r in test_records}
    if shared:
        raise InputError(f"record {sorted(shared)[0]!r} is in both the calibration and the "
                         "test records (a test scenario must not be calibrated on)",
                         field="test-records")
    if not test_records:
        raise InputError("the test records are empty", field="test-records")
    return cal, list(test_records)


def evaluate(records: Sequence[Record], methods: Sequence[str], *, calibrate_on: int,
             epsilon: float, delta: float | None, seed: int, out: str | Path, executor,
             physics_executor=None, test_records: Sequence[Record] | None = None,
             scenarios: dict[str, Task] | None = None, cache: ExecutionCache | None = None,
             truth: str = "plan", by: str | None = None, chunk: int | None = None,
             plots: bool = True, progress: Callable[[int], None] = lambda n=1: None,
             physics_progress: Callable[[int], None] = lambda n=1: None) -> dict:
    """Judge every method on the test records; write and return the summary keyed by method.

    The test records are the rest of the seeded split of ``records``, or ``test_records``.
    Conformal methods calibrate with the true sets of ``truth`` ("plan": acceptable;
    "execution": acceptable and executing, from the records' ``executes`` fields), by the
    groups of ``meta[by]`` when given (Mondrian). When every test record has a
    ``meta.category``, each method's summary also has ``by_category``.

    Writes ``summary.json`` and ``report.md`` to ``out``, and the plots unless ``plots``
    is false (the epsilon sweep behind them is the costly part on large test sets).

    ``scenarios`` (by record id) turn on physics for every method: task success is then
    physical, from final states simulated into ``cache`` (an ExecutionCache; default
    ``out/executions.jsonl``)
    on ``physics_executor`` (default ``executor``, which judges plans).
    """
    out = Path(out)
    cal, test = calibration_and_test(records, calibrate_on, seed, test_records)
    check_fields(cal, [m for m in methods if METHODS[m].calibrated])
    check_fields(test, methods)
    rules = {m: make_rule(m, epsilon=epsilon, delta=delta, calibration=cal, truth=truth, by=by)
             for m in methods}
    if scenarios is not None:
        missing = [r.id for r in test if r.id not in scenarios]
        if missing:
            raise InputError(f"physics needs the scenario of every record; {missing[0]!r} has "
                             "none (pass its --scenarios file, or use --no-physics)")
    key = run_key([*records, *(test_records or ())], calibrate_on=calibrate_on,
                  epsilon=epsilon, delta=delta, seed=seed, truth=truth,
                  **({} if by is None else {"by": by}))
    journal = _journal(out / "outcomes.jsonl", key)
    done = dict(kv for kv in journal.entries if kv is not None)
    tasks = []
    for m in methods:
        todo = [r for r in test if (m, r.id) not in done]
        for part in _chunks(todo, chunk or max(1, math.ceil(len(test) / 8))):
            tasks.append(JudgeTask(m, rules[m], part))
    progress(len(methods) * len(test) - sum(len(t.records) for t in tasks))
    with journal:
        for _, rows in executor.run(judge_chunk, tasks):
            journal.append(*(json.dumps({"key": key, **row}) for row in rows))
            done.update(_keyed(row) for row in rows)
            progress(len(rows))
    config = {"calibrate_on": len(cal), "epsilon": epsilon, "delta": delta, "seed": seed,
              "n_test": len(test), "truth": truth, "physics": scenarios is not None,
              **({} if by is None else {"by": by})}
    if scenarios is not None:
        cache = cache or ExecutionCache(out / "executions.jsonl")
        done = physical_outcomes(test, {(m, r.id): done[m, r.id] for m in methods for r in test},
                                 methods, scenarios, cache, physics_executor or executor,
                                 physics_progress)
        config["simulated_by"] = cache.code_versions()
    summary = {m: {**_summary([done[(m, r.id)] for r in test], rules[m], epsilon, test),
                   "task_success_from": "physics" if scenarios is not None else "plan"}
               for m in methods}
    write_outputs(out, summary, cal if plots else None, test, methods, epsilon=epsilon,
                  delta=delta, config=config)
    return summary


def _keyed(row: dict) -> tuple[tuple[str, str], RecordOutcome]:
    row = dict(row)
    return (row.pop("method"), row["id"]), outcome_from_dict(row)


def _journal(path: Path, key: str) -> Journal:
    """The outcomes journal; its entries are this run's outcomes by (method, id), or None
    for other runs' lines."""
    def parse(line: str, n: int):
        try:
            row = json.loads(line)
            return _keyed(row) if row.pop("key") == key else None
        except (json.JSONDecodeError, KeyError, TypeError):
            raise InputError("not an outcome line (the file is not an evaluate journal)",
                             path=str(path), line=n) from None
    return Journal(path, parse)


CATEGORY_KEYS = ("n", "task_success", "plan_success", "help_rate", "set_size")


def _summary(outcomes: list[RecordOutcome], rule, epsilon: float, test: Sequence[Record]) -> dict:
    s = summarize(outcomes, epsilon)
    if test and all("category" in r.meta for r in test):
        s["by_category"] = {g: {k: v[k] for k in CATEGORY_KEYS} for g, v in summarize_by(
            outcomes, [str(r.meta["category"]) for r in test], epsilon).items()}
    artifact = getattr(rule, "artifact", None)
    if artifact is not None:
        s.update(qhat=artifact.qhat, epsilon_hat=artifact.epsilon_hat, truth=artifact.truth)
        if artifact.act_risk is not None:
            s.update(act_risk=artifact.act_risk, act_threshold=artifact.act_threshold)
    return s


def write_outputs(out: Path, summary: dict, cal, test, methods, *, epsilon: float,
                  delta: float | None, config: dict) -> None:
    """summary.json, report.md and, given ``cal``, the paper-style plots (plan level)."""
    with atomic_write(out / "summary.json") as f:
        json.dump(summary, f, indent=2)
    setting = (test[0].meta.get("setting") if test else None) or "scenarios"
    plots = []
    if cal is not None:
        rows = sweep(cal, test, methods, list(SWEEP_EPSILONS), delta=delta)
        plots = plot_success_curves(rows, out, target=1 - epsilon)
        plots.append(plot_deviation({setting: {m: summary[m]["deviation"]["value"]
                                               for m in methods}}, out / "deviation.png",
                                    1 - epsilon))
    with atomic_write(out / "report.md") as f:
        f.write(report(summary, config, [p.name for p in plots], setting))


def _rate(r: dict) -> str:
    return f"{r['value']:.3f} [{r['low']:.3f}, {r['high']:.3f}]"


def report(summary: dict, config: dict, plots: Sequence[str], setting: str) -> str:
    """The Markdown report: configuration, one table row per method, each method by
    category, the plots."""
    target = 1 - config["epsilon"]
    lines = [f"# KnowNo evaluation: {setting}", "",
             ", ".join(f"{k} = {v}" for k, v in config.items()), "",
             "Rates with 95% Wilson intervals; deviation = task success - (1 - epsilon).", "",
             "| method | task success | plan success | set size | help (step) | help (trial) "
             "| deviation |", "|---|---|---|---|---|---|---|"]
    for m, s in summary.items():
        size = "-" if s["set_size"] is None else f"{s['set_size']:.2f}"
        lines.append(f"| {METHODS[m].label} | {_rate(s['task_success'])} | "
                     f"{_rate(s['plan_success'])} | {size} | {_rate(s['help_rate'])} | "
                     f"{_rate(s['help_rate_trial'])} | {s['deviation']['value']:+.3f} |")
    if all("by_category" in s for s in summary.values()):
        lines += ["", f"By category (conditional coverage: the guarantee is marginal; *below* "
                  f"marks a group whose interval lies under 1 - epsilon = {target:.3f}):", "",
                  "| method | category | n | task success | help (step) | set size | |",
                  "|---|---|---|---|---|---|---|"]
        for m, s in summary.items():
            for g, c in s["by_category"].items():
                size = "-" if c["set_size"] is None else f"{c['set_size']:.2f}"
                below = "*below*" if c["task_success"]["high"] < target else ""
                lines.append(f"| {METHODS[m].label} | {g} | {c['n']} | {_rate(c['task_success'])} | "
                             f"{_rate(c['help_rate'])} | {size} | {below} |")
    lines += [""] + [f"![{p}]({p})" for p in plots] + [""]
    return "\n".join(lines)
