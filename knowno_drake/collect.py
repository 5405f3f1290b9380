"""Calibration data collection: MCQA on each scenario, labelled from its acceptable set.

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
import sys
import zlib
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import yaml
from pydantic import ValidationError

from calibration.atomic import read_text
from calibration.errors import InputError
from calibration.provenance import check_same, common_provenance
from calibration.records import Record, parse_record
from knowno_drake.human import acceptable_labels
from knowno_drake.planner_system import record_step
from knowno_drake.provenance import code_version
from knowno_drake.scenarios import SETTINGS
from knowno_drake.scenarios.base import Task


class Journal:
    """Append-only JSONL file: lines are durable once :meth:`append` returns.

    Every line is validated with ``parse(line, n)`` into :attr:`entries` before the file
    is touched (an InputError leaves it as it was). Only a torn last line, unterminated
    and not JSON (a write cut short), is left out; it is cut off, with a note on stderr,
    at the first append. A journal that is never appended to is never created or written.
    """

    def __init__(self, path: Path, parse: Callable[[str, int], object]):
        self.path, self._f = path, None
        try:
            data = path.read_bytes()
        except FileNotFoundError:
            data = b""
        except OSError as e:
            raise InputError(f"cannot read journal ({e.strerror})", path=str(path)) from None
        self._end = data.rfind(b"\n") + 1  # where a torn last line starts
        self._torn = data.count(b"\n") + 1 if _torn(data[self._end:]) else None  # its line
        if self._torn:
            data = data[:self._end]
        try:
            *complete, last = data.decode("utf-8").split("\n")  # last: "" after a final newline
        except UnicodeDecodeError:
            raise InputError("not a text file (the file is not a journal of JSON lines)",
                             path=str(path)) from None
        self._newline = bool(last)  # a kept unterminated last line needs its newline
        self.entries = [parse(line, n) for n, line in enumerate([*complete, last], 1)
                        if line.strip()]

    def append(self, *lines: str) -> None:
        if self._f is None:
            self._open()
        self._f.write("".join(line.rstrip("\n") + "\n" for line in lines).encode("utf-8"))
        self._f.flush()
        os.fsync(self._f.fileno())

    def _open(self) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._f = open(self.path, "ab")
        if self._torn:
            self._f.truncate(self._end)
            print(f"{self.path}:{self._torn}: dropped a torn last line (an interrupted write)",
                  file=sys.stderr)
        if self._newline:
            self._f.write(b"\n")

    def close(self) -> None:
        if self._f is not None:
            self._f.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _torn(last: bytes) -> bool:
    """An unterminated last line that starts a JSON object but does not parse."""
    if not last.lstrip().startswith(b"{"):
        return False
    try:
        json.loads(last)
    except ValueError:  # not JSON, or cut inside a UTF-8 character
        return True
    return False


@dataclass(frozen=True)
class CollectTask:
    """One scenario to label; picklable, so any executor can run it."""

    scenario: Task
    backend: str  # a BackendConfig as JSON
    seed: int
    baselines: tuple[str, ...] = ()  # names from planners.llm.mcqa.BASELINES
    options_mode: str = "grounded"
    formulation: str = "options"  # planners.llm.mcqa.FORMULATIONS
    # The parent's code version: workers may be other processes, even other machines.
    code: dict = field(default_factory=code_version)
    sampler_seed: int | None = None  # the scenarios' sampler seed; None for a scenario file


def backend_config(spec: str) -> str:
    """``"embedded"`` (with the shipped adapter), ``"embedded-base"`` (the bare model) or a
    backend config YAML file, validated, as BackendConfig JSON."""
    from planners.llm.backends import BackendConfig

    if spec in ("embedded", "embedded-base"):
        return BackendConfig(kind=spec).model_dump_json()
    text = read_text(spec, "backend config")
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise InputError(f"not valid YAML: {e}", path=spec) from None
    try:
        return BackendConfig.model_validate(data or {}).model_dump_json()
    except ValidationError as e:
        err = e.errors()[0]
        raise InputError(err["msg"], path=spec,
                         field=".".join(str(p) for p in err["loc"]) or None) from None


@lru_cache(maxsize=2)
def backend_for(config_json: str):
    """One LLM backend per process and config (loading the model is the slow part)."""
    from planners.llm.backends import BackendConfig, make_backend

    return make_backend(BackendConfig.model_validate_json(config_json))


def scenario_seed(seed: int, scenario_id: str) -> int:
    """A per-scenario seed that does not depend on the order scenarios run in."""
    return (seed * 1_000_003 + zlib.crc32(scenario_id.encode())) % 2**31


def llm_mcqa(task: CollectTask) -> Callable:
    """``mcqa(**kw)`` on the task's backend: run_mcqa with the task's baselines and options."""
    from planners.llm.mcqa import run_mcqa

    backend = backend_for(task.backend)
    return lambda **kw: run_mcqa(backend, baselines=task.baselines,
                                 options_mode=task.options_mode,
                                 formulation=task.formulation, **kw)


def label_scenario(task: CollectTask, mcqa: Callable | None = None) -> str:
    """Run MCQA along the scenario's A4 branch; the record as one JSON line, with the
    provenance of its (first) step's scores and the task's code version.

    ``mcqa(setting=, objects=, instruction=, places=, history=, seed=)`` -> MCQAResult
    defaults to the task's LLM backend.
    """
    from planners.llm.grammar import render_action

    s, module = task.scenario, SETTINGS[task.scenario.setting]
    mcqa = mcqa or llm_mcqa(task)
    done, steps, prompts, provenance = (), [], [], None
    for t in range(module.STEPS):
        acceptable = module.acceptable_at(s, done)
        if not acceptable:
            break
        result = mcqa(setting=s.setting, objects=list(s.objects), instruction=s.instruction,
                      places=list(s.places or module.PLACES),
                      history=[render_action(a, s.setting) for a in done], seed=task.seed + t)
        true = acceptable_labels(result.actions, result.not_listed, acceptable)
        steps.append(record_step(result, true))
        prompts.append(result.prompt_sha256)
        provenance = provenance or {**result.provenance, "code": task.code}
        if true == [result.not_listed]:
            break
        best = max(true, key=lambda y: result.scores[y])
        done = done + (result.actions[best],)
    meta = {"setting": s.setting, "category": s.category,
            "phrasing": s.meta.get("phrasing"), "seed": task.seed,
            "sampler_seed": task.sampler_seed, "options_mode": task.options_mode,
            "prompt_sha256": prompts, "provenance": provenance}
    return Record.model_validate({"id": s.id, "steps": steps, "meta": meta}).to_json_line()


def collect(scenarios: Iterable[Task], out: str | os.PathLike, *, backend: str,
            seed: int = 0, sampler_seed: int | None = None, executor,
            baselines: tuple[str, ...] = (), options_mode: str = "grounded",
            formulation: str = "options", label: Callable[[CollectTask], str] = label_scenario,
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


def parse_step_actions(step, scenario: Task) -> dict:
    """The step's options parsed in ``scenario`` (label -> Action or None)."""
    from planners.llm.grammar import parse_action

    module = SETTINGS[scenario.setting]
    places = list(scenario.places or module.PLACES)
    return {k: None if k == step.not_listed else parse_action(v, list(scenario.objects), places,
                                                                scenario.setting)
            for k, v in step.options.items()}


