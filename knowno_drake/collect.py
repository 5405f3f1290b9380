"""Calibration data collection: MCQA on each task, labelled from its acceptable set.

For multi-step settings the record follows the branch where, at each step, the true label
with the highest score was taken (appendix A4); a step where no generated option is
acceptable has "not listed" as its true label and ends the branch.

Records go to a JSONL journal, one line appended, flushed and fsynced as soon as it is
done, so an interruption loses nothing written; on resume a torn last line is dropped.
Every record carries its provenance (calibration.provenance): resuming a journal of
another provenance is an error, so one journal never mixes them.
"""
from __future__ import annotations

import json
import os
from contextlib import contextmanager
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path

from calibration.errors import InputError
from calibration.provenance import check_same, common_provenance
from calibration.records import Record, parse_record
from planners.llm.backends import backend_config, backend_for
from planners.llm.grammar import render_action
from planners.llm.scene import SCENE, scene_backend
from planners.llm.mcqa import (baseline_field, baseline_provenance, decision_baselines, run_mcqa,
                               scored_scene)
from knowno_drake.human import acceptable_labels
from knowno_drake.journal import Journal
from knowno_drake.planner_system import record_step, step_actions
from knowno_drake.provenance import code_version
from knowno_drake.replay import judge_in_physics, label_action, record_branch, station_seed
from knowno_drake.execute import ExecTask
from knowno_drake.scenarios import SETTINGS
from knowno_drake.scenarios.base import Task
from knowno_drake.scenarios.seeds import scenario_seed
from knowno_drake.scene_facts import task_facts


@dataclass(frozen=True)
class CollectTask:
    """One task to label; picklable, so any executor can run it."""

    task: Task
    backend: str  # a BackendConfig as JSON
    seed: int
    baselines: tuple[str, ...] = ()  # names from planners.llm.mcqa.BASELINES
    options_mode: str = "grounded"
    formulation: str = "options"  # planners.llm.mcqa.FORMULATIONS
    # The parent's code version: workers may be other processes, even other machines.
    code: dict = field(default_factory=code_version)
    sampler_seed: int | None = None  # the scenarios' sampler seed; None for a scenario file


def llm_mcqa(job: CollectTask) -> Callable:
    """``mcqa(**kw)`` on the job's backend: run_mcqa with the job's baselines and options."""
    backend = backend_for(job.backend)
    return lambda **kw: run_mcqa(backend, baselines=job.baselines,
                                 options_mode=job.options_mode,
                                 formulation=job.formulation, **kw)


def label_task(job: CollectTask, mcqa: Callable | None = None) -> str:
    """Run MCQA along the task's A4 branch; the record as one JSON line, with the
    provenance of its (first) step's scores and the job's code version.

    ``mcqa(setting=, objects=, instruction=, places=, history=, seed=)`` -> MCQAResult
    defaults to the job's LLM backend.
    """
    s, module = job.task, SETTINGS[job.task.setting]
    mcqa = mcqa or llm_mcqa(job)
    facts = {"facts": task_facts(s)} if job.formulation == SCENE else {}
    done, steps, prompts, provenance = (), [], [], None
    for t in range(module.STEPS):
        acceptable = module.acceptable_at(s, done)
        if not acceptable:
            break
        result = mcqa(setting=s.setting, objects=list(s.objects), instruction=s.instruction,
                      places=list(s.places or module.PLACES),
                      history=[render_action(a, s.setting) for a in done], seed=job.seed + t,
                      **facts)
        true = acceptable_labels(result.actions, result.not_listed, acceptable)
        steps.append(record_step(result, true))
        prompts.append(result.prompt_sha256)
        provenance = provenance or {**result.provenance, "code": job.code}
        if true == [result.not_listed]:
            break
        best = max(true, key=lambda y: result.scores[y])
        done = done + (result.actions[best],)
    meta = {"setting": s.setting, "category": s.category,
            "phrasing": s.meta.get("phrasing"), "seed": job.seed,
            "sampler_seed": job.sampler_seed, "options_mode": job.options_mode,
            "prompt_sha256": prompts, "provenance": provenance}
    if job.baselines:
        meta["baselines"] = dict.fromkeys(
            map(baseline_field, job.baselines),
            {**baseline_provenance(result.backend, s.setting, job.options_mode, job.formulation),
             "code": job.code})
    return Record.model_validate({"id": s.id, "steps": steps, "meta": meta}).to_json_line()


