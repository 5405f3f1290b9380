"""The KnowNo planner as a Drake ``LeafSystem``: MCQA scores -> conformal set -> act or ask.

Ports (docs/design.md "Drake conventions"), all abstract-valued:

- inputs ``observation`` (:class:`planners.actions.Observation`), ``instruction`` (str),
  ``human_response`` (:class:`HumanResponse` or None), ``execution_status``
  (:class:`ExecutionStatus` or None, from the executive);
- outputs ``action`` (:class:`PlannedAction` or None) and ``help_query``
  (:class:`HelpQuery` or None).

A periodic unrestricted update event advances a small state machine; it does work only when
a decision is due: at the start, after the executive reports an action finished, and after
the human answers a query. Every decision is kept in the state and can be turned into a
calibration record (docs/design.md format) with :func:`decisions_to_record`.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, replace
from typing import Any, Callable

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import EventStatus, LeafSystem

from calibration.conformal import CalibrationArtifact
from calibration.methods import decide as decide_step
from calibration.methods import scores_of
from calibration.records import Record
from planners.actions import Action, Observation
from planners.llm.grammar import render_action
from planners.llm.mcqa import run_mcqa

# mcqa(setting=, objects=, instruction=, places=, history=, seed=) -> MCQAResult
MCQAFunction = Callable[..., Any]
QuestionFunction = Callable[[list[str], dict[str, str], dict[str, Action | None]], str]


@dataclass(frozen=True)
class PlannedAction:
    """An action the planner commits to; ``id`` tells the executive it is a new one."""

    id: int
    step: int
    action: Action
    label: str | None  # the option label, or None when the human supplied an unlisted action
    asked: bool


@dataclass(frozen=True)
class HelpQuery:
    """A non-singleton (or unactionable) prediction set put to the human, ranked by score."""

    id: int
    step: int
    question: str
    ranked: tuple[str, ...]  # the prediction set, highest score first
    options: tuple[tuple[str, str], ...]  # every (label, text), for context
    actions: tuple[tuple[str, Action | None], ...]
    not_listed: str | None
    history: tuple[Action, ...] = ()  # the actions already done in this episode

    def action_of(self, label: str) -> Action | None:
        return dict(self.actions).get(label)


@dataclass(frozen=True)
class HumanResponse:
    """An answer to query ``query_id``: a label, an unlisted action, or a halt."""

    query_id: int
    label: str | None = None
    action: Action | None = None
    halt: bool = False


@dataclass(frozen=True)
class ExecutionStatus:
    """The executive's report on action ``action_id``: running, done or failed (with why)."""

    action_id: int
    state: str  # "running" | "done" | "failed"
    reason: str | None = None


@dataclass(frozen=True)
class Decision:
    """One planning step: what the LLM scored, the set, and what happened."""

    step: int
    mcqa: Any  # the MCQAResult
    prediction_set: tuple[str, ...]
    asked: bool
    why: str
    llm_s: float
    cp_s: float
    answer: HumanResponse | None = None
    action: Action | None = None
    outcome: str = "pending"  # "done" | "failed: ..." | "halted" | "pending"


@dataclass(frozen=True)
class PlannerState:
    phase: str = "decide"  # "decide" | "asking" | "acting" | "finished"
    step: int = 0
    next_id: int = 1
    action: PlannedAction | None = None
    query: HelpQuery | None = None
    history: tuple[Action, ...] = ()
    decisions: tuple[Decision, ...] = ()
    finish_reason: str | None = None


@dataclass
class PlannerConfig:
    """What the planner needs besides its ports."""

    setting: str
    artifact: CalibrationArtifact
    mcqa: MCQAFunction
    question: QuestionFunction
    places: tuple[str, ...] | None = None  # the setting's places; None: the observation's
    max_steps: int = 1
    seed: int = 0
    period_s: float = 0.05
    group: str | None = None  # this episode's meta value of the artifact's ``by`` (Mondrian)
    # what the objects are and where, for the scene formulation (scene.observation_facts)
    facts: Callable[[Observation], dict] | None = None


def decide(cfg: PlannerConfig, observation: Observation, instruction: str,
           history: tuple[Action, ...], step: int) -> Decision:
    """Score the options with MCQA, then the one conformal decision (calibration.methods.decide)
    on the scores the artifact was fitted on."""
    t0 = time.perf_counter()
    facts = {"facts": cfg.facts(observation)} if cfg.facts else {}
    result = cfg.mcqa(setting=cfg.setting, objects=list(observation.object_names),
                      instruction=instruction, places=list(cfg.places or observation.places) or None,
                      history=tuple(history), seed=cfg.seed + step, **facts)
    t1 = time.perf_counter()
    d = decide_step(scores_of(result, cfg.artifact.score_field), cfg.artifact, result.actions, cfg.group)
    t2 = time.perf_counter()
    return Decision(step=step, mcqa=result, prediction_set=d.set, asked=d.help, why=d.why,
                    llm_s=t1 - t0, cp_s=t2 - t1,
                    action=None if d.help else result.actions[d.chosen])


