"""Evaluation sweeps: calibrate on N records, judge every method on the rest (section 4).

The work is split into :class:`JudgeTask` chunks (a fitted rule and some test records)
that any executor runs; each judged record is journalled at once (``outcomes.jsonl``),
so a rerun with the same inputs resumes. At plan level success is judged from the chosen
action; with physics, each test scenario of KnowNo also runs as an episode in the
station (:func:`episode_success`), whose final physical state decides task success.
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
from calibration.conformal import SCORE_FIELDS
from calibration.methods import RecordOutcome, StepDecision, check_fields, judge, make_rule
from calibration.metrics import summarize
from calibration.records import Record, dataset_sha256
from calibration.sweep import split, sweep
from knowno_drake.collect import Journal
from knowno_drake.plots import LABELS, plot_deviation, plot_success_curves
from knowno_drake.scenarios.base import Scenario

SWEEP_EPSILONS = tuple(round(0.02 * i, 2) for i in range(1, 31))  # 0.02 .. 0.60, as figure 3


PHYSICS_METHODS = ("knowno",)  # the station's planner runs the KnowNo set


@dataclass(frozen=True)
class JudgeTask:
    """Judge ``records`` with ``rule``; with ``scenarios``, run each plan in the station."""

    method: str
    rule: object
    records: tuple[Record, ...]
    scenarios: tuple[Scenario, ...] | None = None
    backend: str | None = None  # BackendConfig JSON for the episodes' LLM
    seed: int = 0


def episode_success(task: JudgeTask, scenario: Scenario) -> bool:
    """Task success of one episode: the KnowNo planner, live MCQA, the simulated human.

    The episode re-runs MCQA with the record's seeds, so its decisions are the record's
    when the LLM is deterministic; the physical end state decides.
    """
    from knowno_drake.collect import backend_for, scenario_seed
    from knowno_drake.episode import backend_mcqa, run_episode
    from planners.llm.questions import help_question

    result = run_episode(scenario, artifact=task.rule.artifact,
                         mcqa=backend_mcqa(backend_for(task.backend)), question=help_question,
                         seed=scenario_seed(task.seed, scenario.id))
    return bool(result.task_success)


def judge_chunk(task: JudgeTask) -> list[dict]:
    """Outcomes of one chunk, as journal-ready dicts (top-level: picklable for executors)."""
    rows = []
    for i, record in enumerate(task.records):
        outcome = judge(record, task.rule)
        if task.scenarios is not None:  # a failed plan fails the task: no need to simulate
            ok = outcome.plan_success and episode_success(task, task.scenarios[i])
            outcome = RecordOutcome(outcome.id, outcome.steps, outcome.plan_success,
                                    outcome.covered, ok)
        rows.append({"method": task.method, **asdict(outcome)})
    return rows


def outcome_from_dict(d: dict) -> RecordOutcome:
    steps = tuple(StepDecision(None if s["set"] is None else tuple(s["set"]), s["help"],
                               s["chosen"]) for s in d["steps"])
    return RecordOutcome(d["id"], steps, d["plan_success"], d["covered"], d["task_success"])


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
             test_records: Sequence[Record] | None = None,
             scenarios: dict[str, Scenario] | None = None, backend: str | None = None,
             chunk: int | None = None, plots: bool = True,
             progress: Callable[[int], None] = lambda n=1: None) -> dict:
    """Judge every method on the test records; write and return the summary keyed by method.

    The test records are the rest of the seeded split of ``records``, or ``test_records``.

    Writes ``summary.json`` and ``report.md`` to ``out``, and the plots unless ``plots``
    is false (the epsilon sweep behind them is the costly part on large test sets).

    ``scenarios`` (by record id) with ``backend`` (BackendConfig JSON) turn on physics
    episodes for the test records of the methods in PHYSICS_METHODS; the others stay at
    plan level (their task success is their plan success).
    """
    out = Path(out)
    cal, test = calibration_and_test(records, calibrate_on, seed, test_records)
    check_fields(cal, [m for m in methods if m in SCORE_FIELDS])
    check_fields(test, methods)
    rules = {m: make_rule(m, epsilon=epsilon, delta=delta, calibration=cal) for m in methods}
    if scenarios is not None:
        missing = [r.id for r in test if r.id not in scenarios]
        if missing:
            raise InputError(f"physics needs the scenario of every record; {missing[0]!r} has "
                             "none (pass its --scenarios file, or use --no-physics)")
    key = run_key([*records, *(test_records or ())], calibrate_on=calibrate_on,
                  epsilon=epsilon, delta=delta, seed=seed, physics=scenarios is not None)
    journal = _journal(out / "outcomes.jsonl", key)
    done = dict(kv for kv in journal.entries if kv is not None)
    tasks = []
    for m in methods:
        physics = scenarios is not None and m in PHYSICS_METHODS
        todo = [r for r in test if (m, r.id) not in done]
        for part in _chunks(todo, chunk or (1 if physics else max(1, math.ceil(len(test) / 8)))):
            tasks.append(JudgeTask(m, rules[m], part, backend=backend, seed=seed,
                                   scenarios=tuple(scenarios[r.id] for r in part) if physics
                                   else None))
    progress(len(methods) * len(test) - sum(len(t.records) for t in tasks))
    with journal:
        for _, rows in executor.run(judge_chunk, tasks):
            journal.append(*(json.dumps({"key": key, **row}) for row in rows))
            done.update(_keyed(row) for row in rows)
            progress(len(rows))
    summary = {m: _summary([done[(m, r.id)] for r in test], rules[m], epsilon) for m in methods}
    config = {"calibrate_on": len(cal), "epsilon": epsilon, "delta": delta, "seed": seed,
              "n_test": len(test), "physics": [m for m in methods if m in PHYSICS_METHODS]
              if scenarios is not None else []}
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


def _summary(outcomes: list[RecordOutcome], rule, epsilon: float) -> dict:
    s = summarize(outcomes, epsilon)
    artifact = getattr(rule, "artifact", None)
    if artifact is not None:
        s.update(qhat=artifact.qhat, epsilon_hat=artifact.epsilon_hat)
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
    """The Markdown report: configuration, one table row per method, the plots."""
    lines = [f"# KnowNo evaluation: {setting}", "",
             ", ".join(f"{k} = {v}" for k, v in config.items()), "",
             "Rates with 95% Wilson intervals; deviation = task success - (1 - epsilon).", "",
             "| method | task success | plan success | set size | help (step) | help (trial) "
             "| deviation |", "|---|---|---|---|---|---|---|"]
    for m, s in summary.items():
        size = "-" if s["set_size"] is None else f"{s['set_size']:.2f}"
        lines.append(f"| {LABELS.get(m, m)} | {_rate(s['task_success'])} | "
                     f"{_rate(s['plan_success'])} | {size} | {_rate(s['help_rate'])} | "
                     f"{_rate(s['help_rate_trial'])} | {s['deviation']['value']:+.3f} |")
    lines += [""] + [f"![{p}]({p})" for p in plots] + [""]
    return "\n".join(lines)
