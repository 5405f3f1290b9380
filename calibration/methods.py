"""The set rules on calibration records: KnowNo, the paper's baselines (section 4) and
risk-controlled acting; :data:`RULES` implements each ``rule`` of calibration.registry.

Each rule turns one step into a :class:`StepDecision` (the set shown to the human, or
None where the method gives none, whether it asks, what it acts on otherwise, and why);
:func:`judge` applies a rule along a record and says whether the plan succeeded.
:func:`decide` is the conformal decision, the one the station's planner makes online
(knowno_drake.planner_system); :func:`act_or_ask` is the rule every method's set goes
through: act on a set of one option that is an action, ask otherwise.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Mapping, Protocol, Sequence

from calibration.conformal import CalibrationArtifact, ConformalCalibrator, prediction_set
from calibration.errors import InputError
from calibration.records import Record, Step, step_options
from calibration.registry import METHODS, Method


@dataclass(frozen=True)
class StepDecision:
    set: tuple[str, ...] | None
    help: bool
    chosen: str | None = None  # the label acted on when not asking
    why: str = ""


@dataclass(frozen=True)
class Scores:
    """A distribution over option labels and the step field it is (``scores``, ``ensemble``,
    ``rawprob``, ``perplexity``): an artifact applies only to the field it was fitted on."""

    field: str
    values: Mapping[str, float]


def scores_of(step, field: str) -> Scores:
    """``step``'s ``field`` (a record Step or an MCQAResult); InputError when it has none."""
    values = getattr(step, field, None)
    if values is None:
        raise InputError(f"the step has no '{field}' scores", field=field)
    return Scores(field, values)


def act_or_ask(pred: Sequence[str] | None, options: Mapping[str, Any], *,
               act: str | None = None, why: str | None = None) -> StepDecision:
    """The one act-or-ask rule. With a set ``pred``: act on its option when it is one option
    that is an action (``options[label]`` not None), ask otherwise. Without a set (Binary):
    act on ``act`` unless it is None (ask)."""
    if pred is None:
        return StepDecision(None, act is None, act, why or ("asks" if act is None else "acts"))
    pred = tuple(pred)
    if len(pred) == 1 and options.get(pred[0]) is not None:
        return StepDecision(pred, False, pred[0], why or "one option, an action")
    reason = ("empty set" if not pred else f"{len(pred)} options" if len(pred) > 1
              else "one option, which is not an action")
    return StepDecision(pred, True, None, reason)


def decide(scores: Scores, artifact: CalibrationArtifact, options: Mapping[str, Any],
           group: str | None = None) -> StepDecision:
    """The conformal decision on the scores the artifact was fitted on (scores of another
    field are an InputError), with the thresholds of ``group`` when the artifact was
    calibrated by groups (CalibrationArtifact.thresholds). Risk-controlled acting first
    acts alone on the top option (the set is that option) when it is an action scoring at
    least tau; otherwise, and for every other method, the set ``{y : f(y) >= 1 - qhat}``
    goes through :func:`act_or_ask`."""
    if scores.field != artifact.score_field:
        raise InputError(f"the artifact ({artifact.method}) was fitted on '{artifact.score_field}'"
                         f" scores, not '{scores.field}'", field="score_field")
    qhat, tau = artifact.thresholds(group)
    if tau is not None:
        top = max(scores.values, key=scores.values.__getitem__)
        if scores.values[top] >= tau and options.get(top) is not None:
            return StepDecision((top,), False, top, f"top option scores {scores.values[top]:.3g} "
                                f">= tau {tau:.3g}")
    return act_or_ask(prediction_set(scores.values, qhat), options)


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

    def decide(self, step: Step, record: Record | None = None) -> StepDecision:
        """The decision at ``step`` of ``record`` (None: a step on its own)."""


def _required(step: Step, field: str, method: str):
    value = getattr(step, field)
    if value is None:
        raise InputError(f"method {method!r} needs the step field '{field}', which this record lacks")
    return value


@dataclass(frozen=True)
class ConformalRule:
    """KnowNo, CP with RawProb / Perplexity and risk-controlled acting: the calibrated
    decision (:func:`decide`)."""

    artifact: CalibrationArtifact

    @property
    def name(self) -> str:
        return self.artifact.method

    def decide(self, step: Step, record: Record | None = None) -> StepDecision:
        """With an artifact calibrated by groups, the thresholds of the record's group
        (without a record: those that meet every group's guarantee)."""
        _required(step, self.artifact.score_field, self.name)
        by = self.artifact.by
        group = record.group(by) if by is not None and record is not None else None
        return decide(scores_of(step, self.artifact.score_field), self.artifact, step_options(step), group)