def collect(scenarios: Iterable[Task], out: str | os.PathLike, *, backend: str,
            seed: int = 0, sampler_seed: int | None = None, executor,
            baselines: tuple[str, ...] = (), options_mode: str = "grounded",
            formulation: str = "options", label: Callable[[CollectTask], str] = label_task,
            progress: Callable[[int], None] = lambda n=1: None) -> int:
    """Label every scenario not yet in ``out`` with ``label``; returns how many were added.

    Each new record must have the provenance of the records already in ``out`` (of the
    first new one when there are none): a mismatch is an InputError and is not appended.
    ``progress(n)`` is told of the scenarios already present, then of each one done.
    """
    out = Path(out)
    journal = Journal(out, lambda line, n: parse_record(line, path=str(out), line=n))
    expected = common_provenance(journal.entries, str(out))
    expected_from = str(out) if journal.entries else None
    have = {r.id for r in journal.entries}
    scenarios, config, code = list(scenarios), backend_config(backend), code_version()
    if formulation == SCENE:  # its own adapter
        config = scene_backend(config)
    todo = [CollectTask(s, config, scenario_seed(seed, s.id), baselines, options_mode,
                        formulation, code=code, sampler_seed=sampler_seed)
            for s in scenarios
            if s.id not in have]
    progress(len(scenarios) - len(todo))
    with journal:
        for _, line in executor.run(label, todo):
            record = parse_record(line, path="<new record>")
            got_from = f"the new record {record.id!r}"
            if expected_from is None:  # an empty journal: the first new record sets it
                expected, expected_from = record.provenance, got_from
            check_same(expected, record.provenance, expected_from=expected_from,
                       got_from=got_from)
            journal.append(line)
            progress(1)
    return len(todo)


def _check_scenarios(records: list[Record], scenarios: dict[str, Task]) -> None:
    missing = [r.id for r in records if r.id not in scenarios]
    if missing:
        raise InputError(f"record {missing[0]!r} has no scenario in the scenarios file", field="scenarios")


@dataclass(frozen=True)
class BaselineTask:
    """Add baseline fields to one record already scored; picklable, so any executor can run it."""

    record: Record
    task: Task
    backend: str  # a BackendConfig as JSON
    baselines: tuple[str, ...]  # names from planners.llm.mcqa.BASELINES
    code: dict = field(default_factory=code_version)


def _decisions(record: Record, task: Task, baselines: tuple[str, ...]):
    """Each step of a scored record with the inputs of mcqa.scored_scene: its scenario,
    options and prompt hash, and the branch's earlier actions as history."""
    scored = record.provenance
    for t, (step, (_, done)) in enumerate(zip(record.steps, record_branch(record, task))):
        yield t, step, dict(
            setting=task.setting, objects=list(task.objects), instruction=task.instruction,
            history=[render_action(a, task.setting) for a in done], options=step.options,
            not_listed=step.not_listed, options_mode=scored["options_mode"],
            formulation=scored["formulation"], prompt_sha256=record.meta["prompt_sha256"][t],
            baselines=baselines)


def with_baselines(job: BaselineTask) -> Record:
    """The record with the job's baselines computed on each of its steps, on the options and
    scene the scores were computed on, and their provenance in ``meta.baselines``: the
    backend's model and adapter must be the scores'."""
    r, s = job.record, job.task
    backend, scored = backend_for(job.backend), r.provenance
    new = {**baseline_provenance(backend.describe(), s.setting, scored["options_mode"],
                                 scored["formulation"]), "code": job.code}
    check_same(scored, new, keys=("model", "adapter", "options_mode", "formulation"),
               expected_from=f"record {r.id!r}", got_from="the backend", line=r.line,
               field="meta.provenance")
    steps = []
    places = list(s.places or SETTINGS[s.setting].PLACES)
    for t, step, decision in _decisions(r, s, job.baselines):
        with _at_step(r, t):
            fields = decision_baselines(backend, places=places, **decision)
        steps.append({**step.model_dump(exclude_none=True), **fields})
    baselines = {**(r.meta.get("baselines") or {}),
                 **dict.fromkeys(map(baseline_field, job.baselines), new)}
    return Record.model_validate({"id": r.id, "steps": steps,
                                  "meta": {**r.meta, "baselines": baselines}})


@contextmanager
def _at_step(record: Record, t: int):
    """InputErrors of one step's work name the record, its line and the step."""
    try:
        yield
    except InputError as e:
        field = f"meta.{e.field}" if e.field == "prompt_sha256" else f"steps.{t}.{e.field}"
        raise InputError(f"record {record.id!r} step {t}: {e.message}", line=record.line,
                         field=field) from None


