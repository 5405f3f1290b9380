"""Calibration records (docs/design.md "Calibration record"): JSONL, one scenario a line.

A record holds one step (single-step), several (multi-step), and one or more true
labels per step (multi-label). Loading validates everything once, at the boundary;
each failure is an :class:`InputError` naming the file, the line and the field.
"""
from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path
from typing import Annotated, Any, Iterable

from pydantic import (BaseModel, BeforeValidator, ConfigDict, PrivateAttr, Strict,
                      ValidationError, field_validator, model_validator)

from calibration.atomic import read_text
from calibration.errors import InputError, describe_validation
from calibration.provenance import validate_provenance

SUM_TOLERANCE = 1e-6
MAX_JSON_DEPTH = 64  # a record nests 4 deep (meta a few more); deeper is not a record


def _number(v):
    """JSON numbers only: ``true`` and ``"0.5"`` are not scores."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        shown = json.dumps(v) if isinstance(v, (bool, type(None))) else f"a {type(v).__name__}"
        raise ValueError(f"must be a number, got {shown}")
    return v


Score = Annotated[float, BeforeValidator(_number)]


def _check_distribution(scores: dict[str, float], what: str, normalised: bool = True) -> dict[str, float]:
    if not scores:
        raise ValueError(f"{what} is empty")
    for label, p in scores.items():
        if not isinstance(label, str) or not label:
            raise ValueError(f"{what} has an empty label")
        if not math.isfinite(p):
            raise ValueError(f"{what}[{label!r}] is {p}, not a finite number")
        if p < 0:
            raise ValueError(f"{what}[{label!r}] is negative ({p})")
    total = math.fsum(scores.values())
    if normalised and abs(total - 1.0) > SUM_TOLERANCE:
        raise ValueError(f"{what} sum to {total:.9g}, not 1 (within {SUM_TOLERANCE:g})")
    return scores


class BinaryAnswer(BaseModel):
    """The Binary baseline: the LLM's own most likely action (as an option label, or None
    when it matches none) and whether the LLM said it was uncertain."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    uncertain: Annotated[bool, Strict()]
    label: str | None = None