@dataclass(frozen=True)
class CumulativeRule:
    """Simple Set / Ensemble Set: the most likely labels until their mass reaches 1-eps."""

    name: str
    epsilon: float
    field: str

    def decide(self, step: Step, record: Record | None = None) -> StepDecision:
        scores = _required(step, self.field, self.name)
        chosen, mass = [], 0.0
        for label in sorted(scores, key=lambda y: -scores[y]):
            if mass >= 1.0 - self.epsilon - 1e-12:
                break
            chosen.append(label)
            mass += scores[label]
        return act_or_ask(chosen, step_options(step))


@dataclass(frozen=True)
class PromptSetRule:
    """Prompt Set: the labels the LLM itself said are possibly correct."""

    name: str = "prompt"

    def decide(self, step: Step, record: Record | None = None) -> StepDecision:
        return act_or_ask(_required(step, "prompt_set", self.name), step_options(step))


@dataclass(frozen=True)
class BinaryRule:
    """Binary: act on the LLM's own answer unless it says it is uncertain (no set)."""

    name: str = "binary"

    def decide(self, step: Step, record: Record | None = None) -> StepDecision:
        answer = _required(step, "binary", self.name)
        if answer.uncertain:
            return act_or_ask(None, {}, why="the LLM said it is uncertain")
        # A confident answer matching no option (label None) is acted on and fails.
        return StepDecision(None, False, answer.label, "the LLM said it is certain")


@dataclass(frozen=True)
class NoHelpRule:
    """No Help: always act on the highest-scored option (no set: it never shows one)."""

    name: str = "nohelp"

    def decide(self, step: Step, record: Record | None = None) -> StepDecision:
        best = max(step.scores, key=step.scores.__getitem__)
        return StepDecision(None, False, best, "never asks")


def check_fields(records: Sequence[Record], methods: Sequence[str]) -> None:
    """Fail early, naming the first record, when a method's step field is missing."""
    for method in methods:
        field = METHODS[method].field
        for rec in records:
            if not rec.holds(field):
                raise InputError(f"method {method!r} needs the step field '{field}', which record "
                                 f"{rec.id!r} lacks (collect with the baselines, or add them with collect --update --baselines)")


def _fitted(m: Method, epsilon: float, delta: float | None, calibration: Sequence[Record],
            truth: str, by: str | None) -> ConformalRule:
    return ConformalRule(ConformalCalibrator(epsilon, delta, method=m.name, truth=truth, by=by)
                         .fit(calibration))


# Each set rule (registry.Method.rule) built for a method: (method, epsilon, delta,
# calibration records, truth, the meta key of its groups) -> SetRule.
RULES: dict[str, Callable[..., SetRule]] = {
    "conformal": _fitted,
    "risk": _fitted,
    "cumulative": lambda m, epsilon, delta, calibration, truth, by: CumulativeRule(m.name, epsilon, m.field),
    "prompt": lambda m, epsilon, delta, calibration, truth, by: PromptSetRule(),
    "binary": lambda m, epsilon, delta, calibration, truth, by: BinaryRule(),
    "nohelp": lambda m, epsilon, delta, calibration, truth, by: NoHelpRule(),
}


def make_rule(method: str, *, epsilon: float, delta: float | None = None,
              calibration: Sequence[Record] = (), truth: str = "plan", by: str | None = None) -> SetRule:
    """The rule for ``method``; calibrated methods are fitted on ``calibration`` (with the
    true sets of ``truth``: acceptable, or acceptable and executing; by the groups of
    ``meta[by]`` when given)."""
    if method not in METHODS:
        raise InputError(f"unknown method {method!r}; choose from {', '.join(METHODS)}")
    m: Method = METHODS[method]
    return RULES[m.rule](m, epsilon, delta, calibration, truth, by)


def human_pick(step: Step, d: StepDecision) -> str | None:
    """The simulated human's answer to ``d`` (appendix A4): the highest-ranked acceptable
    label of the set; None (halt) when there is none. Without a set the human states the
    right action, returned as the step's best-scored true label."""
    if d.set is None:
        return max(step.true, key=step.scores.__getitem__)
    return next((y for y in d.set if y in step.true), None)


def executed_label(step: Step, d: StepDecision) -> str | None:
    """The label whose action the robot carries out: the chosen one, or the human's pick."""
    return d.chosen if not d.help else human_pick(step, d)


def _step_success(step: Step, d: StepDecision) -> bool:
    if not d.help:
        return d.chosen in step.true and d.chosen != step.not_listed
    return human_pick(step, d) is not None


def judge(record: Record, rule: SetRule) -> RecordOutcome:
    """Apply ``rule`` causally along the record's steps and judge plan success. The
    outcome's steps are those reached: a trial ends at its first failed step."""
    decisions = tuple(rule.decide(step, record) for step in record.steps)
    ok = [_step_success(s, d) for s, d in zip(record.steps, decisions)]
    reached = decisions[:ok.index(False) + 1] if False in ok else decisions
    has_sets = all(d.set is not None for d in decisions)
    covered = all(any(y in s.true for y in d.set) for s, d in zip(record.steps, decisions)) if has_sets else None
    return RecordOutcome(record.id, reached, all(ok), covered)