class KnowNoPlanner(LeafSystem):
    """Emits an action for a singleton set, a help query otherwise (KnowNo, section 3)."""

    def __init__(self, config: PlannerConfig):
        super().__init__()
        self._cfg = config
        self._observation = self.DeclareAbstractInputPort("observation", AbstractValue.Make(Observation(objects=())))
        self._instruction = self.DeclareAbstractInputPort("instruction", AbstractValue.Make(""))
        self._response = self.DeclareAbstractInputPort("human_response", AbstractValue.Make(None))
        self._status = self.DeclareAbstractInputPort("execution_status", AbstractValue.Make(None))
        self._state = self.DeclareAbstractState(AbstractValue.Make(PlannerState()))
        ticket = {self.abstract_state_ticket(self._state)}
        self.DeclareAbstractOutputPort("action", lambda: AbstractValue.Make(None),
                                       lambda c, out: out.set_value(self.planner_state(c).action),
                                       prerequisites_of_calc=ticket)
        self.DeclareAbstractOutputPort("help_query", lambda: AbstractValue.Make(None),
                                       lambda c, out: out.set_value(self.planner_state(c).query),
                                       prerequisites_of_calc=ticket)
        self.DeclarePeriodicUnrestrictedUpdateEvent(config.period_s, 0.0, self._update)

    def planner_state(self, context) -> PlannerState:
        return context.get_abstract_state(self._state).get_value()

    def _update(self, context, state) -> EventStatus:
        s = self.planner_state(context)
        nxt = {"decide": self._on_decide, "asking": self._on_answer,
               "acting": self._on_status}.get(s.phase, lambda c, s: s)(context, s)
        if nxt is not s:
            state.get_mutable_abstract_state(self._state).set_value(nxt)
        return EventStatus.Succeeded()

    def _on_decide(self, context, s: PlannerState) -> PlannerState:
        d = decide(self._cfg, self._observation.Eval(context), self._instruction.Eval(context),
                   s.history, s.step)
        if not d.asked:
            act = PlannedAction(s.next_id, s.step, d.action, d.prediction_set[0], asked=False)
            return replace(s, phase="acting", next_id=s.next_id + 1, action=act,
                           decisions=s.decisions + (d,))
        r = d.mcqa
        query = HelpQuery(id=s.next_id, step=s.step,
                          question=self._cfg.question(list(d.prediction_set), r.options, r.actions),
                          ranked=d.prediction_set, options=tuple(r.options.items()),
                          actions=tuple(r.actions.items()), not_listed=r.not_listed,
                          history=s.history)
        return replace(s, phase="asking", next_id=s.next_id + 1, query=query,
                       decisions=s.decisions + (d,))

    def _on_answer(self, context, s: PlannerState) -> PlannerState:
        resp: HumanResponse | None = self._response.Eval(context)
        if resp is None or resp.query_id != s.query.id:
            return s
        action = resp.action or (s.query.action_of(resp.label) if resp.label else None)
        if resp.halt or action is None:
            return self._finish(replace(s, query=None), replace(s.decisions[-1], answer=resp),
                                "halted", "the human halted: no acceptable option was offered")
        d = replace(s.decisions[-1], answer=resp, action=action)
        act = PlannedAction(s.next_id, s.step, action, resp.label if resp.action is None else None, asked=True)
        return replace(s, phase="acting", next_id=s.next_id + 1, query=None, action=act,
                       decisions=s.decisions[:-1] + (d,))

    def _on_status(self, context, s: PlannerState) -> PlannerState:
        st: ExecutionStatus | None = self._status.Eval(context)
        if st is None or st.action_id != s.action.id or st.state == "running":
            return s
        if st.state != "done":
            return self._finish(replace(s, action=None), s.decisions[-1],
                                f"failed: {st.reason}", f"execution failed: {st.reason}")
        d = replace(s.decisions[-1], outcome="done")
        s = replace(s, action=None, step=s.step + 1, history=s.history + (s.action.action,),
                    decisions=s.decisions[:-1] + (d,))
        if s.step >= self._cfg.max_steps:
            return replace(s, phase="finished", finish_reason="all steps done")
        return replace(s, phase="decide")

    def _finish(self, s: PlannerState, last: Decision, outcome: str, reason: str) -> PlannerState:
        d = replace(last, outcome=outcome)
        return replace(s, phase="finished", decisions=s.decisions[:-1] + (d,), finish_reason=reason)


def _answer_text(resp: HumanResponse | None, setting: str) -> str | None:
    if resp is None:
        return None
    if resp.halt:
        return "halt"
    return resp.label if resp.action is None else f"unlisted: {render_action(resp.action, setting)}"


def step_actions(actions: dict[str, Action | None]) -> dict[str, dict | None]:
    """Each label's action as record data (calibration.records.StepAction), None where none."""
    return {k: None if a is None else a.to_dict() for k, a in actions.items()}


def record_step(result, true: list[str]) -> dict:
    """An MCQAResult as a record step, with the parsed action of each label (what decide()
    reads offline to tell an option it cannot act on)."""
    return {**result.to_step(true), "actions": step_actions(result.actions)}


def decisions_to_record(decisions: tuple[Decision, ...], *, id: str,
                        true_labels: Callable[[Decision], list[str]], meta: dict | None = None) -> Record:
    """The episode's decisions as one calibration record (docs/design.md), ready to re-calibrate.

    ``true_labels(decision)`` gives the acceptable labels of that step (e.g. from the
    scenario); the prompt hash, set and outcome of each step go to ``meta["decisions"]``.
    """
    steps = [record_step(d.mcqa, true_labels(d)) for d in decisions]
    log = [{"step": d.step, "prompt_sha256": d.mcqa.prompt_sha256, "set": list(d.prediction_set),
            "asked": d.asked, "why": d.why, "answer": _answer_text(d.answer, d.mcqa.setting),
            "action": None if d.action is None else render_action(d.action, d.mcqa.setting), "outcome": d.outcome}
           for d in decisions]
    return Record(id=id, steps=steps, meta={**(meta or {}), "decisions": log})


def backend_mcqa(backend, formulation: str = "options") -> Callable:
    """The planner's MCQA function on ``backend``: done actions go to the prompt as text."""
    def mcqa(*, setting: str, history: tuple[Action, ...] = (), **kw):
        return run_mcqa(backend, setting=setting, history=[render_action(a, setting) for a in history],
                        formulation=formulation, **kw)
    return mcqa