def without_fields(record: Record, fields: Iterable[str]) -> Record:
    """The record without the baseline step ``fields`` (and their meta.baselines entries)."""
    fields = set(fields)
    steps = [s.model_dump(exclude_none=True, exclude=fields) for s in record.steps]
    meta = dict(record.meta)
    kept = {k: v for k, v in (meta.pop("baselines", None) or {}).items() if k not in fields}
    if kept:
        meta["baselines"] = kept
    return Record.model_validate({"id": record.id, "steps": steps, "meta": meta})


def add_baselines(records: list[Record], scenarios: dict[str, Task], *, backend: str,
                  baselines: tuple[str, ...], first: int | None, executor,
                  progress: Callable[[int], None] = lambda n=1: None) -> tuple[list[Record], int]:
    """The records with the ``baselines`` computed on the first ``first`` of them (all when
    None) and removed from the rest, so that every record holding one of these fields holds
    it at this provenance; (the records, how many were computed). A record that already
    holds every field at this provenance is kept as it is (an interrupted or smaller run
    resumes)."""
    _check_scenarios(records, scenarios)
    config, code = backend_config(backend), code_version()
    describe = backend_for(config).describe()
    chosen = records if first is None else records[:first]
    fields = [baseline_field(b) for b in baselines]
    done, jobs = {}, {}
    for i, r in enumerate(chosen):
        scored = r.provenance
        if scored is None:
            raise InputError(f"record {r.id!r} has no provenance: no baselines can match its "
                             "scores", line=r.line, field="meta.provenance")
        now = {**baseline_provenance(describe, scenarios[r.id].setting, scored["options_mode"],
                                     scored["formulation"]), "code": code}
        if all((r.meta.get("baselines") or {}).get(f) == now for f in fields):
            done[i] = r
            continue
        for t, _, decision in _decisions(r, scenarios[r.id], baselines):
            with _at_step(r, t):  # every decision checked before any LLM work
                scored_scene(**decision)
        jobs[i] = BaselineTask(r, scenarios[r.id], config, baselines, code)
    progress(len(done))
    order = list(jobs)
    for k, record in executor.run(with_baselines, list(jobs.values())):
        done[order[k]] = record
        progress(1)
    kept = [without_fields(r, fields) for r in records[len(chosen):]]
    return [done[i] for i in range(len(chosen))] + kept, len(order)


def update_records(records: list[Record], scenarios: dict[str, Task], *, execute=None,
                   progress: Callable[[int], None] = lambda n=1: None) -> list[Record]:
    """The records with each step's ``actions`` parsed from its options in its scenario
    (no LLM); with ``execute`` (an ExecutionCache and an executor), also ``executes``: the
    true labels whose action, after the branch's earlier actions, reaches the goal in
    physics, with ``meta.execution`` saying which code simulated and judged them."""
    _check_scenarios(records, scenarios)
    plans = {r.id: record_branch(r, scenarios[r.id]) for r in records}
    tasks = {}
    if execute is not None:
        cache, executor = execute
        for r in records:
            s = scenarios[r.id]
            for step, (actions, done) in zip(r.steps, plans[r.id]):
                for y in step.true:
                    tasks[r.id, id(step), y] = ExecTask(s, done + (label_action(step, actions, y, s, done),),
                                                        station_seed(r))
        reached = judge_in_physics(tasks, cache, executor, progress)
        codes = {json.dumps(cache.rows[t.key]["code"], sort_keys=True) for t in tasks.values()}
        if len(codes) > 1:
            raise InputError(f"the execution cache {cache.path} holds states simulated by "
                             f"{len(codes)} code versions; one set may not mix them", field="cache")
        execution = {"simulated_by": json.loads(codes.pop()) if codes else None,
                     "judged_by": code_version(), "station_seed": "meta.seed"}
    out = []
    for r in records:
        steps = []
        for step, (actions, _) in zip(r.steps, plans[r.id]):
            new = {"actions": step_actions(actions)}
            if execute is not None:
                new["executes"] = [y for y in step.true if reached[r.id, id(step), y]]
            steps.append({**step.model_dump(exclude_none=True), **new})
        meta = dict(r.meta)
        if execute is not None:
            meta["execution"] = execution
        out.append(Record.model_validate({"id": r.id, "steps": steps, "meta": meta}))
    return out