def record_branch(record: Record, scenario: Task) -> list[tuple[dict, tuple]]:
    """Per step, its parsed actions and the actions done before it (the A4 branch the
    record follows: the best-scored true label of each earlier step). InputError when the
    record's labels are not what its scenario makes them."""
    module, done, out = SETTINGS[scenario.setting], (), []
    for t, step in enumerate(record.steps):
        if step.options is None:
            raise InputError(f"record {record.id!r} step {t} has no options to replay", field="options")
        actions = parse_step_actions(step, scenario)
        true = acceptable_labels(actions, step.not_listed, module.acceptable_at(scenario, done))
        if sorted(true) != sorted(step.true):
            raise InputError(f"record {record.id!r} step {t}: its true labels {step.true} are not "
                             f"those of its scenario ({true}); wrong scenarios file?", field="true")
        out.append((actions, done))
        best = max(step.true, key=lambda y: step.scores[y])
        done = done + ((actions[best] or _human_action(scenario, done)),)
    return out


def _human_action(scenario: Task, done: tuple):
    """What the simulated human states when "not listed" is the truth (appendix A4)."""
    from knowno_drake.human import entry_action

    return entry_action(SETTINGS[scenario.setting].acceptable_at(scenario, done)[0])


def label_action(step, actions: dict, label: str, scenario: Task, done: tuple):
    """The action carried out for ``label``: its option's, or the human's for "not listed"."""
    if label == step.not_listed:
        return _human_action(scenario, done)
    return actions[label]


def station_seed(record: Record) -> int:
    """The seed of the record's station (object placement): the record's own LLM seed."""
    seed = record.meta.get("seed")
    if not isinstance(seed, int):
        raise InputError(f"record {record.id!r} has no meta.seed to replay its scenario with",
                         field="meta.seed")
    return seed


def update_records(records: list[Record], scenarios: dict[str, Task], *, execute=None,
                   progress: Callable[[int], None] = lambda n=1: None) -> list[Record]:
    """The records with each step's ``actions`` parsed from its options in its scenario
    (no LLM); with ``execute`` (an ExecutionCache and an executor), also ``executes``: the
    true labels whose action, after the branch's earlier actions, reaches the goal in
    physics, with ``meta.execution`` saying which code simulated and judged them."""
    from knowno_drake.episode import goal_reached
    from knowno_drake.execute import ExecTask
    from knowno_drake.planner_system import step_actions

    missing = [r.id for r in records if r.id not in scenarios]
    if missing:
        raise InputError(f"record {missing[0]!r} has no scenario in the scenarios file", field="scenarios")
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
        cache.run(list(tasks.values()), executor, progress)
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
                new["executes"] = [y for y in step.true if goal_reached(
                    scenarios[r.id], tasks[r.id, id(step), y].actions, cache.state(tasks[r.id, id(step), y]))]
            steps.append({**step.model_dump(exclude_none=True), **new})
        meta = dict(r.meta)
        if execute is not None:
            meta["execution"] = execution
        out.append(Record.model_validate({"id": r.id, "steps": steps, "meta": meta}))
    return out
