"""Calibration data collection: MCQA on each scenario, labelled from its acceptable set.

For multi-step settings the record follows the branch where, at each step, the true label
with the highest score was taken (appendix A4); a step where no generated option is
acceptable has "not listed" as its true label and ends the branch.

Records go to a JSONL journal, one line appended, flushed and fsynced as soon as it is
done, so an interruption loses nothing written; on resume a torn last line is dropped.
"""
from __future__ import annotations

import json
import os
import zlib
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import yaml
from pydantic import ValidationError

from calibration.errors import InputError
from calibration.records import Record
from knowno_drake.human import acceptable_labels
from knowno_drake.scenarios import SETTINGS
from knowno_drake.scenarios.base import Scenario


def read_journal(path: Path, parse: Callable[[str, int], object]) -> list:
    """Parsed lines of a journal; a torn (unterminated) last line is cut off the file."""
    if not path.exists():
        return []
    data = path.read_bytes()
    end = data.rfind(b"\n") + 1
    if end < len(data):  # the last write was interrupted mid-line
        with open(path, "r+b") as f:
            f.truncate(end)
            os.fsync(f.fileno())
    text = data[:end].decode("utf-8")
    return [parse(line, n) for n, line in enumerate(text.splitlines(), 1) if line.strip()]


class Journal:
    """Append-only JSONL file: lines are durable once :meth:`append` returns."""

    def __init__(self, path: Path):
        path.parent.mkdir(parents=True, exist_ok=True)
        self._f = open(path, "a", encoding="utf-8")

    def append(self, *lines: str) -> None:
        self._f.write("".join(line.rstrip("\n") + "\n" for line in lines))
        self._f.flush()
        os.fsync(self._f.fileno())

    def close(self) -> None:
        self._f.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


@dataclass(frozen=True)
class CollectTask:
    """One scenario to label; picklable, so any executor can run it."""

    scenario: Scenario
    backend: str  # a BackendConfig as JSON
    seed: int
    baselines: tuple[str, ...] = ()  # names from planners.llm.mcqa.BASELINES
    options_mode: str = "grounded"


def backend_config(spec: str) -> str:
    """``"embedded"`` or a backend config YAML file, validated, as BackendConfig JSON."""
    from planners.llm.backends import BackendConfig

    if spec == "embedded":
        return BackendConfig().model_dump_json()
    try:
        data = yaml.safe_load(Path(spec).read_text())
    except OSError as e:
        raise InputError(f"cannot read backend config: {e.strerror}", path=spec) from None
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
                                 options_mode=task.options_mode, **kw)


def label_scenario(task: CollectTask, mcqa: Callable | None = None) -> str:
    """Run MCQA along the scenario's A4 branch; the record as one JSON line.

    ``mcqa(setting=, objects=, instruction=, places=, history=, seed=)`` -> MCQAResult
    defaults to the task's LLM backend.
    """
    from planners.llm.grammar import render_action

    s, module = task.scenario, SETTINGS[task.scenario.setting]
    mcqa = mcqa or llm_mcqa(task)
    done, steps, prompts = (), [], []
    for t in range(module.STEPS):
        acceptable = module.acceptable_at(s, done)
        if not acceptable:
            break
        result = mcqa(setting=s.setting, objects=list(s.objects), instruction=s.instruction,
                      places=list(s.places or module.PLACES),
                      history=[render_action(a, s.setting) for a in done], seed=task.seed + t)
        true = acceptable_labels(result.actions, result.not_listed, acceptable)
        steps.append(result.to_step(true))
        prompts.append(result.prompt_sha256)
        if true == [result.not_listed]:
            break
        best = max(true, key=lambda y: result.scores[y])
        done = done + (result.actions[best],)
    meta = {"setting": s.setting, "category": s.category, "seed": task.seed,
            "options_mode": task.options_mode, "prompt_sha256": prompts}
    return Record.model_validate({"id": s.id, "steps": steps, "meta": meta}).to_json_line()


def _parse_line(path: Path) -> Callable[[str, int], str]:
    def parse(line: str, n: int) -> str:
        try:
            return json.loads(line)["id"]
        except (json.JSONDecodeError, KeyError, TypeError):
            raise InputError("not a record line (the file is not a collect journal)",
                             path=str(path), line=n) from None
    return parse


def collect(scenarios: Iterable[Scenario], out: str | os.PathLike, *, backend: str,
            seed: int = 0, executor, baselines: tuple[str, ...] = (),
            options_mode: str = "grounded",
            label: Callable[[CollectTask], str] = label_scenario,
            progress: Callable[[int], None] = lambda n=1: None) -> int:
    """Label every scenario not yet in ``out`` with ``label``; returns how many were added.

    ``progress(n)`` is told of the scenarios already present, then of each one done.
    """
    out = Path(out)
    have = set(read_journal(out, _parse_line(out)))
    scenarios, config = list(scenarios), backend_config(backend)
    todo = [CollectTask(s, config, scenario_seed(seed, s.id), baselines, options_mode)
            for s in scenarios
            if s.id not in have]
    progress(len(scenarios) - len(todo))
    with Journal(out) as journal:
        for _, line in executor.run(label, todo):
            journal.append(line)
            progress(1)
    return len(todo)
