"""The paper's set rules on calibration records: KnowNo and the baselines (section 4).

Each rule turns one step into a :class:`StepDecision` (the set shown to the human, or
None where the method gives none, whether it asks, and what it acts on otherwise);
:func:`judge` applies a rule along a record and says whether the plan succeeded.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, Sequence

from calibration.conformal import CalibrationArtifact, ConformalCalibrator, SCORE_FIELDS, needs_help
from calibration.errors import InputError
from calibration.records import Record, Step

METHODS = ("knowno", "simple", "ensemble", "prompt", "binary", "nohelp", "rawprob", "perplexity")
# Methods whose sets depend on epsilon (the others ignore it, as in the paper).
EPSILON_METHODS = ("knowno", "simple", "ensemble", "rawprob", "perplexity")
# The step field each method reads.
METHOD_FIELDS = {"knowno": "scores", "simple": "scores", "nohelp": "scores", "ensemble": "ensemble",
                 "prompt": "prompt_set", "binary": "binary", "rawprob": "rawprob", "perplexity": "perplexity"}


@dataclass(frozen=True)
class StepDecision:
    set: tuple[str, ...] | None
    help: bool
    chosen: str | None = None  # the label acted on when not asking


@dataclass(frozen=True)
class RecordOutcome:
    id: str
    steps: tuple[StepDecision, ...]
    plan_success: bool
    covered: bool | None  # every step's set holds a true label; None without sets
    task_success: bool | None = None  # from physics; None means judged at plan level

    @property
    def help(self) -> bool:
        return any(s.help for s in self.steps)

    @property
    def success(self) -> bool:
        return self.plan_success if self.task_success is None else self.task_success


class SetRule(Protocol):
    name: str

    def decide(self, step: Step) -> StepDecision: ...


def _required(step: Step, field: str, method: str):
    value = getattr(step, field)
    if value is None:
        raise InputError(f"method {method!r} needs the step field '{field}', which this record lacks")
    return value


def _from_set(pred: Sequence[str], not_listed: str | None) -> StepDecision:
    ask = needs_help(pred, not_listed)
    return StepDecision(tuple(pred), ask, None if ask else pred[0])


@dataclass(frozen=True)
class ConformalRule:
    """KnowNo (and CP with RawProb / Perplexity): the calibrated threshold set."""

    artifact: CalibrationArtifact

    @property
    def name(self) -> str:
        return self.artifact.method

    def decide(self, step: Step) -> StepDecision:
        scores = _required(step, self.artifact.score_field, self.name)
        return _from_set(self.artifact.prediction_set(scores), step.not_listed)


@dataclass(frozen=True)
class CumulativeRule:
    """Simple Set / Ensemble Set: the most likely labels until their mass reaches 1-eps."""

    name: str
    epsilon: float
    field: str

    def decide(self, step: Step) -> StepDecision:
        scores = _required(step, self.field, self.name)
        chosen, mass = [], 0.0
        for label in sorted(scores, key=lambda y: -scores[y]):
            if mass >= 1.0 - self.epsilon - 1e-12:
                break
            chosen.append(label)
            mass += scores[label]
        return _from_set(chosen, step.not_listed)


@dataclass(frozen=True)
class PromptSetRule:
    """Prompt Set: the labels the LLM itself said are possibly correct."""

    name: str = "prompt"

    def decide(self, step: Step) -> StepDecision:
        return _from_set(_required(step, "prompt_set", self.name), step.not_listed)


@dataclass(frozen=True)
class BinaryRule:
    """Binary: act on the LLM's own answer unless it says it is uncertain (no set)."""

    name: str = "binary"

    def decide(self, step: Step) -> StepDecision:
        answer = _required(step, "binary", self.name)
        if answer.uncertain:
            return StepDecision(None, True)
        # A confident answer matching no option (label None) is acted on and fails.
        return StepDecision(None, False, answer.label)


@dataclass(frozen=True)
class NoHelpRule:
    """No Help: always act on the highest-scored option."""

    name: str = "nohelp"

    def decide(self, step: Step) -> StepDecision:
        best = max(step.scores, key=step.scores.__getitem__)
        return StepDecision((best,), False, best)


def check_fields(records: Sequence[Record], methods: Sequence[str]) -> None:
    """Fail early, naming the first record, when a method's step field is missing."""
    for method in methods:
        field = METHOD_FIELDS[method]
        for rec in records:
            if any(getattr(step, field) is None for step in rec.steps):
                raise InputError(f"method {method!r} needs the step field '{field}', which record "
                                 f"{rec.id!r} lacks (collect with the baselines to get it)")


def make_rule(method: str, *, epsilon: float, delta: float | None = None,
              calibration: Sequence[Record] = ()) -> SetRule:
    """The rule for ``method``; conformal methods are fitted on ``calibration``."""
    if method in SCORE_FIELDS:
        return ConformalRule(ConformalCalibrator(epsilon, delta, method=method).fit(calibration))
    if method == "simple":
        return CumulativeRule("simple", epsilon, "scores")
    if method == "ensemble":
        return CumulativeRule("ensemble", epsilon, "ensemble")
    if method == "prompt":
        return PromptSetRule()
    if method == "binary":
        return BinaryRule()
    if method == "nohelp":
        return NoHelpRule()
    raise InputError(f"unknown method {method!r}; choose from {', '.join(METHODS)}")


def _step_success(step: Step, d: StepDecision) -> bool:
    if not d.help:
        return d.chosen in step.true and d.chosen != step.not_listed
    # Asked: the human picks an acceptable option from the set (or, with no set, says it).
    return d.set is None or any(y in step.true for y in d.set)


def judge(record: Record, rule: SetRule) -> RecordOutcome:
    """Apply ``rule`` causally along the record's steps and judge plan success."""
    decisions = tuple(rule.decide(step) for step in record.steps)
    success = all(_step_success(s, d) for s, d in zip(record.steps, decisions))
    has_sets = all(d.set is not None for d in decisions)
    covered = all(any(y in s.true for y in d.set) for s, d in zip(record.steps, decisions)) if has_sets else None
    return RecordOutcome(record.id, decisions, success, covered)