class StepAction(BaseModel):
    """What an option means physically (planners.actions.Action as data)."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    objects: list[str]
    target: str
    arm: str | None = None


TRUTHS = ("plan", "execution")  # what makes a label true: acceptable, or acceptable and executes


class Step(BaseModel):
    """One planning step: the LLM's scores per option label and the acceptable labels.

    ``actions`` gives each label's parsed action (None where the option is "not listed"
    or does not parse: it cannot be acted on); ``executes`` the labels of ``true`` whose
    action succeeded physically (``knowno collect --update --execute``)."""

    model_config = ConfigDict(extra="forbid")
    scores: dict[str, Score]
    true: list[str] | None = None  # absent on unlabeled records (prediction only)
    options: dict[str, str] | None = None
    not_listed: str | None = None
    actions: dict[str, StepAction | None] | None = None
    executes: list[str] | None = None
    # Baselines' fields, filled by the LLM planner when it runs them.
    ensemble: dict[str, Score] | None = None
    rawprob: dict[str, Score] | None = None
    perplexity: dict[str, Score] | None = None
    prompt_set: list[str] | None = None
    binary: BinaryAnswer | None = None

    @field_validator("scores")
    @classmethod
    def _scores(cls, v):
        return _check_distribution(v, "scores")

    @field_validator("ensemble", "rawprob", "perplexity")
    @classmethod
    def _other_scores(cls, v, info):
        return None if v is None else _check_distribution(v, info.field_name)

    @model_validator(mode="after")
    def _labels(self):
        labels = self.scores.keys()
        if self.true is not None:
            if not self.true:
                raise ValueError("'true' is empty: a step needs at least one acceptable label")
            _require_known(self.true, labels, "true")
        if self.not_listed is not None:
            _require_known([self.not_listed], labels, "not_listed")
        if self.options is not None:
            _require_known(self.options, labels, "options")
        for name in ("ensemble", "rawprob", "perplexity"):
            other = getattr(self, name)
            if other is not None and set(other) != set(labels):
                raise ValueError(f"'{name}' labels {sorted(other)} differ from 'scores' labels {sorted(labels)}")
        if self.prompt_set is not None:
            _require_known(self.prompt_set, labels, "prompt_set")
        if self.actions is not None:
            if set(self.actions) != set(labels):
                raise ValueError(f"'actions' labels {sorted(self.actions)} differ from 'scores' "
                                 f"labels {sorted(labels)}")
            if self.not_listed is not None and self.actions[self.not_listed] is not None:
                raise ValueError(f"'actions.{self.not_listed}' is the 'not listed' option: it has no action")
        if self.executes is not None:
            _require_known(self.executes, self.true or [], "executes")
        if self.binary is not None and self.binary.label is not None:
            _require_known([self.binary.label], labels, "binary.label")
        return self

    @property
    def labels(self) -> list[str]:
        return list(self.scores)

    def true_labels(self, truth: str = "plan") -> list[str]:
        """The true labels: acceptable (``plan``), or acceptable and executing physically
        (``execution``; may be empty: then no option succeeds)."""
        if truth == "plan":
            return self.true
        if self.executes is None:
            raise InputError("this step has no 'executes' field (run knowno collect --update "
                             "--execute)", field="executes")
        return self.executes

    def true_score(self, field: str = "scores", truth: str = "plan") -> float:
        """Score of the best-scored true label (the multi-label operator beta, appendix A3);
        -inf when no label is true (no set can hold one)."""
        scores = getattr(self, field)
        return max((scores[y] for y in self.true_labels(truth)), default=-math.inf)


def step_options(step: Step) -> dict[str, Any]:
    """Each label's action (None: cannot be acted on). Records without ``actions`` count
    every option but "not listed" as an action."""
    if step.actions is not None:
        return dict(step.actions)
    return {y: None if y == step.not_listed else y for y in step.scores}


def _require_known(names: Iterable[str], labels, field: str) -> None:
    unknown = [n for n in names if n not in labels]
    if unknown:
        raise ValueError(f"'{field}' names unknown label(s) {unknown}; the labels are {list(labels)}")


# The step fields of the baselines, which may carry their own provenance (meta.baselines).
BASELINE_FIELDS = ("ensemble", "rawprob", "perplexity", "prompt_set", "binary")


class Record(BaseModel):
    """One calibration scenario: its steps along the branch the true labels took.

    ``meta`` is free-form, but for ``meta["provenance"]`` (calibration.provenance) and
    ``meta["baselines"]``: the provenance of each baseline field computed apart from the
    scores (``knowno collect --update --baselines``); a field it does not name was computed
    with the scores. A field it names is in every step."""

    model_config = ConfigDict(extra="forbid")
    id: str
    steps: list[Step]
    meta: dict[str, Any] = {}
    _line: int | None = PrivateAttr(None)

    @field_validator("id")
    @classmethod
    def _id(cls, v):
        if not v:
            raise ValueError("'id' is empty")
        return v

    @field_validator("steps")
    @classmethod
    def _steps(cls, v):
        if not v:
            raise ValueError("'steps' is empty: a record needs at least one step")
        return v

    @field_validator("meta")
    @classmethod
    def _meta(cls, v):
        bad = _non_finite(v)
        if bad is not None:  # JSON has no NaN or Infinity: writing it back would say null
            raise ValueError(f"meta.{bad} is not a finite number")
        if v.get("provenance") is not None:
            v = {**v, "provenance": validate_provenance(v["provenance"])}
        if v.get("baselines") is None:
            return v
        if not isinstance(v["baselines"], dict):
            raise ValueError("'meta.baselines' must map baseline fields to provenances")
        unknown = [k for k in v["baselines"] if k not in BASELINE_FIELDS]
        if unknown:
            raise ValueError(f"'meta.baselines' names unknown field(s) {unknown}; the baseline "
                             f"fields are {', '.join(BASELINE_FIELDS)}")
        checked = {}
        for name, prov in v["baselines"].items():
            try:
                checked[name] = validate_provenance(prov)
            except ValueError as e:
                raise ValueError(f"'meta.baselines.{name}': {e}") from None
        return {**v, "baselines": checked}

    @model_validator(mode="after")
    def _baseline_fields(self):
        for name in self.meta.get("baselines") or {}:
            if not self.holds(name):
                raise ValueError(f"'meta.baselines' names '{name}', which a step lacks")
        return self

    @property
    def line(self) -> int | None:
        """The line of its file the record was parsed from (None when built in code)."""
        return self._line

    @property
    def provenance(self) -> dict | None:
        """What produced the scores (calibration.provenance), or None when not recorded."""
        return self.meta.get("provenance")

    def holds(self, field: str) -> bool:
        """Every step has step field ``field`` (a baseline's may be on a subset of records)."""
        return all(getattr(step, field) is not None for step in self.steps)

    def field_provenance(self, field: str = "scores") -> dict | None:
        """What produced step field ``field``: its entry in meta.baselines, else the scores'."""
        return (self.meta.get("baselines") or {}).get(field, self.provenance)

    @property
    def labeled(self) -> bool:
        return all(step.true is not None for step in self.steps)

    def nonconformity(self, field: str = "scores", truth: str = "plan") -> float:
        """``1 - min_t max_{y in true_t} f_t(y)`` (appendix A2-A4); inf when a step has no
        true label (with ``truth="execution"``: no acceptable option executes)."""
        return 1.0 - min(step.true_score(field, truth) for step in self.steps)

    def wrong_top_score(self, field: str = "scores", truth: str = "plan") -> float:
        """The highest score, over the steps, of a top option that is an action but not
        true: acting alone on the top option whenever it scores >= tau acts on an
        unacceptable one at some step exactly when tau <= this; -inf when no step's top
        option is such a one (the loss of risk-controlled acting, docs/design.md)."""
        worst = -math.inf
        for step in self.steps:
            scores = getattr(step, field)
            top = max(scores, key=scores.__getitem__)
            if step_options(step).get(top) is not None and top not in step.true_labels(truth):
                worst = max(worst, scores[top])
        return worst

    def group(self, by: str) -> str:
        """The record's value of ``meta[by]`` as a group name (Mondrian calibration): a
        string, or a number or boolean in its JSON spelling."""
        value = self.meta.get(by)
        if value is None or isinstance(value, (dict, list)):
            what = "has none" if value is None else f"is a {type(value).__name__}"
            raise InputError(f"record {self.id!r} is grouped by meta.{by}, which {what}",
                             line=self.line, field=f"meta.{by}")
        return value if isinstance(value, str) else json.dumps(value)

    @property
    def execution(self) -> dict | None:
        """How the ``executes`` fields were made (code version, judge), or None."""
        return self.meta.get("execution")

    def to_json_line(self) -> str:
        return self.model_dump_json(exclude_none=True)


def _non_finite(obj) -> str | None:
    """The dotted path of the first NaN or infinity in ``obj``, or None."""
    stack = [("", obj)]
    while stack:
        path, value = stack.pop()
        if isinstance(value, float) and not math.isfinite(value):
            return path
        if isinstance(value, (dict, list)):
            items = value.items() if isinstance(value, dict) else enumerate(value)
            stack.extend((f"{path}.{k}" if path else str(k), v) for k, v in items)
    return None


def _depth(obj) -> int:
    """How deeply lists and objects nest in ``obj`` (iteratively: no recursion limit)."""
    deepest, stack = 0, [(obj, 1)]
    while stack:
        value, depth = stack.pop()
        if isinstance(value, (dict, list)):
            deepest = max(deepest, depth)
            if deepest > MAX_JSON_DEPTH:
                break
            stack.extend((v, depth + 1) for v in (value.values() if isinstance(value, dict) else value))
    return deepest


def parse_json_line(text: str, *, path: str = "<input>", line: int | None = None):
    """One line of JSON, nested at most MAX_JSON_DEPTH deep; an InputError otherwise."""
    try:
        obj = json.loads(text)
    except json.JSONDecodeError as e:
        raise InputError(f"invalid JSON ({e.msg} at column {e.colno})", path=path, line=line) from None
    except RecursionError:
        raise InputError(f"invalid JSON (nested deeper than {MAX_JSON_DEPTH})", path=path,
                         line=line) from None
    except ValueError as e:  # e.g. an integer of more digits than Python converts
        raise InputError(f"invalid JSON ({e})", path=path, line=line) from None
    if _depth(obj) > MAX_JSON_DEPTH:
        raise InputError(f"invalid JSON (nested deeper than {MAX_JSON_DEPTH})", path=path,
                         line=line)
    return obj


def parse_record(text: str, *, path: str = "<input>", line: int | None = None) -> Record:
    """Parse and validate one JSONL line."""
    obj = parse_json_line(text, path=path, line=line)
    if not isinstance(obj, dict):
        raise InputError(f"expected a JSON object, got {type(obj).__name__}", path=path, line=line)
    try:
        record = Record.model_validate(obj)
    except ValidationError as e:
        field, msg = describe_validation(e)
        raise InputError(msg, path=path, line=line, field=field or None) from None
    record._line = line
    return record


def load_records(path: str | Path, *, labeled: bool = True) -> list[Record]:
    """Read and validate a UTF-8 JSONL records file (blank lines skipped; ids unique).

    With ``labeled`` every step must name its ``true`` labels (calibration needs them).
    """
    path = Path(path)
    text = read_text(path, "records file")
    records, seen = [], {}
    # JSON Lines end lines with "\n" only: U+2028 and friends are characters of a string.
    for n, raw in enumerate(text.split("\n"), start=1):
        if not raw.strip():
            continue
        rec = parse_record(raw, path=str(path), line=n)
        if rec.id in seen:
            raise InputError(f"duplicate id {rec.id!r} (first on line {seen[rec.id]})",
                             path=str(path), line=n, field="id")
        seen[rec.id] = n
        if labeled and not rec.labeled:
            step = next(i for i, s in enumerate(rec.steps) if s.true is None)
            raise InputError("missing required field", path=str(path), line=n, field=f"steps.{step}.true")
        records.append(rec)
    if not records:
        raise InputError("no records: the file is empty", path=str(path))
    return records


def dataset_sha256(records: Iterable[Record]) -> str:
    """Hash of the records' canonical JSON lines: the same data gives the same hash."""
    h = hashlib.sha256()
    for rec in records:
        h.update(rec.to_json_line().encode())
        h.update(b"\n")
    return h.hexdigest()
